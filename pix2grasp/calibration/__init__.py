"""Camera intrinsics (C_T_I), the camera-to-robot transform (R_T_C), and image -> robot mapping.

Sits on :mod:`pix2grasp.datasets` only.
"""

from .camera import (
    D435_640x480,
    Calibration,
    Intrinsics,
    calibrate,
    calibrate_camera,
    depth_at,
    fit_rigid_transform,
    pixel_ray_on_plane,
    read_observations,
    simulate_observations,
    write_observations,
)

__all__ = [n for n in dir() if not n.startswith("_")]
