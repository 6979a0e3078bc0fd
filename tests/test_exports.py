"""Every dataset pix2grasp writes is a tree the field's loaders read: names, sizes, depth in metres."""

import io
import os

import numpy as np
import pyarrow.parquet as pq
import pytest
from PIL import Image

from peer_layout import assert_cornell_tree, assert_jacquard_tree
from pix2grasp.datasets import CornellDataset, convert, read_table
from pix2grasp.datasets.cornell import write_cornell_rectangles
from pix2grasp.datasets.geometry import params_to_corners
from pix2grasp.datasets.images import read_depth, write_rgb
from pix2grasp.datasets.jacquard import read_jacquard_grasps
from pix2grasp.datasets.progress import LineProgress, progress
from pix2grasp.datasets.trees import cornell_ids, fit_square


def test_scenes_are_a_complete_cornell_tree(tiny_scenes):
    assert assert_cornell_tree(tiny_scenes) == 8


def test_parquet_to_cornell_carries_depth_and_links_images(tiny_scenes, tmp_path):
    s = convert(tiny_scenes / "labels.parquet", tmp_path / "c")
    assert s["images"] == 8 and s["with_depth"] == 8
    assert assert_cornell_tree(tmp_path / "c") == 8
    src, dst = tiny_scenes / "01" / "pcd0100r.png", tmp_path / "c" / "01" / "pcd0100r.png"
    assert os.stat(src).st_ino == os.stat(dst).st_ino  # a hard link, not a copy
    back = {x.image_id: x for x in CornellDataset(tmp_path / "c")}
    for x in CornellDataset(tiny_scenes):
        np.testing.assert_array_equal(back[x.image_id].positives, x.positives)


def test_cornell_to_jacquard_is_1024_px_with_the_labels_transformed(tiny_scenes, tmp_path):
    s = convert(tiny_scenes, tmp_path / "j", to="jacquard")
    assert s["with_depth"] == 8 and assert_jacquard_tree(tmp_path / "j") == 8
    t = pq.read_table(tmp_path / "j" / "labels.parquet").to_pylist()
    assert {(r["export_scale_x"], r["export_scale_y"], r["export_offset_x"], r["export_offset_y"]) for r in t} \
        == {(1.6, 1.6, 0.0, 128.0)}
    by_source = {x.image_id: x for x in CornellDataset(tiny_scenes)}
    for r in t[:5]:
        src = by_source[r["source_image_id"]].positives[r["rect_index"]]
        np.testing.assert_allclose([r["x"], r["y"]], src.mean(axis=0) * 1.6 + [0, 128], atol=1e-9)
        rows = read_jacquard_grasps(tmp_path / "j" / r["image"].replace("_RGB.png", "_grasps.txt"))
        np.testing.assert_allclose(rows[r["rect_index"], :2], [r["x"], r["y"]], atol=1e-9)
    # The depth was padded like the image, not stretched: the source's rows sit 128 px lower.
    d_src = read_depth(tiny_scenes / "01" / "pcd0100d.tiff")
    name = next(r["image"] for r in t if r["source_image_id"] == "pcd0100").replace("_RGB.png", "_perfect_depth.tiff")
    d = read_depth(tmp_path / "j" / name)
    assert abs(float(np.median(d[128:896])) - float(np.median(d_src))) < 0.01


def test_images_without_cornell_names_get_them_and_keep_the_mapping(tmp_path):
    src = tmp_path / "mine"
    img = np.full((120, 160, 3), 200, np.uint8)
    img[40:80, 60:100] = (30, 60, 200)
    write_rgb(src / "cup.jpg", img)
    write_rgb(src / "bowl.png", img)
    for name in ("cup", "bowl"):
        write_cornell_rectangles(src / f"{name}cpos.txt", params_to_corners([80, 60, 0.3, 10, 40]))
    # A RealSense-style depth: 16-bit PNG in millimetres, beside the image.
    Image.fromarray(np.full((120, 160), 612, np.uint16)).save(src / "cup_depth.png")
    s = convert(src, tmp_path / "c")
    assert s["images"] == 2 and s["with_depth"] == 1 and "1 images without depth" in s["skipped"]
    t = read_table(tmp_path / "c" / "labels.parquet").to_pylist()
    mapping = {r["source_image"]: r["image"] for r in t}
    assert mapping == {"bowl.png": "01/pcd0100r.png", "cup.jpg": "01/pcd0101r.png"}
    assert {r["source_image_id"] for r in t} == {"bowl", "cup"}
    with Image.open(tmp_path / "c" / "01" / "pcd0101r.png") as im:
        assert im.format == "PNG" and im.size == (160, 120)
    d = read_depth(tmp_path / "c" / "01" / "pcd0101d.tiff")
    assert d.dtype == np.float32 and np.allclose(d, 0.612)
    assert not (tmp_path / "c" / "01" / "pcd0100d.tiff").exists()


