"""The whole pipeline on the built-in synthetic default, end to end, with one page that shows it.

scenes (``anukul`` camera, all categories) -> pairs (object-wise split) ->
a small Pix2Pix trained on the CPU -> ``annotate`` on the held-out objects
-> ``evaluate`` against their ground truth (beside the geometric baseline)
-> simulated calibration -> feasibility check on the Baxter -> ``index.html``.
"""

from __future__ import annotations

import html
import json
import shutil
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

__all__ = ["DemoConfig", "run_demo"]


@dataclass
class DemoConfig:
    """Sizes of a demo run. ``quick()`` is the small one."""

    scenes: int = 400
    steps: int = 2000
    save_every: int = 500
    size: int = 128
    crop_size: int = 160
    ngf: int = 16
    ndf: int = 16
    batch_size: int = 4
    workers: int = 2
    seed: int = 0
    #: The scenes' camera (:data:`~pix2grasp.datasets.cameras.CAMERAS`): the paper's, 45 deg over the table.
    camera: str = "anukul"

    @classmethod
    def quick(cls) -> "DemoConfig":
        return cls(scenes=120, steps=300, save_every=100)

    @classmethod
    def tiny(cls) -> "DemoConfig":
        """For the end-to-end test: seconds, not minutes."""
        return cls(scenes=16, steps=6, save_every=3, size=64, crop_size=160, ngf=4, ndf=4, batch_size=2, workers=1)


def _heldout(out: Path) -> tuple[Path, list, dict]:
    """The test split's images (objects held out of training and validation) with their labels and depth.

    Returns the folder, their image ids and the scenes' samples by id.
    """
    import pyarrow.parquet as pq

    from .datasets.cornell import CornellDataset, write_cornell_sample
    from .datasets.files import link_or_copy

    rows = [r for r in pq.read_table(out / "pairs" / "pairs.parquet").to_pylist() if r["split"] == "test"]
    test_ids = sorted({r["image_id"] for r in rows})
    held = out / "heldout"
    by_id = {s.image_id: s for s in CornellDataset(out / "scenes")}
    for image_id in test_ids:
        s = by_id[image_id]
        name = Path(s.image).name
        link_or_copy(s.image_path, held / name)
        if s.depth:
            link_or_copy(s.root / s.depth, held / f"{image_id}d.tiff")
        write_cornell_sample(held, name, s.positives, s.negatives)
    shutil.copy2(out / "scenes" / "objects.parquet", held / "objects.parquet")
    return held, test_ids, by_id


def _evaluate_demo(out: Path, held: Path, checkpoint, test_ids, by_id, problems) -> dict:
    """Accuracy of the annotations on the held-out images, of Pix2Pix alone, and of the geometric baseline."""
    import pyarrow as pa

    from .annotator.annotate import write_baseline
    from .datasets.convert import evaluate, evaluation_sheet
    from .datasets.images import write_rgb
    from .datasets.tables import read_table
    from .generators.pix2pix.config import TrainConfig
    from .generators.pix2pix.training import load_checkpoint

    table = read_table(out / "annotate" / "annotations.parquet")
    result, breakdown = evaluate(table, held, problems=problems)
    write_rgb(out / "mistakes.png", evaluation_sheet(table, held, result, limit=24, problems=problems))
    # Pix2Pix alone: images whose label fell back to the geometric baseline count as rejected (wrong).
    own = table.filter(pa.array(np.array(table.column("source").to_pylist()) == "pix2pix"))
    alone, alone_break = evaluate(own, held, problems=problems)
    base_dir = out / "baseline"
    config = TrainConfig.from_dict(load_checkpoint(checkpoint)["config"])
    write_baseline([by_id[i].image_path for i in test_ids], base_dir, plate=config.median_plate_px)
    base, base_break = evaluate(base_dir, held, problems=problems)
    return {"accuracy": result.accuracy, "images": result.images, "correct": result.n_correct,
            "missing": result.missing, "by_category": breakdown.get("category", {}),
            "pix2pix_accuracy": alone.accuracy, "pix2pix_by_category": alone_break.get("category", {}),
            "baseline_accuracy": base.accuracy, "baseline_by_category": base_break.get("category", {})}


