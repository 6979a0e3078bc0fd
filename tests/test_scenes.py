import hashlib
import json

import cv2
import numpy as np
import pyarrow.parquet as pq
import pytest

from pix2grasp.datasets import CornellDataset, corners_to_params
from pix2grasp.datasets.cameras import CameraSetup
from pix2grasp.datasets.gripper import Gripper
from pix2grasp.datasets.problems import InputError
from pix2grasp.generators.scenes.grasps import grasps_from_mask
from pix2grasp.generators.scenes.checks import validate_scenes
from pix2grasp.generators.scenes.render import generate_scenes


def _box_mask(angle_deg, size=(120, 60), shape=(300, 300)):
    m = np.zeros(shape, np.uint8)
    box = cv2.boxPoints(((150, 150), size, angle_deg))
    cv2.fillPoly(m, [np.round(box).astype(np.int32)], 1)
    return m.astype(bool), box


@pytest.mark.parametrize("angle", [0, 17, 33, 45, 71, 90])
def test_a_box_is_grasped_across_opposite_faces(angle):
    mask, box = _box_mask(angle)
    labels = grasps_from_mask(mask, px_per_m=1000.0, gripper=Gripper(0.10, 0.02, 0.008))
    assert 2 <= len(labels.positives) <= 10
    short_edge = box[1] - box[0] if np.linalg.norm(box[1] - box[0]) < np.linalg.norm(box[2] - box[1]) else box[2] - box[1]
    normal = np.arctan2(short_edge[1], short_edge[0])  # the long faces' normal runs along the short edge
    theta = labels.positive_params[:, 2]
    err = np.degrees(np.abs((theta - normal + np.pi / 2) % np.pi - np.pi / 2))
    assert err.max() < 3.0
    # Opening = the 60 px side plus clearance on both sides; fits the 100 px stroke.
    assert np.all(labels.positive_params[:, 4] > 60) and np.all(labels.positive_params[:, 4] <= 100)
    # Plates beside the object: no object pixel under either plate edge.
    c = labels.positives
    for a, b in ((1, 2), (3, 0)):
        t = np.linspace(0, 1, 20)[None, :, None]
        line = c[:, a, None] + t * (c[:, b, None] - c[:, a, None])
        assert not mask[np.floor(line[..., 1]).astype(int), np.floor(line[..., 0]).astype(int)].any()


def test_negatives_are_failures():
    mask, _ = _box_mask(20)
    labels = grasps_from_mask(mask, px_per_m=1000.0, rng=np.random.default_rng(1))
    assert len(labels.negatives) >= 2
    p = labels.negative_params
    for params, reason in zip(p, labels.negative_reasons):
        assert reason in ("too_wide", "plate_on_object", "not_antipodal")
        if reason == "too_wide":
            assert params[4] > 100


def test_a_ring_gets_rim_grasps():
    m = np.zeros((300, 300), np.uint8)
    cv2.circle(m, (150, 150), 60, 1, -1)
    cv2.circle(m, (150, 150), 42, 0, -1)
    labels = grasps_from_mask(m.astype(bool), px_per_m=1000.0)
    assert len(labels.positives) >= 2
    # Too wide to grasp whole (120 px > 100 px): each grasp closes on one 18 px wall.
    assert np.all(labels.positive_params[:, 4] < 60)


def _digest(root):
    h = hashlib.sha256()
    for f in sorted(root.rglob("*")):
        if f.is_file() and f.suffix in (".png", ".txt", ".tiff") and f.name != "preview.png":
            h.update(f.relative_to(root).as_posix().encode())
            h.update(f.read_bytes())
    return h.hexdigest()


