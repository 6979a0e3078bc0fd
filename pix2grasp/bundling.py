"""``make model``: the generator bundled with the package, made by one seeded recipe.

The recipe (:data:`BUNDLE_RECIPE`): synthetic scenes seen by the ``cornell``
camera, with the ``photo`` look of real Cornell frames, are made and paired;
one generator with ``train``'s default recipe (one member, not three: the
file stays under 10 MB; the schedule lengths are the recipe's own) is pre-trained on them, then
fine-tuned (``init``: weights only, a new optimiser and schedule) on the
pairs of a real Cornell folder, and its final weights are exported in fp16
with their provenance
(:func:`~pix2grasp.generators.pix2pix.bundle.export_generator`). Like every
model of ``train``'s defaults it labels with the sizes it draws
(``refine='none'``). Only the weights go into the package, never the images.
"""

from __future__ import annotations

import time
from dataclasses import asdict, replace
from pathlib import Path

__all__ = ["BUNDLE_RECIPE", "make_bundled_model"]

#: Sizes of the bundled model's recipe: the scenes and steps of both stages, and the pairs' crop.
BUNDLE_RECIPE = dict(scenes=400, scene_seed=11, look="photo", pretrain_steps=1500, steps=2000, crop_size=200, size=128)


def make_bundled_model(real, work, out=None, *, seed: int = 0, progress: bool = True, echo=print,
                       **recipe) -> Path:
    """Make the bundled generator from synthetic scenes and a real Cornell folder.

    Parameters
    ----------
    real : str or Path
        A Cornell folder (``pcdXXXXr.png`` with ``cpos``/``cneg``): the real photos.
    work : str or Path
        Scratch folder for the scenes, pairs and runs; a rerun resumes.
    out : str or Path, optional
        The exported file; default the package's ``BUNDLED_MODEL``.
    seed : int
        Seed of both trainings.
    **recipe
        Overrides of :data:`BUNDLE_RECIPE` (``steps=10`` for a test).

    Returns
    -------
    out : Path
    """
    from .annotator.scoring import grasp_scores
    from .datasets.images import list_images
    from .generators.pix2pix.bundle import BUNDLED_MODEL, export_generator
    from .generators.pix2pix.config import TrainConfig
    from .generators.pix2pix.pairs import make_pairs
    from .generators.pix2pix.training import load_checkpoint, train
    from .generators.scenes.render import generate_scenes

    r = {**BUNDLE_RECIPE, **recipe}
    work, out = Path(work), Path(out or BUNDLED_MODEL)
    t0 = time.perf_counter()
    pairs_kw = dict(size=r["size"], crop="object", crop_size=r["crop_size"], seed=0, progress=progress)
    scenes = work / "scenes"
    if not (scenes / "objects.parquet").is_file():
        generate_scenes(scenes, r["scenes"], seed=r["scene_seed"], camera="cornell", workers=2, look=r["look"],
                        progress=progress)
    for src, dst, split in ((scenes, work / "scene_pairs", "object"), (Path(real), work / "real_pairs", "image")):
        if not (dst / "pairs.parquet").is_file():
            make_pairs(src, dst, split=split, val_fraction=0.1, **pairs_kw)
    echo(f"scenes and pairs: {time.perf_counter() - t0:.0f} s")
    cfg = TrainConfig(seed=seed, members=1)  # the bundled model is one generator: three would pass 10 MB
    train(work / "scene_pairs", work / "pretrain", replace(cfg, steps=r["pretrain_steps"]), device="cpu",
          resume=True, score_fn=grasp_scores, progress=progress)
    echo(f"pre-trained on {r['scenes']} scenes: {time.perf_counter() - t0:.0f} s")
    tuned = replace(cfg, steps=r["steps"], init=str(work / "pretrain" / "latest.pt"))
    train(work / "real_pairs", work / "finetune", tuned, device="cpu", resume=True, score_fn=grasp_scores,
          progress=progress)
    echo(f"fine-tuned on {real}: {time.perf_counter() - t0:.0f} s")
    recipe_fields = {k: v for k, v in asdict(tuned).items()
                     if k not in ("style", "median_h", "median_w", "init", "size", "crop", "crop_size")}
    provenance = {
        "data": f"{r['scenes']} synthetic 'cornell'-camera scenes (seed {r['scene_seed']}, look {r['look']!r}), then "
                f"{len(list_images(real))} real Cornell images ({Path(real).resolve().name})",
        "steps": f"{r['pretrain_steps']} pre-training + {r['steps']} fine-tuning, final weights",
        "recipe": f"train {recipe_fields}; pairs: object crops of {r['crop_size']} px at {r['size']} px",
        "command": "make model",
        "train_seconds": round(sum(float(load_checkpoint(run / "latest.pt")["metrics"].get("seconds", 0))
                                   for run in (work / "pretrain", work / "finetune"))),
    }
    return export_generator(work / "finetune" / "latest.pt", out, provenance=provenance)


def main(argv=None) -> None:
    """``python -m pix2grasp.bundling CORNELL [--work DIR] [--out FILE]`` (what ``make model`` runs)."""
    import argparse

    ap = argparse.ArgumentParser(prog="python -m pix2grasp.bundling", description=make_bundled_model.__doc__.split("\n")[0])
    ap.add_argument("real", help="A Cornell folder of real photos with their labels.")
    ap.add_argument("--work", default="model-work", help="Scratch folder (a rerun resumes).")
    ap.add_argument("--out", default=None, help="The exported file (default: the package's bundled model).")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    out = make_bundled_model(args.real, args.work, args.out, seed=args.seed)
    print(f"wrote {out} ({out.stat().st_size / 1e6:.1f} MB); `pix2grasp info {out}` says what it is")


if __name__ == "__main__":
    main()
