"""Paired images for Pix2Pix from any Cornell-format dataset, in the pix2pix "aligned" layout.

A = the image cropped to a square and resized; B = A with one positive
rectangle drawn (the colours of :mod:`pix2grasp.datasets.drawing`) after cropping, so lines stay crisp.
``OUT/train``, ``OUT/val`` (and ``OUT/test``) hold ``A|B`` side by side,
readable by the reference pytorch-CycleGAN-and-pix2pix code unchanged;
``OUT/pairs.parquet`` maps each pair to its source image, rectangle and crop
box, ``OUT/masks/`` holds the object mask of every A and ``OUT/depth/`` the
depth channel of every A whose image has depth
(:func:`~pix2grasp.datasets.depth.depth_channel`); both are optional extra
input channels. ``OUT/tops/`` holds the object's top
(:func:`~pix2grasp.datasets.objects.object_top`) in every A whose image
has depth that shows one, so that validation moves a translated label
where ``annotate`` would. With ``depth_mask`` the object masks are completed by the
image's depth where it has one (:func:`~pix2grasp.datasets.objects.object_mask`),
and the pairs' metadata says so, so that a model trained on them finds its
masks alike at annotation.

Crop policies:

* ``object`` - a square around the object found in the image (the same
  object mask the annotator uses, so training and annotation crop alike);
* ``center`` - a square at the image centre;
* ``labels`` - around the ground-truth rectangles. It leaks the answer, so it
  is for training only: annotation cannot use it.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ...datasets.convert import read_samples
from ...datasets.crop import SquareCrop
from ...datasets.depth import depth_channel, find_depth
from ...datasets.drawing import RectangleStyle, draw_rectangles, fill_rectangles
from ...datasets.geometry import affine, corners_to_params
from ...datasets.images import read_depth, read_rgb, write_rgb
from ...datasets.objects import (centroid, find_foreground, grasp_prior, object_mask, object_top, pick_object,
                                translation_counts, translation_scores)
from ...datasets.problems import InputError, Problems
from ...datasets.splits import image_wise_split, object_share, object_wise_split
from ...datasets.tables import write_table
from .photometric import draw_colour_factors, jitter_colours
from .views import view_image, view_matrix

__all__ = ["CROP_POLICIES", "PairData", "crop_for", "make_pairs", "nearest_to_centre", "redraw_validation", "stack_inputs"]

CROP_POLICIES = ("object", "center", "labels")


def crop_for(image: np.ndarray, policy: str, crop_size: int, out_size: int, rectangles=None,
             mask: np.ndarray | None = None) -> SquareCrop:
    """The square crop of one image under a policy.

    Parameters
    ----------
    image : ndarray, shape (H, W, 3)
    policy : {'object', 'center', 'labels'}
    crop_size : int
        Side of the window in source pixels (the paper: 300).
    out_size : int
        Side after resizing (the paper: 256).
    rectangles : ndarray, shape (N, 4, 2), optional
        Ground truth, for ``labels``.
    mask : ndarray, shape (H, W), bool, optional
        ``object_mask(image)`` when the caller has it already, for ``object``.

    Returns
    -------
    SquareCrop
        ``object`` falls back to the image centre when no object stands out.
    """
    h, w = image.shape[:2]
    centre = (w / 2, h / 2)
    if policy == "object":
        c = centroid(object_mask(image) if mask is None else mask)
        if np.isfinite(c).all():
            centre = tuple(c)
    elif policy == "labels":
        if rectangles is None or len(rectangles) == 0:
            raise ValueError("the 'labels' crop needs ground-truth rectangles")
        centre = tuple(np.asarray(rectangles).reshape(-1, 2).mean(axis=0))
    elif policy != "center":
        raise ValueError(f"unknown crop policy {policy!r}; choose from {', '.join(CROP_POLICIES)}")
    return SquareCrop.centred(centre, crop_size, out_size)


def stack_inputs(rgb: np.ndarray, mask: np.ndarray | None = None, depth: np.ndarray | None = None,
                 prior: np.ndarray | None = None) -> np.ndarray:
    """The generator's input: RGB, then the object mask, the depth and the grasp prior, each where given.

    The one place the channel order is fixed, for training and inference alike.

    Parameters
    ----------
    rgb : ndarray, shape (..., S, S, 3), uint8
    mask, depth, prior : ndarray, shape (..., S, S), uint8, optional
        The prior is :func:`~pix2grasp.datasets.objects.grasp_prior` of the mask.

    Returns
    -------
    ndarray, shape (..., S, S, C), uint8
        ``C`` = 3 plus one per channel given.

    Examples
    --------
    >>> a = np.zeros((4, 4, 3), np.uint8)
    >>> stack_inputs(a).shape, stack_inputs(a, depth=np.zeros((4, 4), np.uint8)).shape
    ((4, 4, 3), (4, 4, 4))
    """
    extra = [c for c in (mask, depth, prior) if c is not None]
    return np.concatenate([rgb, np.stack(extra, axis=-1)], axis=-1) if extra else rgb


def nearest_to_centre(corners: np.ndarray) -> int:
    """Index of the rectangle nearest the mean of all rectangle centres (the ``one`` target)."""
    centres = np.asarray(corners).mean(axis=1)
    return int(np.argmin(np.linalg.norm(centres - centres.mean(axis=0), axis=1)))


def make_pairs(dataset, out, *, size: int = 256, crop: str = "object", crop_size: int = 300,
               style: RectangleStyle = RectangleStyle(), targets: str = "all", split: str = "image",
               val_fraction: float = 0.1, test_fraction: float = 0.0, seed: int = 0, problems: Problems | None = None,
               progress: bool = True, depth_mask: bool = True, workers: int = 1) -> dict:
    """Write Pix2Pix pairs for every positive rectangle of a dataset.

    Parameters
    ----------
    dataset : str or Path
        Cornell or Jacquard folder, or a Parquet table.
    out : str or Path
    size : int
        Side of A and B, px.
    crop : {'object', 'center', 'labels'}
    crop_size : int
        Crop window side in source pixels.
    style : RectangleStyle
        Colours and thickness of the drawn rectangle.
    targets : {'all', 'one'}
        One pair per positive (the paper's way) or one per image.
    split : {'image', 'object'}
        Image-wise or object-wise train/val/test split.
    val_fraction, test_fraction : float
    seed : int
        Seed of the split.
    depth_mask : bool
        Complete each image's object mask (crop placement, the mask channel,
        the ranker's masks) by its depth where it has one (the default since
        2026-12-22: a white object on a white table is found by its height);
        an image without depth keeps its colour mask.
    workers : int
        Processes that cut the images (:func:`~pix2grasp.datasets.workers.map_in_processes`);
        the pairs and the manifest are the same for any number.

    Returns
    -------
    summary : dict
        ``pairs`` per split, ``images``, ``skipped``, ``median_h``, ``median_w`` (px
        in the crop), ``manifest``; ``translate_to``, where a model trained on
        these pairs moves a translated label by default (``top`` where more
        of the training labels stay right moved to the object's top than to
        its centroid), and ``translation_right``, those shares
        (:func:`~pix2grasp.datasets.objects.translation_counts`).

    Raises
    ------
    InputError
        The dataset has no positive rectangles.
    """
    from ...datasets.workers import map_in_processes

    for name, value, allowed in (("targets", targets, ("all", "one")), ("split", split, ("image", "object")),
                                 ("crop", crop, CROP_POLICIES)):
        if value not in allowed:
            raise ValueError(f"{name} must be one of {', '.join(allowed)}, got {value!r}")
    problems = problems if problems is not None else Problems()
    samples, _ = read_samples(dataset, problems)
    samples = [s for s in samples if len(s.positives)]
    if not samples:
        raise InputError(dataset, "no positive rectangles to make pairs from")
    out = Path(out)
    if split == "object":
        assign = object_wise_split([s.object_id or s.image_id for s in samples], val_fraction, test_fraction, seed)
    else:
        assign = image_wise_split(len(samples), val_fraction, test_fraction, seed)
    options = dict(crop=crop, crop_size=crop_size, size=size, style=style, targets=targets, depth_mask=depth_mask)
    tasks = [(out, part, s, options) for s, part in zip(samples, assign)]
    rows, counts = [], []  # counts: the training images', for where translated labels stay right
    for written, right_here, err in map_in_processes(_pairs_of_image, tasks, workers, "pairs", "img",
                                                     progress=progress):
        if err is not None:
            problems.add_error(err, kind="unreadable images")
            continue
        rows += written
        if right_here is not None:
            counts.append(right_here)
    if not rows:
        raise InputError(dataset, "no readable images to make pairs from")
    right = translation_scores(counts)
    meta = {"root": str(Path(samples[0].root).resolve()), "crop": crop, "crop_size": crop_size, "size": size,
            "style": style.to_dict(), "targets": targets, "split": split, "seed": seed, "depth_mask": depth_mask,
            # Where the training labels stay right when moved: the top where they close on it, else the centroid.
            "translate_to": "top" if right["top"] > right["centroid"] else "centroid", "translation_right": right}
    table = pa.Table.from_pylist(rows).replace_schema_metadata({"pix2grasp_pairs": json.dumps(meta)})
    write_table(out / "pairs.parquet", table, kind="pairs")
    return {"pairs": {p: int(sum(r["split"] == p for r in rows)) for p in ("train", "val", "test")},
            "images": len({r["image_id"] for r in rows}), "median_h": float(np.median([r["h"] for r in rows])),
            "median_w": float(np.median([r["w"] for r in rows])), "manifest": str(out / "pairs.parquet"),
            "translate_to": meta["translate_to"], "translation_right": right, "skipped": problems.summary()}


def _pairs_of_image(task) -> tuple[list[dict], np.ndarray | None, InputError | None]:
    """:func:`_write_pairs` of one ``(out, part, sample, options)`` task, in whichever process runs it.

    Returns the image's manifest rows; for a training image, its
    :func:`~pix2grasp.datasets.objects.translation_counts`; and the
    :class:`InputError` that made it unreadable (no rows then).
    """
    out, part, s, options = task
    try:
        image = s.read_image()
    except InputError as err:
        return [], None, err
    rows, whole, top = _write_pairs(out, part, s, image, **options)
    return rows, translation_counts(s.positives, whole, top) if part == "train" else None, None


def _write_pairs(out: Path, part: str, s, image: np.ndarray, crop: str, crop_size: int, size: int,
                 style: RectangleStyle, targets: str, depth_mask: bool) -> tuple[list[dict], np.ndarray, np.ndarray | None]:
    """The aligned A|B pairs and object masks of one image into ``out/part``; their manifest rows, the image's
    object mask and its top (None without depth)."""
    depth_file = find_depth(s.image_path, recorded=s.root / s.depth if s.depth else None)
    metres = read_depth(depth_file) if depth_file else None
    # One foreground for the mask and the height its top is judged by (depth completes the mask only with depth_mask).
    found = find_foreground(image, metres, complete=depth_mask)
    whole = pick_object(found)
    top = object_top(whole, found.height) if found.height is not None else None
    box = crop_for(image, crop, crop_size, size, s.positives, mask=whole)
    a = box.apply(image)
    mask = box.apply(whole.astype(np.uint8) * 255)
    depth = depth_channel(metres, box) if metres is not None else None
    top_crop = box.apply(top.astype(np.uint8) * 255) if top is not None else None
    chosen = range(len(s.positives)) if targets == "all" else [nearest_to_centre(s.positives)]
    rows = []
    for k in chosen:
        rect = box.to_crop(s.positives[k : k + 1])
        b = draw_rectangles(a, rect, style)
        name = f"{s.image_id}_{k}"
        write_rgb(out / part / f"{name}.png", np.concatenate([a, b], axis=1))
        write_rgb(out / "masks" / part / f"{name}.png", np.repeat(mask[..., None], 3, axis=2))
        if depth is not None:
            write_rgb(out / "depth" / part / f"{name}.png", np.repeat(depth[..., None], 3, axis=2))
        if top_crop is not None:
            write_rgb(out / "tops" / part / f"{name}.png", np.repeat(top_crop[..., None], 3, axis=2))
        p = corners_to_params(rect)[0]
        rows.append({
            "pair": f"{part}/{name}.png", "split": part, "image_id": s.image_id, "image": s.image,
            "object_id": s.object_id, "rect_index": k, "crop_x0": box.x0, "crop_y0": box.y0,
            "crop_size": box.size, "size": size, "x": p[0], "y": p[1], "theta": p[2], "h": p[3], "w": p[4],
            "corners": rect.reshape(-1).tolist(),
            # every positive of the source image, source pixels: the ground truth for validation
            "gt_corners": np.asarray(s.positives).reshape(-1).tolist(),
            "category": s.extra.get("category"),
        })
    return rows, whole, top


def _identity(row: dict, by_object: bool) -> str:
    """What a pairs row is drawn by: its object (its image where it has none), or its image."""
    return (row["object_id"] or row["image_id"]) if by_object else row["image_id"]


def redraw_validation(rows: list[dict], seed: int, by_object: bool = True) -> list[dict]:
    """The pairs with their validation objects drawn anew: as many, from the same train and val pairs.

    Parameters
    ----------
    rows : list of dict
        ``pairs.parquet`` rows (``split``, ``object_id``, ``image_id``).
    seed : int
    by_object : bool
        Keep each object on one side (the pairs' ``--split object``); else each image.

    Returns
    -------
    rows : list of dict
        Copies; ``test`` pairs keep their split.

    Examples
    --------
    >>> rows = [dict(split=s, object_id=o, image_id=o + "1") for s, o in
    ...         [("train", "a"), ("train", "b"), ("val", "c"), ("train", "d"), ("test", "e")]]
    >>> new = redraw_validation(rows, seed=3)
    >>> [r["split"] for r in new].count("val"), new[-1]["split"]
    (1, 'test')
    """
    pool = [i for i, r in enumerate(rows) if r["split"] in ("train", "val")]
    keys = [_identity(rows[i], by_object) for i in pool]
    objects = sorted(set(keys))
    n_val = len({k for i, k in zip(pool, keys) if rows[i]["split"] == "val"})
    assign = object_wise_split(keys, n_val / len(objects), 0.0, seed) if objects else []
    out = [dict(r) for r in rows]
    for i, part in zip(pool, assign):
        out[i]["split"] = str(part)
    return out


def _tilt(a: np.ndarray, mask: np.ndarray, depth: np.ndarray, rects: np.ndarray, degrees: float):
    """A square crop (S, S, 3), its mask and depth (S, S) and rectangles (K, 4, 2) turned together about the crop's
    centre by ``degrees`` (counter-clockwise as seen)."""
    s = a.shape[0]
    # cv2 puts pixel centres at integers, the rectangles at half-integers: the same turn about each one's centre.
    warp = cv2.getRotationMatrix2D(((s - 1) / 2, (s - 1) / 2), degrees, 1.0)
    turn = np.column_stack([warp[:, :2], s / 2 - warp[:, :2] @ [s / 2, s / 2]])
    kw = dict(dsize=(s, s), borderMode=cv2.BORDER_REFLECT_101)
    return (cv2.warpAffine(a, warp, flags=cv2.INTER_LINEAR, **kw),
            cv2.warpAffine(mask, warp, dsize=(s, s), flags=cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT),
            cv2.warpAffine(depth, warp, flags=cv2.INTER_LINEAR, **kw), affine(rects, turn))


class PairData:
    """Pairs held in memory as A images, masks and rectangle corners (crop pixels).

    Parameters
    ----------
    root : str or Path
        A folder written by :func:`~.pairs.make_pairs`.
    split : str
        ``train``, ``val`` or ``test``.
    val_seed : int
        Draw the validation objects anew with this seed (:func:`redraw_validation`); -1: the pairs' own.
    share : float
        Keep this share of the split's objects (whole objects; images where the pairs were split by
        image), a draw seeded by ``share_seed`` (:func:`~pix2grasp.datasets.splits.object_share`).
    share_seed : int
    """

    def __init__(self, root, split: str = "train", val_seed: int = -1, share: float = 1.0, share_seed: int = 0):
        self.root = Path(root)
        manifest = self.root / "pairs.parquet"
        if not manifest.is_file():
            raise InputError(self.root, "no pairs.parquet here: make pairs with `pix2grasp pairs` first")
        table = pq.read_table(manifest)
        meta = json.loads((table.schema.metadata or {}).get(b"pix2grasp_pairs", b"{}"))
        self.meta = meta
        rows = table.to_pylist()
        by_object = meta.get("split", "object") == "object"
        if val_seed >= 0:
            rows = redraw_validation(rows, val_seed, by_object=by_object)
        rows = [r for r in rows if r["split"] == split]
        if share < 1.0:
            kept = object_share([_identity(r, by_object) for r in rows], share, share_seed)
            rows = [r for r, k in zip(rows, kept) if k]
        self.rows = rows
        n = len(rows)
        size = int(meta.get("size", 256))
        self.size = size
        self.A = np.zeros((n, size, size, 3), np.uint8)
        self.mask = np.zeros((n, size, size), np.uint8)
        # 128 is the depth channel's "no depth" (flat at the crop's mean).
        self.depth = np.full((n, size, size), 128, np.uint8)
        # The object's top where depth showed one (pairs made before 2026-12-24 have none: validation then moves
        # translated labels to the centroid, as it did).
        self.top = np.zeros((n, size, size), np.uint8)
        self.has_top = np.zeros(n, bool)
        for i, r in enumerate(rows):
            ab = read_rgb(self.root / r["pair"])
            self.A[i] = ab[:, :size]
            self.mask[i] = read_rgb(self.root / "masks" / r["pair"])[..., 0]
            if (self.root / "depth" / r["pair"]).is_file():
                self.depth[i] = read_rgb(self.root / "depth" / r["pair"])[..., 0]
            if (self.root / "tops" / r["pair"]).is_file():
                self.top[i] = read_rgb(self.root / "tops" / r["pair"])[..., 0]
                self.has_top[i] = True
        self.corners = np.array([r["corners"] for r in rows], dtype=np.float64).reshape(n, 4, 2)
        # Every positive of each pair's image, in crop pixels: the targets of the best-of loss.
        self.positives = []
        for r in rows:
            f = size / r["crop_size"]
            g = np.asarray(r["gt_corners"], dtype=np.float64).reshape(-1, 4, 2)
            self.positives.append(affine(g, [[f, 0, -r["crop_x0"] * f], [0, f, -r["crop_y0"] * f]]))

    def __len__(self) -> int:
        return len(self.rows)

    def batch(self, index, rng: np.random.Generator, style: RectangleStyle, jitter: float, flip: bool,
              mask_channel: bool, alternatives: int = 0, rotate: bool = False, regions: bool = False,
              depth_channel: bool = False, prior_channel: bool = False, zoom: float = 0.0,
              colour: float = 0.0, tilt: float = 0.0) -> dict:
        """Augmented pixels: jitter-crop, flip (and turn) A and the rectangles, then draw the targets.

        Each pair is enlarged by ``1 + jitter`` (times a further ``1 + U(0, zoom)``
        with ``zoom`` > 0, a draw of its own) and cut back to its side at a random
        offset, so objects are shown larger than in the pair by that factor.
        With ``colour`` > 0, A's colours change too, before the targets are drawn on it
        (:func:`~.photometric.draw_colour_factors` of that strength); the mask, the depth
        and the rectangles do not. With ``tilt`` > 0, each crop, its mask, depth and rectangles turn
        together about the crop's centre by ``U(-tilt, tilt)`` degrees, after the flip (the table fills
        the corners by reflection; the mask is empty there).

        Returns
        -------
        batch : dict of ndarray
            ``a`` (N, S, S, C) uint8, A with the mask, the depth and the grasp prior (of
            the augmented mask) as further channels when asked;
            ``targets`` (N, K, S, S, 3) uint8, A with each of K = max(``alternatives``, 1)
            positives of the pair's image (the pair's own first, repeated to fill:
            ``targets[:, 0]`` is B), for the best-of L1 loss; with ``regions``,
            ``regions`` (N, K, S, S, 1) float32, the targets' rectangles filled, in [0, 1].
            :func:`~.tensors.to_tensor` makes network tensors of them.
        """
        s = self.size
        k = max(alternatives, 1)
        # No draw without zoom or tilt: runs trained before each option keep their augmentation exactly.
        extra = rng.uniform(0.0, zoom, len(index)) if zoom else np.zeros(len(index))
        loads = np.round(s * (1 + jitter) * (1 + extra)).astype(int).tolist()
        turns = rng.uniform(-tilt, tilt, len(index)) if tilt else np.zeros(len(index))
        out = {"a": [], "targets": [], "regions": []}
        for i, load, turn in zip(index, loads, turns):
            a, m, d = self.A[i], self.mask[i], self.depth[i]
            # The pair's rectangle first, then the alternatives: one stack, moved together.
            rects = np.concatenate([self.corners[i : i + 1], self.positives[i][:alternatives]])
            if load > s:
                a = cv2.resize(a, (load, load), interpolation=cv2.INTER_LINEAR)
                m = cv2.resize(m, (load, load), interpolation=cv2.INTER_NEAREST)
                d = cv2.resize(d, (load, load), interpolation=cv2.INTER_LINEAR)
                ox, oy = (int(v) for v in rng.integers(0, load - s + 1, 2))
                a, m, d = a[oy : oy + s, ox : ox + s], m[oy : oy + s, ox : ox + s], d[oy : oy + s, ox : ox + s]
                f = load / s
                rects = affine(rects, [[f, 0, -ox], [0, f, -oy]])
            if flip and rng.random() < 0.5:
                a, m, d = a[:, ::-1], m[:, ::-1], d[:, ::-1]
                rects = affine(rects, [[-1, 0, s], [0, 1, 0]])
            if turn:
                a, m, d, rects = _tilt(a, m, d, rects, float(turn))
            if rotate:
                q = int(rng.integers(0, 4))
                a, m, d = view_image(a, q), view_image(m[..., None], q)[..., 0], view_image(d[..., None], q)[..., 0]
                rects = affine(rects, view_matrix(q, s))
            if colour:
                a = jitter_colours(a, **draw_colour_factors(rng, colour))
            rects = (list(rects[:1]) + list(rects[1:]) * k)[:k]
            out["targets"].append(np.stack([draw_rectangles(a, r[None], style) for r in rects]))
            if regions:
                out["regions"].append(np.stack([fill_rectangles((s, s), r[None])[..., None] for r in rects]))
            a = stack_inputs(a, m if mask_channel else None, d if depth_channel else None,
                             grasp_prior(m) if prior_channel else None)
            out["a"].append(np.ascontiguousarray(a))
        batch = {"a": np.stack(out["a"]), "targets": np.stack(out["targets"])}
        if regions:
            batch["regions"] = np.stack(out["regions"]).astype(np.float32)
        return batch

    def first_per_image(self) -> np.ndarray:
        """Indices (sorted) of each image's first pair: one pair per image, for validation."""
        firsts = {}
        for i, r in enumerate(self.rows):
            firsts.setdefault(r["image_id"], i)
        return np.array(sorted(firsts.values()), dtype=int)

    def inputs(self, index, mask_channel: bool, depth_channel: bool = False, prior_channel: bool = False) -> np.ndarray:
        """Un-augmented A (with the mask, the depth and the grasp prior, when asked), (N, S, S, C) uint8."""
        return stack_inputs(self.A[index], self.mask[index] if mask_channel else None,
                            self.depth[index] if depth_channel else None,
                            grasp_prior(self.mask[index]) if prior_channel else None)
