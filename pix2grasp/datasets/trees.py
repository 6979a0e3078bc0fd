"""Complete dataset trees: what GG-CNN's and GR-ConvNet's loaders find, file for file.

Every dataset pix2grasp writes into a folder is one of these trees, so the
field's trainers load it unchanged.

**Cornell** (their ``CornellDataset`` globs ``<root>/*/pcd*cpos.txt`` and
swaps the ending for ``d.tiff`` and ``r.png``)::

    <root>/01/pcd0100r.png    the image, hard-linked where the filesystem allows
    <root>/01/pcd0100cpos.txt positives, 4 lines "x y" per rectangle
    <root>/01/pcd0100cneg.txt negatives (empty when there are none)
    <root>/01/pcd0100d.tiff   float32 depth in metres, whenever the image has depth
    <root>/z.txt              object ids, for object-wise splits
    <root>/labels.parquet     one row per rectangle, with ``source_image``

Images keep a Cornell id they already have (``pcd0123``); any other image,
or a second image with the same id, gets the next free number, in folder
``number // 100`` as in Cornell. The ``source_image`` and
``source_image_id`` columns of ``labels.parquet`` map each new name back.

**Jacquard** (their ``JacquardDataset`` globs ``<root>/*/*_grasps.txt`` and
assumes 1024 x 1024 images)::

    <root>/<object>/<view>_<object>_RGB.png
    <root>/<object>/<view>_<object>_perfect_depth.tiff
    <root>/<object>/<view>_<object>_grasps.txt
    <root>/labels.parquet     with ``source_image`` and the transform

Images of another size are scaled to fit 1024 px and padded (edge pixels
repeated) to a square; the rectangles go through the same transform, which
``labels.parquet`` records per image (``export_scale_x``, ``export_scale_y``,
``export_offset_x``, ``export_offset_y``: ``x' = x * scale_x + offset_x``).
"""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pyarrow as pa

from .cornell import GraspSample, write_cornell_sample, write_object_ids
from .depth import find_depth
from .files import link_or_copy
from .images import read_depth, read_rgb, write_depth, write_rgb
from .jacquard import corners_to_jacquard, jacquard_names, write_jacquard_grasps
from .problems import InputError, Problems
from .tables import samples_to_table, write_table

__all__ = [
    "JACQUARD_SIZE",
    "cornell_ids",
    "cornell_image_path",
    "fit_square",
    "write_cornell_entry",
    "write_cornell_tree",
    "write_jacquard_tree",
]

JACQUARD_SIZE = 1024
_PCD_ID = re.compile(r"^pcd(\d+)$")
_JACQUARD_ID = re.compile(r"^(\d+)_(.+)$")


def cornell_ids(image_ids) -> list[str]:
    """Cornell ids for a list of images: their own ``pcdNNNN`` where unique, the next free numbers otherwise.

    Parameters
    ----------
    image_ids : sequence of str

    Returns
    -------
    ids : list of str
        ``pcdNNNN``, one per input, all distinct; new numbers start after the
        largest one kept (at 100, Cornell's first, when none is kept).

    Examples
    --------
    >>> cornell_ids(["pcd0105", "cup", "pcd0105", "bowl"])
    ['pcd0105', 'pcd0106', 'pcd0107', 'pcd0108']
    >>> cornell_ids(["cup"])
    ['pcd0100']
    """
    numbers: list[int | None] = []
    used: set[int] = set()
    for image_id in image_ids:
        m = _PCD_ID.match(str(image_id))
        n = int(m.group(1)) if m else None
        numbers.append(n if n is not None and n not in used else None)
        if n is not None:
            used.add(n)
    kept = [n for n in numbers if n is not None]
    free = max(kept) + 1 if kept else 100
    out = []
    for n in numbers:
        if n is None:
            n, free = free, free + 1
        out.append(f"pcd{n:04d}")
    return out


def cornell_image_path(cornell_id: str) -> str:
    """Path of a Cornell id's image inside a tree: ``pcd0123 -> 01/pcd0123r.png``.

    Examples
    --------
    >>> cornell_image_path("pcd1034")
    '10/pcd1034r.png'
    """
    m = _PCD_ID.match(cornell_id)
    if not m:
        raise ValueError(f"not a Cornell id (pcdNNNN): {cornell_id!r}")
    return f"{int(m.group(1)) // 100:02d}/{cornell_id}r.png"


def _place_image(src: Path, dst: Path) -> None:
    """The image at ``dst`` as PNG: linked when it already is one, re-encoded otherwise."""
    if src.suffix.lower() == ".png":
        link_or_copy(src, dst)
    elif not dst.exists():
        write_rgb(dst, read_rgb(src))


