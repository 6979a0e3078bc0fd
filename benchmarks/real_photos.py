"""Real photographs: object-wise 3-fold cross-validation over the 60 Cornell images (issue 13).

The objects and folds are ``benchmarks/cornell_objects.csv`` (one row per image:
``image_id, object_id, shape, fold``), assigned by looking at the images: every
image of an object is in one fold, and ``shape`` is the hand label
(``regular``: solid, the centroid is a good grasp centre; ``irregular``: rings,
frames, glasses, shoes), the truth for the routing rule.

For each recipe and each fold the model is trained on the other two folds
(``pairs`` with an object-wise validation split inside them, ``best.pt`` chosen
on that validation), then ``annotate`` labels the held-out fold's images and
the rectangle metric scores them against their Cornell positives. Rows:

* ``alone`` - Pix2Pix alone (an image without a usable generated rectangle is wrong);
* ``+fallback`` - ``annotate --fallback geometric``;
* ``translate`` / ``keep`` - ``annotate --route translate|keep`` (``alone`` is ``--route auto``);
* ``latest.pt`` - Pix2Pix alone with the run's final checkpoint instead of ``best.pt``
  (a validation split of two or three objects chooses ``best.pt``; with ``refit``, the
  retrained run's final checkpoint);
* ``baseline`` - the geometric baseline (centroid, minor axis), no learning;
* ``every checkpoint`` - Pix2Pix alone with each saved checkpoint in turn, its labels ordered by
  votes and by the run's ranker (``annotate --rank votes|learned``): the mean over checkpoints
  measures a recipe without the luck of ``best.pt``'s choice, and the count of checkpoints where the
  ranker is better or worse compares the two orders pair by pair;
* ``the baseline ranked in`` - ``annotate --fallback ranked`` (runs with a ranker): the
  baseline's rectangle competes with the generated ones in the ranker's order, with
  ``best.pt`` and with every checkpoint (paired against the ranker alone);
* ``any of the ranked pool right`` - Pix2Pix alone, an image right where any of the
  labels the ranker ordered is (the metric's top-5): what a perfect ranker of these
  candidates would score, the headroom left to ranking;

each as the mean over folds and the worst fold, with the smallest ``alone - baseline``
over the folds. A recipe may pre-train on synthetic ``cornell``-camera scenes and
fine-tune on the real pairs (``init``; ``look="photo"`` scenes made to look like the
real photos), feed depth (``depth_channel``), say how labels are sized
(``refine``: validation scores the sizes annotate will give) and ordered
(``rank``: a ranker fitted on the training folds' labels, or votes alone), train
again on all its training objects to the step validation chose (``refit``), make
one pair per image (``targets``), label held-out photos without their depth (``held_depth`` False: as
photos from an RGB camera; the baseline too), learn from a seeded share of the training folds' objects
(``objects``: a learning curve), or train several runs on the same pairs whose checkpoints
vote together, an ensemble (``annotate -m RUN``; its train minutes are the runs' sum): ``train``'s
``members`` (seeds ``seed``, ``seed + 1``, ..., as ``train --members`` makes them), and the
recipe's ``members``, a list of train options, each trained with those seeds (runs of other
train options voting together).

Run (one torch job at a time on a 2-core machine):

    python benchmarks/real_photos.py --data ../shared/data/cornell-sample --out /tmp/real
    python benchmarks/real_photos.py --data DATA --out /tmp/real --recipes "region 256px sizes-as-drawn" layer

Results are appended to ``OUT/results.jsonl``; a rerun skips finished folds (``--rescore`` labels and scores
them again from their cached runs, for columns or code added since). ``--reach`` trains nothing: it takes finished
rows as draws of one recipe (by default the README recipe's eighteen seeds) and prints how often a new
training would clear the baseline + 15 points on each fold and on every fold (:func:`clear_chance`); with
``--members K ...`` also of groups of K of those rows' runs voting together, labelled again but not trained
(:func:`vote_draws`), which is what ``train --members K`` would reach:

    python benchmarks/real_photos.py --data DATA --out /tmp/real --reach --recipes ROW... --members 3 6
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import json
import shutil
from dataclasses import asdict, replace
from itertools import product
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
OBJECTS = HERE / "cornell_objects.csv"

# Each recipe: pairs options, train options (over BUDGET), an optional synthetic pre-training, and annotate
# options. Recipes that train alike share their runs (``OUT/runs/<digest>``): an annotate option costs no training.
# ``refine`` is a training option: validation, and so ``best.pt``, scores the sizes annotate will give.
_PAIRS = dict(crop_size=200, size=128)
_MEDIANS = dict(head="region", refine="fixed")
_PRETRAIN = dict(scenes=400, steps=1500)
#: annotate's defaults from 2026-12-18 (two crops, the votes beside the ranker, the span limit, the seat), for the
#: rows that name them all; the bundled model's rows leave the span limit out, as it ships. The top and the dent
#: limit, defaults since 2026-12-22, are named by the rows that have them (``top``, ``shallow``).
_ANNOTATE_DEFAULTS = dict(scales=(0.8, 1.0), support_weight=1.0, span_limit=True, seat=True)
_BUNDLED_ANNOTATE = {**_ANNOTATE_DEFAULTS, "span_limit": False}
#: The three-member recipe's four seed sets: each one's first seed, and what its rows' names add.
_SEED_SETS = ((0, ""), (3, " seeds 3-5"), (6, " seeds 6-8"), (9, " seeds 9-11"))
#: Seed sets drawn after every recipe was chosen on the four above: a test of a recipe picked on those, not a
#: fifth draw to pick on.
_FRESH_SEED_SETS = ((12, " seeds 12-14"), (15, " seeds 15-17"))


def _no_validation(seed: int, members: int = 1, annotate: dict | None = None, steps: int = 1000, **train) -> dict:
    """``members`` runs of ``steps`` from ``seed`` on pairs without a validation split; ``annotate``'s options."""
    recipe = dict(pairs={**_PAIRS, "val_fraction": 0.0},
                  train=dict(head="region", steps=steps, seed=seed, **({"members": members} if members > 1 else {}),
                             **train))
    return {**recipe, "annotate": annotate} if annotate else recipe


def _three_member_sets(variant: str = "", steps: int = 1000, annotate: dict | None = None,
                        seed_sets: tuple = _SEED_SETS, **train) -> dict:
    """Rows of the three-member recipe (BatchNorm recomputed, colour masks, :data:`_ANNOTATE_DEFAULTS`), one per seed
    set: the README's recipe until 2026-12-22, when depth masks, the top and the dent limit joined it.

    ``variant`` ends each row's name; ``steps``, ``annotate`` (over the defaults) and ``train`` change the recipe;
    ``seed_sets`` holds (first seed, what the name adds) pairs.
    """
    return {f"region sizes-as-drawn 3 seeds {steps} steps no validation{sets} scales 0.8,1 support 1 span limit seat "
            f"batchnorm{variant}": _no_validation(seed, members=3, steps=steps, bn_batches=100,
                                                  annotate={**_ANNOTATE_DEFAULTS, **(annotate or {})}, **train)
            for seed, sets in seed_sets}


def _on_depth_masks(recipe: dict) -> dict:
    """``recipe`` on pairs whose object masks are completed by depth (``pairs --depth-mask``)."""
    return {**recipe, "pairs": {**recipe["pairs"], "depth_mask": True}}


def _without_depth(recipe: dict) -> dict:
    """``recipe`` scored on held-out photos without their depth (an RGB camera's; the baseline too)."""
    return {**recipe, "held_depth": False}


def _depth_mask_sets(variant: str, annotate: dict | None = None, seed_sets: tuple = _SEED_SETS, **train) -> dict:
    """:func:`_three_member_sets` on pairs whose object masks are completed by depth (``pairs --depth-mask``)."""
    return {name: _on_depth_masks(recipe)
            for name, recipe in _three_member_sets(variant, annotate=annotate, seed_sets=seed_sets, **train).items()}


#: The concavity the recipes' ``shallow`` rows count as solid (``annotate --max-concavity``), px: between the 2-4 px
#: dents of the thin objects' ragged masks and the 9 px and deeper of the irregular ones below the solidity limit.
SHALLOW = 6.0
#: What annotate's defaults add since 2026-12-22 to :data:`_ANNOTATE_DEFAULTS`: the top and the dent limit.
_TOP_SHALLOW = dict(translate_to="top", max_concavity=SHALLOW)

#: The span limits the bundled recipe's rows try (what a row's name adds, annotate's options): none (as it ships),
#: the whole mask's, and the top's where depth shows one (the whole mask's where not).
_BUNDLED_SPANS = (("", {}), (" span limit", dict(span_limit=True)), (" top span", dict(span_limit=True, top_span=True)))
#: The bundled model's recipe since 2026-12-22, as the defaults became: depth masks, the top and the dent limit (its
#: statistics the moving averages), seeds 0 to 11, with each of :data:`_BUNDLED_SPANS`. Each seed's weights are those of
#: the one-generator defaults' row of that seed (bn_batches changes only the statistics saved beside them): which
#: statistics and which span limit should `make model` ship? The top span, since 2026-12-24.
_BUNDLED_OPTIONS = {span: {**_BUNDLED_ANNOTATE, **_TOP_SHALLOW, **limit} for span, limit in _BUNDLED_SPANS}
BUNDLED_SEEDS = {f"region sizes-as-drawn 1000 steps no validation seed{k} scales 0.8,1 support 1{span} seat depth mask "
                 f"top shallow": _on_depth_masks(_no_validation(k, annotate=options))
                 for k in range(12) for span, options in _BUNDLED_OPTIONS.items()}
#: annotate's options as the bundled model meets them since 2026-12-24 (the top span).
_BUNDLED_AS_SHIPPED = _BUNDLED_OPTIONS[" top span"]


def _bundled_variant(before: str, after: str = "", steps: int = 1000, seeds: range | tuple = range(12),
                     **train) -> dict:
    """The bundled recipe as shipped (the top span), with ``train``'s options changed, one row per seed of ``seeds``
    (0 to 11 unless asked): row names ``region sizes-as-drawn {before}{steps} steps no validation {after}seed<k> ...``."""
    return {f"region sizes-as-drawn {before}{steps} steps no validation {after}seed{k} scales 0.8,1 support 1 top span "
            f"seat depth mask top shallow": _on_depth_masks(_no_validation(k, steps=steps, annotate=_BUNDLED_AS_SHIPPED,
                                                                           **train))
            for k in seeds}


