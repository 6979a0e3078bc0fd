"""A learned grasp ranker: how likely a rectangle is right, from the object mask alone.

The generator's views vote for several rectangles per image, and on real
photographs the best-supported one is often not the right one while one of the
next few is. The ranker scores each of them from what the object mask says
about it:

* the mask's occupancy along the opening, folded about the centre, at six
  distances from it (0 to 0.7 of the opening: between the jaws, at the jaws,
  past them), and how much it varies across the plate;
* the centre's distance from the centroid (over the square root of the area);
* the opening's angle to the minor axis, alone and weighted by the elongation;
* the opening over the minor extent, the opening over the plate size;
* the elongation and solidity, which place images on a common scale;
* where the centre lies between the mask's top and bottom rows in the image
  (0 to 1), squared, times the solidity and times the compactness (one less
  the elongation), and how far it lies from the mask's middle column, over
  the mask's width. These alone are tied to the image's axes, not the
  object's: a camera that looks at the table obliquely, as the Cornell rig
  does, shows an upright box's top face, where a top-down gripper closes,
  as the top strip of its mask, and a ranker fitted on such photos learns
  it. Fitted on another camera's photos, they weigh what that camera shows.

It is a logistic regression fitted on labelled images: their positives,
perturbed copies of them (shifted, turned, resized) and rectangles placed at
random on the object, each labelled right or wrong by the rectangle metric
against the image's positives. No pixel colour enters, so it carries from
one camera to another as far as the masks do, and the image-axis features
as far as the cameras look at the table alike. Fitting takes a second for
sixty images; the model is a few dozen numbers, stored in the checkpoint.

The ranker knows the mask, the votes know the generator: :func:`rank_order`
orders an image's labels by both, the ranker's odds times the votes by
default (:data:`SUPPORT_WEIGHT`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from .geometry import H, THETA, W, X, Y, angle_difference, corners_to_params, params_to_corners
from .metric import match_rectangles
from .objects import object_shape

__all__ = ["GraspRanker", "rectangle_features", "sample_candidates", "fit_ranker", "fit_logistic", "rank_key",
           "rank_order", "FEATURES", "SUPPORT_WEIGHT"]

#: Names of the columns of :func:`rectangle_features`.
FEATURES = (
    "occupancy_0.00", "occupancy_0.14", "occupancy_0.28", "occupancy_0.42", "occupancy_0.56", "occupancy_0.70",
    "occupancy_spread", "centre_distance", "centre_distance_sq", "elongated_alignment", "alignment",
    "elongation", "solidity", "opening_over_minor", "log_opening_over_plate",
    "row_in_mask", "row_in_mask_sq", "row_in_mask_solid", "row_in_mask_compact", "column_off_middle",
)
#: Weight of the log of a label's votes beside the ranker's log-odds (:func:`rank_order`). 1: the ranker's odds
#: times the votes, two pieces of evidence taken as independent; 0: the ranker alone.
SUPPORT_WEIGHT = 1.0
_ALONG = np.linspace(-0.7, 0.7, 11)  # fractions of the opening: the jaws are at +-0.5
_ACROSS = np.linspace(-0.5, 0.5, 5)  # fractions of the plate size


def rectangle_features(params, mask: np.ndarray, shape=None) -> np.ndarray:
    """What the object mask says about each rectangle (see the module notes).

    Parameters
    ----------
    params : array_like, shape (N, 5) or (5,)
        ``x, y, theta, h, w`` in the mask's frame (px, rad).
    mask : ndarray, shape (H, W), bool
        The object's mask.
    shape : ObjectShape, optional
        ``object_shape(mask)`` when the caller already has it.

    Returns
    -------
    features : ndarray, shape (N, 20), float64
        Columns named by :data:`FEATURES`; all are free of the image's scale.

    Examples
    --------
    >>> mask = np.zeros((40, 60), bool); mask[15:25, 10:50] = True
    >>> f = rectangle_features([[30, 20, np.pi / 2, 8, 20], [30, 20, 0, 8, 20]], mask)
    >>> f[:, FEATURES.index("alignment")].round(2).tolist()  # across the minor axis, then along the major
    [1.0, -1.0]
    >>> f[:, FEATURES.index("row_in_mask")].round(2).tolist()  # halfway between the mask's top and bottom rows
    [0.5, 0.5]
    """
    p = np.atleast_2d(np.asarray(params, dtype=np.float64))
    shape = object_shape(mask) if shape is None else shape
    if shape is None:
        raise ValueError("the mask is empty")
    cos, sin = np.cos(p[:, THETA]), np.sin(p[:, THETA])
    along = _ALONG[None, :, None] * p[:, W, None, None]
    across = _ACROSS[None, None, :] * p[:, H, None, None]
    xs = p[:, X, None, None] + along * cos[:, None, None] - across * sin[:, None, None]
    ys = p[:, Y, None, None] + along * sin[:, None, None] + across * cos[:, None, None]
    rows, cols = mask.shape
    inside = mask[np.clip(ys.astype(int), 0, rows - 1), np.clip(xs.astype(int), 0, cols - 1)].astype(float)
    profile = inside.mean(axis=2)
    folded = 0.5 * (profile + profile[:, ::-1])[:, len(_ALONG) // 2:]
    distance = np.hypot(p[:, X] - shape.centroid[0], p[:, Y] - shape.centroid[1]) / np.sqrt(shape.area)
    elongation = 1.0 - shape.minor_length / shape.major_length
    alignment = np.cos(2 * angle_difference(p[:, THETA], shape.major_angle + np.pi / 2))
    filled_rows, filled_cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    top, bottom, left, right = filled_rows[0] + 0.5, filled_rows[-1] + 0.5, filled_cols[0] + 0.5, filled_cols[-1] + 0.5
    row = (p[:, Y] - top) / max(bottom - top, 1.0)
    column = np.abs(p[:, X] - 0.5 * (left + right)) / max(right - left, 1.0)
    n = len(p)
    return np.column_stack([
        folded, inside.std(axis=2).mean(axis=1), distance, distance ** 2, elongation * alignment, alignment,
        np.full(n, elongation), np.full(n, shape.solidity), p[:, W] / shape.minor_length, np.log(p[:, W] / p[:, H]),
        row, row ** 2, row * shape.solidity, row * (1.0 - elongation), column,
    ])


def sample_candidates(positives, mask: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """Rectangles to learn from: the positives, ``n`` perturbed copies and ``n`` placed on the object.

    Parameters
    ----------
    positives : array_like, shape (K, 5)
        The image's positive rectangles (px, rad), K >= 1.
    mask : ndarray, shape (H, W), bool
    n : int
    rng : numpy.random.Generator

    Returns
    -------
    params : ndarray, shape (K + 2 n, 5), float64
        Perturbed copies move by 0.35 of their opening (s.d., each axis), turn by 35
        degrees and resize by 20 % (s.d.); placed ones take a random object pixel as
        centre, a uniform angle and a positive's size.

    Examples
    --------
    >>> mask = np.zeros((40, 60), bool); mask[15:25, 10:50] = True
    >>> sample_candidates([[30, 20, 1.57, 8, 20]], mask, 10, np.random.default_rng(0)).shape
    (21, 5)
    """
    pos = np.atleast_2d(np.asarray(positives, dtype=np.float64))
    base = pos[rng.integers(len(pos), size=n)]
    moved = base.copy()
    moved[:, [X, Y]] += rng.normal(0.0, 0.35, (n, 2)) * base[:, [W]]
    moved[:, THETA] += rng.normal(0.0, np.radians(35.0), n)
    moved[:, [H, W]] *= np.exp(rng.normal(0.0, 0.2, (n, 2)))
    ys, xs = np.nonzero(mask)
    pick = rng.integers(len(xs), size=n)
    placed = base[rng.permutation(n)].copy()
    placed[:, X], placed[:, Y] = xs[pick] + 0.5, ys[pick] + 0.5
    placed[:, THETA] = rng.uniform(-np.pi / 2, np.pi / 2, n)
    return np.concatenate([pos, moved, placed])


@dataclass(frozen=True)
class GraspRanker:
    """A fitted ranker: standardisation and logistic-regression weights over some of :data:`FEATURES`.

    Attributes
    ----------
    mean, scale : tuple of float, length F
        Feature standardisation.
    weights : tuple of float, length F
    bias : float
    images : int
        How many labelled images it was fitted on.
    features : tuple of str, length F
        The columns of :func:`rectangle_features` it was fitted on, by name: all of
        :data:`FEATURES`, or the first 15 for a ranker fitted before the image-axis
        features (``row_in_mask`` ...) existed, which scores as it did then.
    """

    mean: tuple
    scale: tuple
    weights: tuple
    bias: float
    images: int = 0
    features: tuple = FEATURES

    def score(self, params, mask: np.ndarray, shape=None) -> np.ndarray:
        """Probability that each rectangle is right, shape (N,), float64 (see :func:`rectangle_features`)."""
        x = rectangle_features(params, mask, shape)
        if self.features != FEATURES:
            x = x[:, [FEATURES.index(name) for name in self.features]]
        z = (x - np.asarray(self.mean)) / np.asarray(self.scale)
        return 1.0 / (1.0 + np.exp(-(z @ np.asarray(self.weights) + self.bias)))

    def to_dict(self) -> dict:
        """Plain numbers and names, for a checkpoint or JSON."""
        return {**asdict(self), "features": list(self.features)}

    @classmethod
    def from_dict(cls, d: dict | None) -> "GraspRanker | None":
        """The inverse of :meth:`to_dict`; None stays None (a model without a ranker)."""
        if d is None:
            return None
        features = tuple(d.get("features", FEATURES))
        unknown = [name for name in features if name not in FEATURES]
        if unknown or len(features) != len(d["weights"]):
            raise ValueError(f"the ranker was fitted on other features than this version computes: {', '.join(unknown)}"
                             if unknown else "the ranker's weights do not match its features")
        return cls(tuple(d["mean"]), tuple(d["scale"]), tuple(d["weights"]), float(d["bias"]), int(d.get("images", 0)),
                   features)


def fit_ranker(masks, positives, *, samples: int = 300, l2: float = 1e-3, seed: int = 0,
               iterations: int = 50) -> GraspRanker:
    """Fit :class:`GraspRanker` on labelled images (Newton's method on the L2-penalised log loss).

    Parameters
    ----------
    masks : sequence of ndarray, shape (H, W), bool
        One object mask per image.
    positives : sequence of array_like, shape (K, 4, 2)
        Each image's positive rectangles (corners, in its mask's frame, px).
        Images with no positive or an empty mask are skipped.
    samples : int
        Perturbed and placed rectangles per image, each (:func:`sample_candidates`).
    l2 : float
        Penalty on the standardised weights (not the bias).
    seed : int
    iterations : int
        Newton steps at most.

    Returns
    -------
    GraspRanker

    References
    ----------
    Not in the paper, which takes the generator's rectangle as drawn. Scoring
    candidate rectangles and keeping the best follows Lenz, Lee and Saxena,
    "Deep learning for detecting robotic grasps", IJRR 2015; the samples are
    labelled with the rectangle metric of Jiang, Moseson and Saxena, ICRA 2011.

    Examples
    --------
    >>> mask = np.zeros((40, 60), bool); mask[15:25, 10:50] = True
    >>> good = params_to_corners([[30, 20, np.pi / 2, 8, 20]])
    >>> ranker = fit_ranker([mask] * 4, [good] * 4, samples=100)
    >>> p = ranker.score([[30, 20, np.pi / 2, 8, 20], [20, 20, 0, 8, 20]], mask)
    >>> bool(p[0] > 0.5 > p[1])
    True
    """
    rng = np.random.default_rng(seed)
    features, labels, images = [], [], 0
    for mask, pos in zip(masks, positives):
        pos = np.asarray(pos, dtype=np.float64).reshape(-1, 4, 2)
        pos = pos[np.isfinite(pos).all(axis=(1, 2))]
        mask = np.asarray(mask, dtype=bool)
        if len(pos) == 0 or not mask.any():
            continue
        p = sample_candidates(corners_to_params(pos), mask, samples, rng)
        right, _ = match_rectangles(params_to_corners(p), np.zeros(len(p), int), pos, np.zeros(len(pos), int))
        features.append(rectangle_features(p, mask))
        labels.append(right.astype(np.float64))
        images += 1
    if not images:
        raise ValueError("no image with a mask and a positive rectangle to fit the ranker on")
    mean, scale, w = fit_logistic(np.concatenate(features), np.concatenate(labels), l2=l2, iterations=iterations)
    return GraspRanker(tuple(mean.tolist()), tuple(scale.tolist()), tuple(w[:-1].tolist()), float(w[-1]), images)


def fit_logistic(x, y, *, l2: float = 1e-3, iterations: int = 50):
    """A logistic regression on standardised features, by Newton's method on the L2-penalised mean log loss.

    Parameters
    ----------
    x : array_like, shape (N, F), float
        Features; each column is standardised by its mean and standard deviation.
    y : array_like, shape (N,), float
        Labels, 0 or 1.
    l2 : float
        Penalty ``l2 * |w|^2`` on the standardised weights (not the bias).
    iterations : int
        Newton steps at most (it stops once a step moves no weight by 1e-8).

    Returns
    -------
    mean, scale : ndarray, shape (F,)
        The standardisation: ``z = (x - mean) / scale``.
    weights : ndarray, shape (F + 1,)
        The standardised features' weights, then the bias: the log-odds are
        ``z @ weights[:-1] + weights[-1]``.

    Examples
    --------
    >>> mean, scale, w = fit_logistic([[0.0], [1.0], [2.0], [3.0]], [0, 0, 1, 1])
    >>> bool(w[0] > 0)  # larger x, likelier 1
    True
    """
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    mean, scale = x.mean(axis=0), x.std(axis=0) + 1e-6
    z = np.column_stack([(x - mean) / scale, np.ones(len(x))])
    penalty = np.diag(np.r_[np.full(x.shape[1], 2 * l2), 0.0])
    w = np.zeros(z.shape[1])
    for _ in range(iterations):
        prob = 1.0 / (1.0 + np.exp(-(z @ w)))
        grad = z.T @ (prob - y) / len(y) + penalty @ w
        hess = (z * (prob * (1 - prob))[:, None]).T @ z / len(y) + penalty
        step = np.linalg.solve(hess, grad)
        w -= step
        if np.abs(step).max() < 1e-8:
            break
    return mean, scale, w


def rank_key(chance, support, support_weight: float = SUPPORT_WEIGHT) -> np.ndarray:
    """The key Pix2Pix's labels are ordered by, larger first: ``logit(chance) + support_weight * log(support)``.

    Parameters
    ----------
    chance : array_like, shape (N,), float
        The ranker's probability that each label is right; NaN (no object mask) gives ``-inf``: last.
    support : array_like, shape (N,), int
        How many generated candidates agreed on each label (below 1 counts as 1).
    support_weight : float

    Returns
    -------
    key : ndarray, shape (N,), float64

    Examples
    --------
    >>> rank_key([0.9, 0.8, np.nan], [1, 12, 3]).round(2).tolist()  # log 9, log 4 + log 12
    [2.2, 3.87, -inf]
    """
    chance = np.asarray(chance, dtype=np.float64)
    p = np.clip(np.nan_to_num(chance, nan=0.5), 1e-12, 1 - 1e-12)
    key = np.log(p) - np.log1p(-p) + support_weight * np.log(np.maximum(np.asarray(support, dtype=np.float64), 1))
    key[np.isnan(chance)] = -np.inf
    return key


def rank_order(chance, support, generated, support_weight: float = SUPPORT_WEIGHT) -> np.ndarray:
    """The order of an image's labels by the ranker, with the votes as a second piece of evidence.

    Parameters
    ----------
    chance : array_like, shape (N,), float
        The ranker's probability that each label is right; NaN where it has none
        (no object mask): such labels go last.
    support : array_like, shape (N,), int
        How many generated candidates agreed on each label.
    generated : array_like, shape (N,), bool
        True for Pix2Pix's labels, False for the baseline's (which has no votes).
    support_weight : float
        Pix2Pix's labels are ordered by ``logit(chance) + support_weight *
        log(support)``: 1 multiplies the ranker's odds by the votes, 0 is the
        ranker alone. A baseline label goes before the first Pix2Pix label it
        is rated likelier right than (ties: after), by ``chance`` alone.

    Returns
    -------
    order : ndarray, shape (N,), int
        Indices, the likeliest right first; equal keys keep their given order.

    References
    ----------
    Not in the paper (it takes the best-supported rectangle). On the real-photo
    benchmark (``benchmarks/real_photos.py``, Pix2Pix alone, two crops, final
    weights) weight 1 against 0: one generator over twelve seeds 78.4 % against
    77.7 %, three members over four seed sets 81.3 % against 79.5 %; level on
    the mean over earlier checkpoints, whose votes say less.

    Examples
    --------
    >>> rank_order([0.9, 0.8, 0.75], [1, 12, 0], [True, True, False]).tolist()  # odds 9 x 1 < 4 x 12
    [1, 0, 2]
    >>> rank_order([0.9, 0.8, 0.75], [1, 12, 0], [True, True, False], support_weight=0).tolist()
    [0, 1, 2]
    >>> rank_order([0.9, 0.8, 0.85], [1, 12, 0], [True, True, False]).tolist()  # the baseline beats 0.8
    [2, 1, 0]
    """
    chance = np.asarray(chance, dtype=np.float64)
    generated = np.asarray(generated, dtype=bool)
    key = rank_key(chance, support, support_weight)
    order = [int(i) for i in np.flatnonzero(generated)[np.argsort(-key[generated], kind="stable")]]
    rated = np.nan_to_num(chance, nan=-1.0)
    for b in np.flatnonzero(~generated):  # each baseline label before the first it beats
        at = next((k for k, i in enumerate(order) if generated[i] and rated[b] > rated[i]), len(order))
        order.insert(at, int(b))
    return np.array(order, dtype=int)