def _is_plain_float_tiff(path: Path) -> bool:
    """True for an uncompressed float32 TIFF: such depth can be linked as it is."""
    if path.suffix.lower() not in (".tif", ".tiff"):
        return False
    import tifffile

    try:
        with tifffile.TiffFile(str(path)) as tif:
            page = tif.pages[0]
            return page.dtype == np.float32 and int(page.compression) == 1 and len(page.shape) == 2
    except Exception:  # an unreadable file is reported when it is read for real
        return False


def _place_depth(src: Path, dst: Path) -> None:
    """Depth at ``dst`` as an uncompressed float32 TIFF in metres."""
    if _is_plain_float_tiff(src):
        link_or_copy(src, dst)
    elif not dst.exists():
        write_depth(dst, read_depth(src))


def _depth_of(sample: GraspSample, depth_dir) -> Path | None:
    recorded = sample.root / sample.depth if sample.depth else None
    return find_depth(sample.image_path, depth_dir, image_rel=sample.image, recorded=recorded)


def write_cornell_entry(dst, cornell_id: str, sample: GraspSample, depth_dir=None) -> GraspSample:
    """Write one image of a Cornell tree: image, ``cpos``, ``cneg`` and, when there is depth, ``d.tiff``.

    Parameters
    ----------
    dst : str or Path
        The tree's root.
    cornell_id : str
        ``pcdNNNN`` (see :func:`cornell_ids`).
    sample : GraspSample
        The image as it is in its source dataset, with its rectangles.
    depth_dir : str or Path, optional
        Where else to look for depth (see :func:`pix2grasp.datasets.depth.find_depth`).

    Returns
    -------
    written : GraspSample
        The same image in the new tree (``root = dst``); ``extra`` gains
        ``source_image`` and ``source_image_id``.

    Raises
    ------
    InputError
        The image or its depth cannot be read.
    """
    dst = Path(dst)
    rel = cornell_image_path(cornell_id)
    _place_image(sample.image_path, dst / rel)
    write_cornell_sample(dst, rel, sample.positives, sample.negatives)
    depth_src = _depth_of(sample, depth_dir)
    depth_rel = None
    if depth_src is not None:
        depth_rel = str(Path(rel).with_name(f"{cornell_id}d.tiff").as_posix())
        _place_depth(depth_src, dst / depth_rel)
    extra = {**sample.extra, "source_image": sample.image, "source_image_id": sample.image_id}
    return replace(sample, image_id=cornell_id, image=rel, root=dst, depth=depth_rel, extra=extra)


def _tree_table(written: list[GraspSample], source: str, source_root) -> pa.Table:
    table = samples_to_table(written, source=source)
    meta = dict(table.schema.metadata or {})
    meta[b"source_root"] = str(Path(source_root).resolve()).encode() if source_root else b""
    return table.replace_schema_metadata(meta)


def write_cornell_tree(dst, samples, source: str = "cornell", depth_dir=None,
                       problems: Problems | None = None) -> dict:
    """Write samples as a complete Cornell tree (see the module docstring).

    Parameters
    ----------
    dst : str or Path
    samples : sequence of GraspSample
    source : str
        The ``source`` column of ``labels.parquet``.
    depth_dir : str or Path, optional
        Where else to look for depth.
    problems : Problems, optional
        Gets the images that cannot be read, and those without depth.

    Returns
    -------
    summary : dict
        ``images`` (written), ``with_depth``, ``table`` (path of ``labels.parquet``).
    """
    problems = problems if problems is not None else Problems()
    dst = Path(dst)
    written = []
    for cid, s in zip(cornell_ids([s.image_id for s in samples]), samples):
        try:
            written.append(write_cornell_entry(dst, cid, s, depth_dir))
        except InputError as err:
            problems.add_error(err, kind="unreadable images")
            continue
        if written[-1].depth is None:
            problems.add(s.image_path, "no depth image for it", kind="images without depth")
    write_object_ids(dst, {s.image_id: s.object_id for s in written if s.object_id is not None})
    root = samples[0].root if samples else None
    table = write_table(dst / "labels.parquet", _tree_table(written, source, root))
    return {"images": len(written), "with_depth": sum(s.depth is not None for s in written), "table": str(table)}


def fit_square(height: int, width: int, size: int = JACQUARD_SIZE) -> tuple[int, int, float, float, int, int]:
    """How an image of ``height x width`` is scaled to fit ``size`` px and padded to a square.

    Returns
    -------
    new_height, new_width : int
        The scaled image, before padding.
    scale_x, scale_y : float
        ``new_width / width`` and ``new_height / height``: pixels map by
        ``x' = x * scale_x + offset_x`` (corner-origin pixel coordinates).
    offset_x, offset_y : int
        Padding on the left and at the top, px.

    Examples
    --------
    >>> fit_square(480, 640)
    (768, 1024, 1.6, 1.6, 0, 128)
    """
    s = size / max(height, width)
    nh, nw = max(1, round(height * s)), max(1, round(width * s))
    return nh, nw, nw / width, nh / height, (size - nw) // 2, (size - nh) // 2