#: The bundled recipe with half the region's edge weight (train --edge-weight 5), seeds 0 to 11: `make model`'s since
#: 2026-12-24, when it gained 16 of 720 images alone over the twelve seeds at edge 10.
BUNDLED_EDGE5 = _bundled_variant("edge5 ", edge_weight=5.0)
#: ... and with edge weight 3 (the head paints where a rectangle is at least 1 in 5 likely), the next point of the curve
#: down (edge 1 lost on the recipe of 2026-12-16).
BUNDLED_EDGE3 = _bundled_variant("edge3 ", edge_weight=3.0)
#: ... and with edge weight 7 (1 in 9), the one point left between 5 and 10.
BUNDLED_EDGE7 = _bundled_variant("edge7 ", edge_weight=7.0)
#: The bundled recipe at edge weight 5 with one training option changed, each never measured on real photos before
#: 2026-12-24 (row names ``... edge5 {option}1000 steps ...``), and what it scored alone over seeds 0-5 against 321 of 360:
#: - the L1 term's weight of the paper (100: the GAN term ten times heavier; lost, stopped after seeds 0-3) and 3000
#:   (a third as heavy; 325, then level over twelve seeds) around train's 1000, chosen on synthetic scenes;
#: - the discriminator judging 16 px patches (the outline's texture, where PatchGAN 70 sees 70 of the crop's 128 px,
#:   the placement too; 314) and the least-squares GAN loss (measured before only on synthetic scenes; 308);
#: - batches of 8 (the same 1,000 steps see twice the crops; 315);
#: - the L1 against the nearest of every positive of the image (best-of 10, the sample's most, where 6 leaves the 11
#:   images with 7 to 10 positives a few that are targets only in their own pairs; 319);
#: - one-sided label smoothing (the discriminator's real target 0.9; 325, then 642 of 720 over twelve seeds against
#:   640), the learning rate twice and half pix2pix's 2e-4 (both lost, stopped after seeds 0-3), twice the crop jitter
#:   (lost, stopped after seed 4) and the rate's decay from a quarter of the steps, not half (322, level);
#: - the discriminator twice as wide (ndf 32; 324) and half as wide (ndf 8; lost, stopped after seed 4), Adam's
#:   beta1 at 0.9, not pix2pix's 0.5 (lost, stopped after seed 3), and the moment loss at 0.5 (lost, stopped after
#:   seed 2);
#: - a moving average of the generator's weights (ema 0.995, about 200 steps' memory; 324) and the training crops
#:   enlarged at random on top of the jitter (zoom 0.25, objects at 1.12 to 1.40 times; 328, then 650 of 720 over
#:   twelve seeds against 640, five of them at the baseline + 15 on every fold alone against one).
_EDGE5_TRAIN_OPTIONS = {"l1 100 ": dict(lambda_l1=100.0), "l1 3000 ": dict(lambda_l1=3000.0), "patch 16 ": dict(patch=16),
                        "lsgan ": dict(gan_mode="lsgan"), "batch 8 ": dict(batch_size=8), "best-of 10 ": dict(best_of=10),
                        "smooth 0.1 ": dict(label_smoothing=0.1), "lr 4e-4 ": dict(lr=4e-4), "lr 1e-4 ": dict(lr=1e-4),
                        "jitter 0.234 ": dict(jitter=60 / 256), "decay 0.25 ": dict(decay_start=0.25),
                        "ndf 32 ": dict(ndf=32), "ndf 8 ": dict(ndf=8),
                        "beta1 0.9 ": dict(beta1=0.9), "moment 0.5 ": dict(moment_weight=0.5),
                        "ema 0.995 ": dict(ema=0.995), "zoom 0.25 ": dict(zoom=0.25)}
BUNDLED_EDGE5_OPTIONS = {name: recipe for option, train in _EDGE5_TRAIN_OPTIONS.items()
                         for name, recipe in _bundled_variant(f"edge5 {option}", edge_weight=5.0, **train).items()}
#: What the README's recipe trains with over the bundled recipe of 2026-12-24, and what its rows' names add for it:
#: one place, so that its single rows and its triples train alike and share their runs.
_README_NAME, _README_TRAIN = "edge5 zoom 0.25 ", dict(edge_weight=5.0, zoom=0.25)
#: The README's recipe since 2026-12-25, train's defaults (one generator with the zoom, as the bundled model), one row
#: per seed: its eighteen draws, 0 to 11 those it was chosen on (rows of the options above), 12 to 17 those drawn after.
#: Seeds 12 to 17 asked whether one generator of it holds, on seeds no choice was made on, what it showed on the
#: twelve, as a candidate for train's default (then three members). It did, by the rule's minimum (2026-12-25): 322 of
#: 360 alone, 972 of 1080 over the eighteen seeds (90.0 %, the three members').
README_SEEDS = _bundled_variant(_README_NAME, seeds=range(18), **_README_TRAIN)
#: The same recipe as three members that vote (train --members 3 --seed k: the runs of seeds k, k + 1, k + 2 above, so
#: these rows train nothing where those are cached), one row per triple. On 2026-12-25 (AVX2 machine) triples 0-2 and
#: 3-5 were scored from seeds 0-7's runs; 8-10 and 11-13, fresh, tested a rule written before their seeds trained (make
#: three members train's default), which 8-10 failed on fold 0; 14-16 came after, information only.
README_TRIPLES = _bundled_variant(_README_NAME, "3 members ", seeds=(0, 3, 8, 11, 14), members=3, **_README_TRAIN)
#: The README's recipe pre-trained on photo-look scenes first (1,500 steps, or 300, of its own options and seed on 400
#: synthetic ``cornell``-camera scenes), then fine-tuned on the real pairs as ever (``init``: weights only, a new
#: schedule), seeds 0 to 5: the issue's synthetic pre-training, last measured on the recipe of 2026-12-17 (63.3 against
#: 73.1 %), asked again of today's under rules written before these rows trained (2026-12-25). Both lost and were
#: stopped after seed 1, out of reach: 95 (1,500 steps) and 104 (300) against 112 of 120 alone.
README_PRETRAINED = {name: {**recipe, "pretrain": {**_PRETRAIN, "look": "photo", "steps": steps}}
                     for steps, named in ((1500, ""), (300, "300 "))
                     for name, recipe in _bundled_variant(_README_NAME, f"photo-pretrained {named}", seeds=range(6),
                                                          **_README_TRAIN).items()}
#: The README's recipe co-trained on the same 400 photo-look scenes (``train --mix``): one place of each batch of 4 a
#: synthetic pair, the other three real, for the whole schedule, where pre-training let the real pairs have the last
#: word only after the scenes had theirs; seeds 0 to 5, under a rule written before these rows trained (2026-12-25).
#: It lost and was out of reach after seed 0: 97 against 112 of 120 alone over seeds 0 and 1.
README_MIXED = {name: {**recipe, "mix": {"scenes": _PRETRAIN["scenes"], "look": "photo", "per_batch": 1}}
                for name, recipe in _bundled_variant(_README_NAME, "photo-mixed 1 of 4 ", seeds=range(6),
                                                     **_README_TRAIN).items()}

#: The README's recipe from 2026-12-22 to 2026-12-24 (``pairs``', ``train``'s and ``annotate``'s defaults then: depth
#: masks, the top, the dent limit, edge weight 10), one row per seed set: its six draws. It won on the fresh seeds under
#: a rule written before they were scored; its four other sets are the ones it was put together on.
README_SETS = _depth_mask_sets(" depth mask top shallow", annotate=_TOP_SHALLOW,
                               seed_sets=_SEED_SETS + _FRESH_SEED_SETS)
#: The same six sets with half the region's edge weight (train --edge-weight 5): the README's recipe, train's
#: defaults, from 2026-12-24 to 2026-12-25, when it gained 11 of 360 images alone over these sets (the bundled recipe 16 of 720).
README_SETS_EDGE5 = _depth_mask_sets(" depth mask top shallow edge5", annotate=_TOP_SHALLOW,
                                     seed_sets=_SEED_SETS + _FRESH_SEED_SETS, edge_weight=5.0)
#: ... and their runs annotated with a third crop between the two (annotate --scales 0.8,0.9,1): more votes at the sizes
#: that help. Rows "... edge5 scales 0.8,0.9,1" (the "scales 0.8,1" earlier in the name is the family's). On
#: 2026-12-24: 316 against 324 of 360 alone.
README_SETS_EDGE5_THREE_SCALES = _depth_mask_sets(" depth mask top shallow edge5 scales 0.8,0.9,1",
                                                  annotate={**_TOP_SHALLOW, "scales": (0.8, 0.9, 1.0)},
                                                  seed_sets=_SEED_SETS + _FRESH_SEED_SETS, edge_weight=5.0)
#: ... and with the training crops enlarged at random on top of the jitter (train --zoom 0.25), which gained 7 images
#: alone over the bundled recipe's seeds 0-5 (328 against 321 of 360) on 2026-12-24. Rows "... edge5 zoom 0.25".
README_SETS_EDGE5_ZOOM = _depth_mask_sets(" depth mask top shallow edge5 zoom 0.25", annotate=_TOP_SHALLOW,
                                          seed_sets=_SEED_SETS + _FRESH_SEED_SETS, edge_weight=5.0, zoom=0.25)

