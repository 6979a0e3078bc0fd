"""Can the Baxter left arm execute a label? Image grasp -> robot pose -> IK and resolved-rate control.

Per label (the paper's eq. 2 and its Anukul experiment, batched):

1. **Robot pose.** The label's centre is deprojected with the depth image
   (median over a small window, holes widened; eqs. 11-13) or, without
   depth, by meeting the pixel ray with the table plane; ``R_T_C`` takes it
   to the Baxter base frame. The jaws close ``grasp_depth`` below the
   surface seen there, but never lower than ``table_clearance`` above the
   table. The approach is top-down (gripper z against the table normal);
   the closing axis is the image ``theta`` direction carried onto the table
   plane; the pre-grasp is ``pregrasp_height`` above the grasp. The opening
   ``w`` is converted to metres on that plane.
2. **Inverse kinematics** to the pre-grasp (from neutral) and to the grasp
   (from the pre-grasp solution), with the gripper tip (``left_gripper``) as
   the tool. The jaws are symmetric, so a failed target is retried with the
   closing axis reversed.
3. **Resolved-rate control** from neutral through the pre-grasp to the
   grasp, with the same damped pseudo-inverse.
4. With ``replay``, the trajectory is played on the pybullet Baxter with a
   table: collisions with the table and self-collisions, and FK agreement.

Reasons, first that applies: ``out_of_view``, ``no_depth``, ``too_wide``,
``unreachable``, ``joint_limit``, ``singular``, ``collision``, else ``ok``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..calibration.camera import Calibration, depth_at, pixel_ray_on_plane
from ..datasets.gripper import BAXTER_GRIPPER, Gripper
from .ik import inverse_kinematics
from .kinematics import BAXTER_LEFT, GRIPPER_TOOL_LENGTH, T_BASE_DH0, DHArm
from .rrc import resolved_rate

__all__ = ["GraspTargets", "grasp_targets", "FeasibilityResult", "check_feasibility", "REASONS", "BAXTER_LEFT_GRIPPER"]

REASONS = ("ok", "out_of_view", "no_depth", "too_wide", "unreachable", "joint_limit", "singular", "collision")


@dataclass
class GraspTargets:
    """Robot-frame grasps of N labels.

    Attributes
    ----------
    T_grasp, T_pregrasp : ndarray, shape (N, 4, 4)
        Gripper-tip poses in the Baxter base frame, m.
    opening : ndarray, shape (N,)
        Gripper opening, m.
    reason : ndarray of str, shape (N,)
        ``ok`` or why no target could be made (``out_of_view``, ``no_depth``, ``too_wide``).
    """

    T_grasp: np.ndarray
    T_pregrasp: np.ndarray
    opening: np.ndarray
    reason: np.ndarray


def grasp_targets(params, calibration: Calibration, depth: np.ndarray | None = None,
                  gripper: Gripper = BAXTER_GRIPPER, grasp_depth: float = 0.02, table_clearance: float = 0.01, pregrasp_height: float = 0.10,
                  image_size=None) -> GraspTargets:
    """Robot-frame grasp and pre-grasp poses of image labels.

    Parameters
    ----------
    params : array_like, shape (N, 5)
        ``x, y, theta, h, w`` in image pixels.
    calibration : Calibration
    depth : ndarray, shape (H, W), optional
        Depth along the optical axis, m. Without it the table plane is used.
    gripper : Gripper
        A label wider than its ``max_opening`` is ``too_wide``.
    grasp_depth, table_clearance, pregrasp_height : float
        m.
    image_size : (width, height), optional
        Default the intrinsics' size.

    Returns
    -------
    GraspTargets

    References
    ----------
    The paper's eq. 2 (``g_R = R_T_C C_T_I g_I``) and eqs. 11-18.
    """
    p = np.asarray(params, dtype=np.float64).reshape(-1, 5)
    n = len(p)
    setup = calibration.setup()
    K = calibration.intrinsics
    W, H = image_size if image_size is not None else (K.width, K.height)
    reason = np.full(n, "ok", dtype=object)
    inside = (p[:, 0] >= 0) & (p[:, 0] < W) & (p[:, 1] >= 0) & (p[:, 1] < H) & np.isfinite(p).all(axis=1)
    reason[~inside] = "out_of_view"
    z_table = calibration.table_height
    if depth is not None:
        z_cam = depth_at(depth, p[:, 0], p[:, 1])
        surface = setup.pixels_to_world(p[:, 0], p[:, 1], np.nan_to_num(z_cam, nan=1.0))
        reason[(reason == "ok") & ~np.isfinite(z_cam)] = "no_depth"
        z_grasp = np.maximum(surface[:, 2] - grasp_depth, z_table + table_clearance)
    else:
        z_grasp = np.full(n, z_table + table_clearance + grasp_depth)
    # Centre and closing direction on the horizontal plane of the grasp.
    u = np.column_stack([np.cos(p[:, 2]), np.sin(p[:, 2])])
    half = (p[:, 4] / 2)[:, None] * u
    c = pixel_ray_on_plane(setup, p[:, 0], p[:, 1], z_grasp)
    a = pixel_ray_on_plane(setup, p[:, 0] - half[:, 0], p[:, 1] - half[:, 1], z_grasp)
    b = pixel_ray_on_plane(setup, p[:, 0] + half[:, 0], p[:, 1] + half[:, 1], z_grasp)
    opening = np.linalg.norm(b - a, axis=1)
    bad = ~np.isfinite(c).all(axis=1) | ~np.isfinite(opening)
    reason[(reason == "ok") & bad] = "out_of_view"
    reason[(reason == "ok") & (opening > gripper.max_opening)] = "too_wide"
    y = np.nan_to_num(b - a)
    y[:, 2] = 0.0
    norm = np.linalg.norm(y, axis=1, keepdims=True)
    y = np.where(norm > 1e-9, y / np.maximum(norm, 1e-12), [0.0, 1.0, 0.0])
    z = np.tile([0.0, 0.0, -1.0], (n, 1))
    x = np.cross(y, z)
    # Of the two equivalent closing directions, take the one whose gripper x points away from the robot.
    flip = np.sum(x[:, :2] * np.nan_to_num(c[:, :2]), axis=1) < 0
    x[flip], y[flip] = -x[flip], -y[flip]
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, 0], T[:, :3, 1], T[:, :3, 2], T[:, :3, 3] = x, y, z, np.nan_to_num(c)
    Tp = T.copy()
    Tp[:, 2, 3] += pregrasp_height
    return GraspTargets(T, Tp, opening, reason.astype(str))


@dataclass
class FeasibilityResult:
    """Per-label outcome of :func:`check_feasibility` (arrays of length N, plus one trajectory record)."""

    feasible: np.ndarray
    reason: np.ndarray
    position_error: np.ndarray
    rotation_error: np.ndarray
    iterations: np.ndarray
    min_manipulability: np.ndarray
    tracking_error: np.ndarray
    duration: np.ndarray
    q_grasp: np.ndarray
    q_pregrasp: np.ndarray
    opening: np.ndarray
    grasp_position: np.ndarray
    collision: np.ndarray
    fk_error: np.ndarray
    trajectory: object = None  # the Trajectory of the labels that reached RRC (for plots)
    trajectory_rows: np.ndarray | None = None


def _subset(result, mask):
    """The rows ``mask`` of an IKResult."""
    from dataclasses import fields, replace

    return replace(result, **{f.name: getattr(result, f.name)[mask] for f in fields(result)})


def _flip_closing(T):
    F = T.copy()
    F[:, :3, 0] *= -1
    F[:, :3, 1] *= -1
    return F


#: The Baxter left arm with the electric gripper: the paper's DH model, tool point at the URDF's ``left_gripper``.
BAXTER_LEFT_GRIPPER = BAXTER_LEFT.with_tool(GRIPPER_TOOL_LENGTH)


def check_feasibility(targets: GraspTargets, dt: float = 0.01, speed: float = 0.5, angular_speed: float = 2.0,
                      replay: bool = False, table_height: float | None = None, seed: int = 0,
                      arm: DHArm = BAXTER_LEFT_GRIPPER) -> FeasibilityResult:
    """IK to pre-grasp and grasp, resolved-rate control through both, optional pybullet replay.

    Parameters
    ----------
    targets : GraspTargets
    dt : float
        Control period, s.
    speed, angular_speed : float
        Nominal tool speeds, m/s and rad/s (the joint velocity limits still bind).
    replay : bool
        Play each trajectory on the pybullet Baxter (slower): collisions, FK agreement.
    table_height : float, optional
        Table top in the base frame for the replay's collision box.
    seed : int
        Seed of the IK restarts.
    arm : DHArm
        The arm, as data: DH table, limits, velocity limits, rest pose and tool. The
        pybullet replay is of the Baxter URDF, so ``replay`` needs a Baxter arm.

    Returns
    -------
    FeasibilityResult
    """
    n = len(targets.reason)
    to_dh0 = np.linalg.inv(T_BASE_DH0)
    Tg = to_dh0 @ targets.T_grasp
    Tp = to_dh0 @ targets.T_pregrasp
    ik = _solve_grasps(Tg, Tp, targets.reason.astype(object).copy(), arm, seed)
    reason = ik["reason"]
    reached = np.flatnonzero(reason == "ok")
    min_w, track, duration = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
    traj = None
    if len(reached):
        traj = resolved_rate(arm.neutral, Tg[reached], via=Tp[reached], dt=dt, speed=speed, angular_speed=angular_speed,
                             arm=arm)
        min_w[reached] = traj.min_manipulability
        track[reached] = traj.tracking_error
        duration[reached] = traj.duration
        bad_track = traj.final_position_error > 2e-3
        reason[reached[traj.joint_limit]] = "joint_limit"
        reason[reached[~traj.joint_limit & (traj.singular | bad_track)]] = "singular"
    collision = np.zeros(n, dtype=bool)
    fk_err = np.full(n, np.nan)
    if replay and traj is not None:
        z = table_height if table_height is not None else float(np.nanmin(targets.T_grasp[:, 2, 3])) - 0.02
        collision[reached], fk_err[reached] = _replay(traj, Tg[reached], (to_dh0 @ np.array([0.0, 0.0, z, 1.0]))[2])
        reason[reached[collision[reached] & (reason[reached] == "ok")]] = "collision"
    return FeasibilityResult(
        feasible=reason == "ok", reason=reason.astype(str), position_error=ik["position_error"],
        rotation_error=ik["rotation_error"], iterations=ik["iterations"], min_manipulability=min_w, tracking_error=track,
        duration=duration, q_grasp=ik["q_grasp"], q_pregrasp=ik["q_pregrasp"], opening=targets.opening,
        grasp_position=targets.T_grasp[:, :3, 3], collision=collision, fk_error=fk_err, trajectory=traj,
        trajectory_rows=reached)


def _solve_grasps(Tg: np.ndarray, Tp: np.ndarray, reason: np.ndarray, arm: DHArm, seed: int) -> dict:
    """IK to the pre-grasps from the rest pose, then to the grasps from those, where ``reason`` is ``ok``.

    The jaws are symmetric: a target that failed, or whose solution sits near a joint limit (the
    wrist roll, mostly), is tried with the closing axis reversed, and the better answer kept;
    ``Tg`` and ``Tp`` (N, 4, 4), DH frame 0, are updated in place to the poses kept.

    Returns
    -------
    dict
        ``q_grasp``, ``q_pregrasp`` (N, n), ``position_error``, ``rotation_error``, ``iterations`` and
        ``reason`` (``unreachable`` where IK failed).
    """
    n = len(reason)
    live = np.flatnonzero(reason == "ok")
    out = {"q_grasp": np.full((n, arm.n), np.nan), "q_pregrasp": np.full((n, arm.n), np.nan),
           "position_error": np.full(n, np.nan), "rotation_error": np.full(n, np.nan),
           "iterations": np.zeros(n, dtype=int), "reason": reason}
    lo, hi = arm.limits[:, 0], arm.limits[:, 1]

    def solve(idx):
        r1 = inverse_kinematics(Tp[idx], arm.neutral, arm=arm, seed=seed)
        r2 = inverse_kinematics(Tg[idx], r1.q, arm=arm, seed=seed + 1)
        margin = np.minimum(np.minimum(r1.q - lo, hi - r1.q).min(axis=1), np.minimum(r2.q - lo, hi - r2.q).min(axis=1))
        return r1, r2, r1.success & r2.success, margin

    def store(idx, r1, r2, ok):
        out["q_pregrasp"][idx], out["q_grasp"][idx] = r1.q, r2.q
        out["position_error"][idx] = np.maximum(r1.position_error, r2.position_error)
        out["rotation_error"][idx] = np.maximum(r1.rotation_error, r2.rotation_error)
        out["iterations"][idx] += r1.iterations + r2.iterations
        reason[idx] = np.where(ok, "ok", "unreachable")

    if not len(live):
        return out
    r1, r2, ok, margin = solve(live)
    store(live, r1, r2, ok)
    again = live[~ok | (margin < np.radians(20))]
    if len(again):
        old_g, old_p = Tg[again].copy(), Tp[again].copy()
        Tg[again], Tp[again] = _flip_closing(Tg[again]), _flip_closing(Tp[again])
        f1, f2, fok, fmargin = solve(again)
        prev_ok = reason[again] == "ok"
        prev_margin = margin[np.searchsorted(live, again)]
        better = fok & (~prev_ok | (fmargin > prev_margin))
        store(again[better], *(_subset(x, better) for x in (f1, f2)), fok[better])
        keep = again[~better]
        Tg[keep], Tp[keep] = old_g[~better], old_p[~better]
    return out


def _replay(traj, Tg: np.ndarray, table_z: float) -> tuple[np.ndarray, np.ndarray]:
    """Play each trajectory on the pybullet Baxter over a table at ``table_z`` (DH frame 0) under the grasps.

    Returns whether each collided (with the table or itself) and its FK disagreement with the URDF, m.
    """
    from .simulator import BaxterSim

    collision, fk_err = np.zeros(len(Tg), dtype=bool), np.full(len(Tg), np.nan)
    centre = Tg[:, :2, 3].mean(axis=0)
    with BaxterSim(table_height=table_z, table_centre=tuple(centre)) as sim:
        for k in range(len(Tg)):
            r = sim.replay(traj.q[k])
            collision[k] = r.collision_table or r.self_collision
            fk_err[k] = r.fk_error
    return collision, fk_err
