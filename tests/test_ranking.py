import cv2
import numpy as np
import pytest

from pix2grasp.annotator.annotate import label_image
from pix2grasp.datasets.crop import SquareCrop
from pix2grasp.datasets.drawing import RectangleStyle, draw_rectangles
from pix2grasp.datasets.geometry import angle_difference, params_to_corners
from pix2grasp.datasets.ranking import FEATURES, GraspRanker, fit_ranker, rank_order, rectangle_features


def _bar(length, width, angle, centre=(80, 60), size=(120, 160)):
    """A solid bar's mask and its grasp: through the centre, across the bar, 6 px clear on each side."""
    mask = np.zeros(size, np.uint8)
    box = cv2.boxPoints(((centre[0], centre[1]), (length, width), np.degrees(angle)))
    cv2.fillPoly(mask, [np.round(box).astype(np.int32)], 1)
    grasp = [centre[0], centre[1], angle + np.pi / 2, 0.4 * width, width + 12]
    return mask.astype(bool), np.asarray(grasp, float)


def _bar_photo():
    """A red bar on a light table, its grasp, a crop about it, a style and the crop of the photo."""
    mask, grasp = _bar(100, 24, 0.0, centre=(160, 120), size=(240, 320))
    img = np.full((240, 320, 3), 226, np.uint8)
    img[mask] = (150, 30, 40)
    crop = SquareCrop.centred((160, 120), 200, 128)
    return img, grasp, crop, RectangleStyle(), crop.apply(img)


@pytest.fixture(scope="module")
def ranker():
    rng = np.random.default_rng(1)
    bars = [_bar(rng.uniform(50, 100), rng.uniform(14, 30), rng.uniform(-np.pi / 2, np.pi / 2)) for _ in range(12)]
    return fit_ranker([m for m, _ in bars], [params_to_corners(g) for _, g in bars], samples=150)


def test_features_do_not_depend_on_the_image_scale():
    mask, grasp = _bar(80, 20, 0.3)
    big = np.kron(mask, np.ones((2, 2), bool))
    twice = grasp * [2, 2, 1, 2, 2]
    f1, f2 = rectangle_features(grasp, mask), rectangle_features(twice, big)
    assert f1.shape == (1, len(FEATURES))
    np.testing.assert_allclose(f1, f2, atol=0.06)


def test_the_ranker_learns_where_a_bar_is_grasped(ranker):
    mask, grasp = _bar(90, 22, -0.7, centre=(70, 65))  # a bar it has not seen
    along = grasp + [0, 0, np.pi / 2, 0, 30]  # closing along the bar
    off = grasp + [0, 40, 0, 0, 0]  # beside the bar
    p = ranker.score(np.stack([grasp, along, off]), mask)
    assert ((p > 0) & (p < 1)).all()
    assert p[0] > 0.5 > max(p[1], p[2])
    assert ranker.images == 12


def test_a_ranker_round_trips_and_refuses_other_features(ranker):
    d = ranker.to_dict()
    assert GraspRanker.from_dict(d) == ranker and GraspRanker.from_dict(None) is None
    with pytest.raises(ValueError, match="other features"):
        GraspRanker.from_dict({**d, "features": ["area"]})
    with pytest.raises(ValueError, match="no image"):
        fit_ranker([np.zeros((10, 10), bool)], [params_to_corners([5, 5, 0, 2, 4])])


def test_label_image_puts_the_rankers_choice_before_the_votes(ranker):
    img, grasp, crop, style, a = _bar_photo()
    across = crop.to_crop(params_to_corners(grasp))
    along = crop.to_crop(params_to_corners(grasp + [0, 0, np.pi / 2, 0, 40]))
    drawn = [draw_rectangles(a, along, style)] * 3 + [draw_rectangles(a, across, style)]  # 3 votes against 1
    by_votes = [x for x in label_image(img, drawn, style, crop, refine_mode="none") if x.ok]
    ranked = [x for x in label_image(img, drawn, style, crop, refine_mode="none", ranker=ranker) if x.ok]
    assert [x.support for x in by_votes] == [3, 1] and np.isnan(by_votes[0].rank_score)
    assert [x.support for x in ranked] == [1, 3] and ranked[0].rank_score > ranked[1].rank_score
    one = label_image(img, drawn, style, crop, refine_mode="none", ranker=ranker, max_labels=1)
    assert one[0].support == 1  # the ranker looks past max_labels: its pool is the best-supported few
    odds = [x.rank_score / (1 - x.rank_score) for x in ranked]
    w = 1.5 * np.log(odds[0] / odds[1]) / np.log(3)  # votes weighed enough to outweigh the ranker's preference
    heavy = [x for x in label_image(img, drawn, style, crop, refine_mode="none", ranker=ranker, support_weight=w)
             if x.ok]
    assert [x.support for x in heavy] == [3, 1]


