import json

import numpy as np
import pyarrow.parquet as pq
import pytest
from peer_layout import assert_cornell_tree

from pix2grasp.calibration import Calibration, calibrate, depth_at, fit_rigid_transform, simulate_observations
from pix2grasp.datasets.cameras import camera_setup
from pix2grasp.datasets.poses import pose_distance
from pix2grasp.datasets.problems import InputError
from pix2grasp.robot_check.feasibility import check_feasibility, grasp_targets


def _pose_error(T, Tt):
    dp, dr = pose_distance(T, Tt)
    return float(dp[0]), float(np.degrees(dr[0]))


@pytest.mark.parametrize("seed", range(5))
def test_calibration_recovers_the_anukul_camera(seed):
    setup = camera_setup("anukul")
    p_cam, p_rob = simulate_observations(setup, n=40, noise=0.001, seed=seed)
    cal, report = calibrate(p_cam, p_rob, setup.intrinsics, setup.table_height)
    pos, ang = _pose_error(cal.T_robot_camera, setup.T_world_camera)
    assert pos < 0.002 and ang < 0.5
    assert report["rms"] == pytest.approx(0.001, rel=0.4)
    assert np.linalg.det(cal.T_robot_camera[:3, :3]) == pytest.approx(1.0)


def test_rigid_fit_refuses_degenerate_input_and_flags_outliers():
    with pytest.raises(ValueError, match="at least 3"):
        fit_rigid_transform(np.zeros((2, 3)), np.zeros((2, 3)))
    line = np.column_stack([np.linspace(0, 1, 10), np.zeros(10), np.zeros(10)])
    with pytest.raises(ValueError, match="collinear"):
        fit_rigid_transform(line, line)
    rng = np.random.default_rng(0)
    P = rng.uniform(-0.2, 0.2, (30, 3))
    Q = P + [0.1, 0.2, 0.3]
    Q[7] += 0.05
    _, _, res, outliers = fit_rigid_transform(P, Q)
    assert 7 in outliers


def test_calibration_file_checks(tmp_path):
    (tmp_path / "bad.json").write_text(json.dumps({"intrinsics": {"fx": 1, "fy": 1, "cx": 0, "cy": 0, "width": 2,
                                                                  "height": 2}, "T_robot_camera": [[1, 0], [0, 1]]}))
    with pytest.raises(InputError, match="4x4"):
        Calibration.from_json(tmp_path / "bad.json")


def test_depth_window_fills_holes():
    d = np.full((50, 50), 0.7, np.float32)
    d[20:30, 20:30] = 0.0  # a hole
    z = depth_at(d, [25.0, 5.0, 80.0], [25.0, 5.0, 5.0])
    assert z[0] == pytest.approx(0.7) and z[1] == pytest.approx(0.7) and np.isnan(z[2])


def test_grasp_targets_and_ik_on_the_workspace():
    setup = camera_setup("anukul")
    cal = Calibration(setup.intrinsics, setup.T_world_camera, setup.table_height)
    params = np.array([[320, 240, 0.3, 15, 40],   # the workspace centre
                       [700, 240, 0.0, 15, 40],   # outside the image
                       [320, 300, 0.0, 15, 400]])  # far wider than the gripper
    t = grasp_targets(params, cal)
    assert t.reason.tolist() == ["ok", "out_of_view", "too_wide"]
    np.testing.assert_allclose(t.T_grasp[0, :3, 2], [0, 0, -1], atol=1e-9)  # top-down approach
    # The optical axis meets the table at the workspace centre; 3 cm above it, the ray is 3 cm nearer (45 deg).
    assert t.T_grasp[0, 0, 3] == pytest.approx(0.68, abs=0.002) and t.T_grasp[0, 1, 3] == pytest.approx(0.25, abs=0.002)
    assert t.T_pregrasp[0, 2, 3] - t.T_grasp[0, 2, 3] == pytest.approx(0.10)
    r = check_feasibility(t)
    assert r.reason.tolist() == ["ok", "out_of_view", "too_wide"]
    assert r.feasible.tolist() == [True, False, False]
    assert r.tracking_error[0] < 0.005 and np.isfinite(r.q_grasp[0]).all()


def test_check_labels_writes_the_report(tmp_path):
    from pix2grasp.generators.scenes.render import generate_scenes
    from pix2grasp.robot_check.report import check_labels

    generate_scenes(tmp_path / "scenes", 3, seed=4, camera="anukul", progress=False)
    setup = camera_setup("anukul")
    cal = Calibration(setup.intrinsics, setup.T_world_camera, setup.table_height)
    s = check_labels(tmp_path / "scenes", tmp_path / "check", cal, progress=False, replay=True, overlays=3)
    t = pq.read_table(tmp_path / "check" / "feasibility.parquet")
    assert t.num_rows == s["labels"] > 0
    assert {"feasible", "reason", "q_grasp", "image_id", "rect_index"} <= set(t.column_names)
    assert s["feasible"] > 0
    html = (tmp_path / "check" / "report.html").read_text()
    assert "trajectory.png" in html and "reasons.png" in html
    # The feasible labels are a Cornell tree the field's loaders read, with depth.
    assert 1 <= assert_cornell_tree(tmp_path / "check" / "feasible") <= 3


def test_the_check_takes_the_arm_and_the_gripper_as_data():
    from dataclasses import replace

    from pix2grasp.datasets.gripper import Gripper
    from pix2grasp.robot_check.feasibility import BAXTER_LEFT_GRIPPER

    setup = camera_setup("anukul")
    cal = Calibration(setup.intrinsics, setup.T_world_camera, setup.table_height)
    params = np.array([[320, 240, 0.3, 15, 40]])
    # A gripper that opens 1 mm takes nothing; the default Baxter gripper takes this label.
    assert grasp_targets(params, cal, gripper=Gripper(max_opening=0.001)).reason.tolist() == ["too_wide"]
    t = grasp_targets(params, cal)
    assert check_feasibility(t).feasible.tolist() == [True]
    # The same arm with its elbow locked near zero cannot reach the table: the check used the arm it was given.
    locked = BAXTER_LEFT_GRIPPER.limits.copy()
    locked[3] = [0.0, 0.01]
    stiff = replace(BAXTER_LEFT_GRIPPER, limits=locked, neutral=np.clip(BAXTER_LEFT_GRIPPER.neutral, *locked.T))
    r = check_feasibility(t, arm=stiff)
    assert r.feasible.tolist() == [False] and r.q_grasp.shape == (1, stiff.n)
    assert BAXTER_LEFT_GRIPPER.short_names == ["S0", "S1", "E0", "E1", "W0", "W1", "W2"]
    np.testing.assert_array_equal(BAXTER_LEFT_GRIPPER.velocity_limits, [1.5, 1.5, 1.5, 1.5, 4.0, 4.0, 4.0])
