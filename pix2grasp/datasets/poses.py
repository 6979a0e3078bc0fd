"""Rigid poses (4 x 4 homogeneous transforms, metres): how far one is from another.

One definition serves inverse kinematics (its residual), resolved-rate
control, the calibration's check against a known camera and the tests.
"""

from __future__ import annotations

import numpy as np

__all__ = ["rotation_log", "pose_error", "pose_distance"]


def rotation_log(R) -> np.ndarray:
    """Axis-angle vectors (N, 3) of rotations (N, 3, 3), robust near 0 and pi."""
    v = 0.5 * np.stack([R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]], axis=1)
    s = np.linalg.norm(v, axis=1)
    c = np.clip((np.trace(R, axis1=1, axis2=2) - 1) / 2, -1.0, 1.0)
    angle = np.arctan2(s, c)
    with np.errstate(invalid="ignore", divide="ignore"):
        factor = np.where(s > 1e-9, angle / s, 1.0)
    out = v * factor[:, None]
    near_pi = (c < -0.99) & (s < 1e-3)
    if near_pi.any():
        # sin(angle) ~ 0: the axis comes from the symmetric part, R + I = 2 a a^T near pi.
        B = (R[near_pi] + np.eye(3)) / 2
        col = np.argmax(np.diagonal(B, axis1=1, axis2=2), axis=1)
        axis = B[np.arange(len(B)), :, col]
        axis /= np.linalg.norm(axis, axis=1, keepdims=True)
        sign = np.where(np.sum(axis * v[near_pi], axis=1) < 0, -1.0, 1.0)  # keep v's direction when it has one
        out[near_pi] = axis * (angle[near_pi] * sign)[:, None]
    return out


def pose_error(T_target, T) -> np.ndarray:
    """The N-R residual ``G``: position error (m) and orientation log (rad), shape (N, 6).

    Both in the frame the poses are given in (DH frame 0 for IK): ``[p* - p, log(R* R^T)]``.

    References
    ----------
    The paper's eq. 20.
    """
    dp = T_target[:, :3, 3] - T[:, :3, 3]
    dr = rotation_log(T_target[:, :3, :3] @ T[:, :3, :3].transpose(0, 2, 1))
    return np.concatenate([dp, dr], axis=1)


def pose_distance(T_a, T_b) -> tuple[np.ndarray, np.ndarray]:
    """Position (m) and rotation (rad) distances between poses (N, 4, 4) or (4, 4).

    Examples
    --------
    >>> T = np.eye(4); T[:3, 3] = [0.003, 0.004, 0.0]
    >>> [float(v) for v in np.concatenate(pose_distance(T, np.eye(4)))]
    [0.005, 0.0]
    """
    e = pose_error(np.asarray(T_a, dtype=np.float64).reshape(-1, 4, 4), np.asarray(T_b, dtype=np.float64).reshape(-1, 4, 4))
    return np.linalg.norm(e[:, :3], axis=1), np.linalg.norm(e[:, 3:], axis=1)
