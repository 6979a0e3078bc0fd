"""Ablation of the Pix2Pix recipe on one data set and one budget (issue 4).

Every configuration trains from the same pairs for the same number of steps and the
same batch size, and its *final* checkpoint (not the best one, so that no
selection on the held-out objects flatters it) is scored on every held-out
image (the pairs' ``val`` split, split by object) with the rectangle metric:

* ``v1`` - one generation per image, as the paper did;
* ``v8`` - the generator run on the eight symmetries of the crop, outputs voting;
* ``v1f``, ``v8f`` - the same with marks that have no readable outline read as
  filled patches (``extract_pose(filled=True)``, what ``annotate`` does);

each as ``raw`` (the rectangle as drawn), ``refined`` (median size) and
``pipeline`` (what ``annotate`` writes: regular objects moved to the
centroid), beside the geometric baseline. Images the generator left without a
rectangle count as wrong.

Run:
    python benchmarks/ablate_pix2pix.py --scenes 800 --steps 3000 --out /tmp/ablation
    python benchmarks/ablate_pix2pix.py --dataset CORNELL --folds 'a,b;c;d' --crop-size 200 --out /tmp/real

With ``--folds`` every fold holds out its objects (ids from the dataset's
``z.txt``) and trains on the rest; scores are pooled over all held-out images.
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from pix2grasp.annotator.scoring import grasp_scores
from pix2grasp.generators.pix2pix.config import PAPER, TrainConfig
from pix2grasp.generators.pix2pix.pairs import PairData
from pix2grasp.generators.pix2pix.tensors import to_tensor
from pix2grasp.generators.pix2pix.training import build_models, generate_view, load_checkpoint, train
from pix2grasp.generators.pix2pix.views import VIEWS, first_views

# The layer-head recipe the ablation grew up to, spelled out so that changing the default does not move it.
BASE = dict(head="layer", mask_channel=True, edge_weight=10.0, best_of=6, lambda_l1=1000.0)
CONFIGS = {
    "paper": dict(PAPER),
    "layer": dict(head="layer", mask_channel=False, edge_weight=0.0, best_of=0, lambda_l1=100.0),
    "layer+mask": dict(head="layer", mask_channel=True, edge_weight=0.0, best_of=0, lambda_l1=100.0),
    "layer+mask+edge": dict(head="layer", mask_channel=True, edge_weight=10.0, best_of=0, lambda_l1=100.0),
    "+best-of": dict(head="layer", mask_channel=True, edge_weight=10.0, best_of=6, lambda_l1=100.0),
    "+L1x1000": dict(BASE),
    "+L1x1000 lsgan": dict(BASE, gan_mode="lsgan"),
    "+L1x1000 smooth": dict(BASE, label_smoothing=0.1),
    "+L1x1000 ngf32": dict(BASE, ngf=32),
    "+rotate": dict(BASE, rotate=True),
    "+region": dict(BASE, head="region"),
    "+region ngf32": dict(BASE, head="region", ngf=32),
    "+region ngf32 edge3": dict(BASE, head="region", ngf=32, edge_weight=3.0),
}

# Tag -> (views voting, filled marks read).
SCORINGS = {"v1": (1, False), "v8": (8, False), "v1f": (1, True), "v8f": (8, True)}


def final_outputs(run: Path, pairs: Path):
    """``run/latest.pt`` on the eight views of every val image, turned back.

    Returns
    -------
    fake : ndarray, shape (N, 8, S, S, 3), uint8
        View 0 (the crop as it is) first, so ``fake[:, :1]`` is one plain generation.
    val, index, cfg
        What :func:`~pix2grasp.annotator.scoring.grasp_scores` needs with it.
    """
    state = load_checkpoint(run / "latest.pt")
    cfg = TrainConfig.from_dict(state["config"])
    G, _ = build_models(cfg, "cpu")
    G.load_state_dict(state["generator"])
    G.eval()
    val = PairData(pairs, "val")
    index = val.first_per_image()
    a = to_tensor(val.inputs(index, cfg.mask_channel, cfg.depth_channel))
    with torch.no_grad():
        fake = np.stack([generate_view(G, a, k) for k in first_views(VIEWS)], axis=1)
    return fake, val, index, cfg


def refold(pairs: Path, out: Path, val_objects: set) -> Path:
    """A copy of ``pairs`` (images linked, not copied) whose ``val`` split is exactly ``val_objects``."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pq.read_table(pairs / "pairs.parquet")
    split = pa.array(["val" if o in val_objects else "train" for o in table.column("object_id").to_pylist()])
    table = table.set_column(table.column_names.index("split"), "split", split)
    out.mkdir(parents=True, exist_ok=True)
    for sub in ("train", "val", "test", "masks"):
        if (pairs / sub).exists() and not (out / sub).exists():
            (out / sub).symlink_to((pairs / sub).resolve())
    pq.write_table(table.replace_schema_metadata(table.schema.metadata), out / "pairs.parquet")
    return out


