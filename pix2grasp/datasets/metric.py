"""The rectangle metric (Jiang, Moseson, Saxena 2011), as GG-CNN and GR-ConvNet compute it.

A predicted rectangle is correct when, for at least one ground-truth
rectangle of its image, the angle difference modulo pi is below the angle
threshold (default 30 deg) and the Jaccard index exceeds the IoU threshold
(default strictly greater than 0.25). An image is correct when one of its
top-k predictions is (k = 1: the top-ranked one); an image with no
prediction is wrong. Everything is vectorised over rectangle pairs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from .geometry import angle_difference, corners_to_params, rectangle_iou

__all__ = ["match_rectangles", "evaluate_rectangles", "Evaluation"]


def _pairs_by_image(pred_image: np.ndarray, gt_image: np.ndarray, n_images: int):
    """Index pairs (pred, gt) of every prediction with every ground truth of its image."""
    order = np.argsort(gt_image, kind="stable")
    count = np.bincount(gt_image, minlength=n_images)
    start = np.cumsum(count) - count
    rep = count[pred_image]
    pred_idx = np.repeat(np.arange(len(pred_image)), rep)
    offset = np.arange(rep.sum()) - np.repeat(np.cumsum(rep) - rep, rep)
    gt_idx = order[start[pred_image[pred_idx]] + offset]
    return pred_idx, gt_idx


def match_rectangles(pred, pred_image, gt, gt_image, iou_threshold: float = 0.25, angle_threshold: float = 30.0):
    """Which predictions match a ground-truth rectangle of their image.

    Parameters
    ----------
    pred : array_like, shape (P, 4, 2)
        Predicted corners, px.
    pred_image : array_like of int, shape (P,)
        Image index of each prediction, in ``0 .. n_images-1``.
    gt : array_like, shape (G, 4, 2)
        Ground-truth corners, px.
    gt_image : array_like of int, shape (G,)
    iou_threshold : float
        A match needs IoU strictly greater than this.
    angle_threshold : float
        A match needs an angle difference (mod 180) strictly below this, degrees.

    Returns
    -------
    correct : ndarray of bool, shape (P,)
    best_iou : ndarray of float64, shape (P,)
        Largest IoU over the ground truths within the angle threshold (0 if none).

    References
    ----------
    Jiang, Moseson, Saxena, "Efficient grasping from RGBD images", ICRA 2011.

    Examples
    --------
    >>> r = np.array([[[0, 0], [4, 0], [4, 2], [0, 2]]], float)
    >>> match_rectangles(r, [0], r + [1, 0], [0])[0].tolist()
    [True]
    """
    pred = np.asarray(pred, dtype=np.float64).reshape(-1, 4, 2)
    gt = np.asarray(gt, dtype=np.float64).reshape(-1, 4, 2)
    pred_image = np.asarray(pred_image, dtype=np.int64)
    gt_image = np.asarray(gt_image, dtype=np.int64)
    n_images = int(max(pred_image.max(initial=-1), gt_image.max(initial=-1)) + 1)
    pi, gi = _pairs_by_image(pred_image, gt_image, n_images)
    correct = np.zeros(len(pred), dtype=bool)
    best = np.zeros(len(pred))
    if len(pi) == 0:
        return correct, best
    theta_p = corners_to_params(pred)[:, 2]
    theta_g = corners_to_params(gt)[:, 2]
    angle_ok = angle_difference(theta_p[pi], theta_g[gi]) < np.radians(angle_threshold)
    # IoU only where the angle already passes: the cheap test prunes the exact one.
    iou = np.zeros(len(pi))
    if angle_ok.any():
        iou[angle_ok] = rectangle_iou(pred[pi[angle_ok]], gt[gi[angle_ok]])
    np.maximum.at(best, pi, iou)
    np.logical_or.at(correct, pi, angle_ok & (iou > iou_threshold))
    return correct, best


@dataclass
class Evaluation:
    """Per-image results of the rectangle metric.

    Attributes
    ----------
    image_id : ndarray of str, shape (n,)
        Every ground-truth image.
    correct : ndarray of bool, shape (n,)
    has_prediction : ndarray of bool, shape (n,)
    best_iou : ndarray of float64, shape (n,)
        Best IoU among the image's top-k predictions (angle-qualified).
    unmatched_predictions : int
        Predictions for images that have no ground truth (ignored).
    """

    image_id: np.ndarray
    correct: np.ndarray
    has_prediction: np.ndarray
    best_iou: np.ndarray
    unmatched_predictions: int = 0

    @property
    def images(self) -> int:
        return len(self.image_id)

    @property
    def n_correct(self) -> int:
        return int(self.correct.sum())

    @property
    def accuracy(self) -> float:
        """Share of images whose top-k predictions include a correct one (0 with no images)."""
        return float(self.correct.mean()) if self.images else 0.0

    @property
    def missing(self) -> int:
        """Images with no prediction (counted wrong)."""
        return int((~self.has_prediction).sum())

    def breakdown(self, categories) -> dict[str, dict]:
        """Accuracy per category.

        Parameters
        ----------
        categories : mapping or array_like
            ``image_id -> category``, or an array aligned with ``image_id``.

        Returns
        -------
        dict
            ``category -> {'images', 'correct', 'accuracy'}``.
        """
        if isinstance(categories, dict):
            cats = np.array([str(categories[i]) if categories.get(i) is not None else "(none)"
                             for i in self.image_id])
        else:
            cats = np.asarray(categories, dtype=str)
        out = {}
        for c in np.unique(cats):
            sel = cats == c
            out[str(c)] = {
                "images": int(sel.sum()),
                "correct": int(self.correct[sel].sum()),
                "accuracy": float(self.correct[sel].mean()),
            }
        return out

    def summary(self) -> dict:
        """``accuracy`` (fraction), ``images``, ``correct``, ``missing``, ``unmatched_predictions``."""
        return {
            "accuracy": self.accuracy,
            "images": self.images,
            "correct": self.n_correct,
            "missing": self.missing,
            "unmatched_predictions": self.unmatched_predictions,
        }

    def to_table(self) -> pa.Table:
        """One row per image: image_id, correct, has_prediction, best_iou."""
        return pa.table(
            {
                "image_id": pa.array(self.image_id.astype(str), pa.string()),
                "correct": pa.array(self.correct),
                "has_prediction": pa.array(self.has_prediction),
                "best_iou": pa.array(self.best_iou),
            }
        )


def evaluate_rectangles(
    pred,
    pred_image_id,
    pred_rank,
    gt,
    gt_image_id,
    top_k: int = 1,
    iou_threshold: float = 0.25,
    angle_threshold: float = 30.0,
) -> Evaluation:
    """Image accuracy of ranked predictions against ground truth.

    Parameters
    ----------
    pred : array_like, shape (P, 4, 2)
        Predicted corners, px.
    pred_image_id : array_like of str, shape (P,)
    pred_rank : array_like of int, shape (P,)
        0 = top-ranked prediction of its image.
    gt : array_like, shape (G, 4, 2)
        Ground-truth (positive) corners, px.
    gt_image_id : array_like of str, shape (G,)
    top_k : int
        Predictions of rank below ``top_k`` are considered.
    iou_threshold, angle_threshold : float
        See :func:`match_rectangles`.

    Returns
    -------
    Evaluation

    References
    ----------
    Jiang, Moseson, Saxena (2011), as GG-CNN and GR-ConvNet compute it (module docstring).

    Examples
    --------
    >>> r = np.array([[[0, 0], [4, 0], [4, 2], [0, 2]]], float)
    >>> evaluate_rectangles(r, ["a"], [0], np.concatenate([r, r]), ["a", "b"]).accuracy
    0.5
    """
    if top_k < 1:
        raise ValueError(f"top_k must be at least 1, got {top_k}")
    gt_ids = np.asarray(gt_image_id, dtype=str)
    pred_ids = np.asarray(pred_image_id, dtype=str)
    images, gt_index = np.unique(gt_ids, return_inverse=True)
    keep = np.asarray(pred_rank) < top_k
    pos = np.searchsorted(images, pred_ids)
    known = (pos < len(images)) & (images[np.minimum(pos, len(images) - 1)] == pred_ids) if len(images) else keep & False
    sel = keep & known
    pred = np.asarray(pred, dtype=np.float64).reshape(-1, 4, 2)[sel]
    pred_index = pos[sel]
    ok, best = match_rectangles(pred, pred_index, gt, gt_index, iou_threshold, angle_threshold)
    correct = np.zeros(len(images), dtype=bool)
    np.logical_or.at(correct, pred_index, ok)
    has = np.zeros(len(images), dtype=bool)
    has[pred_index] = True
    best_iou = np.zeros(len(images))
    np.maximum.at(best_iou, pred_index, best)
    return Evaluation(images, correct, has, best_iou, unmatched_predictions=int((keep & ~known).sum()))