RECIPES = {
    "layer": dict(pairs=_PAIRS, train=dict(head="layer")),
    "region": dict(pairs=_PAIRS, train=_MEDIANS),
    "region sizes-as-drawn": dict(pairs=_PAIRS, train=dict(head="region")),
    "region sizes-measured": dict(pairs=_PAIRS, train=dict(head="region", refine="measured")),
    "region pretrained": dict(pairs=_PAIRS, train=_MEDIANS, pretrain=_PRETRAIN),
    "region pretrained sizes-as-drawn": dict(pairs=_PAIRS, train=dict(head="region"), pretrain=_PRETRAIN),
    "region photo-pretrained sizes-as-drawn": dict(pairs=_PAIRS, train=dict(head="region"),
                                                   pretrain={**_PRETRAIN, "look": "photo"}),
    "region rotate sizes-as-drawn": dict(pairs=_PAIRS, train=dict(head="region", rotate=True)),
    "region depth sizes-as-drawn": dict(pairs=_PAIRS, train=dict(head="region", depth_channel=True)),
    "region ngf32 sizes-as-drawn": dict(pairs=_PAIRS, train=dict(head="region", ngf=32)),
    "region ngf32 sizes-as-drawn seed1": dict(pairs=_PAIRS, train=dict(head="region", ngf=32, seed=1)),
    "region ngf32 sizes-as-drawn seed2": dict(pairs=_PAIRS, train=dict(head="region", ngf=32, seed=2)),
    "region 256px sizes-as-drawn": dict(pairs=dict(crop_size=300, size=256), train=dict(head="region", batch_size=2)),
    # A moving average of the generator's weights (train --ema) over about the last 500 steps.
    "region sizes-as-drawn ema": dict(pairs=_PAIRS, train=dict(head="region", ema=0.998)),
    # The baseline's grasp as a further input channel (train --prior): the generator learns where to depart from it.
    "region sizes-as-drawn prior": dict(pairs=_PAIRS, train=dict(head="region", prior_channel=True)),
    "region sizes-as-drawn prior seed1": dict(pairs=_PAIRS, train=dict(head="region", prior_channel=True, seed=1)),
    "region sizes-as-drawn prior seed2": dict(pairs=_PAIRS, train=dict(head="region", prior_channel=True, seed=2)),
    # One pair per image, its positive nearest the others' centre (pairs --targets one), and L1 against it alone
    # (train --best-of 0): one target per image, where every positive of an image pulls the region its own way.
    "region one-target": dict(pairs={**_PAIRS, "targets": "one"}, train=dict(head="region", best_of=0)),
    # The defaults again with other seeds (weights, batches, augmentation): how far the rows move by chance alone.
    "region sizes-as-drawn seed1": dict(pairs=_PAIRS, train=dict(head="region", seed=1)),
    "region sizes-as-drawn seed2": dict(pairs=_PAIRS, train=dict(head="region", seed=2)),
    # Each image's labels in the order of their votes alone (train --rank votes), as before the ranker.
    "region sizes-as-drawn votes": dict(pairs=_PAIRS, train=dict(head="region", rank="votes")),
    # The defaults, then trained again on all the fold's training objects (validation's too) to the step
    # validation chose: 25 % more objects to learn from, the step count still chosen on held-out objects.
    "region sizes-as-drawn refit": dict(pairs=_PAIRS, train=dict(head="region"), refit=True),
    # Ensembles (train --members, annotate -m RUN): runs with seeds 0, 1, 2, trained one after another, vote
    # together. Three members at 2,000 steps were train's defaults until 2026-12-17 (now 1,000 steps, below).
    "region sizes-as-drawn 3 seeds": dict(pairs=_PAIRS, train=dict(head="region", members=3)),
    "region sizes-as-drawn 5 seeds": dict(pairs=_PAIRS, train=dict(head="region", members=5)),
    # Members 2 and 3 draw their own validation objects from the training folds (train --member-splits): the
    # members learn from other objects and choose best.pt on others; the first member is the defaults' own.
    "region sizes-as-drawn 3 seeds own splits": dict(pairs=_PAIRS, train=dict(head="region", members=3,
                                                                           member_splits=True)),
    "region ngf32 sizes-as-drawn 3 seeds": dict(pairs=_PAIRS, train=dict(head="region", ngf=32, members=3)),
    # The defaults' three members on a schedule half as long again (the learning rate decays from step 1,500).
    "region sizes-as-drawn 3 seeds 3000 steps": dict(pairs=_PAIRS, train=dict(head="region", members=3, steps=3000)),
    # train's defaults since 2026-12-17: the same runs as ``--steps 1000`` on "region sizes-as-drawn 3 seeds".
    "region sizes-as-drawn 3 seeds 1000 steps": dict(pairs=_PAIRS, train=dict(head="region", members=3, steps=1000)),
    # The same recipe with seeds 3, 4 and 5: a replication of the above, chosen after a look at the folds.
    "region sizes-as-drawn 3 seeds 1000 steps seeds 3-5": dict(pairs=_PAIRS, train=dict(head="region", members=3,
                                                                                          steps=1000, seed=3)),
    # A third and a fourth seed set of the same recipe: with two sets 11.5 points apart, how far the defaults move
    # by chance.
    "region sizes-as-drawn 3 seeds 1000 steps seeds 6-8": dict(pairs=_PAIRS, train=dict(head="region", members=3,
                                                                                          steps=1000, seed=6)),
    "region sizes-as-drawn 3 seeds 1000 steps seeds 9-11": dict(pairs=_PAIRS, train=dict(head="region", members=3,
                                                                                           steps=1000, seed=9)),
    # A learning curve: the defaults trained on a half or three quarters of each fold's training objects (pairs'
    # ``objects``: a seeded share, whole objects, the same ones for both seed sets of a share; each share is drawn
    # on its own, so the half is not inside the three quarters), scored on the same held-out folds.
    "region sizes-as-drawn 3 seeds 1000 steps half the objects": dict(
        pairs={**_PAIRS, "objects": 0.5}, train=dict(head="region", members=3, steps=1000)),
    "region sizes-as-drawn 3 seeds 1000 steps half the objects seeds 3-5": dict(
        pairs={**_PAIRS, "objects": 0.5}, train=dict(head="region", members=3, steps=1000, seed=3)),
    "region sizes-as-drawn 3 seeds 1000 steps three quarters of the objects": dict(
        pairs={**_PAIRS, "objects": 0.75}, train=dict(head="region", members=3, steps=1000)),
    "region sizes-as-drawn 3 seeds 1000 steps three quarters of the objects seeds 3-5": dict(
        pairs={**_PAIRS, "objects": 0.75}, train=dict(head="region", members=3, steps=1000, seed=3)),
    # Three other quarters (``objects_seed``): is it fewer objects, or which ones, that the rows above measure?
    "region sizes-as-drawn 3 seeds 1000 steps other three quarters of the objects": dict(
        pairs={**_PAIRS, "objects": 0.75, "objects_seed": 1}, train=dict(head="region", members=3, steps=1000)),
    # The validation split takes two objects from what the generator learns from, and which two moves the held-out
    # folds (a per-object look at the rows above): the same members on every training object, the final weights.
    "region sizes-as-drawn 3 seeds 1000 steps no validation": dict(
        pairs={**_PAIRS, "val_fraction": 0.0}, train=dict(head="region", members=3, steps=1000)),
    "region sizes-as-drawn 3 seeds 1000 steps no validation seeds 3-5": dict(
        pairs={**_PAIRS, "val_fraction": 0.0}, train=dict(head="region", members=3, steps=1000, seed=3)),
    "region sizes-as-drawn 3 seeds 1000 steps no validation seeds 6-8": dict(
        pairs={**_PAIRS, "val_fraction": 0.0}, train=dict(head="region", members=3, steps=1000, seed=6)),
    "region sizes-as-drawn 3 seeds 1000 steps no validation seeds 9-11": dict(
        pairs={**_PAIRS, "val_fraction": 0.0}, train=dict(head="region", members=3, steps=1000, seed=9)),
    # The four seed sets above voting together: twelve members (seeds 0 to 11), about 20 minutes a fold; and the
    # same with the validated seed sets' runs (each member's best.pt).
    "region sizes-as-drawn 12 seeds 1000 steps no validation": dict(
        pairs={**_PAIRS, "val_fraction": 0.0}, train=dict(head="region", members=12, steps=1000)),
    "region sizes-as-drawn 12 seeds 1000 steps": dict(pairs=_PAIRS, train=dict(head="region", members=12, steps=1000)),
    # Bagging by object: each member on a three-quarter draw of its own (draws 0, 1, 2, each with its own
    # validation objects), so that the ensemble learns from every object while each member sees three quarters.
    "region sizes-as-drawn 3 seeds 1000 steps bagged three quarters of the objects": dict(
        pairs={**_PAIRS, "objects": 0.75, "bagged": True}, train=dict(head="region", members=3, steps=1000)),
    # The same bagging without validation objects: member k learns from all of draw k and keeps its final weights.
    "region sizes-as-drawn 3 seeds 1000 steps bagged three quarters no validation": dict(
        pairs={**_PAIRS, "objects": 0.75, "bagged": True, "val_fraction": 0.0},
        train=dict(head="region", members=3, steps=1000)),
    # The first three-quarter draw for every member, without validation objects: is the draws' lead in the draw, or in
    # best.pt chosen on its validation objects?
    "region sizes-as-drawn 3 seeds 1000 steps three quarters of the objects no validation": dict(
        pairs={**_PAIRS, "objects": 0.75, "val_fraction": 0.0}, train=dict(head="region", members=3, steps=1000)),
    "region sizes-as-drawn 3 seeds 1000 steps three quarters of the objects no validation seeds 3-5": dict(
        pairs={**_PAIRS, "objects": 0.75, "val_fraction": 0.0},
        train=dict(head="region", members=3, steps=1000, seed=3)),
    # The same as train's option (train --member-objects 0.75): each member draws its three quarters from every
    # training object's pairs, seeded by its own seed (draws 3, 4, 5 for seeds 3-5, as ``objects_seed`` above).
    "region sizes-as-drawn 3 seeds 1000 steps member objects 0.75 seeds 3-5": dict(
        pairs={**_PAIRS, "val_fraction": 0.0},
        train=dict(head="region", members=3, steps=1000, member_objects=0.75, seed=3)),
    "region sizes-as-drawn 3 seeds 1000 steps member objects 0.75 seeds 6-8": dict(
        pairs={**_PAIRS, "val_fraction": 0.0},
        train=dict(head="region", members=3, steps=1000, member_objects=0.75, seed=6)),
    "region sizes-as-drawn 3 seeds 1000 steps member objects 0.75 seeds 9-11": dict(
        pairs={**_PAIRS, "val_fraction": 0.0},
        train=dict(head="region", members=3, steps=1000, member_objects=0.75, seed=9)),
    # Replications paired with full-data rows of the same seeds (seeds 3-5 and 6-8 above): against the defaults on
    # every object, does a three-quarter draw gain on each seed set, or did two seed sets of 0-2 and one of 3-5 say
    # more than they hold?
    "region sizes-as-drawn 3 seeds 1000 steps other three quarters of the objects seeds 3-5": dict(
        pairs={**_PAIRS, "objects": 0.75, "objects_seed": 1},
        train=dict(head="region", members=3, steps=1000, seed=3)),
    "region sizes-as-drawn 3 seeds 1000 steps three quarters of the objects seeds 6-8": dict(
        pairs={**_PAIRS, "objects": 0.75}, train=dict(head="region", members=3, steps=1000, seed=6)),
    # The largest objects (the red cereal box: 218-233 px across) do not fit a 200 px crop: the README's recipe on
    # 240 px crops, the objects drawn smaller at the same 128 px.
    "region sizes-as-drawn 3 seeds 1000 steps no validation crop 240": dict(
        pairs={**_PAIRS, "crop_size": 240, "val_fraction": 0.0}, train=dict(head="region", members=3, steps=1000)),
    "region sizes-as-drawn 3 seeds 1000 steps no validation crop 240 seeds 3-5": dict(
        pairs={**_PAIRS, "crop_size": 240, "val_fraction": 0.0},
        train=dict(head="region", members=3, steps=1000, seed=3)),
    # One generator, as the bundled model is (it stays under 10 MB): the no-validation rows' members one at a time
    # (the same runs), and the bundled model's photo-look pre-training under the same fine-tuning.
    **{f"region sizes-as-drawn 1000 steps no validation seed{k}": _no_validation(k) for k in range(12)},
    "region photo-pretrained sizes-as-drawn 1000 steps no validation": dict(
        pairs={**_PAIRS, "val_fraction": 0.0}, train=dict(head="region", steps=1000),
        pretrain={**_PRETRAIN, "look": "photo"}),
    # In the region's L1 a pixel inside the target weighs 1 + edge_weight and one outside 1, so the head paints
    # where a rectangle is at least 1 / (2 + edge_weight) likely: at the default 10, labels drawn about twice
    # the positives' size. Lighter weights paint the likelier core.
    "region sizes-as-drawn edge1": dict(pairs=_PAIRS, train=dict(head="region", edge_weight=1.0)),
    "region sizes-as-drawn edge3": dict(pairs=_PAIRS, train=dict(head="region", edge_weight=3.0)),
    # The region's centre, spread and orientation against the nearest positive's (train --moment-weight).
    "region sizes-as-drawn moments": dict(pairs=_PAIRS, train=dict(head="region", moment_weight=0.5)),
    "region sizes-as-drawn moments x2": dict(pairs=_PAIRS, train=dict(head="region", moment_weight=2.0)),
    "region sizes-as-drawn moments seed1": dict(pairs=_PAIRS, train=dict(head="region", moment_weight=0.5, seed=1)),
    "region sizes-as-drawn moments seed2": dict(pairs=_PAIRS, train=dict(head="region", moment_weight=0.5, seed=2)),
    "region sizes-as-drawn moments 3 seeds": dict(pairs=_PAIRS, train=dict(head="region", moment_weight=0.5,
                                                                        members=3)),
    # The three seeds of each, six runs voting together.
    "region sizes-as-drawn 3 seeds + moments 3 seeds": dict(pairs=_PAIRS, train=dict(head="region", members=3),
                                                            members=[{}, dict(moment_weight=0.5)]),
    # Crops of 0.8 and 1 times the training side voting together (annotate --scales 0.8,1, its default since
    # 2026-12-17): training's jitter shows objects at 1 / 1.12 of the crop's scale, which a crop of the training side
    # alone never does. The same runs as the rows they name, annotated again.
    **{f"region sizes-as-drawn 1000 steps no validation seed{k} scales 0.8,1": _no_validation(
        k, annotate=dict(scales=(0.8, 1.0))) for k in range(12)},
    **{f"region sizes-as-drawn 3 seeds 1000 steps no validation{sets} scales 0.8,1": _no_validation(
        seed, members=3, annotate=dict(scales=(0.8, 1.0))) for seed, sets in _SEED_SETS},
    # The votes beside the ranker (annotate --support-weight 1, its default since 2026-12-17): the same runs as the
    # rows they name, annotated again.
    **{f"region sizes-as-drawn 1000 steps no validation seed{k} scales 0.8,1 support 1": _no_validation(
        k, annotate=dict(scales=(0.8, 1.0), support_weight=1.0)) for k in range(12)},
    **{f"region sizes-as-drawn 3 seeds 1000 steps no validation{sets} scales 0.8,1 support 1": _no_validation(
        seed, members=3, annotate=dict(scales=(0.8, 1.0), support_weight=1.0)) for seed, sets in _SEED_SETS},
    # Regular objects wider than the widest training openings keep the generator's position (annotate
    # --span-limit, its default since 2026-12-18): the same runs as the rows they name, annotated again.
    **{f"region sizes-as-drawn 1000 steps no validation seed{k} scales 0.8,1 support 1 span limit": _no_validation(
        k, annotate=dict(scales=(0.8, 1.0), support_weight=1.0, span_limit=True)) for k in range(12)},
    **{f"region sizes-as-drawn 3 seeds 1000 steps no validation{sets} scales 0.8,1 support 1 span limit":
       _no_validation(seed, members=3, annotate=dict(scales=(0.8, 1.0), support_weight=1.0, span_limit=True))
       for seed, sets in _SEED_SETS},
    # Labels drawn with their centre off the object seated on it along their opening (annotate --seat, its default
    # since 2026-12-18): the same runs as the rows they name, annotated again.
    **{f"region sizes-as-drawn 3 seeds 1000 steps no validation{sets} scales 0.8,1 support 1 span limit seat":
       _no_validation(seed, members=3, annotate=_ANNOTATE_DEFAULTS) for seed, sets in _SEED_SETS},
    **{f"region sizes-as-drawn 1000 steps no validation seed{k} scales 0.8,1 support 1 span limit seat": _no_validation(
        k, annotate=_ANNOTATE_DEFAULTS) for k in range(12)},
    # The bundled model's recipe as it ships: no span limit (its opening_p95 is 0), the seat on.
    "region sizes-as-drawn 1000 steps no validation seed0 scales 0.8,1 support 1 seat": _no_validation(
        0, annotate=_BUNDLED_ANNOTATE),
    # BatchNorm's statistics recomputed for the saved weights (train --bn-batches 100, its default since 2026-12-20):
    # the same training, other statistics in every checkpoint it hands on. A run trained since the ranker's
    # image-axis features (also 2026-12-20) carries a ranker of 20 features; one cached before keeps its 15 and
    # scores as it did, so a row's figure depends on when its runs were trained (the README gives both).
    **_three_member_sets(),
    **{f"region sizes-as-drawn 1000 steps no validation seed{k} scales 0.8,1 support 1 span limit seat batchnorm":
       _no_validation(k, bn_batches=100, annotate=_ANNOTATE_DEFAULTS) for k in range(12)},
    "region sizes-as-drawn 1000 steps no validation seed0 scales 0.8,1 support 1 seat batchnorm": _no_validation(
        0, bn_batches=100, annotate=_BUNDLED_ANNOTATE),
    **BUNDLED_SEEDS,
    # The bundled recipe's twelve seeds voting as one model (their runs above, no training): does the vote of many
    # draws steady the worst fold, where each draw alone misses it?
    "region sizes-as-drawn 12 seeds 1000 steps no validation scales 0.8,1 support 1 top span seat depth mask top "
    "shallow": _on_depth_masks(_no_validation(0, members=12, annotate=_BUNDLED_AS_SHIPPED)),
    # ... and three at a time, the seed sets of the README's recipe: what members voting as annotate votes give
    # against the members' first labels chosen by their agreement (docs, 2026-12-24).
    **{f"region sizes-as-drawn 3 seeds 1000 steps no validation{sets} scales 0.8,1 support 1 top span seat depth mask "
       f"top shallow": _on_depth_masks(_no_validation(seed, members=3, annotate=_BUNDLED_AS_SHIPPED))
       for seed, sets in _SEED_SETS},
    # The bundled recipe trained on all eight turns and mirrors of its crops (train --rotate), the eight views annotate
    # votes over: does a generator that has seen every view draw each better, or does it lose the camera's up? It
    # loses it: seeds 0-2 were 20 images of 180 behind and the rest were not trained (docs, 2026-12-24).
    **_bundled_variant("", "rotate ", rotate=True),
    # ... and turned by up to 15 degrees either way (train --tilt 15): new poses of the training objects that keep the
    # camera's up, which the quarter turns lose. Seeds 0-5: 11 images of 360 behind; the rest not trained (docs).
    **_bundled_variant("", "tilt 15 ", tilt=15.0),
    # The bundled recipe on twice the schedule (train --steps 2000, the rate decaying from step 1,000): the schedule
    # curve was last measured with validation splits and colour masks, where 2,000 steps lost to 1,000.
    **_bundled_variant("", steps=2000),
    # ... and with a generator twice as wide (train --ngf 32; four times the weights, past the bundle's 10 MB): last
    # measured with validation splits and colour masks.
    **_bundled_variant("ngf32 ", ngf=32),
    # ... and with half the region's edge weight (train --edge-weight 5): the head paints where a rectangle is at
    # least 1 in 7 likely, not 1 in 12, so its labels shrink toward the likeliest positive (edge weight 1, on the
    # recipe of 2026-12-16, drew sides about a third as long, and lost).
    **BUNDLED_EDGE5,
    **BUNDLED_EDGE3,
    **BUNDLED_EDGE7,
    **BUNDLED_EDGE5_OPTIONS,
    **README_SEEDS,
    **README_TRIPLES,
    **README_PRETRAINED,
    **README_MIXED,
    # One generator of the README's recipe since 2026-12-22, seeds 0 to 11: the depth-mask sets' members, rescored, each
    # the twin of the batchnorm row of its seed above.
    **{f"region sizes-as-drawn 1000 steps no validation seed{k} scales 0.8,1 support 1 span limit seat batchnorm depth "
       f"mask top shallow": _on_depth_masks(_no_validation(k, bn_batches=100, annotate={**_ANNOTATE_DEFAULTS,
                                                                                        **_TOP_SHALLOW}))
       for k in range(12)},
    # The four seed sets' twelve runs voting together, annotated as the README's recipe is: does a larger vote
    # steady the worst fold? Twelve runs of 1,000 steps train in about 21 minutes a fold on 2 cores.
    "region sizes-as-drawn 12 seeds 1000 steps no validation scales 0.8,1 support 1 span limit": _no_validation(
        0, members=12, annotate=dict(scales=(0.8, 1.0), support_weight=1.0, span_limit=True)),
    # Training crops enlarged by a further 1 + U(0, 0.25) (train --zoom 0.25): objects seen at 1.12 to 1.40 times
    # the pair's scale, the range the two crops at inference show them at (1 and 1.25) and beyond.
    **{f"region sizes-as-drawn 1000 steps no validation zoom 0.25 seed{k} scales 0.8,1": _no_validation(
        k, zoom=0.25, annotate=dict(scales=(0.8, 1.0))) for k in range(12)},
    # Training crops in random colours (train --colour 0.2: brightness, contrast and saturation x U(0.8, 1.2), the hue
    # turned by up to 36 deg): the README's recipe otherwise, so each row pairs with the batchnorm row of its seeds.
    **_three_member_sets(" colour 0.2", colour=0.2),
    # The README's recipe on half its schedule (train --steps 500): the three-member rows fell from 1,000 to 2,000 and
    # 3,000 steps, and 1,000 was the shortest measured. Each row pairs with the batchnorm row of its seeds.
    **_three_member_sets(steps=500),
    # The README's recipe with fewer test-time views (annotate --views 2: the identity and its mirror, all that
    # flip-only training shows; 4: with the half turn), and two views on eight crop sides from 0.8 to 1, as many
    # crops as the defaults' sixteen: the batchnorm rows' runs, annotated again.
    **_three_member_sets(" views 2", annotate=dict(views=2)),
    **_three_member_sets(" views 4", annotate=dict(views=4)),
    **_three_member_sets(" views 2 eight sides",
                          annotate=dict(views=2, scales=(0.8, 0.829, 0.857, 0.886, 0.914, 0.943, 0.971, 1.0))),
    # The README's recipe with generators three quarters as wide (train --ngf 12, 1.47 M weights, 2.9 MB in fp16):
    # three of them fit the bundled model's 10 MB where three of ngf 16 (5.2 MB each) do not.
    **_three_member_sets(" ngf 12", ngf=12),
    # The README's recipe with the baseline's grasp as a further input channel (train --prior): on the upright
    # boxes the sets get wrong (pcd0147, 0148, 0149, 0151) the baseline is right.
    **_three_member_sets(" prior", prior_channel=True),
    # The README's recipe on a seeded half of each fold's training objects (5 or 6 of 10 to 12), the k-th seed set on the
    # k-th draw of them: a learning curve, not a recipe. How much would more labelled objects give?
    **{name: {**recipe, "pairs": {**recipe["pairs"], "objects": 0.5, "objects_seed": k}}
       for k, (name, recipe) in enumerate(_three_member_sets(" half the objects").items())},
    # The README's recipe with each object mask completed by Cornell's depth (pairs --depth-mask; annotate and the
    # baseline follow the model): the white cereal box's top strip, where its grasps close, is table-white. On the
    # fresh seeds too, over the runs of the depth-mask, top and shallow rows below.
    **_depth_mask_sets(" depth mask", seed_sets=_SEED_SETS + _FRESH_SEED_SETS),
    # ... and each translated label moved to the centroid of its object's top, where it stands highest (annotate
    # --translate-to top): the depth-mask rows' runs, no training of their own.
    **_depth_mask_sets(" depth mask top", annotate=dict(translate_to="top")),
    # ... and the span limit judging the top's width, where those labels land (annotate(top_span=True)), not the
    # whole mask's: a box lying on its side is grasped across its top however wide its side face.
    **_depth_mask_sets(" depth mask top span", annotate=dict(translate_to="top", top_span=True)),
    # The same two on the README's recipe itself (colour masks; depth only for the top): its runs, no training.
    **_three_member_sets(" top", annotate=dict(translate_to="top")),
    **_three_member_sets(" top span", annotate=dict(translate_to="top", top_span=True)),
    # The README's recipe with an object below the solidity limit counted as solid where its outline dents no deeper
    # than SHALLOW (annotate --max-concavity): the thin objects whose masks a ragged edge thins. Its runs, no training.
    **_three_member_sets(" shallow", annotate=dict(max_concavity=SHALLOW)),
    # ... and with depth masks and the top, with and without the span limit on the top: the depth-mask rows' runs.
    # The first is the README's recipe since 2026-12-22, on the fresh seeds too, where it trains those runs.
    **README_SETS,
    **README_SETS_EDGE5,
    **README_SETS_EDGE5_THREE_SCALES,
    **README_SETS_EDGE5_ZOOM,
    **_depth_mask_sets(" depth mask top span shallow",
                       annotate=dict(translate_to="top", top_span=True, max_concavity=SHALLOW)),
    # The README's recipe with the depth image as a further generator input (train --depth: Cornell's d.tiff per
    # crop, its mean removed), seeds 0-2 and 3-5: the upright boxes fold 0 misses stand out in depth, not colour.
    # Trained under a rule written first (a candidate for fresh seeds only if both sets are level or up alone and
    # they gain 3 images together); the depth channel was last measured on the recipe of 2026-12-16.
    **_depth_mask_sets(" depth mask top shallow depth channel", annotate=_TOP_SHALLOW,
                       seed_sets=_SEED_SETS[:2], depth_channel=True),
    # The README's recipe and the bundled model's on photos without depth (an RGB camera's): trained on Cornell's depth
    # as ever, annotate then finds the masks by colour and moves labels to the mask's centroid, as the baseline does.
    # Their runs, annotated again: at edge weight 10, since 2026-12-24 at half of it, and the bundled recipe since
    # 2026-12-25 with the zoom too.
    **{f"{name} photos without depth": _without_depth(recipe)
       for name, recipe in {**README_SETS, **BUNDLED_SEEDS, **README_SETS_EDGE5, **BUNDLED_EDGE5,
                            **README_SEEDS, **README_TRIPLES}.items()},
    # The README's recipe's members at edge 5 and at edge 10 voting together (six generators), on the three sets whose
    # edge-10 runs are cached: does a vote across edge weights keep what each gets right? Information only (2026-12-24:
    # asked after seeing two images each edge weight gets wrong on every set).
    **{f"{name} + edge10 members": {**recipe, "members": [{}, {"edge_weight": 10.0}]}
       for name, recipe in list(README_SETS_EDGE5.items())[:3]},
    # One generator, seeds 0 to 11, on photos without depth: trained on depth masks (the README's recipe since
    # 2026-12-22, as the bundled model is) or on colour masks (before; a colour model never needs depth), both labelled
    # with annotate's defaults of today. Which one-generator recipe should a bundled model that meets RGB photos have?
    **{f"region sizes-as-drawn 1000 steps no validation seed{k} scales 0.8,1 support 1 span limit seat batchnorm"
       f"{masks} top shallow photos without depth": _without_depth(on_masks(_no_validation(
           k, bn_batches=100, annotate={**_ANNOTATE_DEFAULTS, **_TOP_SHALLOW})))
       for k in range(12) for masks, on_masks in ((" depth mask", _on_depth_masks), ("", dict))},  # dict: as it is
    # The three-member recipe on fresh seeds (the README's until 2026-12-22), the twin of the depth-mask, top and
    # shallow rows' fresh seeds above (that combination was put together after its parts' numbers on the four seed
    # sets): did its lead hold on draws no choice was made on? It did, and the combination became the defaults.
    **_three_member_sets(seed_sets=_FRESH_SEED_SETS),
    # Test-time views that vote (annotate --views): the defaults' runs, no training of their own.
    "region sizes-as-drawn views1": dict(pairs=_PAIRS, train=dict(head="region"), annotate=dict(views=1)),
    "region sizes-as-drawn views4": dict(pairs=_PAIRS, train=dict(head="region"), annotate=dict(views=4)),
    # Four stochastic generations (dropout on) per view vote with the eight views (annotate --samples 4).
    "region sizes-as-drawn samples4": dict(pairs=_PAIRS, train=dict(head="region"), annotate=dict(samples=4)),
}
#: The budget every recipe trains with, unless it sets its own: one run (``members``) of 2,000 steps, BatchNorm's
#: moving-average statistics (as every row before the ``batchnorm`` ones was trained).
#: The rows' training options over TrainConfig's: train's defaults when the benchmark began, so a row keeps its meaning
#: (and its runs) when a default changes. Edge weight 10 was the default until 2026-12-24, no zoom and the span limit
#: on the whole mask until 2026-12-25.
BUDGET = dict(steps=2000, save_every=250, ngf=16, ndf=16, batch_size=4, val_images=64, members=1, bn_batches=0,
              edge_weight=10.0, zoom=0.0, top_span=False)


