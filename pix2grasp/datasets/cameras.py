"""Pinhole cameras: intrinsics, poses, projection and deprojection, their JSON files, and the named set-ups.

Lives in ``datasets`` because the scene renderer (``generators``) and the
calibration (``calibration``) both need it. Camera frames follow OpenCV:
x right, y down, z forward (the viewing direction), metres.

Set-ups (:func:`camera_setup`):

* ``cornell`` - roughly top-down, 640x480, 0.5 m above a white table, so
  objects are 60-200 px across as in Cornell;
* ``anukul`` - the paper's: RealSense D435 intrinsics at 640x480, 0.50 m
  above the table, pitched 45 deg down at a 40 cm x 40 cm workspace inside
  the Baxter left arm's top-down reach; its world frame is Baxter's base frame.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .files import write_text_atomic
from .problems import InputError

__all__ = ["Intrinsics", "D435_640x480", "CameraSetup", "look_at", "camera_setup", "CAMERAS", "WORKSPACE", "LABEL_LEVEL"]


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics.

    Attributes
    ----------
    fx, fy : float
        Focal lengths, px.
    cx, cy : float
        Principal point, px (pixel-corner origin: the image centre of a
        640x480 image is (320, 240)).
    width, height : int
        Image size, px.

    References
    ----------
    The paper's eq. 14 (``K``) and eq. 18 (``C_T_I = K^-1``).

    Examples
    --------
    >>> D435_640x480.deproject(320.0, 240.0, 0.5).tolist()
    [0.0, 0.0, 0.5]
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    @property
    def K(self) -> np.ndarray:
        """(3, 3) intrinsic matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def C_T_I(self) -> np.ndarray:
        """``K^-1``: image (u, v, 1) to a camera ray (eq. 18)."""
        return np.linalg.inv(self.K)

    def project(self, points) -> np.ndarray:
        """Camera-frame points (..., 3) to pixels (..., 2)."""
        p = np.asarray(points, dtype=np.float64)
        z = p[..., 2]
        return np.stack([self.fx * p[..., 0] / z + self.cx, self.fy * p[..., 1] / z + self.cy], axis=-1)

    def deproject(self, u, v, depth) -> np.ndarray:
        """Pixels and depths (z along the optical axis, m) to camera-frame points (..., 3).

        References
        ----------
        The paper's eqs. 11-13.
        """
        u, v, z = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in (u, v, depth)))
        return np.stack([(u - self.cx) / self.fx * z, (v - self.cy) / self.fy * z, z], axis=-1)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict, source="intrinsics") -> "Intrinsics":
        try:
            return cls(float(d["fx"]), float(d["fy"]), float(d["cx"]), float(d["cy"]), int(d["width"]),
                       int(d["height"]))
        except (KeyError, TypeError, ValueError) as err:
            raise InputError(source, f"intrinsics need fx, fy, cx, cy, width, height ({err})") from None


#: RealSense D435 colour stream at 640x480 (typical factory values).
D435_640x480 = Intrinsics(fx=615.0, fy=615.0, cx=320.0, cy=240.0, width=640, height=480)


