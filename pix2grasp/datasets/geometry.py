"""Grasp-rectangle geometry, vectorised over N rectangles.

Conventions (README, "Conventions"): image pixels, x right, y down. A rectangle is
either its corners ``(N, 4, 2)`` in Cornell order or its parameters
``(N, 5)`` = ``x, y, theta, h, w`` (the paper's eq. 1):

* ``p0 -> p1`` and ``p2 -> p3`` are the opening edges (the jaws close along
  them), ``p1 -> p2`` and ``p3 -> p0`` the plate (jaw) edges;
* ``(x, y)`` is the mean of the corners;
* ``theta`` is the direction of ``p0 -> p1``, ``atan2(dy, dx)`` in the y-down
  frame, wrapped to ``[-pi/2, pi/2)``. GG-CNN and GR-ConvNet use ``-theta``;
* ``w = |p0 p1|`` is the opening width, ``h = |p1 p2|`` the plate size.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "wrap_angle",
    "angle_difference",
    "corners_to_params",
    "params_to_corners",
    "translate",
    "rotate",
    "scale",
    "affine",
    "polygon_area",
    "rectangle_iou",
    "X",
    "Y",
    "THETA",
    "H",
    "W",
]

#: Columns of a rectangle parameter array ``(N, 5)``: ``p[:, W]`` is the opening, ``p[:, H]`` the plate size.
X, Y, THETA, H, W = range(5)


def _as_corners(corners) -> np.ndarray:
    c = np.asarray(corners, dtype=np.float64)
    if c.ndim == 2 and c.shape == (4, 2):
        c = c[None]
    if c.ndim != 3 or c.shape[1:] != (4, 2):
        raise ValueError(f"corners must have shape (N, 4, 2), got {c.shape}")
    return c


def _as_params(params) -> np.ndarray:
    p = np.asarray(params, dtype=np.float64)
    if p.ndim == 1 and p.shape == (5,):
        p = p[None]
    if p.ndim != 2 or p.shape[1] != 5:
        raise ValueError(f"params must have shape (N, 5) = x, y, theta, h, w; got {p.shape}")
    return p


def wrap_angle(theta):
    """Wrap angles to ``[-pi/2, pi/2)``, the period of a grasp rectangle.

    Parameters
    ----------
    theta : array_like of float
        Angles in radians, any shape.

    Returns
    -------
    wrapped : ndarray of float64
        Same shape, in ``[-pi/2, pi/2)``.

    Examples
    --------
    >>> float(wrap_angle(np.pi / 2))
    -1.5707963267948966
    """
    t = np.asarray(theta, dtype=np.float64)
    return np.mod(t + np.pi / 2, np.pi) - np.pi / 2


def angle_difference(a, b):
    """Unsigned angle between two grasp directions, modulo pi.

    Parameters
    ----------
    a, b : array_like of float
        Angles in radians, broadcastable.

    Returns
    -------
    diff : ndarray of float64
        In ``[0, pi/2]``; +89 deg and -89 deg differ by 2 deg.

    References
    ----------
    Jiang, Moseson, Saxena (2011), the rectangle metric's angle criterion.

    Examples
    --------
    >>> round(float(np.degrees(angle_difference(np.radians(89), np.radians(-89)))), 6)
    2.0
    """
    return np.abs(wrap_angle(np.asarray(a, dtype=np.float64) - b))


def corners_to_params(corners) -> np.ndarray:
    """Corners in Cornell order to ``x, y, theta, h, w``.

    Parameters
    ----------
    corners : array_like, shape (N, 4, 2) or (4, 2)
        Pixel coordinates, p0..p3 in Cornell order.

    Returns
    -------
    params : ndarray, shape (N, 5), float64
        ``x, y`` (px), ``theta`` (rad, y-down, in ``[-pi/2, pi/2)``), ``h, w`` (px).

    References
    ----------
    The paper's eq. 1 and Algorithm 1 (``theta = atan2(dy, dx)``).

    Examples
    --------
    >>> corners_to_params([[0, 0], [10, 0], [10, 4], [0, 4]]).round(3).tolist()
    [[5.0, 2.0, 0.0, 4.0, 10.0]]
    """
    c = _as_corners(corners)
    centre = c.mean(axis=1)
    opening = c[:, 1] - c[:, 0]
    theta = wrap_angle(np.arctan2(opening[:, 1], opening[:, 0]))
    w = np.hypot(opening[:, 0], opening[:, 1])
    plate = c[:, 2] - c[:, 1]
    h = np.hypot(plate[:, 0], plate[:, 1])
    return np.column_stack([centre, theta, h, w])


def params_to_corners(params) -> np.ndarray:
    """``x, y, theta, h, w`` to corners in Cornell order.

    Parameters
    ----------
    params : array_like, shape (N, 5) or (5,)
        ``x, y`` (px), ``theta`` (rad), ``h, w`` (px).

    Returns
    -------
    corners : ndarray, shape (N, 4, 2), float64
        ``p0 -> p1`` runs along ``theta`` with length ``w``; ``p1 -> p2`` has length ``h``.

    References
    ----------
    The paper's eq. 1.

    Examples
    --------
    >>> params_to_corners([5, 2, 0, 4, 10]).round(3).tolist()
    [[[0.0, 0.0], [10.0, 0.0], [10.0, 4.0], [0.0, 4.0]]]
    """
    p = _as_params(params)
    cos, sin = np.cos(p[:, 2]), np.sin(p[:, 2])
    u = np.stack([cos, sin], axis=1) * (p[:, 4:5] / 2)  # half opening, along theta
    v = np.stack([-sin, cos], axis=1) * (p[:, 3:4] / 2)  # half plate, across theta
    c = p[:, None, :2]
    return np.stack([-u - v, u - v, u + v, -u + v], axis=1) + c


def affine(corners, matrix) -> np.ndarray:
    """Apply a 2-D affine map to rectangle corners.

    Parameters
    ----------
    corners : array_like, shape (N, 4, 2)
    matrix : array_like, shape (2, 3) or (3, 3)
        ``[x', y'] = A @ [x, y] + t`` with ``matrix = [A | t]``.

    Returns
    -------
    corners : ndarray, shape (N, 4, 2), float64
        A map with negative determinant (a flip) also reverses the corner
        order's handedness; the opening edges stay ``p0 -> p1`` and ``p2 -> p3``.

    Examples
    --------
    >>> affine([[0, 0], [2, 0], [2, 1], [0, 1]], [[2, 0, 1], [0, 2, 0]])[0, 2].tolist()
    [5.0, 2.0]
    """
    c = _as_corners(corners)
    m = np.asarray(matrix, dtype=np.float64)
    if m.shape == (3, 3):
        m = m[:2]
    if m.shape != (2, 3):
        raise ValueError(f"affine matrix must be (2, 3) or (3, 3), got {m.shape}")
    return c @ m[:, :2].T + m[:, 2]


def translate(corners, offset) -> np.ndarray:
    """Shift rectangles by ``offset`` px, shape (2,) or (N, 2).

    Examples
    --------
    >>> translate([[0, 0], [1, 0], [1, 1], [0, 1]], [3, 4])[0, 0].tolist()
    [3.0, 4.0]
    """
    c = _as_corners(corners)
    off = np.asarray(offset, dtype=np.float64).reshape(-1, 1, 2)
    return c + off


def rotate(corners, angle, centre) -> np.ndarray:
    """Rotate rectangles by ``angle`` rad (y-down, positive = clockwise on screen) about ``centre``.

    Parameters
    ----------
    corners : array_like, shape (N, 4, 2)
    angle : float or array_like, shape (N,)
    centre : array_like, shape (2,) or (N, 2)

    Returns
    -------
    corners : ndarray, shape (N, 4, 2)
        ``theta`` of the result is ``wrap_angle(theta + angle)``.

    Examples
    --------
    >>> r = rotate(params_to_corners([0, 0, 0, 2, 4]), np.pi / 4, [0, 0])
    >>> round(float(np.degrees(corners_to_params(r)[0, 2])), 6)
    45.0
    """
    c = _as_corners(corners)
    a = np.broadcast_to(np.asarray(angle, dtype=np.float64), (c.shape[0],))
    cen = np.asarray(centre, dtype=np.float64).reshape(-1, 1, 2)
    cos, sin = np.cos(a)[:, None], np.sin(a)[:, None]
    d = c - cen
    x = cos * d[..., 0] - sin * d[..., 1]
    y = sin * d[..., 0] + cos * d[..., 1]
    return np.stack([x, y], axis=-1) + cen


def scale(corners, factor, centre=(0.0, 0.0)) -> np.ndarray:
    """Scale rectangles by ``factor`` (scalar or (sx, sy)) about ``centre``.

    Examples
    --------
    >>> scale([[0, 0], [1, 0], [1, 1], [0, 1]], 2)[0, 2].tolist()
    [2.0, 2.0]
    """
    c = _as_corners(corners)
    f = np.broadcast_to(np.asarray(factor, dtype=np.float64), (2,))
    cen = np.asarray(centre, dtype=np.float64)
    return (c - cen) * f + cen


def polygon_area(points, valid=None) -> np.ndarray:
    """Signed shoelace area of polygons given in vertex order.

    Parameters
    ----------
    points : ndarray, shape (N, M, 2)
    valid : ndarray of bool, shape (N, M), optional
        Vertices to use; invalid ones are skipped.

    Returns
    -------
    area : ndarray, shape (N,)
        Positive when the vertices turn clockwise on screen (y down).
    """
    p = np.asarray(points, dtype=np.float64)
    if valid is not None:
        # An invalid vertex repeats its predecessor, adding no area.
        idx = np.where(valid, np.arange(p.shape[1]), 0)
        idx = np.maximum.accumulate(idx, axis=1)
        first = np.argmax(valid, axis=1)
        idx = np.where(np.cumsum(valid, axis=1) == 0, first[:, None], idx)
        p = np.take_along_axis(p, idx[..., None], axis=1)
    nxt = np.roll(p, -1, axis=1)
    return 0.5 * np.sum(p[..., 0] * nxt[..., 1] - nxt[..., 0] * p[..., 1], axis=1)


def _inside_convex(points, polygon, eps):
    """(N, P) bool: points (N, P, 2) inside or on convex polygons (N, 4, 2)."""
    edges = np.roll(polygon, -1, axis=1) - polygon  # (N, 4, 2)
    rel = points[:, :, None, :] - polygon[:, None, :, :]  # (N, P, 4, 2)
    cross = edges[:, None, :, 0] * rel[..., 1] - edges[:, None, :, 1] * rel[..., 0]
    orient = np.sign(polygon_area(polygon))[:, None, None]
    return np.all(cross * orient >= -eps, axis=2)


def rectangle_iou(a, b) -> np.ndarray:
    """Exact Jaccard index of pairs of (rotated) convex quadrilaterals.

    The intersection of two convex polygons is the convex hull of the
    vertices of each that lie inside the other and of their edge
    crossings; those points are ordered by angle about their mean and the
    area follows from the shoelace formula. No rasterisation, so small
    rectangles are not biased.

    Parameters
    ----------
    a, b : array_like, shape (N, 4, 2)
        Corner sets, paired row by row (broadcast if one has N = 1).

    Returns
    -------
    iou : ndarray, shape (N,), float64
        In [0, 1]; 0 for a degenerate (zero-area) rectangle.

    References
    ----------
    Jiang, Moseson, Saxena (2011), the rectangle metric's Jaccard criterion.

    Examples
    --------
    >>> sq = [[0, 0], [2, 0], [2, 2], [0, 2]]
    >>> float(rectangle_iou(sq, [[1, 0], [3, 0], [3, 2], [1, 2]])[0])
    0.3333333333333333
    """
    a = _as_corners(a)
    b = _as_corners(b)
    a, b = np.broadcast_arrays(a, b)
    n = a.shape[0]
    if n == 0:
        return np.zeros(0)
    scale_ = np.maximum(np.abs(a).max(axis=(1, 2)), np.abs(b).max(axis=(1, 2)))[:, None] + 1.0
    eps = 1e-9 * scale_ ** 2

    # Vertices of one inside the other.
    a_in_b = _inside_convex(a, b, eps[:, :, None])
    b_in_a = _inside_convex(b, a, eps[:, :, None])

    # Edge-edge crossings: a_i + t * da_i = b_j + u * db_j.
    da = np.roll(a, -1, axis=1) - a  # (N, 4, 2)
    db = np.roll(b, -1, axis=1) - b
    denom = da[:, :, None, 0] * db[:, None, :, 1] - da[:, :, None, 1] * db[:, None, :, 0]  # (N,4,4)
    diff = b[:, None, :, :] - a[:, :, None, :]  # (N,4,4,2)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (diff[..., 0] * db[:, None, :, 1] - diff[..., 1] * db[:, None, :, 0]) / denom
        u = (diff[..., 0] * da[:, :, None, 1] - diff[..., 1] * da[:, :, None, 0]) / denom
    tol = 1e-12
    cross_ok = (np.abs(denom) > eps[:, :, None]) & (t >= -tol) & (t <= 1 + tol) & (u >= -tol) & (u <= 1 + tol)
    t = np.where(cross_ok, t, 0.0)  # parallel edges give inf/nan, which must not leak into sums
    cross_pts = a[:, :, None, :] + t[..., None] * da[:, :, None, :]

    pts = np.concatenate([a, b, cross_pts.reshape(n, 16, 2)], axis=1)  # (N, 24, 2)
    valid = np.concatenate([a_in_b, b_in_a, cross_ok.reshape(n, 16)], axis=1)

    count = valid.sum(axis=1)
    mean = (pts * valid[..., None]).sum(axis=1) / np.maximum(count, 1)[:, None]
    ang = np.arctan2(pts[..., 1] - mean[:, None, 1], pts[..., 0] - mean[:, None, 0])
    ang = np.where(valid, ang, np.inf)
    order = np.argsort(ang, axis=1)
    pts_sorted = np.take_along_axis(pts, order[..., None], axis=1)
    valid_sorted = np.take_along_axis(valid, order, axis=1)
    inter = np.where(count >= 3, np.abs(polygon_area(pts_sorted, valid_sorted)), 0.0)

    area_a = np.abs(polygon_area(a))
    area_b = np.abs(polygon_area(b))
    union = area_a + area_b - inter
    with np.errstate(divide="ignore", invalid="ignore"):
        iou = np.where(union > 0, inter / union, 0.0)
    return np.clip(iou, 0.0, 1.0)
