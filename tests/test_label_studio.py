"""The Label Studio round trip: exact geometry both ways, and reviews read back as the person left them."""

import copy
import json

import numpy as np
import pyarrow as pa
import pytest
from peer_layout import assert_cornell_tree

from pix2grasp.datasets import CornellDataset, convert, read_table
from pix2grasp.datasets.geometry import corners_to_params, params_to_corners
from pix2grasp.datasets.images import write_depth, write_rgb
from pix2grasp.datasets.label_studio import label_studio_to_corners, params_to_label_studio
from pix2grasp.datasets.tables import CORNER_COLUMNS, write_table

SIZES = [(640, 480), (1024, 1024), (300, 500)]


def _same_rectangle(a, b, atol=1e-6):
    """Same four corners in the same cyclic order, starting at p0 or (turned by 180 deg) at p2."""
    return np.abs(a - b).max() < atol or np.abs(a - np.roll(b, 2, axis=0)).max() < atol


@pytest.mark.parametrize("width,height", SIZES)
@pytest.mark.parametrize("rotation", [-89.0, -45.0, -0.5, 0.0, 30.0, 89.9, 90.0, 135.0, 179.0])
def test_a_label_studio_rectangle_has_the_documented_geometry(width, height, rotation):
    # 20 % of the width wide, 5 % of the height high, anchored at (30 %, 40 %) before rotation.
    c = label_studio_to_corners([[30.0, 40.0, 20.0, 5.0, rotation]], width, height)[0]
    anchor = np.array([0.3 * width, 0.4 * height])
    np.testing.assert_allclose(c[0], anchor, atol=1e-9)  # the anchor is p0 and does not move
    w, h = 0.2 * width, 0.05 * height
    np.testing.assert_allclose([np.linalg.norm(c[1] - c[0]), np.linalg.norm(c[2] - c[1])], [w, h], atol=1e-9)
    # Clockwise on screen: in y-down pixels p0 -> p1 points at +rotation; the jaws are the short sides.
    d = c[1] - c[0]
    assert abs(((np.degrees(np.arctan2(d[1], d[0])) - rotation) + 180) % 360 - 180) < 1e-9
    # Rotation turns the rectangle about the anchor: the far corner is where the turned diagonal ends.
    r = np.radians(rotation)
    far = anchor + np.array([[np.cos(r), -np.sin(r)], [np.sin(r), np.cos(r)]]) @ [w, h]
    np.testing.assert_allclose(c[2], far, atol=1e-9)
    # And back: a pix2grasp rectangle through Label Studio's values gives the same corners.
    back = label_studio_to_corners(params_to_label_studio(corners_to_params(c[None]), width, height), width, height)
    assert _same_rectangle(back[0], c)


def _make_annotations(tmp_path):
    """Three images of three sizes, 2-3 candidates each, as an annotation table."""
    root = tmp_path / "tree"
    rows = []
    rng = np.random.default_rng(3)
    for k, (width, height) in enumerate(SIZES):
        image_id = f"pcd{100 + k:04d}"
        rel = f"01/{image_id}r.png"
        write_rgb(root / rel, np.full((height, width, 3), 180, np.uint8))
        write_depth(root / "01" / f"{image_id}d.tiff", np.full((height, width), 0.7, np.float32))
        for j in range(3 - (k == 1)):
            theta = np.radians(rng.uniform(-89, 89))
            p = np.array([rng.uniform(100, width - 100), rng.uniform(100, height - 100), theta, 15.0, 45.0 + j])
            c = params_to_corners(p)[0].reshape(-1)
            rows.append({"image_id": image_id, "image": rel, "label": "positive", "rect_index": j,
                         **dict(zip("x y theta h w".split(), p)), **dict(zip(CORNER_COLUMNS, c)),
                         "source": "pix2pix", "status": "ok", "score": 0.9 - 0.1 * j})
    rows.append({**rows[0], "rect_index": 5, "status": "no_plate_pixels", "score": 0.0})
    table = pa.Table.from_pylist(rows).replace_schema_metadata({"root": str(root)})
    return write_table(tmp_path / "annotations.parquet", table)


