"""Camera intrinsics (C_T_I), the camera-to-robot transform (R_T_C), and image -> robot mapping.

The paper's eq. 2: ``g_R = R_T_C [C_T_I (g_I)]``. ``C_T_I = K^-1`` (eq. 18)
with a depth (eqs. 11-13) takes a pixel to the camera frame; ``R_T_C`` is
estimated from camera <-> robot point pairs (the paper: 40 observations) by
least squares: the SVD solution of the orthogonal Procrustes problem, with
the sign fixed so that the rotation is proper (Arun, Huang & Blostein 1987;
Umeyama 1991). The robot frame is Baxter's base frame.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..datasets.cameras import D435_640x480, WORKSPACE, CameraSetup, Intrinsics, camera_setup
from ..datasets.files import write_text_atomic
from ..datasets.poses import pose_distance
from ..datasets.problems import InputError

__all__ = [
    "Intrinsics",
    "D435_640x480",
    "Calibration",
    "fit_rigid_transform",
    "depth_at",
    "pixel_ray_on_plane",
    "simulate_observations",
    "read_observations",
    "write_observations",
    "calibrate",
]


def fit_rigid_transform(p_camera, p_robot, outlier_factor: float = 3.0):
    """Least-squares rigid transform ``R_T_C`` with ``p_robot ~ R p_camera + t``.

    Parameters
    ----------
    p_camera, p_robot : array_like, shape (N, 3)
        Paired points, metres; N >= 3, not collinear.
    outlier_factor : float
        A pair is reported as an outlier when its residual exceeds this many
        times the median residual (and 1 mm).

    Returns
    -------
    T : ndarray, shape (4, 4)
        ``R_T_C``, a proper rigid transform (det R = +1).
    rms : float
        Root-mean-square residual, m.
    residuals : ndarray, shape (N,)
        Per-pair residual, m.
    outliers : ndarray of int
        Indices of the suspicious pairs.

    Raises
    ------
    ValueError
        Fewer than 3 pairs, mismatched shapes, non-finite values, or points
        (nearly) collinear, which leave the rotation about their line free.

    References
    ----------
    The paper's eq. 2; Arun, Huang, Blostein (1987), least-squares fitting of two 3-D point sets.

    Examples
    --------
    >>> P = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    >>> T, rms, _, _ = fit_rigid_transform(P, P + [1, 2, 3])
    >>> T[:3, 3].round(6).tolist(), bool(rms < 1e-9)
    ([1.0, 2.0, 3.0], True)
    """
    P = np.asarray(p_camera, dtype=np.float64)
    Q = np.asarray(p_robot, dtype=np.float64)
    if P.shape != Q.shape or P.ndim != 2 or P.shape[1] != 3:
        raise ValueError(f"point sets must both be (N, 3), got {P.shape} and {Q.shape}")
    if len(P) < 3:
        raise ValueError(f"a rigid fit needs at least 3 point pairs, got {len(P)}")
    if not (np.isfinite(P).all() and np.isfinite(Q).all()):
        raise ValueError("point pairs must be finite")
    pc, qc = P.mean(axis=0), Q.mean(axis=0)
    A, B = P - pc, Q - qc
    sv = np.linalg.svd(A, compute_uv=False)
    if sv[1] < 1e-6 * max(sv[0], 1e-12) or sv[1] < 1e-4:
        raise ValueError("camera points are (nearly) collinear: the rotation about their line is undetermined")
    U, _, Vt = np.linalg.svd(A.T @ B)
    d = np.sign(np.linalg.det(Vt.T @ U.T))
    R = Vt.T @ np.diag([1.0, 1.0, d]) @ U.T
    t = qc - R @ pc
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    res = np.linalg.norm(P @ R.T + t - Q, axis=1)
    rms = float(np.sqrt(np.mean(res**2)))
    outliers = np.flatnonzero(res > max(outlier_factor * np.median(res), 1e-3))
    return T, rms, res, outliers


@dataclass
class Calibration:
    """Intrinsics and ``R_T_C`` of one camera, as ``calib.json`` stores them.

    Attributes
    ----------
    intrinsics : Intrinsics
    T_robot_camera : ndarray, shape (4, 4)
        ``R_T_C``: camera frame (OpenCV axes) to Baxter base frame, m.
    table_height : float
        z of the table top in the robot frame, m (for pixels without depth).
    rms : float
        Fit residual, m (NaN when not fitted).
    n_observations : int
    """

    intrinsics: Intrinsics
    T_robot_camera: np.ndarray
    table_height: float = -0.20
    rms: float = float("nan")
    n_observations: int = 0

    def setup(self) -> CameraSetup:
        return CameraSetup("calibrated", self.intrinsics, self.T_robot_camera, self.table_height, "baxter_base")

    def to_json(self, path) -> Path:
        data = {"intrinsics": self.intrinsics.to_dict(), "T_robot_camera": np.asarray(self.T_robot_camera).tolist(),
                "frame": "baxter_base", "table_height": self.table_height, "rms": self.rms,
                "n_observations": self.n_observations}
        write_text_atomic(path, json.dumps(data, indent=2))
        return Path(path)

    @classmethod
    def from_json(cls, path) -> "Calibration":
        """Read ``calib.json``.

        Raises
        ------
        InputError
            Unreadable, missing keys, a transform that is not 4x4 or not rigid.
        """
        path = Path(path)
        try:
            d = json.loads(path.read_text())
            T = np.asarray(d["T_robot_camera"], dtype=float)
            K = Intrinsics.from_dict(d["intrinsics"], path)
        except (OSError, ValueError, KeyError, TypeError) as err:
            raise InputError(path, f"not a calibration file ({err.__class__.__name__}: {err})") from None
        if T.shape != (4, 4):
            raise InputError(path, f"T_robot_camera must be 4x4, got {T.shape}")
        R = T[:3, :3]
        if np.abs(R @ R.T - np.eye(3)).max() > 1e-5 or np.linalg.det(R) < 0:
            raise InputError(path, "T_robot_camera's rotation is not a proper rotation")
        return cls(K, T, float(d.get("table_height", -0.20)), float(d.get("rms", np.nan)),
                   int(d.get("n_observations", 0)))


def depth_at(depth: np.ndarray, u, v, window: int = 5, max_window: int = 21) -> np.ndarray:
    """Depth (m) at pixels: the median of valid values in a window, widened over holes.

    Parameters
    ----------
    depth : ndarray, shape (H, W)
        Metres; 0, negative or non-finite values are holes.
    u, v : array_like, shape (N,)
        Pixel-corner coordinates.
    window, max_window : int
        Odd window sides, px; the window doubles until it finds valid depth.

    Returns
    -------
    z : ndarray, shape (N,)
        NaN where no valid depth was found (or the pixel is outside the image).
    """
    u = np.atleast_1d(np.asarray(u, dtype=float))
    v = np.atleast_1d(np.asarray(v, dtype=float))
    h, w = depth.shape
    valid = np.isfinite(depth) & (depth > 0)
    out = np.full(len(u), np.nan)
    inside = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    for k in np.flatnonzero(inside):  # a handful of labels per image; each a small window
        x, y = int(u[k]), int(v[k])
        r = window // 2
        while r <= max_window // 2:
            patch = depth[max(0, y - r) : y + r + 1, max(0, x - r) : x + r + 1]
            ok = valid[max(0, y - r) : y + r + 1, max(0, x - r) : x + r + 1]
            if ok.any():
                out[k] = float(np.median(patch[ok]))
                break
            r = 2 * r + 1
    return out


def pixel_ray_on_plane(setup: CameraSetup, u, v, z_plane) -> np.ndarray:
    """World points (N, 3) where pixel rays meet the horizontal plane ``z = z_plane`` (NaN if parallel or behind)."""
    ray = setup.intrinsics.deproject(u, v, 1.0) @ setup.T_world_camera[:3, :3].T  # directions, world frame
    origin = setup.T_world_camera[:3, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (np.asarray(z_plane, dtype=float) - origin[2]) / ray[..., 2]
    pts = origin + ray * s[..., None]
    pts[~(s > 0)] = np.nan
    return pts


def simulate_observations(setup: CameraSetup, n: int = 40, noise: float = 0.001, seed: int = 0):
    """``n`` camera <-> robot point pairs of a known set-up, the camera side noisy.

    Points lie in the 40 cm workspace in front of the camera, 0-10 cm above
    the table (objects of different heights, as the paper's ten objects).
    ``noise`` is the RMS 3-D error of a camera observation, m (isotropic
    Gaussian, ``noise / sqrt(3)`` per axis); the robot side comes from joint
    encoders and forward kinematics and is taken as exact.

    Returns
    -------
    p_camera, p_robot : ndarray, shape (n, 3)
    """
    rng = np.random.default_rng(seed)
    cx, cy = WORKSPACE["centre"]
    half = WORKSPACE["side"] / 2
    p_robot = np.column_stack([cx + rng.uniform(-half, half, n), cy + rng.uniform(-half, half, n),
                               setup.table_height + rng.uniform(0.0, 0.10, n)])
    Tcw = np.linalg.inv(setup.T_world_camera)
    p_camera = p_robot @ Tcw[:3, :3].T + Tcw[:3, 3]
    return p_camera + rng.normal(0, noise / np.sqrt(3), p_camera.shape), p_robot


_COLUMNS = ["cam_x", "cam_y", "cam_z", "robot_x", "robot_y", "robot_z"]


def write_observations(path, p_camera, p_robot) -> Path:
    """Write point pairs as CSV with columns cam_x, cam_y, cam_z, robot_x, robot_y, robot_z (m)."""
    rows = np.column_stack([p_camera, p_robot])
    text = ",".join(_COLUMNS) + "\n" + "".join(",".join(f"{v:.9g}" for v in r) + "\n" for r in rows)
    write_text_atomic(path, text)
    return Path(path)


def read_observations(path):
    """Read point pairs from CSV (see :func:`write_observations`).

    Raises
    ------
    InputError
        Missing columns or non-numeric values (the row is named).
    """
    path = Path(path)
    try:
        with path.open(newline="") as fh:
            reader = csv.DictReader(fh)
            missing = [c for c in _COLUMNS if c not in (reader.fieldnames or [])]
            if missing:
                raise InputError(path, f"missing columns {', '.join(missing)}")
            rows = []
            for k, r in enumerate(reader):
                try:
                    rows.append([float(r[c]) for c in _COLUMNS])
                except (TypeError, ValueError):
                    raise InputError(path, f"row {k + 2} is not numeric") from None
    except OSError as err:
        raise InputError(path, f"cannot read observations ({err.strerror or err})") from None
    a = np.array(rows, dtype=float).reshape(-1, 6)
    return a[:, :3], a[:, 3:]


def calibrate(p_camera, p_robot, intrinsics: Intrinsics = D435_640x480,
              table_height: float = WORKSPACE["table_height"]) -> tuple:
    """Fit ``R_T_C`` and bundle it with the intrinsics.

    Returns
    -------
    calibration : Calibration
    report : dict
        ``rms`` (m), ``max_residual`` (m), ``outliers`` (indices), ``n``.
    """
    T, rms, res, outliers = fit_rigid_transform(p_camera, p_robot)
    cal = Calibration(intrinsics, T, table_height, rms, len(res))
    return cal, {"rms": rms, "max_residual": float(res.max()), "outliers": outliers.tolist(), "n": len(res)}


def calibrate_camera(out, observations=None, *, intrinsics=None, simulate: bool = False, count: int = 40,
                     noise: float = 0.001, table_height: float | None = None, seed: int = 0) -> dict:
    """``pix2grasp calibrate``: fit ``R_T_C`` from point pairs (or simulated ones) and write ``calib.json``.

    Parameters
    ----------
    out : str or Path
        The ``calib.json`` to write.
    observations : str or Path, optional
        CSV ``cam_x,cam_y,cam_z,robot_x,robot_y,robot_z`` (m); required unless ``simulate``.
    intrinsics : str or Path, optional
        Intrinsics JSON (``fx, fy, cx, cy, width, height``); default a D435 at 640 x 480.
    simulate : bool
        Observe the ``anukul`` set-up ``count`` times with ``noise`` (m RMS) instead, and
        write them to ``<out stem>_observations.csv``.
    table_height : float, optional
        Table top z in the robot frame, m; default the set-up's (simulated) or the workspace's.
    seed : int

    Returns
    -------
    summary : dict
        ``rms``, ``max_residual`` (m), ``outliers``, ``n``, ``written``; with ``simulate``,
        ``observations`` (the CSV) and ``truth_position_error`` (m) / ``truth_rotation_error_deg``
        against the true camera pose.

    Raises
    ------
    ValueError
        Neither observations nor ``simulate``.
    """
    K = Intrinsics.from_dict(json.loads(Path(intrinsics).read_text()), intrinsics) if intrinsics else D435_640x480
    truth = None
    extra = {}
    if simulate:
        truth = camera_setup("anukul")
        K = truth.intrinsics
        p_cam, p_rob = simulate_observations(truth, count, noise, seed)
        extra["observations"] = str(write_observations(str(out).rsplit(".", 1)[0] + "_observations.csv", p_cam, p_rob))
        table_height = truth.table_height if table_height is None else table_height
    elif observations:
        p_cam, p_rob = read_observations(observations)
    else:
        raise ValueError("give OBSERVATIONS.csv or --simulate")
    cal, report = calibrate(p_cam, p_rob, K, WORKSPACE["table_height"] if table_height is None else table_height)
    cal.to_json(out)
    if truth is not None:
        dp, dr = pose_distance(cal.T_robot_camera, truth.T_world_camera)
        extra.update(truth_position_error=float(dp[0]), truth_rotation_error_deg=float(np.degrees(dr[0])))
    return {**report, **extra, "written": str(out)}
