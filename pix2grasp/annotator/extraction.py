"""Pose extraction: the grasp rectangle drawn in a (generated) image, back to ``x, y, theta, h, w``.

The paper's Algorithm 1: collect the plate-coloured (green) pixels, split
them with K-means (k = 2) into the two plate edges, and read the pose from
their means ``M1``, ``M2``: ``theta = atan2(M1 - M2)``, centre their
midpoint, ``w = |M1 M2|``. Additions that make it hold on real generator
output and on compressed images:

* the K-means split is checked against splits along the pixels' principal
  axes, and the most line-like wins (K-means alone cuts long plates that are
  close together across the middle);
* colours are thresholded in HSV (hue within a tolerance, enough saturation
  and value), so blur, blending and JPEG do not lose the lines;
* pixels that already have the colour in the input image are removed;
* small connected components (stray specks) are dropped before
  clustering, and points far from each cluster's fitted line after it;
* ``h`` is the distance between the two opening (yellow) edges when they are
  there, else the plate clusters' extent along the plate direction;
* every result gets a quality score and a status. Failures are named and
  never become labels: ``no_plate_pixels``, ``one_cluster``,
  ``not_line_like``, ``plates_not_parallel``, ``no_opening_edge``,
  ``off_object``;
* with ``filled=True`` (generator output), a mark whose outline cannot be
  read is read as a filled patch by its moments (:func:`read_filled_mark`):
  small under-trained generators paint the rectangle's place solid.
"""

from __future__ import annotations

import colorsys
from dataclasses import dataclass, field

import cv2
import numpy as np
from sklearn.cluster import KMeans

from ..datasets.geometry import params_to_corners, wrap_angle

__all__ = ["Extraction", "colour_mask", "extract_pose", "read_filled_mark", "STATUSES"]

STATUSES = ("ok", "no_plate_pixels", "one_cluster", "not_line_like", "plates_not_parallel", "no_opening_edge",
            "off_object")


@dataclass
class Extraction:
    """One extracted rectangle.

    Attributes
    ----------
    params : ndarray, shape (5,)
        ``x, y, theta, h, w`` (px, rad), NaN when nothing could be read.
    status : str
        ``ok`` or the failure's name (see :data:`STATUSES`).
    score : float
        Quality in [0, 1] (line-likeness, parallel plates, opening edges found).
    plate_pixels : int
        Plate-coloured pixels used.
    details : dict
        Intermediate measures, for reports.
    """

    params: np.ndarray
    status: str
    score: float
    plate_pixels: int
    details: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def corners(self) -> np.ndarray:
        """(4, 2) corners in Cornell order."""
        return params_to_corners(self.params)[0]


def _hsv(image: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2HSV_FULL).astype(np.int16)  # hue 0..255


def colour_mask(image: np.ndarray, rgb, hue_tol_deg: float = 25.0, min_sat: float = 0.2,
                min_val: float = 0.3, hsv: np.ndarray | None = None) -> np.ndarray:
    """Pixels of (about) a colour: hue within ``hue_tol_deg``, saturation and value above the minimums.

    Parameters
    ----------
    image : ndarray, shape (H, W, 3), uint8 RGB
    rgb : tuple of int
        The colour drawn, e.g. (0, 255, 0).
    hsv : ndarray, optional
        The image already converted (``cv2.COLOR_RGB2HSV_FULL``), to share between colours.

    Returns
    -------
    mask : ndarray of bool, shape (H, W)

    Examples
    --------
    >>> img = np.zeros((2, 2, 3), np.uint8); img[0, 0] = (20, 230, 40)
    >>> colour_mask(img, (0, 255, 0)).tolist()
    [[True, False], [False, False]]
    """
    hsv = _hsv(image) if hsv is None else hsv
    target = colorsys.rgb_to_hsv(*(c / 255.0 for c in rgb))[0] * 256.0
    d = np.abs(hsv[..., 0] - target)
    d = np.minimum(d, 256 - d)
    return (d <= hue_tol_deg * 256 / 360) & (hsv[..., 1] >= min_sat * 255) & (hsv[..., 2] >= min_val * 255)


