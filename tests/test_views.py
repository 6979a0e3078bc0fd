import numpy as np
import pytest
import torch

from pix2grasp.annotator.extraction import extract_pose
from pix2grasp.datasets.geometry import affine, angle_difference, params_to_corners
from pix2grasp.datasets.drawing import RectangleStyle, draw_rectangles
from pix2grasp.generators.pix2pix.pairs import PairData
from pix2grasp.generators.pix2pix.views import (
    VIEW_ORDER,
    VIEWS,
    undo_view,
    undo_view_tensor,
    view_image,
    view_matrix,
    view_tensor,
)


def test_views_are_the_eight_distinct_symmetries_and_invert():
    rng = np.random.default_rng(0)
    x = rng.integers(0, 255, (2, 9, 9, 3), dtype=np.uint8)
    seen = set()
    for k in range(VIEWS):
        v = view_image(x, k)
        seen.add(v.tobytes())
        assert np.array_equal(undo_view(v, k), x)
        t = torch.from_numpy(x).permute(0, 3, 1, 2)
        assert torch.equal(view_tensor(t, k).permute(0, 2, 3, 1), torch.from_numpy(v))
        assert torch.equal(undo_view_tensor(view_tensor(t, k), k), t)
    assert len(seen) == VIEWS and sorted(VIEW_ORDER) == list(range(VIEWS))
    with pytest.raises(ValueError, match="view must be"):
        view_image(x, 8)


@pytest.mark.parametrize("k", range(VIEWS))
def test_rectangles_move_with_the_view(k):
    s = 96
    a = np.full((s, s, 3), 200, np.uint8)
    params = np.array([30.0, 40.0, 0.5, 10.0, 30.0])
    rect = params_to_corners(params)
    viewed = view_image(draw_rectangles(a, rect), k)
    e = extract_pose(viewed, view_image(a, k))
    moved = affine(rect, view_matrix(k, s))[0]
    assert e.ok
    assert np.abs(e.params[:2] - moved.mean(axis=0)).max() < 1.0
    expected = np.arctan2(*(moved[1] - moved[0])[::-1])
    assert np.degrees(angle_difference(e.params[2], expected)) < 3.0


def _one_pair(s: int = 64, box=(10, 22, 36, 56), rectangle=(46.0, 16.0, 0.0, 8.0, 30.0)) -> PairData:
    """One pair of side ``s``: a red object at rows, columns ``box``, one ``rectangle`` (x, y, theta, h, w) on it."""
    y0, y1, x0, x1 = box
    data = PairData.__new__(PairData)
    data.size = s
    data.A = np.full((1, s, s, 3), 210, np.uint8)
    data.A[0, y0:y1, x0:x1] = (160, 40, 40)
    data.mask = np.zeros((1, s, s), np.uint8)
    data.mask[0, y0:y1, x0:x1] = 255
    data.depth = np.full((1, s, s), 128, np.uint8)
    data.depth[0, y0:y1, x0:x1] = 200  # the object stands above the table
    data.corners = params_to_corners(np.array([rectangle]))
    data.positives = [data.corners.copy()]
    return data


def test_training_turns_keep_image_mask_and_rectangles_together():
    s = 64
    data = _one_pair(s)  # the object off centre, so that every turn moves it
    turns = set()
    for seed in range(12):
        rng = np.random.default_rng(seed)
        batch = data.batch([0], rng, RectangleStyle(), jitter=0.0, flip=True, mask_channel=True,
                           alternatives=2, rotate=True, regions=True, depth_channel=True)
        a, b = batch["a"], batch["targets"][:, 0]
        assert batch["targets"].shape == (1, 2, s, s, 3) and batch["regions"].shape == (1, 2, s, s, 1)
        rgb = a[0, ..., :3].astype(float)
        mask = a[0, ..., 3] > 127
        assert np.array_equal(mask, rgb[..., 1] < 100)  # the mask turned with the image
        assert np.array_equal(a[0, ..., 4] > 160, mask)  # and the depth with both
        drawn = np.abs(b[0].astype(int) - a[0, ..., :3].astype(int)).max(-1) > 6
        ys, xs = np.nonzero(drawn)
        oy, ox = np.nonzero(mask)
        assert abs(xs.mean() - ox.mean()) < 2 and abs(ys.mean() - oy.mean()) < 2  # the rectangle is on the object
        ry, rx = np.nonzero(batch["regions"][0, 0, ..., 0])
        assert abs(rx.mean() - xs.mean()) < 1 and abs(ry.mean() - ys.mean()) < 1  # and so is its region
        assert drawn[ry, rx].mean() < 0.8  # a filled region, not the outline
        turns.add((round(ox.mean()), round(oy.mean())))
    assert len(turns) >= 4  # several distinct views were drawn


