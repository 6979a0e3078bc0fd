"""Regular/irregular routing, translation to the centroid, seating and refinement.

The paper moves a generated rectangle to the object's centroid when a
person judges the object regular and solid; pix2grasp decides from the mask:

**The routing rule.** An object is *regular* (translate) when all hold:
solidity (area over convex-hull area) at least ``min_solidity`` (0.90),
inner holes below ``max_hole_fraction`` (2 %) of its area, and the centroid
pixel on the object, and (where the gripper's opening is known) a minor
extent at most ``max_width``. Otherwise it is *irregular* (keep the generated
position): rings, frames, cups seen from above, U-shapes and most
non-convex meshes, whose centroid may lie in free space, and objects wider
than the jaws open, whose only grasps are at their edges.

**The dent limit.** A thin object's mask, its edge ragged by a few pixels,
loses a tenth of its hull and falls below the solidity limit. With
``max_concavity`` such an object counts as solid where no dent in its outline
(``ObjectShape.concavity``) is deeper; a U, an L or a handle dents it by tens
of pixels. With 6 px (:data:`MAX_CONCAVITY`, ``annotate``'s default since
2026-12-22) the rule routes the real Cornell photos as their hand labels do on
86.7 % of them, against 78.3 % by solidity alone (90.0 % with masks completed by
depth); on its own it changes no label there, since the generator draws the
thin objects' labels about their middles, but with depth masks and the top it
is part of the recipe that won on fresh seeds (``benchmarks/real_photos.py``).

**The span limit.** A rectangle moved to the centroid keeps its angle and
opening, so it can only be right where the jaws close across the object there.
``annotate`` passes as ``max_width`` the widest opening its model was trained
on (``TrainConfig.opening_p95``, the 95th percentile of the training
rectangles' openings): a box standing on the table, seen from above as a face
wider than any labelled grasp and grasped only along its top edge, keeps the
generator's position. Where the training labels open as wide as the objects
(the synthetic scenes' grasps across the minor axis), the limit seldom acts.

**Seating.** A label the generator drew with its centre off the object (in a
ring's hole, beside a box's pale face, just past an edge) closes the jaws on
nothing. :func:`seat_on_object` moves such a label along its opening onto the
nearest stretch of the object the opening's line crosses, centred on that
stretch; angle and size are kept, and a label already on the object, or whose
line meets none of it, stays. ``annotate`` seats its labels after ordering
them: the ranker and the votes judge what the generator drew, the seat
corrects where the chosen label lands.

**The top.** Where depth is beside the image, ``annotate`` (``--translate-to
top``, its default since 2026-12-22) moves a regular object's label to the centroid of its top
(:func:`~pix2grasp.datasets.objects.object_top`) rather than of its whole
mask: a box lying on its side shows a side face below its top, the mask's
centroid falls on that face, and the jaws close across the top. With
``top_span`` the span limit, too, judges the top (its minor extent, the
``span`` of :func:`route`): a box whose top is a strip narrower than the
jaws open moves there however wide its side face.
"""

from __future__ import annotations

import numpy as np

from ..datasets.geometry import H, THETA, W
from ..datasets.objects import ObjectShape
from ..generators.pix2pix.config import REFINES

__all__ = ["route", "translate_to_centroid", "seat_on_object", "refine", "ROUTES", "TRANSLATE_TARGETS",
           "MAX_CONCAVITY"]

ROUTES = ("auto", "translate", "keep")
#: Where a translated label moves: the object's centroid, or its top's (with depth).
TRANSLATE_TARGETS = ("centroid", "top")
#: ``annotate``'s dent limit, px (``max_concavity``): between the 2-4 px dents that a ragged edge cuts into a thin
#: object's mask and the 9 px and deeper of the real photos' irregular objects below the solidity limit.
MAX_CONCAVITY = 6.0