def run_demo(out, config: DemoConfig | None = None, checkpoint=None, progress: bool = True, echo=print) -> dict:
    """Run the pipeline and write ``OUT/index.html``.

    Parameters
    ----------
    out : str or Path
    config : DemoConfig, optional
    checkpoint : str or Path, optional
        A trained model: skips training.
    echo : callable
        Receives one line per finished stage.

    Returns
    -------
    summary : dict
        Per stage: its numbers and ``seconds``.

    Raises
    ------
    InputError
        ``out`` holds a demo of other sizes or another ``checkpoint`` (``OUT/demo.json``, written first): each
        stage resumes from the files it finds, so only a run of the same sizes may continue there.
    """
    from .annotator.annotate import annotate
    from .annotator.scoring import grasp_scores
    from .calibration.camera import calibrate_camera
    from .datasets.files import claim_folder
    from .datasets.problems import InputError, Problems
    from .generators.pix2pix.config import TrainConfig
    from .generators.pix2pix.pairs import make_pairs
    from .generators.pix2pix.training import train
    from .generators.scenes.render import generate_scenes
    from .robot_check.report import check_labels

    cfg = config or DemoConfig()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    # Every stage resumes from what OUT holds: a demo of other sizes there would lend this one its model, trained on
    # other scenes, whose split may have put this one's held-out objects in its training.
    sizes = {k: v for k, v in asdict(cfg).items() if k != "workers"}  # the workers change no file
    claim_folder(out / "demo.json", {**sizes, "checkpoint": str(Path(checkpoint).resolve()) if checkpoint else None},
                 "a demo")
    quiet = Problems(echo=None)
    stages: dict = {}

    def stage(name, fn):
        t0 = time.perf_counter()
        result = fn()
        result["seconds"] = time.perf_counter() - t0
        stages[name] = result
        echo(f"[{name}] done in {result['seconds']:.0f} s")
        return result

    stage("scenes", lambda: generate_scenes(out / "scenes", cfg.scenes, seed=cfg.seed, camera=cfg.camera,
                                            workers=cfg.workers, preview=True, progress=progress))
    pairs = stage("pairs", lambda: make_pairs(out / "scenes", out / "pairs", size=cfg.size, crop="object",
                                              crop_size=cfg.crop_size, split="object", val_fraction=0.15,
                                              test_fraction=0.15, seed=cfg.seed, problems=quiet,
                                              workers=cfg.workers, progress=progress))
    if checkpoint is None:
        # No zoom and the span limit on the whole mask: train's defaults since 2026-12-25, chosen on real photos, not
        # on these scenes, where the README's demo figures were measured without them.
        tcfg = TrainConfig(steps=cfg.steps, save_every=cfg.save_every, patch=70, ngf=cfg.ngf, ndf=cfg.ndf,
                           batch_size=cfg.batch_size, val_images=64, seed=cfg.seed, refine="fixed", zoom=0.0,
                           top_span=False)
        stage("train", lambda: train(out / "pairs", out / "run", tcfg, device="auto", resume=True,
                                     score_fn=grasp_scores, progress=progress))
        checkpoint = out / "run" / "best.pt"
    held, test_ids, by_id = _heldout(out)
    # Translated labels go where the model's training labels stayed right (the pairs measured it): the whole mask's
    # centroid for the anukul camera, whose labels sit at mid-height; there the top cost the demo's regular objects
    # 95.0 -> 35.0 % (measured on 2026-12-22).
    ann = stage("annotate", lambda: annotate(checkpoint, held, out / "annotate", samples=1, views=8, overlays=True,
                                             fallback="geometric", problems=quiet, progress=progress))

    stage("evaluate", lambda: _evaluate_demo(out, held, checkpoint, test_ids, by_id, quiet))

    stage("calibrate", lambda: calibrate_camera(out / "calib.json", simulate=True, count=40, noise=0.001,
                                                seed=cfg.seed))
    def _check():
        try:
            return check_labels(out / "annotate" / "annotations.parquet", out / "check", out / "calib.json",
                                depth_dir=held, problems=quiet, progress=progress)
        except InputError as err:  # a model that labelled nothing leaves nothing to check
            return {"labels": 0, "images": 0, "feasible": 0, "feasible_share": 0.0, "reasons": {}, "note": str(err)}

    stage("check", _check)
    n_geo = sum(1 for r in _annotation_rows(out) if r["status"] == "ok" and r["source"] == "geometric")
    summary = {"stages": stages, "reject_rate": n_geo / max(ann["images"], 1),
               "checkpoint": str(checkpoint), "pairs": pairs["pairs"]}
    _write_index(out, summary)
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    return summary


def _annotation_rows(out: Path) -> list:
    import pyarrow.parquet as pq

    path = out / "annotate" / "annotations.parquet"
    return pq.read_table(path).to_pylist() if path.is_file() else []


