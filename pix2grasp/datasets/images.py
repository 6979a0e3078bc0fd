"""Image and depth files, with the conversions every stage relies on."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError

from .files import atomic_path
from .point_clouds import point_cloud_depth
from .problems import InputError

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
# Depth (Cornell pcd0100d.tiff, Jacquard's _perfect_depth.tiff and _stereo_depth.tiff), object masks
# and review overlays sit beside the images they belong to; they are not images to label.
_AUXILIARY = re.compile(r"^(pcd\d+d|.*depth|.*mask|.*_overlay)$")

__all__ = ["list_images", "read_rgb", "write_rgb", "read_depth", "write_depth"]


def list_images(folder) -> list[Path]:
    """Image files of a folder (recursively), sorted; depth, mask and overlay files excluded.

    Parameters
    ----------
    folder : str or Path

    Returns
    -------
    files : list of Path

    Raises
    ------
    InputError
        Missing folder or no images.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(folder, "no such folder")
    files = sorted(p for p in folder.rglob("*") if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES
                   and not _AUXILIARY.match(p.stem) and not p.name.startswith("."))
    if not files:
        raise InputError(folder, "no images in this folder")
    return files


def read_rgb(path) -> np.ndarray:
    """Read any image as RGB uint8.

    Grey images are repeated over three channels, RGBA is composited on
    white (Cornell's table colour), and 16-bit images are scaled to 8 bits.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    image : ndarray, shape (H, W, 3), uint8

    Raises
    ------
    InputError
        The file is missing or not an image.
    """
    path = Path(path)
    try:
        with Image.open(path) as im:
            im.load()
            if im.mode in ("I;16", "I;16B", "I;16L", "I"):
                a = np.asarray(im, dtype=np.float64)
                top = a.max() if a.max() > 255 else 255.0
                a = np.clip(a / (65535.0 if top > 255 else top) * 255.0, 0, 255).astype(np.uint8)
                return np.repeat(a[..., None], 3, axis=2)
            if im.mode in ("RGBA", "LA", "P"):
                im = im.convert("RGBA")
                white = Image.new("RGBA", im.size, (255, 255, 255, 255))
                im = Image.alpha_composite(white, im)
            return np.asarray(im.convert("RGB"), dtype=np.uint8).copy()
    except FileNotFoundError:
        raise InputError(path, "no such image file") from None
    except (UnidentifiedImageError, OSError, ValueError) as err:
        raise InputError(path, f"unreadable image ({err.__class__.__name__})") from None


def write_rgb(path, image: np.ndarray) -> None:
    """Write an (H, W, 3) uint8 image atomically; the format follows the suffix.

    PNGs are written at zlib level 1: the same pixels, in a quarter of level 6's time (a
    640 x 480 scene: 34 ms against 152 ms) for files about 18 % larger. Scenes and pairs
    write thousands of them, and level 6 was half of their time.
    """
    path = Path(path)
    fmt = _format_for(path)
    options = {"compress_level": 1} if fmt == "PNG" else {}
    with atomic_path(path) as tmp:
        Image.fromarray(np.asarray(image, dtype=np.uint8)).save(tmp, format=fmt, **options)


def _format_for(path: Path) -> str:
    return {".jpg": "JPEG", ".jpeg": "JPEG", ".tif": "TIFF", ".tiff": "TIFF", ".bmp": "BMP"}.get(
        path.suffix.lower(), "PNG"
    )


def read_depth(path) -> np.ndarray:
    """Read a depth image as float32 metres.

    Float TIFFs are taken as metres (Cornell, Jacquard, pix2grasp); integer
    images (16-bit PNG or TIFF, as RealSense cameras save them) as
    millimetres. Compressed TIFFs (LZW, deflate) are read through imagecodecs.
    A ``.txt`` file is a Cornell point cloud, made into the depth image its
    ``d.tiff`` would be (:func:`~.point_clouds.point_cloud_depth`).

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    depth : ndarray, shape (H, W), float32
        Metres; 0 or NaN where the sensor saw nothing, as in the file.

    Raises
    ------
    InputError
        The file is missing or not a depth image.
    """
    import tifffile

    path = Path(path)
    if path.suffix.lower() == ".txt":
        return point_cloud_depth(path)
    try:
        if path.suffix.lower() in (".tif", ".tiff"):
            a = np.asarray(tifffile.imread(str(path)))
        else:
            with Image.open(path) as im:
                a = np.asarray(im)
    except FileNotFoundError:
        raise InputError(path, "no such depth file") from None
    except Exception as err:  # tifffile and PIL raise several unrelated types for bad files
        raise InputError(path, f"unreadable depth image ({err.__class__.__name__}: {err})") from None
    if a.ndim == 3:
        a = a[..., 0]
    if a.ndim != 2:
        raise InputError(path, f"depth must be one channel (H, W), got shape {a.shape}")
    if np.issubdtype(a.dtype, np.integer):
        return (a.astype(np.float32) / 1000.0).astype(np.float32)
    return a.astype(np.float32)


def write_depth(path, depth: np.ndarray) -> None:
    """Write an (H, W) float32 depth TIFF atomically."""
    import tifffile

    with atomic_path(path) as tmp:
        tifffile.imwrite(str(tmp), np.asarray(depth, dtype=np.float32))
