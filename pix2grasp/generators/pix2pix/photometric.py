"""Photometric augmentation: brightness, contrast, saturation and hue of a training crop.

The real photographs' objects are printed boxes, glasses and shoes of every
colour, 11 or 12 of them per training fold: a generator that keys on an
object's colours learns those objects, not grasps. Changing the colours at
random while the geometry stays (the mask channel, the rectangles) leaves
shape as what is common to the views of one object.
"""

from __future__ import annotations

import numpy as np

__all__ = ["draw_colour_factors", "jitter_colours"]

#: Luma weights (ITU-R BT.601) for saturation and contrast.
_LUMA = np.array([0.299, 0.587, 0.114], np.float32)


def _hue_rotation(angle: float) -> np.ndarray:
    """The 3 x 3 rotation of RGB by ``angle`` (rad) about the grey axis (1, 1, 1) / sqrt(3) (Rodrigues)."""
    k = np.full(3, 1 / np.sqrt(3))
    cross = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.cos(angle) * np.eye(3) + np.sin(angle) * cross + (1 - np.cos(angle)) * np.outer(k, k)


def jitter_colours(rgb: np.ndarray, brightness: float = 1.0, contrast: float = 1.0, saturation: float = 1.0,
                   hue: float = 0.0) -> np.ndarray:
    """One image with its hue turned, then its saturation, contrast and brightness scaled.

    Parameters
    ----------
    rgb : ndarray, shape (H, W, 3), uint8
    brightness : float
        Factor on every value (1: unchanged).
    contrast : float
        Factor on each pixel's distance from the image's mean luma.
    saturation : float
        Factor on each pixel's distance from its own luma (0: grey).
    hue : float
        Turn about the grey axis, rad (greys stay grey).

    Returns
    -------
    out : ndarray, shape (H, W, 3), uint8
        Clipped to [0, 255].

    Examples
    --------
    >>> grey = np.full((2, 2, 3), 100, np.uint8)
    >>> jitter_colours(grey, brightness=1.5, saturation=0.0, hue=1.0)[0, 0].tolist()
    [150, 150, 150]
    >>> red = np.zeros((1, 1, 3), np.uint8); red[..., 0] = 200
    >>> jitter_colours(red, hue=2 * np.pi / 3)[0, 0].tolist()  # a third of a turn: red to green
    [0, 200, 0]
    """
    x = rgb.astype(np.float32) @ _hue_rotation(hue).T.astype(np.float32)
    luma = (x @ _LUMA)[..., None]
    x = luma + saturation * (x - luma)
    x = luma.mean() + contrast * (x - luma.mean())
    return np.clip(np.rint(brightness * x), 0, 255).astype(np.uint8)


def draw_colour_factors(rng: np.random.Generator, strength: float) -> dict:
    """Random :func:`jitter_colours` arguments of one strength ``s``.

    Brightness, contrast and saturation are drawn from U(1 - s, 1 + s), the hue
    from U(-s, s) x pi rad (s = 0.2: up to 36 deg).

    Parameters
    ----------
    rng : numpy.random.Generator
        Four draws are taken from it.
    strength : float
        ``s``, in [0, 1].

    Returns
    -------
    factors : dict
        ``brightness``, ``contrast``, ``saturation``, ``hue``.

    Examples
    --------
    >>> f = draw_colour_factors(np.random.default_rng(0), 0.2)
    >>> sorted(f), 0.8 <= f["brightness"] <= 1.2
    (['brightness', 'contrast', 'hue', 'saturation'], True)
    """
    b, c, s, h = rng.uniform(-strength, strength, 4).tolist()
    return dict(brightness=1 + b, contrast=1 + c, saturation=1 + s, hue=h * np.pi)
