"""The feasibility check over a labelled dataset, and its report.

``check_labels`` reads labels (Cornell folder or a Parquet from ``scenes``
or ``annotate``), finds each image's depth, maps every label to the robot,
runs :func:`~.feasibility.check_feasibility`, and writes:

* ``feasibility.parquet`` - the label rows (joinable on ``image_id`` and
  ``rect_index``) with ``feasible``, ``reason``, errors, iterations, minimum
  manipulability, duration, opening and the joint solutions;
* ``report.html`` - a summary table, a chart of the reasons, the joint angles
  and rates against time of one trajectory (like the paper's Fig. 17 and
  Tables 5-6), and image overlays with feasible labels green and the others red;
* ``feasible/`` - a Cornell export of the feasible labels only, with their images.
"""

from __future__ import annotations

import html
import time
from pathlib import Path

import numpy as np
import pyarrow as pa

from ..calibration.camera import Calibration
from ..datasets.convert import read_rectangle_table
from ..datasets.depth import find_depth
from ..datasets.files import write_text_atomic
from ..datasets.gripper import BAXTER_GRIPPER, Gripper
from ..datasets.images import read_depth, read_rgb, write_rgb
from ..datasets.problems import InputError, Problems
from ..datasets.tables import table_corners, table_to_samples, write_table
from ..datasets.trees import write_cornell_tree
from .feasibility import BAXTER_LEFT_GRIPPER, REASONS, GraspTargets, check_feasibility, grasp_targets
from .kinematics import DHArm

__all__ = ["check_labels"]


def _depth_for(image_rel: str, depth_rel: str | None, root: Path, depth_dir: Path | None):
    path = find_depth(root / image_rel, depth_dir, image_rel=image_rel, recorded=root / depth_rel if depth_rel else None)
    return read_depth(path) if path is not None else None


def check_labels(labels, out, calibration, *, depth_dir=None, replay: bool = False, gripper: Gripper = BAXTER_GRIPPER,
                 arm: DHArm = BAXTER_LEFT_GRIPPER, use_table: bool = True, overlays: int = 12,
                 problems: Problems | None = None, progress: bool = True) -> dict:
    """Check every label of a dataset on the simulated Baxter and write the report.

    Parameters
    ----------
    labels : str or Path
        Cornell folder, or a Parquet table (rows with a ``status`` other than ``ok`` are skipped).
    out : str or Path
    calibration : str, Path or Calibration
        ``calib.json`` (intrinsics, ``R_T_C``, table height).
    depth_dir : str or Path, optional
        Folder of ``<image_id>d.tiff``; default: beside each image.
    replay : bool
        Also play every trajectory on the pybullet Baxter.
    gripper : Gripper
        Labels wider than its ``max_opening`` are ``too_wide``.
    arm : DHArm
        The arm that must reach them (see :func:`~.feasibility.check_feasibility`).
    use_table : bool
        Without depth for an image, use the table plane instead of ``no_depth``.
    overlays : int
        Images drawn in the report.

    Returns
    -------
    summary : dict
        ``labels``, ``feasible``, ``feasible_share``, ``reasons``, ``labels_per_second`` (IK + RRC,
        and replay when on), ``seconds_targets``, ``seconds_check``, paths written.
    """
    problems = problems if problems is not None else Problems()
    cal = calibration if isinstance(calibration, Calibration) else Calibration.from_json(calibration)
    table = read_rectangle_table(labels, problems, require_images=False)
    meta = {k.decode(): v.decode() for k, v in (table.schema.metadata or {}).items()}
    keep = np.array(table.column("label").to_pylist()) == "positive"
    if "status" in table.column_names:
        keep &= np.array(table.column("status").to_pylist()) == "ok"
    table = table.filter(pa.array(keep))
    if table.num_rows == 0:
        raise InputError(labels, "no positive labels to check")
    root = Path(meta.get("root") or labels)
    out = Path(out)
    depth_dir = Path(depth_dir) if depth_dir is not None else None
    t0 = time.perf_counter()
    targets, n_images = _label_targets(table, root, cal, depth_dir, gripper, use_table, problems, progress)
    t1 = time.perf_counter()
    result = check_feasibility(targets, replay=replay, table_height=cal.table_height, arm=arm)
    t2 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    write_table(out / "feasibility.parquet", _with_feasibility(table, result), kind="feasibility")
    exported = _export_feasible(out / "feasible", root, table, result.feasible, depth_dir, problems)
    reasons = {r: int((result.reason == r).sum()) for r in REASONS if (result.reason == r).any()}
    n = table.num_rows
    summary = {
        "labels": n, "images": n_images, "feasible": int(result.feasible.sum()),
        "feasible_share": float(result.feasible.mean()), "reasons": reasons,
        "labels_per_second": n / max(t2 - t1, 1e-9), "seconds_targets": t1 - t0, "seconds_check": t2 - t1,
        "replay": replay, "table": str(out / "feasibility.parquet"), "feasible_export": str(exported),
        "skipped": problems.summary(),
    }
    summary["report"] = str(_write_report(out, summary, result, table, root, overlays, arm))
    return summary