def _drop_specks(mask: np.ndarray, keep_fraction: float = 0.05, min_area: int = 3):
    """The mask without small components, and the component label of every pixel (0 = none)."""
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    if n <= 1:
        return mask, labels
    areas = stats[1:, cv2.CC_STAT_AREA]
    keep = areas >= max(min_area, keep_fraction * areas.max())
    kept = keep[labels - 1] & (labels > 0)
    return kept, np.where(kept, labels, 0)


def _line_fit(pts: np.ndarray):
    """Mean, unit direction and the two principal standard deviations of a point set."""
    mean = pts.mean(axis=0)
    cov = np.cov((pts - mean).T) if len(pts) > 1 else np.zeros((2, 2))
    evals, evecs = np.linalg.eigh(cov)
    return mean, evecs[:, 1], np.sqrt(np.maximum(evals[::-1], 0.0))


def _robust_cluster(pts: np.ndarray, thickness: float) -> np.ndarray:
    """Drop points far from the cluster's line (stray specks K-means attached to it)."""
    if len(pts) < 4:
        return pts
    mean, direction, _ = _line_fit(pts)
    normal = np.array([-direction[1], direction[0]])
    off = np.abs((pts - mean) @ normal)
    along = (pts - mean) @ direction
    med = np.median(np.abs(along))
    keep = (off <= 1.5 * thickness + 1.5) & (np.abs(along) <= 3 * med + 3 * thickness + 2)
    return pts[keep] if keep.sum() >= 3 else pts


def _line_weight(n: int, sd) -> float:
    """Inverse variance of a fitted line's direction: n along^2 / across^2 (std devs of the points)."""
    return n * sd[0] ** 2 / (sd[1] ** 2 + 0.1)


def _mean_axis(angles, weights) -> float:
    """Weighted mean of line directions modulo pi (doubled-angle average), wrapped to [-pi/2, pi/2)."""
    a = 2 * np.asarray(angles, dtype=float)
    w = np.asarray(weights, dtype=float)
    return float(wrap_angle(np.arctan2((w * np.sin(a)).sum(), (w * np.cos(a)).sum()) / 2))


def _split_plates(pts: np.ndarray, thickness: float, component: np.ndarray) -> list[np.ndarray]:
    """The two plate edges: K-means (k = 2), or a split along a principal axis when that fits better.

    K-means alone cuts long plates that are close together across the middle
    (two half-plate blobs have less variance than two long lines). A plate edge
    is thin along the opening direction (the line joining the two means), so
    the split with the least spread along that line, relative to the
    separation of the means, is the right one.
    """
    mean, _, _ = _line_fit(pts)
    evecs = np.linalg.eigh(np.cov((pts - mean).T))[1]
    # K-means seeded with the two largest connected pieces (the plates, as a rule; a stray speck is
    # small), else with the extreme points along the major axis: one deterministic run.
    ids, counts = np.unique(component, return_counts=True)
    if len(ids) >= 2:
        top = ids[np.argsort(-counts)[:2]]
        init = np.stack([pts[component == c].mean(axis=0) for c in top])
    else:
        along = (pts - mean) @ evecs[:, 1]
        init = pts[[int(np.argmin(along)), int(np.argmax(along))]]
    labels = [KMeans(n_clusters=2, init=init, n_init=1).fit(pts).labels_]
    for axis in evecs.T:
        side = (pts - mean) @ axis > 0
        if 2 <= side.sum() <= len(pts) - 2:
            labels.append(side.astype(int))
    best, best_cost = None, np.inf
    for lab in labels:
        parts = [pts[lab == j] for j in (0, 1)]
        if min(len(q) for q in parts) < 2:
            continue
        d = parts[0].mean(axis=0) - parts[1].mean(axis=0)
        sep = float(np.hypot(*d))
        if sep < 1e-6:
            continue
        u = d / sep
        # Each plate edge is thin along the opening direction, however long it is: spread along u over
        # the separation is small only for the right split.
        cost = max(float(np.std((q - q.mean(axis=0)) @ u)) for q in parts) / sep
        if cost < best_cost - 1e-12:
            best, best_cost = parts, cost
    if best is None:
        return [pts, pts[:0]]
    return [_robust_cluster(q, thickness) for q in best]


