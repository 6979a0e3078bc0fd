import numpy as np

from pix2grasp.datasets import JacquardDataset, convert, read_samples
from pix2grasp.datasets.geometry import angle_difference, corners_to_params
from pix2grasp.datasets.jacquard import jacquard_to_params, params_to_jacquard, read_jacquard_grasps


def test_theta_sign():
    # Jacquard's +30 deg is counter-clockwise on screen: p0->p1 goes up and right in y-down pixels.
    p = jacquard_to_params([[100, 100, 30, 40, 10]])[0]
    assert np.degrees(p[2]) == np.float64(-30.0) or abs(np.degrees(p[2]) + 30) < 1e-9
    assert p[3] == 10 and p[4] == 40
    np.testing.assert_allclose(params_to_jacquard(p[None]), [[100, 100, 30, 40, 10]])


def test_real_jacquard_sample_round_trip(jacquard_sample, tmp_path):
    ds = JacquardDataset(jacquard_sample)
    samples = list(ds)
    assert len(samples) == 8 and len({s.object_id for s in samples}) == 2
    rows = {s.image_id: read_jacquard_grasps(next(jacquard_sample.rglob(f"{s.image_id}_grasps.txt"))) for s in samples}
    assert sum(len(s.positives) for s in samples) == sum(len(r) for r in rows.values())
    convert(jacquard_sample, tmp_path / "cornell")
    convert(tmp_path / "cornell", tmp_path / "jacquard", to="jacquard")
    back, fmt = read_samples(tmp_path / "jacquard")
    assert fmt == "jacquard"
    for s in back:
        r0 = rows[s.image_id]
        r1 = read_jacquard_grasps(next((tmp_path / "jacquard").rglob(f"{s.image_id}_grasps.txt")))
        assert r1.shape == r0.shape
        np.testing.assert_allclose(r1[:, [0, 1, 3, 4]], r0[:, [0, 1, 3, 4]], atol=1e-9)
        d = angle_difference(np.radians(r1[:, 2]), np.radians(r0[:, 2]))
        assert np.degrees(d).max() < 1e-9
    # Object ids survive the trip through Cornell (z.txt).
    assert {s.object_id for s in back} == {s.object_id for s in samples}
    p = corners_to_params(samples[0].positives)
    assert (p[:, 3] > 0).all() and (p[:, 4] > 0).all()