def _label_targets(table: pa.Table, root: Path, cal: Calibration, depth_dir, gripper: Gripper, use_table: bool,
                   problems: Problems, progress: bool) -> tuple[GraspTargets, int]:
    """Robot poses of every row of ``table``, image by image (each image's depth read once)."""
    from ..datasets.progress import track

    ids = table.column("image_id").to_pylist()
    images = table.column("image").to_pylist()
    depths = table.column("depth").to_pylist() if "depth" in table.column_names else [None] * len(ids)
    params = np.column_stack([table.column(k).to_numpy() for k in ("x", "y", "theta", "h", "w")])
    order = {}
    for i, k in enumerate(ids):
        order.setdefault(k, []).append(i)
    parts = [None] * len(ids)
    for image_id, rows in track(order.items(), "robot poses", "img", enabled=progress):
        depth = _depth_for(images[rows[0]], depths[rows[0]], root, depth_dir)
        if depth is None and not use_table:
            problems.add(image_id, "no depth image", kind="images without depth")
        t = grasp_targets(params[rows], cal, depth, gripper=gripper)
        if depth is None and not use_table:
            t.reason[t.reason == "ok"] = "no_depth"
        for j, r in enumerate(rows):
            parts[r] = (t.T_grasp[j], t.T_pregrasp[j], t.opening[j], t.reason[j])
    targets = GraspTargets(np.stack([p[0] for p in parts]), np.stack([p[1] for p in parts]),
                           np.array([p[2] for p in parts]), np.array([p[3] for p in parts]))
    return targets, len(order)


def _with_feasibility(table: pa.Table, result) -> pa.Table:
    """The label rows with the check's columns (joinable on ``image_id`` and ``rect_index``)."""
    cols = {
        "feasible": result.feasible, "reason": result.reason, "position_error": result.position_error,
        "rotation_error": result.rotation_error, "iterations": result.iterations,
        "min_manipulability": result.min_manipulability, "tracking_error": result.tracking_error,
        "duration": result.duration, "opening_m": result.opening, "grasp_x": result.grasp_position[:, 0],
        "grasp_y": result.grasp_position[:, 1], "grasp_z": result.grasp_position[:, 2],
        "q_grasp": [list(q) for q in result.q_grasp], "q_pregrasp": [list(q) for q in result.q_pregrasp],
        "collision": result.collision, "fk_error": result.fk_error,
    }
    feas = table.select([c for c in table.column_names if c not in cols])
    for k, v in cols.items():
        feas = feas.append_column(k, pa.array(v))
    return feas


def _export_feasible(dst: Path, root: Path, table: pa.Table, feasible: np.ndarray, depth_dir, problems) -> Path:
    """The feasible labels as a complete Cornell tree (images, labels, depth), for the field's trainers."""
    kept = table.filter(pa.array(feasible))
    write_cornell_tree(dst, table_to_samples(kept, root=root), source="feasible", depth_dir=depth_dir,
                       problems=problems)
    return dst