def _export(tasks, edit):
    """Tasks as Label Studio exports them after a review: one annotation each, made from the prediction."""
    out = []
    for n, task in enumerate(tasks):
        result = copy.deepcopy(task["predictions"][0]["result"])
        for r in result:
            r.pop("score")
            r["origin"] = "prediction"
        out.append({"id": n + 1, "data": task["data"], "predictions": [n + 1],
                    "annotations": [{"id": 100 + n, "completed_by": 1, "was_cancelled": False, "ground_truth": False,
                                     "result": edit(n, result), "lead_time": 3.2}]})
    return out


def test_round_trip_through_label_studio_keeps_every_decision(tmp_path):
    ann = _make_annotations(tmp_path)
    s = convert(ann, tmp_path / "ls", to="label-studio")
    assert s["tasks"] == 3 and s["predictions"] == 8
    tasks = json.loads((tmp_path / "ls" / "tasks.json").read_text())
    assert "canRotate=\"true\"" in (tmp_path / "ls" / "config.xml").read_text()
    for t in tasks:
        scores = [r["score"] for r in t["predictions"][0]["result"]]
        assert scores == sorted(scores, reverse=True)  # best first
        assert t["data"]["image"].startswith("/data/local-files/?d=tree/01/pcd")

    edited = []

    def edit(n, result):
        if n == 0:  # move and turn the second, reject the third by label, keep the first
            result[1]["value"]["x"] += 1.0
            result[1]["value"]["rotation"] = (result[1]["value"]["rotation"] + 10) % 360
            edited.append(result[1])
            result[2]["value"]["rectanglelabels"] = ["not a grasp"]
        if n == 1:  # delete the second suggestion, add one of the person's own at 179 degrees
            del result[1]
            result.append({"id": "Xy12ab", "from_name": "grasp", "to_name": "image", "type": "rectanglelabels",
                           "original_width": 1024, "original_height": 1024, "image_rotation": 0, "origin": "manual",
                           "value": {"x": 50, "y": 50, "width": 4, "height": 2, "rotation": 179,
                                     "rectanglelabels": ["grasp"]}})
        return result

    export = tmp_path / "export.json"
    export.write_text(json.dumps(_export(tasks, edit)))
    back = convert(export, tmp_path / "reviewed")
    assert back["reviews"] == {"accepted": 5, "edited": 1, "added": 1, "rejected": 2}
    assert back["acceptance"] == 5 / 8
    assert assert_cornell_tree(tmp_path / "reviewed") == 3
    rows = read_table(tmp_path / "reviewed" / "labels.parquet").to_pylist()
    src = {(r["image_id"], r["rect_index"]): r for r in read_table(ann).to_pylist() if r["status"] == "ok"}
    for r in rows:
        if r["review"] == "accepted":  # untouched predictions come back exactly
            want = src[(r["source_image_id"], r["prediction"])]
            got = np.array([r[k] for k in CORNER_COLUMNS]).reshape(4, 2)
            assert _same_rectangle(got, np.array([want[k] for k in CORNER_COLUMNS]).reshape(4, 2))
            assert r["label"] == "positive" and r["centre_shift_px"] < 1e-6
        if r["review"] == "edited":
            assert r["label"] == "positive" and r["prediction"] == 1
            v = edited[0]["value"]
            person = label_studio_to_corners([[v[k] for k in ("x", "y", "width", "height", "rotation")]], 640, 480)[0]
            got = np.array([r[k] for k in CORNER_COLUMNS]).reshape(4, 2)
            assert _same_rectangle(got, person, atol=1e-9)  # the person's geometry, exactly
            want = src[("pcd0100", 1)]
            assert abs(r["angle_change_deg"] - 10) < 1e-6
            assert abs(r["centre_shift_px"] - np.hypot(r["x"] - want["x"], r["y"] - want["y"])) < 1e-9
        if r["review"] == "added":
            assert r["prediction"] is None and r["image_id"] == "pcd0101"
            assert abs(np.degrees(r["theta"]) - (179 - 180)) < 1e-9 and abs(r["w"] - 40.96) < 1e-9
    rejected = sorted((r["source_image_id"], r["prediction"]) for r in rows if r["review"] == "rejected")
    assert rejected == [("pcd0100", 2), ("pcd0101", 1)]
    assert all(r["label"] == "negative" for r in rows if r["review"] == "rejected")
    by_id = {x.image_id: x for x in CornellDataset(tmp_path / "reviewed")}
    assert [len(by_id[k].positives) for k in ("pcd0100", "pcd0101", "pcd0102")] == [2, 2, 3]
    assert [len(by_id[k].negatives) for k in ("pcd0100", "pcd0101", "pcd0102")] == [1, 1, 0]


