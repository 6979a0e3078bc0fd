from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from pix2grasp.datasets import (CornellDataset, InputError, Problems, convert, read_cornell_rectangles,
                                read_samples, write_cornell_rectangles)
from pix2grasp.datasets.geometry import params_to_corners


def _image(path: Path):
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.full((48, 64, 3), 200, np.uint8)).save(path)


def test_nan_rows_empty_cneg_trailing_spaces_and_crlf(tmp_path):
    _image(tmp_path / "01" / "pcd0132r.png")
    (tmp_path / "01" / "pcd0132cpos.txt").write_bytes(
        b"1 2 \r\n3 4 \r\n5 6\r\n7 8\r\nNaN NaN\r\n1 1\r\n2 2\r\n3 3\r\n9.5 10 \r\n11 12\r\n13 14\r\n15 16\r\n"
    )
    (tmp_path / "01" / "pcd0132cneg.txt").write_bytes(b"")
    problems = Problems(echo=None)
    ds = CornellDataset(tmp_path, problems)
    s = ds[0]
    assert s.image_id == "pcd0132" and s.image == "01/pcd0132r.png"
    assert s.positives.shape == (2, 4, 2)
    assert s.positives[1, 0].tolist() == [9.5, 10.0]
    assert s.negatives.shape == (0, 4, 2)
    assert problems.counts["NaN rectangles"] == 1


def test_bad_files_are_named_and_the_batch_goes_on(tmp_path):
    for i in (100, 101, 102):
        _image(tmp_path / "01" / f"pcd0{i}r.png")
    write_cornell_rectangles(tmp_path / "01" / "pcd0100cpos.txt", params_to_corners([10, 10, 0, 5, 10]))
    (tmp_path / "01" / "pcd0101cpos.txt").write_text("1 2\n3 4\n5 6\n")
    (tmp_path / "01" / "pcd0102cpos.txt").write_text("1 2\n3 x\n5 6\n7 8\n")
    messages = []
    problems = Problems(echo=messages.append)
    samples = list(CornellDataset(tmp_path, problems))
    assert [s.image_id for s in samples] == ["pcd0100"]
    assert problems.counts["bad label files"] == 2
    assert any("pcd0101cpos.txt" in m and "not a multiple of 4" in m for m in messages)
    assert any("pcd0102cpos.txt" in m and "line 2 is not numeric" in m for m in messages)
    assert "2 bad label files" in problems.summary()


def test_missing_and_empty_folders(tmp_path):
    with pytest.raises(InputError, match="no such folder"):
        CornellDataset(tmp_path / "nope")
    with pytest.raises(InputError, match="no labelled images"):
        CornellDataset(tmp_path)


def test_writer_round_trips_exactly(tmp_path):
    rng = np.random.default_rng(0)
    c = rng.uniform(0, 640, (7, 4, 2))
    write_cornell_rectangles(tmp_path / "pcd0001cpos.txt", c)
    np.testing.assert_array_equal(read_cornell_rectangles(tmp_path / "pcd0001cpos.txt"), c)


def test_image_writes_keep_every_pixel(tmp_path):
    from pix2grasp.datasets.images import read_rgb, write_rgb

    # Scenes and pairs are written at PNG's fastest level: still every pixel, and an atomic write.
    img = np.random.default_rng(0).integers(0, 256, (48, 64, 3), dtype=np.uint8)
    write_rgb(tmp_path / "a.png", img)
    np.testing.assert_array_equal(read_rgb(tmp_path / "a.png"), img)
    assert Image.open(tmp_path / "a.png").format == "PNG" and sorted(p.name for p in tmp_path.iterdir()) == ["a.png"]
    write_rgb(tmp_path / "a.jpg", img)
    assert Image.open(tmp_path / "a.jpg").format == "JPEG"


def _count_rectangles(path: Path) -> int:
    lines = [ln for ln in path.read_text().splitlines() if ln.strip()]
    return sum(1 for k in range(0, len(lines), 4) if "nan" not in " ".join(lines[k:k + 4]).lower())


def test_real_cornell_sample_counts_and_parquet_round_trip(cornell_sample, tmp_path):
    samples, fmt = read_samples(cornell_sample)
    assert fmt == "cornell" and len(samples) == 60
    assert sum(len(s.positives) for s in samples) == 291 and sum(len(s.negatives) for s in samples) == 172
    for s in samples:
        folder = cornell_sample / Path(s.image).parent
        assert len(s.positives) == _count_rectangles(folder / f"{s.image_id}cpos.txt")
        assert len(s.negatives) == _count_rectangles(folder / f"{s.image_id}cneg.txt")
    convert(cornell_sample, tmp_path / "c.parquet")
    convert(tmp_path / "c.parquet", tmp_path / "back")
    for s in samples:
        for kind, c in (("cpos", s.positives), ("cneg", s.negatives)):
            back = read_cornell_rectangles(tmp_path / "back" / Path(s.image).parent / f"{s.image_id}{kind}.txt")
            np.testing.assert_array_equal(back, c)


def test_object_ids_from_z_txt(tmp_path):
    for i in (100, 101):
        _image(tmp_path / "01" / f"pcd0{i}r.png")
        write_cornell_rectangles(tmp_path / "01" / f"pcd0{i}cpos.txt", params_to_corners([10, 10, 0, 5, 10]))
    (tmp_path / "z.txt").write_text("100 7 mug\n101 8 banana\n")
    assert [s.object_id for s in CornellDataset(tmp_path)] == ["7", "8"]
