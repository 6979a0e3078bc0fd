"""Baxter left-arm kinematics from the paper's modified (Craig) DH model, batched over configurations.

The arm is data (:class:`DHArm`): the paper's Table 2 (DH parameters),
Table 3 (link lengths L0..L6) and Table 1 (joint limits), intersected with
the limits of the Baxter URDF shipped by ``example-robot-data`` (the
stricter one wins). Known differences from that URDF, pinned by tests:

* L2 is 364.42 mm in the URDF (0.26242 + 0.102 m); the paper says 364.35;
* the paper's tool length L6 = 368.30 mm is 18.925 mm short of the URDF's
  ``left_gripper`` frame (DH frame 7 + 0.387225 m along z7);
* the URDF limits S0 to +-97.5 deg (paper -141..51 deg), E0 to +-175 deg
  (paper +-173), E1 to -2.86..150 deg (paper -3..150).

Joint order S0 S1 E0 E1 W0 W1 W2, radians; lengths in metres; poses are
4x4 homogeneous transforms of the tool in DH frame 0, which sits at
``left_arm_mount`` + (0.055695, 0, 0.281388) m with no rotation.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

__all__ = [
    "DHArm",
    "BAXTER_LEFT",
    "PAPER_LIMITS_DEG",
    "URDF_LIMITS_RAD",
    "NEUTRAL",
    "BAXTER_VELOCITY_LIMITS",
    "JOINT_NAMES",
    "GRIPPER_TOOL_LENGTH",
    "MOUNT_TO_DH0",
    "T_BASE_DH0",
    "forward_kinematics",
    "joint_frames",
    "jacobian",
]

JOINT_NAMES = ("left_s0", "left_s1", "left_e0", "left_e1", "left_w0", "left_w1", "left_w2")

#: The paper's Table 3, metres.
PAPER_LENGTHS = {"L0": 0.27035, "L1": 0.069, "L2": 0.36435, "L3": 0.069, "L4": 0.37429, "L5": 0.010, "L6": 0.36830}
#: The paper's Table 1 (min, max), degrees.
PAPER_LIMITS_DEG = np.array([[-141, 51], [-123, 60], [-173, 173], [-3, 150], [-175, 175], [-90, 120], [-175, 175]],
                            dtype=float)
#: ``baxter.urdf`` of example-robot-data (lower, upper), radians.
URDF_LIMITS_RAD = np.array([[-1.70167993878, 1.70167993878], [-2.147, 1.047], [-3.05417993878, 3.05417993878],
                            [-0.05, 2.618], [-3.059, 3.059], [-1.57079632679, 2.094], [-3.059, 3.059]])
#: Baxter's neutral pose, the default initial guess.
NEUTRAL = np.array([0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0])
#: Joint velocity limits of the Baxter URDF, rad/s (S0 S1 E0 E1: 1.5; W0 W1 W2: 4.0).
BAXTER_VELOCITY_LIMITS = np.array([1.5, 1.5, 1.5, 1.5, 4.0, 4.0, 4.0])
#: ``left_gripper`` of the URDF (electric gripper tip) from DH frame 7, metres.
GRIPPER_TOOL_LENGTH = 0.387225
#: DH frame 0 in the URDF's ``left_arm_mount`` frame (a pure translation), metres.
MOUNT_TO_DH0 = np.array([0.055695, 0.0, 0.281388])
#: ``left_arm_mount`` in the URDF's ``base`` frame (joint ``left_torso_arm_mount``; ``base -> torso`` is the identity).
BASE_TO_MOUNT_XYZ = np.array([0.024645, 0.219645, 0.118588])
BASE_TO_MOUNT_YAW = 0.7854


def _base_to_dh0() -> np.ndarray:
    c, s = np.cos(BASE_TO_MOUNT_YAW), np.sin(BASE_TO_MOUNT_YAW)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = BASE_TO_MOUNT_XYZ + T[:3, :3] @ MOUNT_TO_DH0
    return T


#: DH frame 0 in the Baxter base frame (the robot frame of the calibration and the scenes), 4x4.
T_BASE_DH0 = _base_to_dh0()


@dataclass(frozen=True)
class DHArm:
    """A serial arm in modified DH form: ``T_i = Rx(alpha) Tx(a) Rz(theta + offset) Tz(d)``.

    Attributes
    ----------
    alpha, a, d, offset : ndarray, shape (n,)
        ``alpha_{i-1}`` (rad), ``a_{i-1}`` (m), ``d_i`` (m) and the constant
        added to joint ``i``'s variable (rad).
    limits : ndarray, shape (n, 2)
        Joint (lower, upper), rad.
    tool : float
        Tool point along the last z axis, m.
    names : tuple of str, length n
        Joint names (the URDF's).
    velocity_limits : ndarray, shape (n,)
        Joint speed limits, rad/s (infinite when not given).
    neutral : ndarray, shape (n,)
        The rest pose, rad: the initial guess of IK and the start of resolved-rate control
        (zeros when not given).

    References
    ----------
    The paper's Tables 1-3; Craig, *Introduction to Robotics*, modified DH.
    """

    alpha: np.ndarray
    a: np.ndarray
    d: np.ndarray
    offset: np.ndarray
    limits: np.ndarray
    tool: float
    names: tuple = field(default=JOINT_NAMES)
    velocity_limits: np.ndarray | None = None
    neutral: np.ndarray | None = None

    def __post_init__(self):
        if self.velocity_limits is None:
            object.__setattr__(self, "velocity_limits", np.full(self.n, np.inf))
        if self.neutral is None:
            object.__setattr__(self, "neutral", np.zeros(self.n))

    @property
    def n(self) -> int:
        return len(self.alpha)

    @property
    def short_names(self) -> list[str]:
        """Joint names less the arm's prefix, upper case (``left_s0 -> S0``), for plots and tables."""
        return [name.rsplit("_", 1)[-1].upper() for name in self.names]

    def with_tool(self, tool: float) -> "DHArm":
        """The same arm with another tool length (m)."""
        return replace(self, tool=float(tool))

    def within_limits(self, q, tol: float = 1e-9) -> np.ndarray:
        """(N,) bool: every joint inside its limits."""
        q = np.atleast_2d(q)
        return np.all((q >= self.limits[:, 0] - tol) & (q <= self.limits[:, 1] + tol), axis=-1)


def _baxter_left(lengths=PAPER_LENGTHS) -> DHArm:
    L = lengths
    h = np.pi / 2
    limits = np.column_stack([
        np.maximum(np.radians(PAPER_LIMITS_DEG[:, 0]), URDF_LIMITS_RAD[:, 0]),
        np.minimum(np.radians(PAPER_LIMITS_DEG[:, 1]), URDF_LIMITS_RAD[:, 1]),
    ])
    return DHArm(
        alpha=np.array([0, -h, h, -h, h, -h, h]),
        a=np.array([0, L["L1"], 0, L["L3"], 0, L["L5"], 0]),
        d=np.array([0, 0, L["L2"], 0, L["L4"], 0, 0]),
        offset=np.array([0, h, 0, 0, 0, 0, 0]),
        limits=limits,
        tool=L["L6"],
        velocity_limits=BAXTER_VELOCITY_LIMITS,
        neutral=NEUTRAL,
    )


#: The paper's Baxter left arm, tool = L6, limits = paper and URDF intersected.
BAXTER_LEFT = _baxter_left()


def _check_q(q, arm: DHArm) -> np.ndarray:
    q = np.asarray(q, dtype=np.float64)
    if q.ndim == 1:
        q = q[None]
    if q.ndim != 2 or q.shape[1] != arm.n:
        raise ValueError(f"joint angles must have shape (N, {arm.n}), got {q.shape}")
    if not np.isfinite(q).all():
        raise ValueError("joint angles must be finite")
    return q


def joint_frames(q, arm: DHArm = BAXTER_LEFT) -> np.ndarray:
    """Frames 1..n and the tool, in DH frame 0.

    Parameters
    ----------
    q : array_like, shape (N, n)
        Joint angles, rad.
    arm : DHArm

    Returns
    -------
    frames : ndarray, shape (N, n + 1, 4, 4)
        ``frames[:, i]`` is DH frame ``i + 1``; the last one is the tool.
    """
    q = _check_q(q, arm)
    n = len(q)
    th = q + arm.offset
    ct, st = np.cos(th), np.sin(th)
    ca, sa = np.cos(arm.alpha), np.sin(arm.alpha)
    local = np.zeros((n, arm.n, 4, 4))
    local[..., 0, 0] = ct
    local[..., 0, 1] = -st
    local[..., 0, 3] = arm.a
    local[..., 1, 0] = st * ca
    local[..., 1, 1] = ct * ca
    local[..., 1, 2] = -sa
    local[..., 1, 3] = -sa * arm.d
    local[..., 2, 0] = st * sa
    local[..., 2, 1] = ct * sa
    local[..., 2, 2] = ca
    local[..., 2, 3] = ca * arm.d
    local[..., 3, 3] = 1.0
    frames = np.empty((n, arm.n + 1, 4, 4))
    frames[:, 0] = local[:, 0]
    for i in range(1, arm.n):  # a chain of 7 products, each batched over N
        frames[:, i] = frames[:, i - 1] @ local[:, i]
    frames[:, -1] = frames[:, -2]
    frames[:, -1, :3, 3] += frames[:, -2, :3, 2] * arm.tool
    return frames


def forward_kinematics(q, arm: DHArm = BAXTER_LEFT) -> np.ndarray:
    """Tool poses for N configurations.

    Parameters
    ----------
    q : array_like, shape (N, 7) or (7,)
        Joint angles S0..W2, rad.
    arm : DHArm
        Default: the paper's left arm with tool L6; use
        ``BAXTER_LEFT.with_tool(GRIPPER_TOOL_LENGTH)`` for the URDF's ``left_gripper``.

    Returns
    -------
    T : ndarray, shape (N, 4, 4)
        Tool poses in DH frame 0, metres.

    References
    ----------
    The paper's Table 2 and eq. 19.

    Examples
    --------
    >>> forward_kinematics(NEUTRAL).shape
    (1, 4, 4)
    """
    return joint_frames(q, arm)[:, -1]


def jacobian(q, arm: DHArm = BAXTER_LEFT, frames: np.ndarray | None = None) -> np.ndarray:
    """Geometric Jacobian of the tool point in DH frame 0.

    Parameters
    ----------
    q : array_like, shape (N, 7)
    arm : DHArm
    frames : ndarray, shape (N, 8, 4, 4), optional
        :func:`joint_frames` of ``q``, when already computed.

    Returns
    -------
    J : ndarray, shape (N, 6, 7)
        Rows: linear velocity (m/s) then angular velocity (rad/s) per joint
        rate; ``J[:, :3, i] = z_i x (p_tool - p_i)``, ``J[:, 3:, i] = z_i``.

    References
    ----------
    The paper's eqs. 28-32 (the ``J`` of resolved-rate control and of N-R).
    """
    if frames is None:
        frames = joint_frames(q, arm)
    z = frames[:, :-1, :3, 2]  # (N, 7, 3) joint axes
    p = frames[:, :-1, :3, 3]
    tool = frames[:, -1, None, :3, 3]
    jv = np.cross(z, tool - p)
    return np.concatenate([jv, z], axis=2).transpose(0, 2, 1)