def route(shape: ObjectShape | None, min_solidity: float = 0.90, max_hole_fraction: float = 0.02,
          max_width: float | None = None, span: float | None = None,
          max_concavity: float | None = None) -> tuple[str, str]:
    """Decide regular vs irregular from an object's shape.

    Parameters
    ----------
    shape : ObjectShape or None
        The object (:func:`~pix2grasp.datasets.objects.object_shape`); None: no object found.
    min_solidity : float
        Area over convex-hull area below which the object is irregular.
    max_hole_fraction : float
        Inner holes' area, as a share of the object's, above which it is irregular.
    max_width : float, optional
        Px: an object whose minor extent exceeds it is irregular, too wide for
        the jaws to close across at its centroid. None: no limit.
    span : float, optional
        Px: the extent ``max_width`` judges, where it is not the whole
        object's (the minor extent of its top, when labels move to the top's
        centroid). None: ``shape.minor_length``.
    max_concavity : float, optional
        Px: an object below ``min_solidity`` whose deepest dent
        (``shape.concavity``) is no deeper counts as solid (``annotate``'s
        default, :data:`MAX_CONCAVITY`). None or 0: solidity alone.

    Returns
    -------
    route : str
        ``regular`` or ``irregular``.
    reason : str
        Which test decided it.

    Examples
    --------
    >>> from pix2grasp.datasets.objects import object_shape
    >>> m = np.zeros((50, 50), bool); m[10:40, 15:35] = True
    >>> route(object_shape(m))
    ('regular', 'solid')
    >>> route(object_shape(m), max_width=15.0)
    ('irregular', 'minor extent 20 px wider than 15 px')
    >>> route(object_shape(m), max_width=15.0, span=12.0)  # a top 12 px across
    ('regular', 'solid')
    >>> u = m.copy(); u[10:22, 21:29] = False  # a U: a slot 12 px deep
    >>> route(object_shape(u), max_concavity=6.0)
    ('irregular', 'solidity 0.81')
    >>> thin = np.zeros((50, 50), bool); thin[5:45, 20:25] = True  # 5 px wide, its edges ragged by a pixel
    >>> thin[6:44:4, 24] = thin[8:44:4, 20] = False
    >>> route(object_shape(thin)), route(object_shape(thin), max_concavity=6.0)
    (('irregular', 'solidity 0.88'), ('regular', 'solidity 0.88, dents 1 px deep at most'))
    """
    if shape is None:
        return "irregular", "no object"
    if shape.hole_fraction > max_hole_fraction:
        return "irregular", f"holes {shape.hole_fraction:.0%} of area"
    if not shape.centroid_on_object:
        return "irregular", "centroid off the object"
    shallow = bool(max_concavity) and shape.concavity <= max_concavity  # None or 0: solidity alone
    if shape.solidity < min_solidity and not shallow:
        return "irregular", f"solidity {shape.solidity:.2f}"
    width = shape.minor_length if span is None else span
    if max_width is not None and width > max_width:
        return "irregular", f"minor extent {width:.0f} px wider than {max_width:.0f} px"
    if shape.solidity < min_solidity:
        return "regular", f"solidity {shape.solidity:.2f}, dents {shape.concavity:.0f} px deep at most"
    return "regular", "solid"


def translate_to_centroid(params, centroid) -> np.ndarray:
    """Move rectangles (N, 5) so their centres land on ``centroid`` (2,); angle and size kept.

    References
    ----------
    The paper's Pose Translation module and eq. 10.
    """
    p = np.array(params, dtype=np.float64).reshape(-1, 5)
    p[:, :2] = np.asarray(centroid, dtype=np.float64)
    return p


