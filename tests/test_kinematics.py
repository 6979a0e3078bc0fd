import re

import numpy as np
import pytest

from pix2grasp.robot_check import (BAXTER_LEFT, GRIPPER_TOOL_LENGTH, NEUTRAL, forward_kinematics, inverse_kinematics,
                                   jacobian, resolved_rate)
from pix2grasp.robot_check.kinematics import PAPER_LENGTHS
from pix2grasp.robot_check.simulator import BaxterSim, baxter_urdf_path

ARM = BAXTER_LEFT


def _urdf_joint_origins():
    text = baxter_urdf_path().read_text()
    out = {}
    for name, xyz in re.findall(r'<joint name="(left_[a-z0-9_]+)"[^>]*>\s*<origin rpy="[^"]*" xyz="([^"]*)"', text):
        out[name] = np.array([float(v) for v in xyz.split()])
    return out


def test_known_differences_from_the_urdf_are_pinned():
    o = _urdf_joint_origins()
    l2_urdf = o["left_e1"][2] + o["left_e0"][0]
    assert l2_urdf == pytest.approx(0.36442)
    assert l2_urdf - PAPER_LENGTHS["L2"] == pytest.approx(0.00007)
    gripper = o["left_hand_joint"][2] + o["left_w2"][0] + 0.025 + 0.1327
    assert GRIPPER_TOOL_LENGTH == pytest.approx(gripper)
    assert GRIPPER_TOOL_LENGTH - PAPER_LENGTHS["L6"] == pytest.approx(0.018925)
    # S0: URDF +-97.5 deg is stricter than the paper's upper... and the paper's 51 deg is stricter above.
    assert np.degrees(ARM.limits[0]) == pytest.approx([-97.5, 51.0], abs=1e-3)
    assert np.degrees(ARM.limits[2]) == pytest.approx([-173, 173])


def test_fk_matches_the_urdf_in_pybullet():
    arm = ARM.with_tool(GRIPPER_TOOL_LENGTH)
    q = np.random.default_rng(0).uniform(arm.limits[:, 0], arm.limits[:, 1], (1000, 7))
    dh = forward_kinematics(q, arm)
    with BaxterSim() as sim:
        pb = np.stack([sim.gripper_pose_dh(x) for x in q])
    pos_err = np.linalg.norm(pb[:, :3, 3] - dh[:, :3, 3], axis=1)
    assert pos_err.max() <= 1e-4  # 0.1 mm, with the paper's L2 (0.07 mm short)
    assert pos_err.max() > 1e-5  # ...and the L2 difference is really there
    assert np.abs(pb[:, :3, :3] - dh[:, :3, :3]).max() < 1e-6


def test_jacobian_matches_finite_differences():
    q = np.random.default_rng(1).uniform(ARM.limits[:, 0], ARM.limits[:, 1], (20, 7))
    J = jacobian(q)
    h = 1e-6
    T = forward_kinematics(q)
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = h
        Tp = forward_kinematics(q + dq)
        dp = (Tp[:, :3, 3] - T[:, :3, 3]) / h
        dR = (Tp[:, :3, :3] - T[:, :3, :3]) / h @ T[:, :3, :3].transpose(0, 2, 1)  # skew(omega)
        omega = np.stack([dR[:, 2, 1], dR[:, 0, 2], dR[:, 1, 0]], axis=1)
        np.testing.assert_allclose(J[:, :3, i], dp, atol=1e-5)
        np.testing.assert_allclose(J[:, 3:, i], omega, atol=1e-5)


def test_ik_reaches_reachable_targets_inside_the_limits():
    q = np.random.default_rng(2).uniform(ARM.limits[:, 0], ARM.limits[:, 1], (300, 7))
    r = inverse_kinematics(forward_kinematics(q))
    assert r.success.mean() >= 0.99
    assert ARM.within_limits(r.q).all()
    assert (r.position_error[r.success] < 1e-3).all() and (r.rotation_error[r.success] < np.radians(0.5)).all()
    T_back = forward_kinematics(r.q[r.success])
    np.testing.assert_allclose(T_back[:, :3, 3], forward_kinematics(q)[r.success, :3, 3], atol=1e-3)


def test_ik_unreachable_is_reported_not_raised():
    T = forward_kinematics(NEUTRAL)
    T[:, 0, 3] += 2.0  # two metres beyond the arm's reach
    r = inverse_kinematics(T)
    assert not r.success[0] and r.reason[0] == "unreachable"
    assert ARM.within_limits(r.q).all()


def test_ik_bad_input():
    with pytest.raises(ValueError, match="shape"):
        inverse_kinematics(np.eye(3))
    T = np.eye(4)
    T[0, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        inverse_kinematics(T)
    T = np.eye(4)
    T[0, 1] = 0.5
    with pytest.raises(ValueError, match="orthonormal"):
        inverse_kinematics(T)


def test_rrc_tracks_a_straight_10cm_path():
    T = forward_kinematics(NEUTRAL)
    T[:, :3, 3] += [-0.06, 0.05, -0.06]
    tr = resolved_rate(NEUTRAL, T, dt=0.01)
    path = np.linalg.norm(T[0, :3, 3] - forward_kinematics(NEUTRAL)[0, :3, 3])
    assert path == pytest.approx(0.0985, abs=1e-3)
    assert tr.tracking_error[0] < 1e-3
    assert tr.final_position_error[0] < 1e-4
    assert not tr.singular[0] and not tr.joint_limit[0]
    assert tr.q.shape == (1, len(tr.t), 7) and tr.t[1] == pytest.approx(0.01)
    # The recorded rates integrate to the recorded angles.
    np.testing.assert_allclose(tr.q[0, 1:], tr.q[0, :-1] + tr.qdot[0, :-1] * 0.01, atol=1e-12)


def test_rrc_through_a_singularity_is_flagged_not_exploding():
    q0 = np.array([0, 0, 0, 0.3, 0, 0.3, 0.0])
    T = forward_kinematics(q0)
    T[:, :3, 3] += 0.4 * T[:, :3, 2]  # along the tool axis, out past full stretch
    tr = resolved_rate(q0, T)
    assert tr.singular[0]
    assert np.abs(tr.qdot).max() <= 4.0 + 1e-9  # the velocity limits hold
    assert np.isfinite(tr.q).all()


def test_base_to_dh0_matches_pybullet():
    from pix2grasp.robot_check import T_BASE_DH0

    with BaxterSim() as sim:
        np.testing.assert_allclose(sim.T_world_dh0, T_BASE_DH0, atol=1e-6)
