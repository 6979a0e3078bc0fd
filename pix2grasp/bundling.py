"""``make model``: the generator bundled with the package, made by one seeded recipe.

The recipe (:data:`BUNDLE_RECIPE`) is ``train``'s defaults (one generator,
under 10 MB; BatchNorm's moving-average statistics; training crops enlarged at
random by up to a further quarter, ``zoom`` 0.25: 650 against 640 of 720
held-out images over twelve seeds) on the pairs of a real Cornell folder
without a validation split: every image is learned from, and the final weights
are exported in fp16 with their provenance
(:func:`~pix2grasp.generators.pix2pix.bundle.export_generator`). Its pairs'
object masks are completed by the photos' depth (``pairs``' default since
2026-12-22), so ``annotate`` completes its masks alike where it finds depth.
Like every model of ``train``'s defaults it labels with the sizes it draws
(``refine='none'``), and its span limit judges the object's top where depth
shows one (``top_span``): a regular object with depth moves to its top's
centroid wherever the jaws span that top, and one without depth keeps the
generator's position where the jaws cannot span its whole mask. Only the
weights go into the package, never the images.

``pretrain_steps > 0`` first pre-trains the generator on synthetic scenes seen
by the ``cornell`` camera with the ``photo`` look of real Cornell frames, then
fine-tunes it on the real pairs (``init``: weights only, a new optimiser and
schedule): the bundled model's recipe until 2026-12-17, which the real-photo
benchmark put about 10 points below learning from the real photos alone, and
on ``train``'s defaults of 2026-12-25 17 held-out images of 120 below (1,500
steps; 8 with 300).
"""

from __future__ import annotations

import time
from dataclasses import asdict, replace
from pathlib import Path

__all__ = ["BUNDLE_RECIPE", "bundle_config", "make_bundled_model", "recipe_fields"]

#: The bundled model's recipe: the real pairs' crop and masks (completed by depth), the training steps, and an
#: optional synthetic pre-training (its scenes, their seed and look, its steps; ``pretrain_steps`` 0: none).
BUNDLE_RECIPE = dict(steps=1000, crop_size=200, size=128, depth_mask=True, pretrain_steps=0, scenes=400, scene_seed=11,
                     look="photo")


def bundle_config(seed: int = 0, steps: int = BUNDLE_RECIPE["steps"]):
    """The training options ``make model`` trains the bundled generator with.

    Parameters
    ----------
    seed : int
        Seed of the training.
    steps : int
        Steps of the training on the real pairs (:data:`BUNDLE_RECIPE`'s by default).

    Returns
    -------
    TrainConfig
        ``TrainConfig``'s defaults, ``train``'s, with this seed and these steps.

    Examples
    --------
    >>> bundle_config().zoom
    0.25
    """
    from .generators.pix2pix.config import TrainConfig

    return TrainConfig(seed=seed, steps=steps)


def recipe_fields(cfg) -> dict:
    """The fields of a ``TrainConfig`` that its training recipe sets: not those its pairs set, nor its ``init``.

    Parameters
    ----------
    cfg : TrainConfig

    Returns
    -------
    dict
        Field name to value, in the order of ``TrainConfig``.

    Examples
    --------
    >>> recipe_fields(bundle_config())["members"]
    1
    """
    from .generators.pix2pix.config import PAIRS_FIELDS

    return {k: v for k, v in asdict(cfg).items() if k not in (*PAIRS_FIELDS, "init")}


