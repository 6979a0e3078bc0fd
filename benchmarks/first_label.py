"""Post-hoc variants of the first label, over the real-photo benchmark's saved labels: no training, no labelling.

``benchmarks/real_photos.py`` keeps each fold's labels as annotate wrote them
(``OUT/<row>/fold<k>/annotate_alone/annotations.parquet``): the five labels of each held-out image, which are
annotate's whole rank pool, in its order, after the seat. Three ways of choosing or shaping the first of them are
scored on those files against the folds' Cornell positives (Pix2Pix alone, the rectangle metric):

* ``sizes`` - the first label's opening ``w`` and jaw ``h`` scaled by ``a`` and ``b`` about its centre;
* ``support`` - the five reordered by ``logit(rank score) + w log(votes)``
  (:func:`pix2grasp.datasets.ranking.rank_key`, annotate's ``--support-weight``) for each ``w`` of a grid;
* ``stacked`` - a logistic fit, on the other folds' labels right and wrong, of the columns the annotations
  store (the ranker's log-odds, the votes, the extraction score, the seat, the route, the shape); its best first.
  The other folds' labels were drawn by runs that trained on the scored fold's images, so this estimate favours
  it over what a split inside ``train`` would give.

and, for the rows of an ensemble's members labelled one by one (``--members``: each a single-seed row),

* ``agreement`` - the members' first labels, the one the most other members' first labels match by the metric
  itself first (ties: the higher rank score), against the members alone.

Each setting is chosen for each fold on the other two folds (the rows given pooled: one recipe's seeds) and
scored on that fold, so no fold picks its own; ties go to the setting nearest annotate's. Run (after the rows
exist, e.g. the bundled recipe's twelve seeds)::

    python benchmarks/first_label.py --out /tmp/real
    python benchmarks/first_label.py --out /tmp/real --rows "region sizes-as-drawn 3 seeds 1000 steps ..."
    python benchmarks/first_label.py --out /tmp/real --members "... seed0 ..." "... seed1 ..." "... seed2 ..."
"""

from __future__ import annotations

import argparse
from itertools import product
from pathlib import Path

import numpy as np

from real_photos import BUNDLED_SEEDS, fold_dirs

FOLDS = ("0", "1", "2")
SIZE_FACTORS = (0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2)
SUPPORT_WEIGHTS = (0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 5.0)
#: The stacked fit's L2 penalty on its standardised weights (:func:`~pix2grasp.datasets.ranking.fit_logistic`).
STACKED_L2 = 5e-3
#: The bundled recipe as it ships (the top span), seeds 0-11: the default rows.
BUNDLED_ROWS = tuple(name for name in BUNDLED_SEEDS if " top span " in name)


def read_fold(out: Path, row: str, fold: str) -> dict:
    """One fold's stored Pix2Pix labels of ``row`` with each label's verdict and each image's group.

    Returns
    -------
    labels : dict of ndarray, length N
        ``image`` (int, the image's index within the fold's row), ``rect_index``, ``params`` (N, 5),
        ``rank_score``, ``support``, ``score``, ``seat_shift``, ``translated`` (bool), ``right`` (bool, the
        rectangle metric against the image's positives), and ``gt`` / ``gt_image``: the positives (G, 4, 2)
        and their image index.
    """
    import pyarrow as pa

    from pix2grasp.datasets.cornell import label_path_for_image, read_cornell_rectangles
    from pix2grasp.datasets.geometry import params_to_corners
    from pix2grasp.datasets.metric import match_rectangles
    from pix2grasp.datasets.tables import read_table

    _, held, work = fold_dirs(out, row, fold)
    labels = work / "annotate_alone" / "annotations.parquet"
    if not labels.is_file():
        raise SystemExit(f"{labels} is missing: run benchmarks/real_photos.py --out {out} --recipes {row!r} first")
    table = read_table(labels)
    keep = (np.array(table.column("status").to_pylist()) == "ok") & (
        np.array(table.column("source").to_pylist()) == "pix2pix")
    table = table.filter(pa.array(keep))
    col = {name: np.array(table.column(name).to_pylist()) for name in table.column_names}
    names, image = np.unique(col["image"], return_inverse=True)
    positives = [read_cornell_rectangles(label_path_for_image(held / name)) for name in names]
    gt = np.concatenate(positives).reshape(-1, 4, 2)
    gt_image = np.repeat(np.arange(len(names)), [len(p) for p in positives])
    params = np.column_stack([col[k] for k in ("x", "y", "theta", "h", "w")]).astype(np.float64)
    right, _ = match_rectangles(params_to_corners(params), image, gt, gt_image)
    return dict(image=image, rect_index=col["rect_index"], params=params, rank_score=col["rank_score"],
                support=col["support"], score=col["score"], seat_shift=col["seat_shift"],
                translated=col["route"] == "translate", right=right, gt=gt, gt_image=gt_image)


