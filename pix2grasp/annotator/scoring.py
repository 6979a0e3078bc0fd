"""Grasp accuracy of generated crops: what Pix2Pix validation and the ablations report.

For each validation image the generated crops' rectangles are extracted,
mapped back to the source image's pixels and scored with the rectangle
metric against every ground-truth positive of that image:

* ``accuracy`` - what ``annotate`` writes: the crops go through
  :func:`~.annotate.label_image` with the crop's own object mask, routed as
  ``annotate`` routes by default (the dent limit; the model's span limit and
  where it moves a regular object: the centroid of its top where the pairs
  hold one, else of its mask), refined as the model's ``refine`` says, and
  the first label is scored: ``best.pt`` follows it;
* ``accuracy_raw`` - the voted rectangle as drawn (a rejected extraction counts wrong);
* ``accuracy_refined`` - its h and w set to the training medians, its
  position and angle the generator's own; with ``accuracy`` it separates
  the angle the generator got right from its placement;
* ``baseline_accuracy`` - the geometric baseline (``label_image`` with no
  candidate and the geometric fallback: centroid, opening across the minor
  axis, the training median plate size), the floor to beat.
"""

from __future__ import annotations

import numpy as np

from ..datasets.crop import SquareCrop
from ..datasets.drawing import RectangleStyle
from ..datasets.geometry import params_to_corners
from ..datasets.metric import evaluate_rectangles
from .annotate import label_image
from .routing import MAX_CONCAVITY, refine

__all__ = ["grasp_scores"]


def grasp_scores(fake: np.ndarray, val, index, cfg, filled: bool = True, ranker=None) -> dict:
    """Rectangle-metric scores of generated crops (see the module notes).

    Parameters
    ----------
    fake : ndarray, shape (N, S, S, 3) or (N, V, S, S, 3), uint8
        Generator outputs for ``val.A[index]``; with V views (or samples) per
        image, their rectangles vote as in ``annotate``.
    val : PairData
        Validation pairs (inputs, masks, manifest rows with crop boxes and ground truth).
    index : array_like of int, shape (N,)
    cfg : TrainConfig
        Colours, thickness and the median plate size.
    filled : bool
        Also read marks with no readable outline as filled patches, as ``annotate`` does.
    ranker : GraspRanker, optional
        The run's ranker (``train`` fits one only with ``rank='learned'``); None: by votes.

    Returns
    -------
    dict
        ``accuracy``, ``accuracy_raw``, ``accuracy_refined``, ``baseline_accuracy``, ``reject_rate``
        (images none of whose outputs gave a rectangle), ``images``.
    """
    fake = np.asarray(fake)
    if fake.ndim == 4:
        fake = fake[:, None]
    style = RectangleStyle.from_dict(cfg.style)
    preds = {"raw": [], "refined": [], "pipeline": [], "baseline": []}
    gt, gt_ids = [], []
    rejected = 0
    for k, i in enumerate(index):
        row = val.rows[i]
        crop = SquareCrop(row["crop_x0"], row["crop_y0"], row["crop_size"], row["size"])
        image_id = row["image_id"]
        g = np.asarray(row["gt_corners"], dtype=float).reshape(-1, 4, 2)
        gt.append(g)
        gt_ids += [image_id] * len(g)
        # label_image in the crop's own frame, with the crop's mask: the annotator's path, at validation's cost.
        frame = SquareCrop(0, 0, val.size, val.size)
        common = dict(median_h=cfg.median_h, median_w=cfg.median_w, mask=val.mask[i] > 127, max_labels=1,
                      refine_mode=cfg.refine, ranker=ranker, max_opening=cfg.opening_p95 or None,
                      translate_to=cfg.translate_to, top_span=cfg.top_span,
                      top=val.top[i] > 127 if val.has_top[i] else None,
                      max_concavity=MAX_CONCAVITY * crop.factor)  # annotate's limit is in the photo's pixels
        labels = [lab for lab in label_image(val.A[i], list(fake[k]), style, frame, filled=filled, **common) if lab.ok]
        if labels:
            voted = labels[0].voted[None]
            preds["pipeline"].append((image_id, crop.to_source(params_to_corners(labels[0].params[None]))))
            preds["raw"].append((image_id, crop.to_source(params_to_corners(voted))))
            sized = refine(voted, "fixed", h=cfg.median_h, w=cfg.median_w)
            preds["refined"].append((image_id, crop.to_source(params_to_corners(sized))))
        else:
            rejected += 1
        base = label_image(val.A[i], [], style, frame, fallback="geometric", **common)
        if base:
            preds["baseline"].append((image_id, crop.to_source(params_to_corners(base[0].params[None]))))
    gt = np.concatenate(gt) if gt else np.zeros((0, 4, 2))
    out = {"images": len(index), "reject_rate": rejected / max(len(index), 1)}
    for key, name in (("raw", "accuracy_raw"), ("refined", "accuracy_refined"), ("pipeline", "accuracy"),
                      ("baseline", "baseline_accuracy")):
        p = preds[key]
        if p:
            corners = np.concatenate([c for _, c in p])
            ids = [i for i, _ in p]
            r = evaluate_rectangles(corners, ids, np.zeros(len(ids), int), gt, gt_ids)
            out[name] = r.accuracy
        else:
            out[name] = 0.0
    return out