def pooled(rows: list) -> dict:
    """Accuracies of several folds pooled over their images."""
    n = sum(r["images"] for r in rows)
    keys = [k for k in rows[0] if isinstance(rows[0][k], float)]
    return {"images": n, **{k: sum(r[k] * r["images"] for r in rows) / n for k in keys}}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--scenes", type=int, default=800, help="Synthetic scenes to make when --dataset is not given.")
    ap.add_argument("--scene-seed", type=int, default=7)
    ap.add_argument("--dataset", type=Path, help="A Cornell-format dataset instead of synthetic scenes.")
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--batch-size", type=int, default=4)
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--crop-size", type=int, default=160)
    ap.add_argument("--ngf", type=int, default=16)
    ap.add_argument("--val-fraction", type=float, default=0.1)
    ap.add_argument("--configs", nargs="*", default=list(CONFIGS))
    ap.add_argument("--folds", help="Object ids held out per fold, e.g. 'a,b;c;d,e' (with --dataset): each fold "
                                    "trains on the other objects; results are pooled over all held-out images.")
    args = ap.parse_args()
    torch.set_num_threads(2)
    from pix2grasp.generators.pix2pix.pairs import make_pairs
    from pix2grasp.generators.scenes.render import generate_scenes

    args.out.mkdir(parents=True, exist_ok=True)
    pairs = args.out / "pairs"
    if not (pairs / "pairs.parquet").is_file():
        data = args.dataset
        if data is None:
            data = args.out / "scenes"
            generate_scenes(data, args.scenes, seed=args.scene_seed, camera="anukul", workers=2, progress=False)
        s = make_pairs(data, pairs, size=args.size, crop="object", crop_size=args.crop_size, split="object",
                       val_fraction=0.0 if args.folds else args.val_fraction, seed=0, progress=False)
        print("pairs:", s["pairs"], flush=True)
    folds = [pairs] if not args.folds else [
        refold(pairs, args.out / f"pairs_fold{i}", set(group.split(","))) for i, group in enumerate(args.folds.split(";"))]
    results_path = args.out / "results.jsonl"
    for name in args.configs:
        row = {"config": name, "steps": args.steps, "train_seconds": 0.0}
        scored = {tag: [] for tag in SCORINGS}
        for i, fold in enumerate(folds):
            overrides = dict(CONFIGS[name])
            # No zoom: the README's table was measured before it became train's default (2026-12-25).
            cfg = TrainConfig(steps=args.steps, save_every=max(args.steps // 3, 1), patch=70,
                              ngf=overrides.pop("ngf", args.ngf), ndf=16, batch_size=args.batch_size,
                              val_images=10_000, members=1, zoom=0.0, **overrides)
            run = args.out / ("run_" + name.replace("+", "").replace(" ", "_") + (f"_fold{i}" if args.folds else ""))
            t0 = time.perf_counter()
            train(fold, run, cfg, device="cpu", resume=True, score_fn=grasp_scores, progress=False)
            row["train_seconds"] += round(time.perf_counter() - t0, 1)
            fake, val, index, run_cfg = final_outputs(run, fold)
            for tag, (views, filled) in SCORINGS.items():
                scored[tag].append(grasp_scores(fake[:, :views], val, index, run_cfg, filled=filled))
        for tag, per_fold in scored.items():
            s = pooled(per_fold)
            row.update({f"{tag}_{k}": s[k] for k in ("accuracy_raw", "accuracy_refined", "accuracy", "reject_rate")})
            row["baseline"] = s["baseline_accuracy"]
            row["images"] = s["images"]
        with results_path.open("a") as f:
            f.write(json.dumps(row) + "\n")
        print(f"{name:18s} {row['train_seconds']:5.0f} s  " + " | ".join(
            f"{tag}: {row[tag + '_accuracy']:.3f} (raw {row[tag + '_accuracy_raw']:.3f}, reject {row[tag + '_reject_rate']:.3f})"
            for tag in SCORINGS) + f" | baseline {row['baseline']:.3f} ({row['images']} images)",
              flush=True)


if __name__ == "__main__":
    main()