def _to_square(a: np.ndarray, fit, size: int, interpolation) -> np.ndarray:
    import cv2

    nh, nw, _, _, ox, oy = fit
    if a.shape[:2] != (nh, nw):
        a = cv2.resize(a, (nw, nh), interpolation=interpolation)
    return cv2.copyMakeBorder(a, oy, size - nh - oy, ox, size - nw - ox, cv2.BORDER_REPLICATE)


def _jacquard_names(samples) -> list[tuple[str, str]]:
    """(object folder, ``<view>_<object>``) per sample: Jacquard ids are kept, others are given ones."""
    used: set[str] = set()
    next_view: dict[str, int] = {}
    out = []
    for s in samples:
        m = _JACQUARD_ID.match(s.image_id)
        # Underscores separate the view from the object in Jacquard names, so an object id has none.
        obj = re.sub(r"[^A-Za-z0-9-]+", "-", s.object_id or (m.group(2) if m else s.image_id)).strip("-") or "object"
        name = s.image_id if m and m.group(2) == obj else None
        if name is None or name in used:
            k = next_view.get(obj, 0)
            while f"{k}_{obj}" in used:
                k += 1
            name, next_view[obj] = f"{k}_{obj}", k + 1
        used.add(name)
        out.append((obj, name))
    return out


def write_jacquard_tree(dst, samples, source: str = "jacquard", size: int = JACQUARD_SIZE, depth_dir=None,
                        problems: Problems | None = None) -> dict:
    """Write samples as a complete Jacquard tree at ``size x size`` (see the module docstring).

    Negatives are not written (Jacquard has none). Images are linked when
    they are already PNGs of the right size, else scaled, padded and written.

    Parameters
    ----------
    dst : str or Path
    samples : sequence of GraspSample
    source : str
    size : int
        Side of every image, px (Jacquard's 1024).
    depth_dir : str or Path, optional
    problems : Problems, optional

    Returns
    -------
    summary : dict
        ``images``, ``with_depth``, ``resized`` (images that were scaled or padded), ``table``.
    """
    import cv2

    problems = problems if problems is not None else Problems()
    dst = Path(dst)
    written, transforms, resized = [], [], 0
    for (obj, name), s in zip(_jacquard_names(samples), samples):
        folder = dst / obj
        image_name, grasp_name = jacquard_names(name)
        try:
            image = read_rgb(s.image_path)
            depth_src = _depth_of(s, depth_dir)
            depth = read_depth(depth_src) if depth_src is not None else None
        except InputError as err:
            problems.add_error(err, kind="unreadable images")
            continue
        h, w = image.shape[:2]
        fit = fit_square(h, w, size)
        _, _, sx, sy, ox, oy = fit
        if (h, w) == (size, size) and s.image_path.suffix.lower() == ".png":
            link_or_copy(s.image_path, folder / image_name)
        else:
            write_rgb(folder / image_name, _to_square(image, fit, size, cv2.INTER_AREA if sx < 1 else cv2.INTER_LINEAR))
            resized += (h, w) != (size, size)
        positives = np.asarray(s.positives, dtype=np.float64).reshape(-1, 4, 2) * [sx, sy] + [ox, oy]
        write_jacquard_grasps(folder / grasp_name, corners_to_jacquard(positives))
        depth_rel = None
        if depth is not None:
            if depth.shape != (h, w):
                problems.add(depth_src, f"depth size {depth.shape} differs from the image's {(h, w)}",
                             kind="depth size mismatch")
            else:
                depth_rel = f"{obj}/{name}_perfect_depth.tiff"
                if (h, w) == (size, size) and _is_plain_float_tiff(depth_src):
                    link_or_copy(depth_src, dst / depth_rel)
                else:
                    write_depth(dst / depth_rel, _to_square(depth, fit, size, cv2.INTER_NEAREST))
        if depth_rel is None:
            problems.add(s.image_path, "no depth image for it", kind="images without depth")
        extra = {**s.extra, "source_image": s.image, "source_image_id": s.image_id}
        written.append(replace(s, image_id=name, image=f"{obj}/{image_name}", root=dst, depth=depth_rel,
                               positives=positives, negatives=np.zeros((0, 4, 2)), extra=extra))
        transforms.append((sx, sy, ox, oy))
    table = _tree_table(written, source, samples[0].root if samples else None)
    counts = [len(s.positives) for s in written]
    for k, name in enumerate(["export_scale_x", "export_scale_y", "export_offset_x", "export_offset_y"]):
        table = table.append_column(name, pa.array(np.repeat([t[k] for t in transforms], counts), pa.float64()))
    path = write_table(dst / "labels.parquet", table)
    return {"images": len(written), "with_depth": sum(s.depth is not None for s in written), "resized": resized,
            "table": str(path)}