def read_objects(path=OBJECTS) -> list[dict]:
    """The hand-made object table: one dict per image."""
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def link_tree(data: Path, rows: list[dict], out: Path, labels: bool = True, depth: bool = True) -> Path:
    """A Cornell tree at ``out`` of the images in ``rows`` (files linked; their depth too unless ``depth`` is False),
    with a ``z.txt`` of object ids."""
    from pix2grasp.datasets.cornell import write_object_ids
    from pix2grasp.datasets.files import link_or_copy

    src = next(p.parent for p in sorted(Path(data).rglob("pcd*r.png")))
    for r in rows:
        for suffix in ("r.png",) + (("d.tiff",) if depth else ()) + (("cpos.txt", "cneg.txt") if labels else ()):
            f = src / f"{r['image_id']}{suffix}"
            if f.is_file() and not (out / "01" / f.name).exists():
                link_or_copy(f, out / "01" / f.name)
    write_object_ids(out, {r["image_id"]: r["object_id"] for r in rows})
    return out


def keep_objects(rows: list[dict], share: float, seed: int = 0) -> list[dict]:
    """The rows of a seeded ``share`` of the objects in ``rows`` (at least two, one to validate on), whole objects.

    The same share and seed keep the same objects whatever the training seed: a learning curve's points differ
    in how much the model saw, its replications in how it trained.
    """
    from pix2grasp.datasets.splits import object_share

    kept = object_share([r["object_id"] for r in rows], share, seed, at_least=2)
    return [r for r, k in zip(rows, kept) if k]


