import numpy as np
import pytest

from pix2grasp.datasets import geometry as g
from pix2grasp.datasets.crop import SquareCrop


def test_params_corners_round_trip():
    rng = np.random.default_rng(0)
    p = np.column_stack([rng.uniform(0, 640, 500), rng.uniform(0, 480, 500), rng.uniform(-np.pi / 2, np.pi / 2, 500),
                         rng.uniform(5, 40, 500), rng.uniform(10, 90, 500)])
    back = g.corners_to_params(g.params_to_corners(p))
    np.testing.assert_allclose(back, p, atol=1e-9)


def test_cornell_edge_meaning():
    # p0->p1 is the opening edge (length w), p1->p2 the plate (length h).
    c = np.array([[253, 319.7], [309, 324], [307, 350], [251, 345.7]])
    x, y, theta, h, w = g.corners_to_params(c)[0]
    assert w == pytest.approx(np.hypot(56, 4.3))
    assert h == pytest.approx(np.hypot(2, 26))
    assert theta == pytest.approx(np.arctan2(4.3, 56))
    assert (x, y) == pytest.approx(tuple(c.mean(axis=0)))


def test_angle_wrap_and_difference():
    assert g.wrap_angle(np.pi / 2) == pytest.approx(-np.pi / 2)
    assert np.degrees(g.angle_difference(np.radians(89), np.radians(-89))) == pytest.approx(2.0)
    assert np.degrees(g.angle_difference(np.radians(10), np.radians(190))) == pytest.approx(0.0, abs=1e-9)
    # Reversing the corner order (p2 p3 p0 p1) is the same rectangle and the same theta.
    c = g.params_to_corners([10, 10, 0.4, 5, 20])
    assert g.corners_to_params(c[:, [2, 3, 0, 1]])[0, 2] == pytest.approx(0.4)


def test_iou_identical_disjoint_and_analytic():
    sq = g.params_to_corners([0, 0, 0, 2, 2])
    assert g.rectangle_iou(sq, sq)[0] == pytest.approx(1.0)
    assert g.rectangle_iou(sq, sq + 10)[0] == 0.0
    assert g.rectangle_iou(sq, sq + [1, 0])[0] == pytest.approx(1 / 3)  # half overlap: 2 / (4 + 4 - 2)
    assert g.rectangle_iou(sq, sq + [1, 1])[0] == pytest.approx(1 / 7)  # quarter overlap: 1 / 7
    # A square and itself rotated 45 deg: the octagon of area 8(sqrt2 - 1) for side 2.
    inter = 8 * (np.sqrt(2) - 1)
    d = g.params_to_corners([0, 0, np.pi / 4, 2, 2])
    assert g.rectangle_iou(sq, d)[0] == pytest.approx(inter / (8 - inter))
    # A thin rectangle across another: a cross, overlap = 1 x 1 of two 1 x 5 bars.
    a = g.params_to_corners([0, 0, 0, 1, 5])
    b = g.params_to_corners([0, 0, np.pi / 2, 1, 5])
    assert g.rectangle_iou(a, b)[0] == pytest.approx(1 / 9)
    # Containment: a 1x1 inside a 2x2.
    assert g.rectangle_iou(sq, g.params_to_corners([0, 0, 0.3, 1, 1]))[0] == pytest.approx(0.25)


def test_iou_small_rectangles_are_exact():
    a = g.params_to_corners([0.5, 0.5, 0.2, 0.5, 0.5])
    assert g.rectangle_iou(a, a + [0.25 * np.cos(0.2), 0.25 * np.sin(0.2)])[0] == pytest.approx(1 / 3)


def test_iou_matches_rasterisation():
    import cv2

    rng = np.random.default_rng(2)
    p = np.column_stack([rng.uniform(40, 60, 20), rng.uniform(40, 60, 20), rng.uniform(-1.5, 1.5, 20),
                         rng.uniform(5, 20, 20), rng.uniform(10, 30, 20)])
    q = p + rng.normal(0, [4, 4, 0.4, 2, 2], p.shape)
    exact = g.rectangle_iou(g.params_to_corners(p), g.params_to_corners(q))
    s = 20
    for i in range(len(p)):
        m = [np.zeros((100 * s, 100 * s), np.uint8) for _ in range(2)]
        for mask, r in zip(m, (p[i], q[i])):
            cv2.fillPoly(mask, [np.round(g.params_to_corners(r)[0] * s).astype(np.int32)], 1)
        raster = (m[0] & m[1]).sum() / max((m[0] | m[1]).sum(), 1)
        assert exact[i] == pytest.approx(raster, abs=0.01)


def test_transforms():
    c = g.params_to_corners([10, 20, 0.3, 4, 8])
    r = g.rotate(c, 0.5, [10, 20])
    assert g.corners_to_params(r)[0, 2] == pytest.approx(0.8)
    assert g.corners_to_params(g.translate(c, [5, -5]))[0, :2] == pytest.approx([15, 15])
    assert g.corners_to_params(g.scale(c, 2, [10, 20]))[0, 3:] == pytest.approx([8, 16])
    flip = g.affine(c, [[-1, 0, 100], [0, 1, 0]])  # horizontal flip
    assert g.corners_to_params(flip)[0, 2] == pytest.approx(-0.3)
    with pytest.raises(ValueError):
        g.corners_to_params(np.zeros((3, 3, 2)))


def test_square_crop_inverse_and_image():
    crop = SquareCrop.centred((320, 240), 300, 256)
    c = g.params_to_corners([300, 200, 0.2, 20, 50])
    np.testing.assert_allclose(crop.to_source(crop.to_crop(c)), c, atol=1e-9)
    assert g.corners_to_params(crop.to_crop(c))[0, 4] == pytest.approx(50 * 256 / 300)
    img = np.zeros((480, 640, 3), np.uint8)
    img[200:210, 300:310] = 255
    out = crop.apply(img)
    assert out.shape == (256, 256, 3)
    ys, xs = np.nonzero(out[..., 0] > 127)
    # The bright square's centre (305, 205) maps to ((305 - 170) * f, (205 - 90) * f).
    f = 256 / 300
    assert xs.mean() + 0.5 == pytest.approx(135 * f, abs=0.6)
    assert ys.mean() + 0.5 == pytest.approx(115 * f, abs=0.6)
    # Windows past the border repeat the border instead of failing.
    assert SquareCrop(-50, -50, 200, 100).apply(img).shape == (100, 100, 3)
