"""Image and depth files, with the conversions every stage relies on."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError

from .files import atomic_path
from .problems import InputError

__all__ = ["read_rgb", "write_rgb", "read_depth", "write_depth"]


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
    """Write an (H, W, 3) uint8 image atomically; the format follows the suffix."""
    path = Path(path)
    with atomic_path(path) as tmp:
        Image.fromarray(np.asarray(image, dtype=np.uint8)).save(tmp, format=_format_for(path))


def _format_for(path: Path) -> str:
    return {".jpg": "JPEG", ".jpeg": "JPEG", ".tif": "TIFF", ".tiff": "TIFF", ".bmp": "BMP"}.get(
        path.suffix.lower(), "PNG"
    )


def read_depth(path) -> np.ndarray:
    """Read a float32 depth TIFF (H, W), metres as written by pix2grasp."""
    import tifffile

    try:
        return np.asarray(tifffile.imread(str(path)), dtype=np.float32)
    except FileNotFoundError:
        raise InputError(path, "no such depth file") from None
    except Exception as err:  # tifffile raises several unrelated types for bad files
        raise InputError(path, f"unreadable depth image ({err.__class__.__name__})") from None


def write_depth(path, depth: np.ndarray) -> None:
    """Write an (H, W) float32 depth TIFF atomically."""
    import tifffile

    with atomic_path(path) as tmp:
        tifffile.imwrite(str(tmp), np.asarray(depth, dtype=np.float32))