#: The masks, span limits and dents ``routing_accuracy`` judges the rule with: (depth_mask, span, max_concavity) and
#: how the report names them.
ROUTING_VARIANTS = {(depth_mask, span, concavity): masks + how + dents
                    for (depth_mask, masks), (span, how), (concavity, dents) in product(
    ((False, ""), (True, ", masks completed by depth")),
    ((None, ""), ("mask", ", span limit"), ("top", ", span limit on the top")),
    ((None, ""), (SHALLOW, f", dents to {SHALLOW:g} px solid")))}


def routing_accuracy(data: Path, rows: list[dict]) -> dict:
    """The routing rule on each whole image against the hand labels, per label and overall, for each variant.

    The variants (:data:`ROUTING_VARIANTS`): ``depth_mask``, each mask completed by the image's depth (Cornell's
    ``d.tiff``), as ``pairs --depth-mask`` makes them; ``span``, the span limit judged on the whole mask (``mask``)
    or on the object's top (``top``, ``annotate --translate-to top --top-span``), None: no span limit;
    ``max_concavity``, :func:`~pix2grasp.annotator.routing.route`'s (``annotate --max-concavity``). The span
    limit's widest opening is the 95th percentile of every image's positive openings, standing in for each fold's
    model's ``opening_p95``. Each image is read, and each of its two foregrounds found, once.
    """
    from pix2grasp.annotator.routing import route
    from pix2grasp.datasets.cornell import read_cornell_rectangles
    from pix2grasp.datasets.geometry import corners_to_params
    from pix2grasp.datasets.images import read_depth, read_rgb
    from pix2grasp.datasets.objects import find_foreground, object_shape, object_top, pick_object

    src = next(p.parent for p in sorted(Path(data).rglob("pcd*r.png")))
    shapes, openings = {}, []  # (depth_mask, image id) -> (the mask's shape, its top's minor extent or None)
    for r in rows:
        rgb, depth = read_rgb(src / f"{r['image_id']}r.png"), read_depth(src / f"{r['image_id']}d.tiff")
        for depth_mask in (False, True):
            foreground = find_foreground(rgb, depth, complete=depth_mask)  # the height, with or without completing
            mask = pick_object(foreground)
            top = object_top(mask, foreground.height)
            shapes[depth_mask, r["image_id"]] = object_shape(mask), (object_shape(top).minor_length
                                                                      if top is not None else None)
        corners = read_cornell_rectangles(src / f"{r['image_id']}cpos.txt")
        openings.append(corners_to_params(corners[np.isfinite(corners).all(axis=(1, 2))])[:, 4])
    widest = float(np.percentile(np.concatenate(openings), 95))
    out = {}
    for depth_mask, span, concavity in ROUTING_VARIANTS:
        got = {r["image_id"]: route(shapes[depth_mask, r["image_id"]][0], max_width=widest if span else None,
                                    span=shapes[depth_mask, r["image_id"]][1] if span == "top" else None,
                                    max_concavity=concavity)[0]
               for r in rows}
        res = {"all": float(np.mean([got[r["image_id"]] == r["shape"] for r in rows])),
               "widest": widest if span else None}
        for kind in ("regular", "irregular"):
            sel = [r for r in rows if r["shape"] == kind]
            res[kind] = float(np.mean([got[r["image_id"]] == kind for r in sel]))
            res[f"{kind}_images"] = len(sel)
        res["wrong"] = sorted(r["image_id"] for r in rows if got[r["image_id"]] != r["shape"])
        out[depth_mask, span, concavity] = res
    return out


def trained_as(cfg) -> dict:
    """The options a run of ``cfg`` is cached under: all of them, less those added later at the value that trains as
    runs did before they existed (``PREDATES``), so that older runs keep their digests."""
    from pix2grasp.generators.pix2pix.config import PREDATES

    return {key: v for key, v in asdict(cfg).items() if key not in PREDATES or PREDATES[key] != v}


def cache_key(record) -> str:
    """The folder name a trained run is cached under: the first 12 hex digits of its JSON ``record``'s sha256."""
    return hashlib.sha256(json.dumps(record, sort_keys=True).encode()).hexdigest()[:12]


