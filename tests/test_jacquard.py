import numpy as np
import pyarrow.parquet as pq
from PIL import Image

from pix2grasp.datasets import JacquardDataset, convert, read_samples
from pix2grasp.datasets.geometry import angle_difference, corners_to_params
from pix2grasp.datasets.jacquard import jacquard_to_params, params_to_jacquard, read_jacquard_grasps


def test_rows_map_to_params_and_back():
    p = jacquard_to_params([[100, 100, 30, 40, 10]])[0]
    np.testing.assert_allclose(p, [100, 100, np.radians(30), 10, 40])
    np.testing.assert_allclose(params_to_jacquard(p[None]), [[100, 100, 30, 40, 10]])


def _chord_fits_opening(mask: np.ndarray, params: np.ndarray) -> np.ndarray:
    """Whether the object's chord through each centre, along the opening, is no longer than the opening."""
    t = np.arange(-600, 601)
    d = np.stack([np.cos(params[:, 2]), np.sin(params[:, 2])], axis=1)
    pts = np.rint(params[:, None, :2] + t[None, :, None] * d[:, None, :]).astype(int)
    inside = (pts[..., 0] >= 0) & (pts[..., 0] < mask.shape[1]) & (pts[..., 1] >= 0) & (pts[..., 1] < mask.shape[0])
    on = np.zeros(inside.shape, bool)
    on[inside] = mask[pts[..., 1][inside], pts[..., 0][inside]]
    c = len(t) // 2
    # The run of object pixels containing the centre: first off-object step on each side.
    right = np.argmin(on[:, c:], axis=1)
    left = np.argmin(on[:, c::-1], axis=1)
    chord = right + left - 1
    return on[:, c] & (chord <= params[:, 4])


def test_theta_follows_the_object_masks(jacquard_sample):
    # The image decides the sign, not the convention: a grasp's opening spans the object across it.
    fits, fits_mirrored = [], []
    for s in JacquardDataset(jacquard_sample):
        mask = np.asarray(Image.open(s.root / s.extra["mask"]))
        mask = (mask[..., 0] if mask.ndim == 3 else mask) > 0
        params = corners_to_params(s.positives)
        fits.append(_chord_fits_opening(mask, params))
        fits_mirrored.append(_chord_fits_opening(mask, params * [1, 1, -1, 1, 1]))
    share, mirrored = np.concatenate(fits).mean(), np.concatenate(fits_mirrored).mean()
    assert len(np.concatenate(fits)) == 761
    assert share >= 0.85 and mirrored < 0.6, (share, mirrored)


def _rows_by_id(root):
    return {f.name[: -len("_grasps.txt")]: read_jacquard_grasps(f) for f in root.rglob("*_grasps.txt")}


def _assert_same_grasps(r1, r0):
    """Rows equal to 1e-9 px, angles equal modulo 180 degrees (90 and -90 are one grasp)."""
    assert r1.shape == r0.shape
    np.testing.assert_allclose(r1[:, [0, 1, 3, 4]], r0[:, [0, 1, 3, 4]], rtol=0, atol=1e-9)
    assert np.degrees(angle_difference(np.radians(r1[:, 2]), np.radians(r0[:, 2]))).max() < 1e-9


def test_real_jacquard_sample_round_trip(jacquard_sample, tmp_path):
    samples = list(JacquardDataset(jacquard_sample))
    assert len(samples) == 8 and len({s.object_id for s in samples}) == 2
    rows = _rows_by_id(jacquard_sample)
    assert sum(len(s.positives) for s in samples) == sum(len(r) for r in rows.values())
    # Jacquard -> Jacquard keeps names and rows exactly (images already 1024 px).
    convert(jacquard_sample, tmp_path / "same", to="jacquard")
    same = _rows_by_id(tmp_path / "same")
    assert same.keys() == rows.keys()
    for k in rows:
        _assert_same_grasps(same[k], rows[k])
    # Jacquard -> Cornell -> Jacquard: new names, mapped back through source_image_id.
    convert(jacquard_sample, tmp_path / "cornell")
    convert(tmp_path / "cornell", tmp_path / "jacquard", to="jacquard")
    first = dict(zip(*pq.read_table(tmp_path / "cornell" / "labels.parquet",
                                    columns=["image_id", "source_image_id"]).to_pydict().values()))
    second = dict(zip(*pq.read_table(tmp_path / "jacquard" / "labels.parquet",
                                     columns=["image_id", "source_image_id"]).to_pydict().values()))
    back, fmt = read_samples(tmp_path / "jacquard")
    assert fmt == "jacquard" and len(back) == 8
    got = _rows_by_id(tmp_path / "jacquard")
    for name, r1 in got.items():
        _assert_same_grasps(r1, rows[first[second[name]]])
    # Object ids survive the trip through Cornell (z.txt).
    assert {s.object_id for s in back} == {s.object_id for s in samples}
    p = corners_to_params(samples[0].positives)
    assert (p[:, 3] > 0).all() and (p[:, 4] > 0).all()
