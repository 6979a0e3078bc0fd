"""Square crop-and-resize, for images and rectangles, with its inverse.

The paper crops Cornell's 640x480 images to 300x300 and resizes them to
256x256 before Pix2Pix; every later stage needs the same map to bring a
generated rectangle back to the original pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .geometry import affine

__all__ = ["SquareCrop"]


@dataclass(frozen=True)
class SquareCrop:
    """A square window ``[x0, x0 + size) x [y0, y0 + size)`` resized to ``out`` x ``out``.

    Parameters
    ----------
    x0, y0 : int
        Top-left pixel corner of the window in the source image (may lie
        outside it; missing pixels repeat the border).
    size : int
        Side of the window in source pixels.
    out : int
        Side of the resized image in pixels.

    Examples
    --------
    >>> crop = SquareCrop.centred((320, 240), 300, 256)
    >>> crop.x0, crop.y0
    (170, 90)
    >>> crop.to_crop([[[320, 240]] * 4])[0, 0].tolist()
    [128.0, 128.0]
    """

    x0: int
    y0: int
    size: int
    out: int

    def __post_init__(self):
        if self.size < 1 or self.out < 1:
            raise ValueError(f"crop size and output size must be positive, got {self.size}, {self.out}")

    @classmethod
    def centred(cls, centre, size: int, out: int) -> "SquareCrop":
        """The window of side ``size`` centred (to the nearest pixel) on ``centre = (x, y)``."""
        size = int(round(size))
        x0 = int(round(float(centre[0]) - size / 2))
        y0 = int(round(float(centre[1]) - size / 2))
        return cls(x0, y0, size, int(out))

    @property
    def factor(self) -> float:
        """Output pixels per source pixel."""
        return self.out / self.size

    @property
    def matrix(self) -> np.ndarray:
        """(2, 3) affine map from source pixels to crop pixels."""
        f = self.factor
        return np.array([[f, 0.0, -self.x0 * f], [0.0, f, -self.y0 * f]])

    @property
    def inverse_matrix(self) -> np.ndarray:
        """(2, 3) affine map from crop pixels back to source pixels."""
        f = 1.0 / self.factor
        return np.array([[f, 0.0, self.x0], [0.0, f, self.y0]])

    def to_crop(self, corners) -> np.ndarray:
        """Map corners (N, 4, 2) from source to crop pixels."""
        return affine(corners, self.matrix)

    def to_source(self, corners) -> np.ndarray:
        """Map corners (N, 4, 2) from crop back to source pixels."""
        return affine(corners, self.inverse_matrix)

    def apply(self, image: np.ndarray, interpolation: int | None = None) -> np.ndarray:
        """Crop and resize an image (H, W) or (H, W, C) of any dtype.

        Parameters
        ----------
        image : ndarray
            Source image.
        interpolation : int, optional
            An OpenCV flag; default area averaging when shrinking, linear when
            enlarging (use ``cv2.INTER_NEAREST`` for masks).

        Returns
        -------
        crop : ndarray, shape (out, out[, C]), same dtype
        """
        h, w = image.shape[:2]
        pad = [max(0, -self.y0), max(0, self.y0 + self.size - h), max(0, -self.x0), max(0, self.x0 + self.size - w)]
        img = image
        if any(pad):
            img = cv2.copyMakeBorder(image, *pad, borderType=cv2.BORDER_REPLICATE)
        y0, x0 = self.y0 + pad[0], self.x0 + pad[2]
        window = img[y0 : y0 + self.size, x0 : x0 + self.size]
        if self.size == self.out:
            return np.ascontiguousarray(window)
        if interpolation is None:
            interpolation = cv2.INTER_AREA if self.out < self.size else cv2.INTER_LINEAR
        return cv2.resize(window, (self.out, self.out), interpolation=interpolation)
