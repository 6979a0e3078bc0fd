"""Cornell as published: depth from the point clouds (pcdXXXX.txt) beside the images."""

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from pix2grasp.datasets import CornellDataset, InputError, convert
from pix2grasp.datasets.depth import find_depth
from pix2grasp.datasets.images import read_depth
from pix2grasp.datasets.point_clouds import CORNELL_SHAPE, fill_missing_depth, point_cloud_depth
from point_cloud_files import HEADER, write_cloud


def table_with_box(shape=CORNELL_SHAPE) -> np.ndarray:
    """A table 1.2 m away, tilted a little, and a box standing 10 cm out of it."""
    rows, cols = np.mgrid[: shape[0], : shape[1]]
    depth = (1.2 + 0.0002 * rows).astype(np.float32)
    depth[200:280, 300:380] -= 0.10
    return depth


def test_the_cloud_gives_each_point_its_distance_and_fills_the_pixels_it_missed(tmp_path):
    depth = table_with_box()
    rng = np.random.default_rng(1)
    seen = rng.random(depth.shape) > 0.15  # the Kinect's scattered dropouts
    seen[:, :40] = False  # and a strip it never saw, at the image's edge
    write_cloud(tmp_path / "pcd0100.txt", depth, seen)
    raw = point_cloud_depth(tmp_path / "pcd0100.txt", fill=False)
    assert raw.shape == CORNELL_SHAPE and raw.dtype == np.float32
    assert np.abs(raw[seen] - depth[seen]).max() < 1e-5  # mm written to 4 decimals
    assert (raw[~seen] == 0).all()
    filled = read_depth(tmp_path / "pcd0100.txt")  # as annotate and pairs read it
    np.testing.assert_array_equal(filled[seen], raw[seen])
    assert (filled > 0).all()
    # Inside the table the holes take their neighbours' depth; the box's top stays 10 cm up.
    table = ~seen & (np.arange(640) >= 60)[None, :]
    table[190:290, 290:390] = False
    assert np.median(np.abs(filled[table] - depth[table])) < 0.002
    assert abs(float(np.median(filled[210:270, 310:370])) - float(np.median(depth[210:270, 310:370]))) < 0.005
    # The unseen edge strip continues the table.
    assert np.abs(filled[:, :40] - depth[:, 40:41]).max() < 0.02


def test_fill_is_the_identity_where_everything_was_seen_and_refuses_an_empty_image():
    d = table_with_box((40, 50))
    np.testing.assert_array_equal(fill_missing_depth(d), d)
    with pytest.raises(ValueError, match="no pixel"):
        fill_missing_depth(np.zeros((4, 4)))


def test_a_cornell_image_finds_its_cloud_after_its_tiff(tmp_path):
    image = tmp_path / "pcd0100r.png"
    Image.fromarray(np.zeros((480, 640, 3), np.uint8)).save(image)
    (tmp_path / "pcd0100cpos.txt").write_text("1 1\n9 1\n9 5\n1 5\n")

    def recorded():  # the depth the dataset names, as a table's depth column would
        (sample,) = CornellDataset(tmp_path)
        return sample.depth and tmp_path / sample.depth

    assert find_depth(image) is None and recorded() is None
    (tmp_path / "pcd0100.txt").write_text(HEADER.format(n=0))
    assert find_depth(image) == recorded() == tmp_path / "pcd0100.txt"
    (tmp_path / "pcd0100d.tiff").write_bytes(b"")
    # the converted depth, when there is one
    assert find_depth(image) == recorded() == tmp_path / "pcd0100d.tiff"
    # Only a Cornell image's id names a cloud: notes.txt beside notes.png is not depth.
    Image.fromarray(np.zeros((4, 4, 3), np.uint8)).save(tmp_path / "notes.png")
    (tmp_path / "notes.txt").write_text("not a cloud")
    assert find_depth(tmp_path / "notes.png") is None


def test_bad_clouds_are_named(tmp_path):
    cases = {
        "binary.txt": HEADER.replace("DATA ascii", "DATA binary").format(n=1),
        "noxyz.txt": "FIELDS rgb index\nDATA ascii\n0 1\n",
        "text.txt": "hello\n",
        "outside.txt": HEADER.format(n=1) + f"1000 0 0 0 {480 * 640}\n",
        "unorganised.txt": "FIELDS x y z\nWIDTH 2\nHEIGHT 1\nDATA ascii\n1 0 0\n2 0 0\n",
    }
    reasons = {"binary.txt": "only ascii", "noxyz.txt": "x, y and z", "text.txt": "no DATA line",
               "outside.txt": "do not fit", "unorganised.txt": "must be organised"}
    for name, text in cases.items():
        (tmp_path / name).write_text(text)
        with pytest.raises(InputError, match=reasons[name]):
            read_depth(tmp_path / name)
    with pytest.raises(InputError, match="no such point cloud"):
        read_depth(tmp_path / "pcd9999.txt")


def test_an_organised_cloud_is_read_in_pixel_order(tmp_path):
    (tmp_path / "c.txt").write_text("FIELDS x y z\nWIDTH 3\nHEIGHT 2\nDATA ascii\n"
                                    + "".join(f"{1000 + k} 0 0\n" for k in range(6)))
    np.testing.assert_allclose(point_cloud_depth(tmp_path / "c.txt"), [[1.0, 1.001, 1.002], [1.003, 1.004, 1.005]],
                               rtol=1e-6)


def test_cornell_as_published_converts_to_the_tiffs_the_peers_read(cornell_sample, tmp_path):
    """A real image and its d.tiff made into a cloud with the Kinect's dropouts: convert writes d.tiff back."""
    src = next(p.parent for p in sorted(cornell_sample.rglob("pcd0100r.png")))
    published = tmp_path / "published" / "01"
    published.mkdir(parents=True)
    for suffix in ("r.png", "cpos.txt", "cneg.txt"):
        (published / f"pcd0100{suffix}").write_bytes((src / f"pcd0100{suffix}").read_bytes())
    depth = read_depth(src / "pcd0100d.tiff")
    seen = np.random.default_rng(2).random(depth.shape) > 0.1
    write_cloud(published / "pcd0100.txt", depth, seen)
    (sample,) = CornellDataset(tmp_path / "published")
    assert sample.depth == "01/pcd0100.txt"  # what pairs, annotate and the exports read
    summary = convert(tmp_path / "published", tmp_path / "cornell", to="cornell")
    assert summary["with_depth"] == 1
    (out,) = sorted((tmp_path / "cornell").rglob("pcd*d.tiff"))
    back = read_depth(out)
    assert back.shape == depth.shape
    assert np.abs(back[seen] - depth[seen]).max() < 1e-5
    # The dropped pixels are filled from their neighbours: on the real frame within a few mm of the original.
    assert np.median(np.abs(back[~seen] - depth[~seen])) < 0.005
