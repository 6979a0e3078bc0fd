"""From images to labels: ``extract`` (rectangles already drawn) and ``annotate`` (the whole pipeline).

``annotate`` runs, per image: the checkpoint's crop at each of ``scales``
(windows of 0.8 and 1 times the training crop's side by default), the
generator (on ``views`` symmetries of each crop, each output turned back,
and K stochastic samples with ``samples > 1``), pose extraction, the mapping back to the
image's pixels, the object mask and centroid, routing (regular/irregular),
translation of regular objects to the centroid, and refinement of h and w.
Candidates from all outputs are clustered by position and angle and ranked
by how many agree, so one image can carry several labels, as Cornell's do;
a model trained with ``rank='learned'`` then orders the :data:`RANK_POOL`
best-supported ones by its ranker and their votes together
(:func:`pix2grasp.datasets.ranking.rank_order`), the likeliest right first.
Voting over the eight views is the default: it is what lifts the generator
above the geometric baseline (see ``benchmarks/ablate_pix2pix.py``). The two
crop sizes bracket the scale training shows objects at: its jitter enlarges
each training crop by ``1 + jitter`` (1.12) before cutting a window of the
network's size, so a crop of the training side alone shows every object
smaller than any training input did. A
candidate whose extraction failed is never a label; it stays in the Parquet
with its status. With
``fallback='geometric'`` an image without a usable candidate gets the
geometric baseline instead (``source = geometric``); with ``fallback='ranked'``
(``annotate``'s default for a model with a ranker) the baseline's rectangle
also joins the ranker's pool and comes first where the ranker rates it above
the first Pix2Pix label. Last, a generated label whose centre is off its
object (in a hole, beside an edge) is seated on it along its opening
(``seat=True``, :func:`~.routing.seat_on_object`).

Outputs: ``OUT`` is a complete Cornell tree of the labelled images (see
:mod:`pix2grasp.datasets.trees`: ``01/pcd0100r.png`` linked to the input,
``cpos.txt``, an empty ``cneg.txt``, ``d.tiff`` when the image has depth),
which GG-CNN's and GR-ConvNet's loaders read as it is;
``annotations.parquet`` (one row per candidate, labels first, with
``source_image`` naming the input image); optional overlays and an HTML
contact sheet. Finished images are recorded in ``OUT/.done/`` so a rerun
resumes; with the model and options recorded there too
(``.done/options.json``), so that a rerun with others is refused rather than
mixing their labels in. ``shard = (i, n)`` takes every n-th image from the i-th, for many
machines writing into one ``OUT``: each shard writes its own
``annotations/part-<i>-of-<n>.parquet``, and every reader takes that folder
as one table (``pix2grasp merge`` joins it into one file).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pyarrow as pa

from ..datasets.cornell import GraspSample, image_id_for_image, label_path_for_image, write_cornell_rectangles
from ..datasets.depth import find_depth
from ..datasets.files import write_text_atomic
from ..datasets.geometry import H, THETA, W, X, Y, angle_difference, corners_to_params, params_to_corners
from ..datasets.images import read_depth, read_rgb, write_rgb
from ..datasets.objects import find_foreground, geometric_grasp, object_mask, object_shape, object_top, pick_object
from ..datasets.problems import InputError, Problems
from ..datasets.ranking import SUPPORT_WEIGHT, GraspRanker, rank_order
from ..datasets.tables import CORNER_COLUMNS, SCHEMA_VERSION, part_path, take_shard, write_table
from ..datasets.trees import cornell_ids, cornell_image_path, write_cornell_entry
from ..datasets.workers import blas_on_one_thread
from ..generators.pix2pix.config import SCALES
from .extraction import extract_pose
from .routing import MAX_CONCAVITY, ROUTES, TRANSLATE_TARGETS, refine, route, seat_on_object, translate_to_centroid

__all__ = ["Label", "extract_folder", "annotate", "cluster_candidates", "extract_candidates", "vote", "label_image",
           "write_baseline", "RANK_POOL", "FALLBACKS"]

#: How many of the best-supported rectangles a ranker reorders: the rest have too few votes to be worth a look.
RANK_POOL = 5
#: What an image's labels fall back on: the geometric baseline when Pix2Pix gave none, or also where it ranks first.
FALLBACKS = (None, "geometric", "ranked")


def _rows(image_rel, image_id, params, status, score, source, route_name, rect_index, extra=None):
    corners = params_to_corners(params)[0] if np.isfinite(params).all() else np.full((4, 2), np.nan)
    row = {"image_id": image_id, "image": image_rel, "label": "positive", "rect_index": int(rect_index),
           **dict(zip(["x", "y", "theta", "h", "w"], (float(v) for v in params))),
           **dict(zip(CORNER_COLUMNS, (float(v) for v in corners.reshape(-1)))),
           "source": source, "route": route_name, "score": float(score), "status": status}
    row.update(extra or {})
    return row


def extract_folder(generated, out, *, inputs=None, thickness: float = 2.0, plate_color=(0, 255, 0),
                   opening_color=(255, 255, 0), filled: bool = False, problems: Problems | None = None,
                   progress: bool = True) -> dict:
    """Poses from images that already carry drawn rectangles (no model).

    Parameters
    ----------
    generated : str or Path
        Folder of images with one rectangle drawn each.
    out : str or Path
        Gets ``<name>cpos.txt`` per image and ``poses.parquet``.
    inputs : str or Path, optional
        The same images without rectangles (matched by file name): their own
        green and yellow pixels are ignored.
    filled : bool
        Read marks with no readable outline as filled patches (generator output).

    Returns
    -------
    summary : dict
        ``images``, ``labels``, ``statuses`` (count per status), ``skipped``, ``table``.
    """
    from ..datasets.progress import track
    from ..datasets.images import list_images

    problems = problems if problems is not None else Problems()
    out = Path(out)
    files = list_images(generated)
    rows, statuses = [], {}
    for f in track(files, "extract", "img", enabled=progress):
        try:
            img = read_rgb(f)
            original = read_rgb(_input_for(Path(inputs), f.name)) if inputs is not None else None
        except InputError as err:
            problems.add_error(err, kind="unreadable images")
            continue
        if original is not None and original.shape != img.shape:
            problems.add(f, f"input image size {original.shape[:2]} differs from {img.shape[:2]}", kind="size mismatch")
            original = None
        e = extract_pose(img, original, plate_color, opening_color, thickness, filled=filled)
        statuses[e.status] = statuses.get(e.status, 0) + 1
        image_id = image_id_for_image(f.name)
        rel = f.relative_to(Path(generated)).as_posix()
        rows.append(_rows(rel, image_id, e.params, e.status, e.score, "drawn", "keep", 0))
        if e.ok:
            write_cornell_rectangles(label_path_for_image(out / f.name), e.corners[None])
    table = pa.Table.from_pylist(rows).replace_schema_metadata({"root": str(Path(generated).resolve())})
    write_table(out / "poses.parquet", table, kind="poses")
    return {"images": len(rows), "labels": statuses.get("ok", 0), "statuses": statuses,
            "skipped": problems.summary(), "table": str(out / "poses.parquet")}


def _input_for(inputs: Path, name: str) -> Path:
    """The plain image of a generated one: same name, or the name less a ``_<sample>`` suffix."""
    exact = inputs / name
    stem, _, k = Path(name).stem.rpartition("_")
    if exact.is_file() or not (stem and k.isdigit()):
        return exact
    return inputs / f"{stem}{Path(name).suffix}"


def cluster_candidates(params: np.ndarray, scores: np.ndarray, distance: float, angle_deg: float = 20.0):
    """Group candidate rectangles (N, 5) that agree in position and angle; best-supported first.

    Returns
    -------
    clusters : list of (mean params (5,), support (int), mean score)
    """
    remaining = list(np.argsort(-scores))
    clusters = []
    while remaining:
        i = remaining.pop(0)
        near = [j for j in remaining
                if np.hypot(*(params[j, :2] - params[i, :2])) < distance
                and angle_difference(params[j, 2], params[i, 2]) < np.radians(angle_deg)]
        members = [i] + near
        remaining = [j for j in remaining if j not in near]
        m = params[members]
        # angle mean modulo pi on the doubled circle
        a = np.arctan2(np.sin(2 * m[:, THETA]).mean(), np.cos(2 * m[:, THETA]).mean()) / 2
        mean = np.array([m[:, X].mean(), m[:, Y].mean(), a, m[:, H].mean(), m[:, W].mean()])
        clusters.append((mean, len(members), float(scores[members].mean())))
    clusters.sort(key=lambda c: (-c[1], -c[2]))
    return clusters


def extract_candidates(candidates, original, style, filled: bool = True):
    """Rectangles read from several generated crops of one input (samples, views).

    Parameters
    ----------
    candidates : sequence of ndarray, shape (S, S, 3), uint8
        Generated crops, all in the frame of ``original``.
    original : ndarray, shape (S, S, 3), uint8
        The crop that was fed in (its own plate-coloured pixels are ignored).
    style : RectangleStyle
    filled : bool
        Read a mark with no readable outline as a filled patch (see ``extract_pose``).

    Returns
    -------
    corners : ndarray, shape (M, 4, 2), float64
        The extracted rectangles (crop pixels), M <= len(candidates); outlines, or
        filled marks where no outline can be read (``extract_pose(filled=True)``).
    scores : ndarray, shape (M,)
    rejected : list of str
        The status of each candidate whose extraction failed.
    """
    corners, scores, rejected = [], [], []
    for cand in candidates:
        e = extract_pose(cand, original, style.plate_color, style.opening_color, style.thickness, filled=filled)
        if e.ok:
            corners.append(e.corners)
            scores.append(e.score)
        else:
            rejected.append(e.status)
    return np.array(corners).reshape(-1, 4, 2), np.array(scores, dtype=float), rejected


def vote(params: np.ndarray, scores: np.ndarray):
    """Clusters of candidate rectangles (N, 5), most-supported first (see :func:`cluster_candidates`).

    Candidates closer than half the median opening, and within 20 degrees, agree.
    """
    return cluster_candidates(params, scores, 0.5 * float(np.median(params[:, W])))


@dataclass(frozen=True)
class Label:
    """One label of an image, as the annotator hands it on.

    Attributes
    ----------
    params : ndarray, shape (5,)
        ``x, y, theta, h, w`` in image pixels; NaN for a rejected candidate.
    status : str
        ``ok``, or why the candidate's extraction failed (``extract_pose``'s statuses).
    score : float
        Mean extraction score of the candidates that voted for it.
    source : str
        ``pix2pix`` or ``geometric`` (the baseline's rectangle: the fallback, or ranked in).
    route : str
        ``translate`` (moved to the object's centroid) or ``keep``.
    route_reason : str
        Why the object was routed so (``routing.route``).
    support : int
        How many generated candidates agreed on it.
    voted : ndarray, shape (5,)
        The candidates' mean before routing and refinement (the generator's own rectangle).
    rank_score : float
        The ranker's probability that the label is right; NaN without a ranker.
    seat_shift : float
        How far the label was moved along its opening onto its object, px
        (:func:`~.routing.seat_on_object`; 0: drawn on it).
    """

    params: np.ndarray
    status: str
    score: float
    source: str
    route: str
    route_reason: str
    support: int
    voted: np.ndarray
    rank_score: float = float("nan")
    seat_shift: float = 0.0

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def _check_choices(route_mode: str, fallback, translate_to: str) -> None:
    """Raise ValueError naming the choices where an option of :func:`label_image` is not one of them."""
    if route_mode not in ROUTES:
        raise ValueError(f"route must be one of {', '.join(ROUTES)}, got {route_mode!r}")
    if fallback not in FALLBACKS:
        raise ValueError(f"fallback must be one of {FALLBACKS}, got {fallback!r}")
    if translate_to not in TRANSLATE_TARGETS:
        raise ValueError(f"translate_to must be one of {', '.join(TRANSLATE_TARGETS)}, got {translate_to!r}")


def label_image(image, candidates, style, crop, *, route_mode="auto", refine_mode="fixed", median_h=None,
                median_w=None, fallback=None, max_labels=5, mask=None, filled=True,
                ranker: GraspRanker | None = None, support_weight: float = SUPPORT_WEIGHT,
                max_opening: float | None = None, seat: bool = True, depth=None, depth_mask: bool = False,
                translate_to: str = "centroid", top_span: bool = False,
                max_concavity: float | None = None, top: np.ndarray | None = None) -> list[Label]:
    """Turn one image's generated crops into labels.

    Parameters
    ----------
    image : ndarray, shape (H, W, 3)
        The original image.
    candidates : list of ndarray, shape (S, S, 3)
        Generated crops (one per sample and view), each in the frame of ``crop``.
    style : RectangleStyle
    crop : SquareCrop or sequence of SquareCrop
        The crop the candidates were generated in, or one crop per candidate
        (crops of several sizes vote together: ``annotate(scales=...)``).
    route_mode : {'auto', 'translate', 'keep'}
    refine_mode : {'fixed', 'measured', 'none'}
    median_h, median_w : float, optional
        Training medians in pixels of the (first) crop (fixed refinement).
    fallback : {None, 'geometric', 'ranked'}
        ``geometric``: an image without a Pix2Pix label gets the geometric
        baseline's (``source = geometric``). ``ranked`` (needs ``ranker``):
        the baseline's rectangle also competes with the Pix2Pix labels for
        the ranker's order, and comes first where it is rated likelier right
        than the first Pix2Pix label.
    max_labels : int
    mask : ndarray, shape (H, W), bool, optional
        The object mask of ``image`` when it is known (validation crops carry
        theirs); by default it is found around each candidate.
    filled : bool
        Read a mark with no readable outline as a filled patch (see ``extract_pose``).
    ranker : GraspRanker, optional
        Order the :data:`RANK_POOL` best-supported labels by its probability
        and their votes (:func:`~pix2grasp.datasets.ranking.rank_order`); without one, by support alone.
    support_weight : float
        How much the votes count beside the ranker (:func:`~pix2grasp.datasets.ranking.rank_order`).
    max_opening : float, optional
        The widest the jaws open, in pixels of the (first) crop (the model's
        ``opening_p95``): ``auto`` leaves an object whose minor extent is wider
        where the generator put its label (:func:`~.routing.route`'s
        ``max_width``). None: no limit.
    seat : bool
        Move each Pix2Pix label whose centre is off its object along its
        opening onto it (:func:`~.routing.seat_on_object`), after ordering.
    depth : ndarray, shape (H, W), float, optional
        The image's depth, metres, for ``depth_mask`` and the top. None: colour alone.
    depth_mask : bool
        Complete the object masks found here by ``depth`` (a model trained on
        pairs made with ``depth_mask``).
    translate_to : {'centroid', 'top'}
        Where a translated label moves: its object's centroid (here the
        default; :func:`annotate`'s is the top), or, with ``depth``, the
        centroid of the object's top
        (:func:`~pix2grasp.datasets.objects.object_top`) where it has one.
    top_span : bool
        With the top, ``max_opening`` judges the minor extent of the object's
        top, where a translated label lands, instead of the whole mask's
        (:func:`~.routing.route`'s ``span``).
    max_concavity : float, optional
        Px of ``image``: ``auto`` counts an object below the solidity limit
        whose deepest dent is no deeper as solid (:func:`~.routing.route`'s
        ``max_concavity``). None or 0: solidity alone (here the default;
        :func:`annotate`'s is 6 px).
    top : ndarray, shape (H, W), bool, optional
        The object's top when it is known with ``mask`` (validation crops
        carry theirs, where depth showed one): with ``translate_to='top'``
        it stands in for the top that ``depth`` would give.

    Returns
    -------
    labels : list of Label
        Labels with status ``ok`` first (most likely right, or best-supported,
        first), then one per rejected candidate.

    References
    ----------
    The paper's pipeline after the generator: pose extraction (Algorithm 1),
    Pose Translation of regular objects to the centroid, refinement; then
    (not in the paper) the ranker's order and the seat on the object.
    """
    _check_choices(route_mode, fallback, translate_to)
    if fallback == "ranked" and ranker is None:
        raise ValueError("fallback 'ranked' needs a ranker: a model trained with rank 'learned', not rank 'votes'")
    several = isinstance(crop, (list, tuple))
    frames = list(crop) if several else [crop] * len(candidates)
    if len(frames) != len(candidates) or (several and not frames):
        raise ValueError(f"{len(frames)} crops for {len(candidates)} candidates: give one crop, or one per candidate")
    given_top = translate_to == "top" and top is not None and mask is not None
    to_top = translate_to == "top" and depth is not None and not given_top  # the top found from depth
    # One foreground per image, from which each candidate's object is picked.
    foreground = find_foreground(image, depth if depth_mask or to_top else None, complete=depth_mask) \
        if mask is None or to_top else None
    height = foreground.height if to_top else None
    scale = 1.0 / (frames[0] if several else crop).factor
    h_img = median_h * scale if median_h else None
    w_img = median_w * scale if median_w else None
    max_width = max_opening * scale if max_opening else None
    found, scores, statuses = [], [], []
    for frame in dict.fromkeys(frames):  # each crop's candidates read against that crop's own pixels
        group = [c for c, f in zip(candidates, frames) if f == frame]
        corners, score, status = extract_candidates(group, frame.apply(image), style, filled=filled)
        found.append(frame.to_source(corners))
        scores.append(score)
        statuses += status
    nothing = np.full(5, np.nan)
    rejected = [Label(nothing, st, 0.0, "pix2pix", "", "", 1, nothing) for st in statuses]
    labels, masks = [], []
    corners = np.concatenate(found) if found else np.zeros((0, 4, 2))
    scores = np.concatenate(scores) if scores else np.zeros(0)
    if len(corners):
        params = corners_to_params(corners)
        pool = max(max_labels, RANK_POOL) if ranker is not None else max_labels
        for mean, support, score in vote(params, scores)[:pool]:
            obj = mask if mask is not None else pick_object(foreground, point=mean[:2])
            shape = object_shape(obj)
            top_mask = top if given_top else object_top(obj, height) if height is not None else None
            top_shape = object_shape(top_mask) if top_mask is not None else None
            kind, why = route(shape, max_width=max_width,
                              span=top_shape.minor_length if top_span and top_shape else None,
                              max_concavity=max_concavity)
            do_translate = route_mode == "translate" or (route_mode == "auto" and kind == "regular")
            target = (top_shape or shape).centroid if shape is not None else None
            p = translate_to_centroid(mean, target) if do_translate and target is not None else mean[None]
            p = refine(p, refine_mode, h_img, w_img if refine_mode == "fixed" else None, obj)[0]
            chance = float(ranker.score(p[None], obj, shape)[0]) if ranker is not None and shape is not None else np.nan
            labels.append(Label(p, "ok", score, "pix2pix", "translate" if do_translate else "keep", why, support, mean,
                                chance))
            masks.append(obj)
    if fallback == "ranked" or (fallback == "geometric" and not labels):
        obj = mask if mask is not None else pick_object(foreground)
        shape = object_shape(obj)
        if shape is not None:
            p = geometric_grasp(shape, h=h_img or 20.0)  # the baseline: opening = the minor extent + clearance
            chance = float(ranker.score(p[None], obj, shape)[0]) if fallback == "ranked" else np.nan
            labels.append(Label(p, "ok", 0.0, "geometric", "translate", "fallback", 0, p, chance))
            masks.append(obj)
    if ranker is not None:
        order = rank_order([lab.rank_score for lab in labels], [lab.support for lab in labels],
                           [lab.source == "pix2pix" for lab in labels], support_weight)
        labels, masks = [labels[i] for i in order[:max_labels]], [masks[i] for i in order[:max_labels]]
    if seat:  # after the order: the ranker and the votes judged the rectangles as drawn
        for k, (lab, obj) in enumerate(zip(labels, masks)):
            if lab.source == "pix2pix":
                p, shift = seat_on_object(lab.params, obj)
                labels[k] = replace(lab, params=p[0], seat_shift=float(shift[0]))
    return labels + rejected


@blas_on_one_thread
def annotate(checkpoint, images, out, *, samples: int = 1, views: int = 8, scales=SCALES, route_mode: str = "auto",
             refine_mode: str | None = None, rank: str | None = None, support_weight: float = SUPPORT_WEIGHT,
             span_limit: bool = True, seat: bool = True, translate_to: str | None = None, top_span: bool | None = None,
             max_concavity: float | None = MAX_CONCAVITY,
             overlays: bool = False, shard: tuple[int, int] = (0, 1), fallback: str | None = "auto",
             device: str = "auto", batch_size: int = 8, seed: int = 0, depth_dir=None, problems: Problems | None = None,
             progress: bool = True) -> dict:
    """Label a folder of new object images with a trained model.

    Parameters
    ----------
    checkpoint : str, Path, sequence of them, or None
        A trained model; None: the one bundled with the package. Several
        (e.g. the ``best.pt`` of runs with other seeds, trained on the same
        pairs, or the folder of a run trained with ``members`` > 1) vote together: every model runs on every view and all outputs
        are clustered as one; the first model's ranker and sizes apply
        (:func:`~pix2grasp.generators.pix2pix.inference.load_models`).
    images : str or Path
        Folder of images of any size.
    out : str or Path
    samples : int
        1: one deterministic generation; K > 1: K stochastic generations
        (dropout on), clustered and ranked.
    views : int
        1-8: the generator also runs on that many symmetries of each crop
        (:data:`~pix2grasp.generators.pix2pix.views.VIEW_ORDER`), mapped back; all
        ``models * samples * views * len(scales)`` outputs vote.
    scales : sequence of float
        Sides of the crops the generator runs on, as shares of the training
        crop's (:meth:`~pix2grasp.generators.pix2pix.inference.Pix2PixModel.crop`);
        every crop's outputs vote together. The default,
        :data:`~pix2grasp.generators.pix2pix.config.SCALES`, brackets
        the scale training's jitter shows objects at (1 / 1.12 of the crop):
        Pix2Pix alone on the real-photo benchmark, one generator of 1,000 steps
        over twelve seeds, 77.7 % against 72.4 % with ``(1.0,)`` and 75.8 %
        with ``(0.895,)``; windows larger than the training crop lose.
    route_mode : {'auto', 'translate', 'keep'}
    refine_mode : {'fixed', 'measured', 'none'}, optional
        Default: the model's own (``TrainConfig.refine``, what its validation
        scored; ``train``'s default and the bundled model: ``none``, the sizes
        as drawn, best on real photos).
    rank : {'learned', 'votes'}, optional
        Default: the model's own (``TrainConfig.rank``): ``learned`` orders each
        image's labels by the ranker the model carries (a model without one
        falls back to ``votes``, the best-supported first).
    overlays : bool
        Write ``OUT/overlays/<name>_overlay.png`` and ``OUT/index.html``.
    shard : (i, n)
        Take images ``i, i + n, i + 2n, ...`` (for n machines); shard ``i``
        writes ``OUT/annotations/part-<i>-of-<n>.parquet``.
    support_weight : float
        With the ranker, each label's votes count as ``support_weight`` times
        their log beside the ranker's log-odds
        (:func:`~pix2grasp.datasets.ranking.rank_order`; 0: the ranker alone).
    span_limit : bool
        ``route_mode='auto'`` leaves an object wider than the model's widest
        training openings (``TrainConfig.opening_p95``) where the generator put
        its label. False, or a model trained before 2026-12-18 (the bundled
        one): every regular object moves to its centroid.
    seat : bool
        Move a label drawn with its centre off its object along its opening
        onto it (:func:`~.routing.seat_on_object`); the label's ``seat_shift``
        column says how far, px.
    translate_to : {'top', 'centroid'}, optional
        Where a translated label moves: for an image with depth beside it (or
        in ``depth_dir``), the centroid of the object's top
        (:func:`~pix2grasp.datasets.objects.object_top`; without depth the
        centroid), or the object's centroid (the paper's eq. 10). Default:
        the model's own (``TrainConfig.translate_to``, the target that kept
        more of its training labels right; the bundled model's: the top).
        The top suits a camera looking down whose labels close on the
        object's top (Cornell's); for one at 45 deg whose labels sit at
        mid-height (the ``anukul`` scenes) the centroid is right: on the
        demo's held-out regular objects 95.0 % against 35.0 % with the top.
    top_span : bool, optional
        With ``translate_to='top'``, the span limit judges the width of the
        object's top rather than of its whole mask (:func:`label_image`); on an
        image without depth there is no top, and the whole mask is judged.
        Default: the model's own (``TrainConfig.top_span``): on for ``train``'s
        defaults and the bundled model (over twelve seeds of its recipe on the
        real-photo benchmark, Pix2Pix alone 624 of 720 against 625 with no span
        limit on photos with depth, 581 against 542 without depth), off for
        models trained before 2026-12-25 and ``--paper``'s.
    max_concavity : float, optional
        Px of each image: with ``route_mode='auto'``, an object whose mask
        falls below the solidity limit but whose outline dents no deeper
        counts as solid (:func:`~.routing.route`; default
        :data:`~.routing.MAX_CONCAVITY`, 6 px). None or 0: solidity alone
        (the paper's rule, with ``translate_to='centroid'``).

        The top and the dent limit, with a model trained on pairs whose masks
        depth completed (``make_pairs(depth_mask=True)``, the default), are
        the recipe that won on the real-photo benchmark's fresh seeds: 102
        against 94 of 120 held-out images for Pix2Pix alone, 313 against 299
        of 360 over six seed sets (``benchmarks/real_photos.py``).
    fallback : {'auto', None, 'geometric', 'ranked'}
        See :func:`label_image`; ``ranked`` needs the model's ranker. ``auto``
        (the default): ``ranked`` where the labels are ordered by the model's
        ranker, else None (Pix2Pix's labels only). On the real-photo benchmark
        the baseline ranked in is better than the ranker alone on 69 of 96
        saved checkpoints and worse on 1 (``benchmarks/real_photos.py``).
    device : str
    depth_dir : str or Path, optional
        A folder of depth images, for images without depth beside them
        (see :func:`pix2grasp.datasets.depth.find_depth`).

    Returns
    -------
    summary : dict
        ``images``, ``labelled``, ``rejected`` (images with no label), ``labels``,
        ``statuses``, ``routes``, ``with_depth``: counted over every image in
        ``OUT`` that any shard has finished; ``shard_images`` (this shard's),
        ``skipped``, ``resumed``, ``table`` (this shard's part), ``seconds``.

    Raises
    ------
    InputError
        ``OUT`` holds labels made from other images, by other models or with
        other options (``OUT/.done/options.json`` names each difference).
    """
    import time

    from ..datasets.progress import progress as progress_bar
    from ..datasets.images import list_images
    from ..datasets.files import claim_folder
    from ..generators.pix2pix.bundle import weights_digest
    from ..generators.pix2pix.inference import load_models
    from ..generators.pix2pix.views import first_views

    view_list = first_views(views)
    if samples < 1:
        raise ValueError(f"samples must be at least 1, got {samples}")
    scales = tuple(float(v) for v in scales)
    if not scales or min(scales) <= 0:
        raise ValueError(f"scales must be one or more positive shares of the training crop, got {scales}")
    problems = problems if problems is not None else Problems()
    out = Path(out)
    every = list_images(images)
    # Names in the output tree are fixed by the whole list, so every shard and every rerun agrees on them.
    names = dict(zip(every, cornell_ids([image_id_for_image(f.name) for f in every])))
    files = take_shard(every, shard)
    models = load_models(checkpoint, device)
    model = models[0]
    cfg = model.config
    refine_mode = refine_mode or cfg.refine
    translate_to = translate_to or cfg.translate_to
    to_top = translate_to == "top"  # label_image checks the name
    top_span = cfg.top_span if top_span is None else top_span
    rank = rank or cfg.rank
    ranker = model.ranker if rank == "learned" else None
    if fallback == "auto":
        fallback = "ranked" if ranker is not None else None
    if fallback == "ranked" and ranker is None:
        raise ValueError("fallback 'ranked' needs the model's ranker: rank 'learned' and a model trained with it")
    _check_choices(route_mode, fallback, translate_to)  # before the record below: a typo must not claim OUT
    done_dir = out / ".done"
    # Finished images are not labelled again: labels of another model or other options must not be mixed in. Every
    # shard records the same options.
    claim_folder(done_dir / "options.json",
                 {"images": str(Path(images).resolve()), "models": [weights_digest(m.G.state_dict()) for m in models],
                  "samples": samples, "views": views, "scales": scales, "route_mode": route_mode,
                  "refine_mode": refine_mode, "rank": rank, "support_weight": support_weight,
                  "span_limit": span_limit, "seat": seat, "translate_to": translate_to, "top_span": top_span,
                  "max_concavity": max_concavity, "fallback": fallback, "seed": seed,
                  "depth_dir": str(Path(depth_dir).resolve()) if depth_dir else None}, "labels")
    todo = [f for f in files if not (done_dir / f"{names[f]}.json").is_file()]
    t0 = time.perf_counter()
    bar = progress_bar(len(todo), "annotate", "img", enabled=progress)
    for start in range(0, len(todo), batch_size):
        batch, imgs, depths, crops, _, nets = model.read_batch(todo[start : start + batch_size], problems,
                                                               depth_dir, scales, with_depth=to_top)
        # The models share their inputs (load_models checks), so the first one's crops feed them all.
        gens = [(c, m.generate(n, stochastic=samples > 1, seed=seed + k, view=v))
                for c, n in zip(crops, nets) for m in models for k in range(samples) for v in view_list] if batch else []
        # The medians are in pixels of a training crop; the first scale's crop is the frame label_image takes.
        to_first = cfg.crop_size / crops[0][0].size if batch else 1.0
        for j, (f, img) in enumerate(zip(batch, imgs)):
            labels = label_image(img, [g[j] for _, g in gens], model.style, [c[j] for c, _ in gens],
                                 route_mode=route_mode, refine_mode=refine_mode,
                                 median_h=cfg.median_h and cfg.median_h * to_first,
                                 median_w=cfg.median_w and cfg.median_w * to_first, fallback=fallback, ranker=ranker,
                                 support_weight=support_weight,
                                 max_opening=cfg.opening_p95 * to_first if span_limit and cfg.opening_p95 else None,
                                 seat=seat, depth=depths[j], depth_mask=cfg.depth_mask, translate_to=translate_to,
                                 top_span=top_span, max_concavity=max_concavity)
            _write_image_result(out, Path(images), f, names[f], img, labels, overlays, model.style, depth_dir)
        bar.update(len(todo[start : start + batch_size]))
    bar.close()
    seconds = time.perf_counter() - t0
    return _summarise(out, [names[f] for f in every], [names[f] for f in files], problems,
                      resumed=len(files) - len(todo), seconds=seconds, overlays=overlays, root=Path(images),
                      table=part_path(out / "annotations.parquet", shard))


def write_baseline(images, out, *, plate: float, depth_mask: bool = False) -> int:
    """Label images with the geometric baseline alone: the yardstick every model must beat.

    Parameters
    ----------
    images : list of str or Path
        Image files; the labels are named after them (``<stem>cpos.txt``).
    out : str or Path
        Folder for the label files.
    plate : float
        The rectangles' plate size ``h``, image px (a model's training median).
    depth_mask : bool
        Complete each object mask by the image's depth where
        :func:`~pix2grasp.datasets.depth.find_depth` finds it (as a model
        trained with ``depth_mask`` does).

    Returns
    -------
    labelled : int
        Images with an object (the others get no label and count as wrong).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> img = np.full((100, 100, 3), 230, np.uint8); img[40:60, 30:70] = (200, 30, 30)
    >>> d = Path(tempfile.mkdtemp()); write_rgb(d / "box.png", img)
    >>> write_baseline([d / "box.png"], d / "labels", plate=10.0)
    1
    """
    from ..datasets.cornell import write_cornell_sample

    labelled = 0
    for f in map(Path, images):
        found = find_depth(f) if depth_mask else None
        shape = object_shape(object_mask(read_rgb(f), depth=read_depth(found) if found else None))
        if shape is not None:
            write_cornell_sample(out, f.name, params_to_corners(geometric_grasp(shape, h=plate)[None]))
            labelled += 1
    return labelled


def _write_image_result(out: Path, root: Path, f: Path, cornell_id: str, image, labels, overlays: bool, style,
                        depth_dir) -> None:
    rel = f.relative_to(root).as_posix()
    source = GraspSample(image_id=image_id_for_image(f.name), image=rel, root=root)
    ok = [lab for lab in labels if lab.ok]
    entry = GraspSample(image_id=cornell_id, image=cornell_image_path(cornell_id), root=out)
    if ok:
        corners = params_to_corners(np.array([x.params for x in ok]))
        entry = write_cornell_entry(out, cornell_id, replace(source, positives=corners), depth_dir)
    extra = {"source_image": rel, "source_image_id": source.image_id, "depth": entry.depth}
    rows = [_rows(entry.image, cornell_id, lab.params, lab.status, lab.score, lab.source, lab.route, k,
                  {"route_reason": lab.route_reason, "support": lab.support, "rank_score": lab.rank_score,
                   "seat_shift": lab.seat_shift, **extra})
            for k, lab in enumerate(labels)]
    if overlays:
        from ..datasets.drawing import RectangleStyle, draw_rectangles

        pic = image
        if ok:
            pic = draw_rectangles(image, corners,
                                  RectangleStyle(style.opening_color, style.plate_color, 2), antialias=True)
        write_rgb(out / "overlays" / f"{f.stem}_overlay.png", pic)
    # Written last: the record marks the image as finished, so an interrupted run resumes here.
    write_text_atomic(out / ".done" / f"{cornell_id}.json", json.dumps(rows, default=float))


def _done_rows(out: Path, cornell_ids_) -> list[dict]:
    rows = []
    for cid in cornell_ids_:
        rec = out / ".done" / f"{cid}.json"
        if rec.is_file():
            rows += json.loads(rec.read_text())
    return rows


def _summarise(out: Path, every_id, shard_ids, problems, resumed: int, seconds: float, overlays: bool, root: Path,
               table: Path) -> dict:
    """Counts over every finished image in ``out`` (all shards); the table part of this shard's images."""
    rows = _done_rows(out, every_id)
    shard_set = set(shard_ids)
    mine = [r for r in rows if r["image_id"] in shard_set]
    if mine:
        # The tree in OUT is the table's root, so that `check` and `evaluate` find images and depth there.
        t = pa.Table.from_pylist(mine).replace_schema_metadata({"root": str(out.resolve()),
                                                                "source_root": str(root.resolve())})
        write_table(table, t, kind="annotations")
    statuses, routes = {}, {}
    for r in rows:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
        if r["status"] == "ok":
            routes[r["route"]] = routes.get(r["route"], 0) + 1
    labelled = len({r["image_id"] for r in rows if r["status"] == "ok"})
    images = len({r["image_id"] for r in rows})
    with_depth = len({r["image_id"] for r in rows if r["status"] == "ok" and r.get("depth")})
    if overlays and rows:
        _contact_html(out, rows)
    return {"images": images, "labelled": labelled, "rejected": images - labelled, "with_depth": with_depth,
            "labels": statuses.get("ok", 0), "statuses": statuses, "routes": routes, "skipped": problems.summary(),
            "shard_images": len({r["image_id"] for r in mine}), "resumed": resumed, "table": str(table),
            "seconds": seconds, "schema_version": SCHEMA_VERSION}


def _contact_html(out: Path, rows) -> None:
    by_image: dict = {}
    for r in rows:
        by_image.setdefault(r["image_id"], []).append(r)
    cells = []
    for image_id, rs in sorted(by_image.items()):
        stem = Path(rs[0]["source_image"]).stem
        ok = [r for r in rs if r["status"] == "ok"]
        note = ", ".join(f"{r['source']}/{r['route']}" for r in ok) if ok else \
            "no label: " + ", ".join(sorted({r["status"] for r in rs}))
        cells.append(f'<figure><img src="overlays/{stem}_overlay.png" width="240"><figcaption>{image_id}: {note}'
                     f"</figcaption></figure>")
    html = ("<!doctype html><meta charset='utf-8'><title>pix2grasp annotations</title>"
            "<style>body{font-family:sans-serif}figure{display:inline-block;margin:4px;font-size:12px;width:240px}"
            "</style><h1>pix2grasp annotations</h1>" + "".join(cells))
    write_text_atomic(out / "index.html", html)