def test_cornell_ids_keep_unique_numbers_and_number_the_rest():
    assert cornell_ids(["pcd0150", "pcd0150", "a"]) == ["pcd0150", "pcd0151", "pcd0152"]
    assert cornell_ids(["b", "a"]) == ["pcd0100", "pcd0101"]


@pytest.mark.parametrize("shape", [(480, 640), (1024, 1024), (2000, 1500), (300, 301)])
def test_fit_square_keeps_everything_inside(shape):
    nh, nw, sx, sy, ox, oy = fit_square(*shape)
    assert max(nh, nw) == 1024 and 0 <= ox and 0 <= oy and nw + 2 * ox <= 1024 and nh + 2 * oy <= 1024
    assert abs(sx - sy) < 2e-3 and np.isclose(shape[1] * sx, nw) and np.isclose(shape[0] * sy, nh)


def test_jacquard_lzw_depth_reads(jacquard_sample):
    f = next(jacquard_sample.rglob("*_perfect_depth.tiff"))
    d = read_depth(f)
    assert d.dtype == np.float32 and d.shape == (1024, 1024) and 1.0 < float(np.median(d)) < 2.0


def test_real_cornell_to_jacquard_and_back_to_cornell_load_with_depth(cornell_sample, tmp_path):
    convert(cornell_sample, tmp_path / "j", to="jacquard")
    assert assert_jacquard_tree(tmp_path / "j") == 60
    convert(cornell_sample, tmp_path / "c")
    assert assert_cornell_tree(tmp_path / "c") == 60


def test_sharded_scenes_are_the_same_scenes_and_read_as_one_table(tmp_path):
    from pix2grasp.generators.scenes.render import generate_scenes

    for i in (0, 1):
        s = generate_scenes(tmp_path / "s", 4, seed=5, shard=(i, 2), progress=False)
        assert s["images"] == 2
    generate_scenes(tmp_path / "whole", 4, seed=5, progress=False)
    for f in (tmp_path / "whole" / "01").glob("*r.png"):
        assert (tmp_path / "s" / "01" / f.name).read_bytes() == f.read_bytes()
    t = read_table(tmp_path / "s" / "labels")
    assert sorted(set(t.column("image_id").to_pylist())) == [f"pcd{100 + k:04d}" for k in range(4)]
    whole = {x.image_id: x.object_id for x in CornellDataset(tmp_path / "whole")}
    assert {x.image_id: x.object_id for x in CornellDataset(tmp_path / "s")} == whole  # from objects/ parts
    assert assert_cornell_tree(tmp_path / "s") == 4


def test_progress_in_a_log_is_a_few_plain_lines():
    log = io.StringIO()
    bar = progress(4000, "train", "step", stream=log)
    assert isinstance(bar, LineProgress)
    for _ in range(4000):
        bar.set_postfix(d=0.6931, g=0.7, l1=0.05123)
        bar.update()
    bar.close()
    lines = log.getvalue().splitlines()
    assert len(lines) == 10 and "\r" not in log.getvalue()
    assert lines[-1].startswith("train: 4000/4000 step (100%)") and "l1=0.05123" in lines[-1]


def test_a_table_of_parts_is_one_dataframe(tiny_scenes, tmp_path):
    pd = pytest.importorskip("pandas")
    from pix2grasp.datasets.tables import part_path, write_table

    whole = read_table(tiny_scenes / "labels.parquet")
    half = whole.num_rows // 2
    for i, part in enumerate((whole.slice(0, half), whole.slice(half))):
        write_table(part_path(tmp_path / "labels.parquet", (i, 2)), part)
    df = read_table(tmp_path / "labels").to_pandas()
    assert isinstance(df, pd.DataFrame) and len(df) == whole.num_rows
    assert df.groupby("image_id").size().to_dict() == whole.to_pandas().groupby("image_id").size().to_dict()
