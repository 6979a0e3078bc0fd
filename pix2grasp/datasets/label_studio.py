"""Label Studio: auto-labels out as predictions to review, reviewed labels back as a Cornell tree.

`Label Studio <https://labelstud.io>`_ keeps a rotated rectangle as
``x, y, width, height`` in percent of the image (``x`` and ``width`` of its
width, ``y`` and ``height`` of its height), anchored at the rectangle's
top-left corner *before* rotation, and ``rotation`` in degrees clockwise on
screen about that corner. pix2grasp maps

* ``width`` to the opening ``w`` (the edge p0 -> p1, along which the jaws close),
* ``height`` to the plate size ``h`` (the jaws are the rectangle's short
  sides as Label Studio draws it, p1 -> p2 and p3 -> p0),
* the anchor to corner p0 and ``rotation`` to ``theta`` in degrees (y-down
  pixels turn clockwise on screen for a positive angle, as Label Studio does).

So ``p0 = (x W, y H) / 100``, ``p1 = p0 + w u``, ``p2 = p1 + h v``,
``p3 = p0 + h v`` with ``u = (cos r, sin r)``, ``v = (-sin r, cos r)``. The
mapping is exact both ways; a rectangle drawn at any rotation reads back to
the same four corners (``theta`` wrapped to [-pi/2, pi/2) may start the
corners at p2 instead of p0: the same rectangle).

Files: :func:`write_review_project` writes ``tasks.json`` (one task per
image, its candidates as one prediction, best first, each region with its
score) and ``config.xml`` (a rotatable ``RectangleLabels`` with ``grasp``
and ``not a grasp``); :func:`read_review_export` reads Label Studio's JSON
export of that project into a Cornell tree whose ``labels.parquet`` records
each rectangle's ``review``:

==========  ==============================================================
accepted    a prediction kept as it was
edited      a prediction moved, turned or resized (the person's geometry)
added       drawn by the person
rejected    a prediction deleted, or relabelled ``not a grasp``: a grasp a
            person turned down is a negative (``cneg.txt``)
==========  ==============================================================

``prediction`` names the candidate (its ``rect_index`` in the annotation
table) a rectangle came from, and ``centre_shift_px`` / ``angle_change_deg``
say how far an edit moved it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import quote

import numpy as np
import pyarrow as pa

from .cornell import GraspSample
from .files import write_text_atomic
from .geometry import angle_difference, corners_to_params, params_to_corners
from .problems import InputError, Problems
from .tables import read_table, write_table
from .trees import write_cornell_tree

__all__ = [
    "LABEL_CONFIG",
    "GRASP",
    "NOT_A_GRASP",
    "REVIEWS",
    "params_to_label_studio",
    "label_studio_to_corners",
    "write_review_project",
    "read_review_export",
    "review_summary",
]

GRASP, NOT_A_GRASP = "grasp", "not a grasp"
REVIEWS = ("accepted", "edited", "added", "rejected")
FROM_NAME, TO_NAME = "grasp", "image"
_REGION_PREFIX = "p2g_"

LABEL_CONFIG = f"""<View>
  <Header value="Grasp rectangles: the long sides are the opening the jaws close across (w); the short
  sides are the jaws (plates, h). Keep, move, turn or delete each suggestion; relabel a bad one
  'not a grasp'; draw missing ones."/>
  <Image name="{TO_NAME}" value="$image" zoom="true" zoomControl="true" rotateControl="false"/>
  <RectangleLabels name="{FROM_NAME}" toName="{TO_NAME}" canRotate="true" strokeWidth="2" opacity="0.25">
    <Label value="{GRASP}" background="#f5d90a" hint="a grasp: width = opening, height = jaw size"/>
    <Label value="{NOT_A_GRASP}" background="#d62728" hint="a rectangle the gripper must not use"/>
  </RectangleLabels>
