"""Images and network tensors: uint8 pixels (..., H, W, C) to float (..., C, H, W) in [-1, 1] and back.

The generator and discriminator see images scaled to [-1, 1] (the reference
pix2pix's normalisation); everything else in pix2grasp keeps uint8 pixels.
These two functions are the only place the scaling is written.
"""

from __future__ import annotations

import numpy as np
import torch

__all__ = ["to_tensor", "to_uint8"]


def to_tensor(images, device=None) -> torch.Tensor:
    """Pixels to a network tensor.

    Parameters
    ----------
    images : array_like, shape (..., H, W, C), uint8 (or float in 0-255)
    device : torch.device or str, optional

    Returns
    -------
    tensor : torch.Tensor, shape (..., C, H, W), float32, in [-1, 1]

    Examples
    --------
    >>> to_tensor(np.full((1, 2, 2, 3), 255, np.uint8)).shape, float(to_tensor(np.zeros((2, 2, 1))).min())
    (torch.Size([1, 3, 2, 2]), -1.0)
    """
    t = torch.from_numpy(np.ascontiguousarray(images)).to(device=device, dtype=torch.float32)
    return t.movedim(-1, -3) / 127.5 - 1


def to_uint8(t: torch.Tensor) -> np.ndarray:
    """A network tensor (N, C, S, S) in [-1, 1] to pixels (N, S, S, C), uint8 (clipped, rounded).

    Examples
    --------
    >>> to_uint8(to_tensor(np.arange(12, dtype=np.uint8).reshape(1, 2, 2, 3))).ravel().tolist()
    [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]
    """
    return ((t.clamp(-1, 1) + 1) * 127.5).round().byte().movedim(-3, -1).cpu().numpy()
