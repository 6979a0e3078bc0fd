"""Ground-truth grasp rectangles for a parallel-jaw gripper, from an object's silhouette.

The method (antipodal sweeps over the silhouette):

1. For each of ``n_angles`` opening directions ``u`` the object mask is
   rotated so that ``u`` is the x axis. In the rotated mask every row is a
   line the jaws could close along.
2. A jaw is ``h`` pixels wide (the plate size), so a grasp centred on row
   ``r`` closes on the band of rows ``r +- h/2``. The band's occupancy (the
   mask dilated over the band), with gaps too narrow for a plate closed,
   splits into runs: each run is something the plates can close on from
   free space on both sides (the whole object, or one wall of a hollow
   one). The opening is the run plus a clearance on each side, so both
   plates land beside the object and never on it; it must fit the stroke.
3. Antipodality and flush contact: row by row over the band, the object's
   boundary must lie within a tolerance of each plate over most of the
   plate's width, and the two boundaries must be parallel (within twice the
   friction angle). The fitted slope of the boundaries then turns the
   opening direction onto the faces' normal, so a box is grasped exactly
   across opposite faces; a corner or a slanted edge fails.
4. Each candidate is scored (flushness of the contacts, nearness to the
   object's centroid) and a greedy
   non-maximum suppression over position and angle keeps a diverse set of
   2 to 10 positives, like Cornell's labels.
5. Negatives are nearby failures, each verified to fail a test: too wide
   (opening beyond the stroke), a plate on the object (the rectangle
   shifted or narrowed so a plate lands on the object), and not antipodal
   (the opening turned so the contact normals leave the friction cone).

Pixel sizes come from a pixels-per-metre scale at the object's depth, so the
gripper is given in metres. Everything is vectorised over rows and angles.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage

from ...datasets.geometry import params_to_corners
from ...datasets.gripper import BAXTER_GRIPPER, Gripper

__all__ = ["GraspLabels", "grasps_from_mask", "box_face_angle_error"]


@dataclass
class GraspLabels:
    """Positives and negatives of one image.

    Attributes
    ----------
    positives : ndarray, shape (P, 4, 2)
    negatives : ndarray, shape (Q, 4, 2)
    positive_params, negative_params : ndarray, shape (P, 5), (Q, 5)
    negative_reasons : list of str
        ``too_wide``, ``plate_on_object`` or ``not_antipodal``.
    scores : ndarray, shape (P,)
    """

    positives: np.ndarray
    negatives: np.ndarray
    positive_params: np.ndarray
    negative_params: np.ndarray
    negative_reasons: list
    scores: np.ndarray


def _rotated(mask: np.ndarray, angle_deg: float, centre):
    """Rotate a mask so that direction ``angle_deg`` (y-down image frame) becomes +x, and the map back."""
    h, w = mask.shape
    diag = int(np.ceil(np.hypot(h, w))) + 4
    M = cv2.getRotationMatrix2D((float(centre[0]) - 0.5, float(centre[1]) - 0.5), angle_deg, 1.0)
    # cv2 angles are counter-clockwise on screen; ours (y-down atan2) run clockwise, so +angle_deg undoes theta.
    M[:, 2] += [diag / 2 - centre[0] + 0.5, diag / 2 - centre[1] + 0.5]
    rot = cv2.warpAffine(mask.astype(np.float32), M, (diag, diag), flags=cv2.INTER_LINEAR)
    inv = cv2.invertAffineTransform(M)
    return rot, inv


def _candidates_for_angle(mask_f, theta, centre, jaw_px, clear_px, max_open_px, friction_deg, flush_tol=0.15,
                          min_flush=0.8):
    """All grasp candidates of one opening direction: params (K, 5) and scores (K,).

    In the rotated mask, ``occ[r, c]`` says whether the jaw band centred on
    row ``r`` meets the object at column ``c``; gaps narrower than a plate
    plus its clearance are closed, so every remaining run of ``occ`` is
    something the plates can close on from free space on both sides: the
    whole object, or one wall of a hollow one.
    """
    rot, inv = _rotated(mask_f, np.degrees(theta), centre)
    obj = (rot > 0.5).astype(np.uint8)
    half = max(1, int(round(jaw_px / 2)))
    occ = cv2.dilate(obj, np.ones((2 * half + 1, 1), np.uint8))
    gap = int(np.ceil(2 * clear_px + 3))
    occ = cv2.morphologyEx(occ, cv2.MORPH_CLOSE, np.ones((1, gap), np.uint8))
    # Only rows whose whole band lies on the object's rows: the plates must meet the object over their width.
    rows_on = ndimage.minimum_filter1d(obj.any(axis=1).astype(np.uint8), 2 * half + 1, mode="constant", cval=0)
    occ[rows_on == 0] = 0
    padded = np.pad(occ, ((0, 0), (1, 1)))
    d = np.diff(padded.astype(np.int8), axis=1)
    sr, sc = np.nonzero(d == 1)  # run starts (row-major order, so starts and ends pair up)
    er, ec = np.nonzero(d == -1)  # one past the run's last column
    if len(sr) == 0:
        return np.zeros((0, 5)), np.zeros(0)
    W = occ.shape[1]
    extent = ec - sc
    width = extent + 2 * clear_px
    ok = (width <= max_open_px) & (sc - clear_px >= 1) & (ec + clear_px <= W - 1)
    r, c0, c1, width = sr[ok], sc[ok], ec[ok] - 1, width[ok]
    if len(r) == 0:
        return np.zeros((0, 5)), np.zeros(0)
    # Contact faces: row by row over the band, the first object pixel within ``tol`` of each plate
    # (a small gathered window per candidate, not a scan of whole rows).
    H = obj.shape[0]
    tol = max(2.0, flush_tol * jaw_px)
    L = int(tol) + 1
    band = np.clip(r[:, None] + np.arange(-half, half + 1)[None, :], 0, H - 1)  # (K, B)
    steps = np.arange(L)
    win_l = obj[band[:, :, None], np.clip(c0[:, None, None] + steps, 0, W - 1)] > 0  # (K, B, L)
    win_r = obj[band[:, :, None], np.clip(c1[:, None, None] - steps, 0, W - 1)] > 0
    present_l, present_r = win_l.any(axis=2), win_r.any(axis=2)
    left = c0[:, None] + np.argmax(win_l, axis=2).astype(float)
    right = c1[:, None] - np.argmax(win_r, axis=2).astype(float)
    present = present_l & present_r
    flush_l, flush_r = present_l.mean(axis=1), present_r.mean(axis=1)
    # Antipodal, planar contacts: both plates lie flush on the object over most of their width.
    good = (flush_l >= min_flush) & (flush_r >= min_flush)
    if not good.any():
        return np.zeros((0, 5)), np.zeros(0)
    r, c0, c1, width = r[good], c0[good], c1[good], width[good]
    left, right, present = left[good], right[good], present[good]
    score = 0.5 * (flush_l[good] + flush_r[good])
    # Slope of the two contact boundaries (columns per row): the faces' tilt against the plates.
    rows = np.arange(-half, half + 1, dtype=float)[None, :]
    w8 = present.astype(float)
    n = np.maximum(w8.sum(axis=1, keepdims=True), 1)
    rm = (w8 * rows).sum(axis=1, keepdims=True) / n
    var = np.maximum((w8 * (rows - rm) ** 2).sum(axis=1), 1e-9)
    slope_l = (w8 * (rows - rm) * (left - (w8 * left).sum(axis=1, keepdims=True) / n)).sum(axis=1) / var
    slope_r = (w8 * (rows - rm) * (right - (w8 * right).sum(axis=1, keepdims=True) / n)).sum(axis=1) / var
    tilt = -np.arctan(0.5 * (slope_l + slope_r))  # turning the opening by this makes it normal to the faces
    parallel = np.abs(np.arctan(slope_l) - np.arctan(slope_r)) < np.radians(2 * friction_deg)
    r, c0, c1, width, score, tilt = r[parallel], c0[parallel], c1[parallel], width[parallel], score[parallel], \
        tilt[parallel]
    if len(r) == 0:
        return np.zeros((0, 5)), np.zeros(0)
    cx_rot = (c0 + c1 + 1) / 2
    # OpenCV puts pixel centres at integers, pix2grasp at +0.5: shift into its frame and back.
    pts = np.stack([cx_rot - 0.5, r.astype(float), np.ones_like(cx_rot)], axis=1) @ inv.T + 0.5
    params = np.column_stack([pts, theta + tilt, np.full(len(r), jaw_px), width])
    return params, score


def _nms(params, score, centroid, min_dist, min_angle, max_keep):
    """Greedy non-maximum suppression over position and angle, best score (and nearest the centroid) first."""
    d_centroid = np.linalg.norm(params[:, :2] - centroid, axis=1)
    order = np.lexsort((d_centroid, -np.round(score, 2)))
    keep = []
    for i in order:
        if len(keep) >= max_keep:
            break
        if keep:
            k = np.array(keep)
            near = np.linalg.norm(params[k, :2] - params[i, :2], axis=1) < min_dist
            da = np.abs((params[k, 2] - params[i, 2] + np.pi / 2) % np.pi - np.pi / 2)
            if np.any(near & (da < min_angle)):
                continue
        keep.append(i)
    return np.array(keep, dtype=int)


def _refine_angles(mask, params, clear_px, max_open_px, span_deg=8.0, step_deg=0.5):
    """Turn each grasp to the nearby direction that closes narrowest on the object.

    Across two parallel faces the band's extent is smallest exactly along
    their normal, so this makes box grasps face-normal; on round shapes the
    extent is flat and the grasp keeps its direction. Centre and opening are
    re-measured for the new direction. Uses the boundary pixels only.

    Returns
    -------
    refined : ndarray, shape (K, 5)
    """
    if len(params) == 0:
        return params
    m = mask.astype(np.uint8)
    edge = m & ~cv2.erode(m, np.ones((3, 3), np.uint8))
    ys, xs = np.nonzero(edge)
    P = np.column_stack([xs + 0.5, ys + 0.5])  # (N, 2)
    deltas = np.radians(np.arange(-span_deg, span_deg + 1e-9, step_deg))
    th = params[:, 2:3] + deltas[None, :]  # (K, J)
    u = np.stack([np.cos(th), np.sin(th)], axis=-1)  # (K, J, 2)
    v = np.stack([-np.sin(th), np.cos(th)], axis=-1)
    rel = P[None, None, :, :] - params[:, None, None, :2]  # (K, 1, N, 2)
    along = np.einsum("kjd,kjnd->kjn", u, np.broadcast_to(rel, (len(params), len(deltas)) + rel.shape[2:]))
    across = np.einsum("kjd,kjnd->kjn", v, np.broadcast_to(rel, (len(params), len(deltas)) + rel.shape[2:]))
    in_band = np.abs(across) <= params[:, 3, None, None] / 2
    hi = np.where(in_band, along, -np.inf).max(axis=2)
    lo = np.where(in_band, along, np.inf).min(axis=2)
    extent = hi - lo  # (K, J)
    # Prefer the original direction unless turning narrows the grasp by more than half a pixel.
    j0 = len(deltas) // 2
    best = np.argmin(extent + 1e-3 * np.abs(deltas)[None, :], axis=1)
    best = np.where(extent[np.arange(len(params)), best] < extent[:, j0] - 0.5, best, j0)
    k = np.arange(len(params))
    out = params.copy()
    out[:, 2] = th[k, best]
    mid = (hi[k, best] + lo[k, best]) / 2
    out[:, :2] = params[:, :2] + mid[:, None] * u[k, best]
    out[:, 4] = extent[k, best] + 2 * clear_px
    ok = np.isfinite(out).all(axis=1) & (out[:, 4] <= max_open_px)
    out[~ok] = params[~ok]
    out[:, 2] = (out[:, 2] + np.pi / 2) % np.pi - np.pi / 2
    return out


def _plates_free(mask, params, px=3):
    """(N,) bool: both plate strips (just outside the rectangle's plate edges) hold no object pixels."""
    c = params_to_corners(params)
    h, w = mask.shape
    ok = np.ones(len(params), dtype=bool)
    for a, b in ((1, 2), (3, 0)):
        t = np.linspace(0, 1, 9)[None, :, None]
        line = c[:, a, None, :] + t * (c[:, b, None, :] - c[:, a, None, :])
        xi = np.clip(np.round(line[..., 0] - 0.5).astype(int), 0, w - 1)
        yi = np.clip(np.round(line[..., 1] - 0.5).astype(int), 0, h - 1)
        inside = (line[..., 0] >= 0) & (line[..., 0] < w) & (line[..., 1] >= 0) & (line[..., 1] < h)
        ok &= ~np.any(mask[yi, xi] & inside, axis=1) & inside.all(axis=1)
    return ok


def grasps_from_mask(
    mask: np.ndarray,
    px_per_m: float,
    gripper: Gripper = BAXTER_GRIPPER,
    rng: np.random.Generator | None = None,
    n_angles: int = 36,
    friction_deg: float = 15.0,
    max_positives: int = 10,
    max_negatives: int = 6,
) -> GraspLabels:
    """Antipodal grasp rectangles for one object mask.

    Parameters
    ----------
    mask : ndarray of bool, shape (H, W)
        The object's pixels.
    px_per_m : float
        Image scale at the object (focal length / depth), px per metre.
    gripper : Gripper
    rng : numpy Generator, optional
        Used to choose among negatives.
    n_angles : int
        Opening directions tried over 180 deg.
    friction_deg : float
        Half-angle of the friction cone, degrees: the two contact faces may
        differ by twice this.
    max_positives, max_negatives : int

    Returns
    -------
    GraspLabels
        Rectangles in Cornell corner order (p0 -> p1 the opening).

    Examples
    --------
    >>> m = np.zeros((200, 200), bool); m[80:120, 60:140] = True
    >>> labels = grasps_from_mask(m, px_per_m=1000.0)
    >>> bool(len(labels.positives) >= 2)
    True
    """
    rng = rng if rng is not None else np.random.default_rng(0)
    mask = np.asarray(mask, dtype=bool)
    if not mask.any():
        empty = np.zeros((0, 4, 2))
        return GraspLabels(empty, empty, np.zeros((0, 5)), np.zeros((0, 5)), [], np.zeros(0))
    ys, xs = np.nonzero(mask)
    centroid = np.array([xs.mean() + 0.5, ys.mean() + 0.5])
    jaw_px = gripper.jaw_size * px_per_m
    clear_px = gripper.clearance * px_per_m
    max_open_px = gripper.max_opening * px_per_m
    thetas = np.linspace(-np.pi / 2, np.pi / 2, n_angles, endpoint=False)
    # Work in a window around the object: rotations of the whole image would cost 10x more.
    pad = int(np.ceil(2 * clear_px + jaw_px)) + 4
    x0, y0 = max(xs.min() - pad, 0), max(ys.min() - pad, 0)
    x1, y1 = min(xs.max() + pad + 1, mask.shape[1]), min(ys.max() + pad + 1, mask.shape[0])
    window = np.zeros((y1 - y0 + 2 * pad, x1 - x0 + 2 * pad), np.float32)  # padded: off-image counts as free
    window[pad : pad + y1 - y0, pad : pad + x1 - x0] = mask[y0:y1, x0:x1]
    offset = np.array([x0 - pad, y0 - pad], dtype=float)
    mask_f = window
    all_p, all_s = [], []
    for th in thetas:  # a handful of whole-image operations per angle, vectorised over rows
        p, s = _candidates_for_angle(mask_f, th, centroid - offset, jaw_px, clear_px, max_open_px, friction_deg)
        p[:, :2] += offset
        all_p.append(p)
        all_s.append(s)
    params = np.concatenate(all_p)
    score = np.concatenate(all_s)
    if len(params):
        free = _plates_free(mask, params)
        params, score = params[free], score[free]
        # Closeness to the centroid (in jaw widths) breaks ties toward balanced grasps.
        score = score - 0.05 * np.linalg.norm(params[:, :2] - centroid, axis=1) / max(jaw_px, 1)
    keep = _nms(params, score, centroid, min_dist=1.5 * jaw_px, min_angle=np.radians(20), max_keep=max_positives)
    pos = params[keep] if len(params) else np.zeros((0, 5))
    if len(pos):
        refined = _refine_angles(mask, pos, clear_px, max_open_px)
        pos = np.where(_plates_free(mask, refined)[:, None], refined, pos)
    neg, reasons = _negatives(mask, pos, jaw_px, clear_px, max_open_px, rng, max_negatives)
    return GraspLabels(params_to_corners(pos), params_to_corners(neg), pos, neg, reasons,
                       score[keep] if len(params) else np.zeros(0))


def _negatives(mask, pos, jaw_px, clear_px, max_open_px, rng, max_negatives):
    """Nearby failures of the positives, each checked to fail."""
    if len(pos) == 0:
        return np.zeros((0, 5)), []
    cands, reasons = [], []
    for p in pos[: max(2, max_negatives)]:
        x, y, th, h, w = p
        u = np.array([np.cos(th), np.sin(th)])
        # Too wide: an opening past the stroke.
        cands.append([x, y, th, h, max_open_px * rng.uniform(1.15, 1.5)])
        reasons.append("too_wide")
        # A plate on the object: narrowed to lie inside the contact points.
        cands.append([x, y, th, h, max(4.0, (w - 2 * clear_px) * rng.uniform(0.4, 0.7))])
        reasons.append("plate_on_object")
        # Shifted along the opening so that one plate lands on the object.
        s = rng.choice([-1, 1]) * w * rng.uniform(0.3, 0.45)
        cands.append([x + s * u[0], y + s * u[1], th, h, w])
        reasons.append("plate_on_object")
        # Turned away from the antipodal direction.
        cands.append([x, y, th + rng.choice([-1, 1]) * np.radians(rng.uniform(40, 90)), h, w])
        reasons.append("not_antipodal")
    cands = np.array(cands)
    cands[:, 2] = (cands[:, 2] + np.pi / 2) % np.pi - np.pi / 2
    fails = _fails(mask, cands, reasons, max_open_px)
    idx = np.flatnonzero(fails)
    if len(idx) > max_negatives:
        idx = np.sort(rng.choice(idx, max_negatives, replace=False))
    return cands[idx], [reasons[i] for i in idx]


def _fails(mask, cands, reasons, max_open_px):
    """Verify that each candidate negative really fails: too wide, or a plate on the object."""
    too_wide = cands[:, 4] > max_open_px
    on_object = ~_plates_free(mask, cands)
    r = np.array(reasons)
    # A turned rectangle fails when its plates hit the object or its opening no longer fits.
    return np.where(r == "too_wide", too_wide, np.where(r == "plate_on_object", on_object, on_object | too_wide))


def box_face_angle_error(theta, face_angles) -> np.ndarray:
    """Angle (rad) between each grasp's opening direction and the nearest of a box's face normals.

    Parameters
    ----------
    theta : array_like, shape (N,)
        Opening directions, rad (y-down image frame).
    face_angles : array_like, shape (K,)
        Image directions of the box's side-face normals, rad.

    Returns
    -------
    error : ndarray, shape (N,)
        In [0, pi/2].
    """
    t = np.asarray(theta, dtype=float)[:, None]
    f = np.asarray(face_angles, dtype=float)[None, :]
    d = np.abs((t - f + np.pi / 2) % np.pi - np.pi / 2)
    return d.min(axis=1)