</View>
"""


def params_to_label_studio(params, width: int, height: int) -> np.ndarray:
    """Rectangles ``(x, y, theta, h, w)`` (N, 5) to Label Studio values ``x, y, width, height, rotation``.

    Parameters
    ----------
    params : array_like, shape (N, 5)
        Centre (px), angle (rad, y-down), plate size and opening (px).
    width, height : int
        Image size, px.

    Returns
    -------
    values : ndarray, shape (N, 5), float64
        ``x, y`` of corner p0 and ``width, height`` in percent of the image;
        ``rotation`` in degrees, [0, 360).

    Examples
    --------
    >>> params_to_label_studio([[50, 40, 0, 10, 20]], 100, 80).round(3).tolist()
    [[40.0, 43.75, 20.0, 12.5, 0.0]]
    """
    p = np.asarray(params, dtype=np.float64).reshape(-1, 5)
    p0 = params_to_corners(p)[:, 0] if len(p) else np.zeros((0, 2))
    size = np.array([width, height], dtype=np.float64)
    return np.column_stack([100 * p0 / size, 100 * p[:, 4] / width, 100 * p[:, 3] / height,
                            np.degrees(p[:, 2]) % 360.0])


def label_studio_to_corners(values, width: int, height: int) -> np.ndarray:
    """Label Studio values ``x, y, width, height, rotation`` (N, 5) to corners (N, 4, 2) in Cornell order.

    Parameters
    ----------
    values : array_like, shape (N, 5)
        Percent of the image, and degrees clockwise on screen.
    width, height : int
        Image size, px.

    Returns
    -------
    corners : ndarray, shape (N, 4, 2), float64
        Pixels; p0 is the anchor, p0 -> p1 the opening (Label Studio's width).

    Examples
    --------
    >>> label_studio_to_corners([[40, 43.75, 20, 12.5, 0]], 100, 80).tolist()
    [[[40.0, 35.0], [60.0, 35.0], [60.0, 45.0], [40.0, 45.0]]]
    """
    v = np.asarray(values, dtype=np.float64).reshape(-1, 5)
    p0 = v[:, :2] * [width, height] / 100.0
    w, h = v[:, 2] * width / 100.0, v[:, 3] * height / 100.0
    r = np.radians(v[:, 4])
    u = np.stack([np.cos(r), np.sin(r)], axis=1)
    n = np.stack([-np.sin(r), np.cos(r)], axis=1)
    p1 = p0 + w[:, None] * u
    return np.stack([p0, p1, p1 + h[:, None] * n, p0 + h[:, None] * n], axis=1)


def _image_size(path: Path) -> tuple[int, int]:
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            return im.size
    except (OSError, UnidentifiedImageError) as err:
        raise InputError(path, f"cannot read the image's size ({err.__class__.__name__})") from None


def _image_url(root: Path, rel: str, image_root: str | None, local_files_root: Path | None) -> str:
    if image_root:
        return f"{image_root.rstrip('/')}/{quote(rel)}"
    base = local_files_root if local_files_root is not None else root.resolve().parent
    path = (root / rel).resolve().relative_to(base.resolve())
    return f"/data/local-files/?d={quote(path.as_posix())}"


def write_review_project(table, out, image_root: str | None = None, local_files_root=None,
                         problems: Problems | None = None) -> dict:
    """Write a Label Studio project to review a table of auto-labels: ``tasks.json`` and ``config.xml``.

    Parameters
    ----------
    table : pyarrow.Table
        Rows of rectangles (``annotate``'s table, or any rectangle table);
        rows whose ``status`` is not ``ok`` are not suggestions. The
        table's ``root`` metadata says where the images are.
    out : str or Path
        Folder for ``tasks.json``, ``config.xml`` and ``serving.txt``.
    image_root : str, optional
        URL the images are served under (``<image_root>/<image path>``).
        Without it, tasks point at Label Studio's local-files storage
        (``/data/local-files/?d=...``) rooted at ``local_files_root``.
    local_files_root : str or Path, optional
        The folder Label Studio serves local files from
        (``LABEL_STUDIO_LOCAL_FILES_DOCUMENT_ROOT``); default the folder
        above the images' root (Label Studio wants its storage, the images'
        root, to be a subfolder of it).

    Returns
    -------
    summary : dict
        ``tasks``, ``predictions`` (regions), ``tasks_json``, ``config``, ``serving``.
    """
    problems = problems if problems is not None else Problems()
    out = Path(out)
    meta = {k.decode(): v.decode() for k, v in (table.schema.metadata or {}).items()}
    root = Path(meta.get("root") or ".")
    local_root = Path(local_files_root) if local_files_root is not None else None
    rows = table.to_pylist()
    by_image: dict[str, list[dict]] = {}
    for r in rows:
        by_image.setdefault(r["image_id"], []).append(r)
    tasks, n_regions = [], 0
    for image_id, rs in by_image.items():
        rel = rs[0]["image"]
        try:
            width, height = _image_size(root / rel)
        except InputError as err:
            problems.add_error(err, kind="images not found")
            continue
        ok = [r for r in rs if r.get("status", "ok") == "ok" and r.get("label", "positive") == "positive"]
        ok.sort(key=lambda r: (-(r.get("score") or 0.0), r["rect_index"]))
        params = np.array([[r[k] for k in ("x", "y", "theta", "h", "w")] for r in ok]).reshape(-1, 5)
        values = params_to_label_studio(params, width, height)
        regions = [{
            "id": f"{_REGION_PREFIX}{r['rect_index']}", "from_name": FROM_NAME, "to_name": TO_NAME,
            "type": "rectanglelabels", "original_width": width, "original_height": height, "image_rotation": 0,
            "score": float(r.get("score") or 0.0),
            "value": {"x": v[0], "y": v[1], "width": v[2], "height": v[3], "rotation": v[4],
                      "rectanglelabels": [GRASP]},
        } for r, v in zip(ok, values.tolist())]
        n_regions += len(regions)
        task = {"data": {"image": _image_url(root, rel, image_root, local_root), "pix2grasp_image": rel,
                         "pix2grasp_image_id": image_id, "pix2grasp_root": str(root.resolve()),
                         "pix2grasp_candidates": [{"id": g["id"], "rect_index": r["rect_index"],
                                                   **{k: r[k] for k in ("x", "y", "theta", "h", "w")}}
                                                  for g, r in zip(regions, ok)]}}
        if regions:
            task["predictions"] = [{"model_version": "pix2grasp", "score": regions[0]["score"], "result": regions}]
        tasks.append(task)
    write_text_atomic(out / "tasks.json", json.dumps(tasks, indent=1))
    write_text_atomic(out / "config.xml", LABEL_CONFIG)
    serving = (f"Images are served under {image_root}.\n" if image_root else
               "Start Label Studio with local files served from above the images' folder:\n"
               "  LABEL_STUDIO_LOCAL_FILES_SERVING_ENABLED=true \\\n"
               f"  LABEL_STUDIO_LOCAL_FILES_DOCUMENT_ROOT={(local_root or root.resolve().parent).resolve()} "
               "label-studio start\n"
               f"then, in the project, add a Local Files storage with the path {root.resolve()} "
               "(no sync needed) and import tasks.json.\n")
    write_text_atomic(out / "serving.txt", serving)
    return {"tasks": len(tasks), "predictions": n_regions, "tasks_json": str(out / "tasks.json"),
            "config": str(out / "config.xml"), "serving": str(out / "serving.txt")}


@dataclass
class ReviewedRectangle:
    """One rectangle of a reviewed image: its corners, whether it is a grasp, and how it came to be."""

    corners: np.ndarray
    positive: bool
    review: str
    prediction: int | None
    centre_shift_px: float | None
    angle_change_deg: float | None


def _annotation(task: dict) -> dict | None:
    """The task's last annotation that was not cancelled."""
    done = [a for a in task.get("annotations", []) if not a.get("was_cancelled")]
    return done[-1] if done else None


def _candidate_params(candidate: dict) -> np.ndarray:
    """A task's stored candidate as ``x, y, theta, h, w`` (5,)."""
    return np.array([candidate[k] for k in ("x", "y", "theta", "h", "w")])


def _same_params(p: np.ndarray, q: np.ndarray, atol: float = 1e-6) -> bool:
    """Whether rectangles ``p`` and ``q`` (5,) agree: centre and sizes within ``atol`` px, angle (mod pi) too."""
    return bool(np.abs(p[[0, 1, 3, 4]] - q[[0, 1, 3, 4]]).max() < atol and angle_difference(p[2], q[2]) < atol)


def _review_task(task: dict, annotation: dict, width: int, height: int) -> list[ReviewedRectangle]:
    data = task["data"]
    candidates = {c["id"]: c for c in data.get("pix2grasp_candidates", [])}
    regions = [r for r in annotation.get("result", []) if r.get("type") == "rectanglelabels"]
    out, seen = [], set()
    if regions:
        values = np.array([[r["value"][k] for k in ("x", "y", "width", "height")] + [r["value"].get("rotation", 0.0)]
                           for r in regions], dtype=np.float64)
        corners = label_studio_to_corners(values, width, height)
        params = corners_to_params(corners)
        for r, c, p in zip(regions, corners, params):
            labels = r["value"].get("rectanglelabels") or [GRASP]
            positive = labels[0] != NOT_A_GRASP
            cand = candidates.get(r.get("id"))
            if cand is None:
                # An editor that gave a kept suggestion a new id: the same geometry still names it.
                cand = next((q for cid, q in candidates.items() if cid not in seen and _same_params(p, _candidate_params(q))), None)
                r = {**r, "id": cand["id"]} if cand is not None else r
            if cand is None:
                out.append(ReviewedRectangle(c, positive, "added", None, None, None))
                continue
            seen.add(r["id"])
            q = _candidate_params(cand)
            shift = float(np.hypot(*(p[:2] - q[:2])))
            turn = float(np.degrees(angle_difference(p[2], q[2])))
            review = "rejected" if not positive else ("accepted" if _same_params(p, q) else "edited")
            if review == "accepted":
                c = params_to_corners(q)[0]  # the candidate itself, to the last bit
            out.append(ReviewedRectangle(c, positive, review, int(cand["rect_index"]), shift, turn))
    for cid, cand in candidates.items():
        if cid not in seen:
            q = _candidate_params(cand)
            out.append(ReviewedRectangle(params_to_corners(q)[0], False, "rejected", int(cand["rect_index"]), None, None))
    return out


def read_review_export(export, out, problems: Problems | None = None) -> dict:
    """Read Label Studio's JSON export of a review project into a Cornell tree with ``review`` columns.

    Parameters
    ----------
    export : str or Path
        The export (``Export -> JSON`` in Label Studio, or its API's
        ``/api/projects/<id>/export?exportType=JSON``) of a project made by
        :func:`write_review_project`.
    out : str or Path
        The Cornell tree (see :mod:`pix2grasp.datasets.trees`): grasps to
        ``cpos.txt``, rejected predictions and ``not a grasp`` rectangles to
        ``cneg.txt``; ``labels.parquet`` gains ``review``, ``prediction``,
        ``centre_shift_px`` and ``angle_change_deg``.

    Returns
    -------
    summary : dict
        ``tasks``, ``reviewed`` (tasks with an annotation), ``reviews`` (count per
        review), ``acceptance`` (accepted / predictions), ``table``, ``skipped``.

    Raises
    ------
    InputError
        The file is not JSON, or not a list of Label Studio tasks.
    """
    problems = problems if problems is not None else Problems()
    export = Path(export)
    try:
        tasks = json.loads(export.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise InputError(export, f"not a Label Studio JSON export ({err.__class__.__name__})") from None
    if not isinstance(tasks, list) or not all(isinstance(t, dict) and "data" in t for t in tasks):
        raise InputError(export, "not a Label Studio JSON export (expected a list of tasks with 'data')")
    samples, per_rect = [], []
    for task in tasks:
        data = task["data"]
        if "pix2grasp_image" not in data:
            problems.add(export, f"task {task.get('id')} was not made by pix2grasp (no pix2grasp_image)",
                         kind="foreign tasks")
            continue
        annotation = _annotation(task)
        if annotation is None:
            problems.add(export, f"task {task.get('id')} ({data['pix2grasp_image']}) has no annotation",
                         kind="tasks not reviewed")
            continue
        root = Path(data["pix2grasp_root"])
        try:
            width, height = _image_size(root / data["pix2grasp_image"])
        except InputError as err:
            problems.add_error(err, kind="images not found")
            continue
        rects = _review_task(task, annotation, width, height)
        pos = [r for r in rects if r.positive]
        neg = [r for r in rects if not r.positive]
        samples.append(GraspSample(image_id=data["pix2grasp_image_id"], image=data["pix2grasp_image"], root=root,
                                   positives=np.array([r.corners for r in pos]).reshape(-1, 4, 2),
                                   negatives=np.array([r.corners for r in neg]).reshape(-1, 4, 2)))
        per_rect += pos + neg  # the order samples_to_table writes rows in
    if not samples:
        raise InputError(export, "no reviewed task to read")
    tree = write_cornell_tree(out, samples, source="label-studio", problems=problems)
    table = read_table(tree["table"])
    if table.num_rows != len(per_rect):
        raise InputError(out, f"{len(samples) - tree['images']} reviewed image(s) could not be written (see above)")
    for name, values, kind in (("review", [r.review for r in per_rect], pa.string()),
                               ("prediction", [r.prediction for r in per_rect], pa.int32()),
                               ("centre_shift_px", [r.centre_shift_px for r in per_rect], pa.float64()),
                               ("angle_change_deg", [r.angle_change_deg for r in per_rect], pa.float64())):
        table = table.append_column(name, pa.array(values, kind))
    write_table(tree["table"], table)
    return {"tasks": len(tasks), "reviewed": len(samples), **review_summary(table),
            "table": tree["table"], "skipped": problems.summary()}


def _stats(values) -> dict:
    v = np.asarray([x for x in values if x is not None], dtype=np.float64)
    if not len(v):
        return {"n": 0, "median": float("nan"), "mean": float("nan"), "max": float("nan")}
    return {"n": int(len(v)), "median": float(np.median(v)), "mean": float(v.mean()), "max": float(v.max())}


def review_summary(table) -> dict:
    """What a review did to the suggestions, from a reviewed table's ``review`` columns.

    Parameters
    ----------
    table : pyarrow.Table
        Rows with ``review``, ``centre_shift_px`` and ``angle_change_deg``
        (the ``labels.parquet`` of :func:`read_review_export`).

    Returns
    -------
    summary : dict
        ``reviews`` (count per review), ``acceptance`` (accepted share of
        the suggestions: accepted / (accepted + edited + rejected)), and
        ``edited_centre_shift_px`` / ``edited_angle_change_deg`` (``n``,
        ``median``, ``mean``, ``max`` over the edited rectangles; px, degrees).
    """
    review = table.column("review").to_pylist()
    reviews = {k: review.count(k) for k in REVIEWS}
    suggested = reviews["accepted"] + reviews["edited"] + reviews["rejected"]
    edited = [i for i, r in enumerate(review) if r == "edited"]
    shift, turn = table.column("centre_shift_px").to_pylist(), table.column("angle_change_deg").to_pylist()
    return {"reviews": reviews, "acceptance": reviews["accepted"] / suggested if suggested else float("nan"),
            "edited_centre_shift_px": _stats([shift[i] for i in edited]),
            "edited_angle_change_deg": _stats([turn[i] for i in edited])}