def first_of(image: np.ndarray, key: np.ndarray) -> np.ndarray:
    """Index of each image's label with the largest ``key`` (ties: the first stored), shape (images,)."""
    order = np.lexsort((np.arange(len(key)), -key, image))
    starts = np.flatnonzero(np.r_[True, image[order][1:] != image[order][:-1]])
    return order[starts]


def size_counts(fold: dict) -> np.ndarray:
    """Images right with the first label's ``w`` times ``a`` and ``h`` times ``b``, shape (len(SIZE_FACTORS)**2,)."""
    from pix2grasp.datasets.geometry import params_to_corners
    from pix2grasp.datasets.metric import match_rectangles

    first = fold["params"][fold["rect_index"] == 0]
    image = fold["image"][fold["rect_index"] == 0]
    grid = np.array(list(product(SIZE_FACTORS, SIZE_FACTORS)))  # (a, b)
    scaled = np.repeat(first[None], len(grid), axis=0)
    scaled[..., 4] *= grid[:, :1]
    scaled[..., 3] *= grid[:, 1:]
    n = int(fold["image"].max()) + 1
    # every (setting, image) pair is an image of its own for the metric
    ids = (np.arange(len(grid))[:, None] * n + image[None]).ravel()
    gt_ids = (np.arange(len(grid))[:, None] * n + fold["gt_image"][None]).ravel()
    right, _ = match_rectangles(params_to_corners(scaled.reshape(-1, 5)), ids,
                                np.tile(fold["gt"], (len(grid), 1, 1)), gt_ids)
    return right.reshape(len(grid), -1).sum(axis=1)


def support_counts(fold: dict) -> np.ndarray:
    """Images right with the labels ordered by each of :data:`SUPPORT_WEIGHTS`, shape (len(SUPPORT_WEIGHTS),)."""
    from pix2grasp.datasets.ranking import rank_key

    chance = fold["rank_score"].astype(np.float64)
    return np.array([fold["right"][first_of(fold["image"], rank_key(chance, fold["support"], w))].sum()
                     for w in SUPPORT_WEIGHTS])


def stacking_features(fold: dict) -> np.ndarray:
    """The columns the stacked fit weighs, shape (N, 8), float64: the ranker's log-odds, log votes, log of the votes
    over the image's most, the extraction score, the seat over the opening, translated, log h/w, log w over the
    image's median w."""
    image, w, h = fold["image"], fold["params"][:, 4], fold["params"][:, 3]
    p = np.clip(np.nan_to_num(fold["rank_score"].astype(np.float64), nan=0.5), 1e-6, 1 - 1e-6)
    votes = np.maximum(fold["support"].astype(np.float64), 1)
    most = np.zeros(image.max() + 1)
    np.maximum.at(most, image, votes)
    median_w = np.array([np.median(w[image == i]) for i in range(image.max() + 1)])
    return np.column_stack([np.log(p / (1 - p)), np.log(votes), np.log(votes / most[image]), fold["score"],
                            fold["seat_shift"] / w, fold["translated"], np.log(h / w), np.log(w / median_w[image])])


def nested(counts: dict, nearest: np.ndarray) -> tuple[list[int], list[int]]:
    """Each fold's setting chosen on the other folds' summed ``counts`` (fold -> (settings,)), ties to the smallest
    ``nearest``; returns the chosen indices and that fold's images right with it."""
    chosen = [int(np.lexsort((nearest, -sum(counts[j] for j in FOLDS if j != k)))[0]) for k in FOLDS]
    return chosen, [int(counts[k][i]) for k, i in zip(FOLDS, chosen)]


