"""The eight symmetries of a square crop (the dihedral group D4), for images and for rectangles.

View ``k`` (0-7) turns the crop by ``k % 4`` quarter turns counter-clockwise
(as :func:`numpy.rot90` shows it) after a left-right mirror when ``k >= 4``.
Training can draw a random view per pair (``TrainConfig.rotate``), and
inference can run the generator on several views of one crop and map each
output back (:func:`undo_view`): the rectangles it draws are then candidates
that vote, which is test-time augmentation for a rectangle drawer.

Coordinates are continuous pixels (pixel ``i`` covers ``[i, i + 1)``), as
everywhere in pix2grasp, so a mirror of an ``S``-wide crop maps ``x`` to
``S - x`` and a quarter turn maps ``(x, y)`` to ``(y, S - x)``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # the tensor views use tensor methods only, so the numpy views need no torch
    import torch

__all__ = ["VIEWS", "VIEW_ORDER", "first_views", "view_image", "undo_view", "view_tensor", "undo_view_tensor", "view_matrix"]

VIEWS = 8
# The first V views voted over with V < 8: the identity and its mirror (what flip-only training
# has seen) first, then the half turn and its mirror, then the quarter turns.
VIEW_ORDER = (0, 4, 2, 6, 1, 5, 3, 7)


def first_views(n: int) -> tuple[int, ...]:
    """The views that ``n`` views vote over: the first ``n`` of :data:`VIEW_ORDER`.

    Raises
    ------
    ValueError
        ``n`` outside 1..8.

    Examples
    --------
    >>> first_views(2)
    (0, 4)
    """
    if not 1 <= n <= VIEWS:
        raise ValueError(f"views must be in 1..{VIEWS}, got {n}")
    return VIEW_ORDER[:n]


def _check(k: int) -> int:
    if not 0 <= int(k) < VIEWS:
        raise ValueError(f"view must be in 0..{VIEWS - 1}, got {k}")
    return int(k)


def view_image(image: np.ndarray, k: int) -> np.ndarray:
    """View ``k`` of images whose last three axes are (S, S, C).

    Parameters
    ----------
    image : ndarray, shape (..., S, S, C)
    k : int
        0-7.

    Returns
    -------
    ndarray, shape (..., S, S, C)
        A contiguous copy.

    Examples
    --------
    >>> a = np.arange(4).reshape(2, 2, 1)
    >>> view_image(a, 1)[..., 0]
    array([[1, 3],
           [0, 2]])
    """
    k = _check(k)
    x = image[..., ::-1, :] if k >= 4 else image
    return np.ascontiguousarray(np.rot90(x, k % 4, axes=(-3, -2)))


def undo_view(image: np.ndarray, k: int) -> np.ndarray:
    """The inverse of :func:`view_image`: ``undo_view(view_image(x, k), k) == x``."""
    k = _check(k)
    x = np.rot90(image, -(k % 4), axes=(-3, -2))
    return np.ascontiguousarray(x[..., ::-1, :] if k >= 4 else x)


def view_tensor(x: torch.Tensor, k: int) -> torch.Tensor:
    """View ``k`` of a batch (N, C, S, S), the same symmetry as :func:`view_image`."""
    k = _check(k)
    x = x.flip(-1) if k >= 4 else x
    return x.rot90(k % 4, dims=(-2, -1))


def undo_view_tensor(x: torch.Tensor, k: int) -> torch.Tensor:
    """The inverse of :func:`view_tensor`."""
    k = _check(k)
    x = x.rot90(-(k % 4), dims=(-2, -1))
    return x.flip(-1) if k >= 4 else x


def view_matrix(k: int, size: float) -> np.ndarray:
    """The (2, 3) affine map of points under view ``k`` of a ``size``-wide crop.

    Parameters
    ----------
    k : int
        0-7.
    size : float
        Crop side in pixels.

    Returns
    -------
    ndarray, shape (2, 3), float64
        For :func:`~pix2grasp.datasets.geometry.affine`: rectangles drawn after
        ``view_image`` land where the viewed image has them.

    Examples
    --------
    >>> view_matrix(1, 10)
    array([[ 0.,  1.,  0.],
           [-1.,  0., 10.]])
    """
    k = _check(k)
    m = np.array([[-1.0, 0.0, size], [0.0, 1.0, 0.0]]) if k >= 4 else np.array([[1.0, 0, 0], [0, 1.0, 0]])
    turn = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, size]])
    for _ in range(k % 4):
        m = turn[:, :2] @ m + np.array([[0.0, 0.0, turn[0, 2]], [0.0, 0.0, turn[1, 2]]])
    return m