def read_filled_mark(
    generated: np.ndarray,
    original: np.ndarray | None = None,
    plate_color=(0, 255, 0),
    opening_color=(255, 255, 0),
    thickness: float = 2.0,
) -> Extraction:
    """Read a grasp from a filled mark: rectangle-coloured paint with no outline to follow.

    An under-trained generator paints the rectangle's place as a solid patch of
    the opening colour (the average of many outlines). The patch still says
    where and which way: its centroid is the centre, its major axis the opening
    direction (the opening edges are the long sides of the median rectangle),
    and its second moments give ``w`` and ``h`` as for a uniform rectangle
    (side = sqrt(12) x standard deviation).

    Parameters
    ----------
    generated, original : ndarray, shape (H, W, 3), uint8 RGB
        As for :func:`extract_pose`.
    plate_color, opening_color : tuple of int
    thickness : float
        Line width, px; marks under ``4 * thickness**2`` pixels are specks.

    Returns
    -------
    Extraction
        Status ``ok`` with ``details['mark'] = 'filled'`` and a score of at most
        0.25 (so outlines win ties), or ``no_plate_pixels`` when there is no mark.

    Examples
    --------
    >>> img = np.full((64, 64, 3), 200, np.uint8)
    >>> img[28:36, 16:48] = (255, 255, 0)
    >>> e = read_filled_mark(img)
    >>> e.status, np.round(e.params[:3], 1).tolist()
    ('ok', [32.0, 32.0, 0.0])
    """
    hsv = _hsv(generated)
    mark = colour_mask(generated, plate_color, hsv=hsv) | colour_mask(generated, opening_color, hsv=hsv)
    if original is not None:
        hsv_in = _hsv(original)
        mark &= ~(colour_mask(original, plate_color, hsv=hsv_in) | colour_mask(original, opening_color, hsv=hsv_in))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mark.astype(np.uint8), connectivity=8)
    nan = np.full(5, np.nan)
    if n < 2:
        return Extraction(nan, "no_plate_pixels", 0.0, 0)
    k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    area = int(stats[k, cv2.CC_STAT_AREA])
    if area < 4 * thickness**2 or area > 0.5 * mark.size:
        return Extraction(nan, "no_plate_pixels", 0.0, area)
    ys, xs = np.nonzero(labels == k)
    pts = np.column_stack([xs + 0.5, ys + 0.5])
    centre, direction, sd = _line_fit(pts)
    theta = float(wrap_angle(np.arctan2(direction[1], direction[0])))
    w, h = np.sqrt(12.0) * sd
    elongation = 1.0 - sd[1] / max(sd[0], 1e-6)
    params = np.array([centre[0], centre[1], theta, max(h, thickness), max(w, thickness)])
    return Extraction(params, "ok", float(0.25 * elongation), area, {"mark": "filled"})


