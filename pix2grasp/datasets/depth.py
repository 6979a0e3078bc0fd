"""Where an image's depth is, by the naming conventions of the datasets the field uses.

Depth sits beside its image under one of these names (``<id>`` is the image
id, ``pcd0123`` for ``pcd0123r.png``; ``<stem>`` the file name less its
suffix):

=================================  ==========================================
``<id>d.tiff``                     Cornell (``pcd0123d.tiff``), and every tree
                                   pix2grasp writes
``<view>_<id>_perfect_depth.tiff`` Jacquard, for ``<view>_<id>_RGB.png``
``<stem>_depth.tiff`` / ``.png``   common camera exports (a D435 saves 16-bit
                                   PNGs in millimetres)
``<id>.txt``                       Cornell as published: the point cloud
                                   (``pcd0123.txt``), read as its ``d.tiff``
                                   would be (:mod:`.point_clouds`)
=================================  ==========================================

A separate depth folder (``--depth DIR``) may hold any of these names, or
simply ``<stem>.tiff`` / ``<stem>.png``, flat or mirroring the images'
subfolders. Depth is read as float32 metres by
:func:`pix2grasp.datasets.images.read_depth` (integer images are taken as
millimetres).

:func:`depth_channel` turns an image's depth into the generator's depth
input for one crop, normalised per crop as GG-CNN and GR-ConvNet do (the
crop's mean removed), as uint8 so that it travels with the other channels.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .cornell import cornell_depth_names

__all__ = ["DEPTH_RANGE", "depth_channel", "depth_names", "find_depth"]

#: Half-range of the depth channel, m: heights within this of the crop's mean depth span 0..255.
DEPTH_RANGE = 0.15


def depth_names(image_name) -> list[str]:
    """File names a depth image of ``image_name`` may have, most specific first.

    Examples
    --------
    >>> depth_names("pcd0123r.png")[:2]
    ['pcd0123d.tiff', 'pcd0123r_depth.tiff']
    >>> depth_names("pcd0123r.png")[-1]
    'pcd0123.txt'
    >>> depth_names("0_abc_RGB.png")[0]
    '0_abc_perfect_depth.tiff'
    """
    stem = Path(image_name).stem
    names = []
    if stem.endswith("_RGB"):
        names.append(f"{stem[: -len('_RGB')]}_perfect_depth.tiff")
    cornell = cornell_depth_names(image_name)
    # Cornell's point cloud, where there is one, last: the slowest to read.
    names += cornell[:1] + [f"{stem}_depth.tiff", f"{stem}_depth.png"] + cornell[1:]
    return list(dict.fromkeys(names))


def find_depth(image_path, depth_dir=None, image_rel=None, recorded=None) -> Path | None:
    """The depth file of an image, or None.

    Parameters
    ----------
    image_path : str or Path
        The image file.
    recorded : str or Path, optional
        The depth file the dataset names for this image (a table's ``depth``
        column): used when it is there, else looked for like the others.
    depth_dir : str or Path, optional
        A folder of depth images, looked in first: flat, or with the image's
        relative path ``image_rel`` mirrored under it.
    image_rel : str, optional
        The image's path relative to its dataset root.

    Returns
    -------
    path : Path or None

    Examples
    --------
    >>> find_depth("/nowhere/pcd0100r.png") is None
    True
    """
    image_path = Path(image_path)
    names = depth_names(image_path.name)
    candidates = [Path(recorded)] if recorded else []
    if depth_dir is not None:
        depth_dir = Path(depth_dir)
        folders = [depth_dir] + ([depth_dir / Path(image_rel).parent] if image_rel else [])
        plain = [f"{image_path.stem}.tiff", f"{image_path.stem}.tif", f"{image_path.stem}.png"]
        candidates += [folder / n for folder in folders for n in names + plain]
    candidates += [image_path.with_name(n) for n in names]
    # A depth folder's <stem>.png must not be the image itself.
    return next((c for c in candidates if c.is_file() and c.resolve() != image_path.resolve()), None)


def depth_channel(depth, crop) -> np.ndarray:
    """The depth input channel of one crop: height above the crop's mean depth, as uint8.

    Parameters
    ----------
    depth : ndarray, shape (H, W), float or None
        Depth of the whole image, metres; 0 or NaN where the sensor saw nothing.
        None (no depth) gives a flat channel.
    crop : SquareCrop
        The crop of the RGB input.

    Returns
    -------
    channel : ndarray, shape (S, S), uint8
        ``128 + 127 * (mean - depth) / DEPTH_RANGE``, clipped: 128 is the crop's
        mean depth, 255 is ``DEPTH_RANGE`` closer to the camera (an object's top).
        Missing pixels take the image's median depth before cropping.

    References
    ----------
    The paper's future work (depth as an input); the per-crop, mean-removed
    normalisation of GG-CNN (Morrison et al., 2018) and GR-ConvNet.

    Examples
    --------
    >>> from pix2grasp.datasets.crop import SquareCrop
    >>> d = np.full((100, 100), 0.5, np.float32); d[40:60, 40:60] = 0.45
    >>> c = depth_channel(d, SquareCrop.centred((50, 50), 40, 40))
    >>> int(c[20, 20]) > 128 > int(c[2, 2])
    True
    """
    if depth is None:
        return np.full((crop.out, crop.out), 128, np.uint8)
    d = np.asarray(depth, np.float32)
    seen = np.isfinite(d) & (d > 0)
    if not seen.any():
        return np.full((crop.out, crop.out), 128, np.uint8)
    d = np.where(seen, d, np.median(d[seen])).astype(np.float32)
    window = crop.apply(d)
    height = (window.mean() - window) / DEPTH_RANGE
    return np.clip(np.rint(128 + 127 * height), 0, 255).astype(np.uint8)