def make_bundled_model(real, work, out=None, *, seed: int = 0, progress: bool = True, echo=print,
                       **recipe) -> Path:
    """Make the bundled generator from a real Cornell folder (and, when asked, synthetic scenes first).

    Parameters
    ----------
    real : str or Path
        A Cornell folder (``pcdXXXXr.png`` with ``cpos``/``cneg``): the real photos.
    work : str or Path
        Scratch folder for the pairs, runs (and scenes); a rerun resumes.
    out : str or Path, optional
        The exported file; default the package's ``BUNDLED_MODEL``.
    seed : int
        Seed of the training (and of the pre-training).
    **recipe
        Overrides of :data:`BUNDLE_RECIPE` (``steps=10`` for a test; ``pretrain_steps=1500`` for the
        synthetic pre-training).

    Returns
    -------
    out : Path

    Examples
    --------
    >>> make_bundled_model("cornell-sample", "model-work", "model.pt")  # doctest: +SKIP
    """
    from .annotator.scoring import grasp_scores
    from .datasets.images import list_images
    from .generators.pix2pix.bundle import BUNDLED_MODEL, export_generator
    from .generators.pix2pix.pairs import make_pairs
    from .generators.pix2pix.training import load_checkpoint, train
    from .generators.scenes.render import generate_scenes

    r = {**BUNDLE_RECIPE, **recipe}
    work, out = Path(work), Path(out or BUNDLED_MODEL)
    t0 = time.perf_counter()
    pairs_kw = dict(size=r["size"], crop="object", crop_size=r["crop_size"], depth_mask=r["depth_mask"], seed=0,
                    workers=2, progress=progress)
    # A work folder made before depth masks (2026-12-22) holds colour pairs and runs trained on them: not resumed.
    masks = "_depthmask" if r["depth_mask"] else ""
    tuned, runs = bundle_config(seed, r["steps"]), []
    data = f"{len(list_images(real))} real Cornell images ({Path(real).resolve().name}), every one learned from"
    if r["pretrain_steps"]:
        scenes = work / "scenes"
        if not (scenes / "objects.parquet").is_file():
            generate_scenes(scenes, r["scenes"], seed=r["scene_seed"], camera="cornell", workers=2, look=r["look"],
                            progress=progress)
        scene_pairs, pretrained = work / f"scene_pairs{masks}", work / f"pretrain{masks}"
        if not (scene_pairs / "pairs.parquet").is_file():
            make_pairs(scenes, scene_pairs, split="object", val_fraction=0.1, **pairs_kw)
        train(scene_pairs, pretrained, replace(tuned, steps=r["pretrain_steps"]), device="cpu",
              resume=True, score_fn=grasp_scores, progress=progress)
        echo(f"pre-trained on {r['scenes']} scenes: {time.perf_counter() - t0:.0f} s")
        tuned, runs = replace(tuned, init=str(pretrained / "latest.pt")), [pretrained]
        data = f"{r['scenes']} synthetic 'cornell'-camera scenes (seed {r['scene_seed']}, look {r['look']!r}), then {data}"
    # No validation split: the real photos are few, and the benchmark scores every held-out object higher when the
    # generator learns from all of them and keeps its final weights.
    real_pairs, run = work / f"real_pairs_all{masks}", work / f"real{masks}"
    if not (real_pairs / "pairs.parquet").is_file():
        make_pairs(Path(real), real_pairs, split="object", val_fraction=0.0, **pairs_kw)
    train(real_pairs, run, tuned, device="cpu", resume=True, score_fn=grasp_scores, progress=progress)
    runs.append(run)
    echo(f"trained on {real}: {time.perf_counter() - t0:.0f} s")
    steps = f"{r['steps']} steps, final weights"
    provenance = {
        "data": data,
        "steps": f"{r['pretrain_steps']} pre-training + {steps}" if r["pretrain_steps"] else steps,
        "recipe": f"train {recipe_fields(tuned)}; pairs: object crops of {r['crop_size']} px at {r['size']} px, "
                  + ("masks completed by depth, " if r["depth_mask"] else "") + "no validation split",
        "command": "make model",
        "train_seconds": round(sum(float(load_checkpoint(done / "latest.pt")["metrics"].get("seconds", 0))
                                   for done in runs)),
    }
    return export_generator(run / "latest.pt", out, provenance=provenance)


def main(argv=None) -> None:
    """``python -m pix2grasp.bundling CORNELL [--work DIR] [--out FILE]`` (what ``make model`` runs)."""
    import argparse

    ap = argparse.ArgumentParser(prog="python -m pix2grasp.bundling", description=make_bundled_model.__doc__.split("\n")[0])
    ap.add_argument("real", help="A Cornell folder of real photos with their labels.")
    ap.add_argument("--work", default="model-work", help="Scratch folder (a rerun resumes).")
    ap.add_argument("--out", default=None, help="The exported file (default: the package's bundled model).")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--steps", type=int, default=BUNDLE_RECIPE["steps"], help="Training steps on the real pairs.")
    ap.add_argument("--pretrain-steps", type=int, default=BUNDLE_RECIPE["pretrain_steps"],
                    help="Steps of pre-training on synthetic photo-look scenes first (0: none).")
    args = ap.parse_args(argv)
    out = make_bundled_model(args.real, args.work, args.out, seed=args.seed, steps=args.steps,
                             pretrain_steps=args.pretrain_steps)
    print(f"wrote {out} ({out.stat().st_size / 1e6:.1f} MB); `pix2grasp info {out}` says what it is")


if __name__ == "__main__":
    main()
