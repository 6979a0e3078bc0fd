import io

import cv2
import numpy as np
import pytest
from PIL import Image

from pix2grasp.annotator.extraction import extract_pose
from pix2grasp.annotator.routing import refine, route, translate_to_centroid
from pix2grasp.datasets.geometry import angle_difference, params_to_corners
from pix2grasp.datasets.objects import centroid, geometric_grasp, object_mask, object_shape
from pix2grasp.datasets.drawing import RectangleStyle, draw_rectangles


def _table(h=240, w=320, seed=0):
    rng = np.random.default_rng(seed)
    return np.clip(225 + rng.normal(0, 3, (h, w, 3)), 0, 255).astype(np.uint8)


def _jpeg(img, q=75):
    b = io.BytesIO()
    Image.fromarray(img).save(b, "JPEG", quality=q)
    return np.asarray(Image.open(b).convert("RGB"))


def _round_trip(images, n, seed):
    rng = np.random.default_rng(seed)
    errors = []
    for k in range(n):
        img = images[k % len(images)]
        H, W = img.shape[:2]
        h, w = rng.uniform(10, 40), rng.uniform(20, 90)
        m = max(h, w) / 2 + 5
        p = [rng.uniform(m, W - m), rng.uniform(m, H - m), rng.uniform(-np.pi / 2, np.pi / 2), h, w]
        t = int(rng.integers(1, 4))
        g = draw_rectangles(img, params_to_corners(p), RectangleStyle(thickness=t))
        mode = k % 3
        if mode == 1:
            g = cv2.blur(g, (3, 3))
        elif mode == 2:
            g = _jpeg(g)
        e = extract_pose(g, original=img, thickness=t)
        if not e.ok:
            errors.append((np.inf, np.inf))
            continue
        errors.append((np.hypot(e.params[0] - p[0], e.params[1] - p[1]),
                       np.degrees(angle_difference(e.params[2], p[2]))))
    return np.array(errors)


def test_extraction_round_trip_on_synthetic_tables():
    e = _round_trip([_table(seed=s) for s in range(3)], 150, seed=1)
    ok = (e[:, 0] <= 2) & (e[:, 1] <= 2)
    assert ok.mean() >= 0.98
    assert np.median(e[ok, 0]) < 0.5 and np.median(e[ok, 1]) < 0.5


def test_extraction_round_trip_on_real_cornell(cornell_sample):
    from pix2grasp.datasets import CornellDataset

    images = [s.read_image() for s in CornellDataset(cornell_sample)]
    e = _round_trip(images, 200, seed=2)
    ok = (e[:, 0] <= 2) & (e[:, 1] <= 2)
    assert ok.mean() >= 0.98


def test_long_close_plates_are_not_split_across_the_middle():
    img = _table()
    p = [160, 120, 0.4, 70, 18]  # plates much longer than the opening
    e = extract_pose(draw_rectangles(img, params_to_corners(p)), img)
    assert e.ok and np.degrees(angle_difference(e.params[2], 0.4)) < 2
    assert e.params[3] == pytest.approx(70, abs=2) and e.params[4] == pytest.approx(18, abs=2)


def test_a_stray_speck_does_not_swing_the_pose():
    img = _table()
    p = [150, 110, -0.3, 20, 60]
    g = draw_rectangles(img, params_to_corners(p))
    g[20:23, 290:293] = (0, 255, 0)  # a green speck far away
    e = extract_pose(g, img)
    assert e.ok and np.hypot(e.params[0] - 150, e.params[1] - 110) < 2


def test_failures_are_named():
    img = _table()
    assert extract_pose(img).status == "no_plate_pixels"
    blob = img.copy()
    cv2.circle(blob, (100, 100), 12, (0, 255, 0), -1)
    cv2.circle(blob, (200, 100), 12, (0, 255, 0), -1)
    assert extract_pose(blob).status in ("not_line_like", "no_opening_edge")
    # Green that belongs to the input is not a plate.
    green_object = img.copy()
    green_object[100:140, 100:160] = (20, 200, 30)
    assert extract_pose(green_object, original=green_object).status == "no_plate_pixels"
    # A rectangle drawn away from the object is off the object.
    mask = np.zeros(img.shape[:2], bool)
    mask[10:40, 10:40] = True
    g = draw_rectangles(img, params_to_corners([220, 180, 0, 20, 50]))
    assert extract_pose(g, img, object_mask=mask).status == "off_object"


def test_object_mask_centroid_and_routing():
    img = _table()
    cv2.rectangle(img, (100, 80), (180, 120), (180, 30, 40), -1)
    cv2.circle(img, (20, 20), 6, (40, 40, 40), -1)  # clutter in the corner
    mask = object_mask(img)
    assert mask[100, 140] and not mask[20, 20]
    c = centroid(mask)
    assert c == pytest.approx([140.5, 100.5], abs=1.0)
    shape = object_shape(mask)
    assert route(shape) == ("regular", "solid")
    # About 40 px across its minor axis: irregular for jaws that span a pixel less, regular for exactly that.
    assert shape.minor_length == pytest.approx(41, abs=3)
    across = shape.minor_length
    too_wide = f"minor extent {across:.0f} px wider than {across - 1:.0f} px"
    assert route(shape, max_width=across - 1) == ("irregular", too_wide)
    assert route(shape, max_width=across) == ("regular", "solid")
    ring = _table()
    cv2.circle(ring, (160, 120), 50, (30, 30, 160), -1)
    cv2.circle(ring, (160, 120), 30, (225, 225, 225), -1)
    kind, why = route(object_shape(object_mask(ring)))
    assert kind == "irregular" and "holes" in why
    u_shape = _table()
    cv2.rectangle(u_shape, (100, 60), (120, 180), (30, 30, 160), -1)
    cv2.rectangle(u_shape, (200, 60), (220, 180), (30, 30, 160), -1)
    cv2.rectangle(u_shape, (100, 160), (220, 180), (30, 30, 160), -1)
    u = object_shape(object_mask(u_shape))
    assert route(u)[0] == "irregular"
    # Its slot dents it 100 px deep: no dent limit a ragged edge needs makes it solid.
    assert u.concavity == pytest.approx(100, abs=3) and route(u, max_concavity=6.0)[0] == "irregular"
    assert shape.concavity < 1.5  # the box: convex


