"""Resolved-rate control along straight Cartesian paths, batched over N trajectories.

Each trajectory runs from its start configuration's tool pose through
optional via poses (the pre-grasp) to a goal pose. Every segment is a
straight line in position and a slerp in orientation, timed by a quintic
``s(t)`` (zero velocity and acceleration at both ends) at a nominal linear
and angular speed. At each control step ``dt`` the joint rates are

    theta_dot = J* (x_dot_desired + K e)

with ``J*`` the damped pseudo-inverse shared with inverse kinematics
(:func:`.ik.dls_solve`, the paper's eqs. 28-32) and ``e`` the pose error
(closed-loop correction); the redundant seventh degree of freedom moves
joints away from their limits in the null space, as in the IK. Rates are scaled down together when one would
pass its joint velocity limit, and joints are clamped at their position
limits (flagged). The record is ``(t, theta, theta_dot)`` as in the paper's
Tables 5 and 6.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .ik import check_poses, limit_gradient, dls_solve, pose_error, rotation_log
from .kinematics import BAXTER_LEFT, BAXTER_VELOCITY_LIMITS, DHArm, jacobian, joint_frames

__all__ = ["Trajectory", "resolved_rate", "BAXTER_VELOCITY_LIMITS"]



@dataclass
class Trajectory:
    """Recorded resolved-rate trajectories.

    Attributes
    ----------
    t : ndarray, shape (M,)
        Time stamps, s.
    q, qdot : ndarray, shape (N, M, 7)
        Joint angles (rad) and rates (rad/s) at each stamp.
    duration : ndarray, shape (N,)
        Planned duration of each path, s.
    tracking_error : ndarray, shape (N,)
        Largest position error against the planned path over the run, m.
    final_position_error, final_rotation_error : ndarray, shape (N,)
        Against the goal at the end, m and rad.
    joint_limit : ndarray of bool, shape (N,)
        A joint was clamped at a position limit.
    velocity_limited : ndarray of bool, shape (N,)
        Rates had to be scaled down to respect the velocity limits.
    singular : ndarray of bool, shape (N,)
        The manipulability fell below the threshold somewhere on the path.
    min_manipulability : ndarray, shape (N,)
    """

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    duration: np.ndarray
    tracking_error: np.ndarray
    final_position_error: np.ndarray
    final_rotation_error: np.ndarray
    joint_limit: np.ndarray
    velocity_limited: np.ndarray
    singular: np.ndarray
    min_manipulability: np.ndarray

    def table(self, i: int = 0):
        """The paper's Tables 5-6 for trajectory ``i``: rows ``t, theta_1..7, theta_dot_1..7``, shape (M, 15)."""
        return np.column_stack([self.t, self.q[i], self.qdot[i]])


def _quintic(tau):
    tau = np.clip(tau, 0.0, 1.0)
    s = tau**3 * (10 - 15 * tau + 6 * tau**2)
    ds = 30 * tau**2 * (1 - tau) ** 2
    return s, ds