def _metrics_plot(out: Path) -> str:
    path = out / "run" / "metrics.parquet"
    if not path.is_file():
        return ""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pyarrow.parquet as pq

    m = pq.read_table(path).to_pydict()
    fig, ax = plt.subplots(1, 2, figsize=(9, 3))
    ax[0].plot(m["step"], m["val_l1"], "o-", label="to the pair's rectangle")
    if "val_l1_nearest" in m:
        ax[0].plot(m["step"], m["val_l1_nearest"], "o-", label="to the nearest positive")
    ax[0].set_title("validation L1")
    ax[0].legend(fontsize=8)
    for k in ("accuracy", "accuracy_refined", "accuracy_raw", "baseline_accuracy"):
        if k in m:
            ax[1].plot(m["step"], m[k], "o-", label=k)
    ax[1].set_title("validation grasp accuracy (held-out objects)")
    ax[1].set_ylim(0, 1)
    ax[1].legend(fontsize=8)
    for a in ax:
        a.set_xlabel("step")
    fig.tight_layout()
    fig.savefig(out / "training.png", dpi=100)
    plt.close(fig)
    sheets = sorted((out / "run" / "samples").glob("step_*.png"))
    last = (f'<p>Validation inputs and what the generator drew at the last save ({sheets[-1].stem}):</p>'
            f'<img src="run/samples/{sheets[-1].name}" width="1024">') if sheets else ""
    return '<img src="training.png">' + last


def _write_index(out: Path, summary: dict) -> None:
    s = summary["stages"]
    ev = s["evaluate"]
    rows = "".join(f"<tr><td>{html.escape(k)}</td><td>{v['images']}</td><td>{v['accuracy']:.1%}</td>"
                   f"<td>{ev['pix2pix_by_category'].get(k, {}).get('accuracy', 0.0):.1%}</td>"
                   f"<td>{ev['baseline_by_category'].get(k, {}).get('accuracy', float('nan')):.1%}</td></tr>"
                   for k, v in ev["by_category"].items())
    times = "".join(f"<tr><td>{k}</td><td>{v['seconds']:.0f} s</td></tr>" for k, v in s.items())
    chk = s["check"]
    cal = s["calibrate"]
    page = f"""<!doctype html><meta charset="utf-8"><title>pix2grasp demo</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:auto}}table{{border-collapse:collapse}}
td,th{{border:1px solid #ccc;padding:3px 8px}}</style>
<h1>pix2grasp demo</h1>
<p>Synthetic scenes (anukul camera) &rarr; Pix2Pix pairs &rarr; training on the CPU &rarr; annotation of held-out
objects &rarr; rectangle metric &rarr; simulated calibration &rarr; feasibility on the Baxter left arm.</p>
<h2>1. Scenes</h2><p>{s['scenes']['images']} images ({', '.join(f'{k} {v}' for k, v in s['scenes']['categories'].items())}).
<a href="scenes/preview.png">Contact sheet</a></p><img src="scenes/preview.png" width="640">
<h2>2. Training</h2><p>Pairs: {', '.join(f'{k} {v}' for k, v in summary['pairs'].items() if v)}.
Checkpoint: {html.escape(summary['checkpoint'])}</p>{_metrics_plot(out)}
<h2>3. Annotation of held-out objects</h2><p>{s['annotate']['images']} images; the generated rectangle was rejected for {summary['reject_rate']:.1%} of them,
which then got the geometric baseline's label (<code>source = geometric</code>).
<a href="annotate/index.html">Review sheet</a></p>
<h2>4. Accuracy (rectangle metric: IoU &gt; 0.25, angle &lt; 30&deg;)</h2>
<p>pix2grasp (Pix2Pix, geometric fallback for rejects) <b>{ev['accuracy']:.1%}</b>; Pix2Pix alone
{ev['pix2pix_accuracy']:.1%}; geometric baseline {ev['baseline_accuracy']:.1%}; on {ev['images']} held-out images.</p>
<table><tr><th>category</th><th>images</th><th>pix2grasp</th><th>Pix2Pix alone</th><th>baseline</th></tr>{rows}</table>
<p>The scored labels, wrong ones first (ground truth green; a label blue where right, red where wrong):</p>
<img src="mistakes.png" width="1024">
<h2>5. Calibration</h2><p>40 simulated observations, 1 mm noise: RMS {cal['rms'] * 1000:.2f} mm; camera pose error
{cal['truth_position_error'] * 1000:.2f} mm, {cal['truth_rotation_error_deg']:.3f}&deg;. <a href="calib.json">calib.json</a></p>
<h2>6. Feasibility on the Baxter</h2><p>{chk['feasible']}/{chk['labels']} labels feasible ({chk['feasible_share']:.1%}):
{', '.join(f'{k} {v}' for k, v in chk['reasons'].items())}. <a href="check/report.html">Feasibility report</a></p>
<h2>Time per stage</h2><table>{times}</table>
"""
    (out / "index.html").write_text(page)