def _trajectory_section(figs: Path, result, arm: DHArm) -> str:
    """The joint angles and rates of one trajectory, as a figure and the paper's Table 5; HTML."""
    import matplotlib.pyplot as plt

    if result.trajectory is None or not len(result.trajectory_rows):
        return "<p>No trajectory reached resolved-rate control.</p>"
    ok_rows = np.flatnonzero(result.feasible[result.trajectory_rows])
    k = int(ok_rows[0]) if len(ok_rows) else 0
    tr = result.trajectory
    end = int(np.searchsorted(tr.t, tr.duration[k] + 0.2)) + 1
    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    names = arm.short_names
    for j in range(arm.n):
        axes[0].plot(tr.t[:end], tr.q[k, :end, j], label=names[j])
        axes[1].plot(tr.t[:end], tr.qdot[k, :end, j])
    axes[0].set_ylabel("joint angle (rad)")
    axes[1].set_ylabel("joint rate (rad/s)")
    axes[1].set_xlabel("time (s)")
    axes[0].legend(ncol=arm.n, fontsize=7, loc="upper center")
    axes[0].set_title("Resolved-rate control: neutral -> pre-grasp -> grasp")
    fig.tight_layout()
    fig.savefig(figs / "trajectory.png", dpi=110)
    plt.close(fig)
    table_rows = tr.table(k)[: end : max(1, end // 8)]
    cells = "".join("<tr>" + "".join(f"<td>{v:.4f}</td>" for v in r[: arm.n + 1]) + "</tr>" for r in table_rows)
    return ('<img src="figures/trajectory.png"><h3>Joint angles (the paper\'s Table 5)</h3>'
            "<table><tr><th>t (s)</th>" + "".join(f"<th>&theta;{j + 1}</th>" for j in range(arm.n)) + "</tr>"
            + cells + "</table>")


def _overlays(figs: Path, result, table: pa.Table, root: Path, n_overlays: int) -> list[str]:
    """The first images with their labels drawn, feasible green and infeasible red; HTML figures."""
    from ..datasets.drawing import RectangleStyle, draw_rectangles

    corners = table_corners(table)
    ids = table.column("image_id").to_pylist()
    images = table.column("image").to_pylist()
    shown = []
    for image_id in sorted(set(ids))[:n_overlays]:
        idx = [i for i, k in enumerate(ids) if k == image_id]
        try:
            img = read_rgb(root / images[idx[0]])
        except InputError:
            continue
        good = [i for i in idx if result.feasible[i]]
        bad = [i for i in idx if not result.feasible[i]]
        if bad:
            img = draw_rectangles(img, corners[bad], RectangleStyle((220, 30, 30), (220, 30, 30), 2), antialias=True)
        if good:
            img = draw_rectangles(img, corners[good], RectangleStyle((30, 200, 60), (30, 200, 60), 2), antialias=True)
        write_rgb(figs / f"{image_id}_check.png", img)
        why = ", ".join(sorted({result.reason[i] for i in bad})) or "all feasible"
        shown.append(f'<figure><img src="figures/{image_id}_check.png" width="320"><figcaption>'
                     f"{html.escape(image_id)}: {len(good)}/{len(idx)} feasible ({html.escape(why)})</figcaption></figure>")
    return shown


def _write_report(out: Path, summary: dict, result, table: pa.Table, root: Path, n_overlays: int, arm: DHArm) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figs = out / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    reasons = summary["reasons"]
    fig, ax = plt.subplots(figsize=(6, 3))
    ax.barh(list(reasons), list(reasons.values()), color=["#2a9d3f" if r == "ok" else "#c0392b" for r in reasons])
    ax.set_xlabel("labels")
    ax.set_title("Feasibility: reasons")
    fig.tight_layout()
    fig.savefig(figs / "reasons.png", dpi=110)
    plt.close(fig)
    traj_html = _trajectory_section(figs, result, arm)
    shown = _overlays(figs, result, table, root, n_overlays)
    rows = "".join(f"<tr><td>{html.escape(r)}</td><td>{n}</td><td>{n / summary['labels']:.1%}</td></tr>"
                   for r, n in reasons.items())
    page = f"""<!doctype html><meta charset="utf-8"><title>pix2grasp feasibility</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:auto}}table{{border-collapse:collapse}}
td,th{{border:1px solid #ccc;padding:3px 8px;text-align:right}}figure{{display:inline-block;margin:4px;font-size:12px}}</style>
<h1>Feasibility on the simulated Baxter (left arm)</h1>
<p>{summary['labels']} labels on {summary['images']} images: <b>{summary['feasible']} feasible
({summary['feasible_share']:.1%})</b>. IK (N-R, pseudo-inverse) to pre-grasp and grasp, then resolved-rate control
from neutral; {"replayed on pybullet" if summary['replay'] else "no pybullet replay"};
{summary['labels_per_second']:.0f} labels/s.</p>
<table><tr><th>reason</th><th>labels</th><th>share</th></tr>{rows}</table>
<img src="figures/reasons.png">
<h2>One trajectory</h2>{traj_html}
<h2>Labels: feasible green, infeasible red</h2>{''.join(shown)}
<p>Data: <a href="feasibility.parquet">feasibility.parquet</a>; feasible labels only: <a href="feasible/">feasible/</a>.</p>
"""
    write_text_atomic(out / "report.html", page)
    return out / "report.html"