def extract_pose(
    generated: np.ndarray,
    original: np.ndarray | None = None,
    plate_color=(0, 255, 0),
    opening_color=(255, 255, 0),
    thickness: float = 2.0,
    object_mask: np.ndarray | None = None,
    min_pixels: int = 6,
    filled: bool = False,
) -> Extraction:
    """Read the grasp rectangle drawn in an image.

    Parameters
    ----------
    generated : ndarray, shape (H, W, 3), uint8 RGB
        The image carrying the rectangle (a generator output or a drawn label).
    original : ndarray, shape (H, W, 3), optional
        The same image without the rectangle; its own plate- and
        opening-coloured pixels are ignored.
    plate_color, opening_color : tuple of int
        RGB of the plate (jaw) edges and of the opening edges.
    thickness : float
        Line width the rectangle was drawn with, px.
    object_mask : ndarray of bool, shape (H, W), optional
        When given, a rectangle whose opening segment misses the object is ``off_object``.
    min_pixels : int
        Fewer plate pixels than this is ``no_plate_pixels``.
    filled : bool
        When the outline cannot be read (any failure but ``off_object``), read
        the mark as a filled patch instead (:func:`read_filled_mark`). What
        ``annotate`` does with generator output; off for drawn labels.

    Returns
    -------
    Extraction

    References
    ----------
    The paper's Algorithm 1 (Pose Extraction Module).

    Examples
    --------
    >>> from pix2grasp.datasets.drawing import draw_rectangles
    >>> from pix2grasp.datasets.geometry import params_to_corners
    >>> img = draw_rectangles(np.full((120, 160, 3), 200, np.uint8), params_to_corners([80, 60, 0.3, 20, 50]))
    >>> e = extract_pose(img)
    >>> e.status, np.round(e.params, 1).tolist()
    ('ok', [80.0, 60.0, 0.3, 20.0, 50.2])
    """
    e = _read_outline(generated, original, plate_color, opening_color, thickness, object_mask, min_pixels)
    if filled and not e.ok and e.status != "off_object":
        f = read_filled_mark(generated, original, plate_color, opening_color, thickness)
        if f.ok:
            return f
    return e