def seat_on_object(params, mask: np.ndarray, reach: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Move rectangles whose centre is off the object along their opening onto it.

    Parameters
    ----------
    params : array_like, shape (N, 5) or (5,)
        ``x, y, theta, h, w`` in the mask's frame (px, rad).
    mask : ndarray, shape (H, W), bool
        The object.
    reach : float
        How far along the opening to look, each way, as a share of the opening ``w``.

    Returns
    -------
    seated : ndarray, shape (N, 5), float64
        A rectangle whose centre pixel is off the mask moves to the middle of
        the run of mask pixels nearest its centre on the line through it along
        ``theta`` (of the part of that run within ``reach``); the others are
        unchanged.
    shift : ndarray, shape (N,), float64
        How far each moved, px (0 where it stayed).

    References
    ----------
    Not in the paper: a refinement after its Pose Translation (eq. 10) for
    the labels that are not translated. On the real-photo benchmark
    (``benchmarks/real_photos.py``) it moved 0 to 4 first labels a fold and
    never turned a right one wrong.

    Examples
    --------
    >>> ring = np.zeros((60, 60), bool); ring[10:50, 10:50] = True; ring[22:38, 22:38] = False  # rims 12 px wide
    >>> seated, shift = seat_on_object([[30, 30, 0, 6, 20], [15, 30, 0, 6, 20]], ring)  # in the hole, on the rim
    >>> seated[:, 0].round(1).tolist(), shift.round(1).tolist()  # the first onto the nearer rim (x 38 to 50)
    ([43.5, 15.0], [13.5, 0.0])
    """
    p = np.array(params, dtype=np.float64).reshape(-1, 5)
    height, width = mask.shape
    t = np.linspace(-1.0, 1.0, 2 * int(np.ceil(reach * max(p[:, W].max(initial=0.0), 1.0))) + 1)  # unit steps at most
    along = t[None, :] * reach * p[:, W, None]  # (N, T) px from the centre
    xs = p[:, 0, None] + along * np.cos(p[:, THETA, None])
    ys = p[:, 1, None] + along * np.sin(p[:, THETA, None])
    inside = (xs >= 0) & (xs < width) & (ys >= 0) & (ys < height)
    on = inside & mask[np.clip(ys, 0, height - 1).astype(int), np.clip(xs, 0, width - 1).astype(int)]
    centre = len(t) // 2
    move = ~on[:, centre] & on.any(axis=1)
    index = np.arange(len(t))
    nearest = np.argmin(np.where(on, np.abs(index - centre), len(t)), axis=1)  # the on-sample nearest the centre
    start = np.where(~on & (index < nearest[:, None]), index, -1).max(axis=1) + 1
    end = np.where(~on & (index > nearest[:, None]), index, len(t)).min(axis=1) - 1
    each = np.arange(len(p))
    middle = (along[each, start] + along[each, end]) / 2
    shift = np.where(move, middle, 0.0)
    seated = p.copy()
    seated[:, 0] += shift * np.cos(p[:, THETA])
    seated[:, 1] += shift * np.sin(p[:, THETA])
    return seated, np.abs(shift)


def refine(params, mode: str = "fixed", h: float | None = None, w: float | None = None, mask=None,
           clearance: float = 6.0) -> np.ndarray:
    """Set rectangle sizes (N, 5).

    Parameters
    ----------
    mode : {'fixed', 'measured', 'none'}
        ``fixed``: ``h`` and ``w`` given (the training medians stored with the
        model); ``measured``: ``w`` is the object's extent along the opening
        direction through the rectangle's band, plus ``clearance`` px on each
        side (``h`` kept, or ``h`` if given); ``none``: the sizes as generated.
    mask : ndarray of bool, shape (H, W)
        The object, for ``measured``.
    """
    p = np.array(params, dtype=np.float64).reshape(-1, 5)
    if mode == "none":
        return p
    if mode == "fixed":
        if h is not None:
            p[:, H] = h
        if w is not None:
            p[:, W] = w
        return p
    if mode not in REFINES:
        raise ValueError(f"refine mode must be one of {', '.join(REFINES)}, got {mode!r}")
    if mask is None or not np.any(mask):
        return p
    if h is not None:
        p[:, H] = h
    ys, xs = np.nonzero(mask)
    pts = np.column_stack([xs + 0.5, ys + 0.5])
    for k in range(len(p)):  # a few rectangles per image; each a vectorised projection
        u = np.array([np.cos(p[k, THETA]), np.sin(p[k, THETA])])
        v = np.array([-u[1], u[0]])
        rel = pts - p[k, :2]
        band = np.abs(rel @ v) <= p[k, H] / 2
        if band.any():
            along = rel[band] @ u
            p[k, :2] += u * (along.max() + along.min()) / 2
            p[k, W] = along.max() - along.min() + 1 + 2 * clearance
    return p
