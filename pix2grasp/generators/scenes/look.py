"""The ``photo`` look: a rendered scene made to look like a real Cornell frame.

Real Cornell photographs differ from pybullet's renders in ways a generator
trained on renders never sees: a warm white table lit unevenly, the table's
edge with a dark floor beyond it at the frame's border, dark and printed
objects rather than flat saturated ones, lens blur, sensor noise and JPEG
blocks. :func:`photo_look` adds each of them, drawn per scene, to the RGB
image only: depth, the object mask and the labels are the render's.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["LOOKS", "photo_look"]

LOOKS = ("plain", "photo")


def _smooth_field(rng: np.random.Generator, shape, scale: float) -> np.ndarray:
    """A smooth random field in about [-1, 1], varying over ``scale`` px."""
    h, w = shape
    small = rng.normal(0, 1, (max(2, int(h / scale) + 2), max(2, int(w / scale) + 2)))
    field = cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC)
    return field / (np.abs(field).max() + 1e-9)


def _printed(rng: np.random.Generator, shape) -> np.ndarray:
    """A box print: blocks of a few colours with a lettering-like fine pattern, (H, W, 3) float."""
    h, w = shape
    palette = rng.uniform(0, 255, (4, 3))
    cells = rng.integers(0, len(palette), (max(2, h // 24), max(2, w // 24)))
    blocks = palette[cv2.resize(cells.astype(np.uint8), (w, h), interpolation=cv2.INTER_NEAREST)]
    fine = cv2.resize((rng.random((max(2, h // 4), max(2, w // 4))) < 0.25).astype(np.float32), (w, h),
                      interpolation=cv2.INTER_NEAREST)
    return np.where(fine[..., None] > 0, 255 - blocks, blocks)


def photo_look(rgb: np.ndarray, mask: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Give a rendered scene a real photograph's table, border, objects, blur, noise and compression.

    Parameters
    ----------
    rgb : ndarray, shape (H, W, 3), uint8
        The render.
    mask : ndarray, shape (H, W), bool
        The object's pixels (the render's segmentation).
    rng : numpy.random.Generator
        The scene's generator: the same scene, the same look.

    Returns
    -------
    image : ndarray, shape (H, W, 3), uint8

    Examples
    --------
    >>> img = np.full((120, 160, 3), 200, np.uint8); m = np.zeros((120, 160), bool); m[50:70, 60:100] = True
    >>> out = photo_look(img, m, np.random.default_rng(0))
    >>> out.shape, out.dtype, bool((out[~m].mean(axis=0) > 150).all())
    ((120, 160, 3), dtype('uint8'), True)
    """
    h, w = mask.shape
    img = rgb.astype(np.float64)
    # Objects: Cornell's are mostly dark, or printed boxes; renders are flat saturated colours. The render's
    # shading (its lightness relative to the object's mean) is kept.
    shade = img[mask].mean(axis=1, keepdims=True) / max(img[mask].mean(), 1.0) if mask.any() else None
    kind = rng.choice(["dark", "printed", "as rendered"], p=[0.4, 0.3, 0.3])
    if mask.any() and kind != "as rendered":
        if kind == "dark":
            base = rng.uniform(15, 70, 3)
            img[mask] = np.clip(base * shade, 0, 255)
        else:
            img[mask] = np.clip(_printed(rng, (h, w))[mask] * shade, 0, 255)
    # The table: a warm white, lit unevenly (a broad gradient and vignette).
    tint = np.array([rng.uniform(228, 250), rng.uniform(220, 242), rng.uniform(218, 240)])
    light = 1 + 0.06 * _smooth_field(rng, (h, w), max(h, w) / 2)
    yy, xx = np.mgrid[0:h, 0:w]
    vignette = 1 - 0.12 * (((xx - w / 2) / w) ** 2 + ((yy - h / 2) / h) ** 2) * 4
    table = ~mask
    grey = img[table].mean(axis=1, keepdims=True)  # keeps the render's shadows and texture
    img[table] = np.clip(tint * (grey / max(float(np.median(grey)), 1.0)), 0, 255)
    img *= (light * vignette)[..., None]
    # The table's edge and the floor beyond it, on up to two sides of the frame, never over the object.
    floor = np.zeros((h, w), bool)
    ys, xs = np.nonzero(mask) if mask.any() else (np.array([h // 2]), np.array([w // 2]))
    for side in rng.choice(["top", "left", "right", "none"], size=2, replace=False):
        if side == "top":
            edge = rng.uniform(0, 0.8 * ys.min()) + rng.uniform(-0.05, 0.05) * (xx - w / 2)
            floor |= yy < edge
        elif side == "left":
            edge = rng.uniform(0, 0.6 * xs.min()) + rng.uniform(-0.08, 0.08) * (yy - h / 2)
            floor |= xx < edge
        elif side == "right":
            edge = w - rng.uniform(0, 0.6 * (w - xs.max())) + rng.uniform(-0.08, 0.08) * (yy - h / 2)
            floor |= xx > edge
    floor &= ~cv2.dilate(mask.astype(np.uint8), np.ones((15, 15), np.uint8)).astype(bool)
    if floor.any():
        # Carpet: dark, grey to brown, speckled.
        colour = rng.uniform(35, 95) * np.array([1.0, rng.uniform(0.85, 1.0), rng.uniform(0.7, 1.0)])
        carpet = colour * (1 + 0.25 * _smooth_field(rng, (h, w), 6))[..., None]
        img[floor] = carpet[floor]
    # The camera: blur, noise, JPEG.
    img = cv2.GaussianBlur(np.clip(img, 0, 255), (0, 0), rng.uniform(0.4, 1.2))
    img = np.clip(img + rng.normal(0, rng.uniform(1.5, 5.0), img.shape), 0, 255).astype(np.uint8)
    ok, jpg = cv2.imencode(".jpg", img[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, int(rng.integers(60, 96))])
    return cv2.imdecode(jpg, cv2.IMREAD_COLOR)[..., ::-1].copy()