def _axis_angle_to_matrix(v):
    angle = np.linalg.norm(v, axis=-1)
    axis = v / np.where(angle > 1e-12, angle, 1.0)[..., None]
    x, y, z = axis[..., 0], axis[..., 1], axis[..., 2]
    K = np.zeros(v.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 0] = -z, y, z
    K[..., 1, 2], K[..., 2, 0], K[..., 2, 1] = -x, -y, x
    s, c = np.sin(angle)[..., None, None], np.cos(angle)[..., None, None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def _via_poses(via) -> list[np.ndarray]:
    """Intermediate poses (N, K, 4, 4) or (N, 4, 4) as a list of K (N, 4, 4) arrays."""
    if via is None:
        return []
    v = np.asarray(via, dtype=np.float64)
    v = v[:, None] if v.ndim == 3 else v
    return [check_poses(v[:, k]) for k in range(v.shape[1])]


@dataclass(frozen=True)
class _Segments:
    """The straight-line, constant-axis segments between waypoints, each timed by a quintic.

    Attributes, per trajectory N and segment S: start positions ``p0`` (N, S, 3) and rotations
    ``R0`` (N, S, 3, 3), position increments ``dp`` (N, S, 3), rotation increments ``w``
    (N, S, 3, axis-angle in the segment's start frame), durations ``T`` and end times ``end`` (N, S), s.
    """

    p0: np.ndarray
    dp: np.ndarray
    R0: np.ndarray
    w: np.ndarray
    T: np.ndarray
    end: np.ndarray

    @classmethod
    def through(cls, waypoints, speed: float, angular_speed: float, dt: float) -> "_Segments":
        p0, dp, R0, w, T = [], [], [], [], []
        for a, b in zip(waypoints[:-1], waypoints[1:]):
            d = b[:, :3, 3] - a[:, :3, 3]
            r = rotation_log(a[:, :3, :3].transpose(0, 2, 1) @ b[:, :3, :3])
            dur = np.maximum(np.linalg.norm(d, axis=1) / speed, np.linalg.norm(r, axis=1) / angular_speed)
            p0.append(a[:, :3, 3]), dp.append(d), R0.append(a[:, :3, :3]), w.append(r)
            # A quintic peaks at 1.875x the mean speed; stretch the segment so the peak is the nominal one.
            T.append(np.maximum(1.875 * dur, dt))
        T = np.stack(T, axis=1)
        return cls(np.stack(p0, axis=1), np.stack(dp, axis=1), np.stack(R0, axis=1), np.stack(w, axis=1), T,
                   np.cumsum(T, axis=1))

    def at(self, tk: float, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Desired tool poses (len(a), 4, 4) and twists (len(a), 6) of trajectories ``a`` at time ``tk`` (eq. 28)."""
        seg = np.minimum((tk >= self.end[a]).sum(axis=1), self.T.shape[1] - 1)
        t0 = np.where(seg > 0, self.end[a, np.maximum(seg - 1, 0)], 0.0)
        Ts = self.T[a, seg]
        s, ds = _quintic((tk - t0) / Ts)
        ds = np.where(tk - t0 < Ts, ds / Ts, 0.0)
        p0, dp, R0, w = self.p0[a, seg], self.dp[a, seg], self.R0[a, seg], self.w[a, seg]
        T_des = np.zeros((len(a), 4, 4))
        T_des[:, :3, :3] = R0 @ _axis_angle_to_matrix(w * s[:, None])
        T_des[:, :3, 3] = p0 + dp * s[:, None]
        T_des[:, 3, 3] = 1.0
        twist = np.concatenate([dp * ds[:, None], np.einsum("nij,nj->ni", R0, w) * ds[:, None]], axis=1)
        return T_des, twist


def _within_velocity_limits(qdot: np.ndarray, vmax: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint rates (N, n) scaled down, whole rows at once, so that none passes its limit; and which were."""
    scale = np.max(np.abs(qdot) / vmax, axis=1)
    over = scale > 1.0
    qdot = qdot.copy()
    qdot[over] /= scale[over, None]
    return qdot, over


def resolved_rate(q0, T_goal, via=None, dt: float = 0.01, speed: float = 0.25, angular_speed: float = 1.0,
                  gain: float = 10.0, velocity_limits=None, manipulability_threshold: float = 2e-3, settle: float = 0.2,
                  null_gain: float = 1.0, arm: DHArm = BAXTER_LEFT) -> Trajectory:
    """Drive N arms from ``q0`` through ``via`` to ``T_goal`` by resolved-rate control.

    Parameters
    ----------
    q0 : array_like, shape (N, 7) or (7,)
        Start configurations, rad (broadcast over the targets).
    T_goal : array_like, shape (N, 4, 4) or (4, 4)
        Goal tool poses in DH frame 0, m.
    via : array_like, shape (N, K, 4, 4) or (N, 4, 4), optional
        Intermediate poses passed in order (e.g. the pre-grasp).
    dt : float
        Control period, s (the paper: about 10 ms).
    speed, angular_speed : float
        Nominal tool speeds, m/s and rad/s; a segment's duration is set by
        the slower of the two, and its peak speed is 1.875 times nominal.
    gain : float
        Closed-loop correction gain, 1/s.
    velocity_limits : array_like, shape (n,), optional
        rad/s; default the arm's (:attr:`DHArm.velocity_limits`).
    manipulability_threshold : float
        Below this ``sqrt(det(J J^T))`` a trajectory is flagged singular.
    settle : float
        Extra time at the goal for the loop to settle, s.
    null_gain : float
        Gain of the null-space motion away from the joint limits, 1/s (0: minimum-norm rates only).
    arm : DHArm

    Returns
    -------
    Trajectory

    Notes
    -----
    Longer than 80 lines by its documentation only: the code is one vectorised loop over
    iterations (or control periods), kept whole so that its state reads in one place.

    References
    ----------
    The paper's eqs. 28-32 and Tables 5-6; Whitney (1969), resolved motion rate control.

    Examples
    --------
    >>> from pix2grasp.robot_check.kinematics import NEUTRAL, forward_kinematics
    >>> T = forward_kinematics(NEUTRAL)
    >>> T[:, 1, 3] += 0.1  # 10 cm sideways
    >>> tr = resolved_rate(NEUTRAL, T)
    >>> bool(tr.final_position_error[0] < 1e-3)
    True
    >>> T[:, :3, 3] = forward_kinematics(NEUTRAL)[:, :3, 3] + [0.1, 0, 0]  # outwards: the arm stretches straight
    >>> tr = resolved_rate(NEUTRAL, T)
    >>> bool(tr.singular[0]), bool(tr.final_position_error[0] > 0.01)
    (True, True)
    """
    T_goal = check_poses(T_goal)
    n = len(T_goal)
    q = np.broadcast_to(np.asarray(q0, dtype=np.float64), (n, arm.n)).copy()
    if not np.isfinite(q).all():
        raise ValueError("start configurations must be finite")
    if dt <= 0 or speed <= 0 or angular_speed <= 0:
        raise ValueError("dt, speed and angular_speed must be positive")
    waypoints = [joint_frames(q, arm)[:, -1], *_via_poses(via), T_goal]

    segs = _Segments.through(waypoints, speed, angular_speed, dt)
    duration = segs.end[:, -1]
    steps = int(np.ceil((duration.max() + settle) / dt))
    t = np.arange(steps + 1) * dt
    lo, hi = arm.limits[:, 0], arm.limits[:, 1]
    vmax = np.asarray(arm.velocity_limits if velocity_limits is None else velocity_limits, dtype=np.float64)

    q_rec = np.empty((n, steps + 1, arm.n))
    qd_rec = np.zeros((n, steps + 1, arm.n))
    q_rec[:, 0] = q
    track = np.zeros(n)
    min_w = np.full(n, np.inf)
    hit_limit = np.zeros(n, dtype=bool)
    vel_limited = np.zeros(n, dtype=bool)
    end_time = duration + settle
    for k in range(steps + 1):
        tk = t[k]
        # Only trajectories still running; finished ones hold their last configuration at rest.
        a = np.flatnonzero(tk <= end_time + 1e-9)
        if len(a) == 0:
            q_rec[:, k:] = q[:, None]
            break
        T_des, twist = segs.at(tk, a)
        qa = q[a]
        frames = joint_frames(qa, arm)
        err = pose_error(T_des, frames[:, -1])
        track[a] = np.maximum(track[a], np.linalg.norm(err[:, :3], axis=1))
        if k == steps:
            break
        J = jacobian(qa, arm, frames)
        # Secondary task in the null space: keep joints away from their limits (no effect on the tool).
        g = null_gain * limit_gradient(qa, arm.limits) if null_gain else None
        qdot, wm = dls_solve(J, twist + gain * err, null_gradient=g, w_threshold=manipulability_threshold)
        min_w[a] = np.minimum(min_w[a], wm)
        qdot, over = _within_velocity_limits(qdot, vmax)
        vel_limited[a[over]] = True
        q_next = qa + qdot * dt
        clamped = np.clip(q_next, lo, hi)
        hit_limit[a[np.any(clamped != q_next, axis=1)]] = True
        qd_rec[a, k] = (clamped - qa) / dt
        q[a] = clamped
        q_rec[:, k + 1] = q
    final = pose_error(T_goal, joint_frames(q, arm)[:, -1])
    return Trajectory(t=t, q=q_rec, qdot=qd_rec, duration=duration, tracking_error=track,
                      final_position_error=np.linalg.norm(final[:, :3], axis=1),
                      final_rotation_error=np.linalg.norm(final[:, 3:], axis=1), joint_limit=hit_limit,
                      velocity_limited=vel_limited, singular=min_w < manipulability_threshold, min_manipulability=min_w)