def _read_outline(generated, original, plate_color, opening_color, thickness, object_mask, min_pixels) -> Extraction:
    """Algorithm 1 with the additions listed in the module notes."""
    nan = np.full(5, np.nan)
    plate, opening = _edge_masks(generated, original, plate_color, opening_color)
    plate, pieces = _drop_specks(plate)
    ys, xs = np.nonzero(plate)
    n = len(xs)
    if n < min_pixels:
        return Extraction(nan, "no_plate_pixels", 0.0, n)
    pts = np.column_stack([xs + 0.5, ys + 0.5])
    clusters = _split_plates(pts, thickness, pieces[ys, xs])
    if min(len(c) for c in clusters) < 2:
        return Extraction(nan, "one_cluster", 0.0, n)
    fits = [_line_fit(c) for c in clusters]
    m1, m2 = fits[0][0], fits[1][0]
    d = m1 - m2
    w = float(np.hypot(*d))
    if w < max(2.0, 2 * thickness):
        return Extraction(nan, "one_cluster", 0.0, n)
    theta_m = float(np.arctan2(d[1], d[0]))  # Algorithm 1: the slope of M1 M2
    centre = (m1 + m2) / 2
    # Long plates also know the angle (normal to their lines): fuse the estimates (mod pi).
    # Inverse-variance weights: a line fit's angle varies as spread_across^2 / (n spread_along^2); the
    # M1 M2 slope as the means' spread along the plates over n w^2.
    spread_v = max(max(sd[0] for _, _, sd in fits), 0.5)
    angles = [theta_m]
    weights = [min(len(c) for c in clusters) * w**2 / (2 * spread_v**2)]
    for c, (_, direction, sd) in zip(clusters, fits):
        angles.append(np.arctan2(direction[1], direction[0]) + np.pi / 2)
        weights.append(_line_weight(len(c), sd))
    theta = _mean_axis(angles, weights)
    u = np.array([np.cos(theta), np.sin(theta)])
    v = np.array([-u[1], u[0]])
    details = {"M1": m1.tolist(), "M2": m2.tolist(), "theta_m1m2": float(wrap_angle(theta_m))}

    # Line-likeness and parallelism of the two plate clusters.
    lengths, linear, dirs, spread = [], [], [], []
    for c, (mean, direction, sd) in zip(clusters, fits):
        extent = float(np.ptp((c - mean) @ v)) + 1.0
        lengths.append(extent)
        linear.append(sd[1] / max(sd[0], 1e-6))
        spread.append(float(np.std((c - mean) @ u)))
        dirs.append(direction)
    long_enough = min(lengths) > 4 * thickness + 4  # shorter edges have no reliable direction of their own
    # A drawn edge is about `thickness` wide (std ~ 0.3 t, a little more when blurred); paint blobs are wider.
    if max(spread) > 0.5 * thickness + 1.0 and max(linear) > 0.5:
        return Extraction(nan, "not_line_like", 0.0, n, details)
    across = [np.degrees(np.arccos(min(1.0, abs(float(dd @ v))))) for dd in dirs]
    if long_enough and max(across) > 25:
        return Extraction(nan, "plates_not_parallel", 0.0, n, details)

    # h: distance between the two opening edges (yellow), else the plate clusters' extent.
    rel = np.column_stack(np.nonzero(opening)[::-1]) + 0.5 - centre
    h_plates = float(np.median(lengths)) - thickness + 1.0
    along_u = rel @ u if len(rel) else np.zeros(0)
    along_v = rel @ v if len(rel) else np.zeros(0)
    near = (np.abs(along_u) <= w / 2 + thickness) & (np.abs(along_v) <= max(h_plates, w) + 2 * thickness)
    top, bottom = along_v[near & (along_v > 0)], along_v[near & (along_v < 0)]
    expected = max(w - thickness, 1.0)
    coverage = min(1.0, min(len(top), len(bottom)) / (expected * max(thickness, 1.0) * 0.5))
    if coverage < 0.25:
        return Extraction(nan, "no_opening_edge", 0.0, n, {**details, "opening_coverage": coverage})
    h = float(np.median(top) - np.median(bottom))
    x, y = centre + v * float(np.median(top) + np.median(bottom)) / 2
    # The opening edges run along theta: with thin or compressed lines they pin the angle better.
    for side in (near & (along_v > 0), near & (along_v < 0)):
        q = rel[side]
        if len(q) >= 3:
            _, direction, sd = _line_fit(q)
            angles.append(np.arctan2(direction[1], direction[0]))
            weights.append(_line_weight(len(q), sd))
    theta = _mean_axis(angles, weights)
    params = np.array([x, y, theta, h, w])
    score = float(np.clip((1 - max(linear)) * np.cos(np.radians(max(across))) * coverage, 0.0, 1.0))
    details.update({"opening_coverage": coverage, "h_from_plates": h_plates})
    if object_mask is not None and object_mask.any() and not _opening_meets(object_mask, x, y, w, u):
        return Extraction(params, "off_object", score, n, details)
    return Extraction(params, "ok", score, n, details)


def _edge_masks(generated, original, plate_color, opening_color) -> tuple[np.ndarray, np.ndarray]:
    """Plate- and opening-coloured pixels of the generated image, less those the input itself had (dilated)."""
    hsv = _hsv(generated)
    plate = colour_mask(generated, plate_color, hsv=hsv)
    opening = colour_mask(generated, opening_color, hsv=hsv)
    if original is not None:
        k = np.ones((3, 3), np.uint8)
        hsv_in = _hsv(original)
        plate &= ~cv2.dilate(colour_mask(original, plate_color, hsv=hsv_in).astype(np.uint8), k).astype(bool)
        opening &= ~cv2.dilate(colour_mask(original, opening_color, hsv=hsv_in).astype(np.uint8), k).astype(bool)
    return plate, opening


def _opening_meets(object_mask: np.ndarray, x: float, y: float, w: float, u: np.ndarray) -> bool:
    """Whether the segment between the plates (centre x, y; length w along u) crosses the object."""
    seg = np.array([x, y]) + np.linspace(-0.5, 0.5, 25)[:, None] * w * u
    hh, ww = object_mask.shape
    xi = np.clip(np.floor(seg[:, 0]).astype(int), 0, ww - 1)
    yi = np.clip(np.floor(seg[:, 1]).astype(int), 0, hh - 1)
    return bool(object_mask[yi, xi].any())
