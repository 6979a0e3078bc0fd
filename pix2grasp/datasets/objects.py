"""The object in an image: its mask, centroid (image moments) and shape descriptors.

Needed both to place crops (``generators.pix2pix.pairs``) and to find centroids and
route grasps (``annotator``), so it lives here, below both; so does the grasp that
follows from the shape alone (:func:`geometric_grasp`, the no-learning baseline),
which the annotator falls back on and a generator may see (:func:`grasp_prior`).

The mask: the table colour is the median of the middle of the view (Cornell's
white table, pix2grasp's synthetic table); each pixel's colour distance to
it (in Lab, lightness weighted by :data:`LIGHTNESS_WEIGHT` so that shadows
stay table) is binarised with Otsu's threshold over the middle of the view,
grown by hysteresis down to :data:`GROW_FRACTION` of that threshold (the
light half of a two-tone object), cleaned with a small opening and closing,
and split into connected components. The component chosen is
the one containing a given point (a grasp's centre), else the nearest one
to it, else the best by size and nearness to the image centre; components
touching the border (table edges, clutter) are a last resort.

Where the image's depth is at hand (Cornell's ``d.tiff``, a D435's aligned
depth), it completes the mask: what stands above the table by more than
:data:`MIN_HEIGHT` (or four times the table's own scatter), away from the
view's border (walls, the floor), joins the colour foreground. A white box
on a white table differs from it in height, not in colour, and its top
strip, where Cornell's grasps close, is otherwise lost.
The table's surface is a cubic in the pixel coordinates fitted, with
outliers trimmed, to the pixels the colour step calls table below the top
quarter of the view (where a wall may stand): a cubic follows a plane seen
in range images and mild lens distortion.

The same height says where an object's *top* is (:func:`object_top`):
a parallel gripper coming from above closes on what stands highest, and a
box lying on its side shows a side face below its top, over which its
mask's centroid may fall.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .geometry import corners_to_params, params_to_corners, wrap_angle
from .metric import evaluate_rectangles

__all__ = ["ObjectShape", "Foreground", "find_foreground", "pick_object", "object_mask", "height_above_table",
           "table_height", "object_top", "object_shape", "centroid", "geometric_grasp", "grasp_prior",
           "translation_counts", "translation_scores"]


#: Weight of the lightness difference in the colour distance: shadows change lightness, not hue.
LIGHTNESS_WEIGHT = 0.3
#: Hysteresis: pixels above this share of Otsu's threshold join a component that crosses it.
GROW_FRACTION = 0.6
#: Height above the table from which depth calls a pixel object, m (more where the table's depth scatters more).
MIN_HEIGHT = 0.01
#: An object's top: its pixels at least this share of its height (the 95th percentile of its pixels' heights).
TOP_SHARE = 0.75


#: The exponents (i, j) of the table surface's monomials x**i * y**j: a cubic, ten coefficients.
_CUBIC = [(i, j) for i in range(4) for j in range(4 - i)]


def height_above_table(depth: np.ndarray, table: np.ndarray) -> tuple[np.ndarray, float]:
    """Each pixel's height above the table's surface, from depth.

    Parameters
    ----------
    depth : ndarray, shape (H, W), float
        Metres from the camera; 0 or NaN where the sensor saw nothing.
    table : ndarray, shape (H, W), bool
        Pixels that are likely table (the colour step's background); the
        surface is fitted to those below the top quarter of the view.

    Returns
    -------
    height : ndarray, shape (H, W), float32
        Metres above the fitted surface (NaN where depth is missing); all NaN
        when too few table pixels have depth.
    scatter : float
        The robust standard deviation of the table pixels about the surface, m.

    Examples
    --------
    >>> depth = np.full((60, 80), 1.0); depth[20:40, 30:50] = 0.95
    >>> h, s = height_above_table(depth, depth > 0.99)
    >>> round(float(h[30, 40]), 3), bool(abs(h[5, 5]) < 1e-6)
    (0.05, True)
    """
    h, w = depth.shape
    valid = np.isfinite(depth) & (depth > 0)
    fit = np.zeros((h, w), bool)
    fit[h // 4 :: 3, ::3] = True  # every third pixel below the top quarter is plenty for ten coefficients
    ys, xs = np.nonzero(fit & valid & table)
    # Powers 0-3 of the centred, scaled coordinates: per column (x) and per row (y), so the surface over the whole
    # view is one (H, 4) x (4, 4) x (4, W) product.
    col_powers = ((np.arange(w) - w / 2) / w)[:, None] ** np.arange(4)
    row_powers = ((np.arange(h) - h / 2) / h)[:, None] ** np.arange(4)
    basis = np.stack([col_powers[xs, i] * row_powers[ys, j] for i, j in _CUBIC], axis=-1)
    z = depth[ys, xs].astype(np.float64)
    keep = np.ones(len(z), bool)
    for _ in range(8):  # refit without the points beyond three scatters (objects the colour step missed)
        if keep.sum() < 10 * len(_CUBIC):
            return np.full((h, w), np.nan, np.float32), float("inf")
        a = basis[keep]
        coef = np.linalg.solve(a.T @ a, a.T @ z[keep])  # the normal equations: ten unknowns, well scaled
        residual = z - basis @ coef
        scatter = 1.4826 * float(np.median(np.abs(residual[keep]))) + 1e-4
        trimmed = keep & (np.abs(residual) < 3 * scatter)
        if np.array_equal(trimmed, keep):
            break
        keep = trimmed
    grid = np.zeros((4, 4))
    for (i, j), c in zip(_CUBIC, coef):
        grid[j, i] = c
    surface = row_powers @ grid @ col_powers.T
    height = np.where(valid, surface - depth, np.nan).astype(np.float32)
    return height, scatter


def _touches_border(stats: np.ndarray, h: int, w: int) -> np.ndarray:
    """Which components of ``cv2.connectedComponentsWithStats`` (its ``stats`` rows) reach the view's border."""
    x0, y0 = stats[:, cv2.CC_STAT_LEFT], stats[:, cv2.CC_STAT_TOP]
    x1, y1 = x0 + stats[:, cv2.CC_STAT_WIDTH], y0 + stats[:, cv2.CC_STAT_HEIGHT]
    return (x0 <= 0) | (y0 <= 0) | (x1 >= w) | (y1 >= h)


def _colour_foreground(image: np.ndarray) -> np.ndarray:
    """The pixels whose colour stands out from the table's, uint8 0/1, before any cleaning."""
    lab = cv2.cvtColor(image, cv2.COLOR_RGB2LAB).astype(np.float32)
    h, w = lab.shape[:2]
    # The table dominates the middle of the view (the object is small), not its border (floor, walls):
    # the table colour and the threshold come from the middle, so a dark floor cannot set them.
    middle = (slice(h // 5, h - h // 5), slice(w // 5, w - w // 5))
    diff = lab - np.median(lab[middle][::3, ::3].reshape(-1, 3), axis=0)
    diff[..., 0] *= LIGHTNESS_WEIGHT
    dist = cv2.GaussianBlur(np.sqrt(np.einsum("ijk,ijk->ij", diff, diff)), (5, 5), 0)
    top = max(float(dist[middle].max()), 1e-6)
    thr, _ = cv2.threshold(np.clip(dist[middle] * (255.0 / top), 0, 255).astype(np.uint8), 0, 1,
                           cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    thr *= top / 255.0
    # A near-uniform image (no object) gives a meaningless Otsu split: demand real contrast.
    if thr < 6.0:
        fg = np.zeros((h, w), np.uint8)
    else:
        # Otsu splits a two-tone object (a printed box, a dark rim on a light body) inside itself; the
        # weaker half joins where it touches the stronger.
        n, parts = cv2.connectedComponents((dist > max(GROW_FRACTION * thr, 6.0)).astype(np.uint8), connectivity=8)
        keep = np.zeros(n, bool)
        keep[parts[dist > thr]] = True
        keep[0] = False
        fg = keep[parts].astype(np.uint8)
    return fg


@dataclass(frozen=True)
class Foreground:
    """An image's foreground, found once: its connected parts, and its height above the table.

    Attributes
    ----------
    parts : ndarray, shape (H, W), int32
        Each pixel's part, 1 to N; 0 where the table shows.
    stats : ndarray, shape (N + 1, 5), int32
        ``cv2.connectedComponentsWithStats``' rows (row 0 the table).
    centres : ndarray, shape (N + 1, 2), float64
        Each part's centroid, px.
    height : ndarray, shape (H, W), float32, or None
        Metres above the table (:func:`height_above_table`, fitted to the
        pixels whose colour is the table's); None without depth.
    """

    parts: np.ndarray
    stats: np.ndarray
    centres: np.ndarray
    height: np.ndarray | None


def find_foreground(image: np.ndarray, depth: np.ndarray | None = None, complete: bool = True) -> Foreground:
    """What stands out from the table in an RGB image (and its depth), split into connected parts.

    Parameters
    ----------
    image : ndarray, shape (H, W, 3), uint8
    depth : ndarray, shape (H, W), float, optional
        Metres from the camera, aligned with ``image``; 0 or NaN where the sensor saw nothing.
    complete : bool
        With ``depth``: what stands above the table joins the colour
        foreground. False: depth gives the height alone.

    Returns
    -------
    foreground : Foreground
        :func:`pick_object` takes an object from it, as many times as needed.

    Examples
    --------
    >>> img = np.full((60, 80, 3), 230, np.uint8); img[20:40, 30:50] = (200, 30, 30)
    >>> depth = np.full((60, 80), 1.0); depth[20:40, 30:50] = 0.95
    >>> found = find_foreground(img, depth)
    >>> len(found.stats) - 1, round(float(found.height[30, 40]), 3)  # one part, 5 cm up
    (1, 0.05)
    """
    image = np.ascontiguousarray(image)
    if depth is not None and depth.shape != image.shape[:2]:
        raise ValueError(f"depth of shape {depth.shape} for an image of {image.shape[:2]}")
    fg = _colour_foreground(image)
    h, w = fg.shape
    height = None
    if depth is not None:
        height, scatter = height_above_table(depth, fg == 0)
    if height is not None and complete:
        with np.errstate(invalid="ignore"):
            raised = (height > max(MIN_HEIGHT, 4 * scatter)).astype(np.uint8)
        # A wall behind the table or the floor below its edge also departs from the table's surface; they reach
        # the view's border, where an object standing on the table does not (one that merges with them is left
        # to colour alone).
        _, parts, stats, _ = cv2.connectedComponentsWithStats(raised, connectivity=8)
        inside = ~_touches_border(stats, h, w)
        inside[0] = False
        fg |= inside[parts].astype(np.uint8)
    fg = cv2.morphologyEx(fg, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    fg = cv2.morphologyEx(fg, cv2.MORPH_CLOSE, np.ones((5, 5), np.uint8))
    _, parts, stats, centres = cv2.connectedComponentsWithStats(fg, connectivity=8)
    return Foreground(parts, stats, centres, height)


def table_height(image: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """Each pixel's height above the table in an RGB image and its depth.

    Parameters
    ----------
    image : ndarray, shape (H, W, 3), uint8
    depth : ndarray, shape (H, W), float
        Metres from the camera, aligned with ``image``; 0 or NaN where the sensor saw nothing.

    Returns
    -------
    height : ndarray, shape (H, W), float32
        Metres above the table's surface, fitted (:func:`height_above_table`)
        to the pixels whose colour is the table's, as :func:`find_foreground` fits it.

    Examples
    --------
    >>> img = np.full((60, 80, 3), 230, np.uint8); img[20:40, 30:50] = (200, 30, 30)
    >>> depth = np.full((60, 80), 1.0); depth[20:40, 30:50] = 0.95
    >>> round(float(table_height(img, depth)[30, 40]), 3)
    0.05
    """
    return find_foreground(image, depth, complete=False).height


def object_top(mask: np.ndarray, height: np.ndarray, share: float = TOP_SHARE, min_area: int = 30):
    """An object's top: its pixels standing at least ``share`` of its height.

    Parameters
    ----------
    mask : ndarray, shape (H, W), bool
        The object.
    height : ndarray, shape (H, W), float
        Metres above the table (:func:`table_height`); NaN where unknown.
    share : float
        The top is the object's pixels at least ``share`` times its height,
        the 95th percentile of its pixels' heights (robust to a few spikes).
    min_area : int
        Fewer known heights, or a smaller top, px: no top (None).

    Returns
    -------
    top : ndarray, shape (H, W), bool, or None
        None where the object's height is unknown or not above the table.
        Its centroid (:func:`centroid`, the paper's eq. 10 over the top's
        pixels) is where a translated label lands; its minor extent is what
        the jaws close across there.

    References
    ----------
    The paper's eq. 10 (the Pose Translation module's centroid) is taken over
    the object's whole mask; taking it over the top is not in the paper.

    Examples
    --------
    >>> mask = np.zeros((60, 80), bool); mask[10:50, 20:60] = True  # a box lying on its side:
    >>> height = np.zeros((60, 80)); height[10:20, 20:60] = 0.06     # its top, 6 cm up,
    >>> height[20:50, 20:60] = np.linspace(0.05, 0.0, 30)[:, None]   # then a side face down to the table
    >>> top = object_top(mask, height)                               # rows 10 to 22
    >>> centroid(top).round(1).tolist(), centroid(mask).round(1).tolist()
    ([40.0, 16.5], [40.0, 30.0])
    """
    known = mask & np.isfinite(height)
    if known.sum() < min_area:
        return None
    tallest = float(np.percentile(height[known], 95))
    if tallest <= 0:
        return None
    with np.errstate(invalid="ignore"):
        top = known & (height >= share * tallest)
    return top if top.sum() >= min_area else None


def object_mask(image: np.ndarray, point=None, min_area: int = 30, depth: np.ndarray | None = None) -> np.ndarray:
    """Boolean mask of the object in an RGB image.

    Parameters
    ----------
    image : ndarray, shape (H, W, 3), uint8
    point : (x, y), optional
        A pixel the object should contain (e.g. a grasp centre), pixel-corner coordinates.
    min_area : int
        Smaller components are ignored, px.
    depth : ndarray, shape (H, W), float, optional
        The image's depth, metres, aligned with it: what stands above the
        table joins the mask (:func:`height_above_table`). None: colour alone.

    Returns
    -------
    mask : ndarray of bool, shape (H, W)
        All False when no object stands out from the table.

    References
    ----------
    The paper's centroid procedure (grey, binarise, moments), with Otsu on a
    colour distance instead of grey so that light objects on a white table show.

    Examples
    --------
    >>> img = np.full((100, 100, 3), 230, np.uint8); img[40:60, 30:70] = (200, 30, 30)
    >>> m = object_mask(img)  # the 20 x 40 object and a 1-px rim the smoothed distance adds
    >>> bool(m[40:60, 30:70].all()), int(m.sum())
    (True, 912)
    """
    return pick_object(find_foreground(image, depth), point, min_area)


def pick_object(foreground: Foreground, point=None, min_area: int = 30) -> np.ndarray:
    """The object's mask among an image's foreground parts (:func:`object_mask`'s choice).

    Parameters
    ----------
    foreground : Foreground
        :func:`find_foreground`'s: found once per image, picked from once per point.
    point : (x, y), optional
        A pixel the object should contain, pixel-corner coordinates: its part,
        else the nearest part to it.
    min_area : int
        Smaller parts are ignored, px.

    Returns
    -------
    mask : ndarray of bool, shape (H, W)

    Examples
    --------
    >>> img = np.full((100, 100, 3), 230, np.uint8); img[10:30, 10:30] = img[60:90, 50:90] = (200, 30, 30)
    >>> found = find_foreground(img)
    >>> [int(pick_object(found, point).sum()) for point in ((20, 20), (70, 75), None)]  # by default the larger
    [472, 1332, 1332]
    """
    labels, stats, cents = foreground.parts, foreground.stats, foreground.centres
    n = len(stats)
    if n <= 1:
        return np.zeros(labels.shape, dtype=bool)
    h, w = labels.shape
    areas = stats[1:, cv2.CC_STAT_AREA].astype(float)
    ok = areas >= min_area
    if not ok.any():
        return np.zeros(labels.shape, dtype=bool)
    touches = _touches_border(stats[1:], h, w)
    if point is not None:
        px = int(np.clip(np.floor(point[0]), 0, w - 1))
        py = int(np.clip(np.floor(point[1]), 0, h - 1))
        lab = labels[py, px]
        if lab > 0 and ok[lab - 1]:
            return labels == lab
        ys, xs = np.nonzero(ok[labels - 1] & (labels > 0))
        d = np.hypot(xs + 0.5 - point[0], ys + 0.5 - point[1])
        return labels == labels[ys[np.argmin(d)], xs[np.argmin(d)]]
    centre = np.array([w / 2, h / 2])
    dist = np.linalg.norm(cents[1:] - centre, axis=1) / np.hypot(w, h)
    # Components touching the border (floor, table edges) only when nothing else stands out.
    candidates = ok & ~touches if (ok & ~touches).any() else ok
    score = np.where(candidates, areas * np.exp(-4 * dist), -1)
    return labels == (np.argmax(score) + 1)


def centroid(mask: np.ndarray) -> np.ndarray:
    """Centroid ``(c_x, c_y)`` of a mask from image moments, pixel-corner coordinates; NaN if empty.

    References
    ----------
    The paper's eq. 10: ``c_x = M10 / M00``, ``c_y = M01 / M00``.
    """
    m = cv2.moments(mask.astype(np.uint8), binaryImage=True)
    if m["m00"] == 0:
        return np.array([np.nan, np.nan])
    return np.array([m["m10"] / m["m00"] + 0.5, m["m01"] / m["m00"] + 0.5])


@dataclass
class ObjectShape:
    """Shape descriptors of an object mask.

    Attributes
    ----------
    area : int
        px.
    centroid : ndarray, shape (2,)
        Eq. 10, px.
    solidity : float
        Area over convex-hull area (1 for convex shapes).
    hole_fraction : float
        Area of inner holes (contour hierarchy) over the object's area.
    centroid_on_object : bool
        Whether the centroid pixel belongs to the object (false for rings, U-shapes).
    concavity : float
        Depth of the deepest dent in its outline, px: the farthest any point of
        an outer contour lies inside an edge of that contour's convex hull
        (0 for convex shapes). A mask's ragged edge dents it by a few pixels
        however solid the object; a U, an L or a handle by tens.
    major_angle : float
        Direction of the principal axis (rad, y-down), from second moments.
    minor_length, major_length : float
        Extents across and along the principal axis, px.
    """

    area: int
    centroid: np.ndarray
    solidity: float
    hole_fraction: float
    centroid_on_object: bool
    concavity: float
    major_angle: float
    minor_length: float
    major_length: float


def _deepest_dent(contour: np.ndarray) -> float:
    """The deepest convexity defect of one contour (N, 1, 2) int32, px; 0 where it has none."""
    if len(contour) < 4:
        return 0.0
    # OpenCV wants the hull's indices in contour order, which it does not always return them in.
    hull = np.sort(cv2.convexHull(contour, returnPoints=False), axis=0)
    defects = cv2.convexityDefects(contour, hull)
    depths = np.zeros(0) if defects is None else defects.reshape(-1, 4)[:, 3]
    return float(depths.max(initial=0)) / 256.0  # fixed point, 8 fractional bits


def object_shape(mask: np.ndarray) -> ObjectShape | None:
    """Descriptors of a mask's shape; None for an empty mask."""
    m = mask.astype(np.uint8)
    area = int(m.sum())
    if area == 0:
        return None
    c = centroid(mask)
    contours, hierarchy = cv2.findContours(m, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_SIMPLE)
    outer = [k for k in range(len(contours)) if hierarchy[0][k][3] < 0]
    holes = [k for k in range(len(contours)) if hierarchy[0][k][3] >= 0]
    hull_area = sum(cv2.contourArea(cv2.convexHull(contours[k])) for k in outer)
    outer_area = sum(cv2.contourArea(contours[k]) for k in outer)
    hole_area = sum(cv2.contourArea(contours[k]) for k in holes)
    concavity = max(_deepest_dent(contours[k]) for k in outer) if outer else 0.0
    solidity = float(min(1.0, (outer_area - hole_area) / hull_area)) if hull_area > 0 else 1.0
    h, w = m.shape
    on = bool(m[int(np.clip(c[1] - 0.5, 0, h - 1)), int(np.clip(c[0] - 0.5, 0, w - 1))])
    ys, xs = np.nonzero(m)
    pts = np.column_stack([xs + 0.5, ys + 0.5]) - c
    cov = pts.T @ pts / len(pts)
    evals, evecs = np.linalg.eigh(cov)
    major = evecs[:, 1]
    angle = float(np.arctan2(major[1], major[0]))
    proj_major = pts @ major
    proj_minor = pts @ evecs[:, 0]
    return ObjectShape(
        area=area,
        centroid=c,
        solidity=solidity,
        hole_fraction=float(hole_area / max(outer_area, 1.0)),
        centroid_on_object=on,
        concavity=concavity,
        major_angle=angle,
        minor_length=float(proj_minor.max() - proj_minor.min() + 1),
        major_length=float(proj_major.max() - proj_major.min() + 1),
    )


def geometric_grasp(shape: ObjectShape, h: float, w: float | None = None, clearance: float = 6.0) -> np.ndarray:
    """The no-learning baseline: centroid, opening across the minor axis, median size.

    Parameters
    ----------
    shape : ObjectShape
    h : float
        Plate size, px (the training median).
    w : float, optional
        Opening, px; default the object's minor extent plus ``clearance`` on each side.
    clearance : float
        px.

    Returns
    -------
    params : ndarray, shape (5,), float64
        ``x, y, theta, h, w`` (px, rad) in the mask's frame.

    Examples
    --------
    >>> mask = np.zeros((40, 60), bool); mask[15:25, 10:50] = True
    >>> np.round(geometric_grasp(object_shape(mask), h=8), 2).tolist()
    [30.0, 20.0, -1.57, 8.0, 22.0]
    """
    theta = float(wrap_angle(shape.major_angle + np.pi / 2))
    width = w if w is not None else shape.minor_length + 2 * clearance
    return np.array([shape.centroid[0], shape.centroid[1], theta, h, width])


def grasp_prior(masks: np.ndarray, thickness: int = 3) -> np.ndarray:
    """The baseline's opening drawn as a line: what a generator may take as a hint channel.

    The segment from jaw to jaw of :func:`geometric_grasp` (through the centroid,
    across the minor axis, the object's minor extent plus clearance). A line
    needs no plate size, and it turns and flips with the mask, so the channel
    follows any view of the crop. A generator fed it learns where the grasp
    departs from the shape's own (hollow objects, handles) instead of having
    to learn second moments from a few dozen images.

    Parameters
    ----------
    masks : ndarray, shape (..., S, S), bool or uint8
        Object masks (nonzero: object).
    thickness : int
        Line width, px.

    Returns
    -------
    ndarray, shape (..., S, S), uint8
        255 on the line, 0 elsewhere; all 0 where a mask is empty.

    Examples
    --------
    >>> mask = np.zeros((40, 60), np.uint8); mask[15:25, 10:50] = 255
    >>> line = grasp_prior(mask)  # vertical: across the 10-px minor extent, 6 px clearance each side
    >>> rows = np.nonzero(line[:, 30])[0]
    >>> int(rows.min()), int(rows.max()), np.nonzero(line.any(axis=0))[0].tolist()
    (7, 32, [28, 29, 30, 31, 32])
    """
    masks = np.asarray(masks)
    flat = masks.reshape((-1,) + masks.shape[-2:])
    out = np.zeros(flat.shape, np.uint8)
    for k, m in enumerate(flat):  # one line per image
        shape = object_shape(m > 0)
        if shape is None:
            continue
        x, y, theta, _, w = geometric_grasp(shape, h=0.0)
        half = 0.5 * (w - 1) * np.array([np.cos(theta), np.sin(theta)])
        # pixel centres are at +0.5: the line's ends in cv2's integer pixel indices
        a, b = (np.round(np.array([x, y]) - 0.5 + sgn * half).astype(int) for sgn in (-1, 1))
        cv2.line(out[k], (int(a[0]), int(a[1])), (int(b[0]), int(b[1])), 255, thickness)
    return out.reshape(masks.shape)


def translation_counts(positives, mask: np.ndarray, top: np.ndarray | None, min_solidity: float = 0.90) -> np.ndarray:
    """How many of one image's labels stay right when moved to its object's centroid, and to its top's.

    Every positive of a solid object (solidity at least ``min_solidity``) with
    a top is moved, angle and size kept, to the centroid of the whole mask and
    to the centroid of the top, and scored against the image's positives with
    the rectangle metric. Where the labels close on the top (a camera looking
    down, as Cornell's), the top keeps more of them right; where they sit at
    mid-height (a camera at 45 deg), the whole mask does. Images are scored
    alone, so counts of many images add up (:func:`translation_scores`).

    Parameters
    ----------
    positives : ndarray, shape (N, 4, 2), float
        The image's positive rectangles, image px.
    mask : ndarray, shape (H, W), bool
        The object mask.
    top : ndarray, shape (H, W), bool, or None
        The object's top (:func:`object_top`); None: unknown, nothing is counted.
    min_solidity : float

    Returns
    -------
    counts : ndarray, shape (3,), int
        Positives right at the centroid, right at the top, and counted (all
        zero for an object too hollow, without a top or without positives).

    References
    ----------
    The move is the paper's Pose Translation (eq. 10), to the whole mask's
    centroid or to its top's; choosing between them by these counts is not in
    the paper.

    Examples
    --------
    >>> mask = np.zeros((60, 80), bool); mask[10:50, 20:60] = True
    >>> top = np.zeros_like(mask); top[10:20, 20:60] = True  # the top strip, where the labels close
    >>> label = np.array([[[30.0, 17.5], [50.0, 17.5], [50.0, 12.5], [30.0, 12.5]]])  # across the strip's middle
    >>> translation_counts(label, mask, top).tolist()
    [0, 1, 1]
    """
    pos = np.asarray(positives, dtype=float).reshape(-1, 4, 2)
    shape = object_shape(mask) if top is not None and top.any() and len(pos) else None
    if shape is None or shape.solidity < min_solidity:
        return np.zeros(3, int)
    params = corners_to_params(pos)
    ids = np.arange(len(pos)).astype(str)  # each positive is its own "image": right where it meets any positive
    gt_ids = np.repeat(ids, len(pos))
    right = []
    for where in (mask, top):
        p = params.copy()
        p[:, :2] = centroid(where)
        result = evaluate_rectangles(params_to_corners(p), ids, np.zeros(len(ids), int), np.tile(pos, (len(pos), 1, 1)),
                                     gt_ids)
        right.append(int(result.correct.sum()))
    return np.array([*right, len(pos)])


def translation_scores(counts) -> dict:
    """The shares of labels that stay right moved to the objects' centroids and to their tops'.

    Parameters
    ----------
    counts : array_like, shape (N, 3) or (3,), int
        :func:`translation_counts` of N images, or their sum.

    Returns
    -------
    scores : dict
        ``centroid`` and ``top``: the share of the counted positives right
        after the move (NaN with none); ``labels``: how many were counted.

    Examples
    --------
    >>> translation_scores([[3, 1, 4], [1, 1, 2]])
    {'centroid': 0.6666666666666666, 'top': 0.3333333333333333, 'labels': 6}
    """
    right_centroid, right_top, labels = np.asarray(counts, dtype=int).reshape(-1, 3).sum(axis=0).tolist()
    if not labels:
        return {"centroid": float("nan"), "top": float("nan"), "labels": 0}
    return {"centroid": right_centroid / labels, "top": right_top / labels, "labels": labels}