def pretrain(out: Path, scenes: int, steps: int, base, look: str = "plain") -> Path:
    """A model trained on synthetic ``cornell``-camera scenes, for ``init``; shared by every fold.

    It trains ``steps`` of ``base``'s options (its seed too) and is cached under their digest: a recipe with other
    options pre-trains anew, and its pairs are cut at ``base``'s crop and size. (Until 2026-12-25 the cache was keyed
    by the scenes and steps alone, and the scenes' pairs by their size alone, so a recipe of other options, or of
    another crop, reused the first recipe's.)
    """
    from pix2grasp.annotator.scoring import grasp_scores
    from pix2grasp.generators.pix2pix.training import train

    run = out / f"pretrain_{_scenes_tag(scenes, look)}_{steps}" / cache_key(trained_as(replace(base, steps=steps)))
    if not (run / "latest.pt").is_file():
        train(synthetic_pairs(out, scenes, look, base.crop_size, base.size), run, replace(base, steps=steps),
              device="cpu", resume=True, score_fn=grasp_scores, progress=False)
    return run / "latest.pt"


def _scenes_tag(scenes: int, look: str) -> str:
    """The name the scenes of ``look`` take in folder names (the plain look none)."""
    return f"{scenes}" + ("" if look == "plain" else f"_{look}")


def synthetic_pairs(out: Path, scenes: int, look: str, crop_size: int, size: int) -> Path:
    """Pairs (made once under ``out``) of ``scenes`` synthetic ``cornell``-camera scenes of ``look`` (scene seed 11),
    cut at ``crop_size`` into ``size`` px, a tenth of the objects for validation: what a pre-training trains on and a
    mix (``train --mix``) takes its places from."""
    from pix2grasp.generators.pix2pix.pairs import make_pairs
    from pix2grasp.generators.scenes.render import generate_scenes

    tag = _scenes_tag(scenes, look)
    if not (out / f"scenes_{tag}" / "objects.parquet").is_file():
        generate_scenes(out / f"scenes_{tag}", scenes, seed=11, camera="cornell", workers=2, look=look, progress=False)
    pairs = out / f"scenes_{tag}_pairs_{crop_size}_{size}"
    if not (pairs / "pairs.parquet").is_file():
        make_pairs(out / f"scenes_{tag}", pairs, size=size, crop="object", crop_size=crop_size, split="object",
                   val_fraction=0.1, seed=0, progress=False)
    return pairs


def _train_seconds(run: Path) -> float:
    """Seconds a run trained for (its last metrics row: training and validation, not scene rendering)."""
    import pyarrow.parquet as pq

    return float(pq.read_table(run / "metrics.parquet", columns=["seconds"]).column("seconds").to_pylist()[-1])


def score(annotations: Path, gt: Path, pix2pix_only: bool, top_k: int = 1, sheet: Path | None = None
          ) -> tuple[float, dict]:
    """Accuracy of an annotate run on ``gt``; with ``pix2pix_only`` the fallback's labels count as missing.

    ``top_k`` > 1: an image is right where any of its first ``top_k`` labels is (the metric's top-k).
    ``sheet``: also write a contact sheet of the scored images there, the wrong ones first.
    """
    import pyarrow as pa

    from pix2grasp.datasets.convert import evaluate, evaluation_sheet
    from pix2grasp.datasets.images import write_rgb
    from pix2grasp.datasets.problems import Problems
    from pix2grasp.datasets.tables import read_table

    table = read_table(annotations / "annotations.parquet")
    if pix2pix_only:
        table = table.filter(pa.array(np.array(table.column("source").to_pylist()) == "pix2pix"))
    result = evaluate(table, gt, top_k=top_k, problems=Problems(echo=None))[0]
    if sheet is not None:
        write_rgb(sheet, evaluation_sheet(table, gt, result, top_k=top_k, problems=Problems(echo=None)))
    return per_image(result)


def fold_dirs(out: Path, name: str, fold: str, depth: bool = True) -> tuple[Path, Path, Path]:
    """A fold's data folder (its trees and pairs), its held-out tree (without the photos' depth unless ``depth``),
    and the recipe's scoring folder for it."""
    base = out / "data" / f"fold{fold}"
    return base, base / ("held" if depth else "held_without_depth"), out / name.replace(" ", "_") / f"fold{fold}"


def pool_accuracy(work: Path, held: Path) -> float:
    """Pix2Pix alone, right where any label of an image's ranked pool is: what a perfect ranker would score."""
    from pix2grasp.annotator.annotate import RANK_POOL

    return score(work / "annotate_alone", held, pix2pix_only=True, top_k=RANK_POOL)[0]


def per_image(result) -> tuple[float, dict]:
    """An evaluation's accuracy and each image's verdict."""
    return result.accuracy, dict(zip(result.image_id.tolist(), result.correct.tolist()))


def fresh(folder: Path) -> Path:
    """``folder`` emptied: ``annotate`` resumes from the labels an earlier run left there, and a row scored again
    (``--rescore``) must be labelled by today's code."""
    shutil.rmtree(folder, ignore_errors=True)
    return folder


#: Left in a run's ``checkpoints/`` by :func:`prune_saves`: its saves are gone, not never made.
PRUNED = "pruned"


def prune_saves(run: Path) -> None:
    """Delete a trained run's intermediate checkpoints (``RUN/checkpoints/step_*.pt``, 33 MB each at ngf 16): only
    the every-checkpoint columns read them. ``latest.pt`` (which a resumed run starts from) and ``best.pt`` stay."""
    saves = list((run / "checkpoints").glob("step_*.pt"))
    if saves:
        (run / "checkpoints" / PRUNED).write_text(" ".join(saved.name for saved in saves))
    for saved in saves:
        saved.unlink()


def annotate_options(recipe: dict) -> dict:
    """The ``annotate`` options a recipe's rows are labelled with, the route and the fallback aside."""
    # One crop of the training side, the ranker alone, no span limit, no seat, the centroid and solidity alone unless
    # a recipe names them: every row measured before annotate's defaults became two crops, the votes beside the ranker
    # (2026-12-17), the span limit and the seat on the object (2026-12-18), the top and the dent limit (2026-12-22)
    # was scored so.
    return {"scales": (1.0,), "support_weight": 0.0, "span_limit": False, "seat": False,
            "translate_to": "centroid", "top_span": False, "max_concavity": None, **recipe.get("annotate", {})}


def val_fraction_of(recipe: dict) -> float:
    """The share of a recipe's training objects its pairs hold out for validation (0: none, every object learned)."""
    return recipe["pairs"].get("val_fraction", 0.2)


def scored_model(recipe: dict) -> str:
    """The checkpoint of each run that a recipe's rows score: the final weights where it trains without validation."""
    # Named, not left to best.pt: runs trained before a18c62e kept best.pt at their first save without validation.
    return "best.pt" if val_fraction_of(recipe) else "latest.pt"


def run_fold(data: Path, out: Path, name: str, recipe: dict, objects: list[dict], fold: str,
             every_checkpoint: bool = True) -> dict:
    """Train on the other folds, annotate and score the held-out one.

    ``every_checkpoint``: also score each saved checkpoint (the ``every_*`` columns), twelve passes of ``annotate``
    where the rest take six; a row that changes only ``annotate``'s options over cached runs seldom needs them.
    Without it the runs' intermediate checkpoints are deleted once trained (:func:`prune_saves`): a benchmark of
    hundreds of runs keeps two files each, not six.
    """
    from pix2grasp.annotator.annotate import annotate, write_baseline
    from pix2grasp.annotator.scoring import grasp_scores
    from pix2grasp.datasets.convert import evaluate
    from pix2grasp.datasets.problems import Problems
    from pix2grasp.generators.pix2pix.config import TrainConfig
    from pix2grasp.generators.pix2pix.pairs import make_pairs
    from pix2grasp.generators.pix2pix.training import load_checkpoint, train

    p = recipe["pairs"]
    targets = p.get("targets", "all")
    share = p.get("objects", 1.0)
    held_rows = [r for r in objects if r["fold"] == fold]
    with_depth = recipe.get("held_depth", True)
    base, held, work = fold_dirs(out, name, fold, with_depth)
    link_tree(data, held_rows, held, depth=with_depth)

    def fold_pairs(val_fraction: float, drawn: int = p.get("objects_seed", 0)) -> Path:
        """The pairs (made once) of the training folds' objects (the recipe's share of them, its ``drawn``-th
        draw), with this share of those for validation (none: every object, the folder's ``_all``)."""
        some = "" if share == 1.0 else f"_objects{share:g}" + (f"_drawn{drawn}" if drawn else "")
        suffix = ("" if val_fraction else "_all") + ("_depthmask" if p.get("depth_mask") else "")
        dest = base / f"pairs_{p['crop_size']}_{p['size']}{'' if targets == 'all' else '_' + targets}{some}{suffix}"
        if not (dest / "pairs.parquet").is_file():
            tree = link_tree(data, keep_objects([r for r in objects if r["fold"] != fold], share, drawn),
                             base / f"train{some}")
            make_pairs(tree, dest, size=p["size"], crop="object", crop_size=p["crop_size"], split="object",
                       targets=targets, val_fraction=val_fraction, seed=0, progress=False,
                       depth_mask=p.get("depth_mask", False))
        return dest

    # Without validation (``val_fraction`` 0) every training object is learned from; the final weights are the model.
    val_fraction = val_fraction_of(recipe)
    pairs = fold_pairs(val_fraction)
    # An ensemble trains one run per member on the same pairs (each of the recipe's members, train options over the
    # recipe's, in turn made into train's own members: other seeds); their checkpoints vote.
    members = [c for m in recipe.get("members", [{}])
               for c in TrainConfig(**{**BUDGET, **recipe["train"], **m}).member_configs()]
    if len(members) > 1 and recipe.get("refit"):
        raise ValueError(f"{name}: an ensemble (members) cannot also refit")
    runs, seconds, inits = [], 0.0, set()
    for k, cfg in enumerate(members):
        # The whole config, defaults too: a run made under other defaults is not reused.
        # A mix is named by the recipe's record of it, not the path its pairs have under this OUT.
        record = [p, trained_as(cfg), recipe.get("pretrain")] + ([recipe["mix"]] if "mix" in recipe else [])
        run = out / "runs" / cache_key(record) / f"fold{fold}"
        if "mix" in recipe:
            m = recipe["mix"]
            cfg = replace(cfg, mix=str(synthetic_pairs(out, m["scenes"], m["look"], p["crop_size"], p["size"])),
                          mix_per_batch=m["per_batch"])
        if "pretrain" in recipe:
            cfg = replace(cfg, init=str(pretrain(out, base=replace(cfg, crop_size=p["crop_size"], size=p["size"]),
                                                  **recipe["pretrain"])))
        # Bagged members learn from draws of their own (the recipe's draw, the next, ...): together, every object.
        own = fold_pairs(val_fraction, drawn=p.get("objects_seed", 0) + k) if p.get("bagged") else pairs
        train(own, run, cfg, device="cpu", resume=True, score_fn=grasp_scores, progress=False)
        if not every_checkpoint:
            prune_saves(run)
        (run.parent / "recipe.json").write_text(json.dumps(record, sort_keys=True))
        seconds += _train_seconds(run)
        inits.add(cfg.init)
        runs.append(run)
    saves = sorted((runs[0] / "checkpoints").glob("step_*.pt")) if every_checkpoint else []
    if every_checkpoint and (runs[0] / "checkpoints" / PRUNED).is_file():
        raise SystemExit(f"{name}, fold {fold}: {runs[0]} keeps no intermediate checkpoints (a row scored with "
                         "--no-every-checkpoint deleted them): score this row with --no-every-checkpoint too, or "
                         "delete that run folder to train it again")
    # A pre-training the members share was trained once: its minutes count once.
    seconds += sum(_train_seconds(Path(init).parent) for init in inits if init)
    latest = [r / "latest.pt" for r in runs]
    model = [r / scored_model(recipe) for r in runs]
    best = load_checkpoint(model[0])
    if recipe.get("refit"):
        # Train again on all the fold's training objects, the validation ones too; the step validation chose.
        run = runs[0]
        refit = run.parent.with_name(run.parent.name + "-refit") / run.name
        train(fold_pairs(0.0), refit, cfg, device="cpu", resume=True, progress=False)
        model, latest = [refit / "checkpoints" / f"step_{int(best['step']):07d}.pt"], [refit / "latest.pt"]
        seconds += _train_seconds(refit)
    row = {"recipe": name, "fold": fold, "images": len(held_rows), "run": " ".join(map(str, runs)),
           "train_minutes": round(seconds / 60, 1), "best_step": int(best["step"]),
           # a seed trains to the same weights only on the same platform; None: trained before it was recorded
           "platform": load_checkpoint(Path(runs[0]) / "latest.pt").get("platform")}
    options = annotate_options(recipe)
    # The baseline's rectangle ranked among the generated ones needs the run's ranker.
    ranked = best.get("ranker") is not None and TrainConfig.from_dict(best["config"]).rank == "learned"
    # Pix2Pix's labels alone (fallback None) unless a tag says otherwise.
    for tag, kw in (("alone", dict(route_mode="auto")), ("fallback", dict(route_mode="auto", fallback="geometric")),
                    ("translate", dict(route_mode="translate")), ("keep", dict(route_mode="keep")),
                    ("latest", dict(route_mode="auto"))) + ((("ranked", dict(route_mode="auto", fallback="ranked")),)
                                                            if ranked else ()):
        if tag == "latest" and latest == model:  # without validation the model is the final weights: "alone"'s labels
            row["latest"], row["latest_correct"] = row["alone"], row["alone_correct"]
            continue
        dest = fresh(work / f"annotate_{tag}")
        annotate(latest if tag == "latest" else model, held, dest, device="cpu", progress=False,
                 problems=Problems(echo=None), **{"fallback": None, **options, **kw})
        row[tag], row[tag + "_correct"] = score(dest, held, pix2pix_only=tag not in ("fallback", "ranked"),
                                                sheet=work / "alone_sheet.png" if tag == "alone" else None)
    # Every saved checkpoint, by votes and by the run's ranker (a run without one falls back to votes), and
    # with the baseline ranked in.
    every = {"votes": [], "learned": []} | ({"ranked": []} if ranked else {})
    for checkpoint in saves:
        at_step = [r / "checkpoints" / checkpoint.name for r in runs]  # an ensemble's runs at the same step
        for order in every:
            dest = fresh(work / "every_checkpoint" / f"{checkpoint.stem}_{order}")
            kw = dict(rank="learned", fallback="ranked") if order == "ranked" else dict(rank=order)
            annotate(at_step, held, dest, device="cpu", progress=False, problems=Problems(echo=None),
                     route_mode="auto", **{"fallback": None, **options, **kw})
            every[order].append(score(dest, held, pix2pix_only=order != "ranked")[0])
    row["alone_pool"] = pool_accuracy(work, held)
    votes, learned = np.array(every["votes"]), np.array(every["learned"])
    if len(votes):
        row.update(every_votes=float(votes.mean()), every_learned=float(learned.mean()), every_checkpoints=len(votes),
                   every_better=int((learned > votes).sum()), every_worse=int((learned < votes).sum()))
    if ranked and len(votes):
        with_base = np.array(every["ranked"])
        row.update(every_ranked=float(with_base.mean()), every_ranked_better=int((with_base > learned).sum()),
                   every_ranked_worse=int((with_base < learned).sum()))
    # The baseline finds its masks as the model does (with depth where the pairs' masks had it).
    trained = TrainConfig.from_dict(best["config"])
    write_baseline(sorted((held / "01").glob("*r.png")), work / "baseline", plate=trained.median_plate_px,
                   depth_mask=trained.depth_mask)
    row["baseline"], row["baseline_correct"] = per_image(evaluate(work / "baseline", held,
                                                                  problems=Problems(echo=None))[0])
    return row