def test_scenes_are_deterministic_resumable_and_readable(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    s = generate_scenes(a, 4, seed=5, workers=1, progress=False, preview=True)
    generate_scenes(b, 4, seed=5, workers=2, progress=False)
    assert _digest(a) == _digest(b)
    assert s["images"] == 4 and (a / "preview.png").is_file()
    # Resume: remove one finished image and its record; only that one is rendered again.
    (a / ".meta" / "pcd0102.json").unlink()
    (a / "01" / "pcd0102r.png").unlink()
    again = generate_scenes(a, 4, seed=5, progress=False)
    assert again["rendered"] == 1 and again["skipped"] == 3
    assert _digest(a) == _digest(b)
    # Another seed or look would leave the finished images of this one beside its own: refused before any work.
    with pytest.raises(InputError, match="seed 5 -> 6"):
        generate_scenes(a, 5, seed=6, progress=False)
    with pytest.raises(InputError, match="look 'plain' -> 'photo'"):
        generate_scenes(a, 5, seed=5, look="photo", progress=False)
    assert _digest(a) == _digest(b)
    # The Cornell tree reads back, with 2-10 positives per image and object ids.
    samples = list(CornellDataset(a))
    assert len(samples) == 4
    assert all(2 <= len(x.positives) <= 10 for x in samples)
    assert len({x.object_id for x in samples}) == 4
    objects = pq.read_table(a / "objects.parquet").to_pylist()
    assert {o["category"] for o in objects} <= {"regular", "irregular", "hollow"}
    for o in objects:
        r, g, bl = o["colour"]
        assert not (g > 0.6 and r < 0.4 and bl < 0.4)  # never green
    setup = CameraSetup.from_json(a / "camera.json")
    assert setup.intrinsics.width == 640 and setup.intrinsics.height == 480
    report = validate_scenes(a)
    assert report["valid"] >= 0.95
    sizes = [corners_to_params(x.positives)[:, 4] for x in samples]
    assert all(np.all(w > 0) for w in sizes)


def test_anukul_camera_pose_is_the_papers(tmp_path):
    generate_scenes(tmp_path, 1, seed=2, camera="anukul", progress=False)
    setup = CameraSetup.from_json(tmp_path / "camera.json")
    T = setup.T_world_camera
    assert setup.frame == "baxter_base"
    assert T[2, 3] - setup.table_height == pytest.approx(0.5)
    assert np.degrees(np.arcsin(-T[2, 2])) == pytest.approx(45.0)  # optical axis pitched 45 deg down
    assert setup.intrinsics.fx == pytest.approx(615.0)
    record = json.loads(next((tmp_path / ".meta").glob("*.json")).read_text())
    x, y = record["position"][:2]
    assert abs(x - 0.65) <= 0.2 and abs(y - 0.25) <= 0.2  # inside the 40 cm workspace


def test_bad_arguments_fail_before_any_work(tmp_path):
    with pytest.raises(ValueError, match="unknown categories"):
        generate_scenes(tmp_path, 2, categories="regular,squishy", progress=False)
    with pytest.raises(ValueError, match="unknown camera"):
        generate_scenes(tmp_path, 2, camera="kinect", progress=False)
    with pytest.raises(ValueError, match="at least 1"):
        generate_scenes(tmp_path, 0, progress=False)
    assert not (tmp_path / "camera.json").exists()


def test_the_photo_look_changes_the_pixels_only(tmp_path):
    from pix2grasp.datasets.images import read_depth, read_rgb
    from pix2grasp.datasets.objects import object_mask

    generate_scenes(tmp_path / "plain", 3, seed=5, progress=False)
    generate_scenes(tmp_path / "photo", 3, seed=5, look="photo", progress=False)
    plain, photo = list(CornellDataset(tmp_path / "plain")), list(CornellDataset(tmp_path / "photo"))
    for a, b in zip(plain, photo):
        assert np.array_equal(a.positives, b.positives) and np.array_equal(a.negatives, b.negatives)
        assert np.array_equal(read_depth(a.root / a.depth), read_depth(b.root / b.depth))
        ra, rb = read_rgb(a.image_path), read_rgb(b.image_path)
        assert np.abs(ra.astype(int) - rb.astype(int)).mean() > 3
        truth = cv2.imread(str(b.image_path).replace("r.png", "mask.png"), cv2.IMREAD_GRAYSCALE) > 0
        found = object_mask(rb)
        assert (found & truth).sum() / (found | truth).sum() > 0.5  # the object still stands out
    with pytest.raises(ValueError, match="look"):
        generate_scenes(tmp_path / "x", 1, look="painted", progress=False)