def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """Camera pose (4, 4) in the world, OpenCV axes, at ``eye`` looking at ``target``.

    Examples
    --------
    >>> T = look_at([0, 0, 1], [0, 0, 0], up=[0, 1, 0])
    >>> T[:3, 2].tolist()  # z looks down
    [0.0, 0.0, -1.0]
    """
    eye, target, up = (np.asarray(a, dtype=np.float64) for a in (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:
        raise ValueError("up vector is parallel to the viewing direction")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, eye
    return T


@dataclass
class CameraSetup:
    """A camera as a scene set-up records it (``camera.json``).

    Attributes
    ----------
    name : str
        ``cornell`` or ``anukul``.
    intrinsics : Intrinsics
    T_world_camera : ndarray, shape (4, 4)
        Camera pose; for ``anukul`` the world is the Baxter base frame.
    table_height : float
        z of the table top in the world frame, m.
    frame : str
        Name of the world frame.
    """

    name: str
    intrinsics: Intrinsics
    T_world_camera: np.ndarray
    table_height: float
    frame: str = "world"

    def to_json(self, path) -> Path:
        data = {
            "name": self.name,
            "intrinsics": self.intrinsics.to_dict(),
            "T_world_camera": np.asarray(self.T_world_camera).tolist(),
            "table_height": self.table_height,
            "frame": self.frame,
        }
        write_text_atomic(path, json.dumps(data, indent=2))
        return Path(path)

    @classmethod
    def from_json(cls, path) -> "CameraSetup":
        try:
            d = json.loads(Path(path).read_text())
            T = np.asarray(d["T_world_camera"], dtype=float)
        except (OSError, ValueError, KeyError) as err:
            raise InputError(path, f"not a camera file ({err.__class__.__name__}: {err})") from None
        if T.shape != (4, 4):
            raise InputError(path, f"T_world_camera must be 4x4, got {T.shape}")
        return cls(d.get("name", "camera"), Intrinsics.from_dict(d["intrinsics"], path), T,
                   float(d.get("table_height", 0.0)), d.get("frame", "world"))

    def pixels_to_world(self, u, v, depth) -> np.ndarray:
        """Pixels with depths (m) to world points (..., 3)."""
        pc = self.intrinsics.deproject(u, v, depth)
        return pc @ self.T_world_camera[:3, :3].T + self.T_world_camera[:3, 3]

    def world_to_pixels(self, points) -> np.ndarray:
        """World points (..., 3) to pixels (..., 2)."""
        Tcw = np.linalg.inv(self.T_world_camera)
        pc = np.asarray(points, dtype=np.float64) @ Tcw[:3, :3].T + Tcw[:3, 3]
        return self.intrinsics.project(pc)

    def table_depth(self, u, v) -> np.ndarray:
        """Depth (z along the optical axis, m) of the table plane seen at pixels (u, v); inf if not seen."""
        ray_cam = self.intrinsics.deproject(u, v, 1.0)  # z = 1
        R, t = self.T_world_camera[:3, :3], self.T_world_camera[:3, 3]
        ray_world_z = ray_cam @ R[2]  # world z component per unit camera depth
        with np.errstate(divide="ignore", invalid="ignore"):
            depth = (self.table_height - t[2]) / ray_world_z
        return np.where(depth > 0, depth, np.inf)


CAMERAS = ("cornell", "anukul")
#: Height (share of the object's height) at which image labels are drawn. Seen from above, the top
#: frames the object as the camera sees it; seen at 45 deg, mid-height (where the jaws close)
#: puts the rectangle on the object instead of above it.
LABEL_LEVEL = {"cornell": 1.0, "anukul": 0.5}
#: The anukul workspace in the Baxter base frame: centre (x, y) and side, m; table top z.
WORKSPACE = {"centre": (0.65, 0.25), "side": 0.40, "table_height": -0.20}


def camera_setup(name: str) -> CameraSetup:
    """The camera of a named set-up (see the module notes): ``cornell`` or ``anukul``.

    Raises
    ------
    ValueError
        Unknown camera name.
    """
    if name == "cornell":
        T = look_at([0.0, -0.03, 0.5], [0.0, 0.0, 0.0], up=[0.0, 1.0, 0.0])
        return CameraSetup("cornell", Intrinsics(580.0, 580.0, 320.0, 240.0, 640, 480), T, 0.0, "table")
    if name == "anukul":
        cx, cy = WORKSPACE["centre"]
        z = WORKSPACE["table_height"]
        # 0.5 m above the table and 0.5 m out, so the optical axis meets the workspace centre at 45 deg.
        T = look_at([cx + 0.5, cy, z + 0.5], [cx, cy, z], up=[0.0, 0.0, 1.0])
        return CameraSetup("anukul", D435_640x480, T, z, "baxter_base")
    raise ValueError(f"unknown camera {name!r}; choose from {', '.join(CAMERAS)}")