def by_shape(rows: list[dict], objects: list[dict]) -> dict:
    """Accuracy of each route and the baseline over all folds' images, per hand-labelled shape."""
    shape = {o["image_id"]: o["shape"] for o in objects}
    out = {}
    for tag in ("alone", "translate", "keep", "baseline"):
        correct = {k: v for r in rows for k, v in r[tag + "_correct"].items()}
        for kind in ("regular", "irregular"):
            sel = [v for k, v in correct.items() if shape.get(k) == kind]
            out[f"{tag}_{kind}"] = float(np.mean(sel)) if sel else float("nan")
        out[f"{tag}_all"] = float(np.mean(list(correct.values())))
    return out


def summarise(rows: list[dict]) -> dict:
    """Mean and worst fold of each score, and the worst fold's margin over the baseline."""
    s = {"recipe": rows[0]["recipe"], "folds": len(rows), "train_minutes_max": max(r["train_minutes"] for r in rows)}
    for k in ("alone", "fallback", "translate", "keep", "latest", "baseline"):
        s[k] = float(np.mean([r.get(k, np.nan) for r in rows]))
        s[k + "_worst"] = float(min(r.get(k, np.nan) for r in rows))
    s["margin_worst"] = float(min(r["alone"] - r["baseline"] for r in rows))
    s["alone_pool"] = float(np.mean([r["alone_pool"] for r in rows]))
    if all("every_votes" in r for r in rows):  # rows scored without --no-every-checkpoint
        for k in ("every_votes", "every_learned"):
            s[k] = float(np.mean([r[k] for r in rows]))
        for k in ("every_checkpoints", "every_better", "every_worse"):
            s[k] = int(sum(r[k] for r in rows))
    if all("ranked" in r for r in rows):
        s["ranked"], s["ranked_worst"] = float(np.mean([r["ranked"] for r in rows])), min(r["ranked"] for r in rows)
        s["ranked_margin_worst"] = float(min(r["ranked"] - r["baseline"] for r in rows))
        s["ranked_right"] = int(sum(sum(r["ranked_correct"].values()) for r in rows))
        s["alone_right"] = int(sum(sum(r["alone_correct"].values()) for r in rows))
        if "every_votes" in s:
            s["every_ranked"] = float(np.mean([r["every_ranked"] for r in rows]))
            for k in ("every_ranked_better", "every_ranked_worse"):
                s[k] = int(sum(r[k] for r in rows))
    return s


def read_results(results: Path) -> list[dict]:
    """The rows of ``OUT/results.jsonl``, in the order they were written; none before the first run."""
    return [json.loads(line) for line in results.read_text().splitlines()] if results.is_file() else []


def finished_row(done: list[dict], name: str, fold: str) -> dict | None:
    """The latest row of recipe ``name`` on ``fold`` among :func:`read_results`'s, or None."""
    return next((d for d in reversed(done) if d["recipe"] == name and d["fold"] == fold), None)


def clear_chance(draws: list[dict], objects: list[dict], baseline: dict, points: float = 0.15) -> dict:
    """How often a new draw of a recipe would clear the baseline + ``points`` on each fold, and on all three.

    Each draw (a training of the recipe: a seed set) gives every image a verdict. A new draw is modelled object by
    object: each object's images take their verdicts together from one of the draws, each draw alike likely, and
    the objects independently of each other. This keeps what an object's images share (they fail together: the
    same object in new poses) and drops what a whole draw shares (a lucky set is lucky on every object), so the
    spread of a fold's count is, if anything, understated. The chance is exact, by convolving the objects'
    counts, not sampled.

    Parameters
    ----------
    draws : list of dict
        Per draw, ``{image_id: right}`` over the same images.
    objects : list of dict
        :func:`read_objects`'s rows (``image_id``, ``object_id``, ``fold``).
    baseline : dict
        ``{image_id: right}`` for the geometric baseline, which does not vary.
    points : float
        The margin over the baseline a fold must reach, as a share of its images.

    Returns
    -------
    chance : dict
        Per fold (``"0"``, ...) a dict of ``images``, ``baseline`` and ``need`` (images right), the draws'
        ``counts`` and ``chance`` (of a new draw reaching ``need``); ``"all"``: the chance of every fold at once.

    Examples
    --------
    >>> objs = [dict(image_id=f"i{k}", object_id=f"o{k // 2}", fold="0") for k in range(4)]
    >>> draws = [{"i0": True, "i1": True, "i2": True, "i3": False}, {"i0": False, "i1": False, "i2": True, "i3": True}]
    >>> r = clear_chance(draws, objs, {"i0": True, "i1": True, "i2": False, "i3": False}, points=0.25)
    >>> r["0"]["need"], r["0"]["counts"], r["0"]["chance"]  # 3 of 4; o0 gives 2 or 0, o1 gives 1 or 2
    (3, [3, 2], 0.5)
    """
    out, every = {}, 1.0
    for fold in sorted({o["fold"] for o in objects}):
        rows = [o for o in objects if o["fold"] == fold]
        n, base = len(rows), sum(bool(baseline[o["image_id"]]) for o in rows)
        # The smallest count at or over the target; the tolerance keeps 0.95 of 20 at 19, not 20.
        need = int(np.ceil((base / n + points) * n - 1e-9))
        pmf = np.ones(1)
        for obj in sorted({o["object_id"] for o in rows}):
            ids = [o["image_id"] for o in rows if o["object_id"] == obj]
            counts = np.array([sum(bool(d[i]) for i in ids) for d in draws])
            pmf = np.convolve(pmf, np.bincount(counts, minlength=len(ids) + 1) / len(draws))
        chance = float(pmf[need:].sum()) if need < len(pmf) else 0.0
        out[fold] = dict(images=n, baseline=base, need=need, chance=chance,
                         counts=[sum(bool(d[o["image_id"]]) for o in rows) for d in draws])
        every *= chance
    out["all"] = every
    return out