def test_zoom_enlarges_object_and_rectangle_by_one_drawn_factor():
    # A small object in the middle: enlarged 1.65 times and shifted anywhere, it stays inside the crop.
    data = _one_pair(128, box=(58, 70, 54, 74), rectangle=(64.0, 64.0, 0.0, 8.0, 24.0))
    index = np.zeros(64, int)
    kw = dict(style=RectangleStyle(), jitter=0.1, flip=False, mask_channel=True, regions=True)
    plain = data.batch(index, np.random.default_rng(3), **kw)
    assert np.array_equal(plain["a"], data.batch(index, np.random.default_rng(3), zoom=0.0, **kw)["a"])  # no draw
    zoomed = data.batch(index, np.random.default_rng(3), zoom=0.5, **kw)
    width = lambda a: (a[..., 3] > 127).any(axis=1).sum(axis=-1)  # the object's width in each sample, px
    assert np.all(np.abs(width(plain["a"]) / 20.0 - 1.1) <= 0.05)  # the jitter's enlargement alone
    factor = width(zoomed["a"]) / 20.0
    assert factor.min() >= 1.1 - 0.05 and factor.max() <= 1.1 * 1.5 + 0.05  # the jitter times 1 + U(0, 0.5)
    assert factor.max() - factor.min() > 0.3  # a draw per sample, not one per batch
    opening = zoomed["regions"][:, 0, ..., 0].any(axis=1).sum(axis=-1)  # the rectangle's extent along x, px
    assert np.abs(opening - 24 * factor).max() <= 3  # moved with the object, by the same factor (edges +-1 px)


def test_tilt_turns_crop_mask_depth_and_rectangle_together_by_the_drawn_angle():
    # A long bar across the middle, its rectangle across it: any turn shows in the bar's axis and the rectangle's.
    data = _one_pair(128, box=(58, 70, 34, 94), rectangle=(64.0, 64.0, np.pi / 2, 12.0, 40.0))
    index = np.zeros(32, int)
    kw = dict(style=RectangleStyle(), jitter=0.0, flip=False, mask_channel=True, regions=True, depth_channel=True)
    plain = data.batch(index, np.random.default_rng(5), **kw)
    assert np.array_equal(plain["a"], data.batch(index, np.random.default_rng(5), tilt=0.0, **kw)["a"])  # no draw
    tilted = data.batch(index, np.random.default_rng(5), tilt=20.0, **kw)
    turns = np.random.default_rng(5).uniform(-20.0, 20.0, len(index))  # the draws, in the order batch takes them

    def axis(on):  # the principal axis of each sample's pixels, degrees as seen (counter-clockwise, y down)
        out = []
        for m in on:
            ys, xs = np.nonzero(m)
            cov = np.cov(np.stack([xs, ys]))
            v = np.linalg.eigh(cov)[1][:, -1]
            out.append(np.degrees(np.arctan2(-v[1], v[0])))
        return np.array(out)

    def off(a, b):  # angle difference modulo 180, degrees
        return np.abs((a - b + 90) % 180 - 90)

    mask = tilted["a"][..., 3] > 127
    # The depth and the image turned with the mask (their linear resampling blurs the edge by a pixel).
    for other in (tilted["a"][..., 4] > 160, tilted["a"][..., 0] - tilted["a"][..., 1].astype(int) > 60):
        assert (mask != other).sum(axis=(1, 2)).max() < 0.1 * mask.sum(axis=(1, 2)).min()
    assert off(axis(mask), turns).max() < 1.5  # the bar turned by the drawn angle
    region = tilted["regions"][:, 0, ..., 0] > 0.5
    assert off(axis(region), turns + 90).max() < 3.0  # the rectangle, opening along the bar, turned as much
    ys, xs = np.nonzero(region[0])
    assert abs(xs.mean() - 64) < 1 and abs(ys.mean() - 64) < 1  # about the crop's centre


def test_colour_changes_a_and_its_targets_not_the_geometry():
    data = _one_pair(64)
    index = np.zeros(16, int)
    kw = dict(style=RectangleStyle(), jitter=0.0, flip=False, mask_channel=True, regions=True, depth_channel=True)
    plain = data.batch(index, np.random.default_rng(3), **kw)
    assert np.array_equal(plain["a"], data.batch(index, np.random.default_rng(3), colour=0.0, **kw)["a"])  # no draw
    coloured = data.batch(index, np.random.default_rng(3), colour=0.3, **kw)
    assert np.array_equal(coloured["a"][..., 3:], plain["a"][..., 3:])  # mask and depth untouched
    assert np.array_equal(coloured["regions"], plain["regions"])  # the rectangle did not move
    rgb = coloured["a"][..., :3].astype(int)
    assert np.abs(rgb - plain["a"][..., :3]).mean() > 5  # the colours did change
    assert len({tuple(x) for x in rgb[:, 30, 40]}) > 8  # a draw per sample: the object's colour differs
    # The targets are drawn on the changed A: away from the rectangle they are its pixels.
    away = coloured["regions"][:, 0, ..., 0] == 0
    away[:, 8:25, 26:] = False  # the drawn outline and its neighbourhood (x 31-61, y 12-20)
    assert np.array_equal(coloured["targets"][:, 0][away], coloured["a"][..., :3][away])
