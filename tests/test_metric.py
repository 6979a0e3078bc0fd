import numpy as np
import pytest

from pix2grasp.datasets import evaluate, evaluate_rectangles, match_rectangles, write_cornell_rectangles
from pix2grasp.datasets.geometry import params_to_corners, rotate


def _gt(n_images=50, per=5, seed=0):
    rng = np.random.default_rng(seed)
    n = n_images * per
    # One angle per image, so a rectangle turned by 31 deg cannot meet another ground truth of its image.
    theta = np.repeat(rng.uniform(-1.5, 1.5, n_images), per)
    p = np.column_stack([rng.uniform(100, 500, n), rng.uniform(100, 400, n), theta,
                         rng.uniform(10, 30, n), rng.uniform(20, 60, n)])
    ids = np.repeat([f"img{i}" for i in range(n_images)], per)
    rank = np.tile(np.arange(per), n_images)
    return params_to_corners(p), ids, rank


def test_ground_truth_against_itself_is_100_percent():
    c, ids, rank = _gt()
    r = evaluate_rectangles(c, ids, rank, c, ids)
    assert r.accuracy == 1.0 and r.images == 50


def test_every_rectangle_rotated_31_degrees_is_0_percent():
    c, ids, rank = _gt()
    centres = c.mean(axis=1)
    rotated = rotate(c, np.radians(31), centres)
    assert evaluate_rectangles(rotated, ids, rank, c, ids, top_k=5).accuracy == 0.0
    # ...and 29 degrees passes the angle test (the IoU stays high for these shapes at top-1).
    assert evaluate_rectangles(rotate(c, np.radians(29), centres), ids, rank, c, ids).accuracy > 0.9


def test_iou_threshold_is_strict_and_missing_images_are_wrong():
    sq = params_to_corners([0, 0, 0, 2, 2])
    # IoU exactly 1/3 and a threshold of 1/3 -> not correct (strictly greater).
    ok, best = match_rectangles(sq + [1, 0], [0], sq, [0], iou_threshold=1 / 3)
    assert best[0] == pytest.approx(1 / 3) and not ok[0]
    ok, _ = match_rectangles(sq + [1, 0], [0], sq, [0], iou_threshold=0.33)
    assert ok[0]
    r = evaluate_rectangles(sq, ["a"], [0], np.concatenate([sq, sq]), ["a", "b"])
    assert r.accuracy == 0.5 and r.missing == 1


def test_top_k_and_ranking():
    sq = params_to_corners([0, 0, 0, 2, 2])
    far = sq + 100
    preds = np.concatenate([far, sq])
    assert evaluate_rectangles(preds, ["a", "a"], [0, 1], sq, ["a"], top_k=1).accuracy == 0.0
    assert evaluate_rectangles(preds, ["a", "a"], [0, 1], sq, ["a"], top_k=2).accuracy == 1.0


def test_evaluate_folders_with_breakdown(tmp_path):
    import pyarrow as pa

    from pix2grasp.datasets import samples_to_table, write_table
    from pix2grasp.datasets.cornell import GraspSample

    sq = params_to_corners([50, 50, 0, 10, 20])
    gt = [GraspSample(f"pcd01{i:02d}", f"01/pcd01{i:02d}r.png", tmp_path, positives=sq,
                      extra={"category": "regular" if i < 2 else "hollow"}) for i in range(4)]
    write_table(tmp_path / "gt.parquet", samples_to_table(gt, "synthetic"))
    pred = tmp_path / "pred"
    write_cornell_rectangles(pred / "pcd0100cpos.txt", sq)
    write_cornell_rectangles(pred / "pcd0102cpos.txt", sq)
    write_cornell_rectangles(pred / "pcd0103cpos.txt", sq + 40)
    result, breakdown = evaluate(pred, tmp_path / "gt.parquet")
    assert result.summary()["accuracy"] == 0.5 and result.missing == 1
    assert breakdown["category"]["regular"]["accuracy"] == 0.5
    assert breakdown["category"]["hollow"]["accuracy"] == 0.5
    assert isinstance(result.to_table(), pa.Table)


def test_the_sheet_shows_the_wrong_images_first_in_the_metric_s_colours(tmp_path):
    from click.testing import CliRunner

    from pix2grasp.cli import main
    from pix2grasp.datasets.convert import evaluation_sheet
    from pix2grasp.datasets.drawing import RIGHT_COLOR, TRUTH_COLOR, WRONG_COLOR
    from pix2grasp.datasets.images import read_rgb, write_rgb

    sq = params_to_corners([50, 50, 0, 10, 20])
    for i in range(3):  # pcd0100 right, pcd0101 wrong, pcd0102 without a label
        write_rgb(tmp_path / "gt" / "01" / f"pcd010{i}r.png", np.full((100, 120, 3), 230, np.uint8))
        write_cornell_rectangles(tmp_path / "gt" / "01" / f"pcd010{i}cpos.txt", sq)
    write_cornell_rectangles(tmp_path / "pred" / "pcd0100cpos.txt", sq + [4, 3])
    write_cornell_rectangles(tmp_path / "pred" / "pcd0101cpos.txt", sq + 30)
    result, _ = evaluate(tmp_path / "pred", tmp_path / "gt")
    assert result.correct.tolist() == [True, False, False]
    sheet = evaluation_sheet(tmp_path / "pred", tmp_path / "gt", result, tile=128)
    assert sheet.shape == (128, 3 * 128, 3)
    tiles = [sheet[:, k * 128:(k + 1) * 128] for k in range(3)]

    def has(tile, color):
        return bool((tile == color).all(axis=-1).any())

    assert [has(t, WRONG_COLOR) for t in tiles] == [True, False, False]  # pcd0101, pcd0102, then pcd0100
    assert [has(t, RIGHT_COLOR) for t in tiles] == [False, False, True]
    green = [(t[..., 1].astype(int) - t[..., [0, 2]].max(axis=-1) > 100).sum() for t in tiles]
    assert min(green) > 20 and TRUTH_COLOR[1] > 100 + max(TRUTH_COLOR[0], TRUTH_COLOR[2])  # the truth's 1 px lines
    r = CliRunner().invoke(main, ["evaluate", str(tmp_path / "pred"), str(tmp_path / "gt"), "--sheet",
                                  str(tmp_path / "sheet.png"), "--sheet-limit", "2"])
    assert r.exit_code == 0, r.output
    assert "a sheet of 2 images (2 wrong)" in r.output
    assert read_rgb(tmp_path / "sheet.png").shape == (256, 512, 3)  # two tiles of the default 256 px