def vote_draws(out: Path, rows: dict, sizes, draws: int, rng: np.random.Generator) -> dict:
    """What ``train --members K`` would reach, from runs already trained: groups of ``K`` finished single-run rows
    voting together as ``annotate -m`` pools them, Pix2Pix alone.

    Parameters
    ----------
    out : Path
        The benchmark's folder; each group's labels and verdicts are kept in ``OUT/vote_draws/`` and reused while
        its runs and held-out photos are the same.
    rows : dict
        Recipe name -> its finished rows, one per fold (:func:`finished_row`), each of one run, all labelled with
        the same ``annotate`` options.
    sizes : sequence of int
        Each a ``K``: rows in a group, at most ``len(rows)``.
    draws : int
        Groups per fold and ``K``. Each fold draws its own (its runs trained on their own), ``K`` distinct rows at a
        time.
    rng : numpy.random.Generator
        Drawn from fold by fold, then size by size, group by group.

    Returns
    -------
    verdicts : dict
        ``K`` -> a list of ``draws`` dicts, each ``{image_id: right}`` over every fold: the ``d``-th group of each
        fold, merged (the folds train apart, so their ``d``-th groups together make a draw as :func:`clear_chance`
        takes one).
    """
    from pix2grasp.annotator.annotate import annotate
    from pix2grasp.datasets.problems import Problems

    names = list(rows)
    if not all(1 <= size <= len(names) for size in sizes):
        raise SystemExit(f"--members {' '.join(map(str, sizes))}: groups of 1 to {len(names)} of the --recipes given")
    recipe = RECIPES[names[0]]
    options = annotate_options(recipe)
    if any(annotate_options(RECIPES[n]) != options for n in names):
        raise SystemExit("--members: the --recipes must be labelled alike (the same annotate options)")
    ensembles = [n for n, found in rows.items() if any(" " in r["run"] for r in found)]
    if ensembles:
        raise SystemExit(f"--members: {ensembles[0]!r} is an ensemble already: give single-run rows")
    verdicts = {size: [{} for _ in range(draws)] for size in sizes}
    for k, fold in enumerate(sorted({r["fold"] for found in rows.values() for r in found})):
        for size, d in product(sizes, range(draws)):
            group = sorted(rng.choice(len(names), size=size, replace=False).tolist())
            runs = [Path(rows[names[g]][k]["run"]) for g in group]
            _, held, _ = fold_dirs(out, names[group[0]], fold, recipe.get("held_depth", True))
            dest = out / "vote_draws" / f"fold{fold}_{size}_{d}"
            record = dest / "verdicts.json"
            models = [str(r / scored_model(recipe)) for r in runs]
            kept = json.loads(record.read_text()) if record.is_file() else {}
            if (kept.get("models"), kept.get("held")) != (models, str(held)):
                annotate(models, held, fresh(dest), device="cpu", progress=False, problems=Problems(echo=None),
                         route_mode="auto", **{"fallback": None, **options})
                kept = dict(models=models, held=str(held), right=score(dest, held, pix2pix_only=True)[1])
                record.write_text(json.dumps(kept))
            verdicts[size][d].update(kept["right"])
            print(f"    fold {fold}, {size} voting, draw {d}: rows {', '.join(map(str, group))}: "
                  f"{sum(kept['right'].values())} of {len(kept['right'])}", flush=True)
    return verdicts


def print_reach(results: Path, recipes: list[str], objects: list[dict], members: tuple = (), groups: int = 10,
                draw_seed: int = 0) -> None:
    """:func:`clear_chance` of the finished ``recipes`` taken as draws of one recipe, alone and ranked in; for each
    of ``members``, of ``groups`` groups a fold of that many of them voting (:func:`vote_draws`, seeded by
    ``draw_seed``)."""
    done = read_results(results)
    folds = sorted({o["fold"] for o in objects})
    rows = {}
    for name in recipes:
        found = [finished_row(done, name, f) for f in folds]
        if None in found:
            raise SystemExit(f"--reach: {name!r} has no finished fold {folds[found.index(None)]} in {results}: "
                             "run the benchmark on it first, without --reach")
        rows[name] = found
    baseline = {k: v for r in next(iter(rows.values())) for k, v in r["baseline_correct"].items()}
    for column, label in (("alone_correct", "Pix2Pix alone"), ("ranked_correct", "the baseline ranked in")):
        if not all(column in r for found in rows.values() for r in found):
            continue
        draws = [{k: v for r in found for k, v in r[column].items()} for found in rows.values()]
        c = clear_chance(draws, objects, baseline)
        print(f"{label}, {len(draws)} draws: " + "; ".join(
            f"fold {f} needs {c[f]['need']} of {c[f]['images']} (baseline {c[f]['baseline']}), draws "
            f"{'/'.join(map(str, c[f]['counts']))}, chance {c[f]['chance']:.1%}" for f in folds)
            + f"; every fold {c['all']:.1%}", flush=True)
    voted = vote_draws(results.parent, rows, members, groups, np.random.default_rng(draw_seed)) if members else {}
    for size, votes in voted.items():
        c = clear_chance(votes, objects, baseline)
        print(f"{size} of them voting, {groups} draws a fold, Pix2Pix alone: " + "; ".join(
            f"fold {f} draws {'/'.join(map(str, c[f]['counts']))} (mean {np.mean(c[f]['counts']):.2f}, "
            f"{np.mean(np.array(c[f]['counts']) >= c[f]['need']):.0%} at {c[f]['need']}), chance {c[f]['chance']:.1%}"
            for f in folds) + f"; every fold {c['all']:.1%}", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, required=True, help="The Cornell sample (pcd0100-pcd0159).")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--recipes", nargs="*", choices=list(RECIPES),
                    help="Default: the README's real-data recipe (pairs' defaults, depth masks, without validation; "
                         "train's defaults, one generator of 1,000 steps, seed 0), labelled with annotate's defaults "
                         "(the top, the dent limit, the span limit on the top); with --reach, its eighteen seeds.")
    ap.add_argument("--steps", type=int, help="Override the training steps of every recipe.")
    ap.add_argument("--markdown", action="store_true", help="Also print the rows as a Markdown table.")
    ap.add_argument("--no-every-checkpoint", action="store_true",
                    help="Score only the final model, not each saved checkpoint too (a third of the passes): for rows "
                         "that change annotate's options over cached runs. The runs' intermediate checkpoints are "
                         "then deleted once trained (latest.pt and best.pt stay).")
    ap.add_argument("--rescore", action="store_true",
                    help="Score finished folds again from their cached runs (columns added since they ran).")
    ap.add_argument("--reach", action="store_true",
                    help="Take the finished --recipes as draws of one recipe (its seed sets) and print how often a "
                         "new draw would clear the baseline + 15 points on each fold and on all (no training).")
    ap.add_argument("--members", nargs="*", type=int, default=(),
                    help="With --reach: also groups of each of these many of the --recipes (single runs) voting "
                         "together as annotate -m pools them, labelled once per group and held-out fold (no "
                         "training): how often train --members K would clear the bar.")
    ap.add_argument("--draws", type=int, default=10, help="With --members: groups drawn a fold, for each size.")
    ap.add_argument("--draw-seed", type=int, default=0, help="With --members: the seed of the groups' draw.")
    args = ap.parse_args()
    if args.members and not args.reach:
        ap.error("--members needs --reach")
    if args.reach:
        print_reach(args.out / "results.jsonl", args.recipes or list(README_SEEDS), read_objects(), args.members,
                    args.draws, args.draw_seed)
        return
    args.recipes = args.recipes or [next(iter(README_SEEDS))]
    import torch

    torch.set_num_threads(2)
    objects = read_objects()
    args.out.mkdir(parents=True, exist_ok=True)
    for variant, r in routing_accuracy(args.data, objects).items():
        masks = ROUTING_VARIANTS[variant] + (f" ({r['widest']:.0f} px)" if r["widest"] else "")
        print(f"routing (whole image, hand labels{masks}): {r['all']:.1%} overall; regular {r['regular']:.1%} "
              f"of {r['regular_images']}, irregular {r['irregular']:.1%} of {r['irregular_images']}; "
              f"wrong: {' '.join(r['wrong'])}", flush=True)
    results = args.out / "results.jsonl"
    done = read_results(results)
    folds = sorted({o["fold"] for o in objects})
    print(f"{'recipe':24s} {'alone':>14s} {'+fallback':>14s} {'translate':>10s} {'keep':>7s} "
          f"{'latest.pt':>14s} {'baseline':>14s} {'margin min':>10s} {'train min':>9s}")
    table = []
    for name in args.recipes:
        recipe = RECIPES[name] if args.steps is None else {**RECIPES[name],
                                                          "train": {**RECIPES[name]["train"], "steps": args.steps}}
        tag = name if args.steps is None else f"{name}@{args.steps}"
        rows = []
        for fold in folds:
            row = finished_row(done, tag, fold)
            if row is None or args.rescore:
                row = run_fold(args.data, args.out, tag, recipe, objects, fold, not args.no_every_checkpoint)
                with results.open("a") as f:
                    f.write(json.dumps(row) + "\n")
            if "alone_pool" not in row:  # a row from before the column: its labels are on disk, no training needed
                _, held, work = fold_dirs(args.out, tag, fold, recipe.get("held_depth", True))
                row["alone_pool"] = pool_accuracy(work, held)
            rows.append(row)
        s = summarise(rows)
        print(f"{tag:24s} {s['alone']:6.1%} ({s['alone_worst']:5.1%}) {s['fallback']:6.1%} ({s['fallback_worst']:5.1%}) "
              f"{s['translate']:10.1%} {s['keep']:7.1%} {s['latest']:6.1%} ({s['latest_worst']:5.1%}) "
              f"{s['baseline']:6.1%} ({s['baseline_worst']:5.1%}) "
              f"{s['margin_worst']:+10.1%} {s['train_minutes_max']:9.1f}", flush=True)
        if "every_votes" in s:
            print(f"    every checkpoint (mean over folds): by votes {s['every_votes']:.1%}, by the ranker "
                  f"{s['every_learned']:.1%}; the ranker better on {s['every_better']}, worse on {s['every_worse']} "
                  f"of {s['every_checkpoints']} checkpoints", flush=True)
        print(f"    any of the ranked pool right (a perfect ranker): {s['alone_pool']:.1%} (folds "
              + ", ".join(f"{r['alone_pool']:.1%}" for r in rows) + ")", flush=True)
        if "ranked" in s:
            print(f"    the baseline ranked in (annotate --fallback ranked): {s['ranked']:.1%} ({s['ranked_worst']:.1%}), "
                  f"margin min {s['ranked_margin_worst']:+.1%}, {s['ranked_right']} images right (Pix2Pix alone "
                  f"{s['alone_right']})" + (f"; every checkpoint {s['every_ranked']:.1%}, better than the ranker alone "
                                            f"on {s['every_ranked_better']}, worse on {s['every_ranked_worse']}"
                                            if "every_ranked" in s else ""), flush=True)
        b = by_shape(rows, objects)
        print("    per shape (all folds): " + "; ".join(
            f"{k if k != 'alone' else 'auto'} regular {b[k + '_regular']:.1%} irregular {b[k + '_irregular']:.1%}"
            for k in ("alone", "translate", "keep", "baseline")), flush=True)
        table.append(f"| {tag} | {s['alone']:.1%} ({s['alone_worst']:.1%}) | {s['fallback']:.1%} | "
                     f"{s['translate']:.1%} | {s['keep']:.1%} | {s['latest']:.1%} ({s['latest_worst']:.1%}) | "
                     + (f"{s['every_votes']:.1%} / {s['every_learned']:.1%} | " if "every_votes" in s else "| ")
                     + f"{s['baseline']:.1%} ({s['baseline_worst']:.1%}) | {s['train_minutes_max']:.1f} |")
    if args.markdown:
        print("| recipe | Pix2Pix alone | + fallback | `--route translate` | `--route keep` | final weights | "
              "every checkpoint, votes / ranker | baseline | train min |\n|---|---|---|---|---|---|---|---|---|\n"
              + "\n".join(table))


if __name__ == "__main__":
    main()