def _two_tone_box_on_a_tilted_table(white_half=True):
    """A box whose left half is red and right half table-white, and the depth that shows all of it."""
    img = _table()
    cv2.rectangle(img, (100, 80), (139, 160), (180, 30, 40), -1)
    if not white_half:
        cv2.rectangle(img, (140, 80), (180, 160), (180, 30, 40), -1)
    yy, xx = np.mgrid[0:240, 0:320]
    depth = 1.0 + 0.0004 * yy + 0.0001 * xx  # a table seen at a slant
    depth[80:161, 100:181] -= 0.06  # the box stands 6 cm above it
    return img, depth.astype(np.float32)


def test_depth_completes_the_mask_of_a_box_as_white_as_the_table():
    from pix2grasp.datasets.objects import find_foreground, height_above_table, pick_object, table_height

    img, depth = _two_tone_box_on_a_tilted_table()
    colour, completed = object_mask(img), object_mask(img, depth=depth)
    assert colour[120, 120] and not colour[120, 165]  # colour sees only the red half
    assert completed[120, 120] and completed[120, 165] and not completed[200, 40]
    assert object_shape(completed).centroid == pytest.approx([140.5, 120.5], abs=1.5)
    height, scatter = height_above_table(depth, ~completed)
    assert height[120, 160] == pytest.approx(0.06, abs=1e-3) and abs(height[200, 300]) < 1e-3 and scatter < 1e-3
    # Where depth adds nothing the mask is the colour one, and a missing depth reading is no object.
    solid_img, solid_depth = _two_tone_box_on_a_tilted_table(white_half=False)
    assert np.array_equal(object_mask(solid_img, depth=solid_depth), object_mask(solid_img))
    holed = depth.copy()
    holed[10:30, 10:30] = 0.0
    assert np.array_equal(object_mask(img, depth=holed), completed)
    with pytest.raises(ValueError, match="depth of shape"):
        object_mask(img, depth=depth[:100])
    # Found once, picked from for each point, as annotate does for each candidate: the same masks and height.
    found = find_foreground(img, depth)
    for point in ((120, 120), (165, 120), (10, 10), None):
        assert np.array_equal(pick_object(found, point), object_mask(img, point, depth=depth))
    assert np.array_equal(found.height, table_height(img, depth), equal_nan=True)


def test_translation_refinement_and_baseline():
    p = translate_to_centroid([10, 10, 0.3, 20, 40], [50, 60])
    assert p[0, :2].tolist() == [50, 60] and p[0, 2] == pytest.approx(0.3)
    assert refine(p, "fixed", h=15, w=33)[0, 3:].tolist() == [15, 33]
    mask = np.zeros((100, 100), bool)
    mask[40:60, 20:80] = True  # 60 wide, 20 tall
    measured = refine([[50, 50, np.pi / 2, 10, 5]], "measured", mask=mask, clearance=5)
    assert measured[0, 4] == pytest.approx(20 + 1 + 10, abs=1.5)
    g = geometric_grasp(object_shape(mask), h=12)
    assert np.degrees(angle_difference(g[2], np.pi / 2)) < 1  # opening across the minor axis
    assert g[:2] == pytest.approx([50, 50], abs=0.6)


def test_a_filled_mark_is_read_by_its_moments_only_when_asked():
    from pix2grasp.annotator.extraction import read_filled_mark

    img = np.full((128, 128, 3), 190, np.uint8)
    img[40:90, 50:80] = (120, 30, 60)  # the object
    truth = np.array([64.0, 66.0, 0.6, 12.0, 36.0])
    painted = img.copy()
    cv2.fillPoly(painted, [np.round(params_to_corners(truth)[0]).astype(np.int32)], (255, 255, 0))
    assert extract_pose(painted, img).status != "ok"  # Algorithm 1 needs plate edges
    e = extract_pose(painted, img, filled=True)
    assert e.ok and e.details["mark"] == "filled" and e.score <= 0.25
    assert np.abs(e.params[:2] - truth[:2]).max() < 1.0
    assert np.degrees(angle_difference(e.params[2], truth[2])) < 3.0
    assert e.params[3:] == pytest.approx(truth[3:], rel=0.15)
    assert read_filled_mark(img, img).status == "no_plate_pixels"  # nothing painted
    outline = extract_pose(draw_rectangles(img, params_to_corners(truth)), img, filled=True)
    assert outline.ok and "mark" not in outline.details  # outlines still go through Algorithm 1
