"""Baxter kinematics (the paper's DH model), Newton-Raphson IK with the pseudo-inverse,
resolved-rate control, the pybullet Baxter, and feasibility checks.

Public API::

    forward_kinematics(q) -> (N, 4, 4)        tool poses in DH frame 0, metres (tool = L6)
    jacobian(q) -> (N, 6, 7)
    inverse_kinematics(T, q0=None) -> IKResult (.q .success .iterations .position_error .rotation_error)
    resolved_rate(q0, T_goal, dt=0.01, via=None) -> Trajectory (.t .q .qdot and flags)
"""

from .ik import IKResult, dls_solve, inverse_kinematics, manipulability, pose_error, sigma_min
from .kinematics import (
    BAXTER_LEFT,
    GRIPPER_TOOL_LENGTH,
    MOUNT_TO_DH0,
    NEUTRAL,
    T_BASE_DH0,
    DHArm,
    forward_kinematics,
    jacobian,
    joint_frames,
)
from .rrc import Trajectory, resolved_rate

__all__ = [n for n in dir() if not n.startswith("_")]