def test_rank_order_weighs_votes_beside_the_ranker_and_places_the_baseline_by_the_ranker_alone():
    chance, support = np.array([0.6, 0.9, 0.8, np.nan]), np.array([30, 1, 5, 40])
    generated = np.ones(4, bool)
    assert rank_order(chance, support, generated, support_weight=0).tolist() == [1, 2, 0, 3]  # the ranker; NaN last
    # Odds times votes: 1.5 x 30 = 45, 9 x 1 = 9, 4 x 5 = 20.
    assert rank_order(chance, support, generated, support_weight=1).tolist() == [0, 2, 1, 3]
    # A baseline (no votes) goes before the first label it is rated likelier right than, whatever the votes.
    with_base = rank_order(np.r_[chance, 0.7], np.r_[support, 0], np.r_[generated, False], support_weight=1)
    assert with_base.tolist() == [4, 0, 2, 1, 3]
    assert rank_order(np.r_[chance, 0.6], np.r_[support, 0], np.r_[generated, False]).tolist()[:2] == [0, 2]  # tie
    assert rank_order([np.nan], [0], [False]).tolist() == [0]


def test_the_baseline_ranked_in_comes_first_only_where_the_ranker_prefers_it(ranker):
    img, grasp, crop, style, a = _bar_photo()
    along = [draw_rectangles(a, crop.to_crop(params_to_corners(grasp + [0, 0, np.pi / 2, 0, 40])), style)] * 2
    ranked = [x for x in label_image(img, along, style, crop, refine_mode="none", ranker=ranker,
                                     fallback="ranked", median_h=10) if x.ok]
    assert [x.source for x in ranked] == ["geometric", "pix2pix"]  # the generator closed along the bar
    assert ranked[0].rank_score > 0.5 > ranked[1].rank_score
    np.testing.assert_allclose(ranked[0].params[:2], [160, 120], atol=0.6)  # the baseline: centroid, across the bar
    assert abs(angle_difference(ranked[0].params[2], np.pi / 2)) < 1e-6
    only = [x for x in label_image(img, along, style, crop, refine_mode="none", ranker=ranker,
                                   fallback="geometric", median_h=10) if x.ok]
    assert [x.source for x in only] == ["pix2pix"]  # 'geometric' steps in only where Pix2Pix gave nothing
    nothing = [x for x in label_image(img, [a, a], style, crop, ranker=ranker, fallback="ranked", median_h=10)
               if x.ok]
    assert [x.source for x in nothing] == ["geometric"]
    with pytest.raises(ValueError, match="needs a ranker"):
        label_image(img, along, style, crop, fallback="ranked")


def _upright_box(width, height, left=50, top=30, size=(160, 200)):
    """An upright box's mask as an oblique camera sees it, and its grasp: across the top strip, as Cornell's."""
    mask = np.zeros(size, bool)
    mask[top:top + height, left:left + width] = True
    grasp = np.array([left + width / 2, top + 6, np.pi / 2, 0.3 * width, 24.0])  # jaws closing down the image
    return mask, grasp


def test_the_image_axis_features_say_where_a_label_sits_on_its_mask():
    mask, grasp = _upright_box(40, 60)
    bottom = grasp + [0, 48, 0, 0, 0]  # the same rectangle at the mask's bottom strip
    side = grasp + [15, 0, 0, 0, 0]
    f = rectangle_features(np.stack([grasp, bottom, side]), mask)
    row, column = f[:, FEATURES.index("row_in_mask")], f[:, FEATURES.index("column_off_middle")]
    np.testing.assert_allclose(row, [(36 - 30.5) / 59, (84 - 30.5) / 59, (36 - 30.5) / 59])
    np.testing.assert_allclose(column, [0, 0, 15 / 39])
    flipped = rectangle_features(grasp * [1, -1, -1, 1, 1] + [0, 159 + 1, 0, 0, 0], mask[::-1])
    np.testing.assert_allclose(flipped[0, FEATURES.index("row_in_mask")], 1 - row[0], atol=1e-9)


def test_a_ranker_fitted_on_upright_boxes_prefers_their_top_strip():
    rng = np.random.default_rng(3)
    boxes = [_upright_box(int(rng.integers(30, 50)), int(rng.integers(50, 80)), left=int(rng.integers(20, 100)))
             for _ in range(10)]
    ranker = fit_ranker([m for m, _ in boxes], [params_to_corners(g) for _, g in boxes], samples=200)
    mask, grasp = _upright_box(44, 70, left=70)
    bottom = grasp + [0, 70 - 12, 0, 0, 0]  # mirror image about the box's middle row: the mask alone cannot tell
    top_score, bottom_score = ranker.score(np.stack([grasp, bottom]), mask)
    assert top_score > 0.5 > bottom_score


def test_a_ranker_fitted_before_the_image_axis_features_scores_as_it_did(ranker):
    old_names = FEATURES[:15]
    d = {**ranker.to_dict(), "features": list(old_names)}
    d.update(mean=d["mean"][:15], scale=d["scale"][:15], weights=d["weights"][:15])
    old = GraspRanker.from_dict(d)
    assert old.features == old_names and GraspRanker.from_dict(old.to_dict()) == old
    mask, grasp = _bar(90, 22, -0.7, centre=(70, 65))
    z = (rectangle_features(grasp, mask)[:, :15] - np.asarray(old.mean)) / np.asarray(old.scale)
    np.testing.assert_allclose(old.score(grasp, mask), 1 / (1 + np.exp(-(z @ np.asarray(old.weights) + old.bias))))
    with pytest.raises(ValueError, match="do not match"):
        GraspRanker.from_dict({**d, "weights": d["weights"][:3]})