def test_evaluate_reports_the_review(tmp_path):
    from click.testing import CliRunner

    from pix2grasp.cli import main

    ann = _make_annotations(tmp_path)
    convert(ann, tmp_path / "ls", to="label-studio")
    tasks = json.loads((tmp_path / "ls" / "tasks.json").read_text())

    def edit(n, result):
        if n == 2:
            result[0]["value"]["y"] += 2.0  # 10 px down on a 500 px high image
        return result

    (tmp_path / "e.json").write_text(json.dumps(_export(tasks, edit)))
    convert(tmp_path / "e.json", tmp_path / "reviewed")
    r = CliRunner().invoke(main, ["evaluate", str(ann), str(tmp_path / "reviewed" / "labels.parquet"), "--json"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout.splitlines()[0])
    assert s["accuracy"] == 1.0
    review = s["review"]
    assert review["reviews"] == {"accepted": 7, "edited": 1, "added": 0, "rejected": 0}
    assert review["acceptance"] == 7 / 8
    assert abs(review["edited_centre_shift_px"]["median"] - 10.0) < 1e-6
    assert review["edited_angle_change_deg"]["max"] < 1e-6


def test_a_task_without_annotation_is_named_and_skipped(tmp_path):
    ann = _make_annotations(tmp_path)
    convert(ann, tmp_path / "ls", to="label-studio")
    tasks = _export(json.loads((tmp_path / "ls" / "tasks.json").read_text()), lambda n, r: r)
    tasks[1]["annotations"][0]["was_cancelled"] = True
    (tmp_path / "e.json").write_text(json.dumps(tasks))
    s = convert(tmp_path / "e.json", tmp_path / "reviewed")
    assert s["reviewed"] == 2 and "1 tasks not reviewed" in s["skipped"]


def test_a_kept_suggestion_with_a_new_region_id_is_still_accepted(tmp_path):
    ann = _make_annotations(tmp_path)
    convert(ann, tmp_path / "ls", to="label-studio")

    def edit(n, result):
        result[0]["id"] = f"new{n}"  # some editors give every region a fresh id when a prediction is kept
        return result

    (tmp_path / "e.json").write_text(json.dumps(_export(json.loads((tmp_path / "ls" / "tasks.json").read_text()), edit)))
    s = convert(tmp_path / "e.json", tmp_path / "reviewed")
    assert s["reviews"] == {"accepted": 8, "edited": 0, "added": 0, "rejected": 0}


def test_live_round_trip_with_a_real_label_studio(tmp_path):
    """Runs benchmarks/label_studio_live.py when Label Studio is installed (LABEL_STUDIO or PATH)."""
    import os
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    exe = os.environ.get("LABEL_STUDIO") or shutil.which("label-studio")
    if not exe:
        pytest.skip("label-studio is not installed (set LABEL_STUDIO to its executable to run this check)")
    ann = _make_annotations(tmp_path)
    script = Path(__file__).resolve().parent.parent / "benchmarks" / "label_studio_live.py"
    r = subprocess.run([sys.executable, str(script), str(ann), str(tmp_path / "live"), "--tasks", "3"],
                       env={**os.environ, "LABEL_STUDIO": exe}, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "round trip exact" in r.stdout