def report(out: Path, rows: list[str]) -> None:
    """Print each variant's pooled counts, its choice for each fold on the others and the nested total."""
    from pix2grasp.datasets.ranking import fit_logistic

    folds = {(row, k): read_fold(out, row, k) for row in rows for k in FOLDS}
    now = {k: sum(int(folds[(r, k)]["right"][folds[(r, k)]["rect_index"] == 0].sum()) for r in rows) for k in FOLDS}
    images = sum(int(f["image"].max()) + 1 for f in folds.values())
    print(f"{len(rows)} rows, {images} held-out images with a label; annotate's first label right on "
          f"{sum(now.values())} (folds {', '.join(str(now[k]) for k in FOLDS)})")
    grid = list(product(SIZE_FACTORS, SIZE_FACTORS))
    weights = np.array(SUPPORT_WEIGHTS)
    for name, settings, count, nearest in (
            ("sizes (a on w, b on h)", grid, size_counts, np.abs(np.array(grid) - 1).sum(axis=1)),
            ("support weight", SUPPORT_WEIGHTS, support_counts, np.abs(np.log((weights + 0.01) / 1.01)))):
        counts = {k: sum(count(folds[(r, k)]) for r in rows) for k in FOLDS}
        pooled = sum(counts.values())
        chosen, right = nested(counts, nearest)
        best = np.argsort(-pooled, kind="stable")[:5]
        print(f"{name}: best pooled {', '.join(f'{settings[i]} {pooled[i]}' for i in best)}; chosen on the other "
              f"folds {', '.join(str(settings[i]) for i in chosen)}: {sum(right)} ({', '.join(map(str, right))})")
    stacked = {}
    for k in FOLDS:
        train = [folds[(r, j)] for r in rows for j in FOLDS if j != k]
        mean, scale, w = fit_logistic(np.concatenate([stacking_features(f) for f in train]),
                                      np.concatenate([f["right"] for f in train]), l2=STACKED_L2)

        def score(x):  # the stacked fit's log-odds
            return (x - mean) / scale @ w[:-1] + w[-1]
        stacked[k] = sum(int(f["right"][first_of(f["image"], score(stacking_features(f)))].sum())
                         for f in (folds[(r, k)] for r in rows))
    print(f"stacked, fitted on the other folds' labels: {sum(stacked.values())} "
          f"({', '.join(str(stacked[k]) for k in FOLDS)})")


def agreement(params: np.ndarray) -> np.ndarray:
    """How many of the other rectangles (M, 5) each one matches by the rectangle metric, shape (M,), int."""
    from pix2grasp.datasets.geometry import params_to_corners
    from pix2grasp.datasets.metric import match_rectangles

    m = len(params)
    corners = params_to_corners(params)
    pred, truth = np.repeat(np.arange(m), m), np.tile(np.arange(m), m)
    # each pair (a, b) is an image of its own: a's rectangle against b's as the ground truth
    right, _ = match_rectangles(corners[pred], np.arange(m * m), corners[truth], np.arange(m * m))
    return right.reshape(m, m).sum(axis=1) - 1


def report_agreement(out: Path, members: list[str]) -> None:
    """Print, per fold, the images right with the members' first labels chosen by :func:`agreement`, and alone."""
    chosen, alone = [], []
    for k in FOLDS:
        folds = [read_fold(out, row, k) for row in members]
        firsts = [f["rect_index"] == 0 for f in folds]
        images = np.unique(np.concatenate([f["image"][m] for f, m in zip(folds, firsts)]))
        right = 0
        for image in images:
            at = [np.flatnonzero(m & (f["image"] == image)) for f, m in zip(folds, firsts)]
            have = [(f, i[0]) for f, i in zip(folds, at) if len(i)]
            params = np.array([f["params"][i] for f, i in have])
            rank = np.nan_to_num(np.array([f["rank_score"][i] for f, i in have], dtype=np.float64), nan=-1.0)
            best = np.lexsort((-rank, -agreement(params)))[0]
            right += int(have[best][0]["right"][have[best][1]])
        chosen.append(right)
        alone.append([int(f["right"][m].sum()) for f, m in zip(folds, firsts)])
    print(f"{len(members)} members' first labels by agreement: {sum(chosen)} ({', '.join(map(str, chosen))}); "
          f"each member alone: {', '.join(str(sum(a[j] for a in alone)) for j in range(len(members)))}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, required=True, help="real_photos.py's --out, with the rows' folds done.")
    ap.add_argument("--rows", nargs="*", default=list(BUNDLED_ROWS),
                    help="Benchmark rows pooled as one recipe's draws (default: the bundled recipe's twelve seeds).")
    ap.add_argument("--members", nargs="*", help="Single-seed rows of one ensemble's members: score 'agreement'.")
    args = ap.parse_args()
    if args.members:
        report_agreement(args.out, args.members)
    else:
        report(args.out, args.rows)


if __name__ == "__main__":
    main()
