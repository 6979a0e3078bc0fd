import json
import shutil
from dataclasses import replace

import numpy as np
import pyarrow.parquet as pq
import pytest
from click.testing import CliRunner
from peer_layout import assert_cornell_tree
from point_cloud_files import write_cloud

from pix2grasp.annotator.annotate import annotate, cluster_candidates, label_image
from pix2grasp.cli import main
from pix2grasp.datasets import CornellDataset, read_cornell_rectangles
from pix2grasp.datasets.crop import SquareCrop
from pix2grasp.datasets.geometry import angle_difference, params_to_corners
from pix2grasp.datasets.images import read_depth, write_rgb
from pix2grasp.datasets.problems import InputError
from pix2grasp.datasets.tables import read_table
from pix2grasp.datasets.drawing import RectangleStyle, draw_rectangles
from pix2grasp.generators.pix2pix.config import TrainConfig
from pix2grasp.generators.pix2pix.training import train


@pytest.fixture(scope="module")
def tiny_model(tiny_pairs, tmp_path_factory):
    run = tmp_path_factory.mktemp("run")
    train(tiny_pairs, run, TrainConfig.paper(steps=2, save_every=2, patch=16, ngf=4, ndf=4, batch_size=2, val_images=2),
          device="cpu", progress=False)
    return run / "best.pt"


def test_extract_command_reads_drawn_rectangles(tiny_scenes, tmp_path):
    samples = list(CornellDataset(tiny_scenes))[:4]
    drawn, plain = tmp_path / "drawn", tmp_path / "plain"
    for s in samples:
        img = s.read_image()
        write_rgb(plain / f"{s.image_id}r.png", img)
        write_rgb(drawn / f"{s.image_id}r.png", draw_rectangles(img, s.positives[:1]))
    r = CliRunner().invoke(main, ["extract", str(drawn), str(tmp_path / "out"), "--inputs", str(plain)])
    assert r.exit_code == 0, r.output
    for s in samples:
        got = read_cornell_rectangles(tmp_path / "out" / f"{s.image_id}cpos.txt")
        assert np.abs(got.mean(axis=1) - s.positives[0].mean(axis=0)).max() < 2.0
    t = pq.read_table(tmp_path / "out" / "poses.parquet")
    assert t.num_rows == 4 and set(t.column("status").to_pylist()) == {"ok"}


def test_annotate_is_resumable_shardable_and_names_failures(tiny_model, tiny_scenes, tmp_path):
    images = tmp_path / "images"
    for s in list(CornellDataset(tiny_scenes))[:4]:
        write_rgb(images / f"{s.image_id}r.png", s.read_image())
    (images / "notes.png").write_text("not an image")
    out = tmp_path / "out"
    first = annotate(tiny_model, images, out, shard=(0, 2), fallback="geometric", overlays=True, progress=False)
    # Shard 0/2 of the sorted files: notes.png (unreadable, named and skipped), pcd0101, pcd0103.
    assert first["images"] == 2 and "1 unreadable images" in first["skipped"]
    both = annotate(tiny_model, images, out, shard=(1, 2), fallback="geometric", progress=False)
    again = annotate(tiny_model, images, out, shard=(0, 2), fallback="geometric", progress=False)
    assert again["resumed"] == first["images"]
    # Another option, or another model, would mix its labels with the finished ones: refused, naming the change.
    with pytest.raises(InputError, match="fallback 'geometric' -> None"):
        annotate(tiny_model, images, out, shard=(0, 2), fallback=None, progress=False)
    with pytest.raises(InputError, match="models"):
        annotate(None, images, out, shard=(0, 2), fallback="geometric", progress=False)
    t = read_table(out / "annotations").to_pylist()
    assert {r["status"] for r in t} <= {"ok", "no_plate_pixels", "one_cluster", "not_line_like",
                                         "plates_not_parallel", "no_opening_edge", "off_object"}
    ok = [r for r in t if r["status"] == "ok"]
    assert all(r["source"] in ("pix2pix", "geometric") for r in ok)
    assert (out / "index.html").is_file()
    # The summary counts every shard's images; this shard's part holds its own.
    assert both["images"] == 4 and both["shard_images"] == 2


def test_two_shards_into_one_out_give_one_table_of_all_images(tiny_model, tiny_scenes, tmp_path):
    import pyarrow.dataset as ds

    images, depth_dir = tmp_path / "images", tmp_path / "depth"
    for k, s in enumerate(list(CornellDataset(tiny_scenes))[:6]):
        write_rgb(images / f"{s.image_id}r.png", s.read_image())
        # Half the depth lies beside the images, half in a folder of its own (--depth).
        depth_dir.mkdir(exist_ok=True)
        shutil.copy(s.root / s.depth, (images if k % 2 else depth_dir) / f"{s.image_id}d.tiff")
    out = tmp_path / "out"
    for i in (0, 1):
        r = CliRunner().invoke(main, ["annotate", str(images), str(out), "-m", str(tiny_model), "--shard", f"{i}/2",
                                      "--views", "1", "--fallback", "geometric", "--depth", str(depth_dir)])
        assert r.exit_code == 0, r.output
    parts = sorted(p.name for p in (out / "annotations").iterdir())
    assert parts == ["part-00000-of-00002.parquet", "part-00001-of-00002.parquet"]
    assert not (out / "annotations.parquet").exists()
    ids = {f"pcd{100 + k:04d}" for k in range(6)}
    assert set(read_table(out / "annotations").column("source_image_id").to_pylist()) == ids
    assert set(ds.dataset(out / "annotations").to_table().column("source_image_id").to_pylist()) == ids
    r = CliRunner().invoke(main, ["merge", str(out / "annotations"), str(tmp_path / "all.parquet")])
    assert r.exit_code == 0 and "merged 2 parts" in r.output, r.output
    merged = read_table(tmp_path / "all.parquet")
    assert set(merged.column("source_image_id").to_pylist()) == ids
    assert merged.num_rows == read_table(out / "annotations").num_rows
    # Every labelled image is in the tree, under the name the table gives it, and evaluate reads the parts.
    for row in [r for r in merged.to_pylist() if r["status"] == "ok"]:
        assert (out / row["image"]).is_file() and (out / row["depth"]).is_file()
    assert assert_cornell_tree(out) == len({r["image_id"] for r in merged.to_pylist() if r["status"] == "ok"}) == 6
    r = CliRunner().invoke(main, ["evaluate", str(out / "annotations"), str(tiny_scenes), "--json"])
    assert r.exit_code == 0, r.output
    result = json.loads(r.stdout.splitlines()[0])
    # Predictions are matched by the image they were made from: none is unmatched, and only the two
    # scenes that were not given to annotate have none.
    assert result["images"] == 8 and result["missing"] == 2 and result["unmatched_predictions"] == 0


def test_generate_command(tiny_model, tiny_scenes, tmp_path):
    r = CliRunner().invoke(main, ["generate", str(tiny_model), str(tiny_scenes / "01"), str(tmp_path / "g"),
                                  "--stochastic", "--samples", "2"])
    assert r.exit_code == 0, r.output
    t = pq.read_table(tmp_path / "g" / "generated.parquet")
    assert t.num_rows == 16 and set(t.column("sample").to_pylist()) == {0, 1}
    r = CliRunner().invoke(main, ["generate", str(tiny_model), str(tiny_scenes / "01"), str(tmp_path / "v"),
                                  "--views", "4"])
    assert r.exit_code == 0, r.output
    t = pq.read_table(tmp_path / "v" / "generated.parquet")
    assert t.num_rows == 32 and set(t.column("view").to_pylist()) == {0, 4, 2, 6}
    assert len(list((tmp_path / "v" / "fake").glob("*.png"))) == 32


def test_each_view_is_generated_on_the_turned_crop_and_mapped_back(tiny_model, tiny_scenes):
    from pix2grasp.datasets.problems import Problems
    from pix2grasp.datasets.images import list_images
    from pix2grasp.generators.pix2pix.inference import Pix2PixModel
    from pix2grasp.generators.pix2pix.views import undo_view, view_image

    model = Pix2PixModel(tiny_model, "cpu")
    *_, (nets,) = model.read_batch(list_images(tiny_scenes / "01")[:2], Problems(echo=None))
    for k in (1, 6):
        by_hand = undo_view(model.generate([view_image(n, k) for n in nets]), k)
        assert np.abs(model.generate(nets, view=k).astype(int) - by_hand).max() <= 1
    assert not np.array_equal(model.generate(nets, view=1), model.generate(nets))  # the untrained net is not symmetric


def test_label_image_clusters_samples_and_maps_back():
    img = np.full((240, 320, 3), 226, np.uint8)
    img[100:140, 120:200] = (150, 30, 40)
    crop = SquareCrop.centred((160, 120), 200, 128)
    style = RectangleStyle()
    a = crop.apply(img)
    rect = crop.to_crop(params_to_corners([160, 120, np.pi / 2, 14, 56]))
    samples = [draw_rectangles(a, rect, style), draw_rectangles(a, rect + 1.0, style), a]
    labels = label_image(img, samples, style, crop, median_h=10, median_w=40)
    ok = [x for x in labels if x.ok]
    assert len(ok) == 1 and ok[0].support == 2
    assert ok[0].route == "translate"
    assert ok[0].params[:2] == pytest.approx([160.5, 120.5], abs=1.5)
    assert ok[0].params[3] == pytest.approx(10 * 200 / 128)  # the checkpoint's median, in image pixels
    assert [x.status for x in labels if not x.ok] == ["no_plate_pixels"]
    clusters = cluster_candidates(np.array([[0, 0, 0, 1, 1], [1, 0, 0.1, 1, 1], [50, 50, 1, 1, 1.0]]),
                                  np.array([0.9, 0.8, 0.7]), distance=5)
    assert [c[1] for c in clusters] == [2, 1]


def test_auto_leaves_an_object_wider_than_the_jaws_open_where_the_generator_put_its_label():
    img = np.full((240, 320, 3), 226, np.uint8)
    img[100:140, 120:200] = (150, 30, 40)  # regular and solid, 40 px across its minor axis
    crop = SquareCrop.centred((160, 120), 200, 128)
    style = RectangleStyle()
    drawn = [draw_rectangles(crop.apply(img), crop.to_crop(params_to_corners([135, 112, np.pi / 2, 14, 56])), style)]

    def first(max_opening):
        return next(x for x in label_image(img, drawn, style, crop, refine_mode="none", max_opening=max_opening)
                    if x.ok)

    # Jaws that open 32 crop px (50 image px) close across the object: the label moves to its centroid.
    moved = first(32)
    assert moved.route == "translate" and moved.params[:2] == pytest.approx([160.5, 120.5], abs=1.5)
    # At 20 crop px (31 image px) they do not: the label stays where the generator put it.
    kept = first(20)
    assert kept.route == "keep" and "wider than 31 px" in kept.route_reason
    assert kept.params[:2] == pytest.approx([135, 112], abs=1.5)
    # No opening known: every regular object moves, as the paper's module does.
    assert first(None).route == "translate"


def test_a_box_lying_on_its_side_is_grasped_across_its_top_where_depth_shows_it(tiny_model, tiny_scenes, tmp_path):
    from pix2grasp.datasets.images import read_rgb
    from pix2grasp.datasets.objects import centroid, object_mask, object_top, table_height
    from pix2grasp.generators.pix2pix.inference import Pix2PixModel

    img = np.full((240, 320, 3), 226, np.uint8)
    img[100:140, 120:200] = (150, 30, 40)
    yy, xx = np.mgrid[0:240, 0:320]
    depth = (1.0 + 0.0004 * yy + 0.0001 * xx).astype(np.float32)  # a slanted table
    depth[100:112, 120:200] -= 0.05  # the top, 5 cm up, then the side face down to the table
    depth[112:140, 120:200] -= np.linspace(0.03, 0.0, 28, dtype=np.float32)[:, None]
    height = table_height(img, depth)
    assert height[105, 150] == pytest.approx(0.05, abs=1e-3) and abs(height[200, 40]) < 1e-3
    mask = object_mask(img)
    assert centroid(object_top(mask, height)) == pytest.approx([160.5, 106.5], abs=1.0)
    assert object_top(mask, np.zeros(mask.shape)) is None  # nothing above the table: no top
    assert object_top(mask, np.full(mask.shape, np.nan)) is None  # no depth: no top
    crop = SquareCrop.centred((160, 120), 200, 128)
    style = RectangleStyle()
    drawn = [draw_rectangles(crop.apply(img), crop.to_crop(params_to_corners([135, 112, np.pi / 2, 14, 56])), style)]

    def first(**kw):
        return next(x for x in label_image(img, drawn, style, crop, refine_mode="none", **kw) if x.ok)

    assert first().params[:2] == pytest.approx(centroid(mask), abs=1.5)
    on_top = first(depth=depth, translate_to="top")
    assert on_top.route == "translate" and on_top.params[:2] == pytest.approx([160.5, 106.5], abs=1.5)
    assert first(depth=depth, translate_to="top", route_mode="keep").params[:2] == pytest.approx([135, 112], abs=1.5)
    # Jaws that open 31 px in the image: too narrow for the box's 40 px side, wide enough for its 12 px top.
    narrow = dict(depth=depth, translate_to="top", max_opening=20.0)  # px of the 200 px crop drawn at 128
    assert first(**narrow).route == "keep" and first(**narrow).params[:2] == pytest.approx([135, 112], abs=1.5)
    across_top = first(**narrow, top_span=True)
    assert across_top.route == "translate" and across_top.params[:2] == pytest.approx([160.5, 106.5], abs=1.5)
    assert first(max_opening=20.0, top_span=True).route == "keep"  # no depth, no top: the whole mask is judged
    # A top known beside the mask (what validation crops carry) stands in for the one depth gives, and only for it.
    known = dict(mask=mask, top=object_top(mask, height))
    assert first(**known, translate_to="top").params[:2] == pytest.approx(on_top.params[:2], abs=0.5)
    assert first(**known).params[:2] == pytest.approx(centroid(mask), abs=1.5)  # the centroid asked for
    assert first(**known, translate_to="top", max_opening=20.0, top_span=True).route == "translate"
    assert first(**known, max_opening=20.0, top_span=True).route == "keep"
    # annotate reads the depth it needs even for a model that takes none, and names a bad target.
    model = Pix2PixModel(tiny_model, device="cpu")
    image = sorted((tiny_scenes / "01").glob("*r.png"))[0]
    assert model.config.depth_mask and not model.config.depth_channel  # pairs' default: masks completed by depth
    assert model.read_batch([image], None)[2][0] is not None
    model.config = replace(model.config, depth_mask=False)  # as if trained on pairs --no-depth-mask
    assert model.read_batch([image], None)[2] == [None]
    read = model.read_batch([image], None, with_depth=True)[2][0]
    assert read is not None and read.shape == read_rgb(image).shape[:2]
    with pytest.raises(ValueError, match="translate_to must be one of centroid, top"):
        annotate(tiny_model, tiny_scenes / "01", tmp_path / "unused", translate_to="middle")
    assert not (tmp_path / "unused").exists()  # refused before anything is written


def test_annotate_takes_its_depth_from_the_point_clouds_of_cornell_as_published(tiny_model, tiny_scenes, tmp_path):
    """Photos with pcdXXXX.txt beside them and no d.tiff: the depth the model's masks need comes from the cloud,
    and the tree annotate writes carries it as the d.tiff the peers' loaders read."""
    s = next(iter(CornellDataset(tiny_scenes)))
    depth = read_depth(s.root / s.depth)
    published = tmp_path / "published"
    write_rgb(published / f"{s.image_id}r.png", s.read_image())
    write_cloud(published / f"{s.image_id}.txt", depth, np.isfinite(depth) & (depth > 0))
    summary = annotate(tiny_model, published, tmp_path / "out", fallback="geometric", progress=False)
    assert summary["labelled"] == 1 and summary["with_depth"] == 1
    (tiff,) = (tmp_path / "out").rglob("pcd*d.tiff")
    np.testing.assert_allclose(read_depth(tiff), depth, atol=1e-5)


def test_a_thin_object_with_a_ragged_mask_moves_to_its_centroid_with_a_dent_limit():
    from pix2grasp.datasets.objects import centroid, object_mask, object_shape

    img = np.full((240, 320, 3), 226, np.uint8)
    img[60:180, 150:164] = (40, 40, 150)  # a pen 14 px wide, its outline bitten 4 px deep on both sides
    for r in range(62, 172, 10):
        img[r:r + 5, 150:154] = img[r + 5:r + 10, 160:164] = 226
    mask = object_mask(img)
    shape = object_shape(mask)
    assert shape.solidity < 0.90 and 1.0 < shape.concavity <= 4.0  # the mask's closing smooths the bites
    crop = SquareCrop.centred((157, 120), 200, 128)
    style = RectangleStyle()
    drawn = [draw_rectangles(crop.apply(img), crop.to_crop(params_to_corners([157, 90, 0.0, 14, 40])), style)]

    def first(**kw):
        return next(x for x in label_image(img, drawn, style, crop, refine_mode="none", **kw) if x.ok)

    assert first().route == "keep" and first().params[:2] == pytest.approx([157, 90], abs=1.5)
    moved = first(max_concavity=6.0)
    assert moved.route == "translate" and moved.params[:2] == pytest.approx(centroid(mask), abs=1.0)
    assert first(max_concavity=shape.concavity - 0.5).route == "keep"  # a dent past the limit: solidity decides


def test_a_label_drawn_in_a_ring_s_hole_is_seated_on_the_rim_along_its_opening():
    img = np.full((240, 320, 3), 226, np.uint8)
    img[80:160, 120:200] = (150, 30, 40)
    img[100:140, 140:180] = 226  # a square ring, rims 20 px wide; its centroid is in the hole
    crop = SquareCrop.centred((160, 120), 200, 128)
    style = RectangleStyle()
    drawn = [draw_rectangles(crop.apply(img), crop.to_crop(params_to_corners([152, 120, 0.0, 14, 40])), style)]

    def first(seat):
        return next(x for x in label_image(img, drawn, style, crop, refine_mode="none", seat=seat) if x.ok)

    kept = first(False)
    assert kept.route == "keep" and kept.seat_shift == 0.0  # the holes send it to keep, in the hole
    assert kept.params[:2] == pytest.approx([152, 120], abs=1.5)
    seated = first(True)
    # Along its opening (x) onto the nearer rim, x 120 to 140, centred on it; angle and size as drawn.
    assert seated.params[0] == pytest.approx(130, abs=1.5) and seated.params[1] == pytest.approx(120, abs=1.5)
    assert seated.seat_shift == pytest.approx(kept.params[0] - seated.params[0], abs=0.01)
    assert seated.params[2:] == pytest.approx(kept.params[2:])
    assert seated.voted == pytest.approx(kept.voted)  # the generator's own rectangle is still recorded


def test_crops_of_several_sizes_vote_in_the_image_frame():
    img = np.full((240, 320, 3), 226, np.uint8)
    img[100:140, 120:200] = (150, 30, 40)
    style = RectangleStyle()
    wide, tight = SquareCrop.centred((160, 120), 200, 128), SquareCrop.centred((160, 120), 160, 128)
    truth = params_to_corners([150, 118, np.pi / 2, 14, 56])
    drawn = [draw_rectangles(c.apply(img), c.to_crop(truth), style) for c in (wide, tight)]
    labels = [x for x in label_image(img, drawn, style, [wide, tight], refine_mode="none", route_mode="keep") if x.ok]
    # One rectangle in two frames reads back as one label both crops voted for, where it lies in the image.
    assert len(labels) == 1 and labels[0].support == 2
    assert labels[0].params[[0, 1, 3, 4]] == pytest.approx([150, 118, 14, 56], abs=1.5)
    assert angle_difference(labels[0].params[2], np.pi / 2) < 0.05
    # Read against one crop only, the tight crop's drawing is 200 / 160 too wide: the frames are not interchangeable.
    mixed = [x for x in label_image(img, drawn, style, wide, refine_mode="none", route_mode="keep") if x.ok]
    assert mixed[0].params[4] == pytest.approx((56 + 56 * 200 / 160) / 2, abs=1.5)
    with pytest.raises(ValueError, match="1 crops for 2 candidates"):
        label_image(img, drawn, style, [wide])
    # Fixed sizes come from the first crop's pixels.
    fixed = [x for x in label_image(img, drawn[::-1], style, [tight, wide], median_h=10, route_mode="keep") if x.ok]
    assert fixed[0].params[3] == pytest.approx(10 * 160 / 128)


def test_annotate_runs_every_view_on_every_scale(tiny_model, tiny_scenes, tmp_path):
    from pix2grasp.generators.pix2pix.inference import Pix2PixModel

    model = Pix2PixModel(tiny_model, "cpu")
    image = next(tiny_scenes.rglob("*r.png"))
    _, _, _, crops, _, nets = model.read_batch([image], None, scales=(0.8, 1.0))
    assert [c[0].size for c in crops] == [round(0.8 * model.config.crop_size), model.config.crop_size]
    assert len(nets) == 2 and nets[0][0].shape == nets[1][0].shape
    counts = {}
    for scales in ((1.0,), (0.8, 1.0)):
        annotate(tiny_model, image.parent, tmp_path / str(len(scales)), views=2, scales=scales, fallback=None,
                 progress=False)
        t = read_table(tmp_path / str(len(scales)) / "annotations.parquet").to_pylist()
        # Every generated crop is a candidate: voted into a label (its support) or rejected with a status.
        counts[scales] = sum(r["support"] if r["status"] == "ok" else 1 for r in t if r["source"] == "pix2pix")
    n = len(list(image.parent.glob("*r.png")))
    assert counts == {(1.0,): n * 2, (0.8, 1.0): n * 2 * 2}
    with pytest.raises(ValueError, match="scales"):
        annotate(tiny_model, image.parent, tmp_path / "none", scales=(), progress=False)


def test_validation_scores_a_known_case_exactly(tiny_pairs):
    from pix2grasp.annotator.scoring import grasp_scores
    from pix2grasp.datasets.geometry import corners_to_params
    from pix2grasp.generators.pix2pix.pairs import PairData

    val = PairData(tiny_pairs, "val")
    cfg = TrainConfig().with_pairs(val.meta, 10.0, 20.0)
    style = RectangleStyle.from_dict(cfg.style)
    index = np.arange(len(val))
    drawn = np.stack([draw_rectangles(val.A[i], val.corners[i][None], style) for i in index])
    right = grasp_scores(drawn, val, index, cfg)
    assert right["images"] == len(val) >= 2
    assert right["accuracy_raw"] == 1.0 and right["reject_rate"] == 0.0  # ground truth drawn reads back as itself
    # The same rectangles turned by 90 degrees about their centres: every angle is off, nothing is right.
    p = corners_to_params(val.corners)
    turned = params_to_corners(np.column_stack([p[:, :2], p[:, 2] + np.pi / 2, p[:, 3:]]))
    wrong = grasp_scores(np.stack([draw_rectangles(val.A[i], turned[i][None], style) for i in index]), val, index, cfg)
    assert wrong["accuracy_raw"] == 0.0 and wrong["accuracy_refined"] == 0.0 and wrong["accuracy"] == 0.0
    # "accuracy" (what best.pt follows) sizes the labels as the model's refine says: with 1-px medians,
    # fixed sizes match nothing, while the sizes as drawn keep the right rectangles.
    tiny = {mode: grasp_scores(drawn, val, index, TrainConfig(refine=mode).with_pairs(val.meta, 1.0, 1.0))
            for mode in ("fixed", "none")}
    assert tiny["fixed"]["accuracy"] == 0.0 < tiny["none"]["accuracy"]
    # Validation's pipeline accuracy is label_image's: the same labels, scored the same way.
    assert 0.0 <= right["baseline_accuracy"] <= 1.0 and right["accuracy"] >= wrong["accuracy"]


def test_validation_routes_as_annotate_does_with_the_top_the_pairs_carry(tiny_pairs, monkeypatch):
    from pix2grasp.annotator import scoring
    from pix2grasp.annotator.routing import MAX_CONCAVITY
    from pix2grasp.generators.pix2pix.pairs import PairData

    val = PairData(tiny_pairs, "val")
    assert val.has_top.all()  # every tiny scene has depth and a box standing on its table
    for i in range(len(val)):  # each top lies on its object's mask, and is a part of it
        top, mask = val.top[i] > 127, val.mask[i] > 127
        assert 0 < top.sum() < mask.sum() and (top & ~mask).sum() <= 0.05 * top.sum()
    seen = []
    real_label_image = scoring.label_image

    def spy(image, candidates, style, crop, **kw):
        seen.append(kw)
        return real_label_image(image, candidates, style, crop, **kw)

    monkeypatch.setattr(scoring, "label_image", spy)
    cfg = replace(TrainConfig().with_pairs(val.meta, 10.0, 20.0), translate_to="top", top_span=True)
    index = np.arange(len(val))
    drawn = np.stack([draw_rectangles(val.A[i], val.corners[i][None], RectangleStyle.from_dict(cfg.style))
                      for i in index])
    scoring.grasp_scores(drawn, val, index, cfg)
    assert len(seen) == 2 * len(val)  # the generator's labels and the baseline's, image by image
    for i, kw in zip(np.repeat(index, 2), seen):
        assert np.array_equal(kw["top"], val.top[i] > 127) and np.array_equal(kw["mask"], val.mask[i] > 127)
        assert kw["translate_to"] == "top" and kw["top_span"]
        assert kw["max_concavity"] == pytest.approx(MAX_CONCAVITY * val.size / val.rows[i]["crop_size"])


def test_the_bundled_model_is_what_it_says_and_annotate_uses_it(tiny_scenes, tmp_path):
    from pix2grasp.bundling import bundle_config, recipe_fields
    from pix2grasp.generators.pix2pix.bundle import BUNDLED_MODEL, weights_digest
    from pix2grasp.generators.pix2pix.training import load_checkpoint

    assert BUNDLED_MODEL.is_file() and BUNDLED_MODEL.stat().st_size <= 10_000_000
    state = load_checkpoint(BUNDLED_MODEL)
    p = state["provenance"]
    assert weights_digest(state["generator"]) == p["weights_sha256"]  # the weights are the ones recorded
    assert {"data", "steps", "recipe", "package_version", "command"} <= set(p)
    bundled = TrainConfig.from_dict(state["config"])
    # The shipped file is what `make model` makes now: trained with train's defaults.
    assert recipe_fields(bundled) == recipe_fields(bundle_config())
    assert bundled.refine == "none"  # sizes as drawn: best on real photos
    assert bundled.depth_mask  # trained on pairs of pairs' default, so annotate completes its masks by depth alike
    assert bundled.translate_to == "top"  # Cornell's labels close on the top: they stay right moved there
    # Its span limit judges the top where depth shows one: with depth level with none, without depth above it.
    assert bundled.top_span and bundled.opening_p95 > bundled.median_w
    assert state["ranker"]["images"] > 0  # it carries the ranker fitted on its real training images
    info = CliRunner().invoke(main, ["info"])
    assert info.exit_code == 0 and p["weights_sha256"] in info.output and f"data: {p['data']}" in info.output
    assert "(the span limit, judged on the top where depth shows it)" in info.output
    assert f"{len(state['ranker']['weights'])} features" in info.output  # a ranker of fewer features still loads
    images = tmp_path / "images"
    for s in list(CornellDataset(tiny_scenes))[:3]:
        write_rgb(images / f"{s.image_id}r.png", s.read_image())
    r = CliRunner().invoke(main, ["annotate", str(images), str(tmp_path / "out"), "--views", "2"])
    assert r.exit_code == 0, r.output
    table = read_table(tmp_path / "out" / "annotations.parquet")
    assert table.num_rows >= 3 and "pix2pix" in table.column("source").to_pylist()
    rows = [r for r in table.to_pylist() if r["source"] == "pix2pix" and r["status"] == "ok"]
    assert rows and all(0.0 < r["rank_score"] < 1.0 for r in rows)  # ordered by its ranker, which says how sure
    assert sorted(p.name for p in (tmp_path / "out" / "01").glob("*cpos.txt"))


def test_annotate_ranks_the_baseline_in_by_default_where_the_model_has_a_ranker(tiny_scenes, tmp_path):
    images = tmp_path / "images"
    for s in list(CornellDataset(tiny_scenes))[:3]:
        write_rgb(images / f"{s.image_id}r.png", s.read_image())
    kw = dict(views=2, progress=False)

    def labels(out, **more):
        annotate(None, images, tmp_path / out, **kw, **more)
        t = read_table(tmp_path / out / "annotations.parquet").to_pylist()
        return [(r["image_id"], r["rect_index"], r["source"], round(r["x"], 3)) for r in t if r["status"] == "ok"]

    default = labels("default")
    assert default == labels("ranked", fallback="ranked")  # the bundled model carries a ranker
    assert {src for _, _, src, _ in default} == {"pix2pix", "geometric"}  # the baseline came first or among the five
    by_votes = labels("votes", rank="votes")  # no ranker: auto is Pix2Pix's labels alone
    assert by_votes and {src for _, _, src, _ in by_votes} == {"pix2pix"}
    with pytest.raises(ValueError, match="needs the model's ranker"):
        annotate(None, images, tmp_path / "refused", rank="votes", fallback="ranked", **kw)


def test_models_vote_together_and_must_share_their_inputs(tiny_model, tiny_scenes, tmp_path):
    from pix2grasp.generators.pix2pix.bundle import BUNDLED_MODEL
    from pix2grasp.generators.pix2pix.inference import load_models

    images = tmp_path / "images"
    for s in list(CornellDataset(tiny_scenes))[:2]:
        write_rgb(images / f"{s.image_id}r.png", s.read_image())
    tables = {}
    for n in (1, 2):
        out = tmp_path / f"out{n}"
        models = ["-m", str(BUNDLED_MODEL)] * n
        r = CliRunner().invoke(main, ["annotate", str(images), str(out), "--views", "2", *models])
        assert r.exit_code == 0, r.output
        tables[n] = [r for r in read_table(out / "annotations.parquet").to_pylist() if r["status"] == "ok"]
    # The same model twice: every output counted twice, so the same labels, each with twice the support.
    assert tables[1] and len(tables[1]) == len(tables[2])
    for one, two in zip(tables[1], tables[2]):
        assert two["support"] == 2 * one["support"]
        # The ranker's score equal to rounding: twice the votes are summed in another order.
        assert np.allclose([one[k] for k in "xy"], [two[k] for k in "xy"])
        assert one["rank_score"] == pytest.approx(two["rank_score"], rel=1e-12)
    # A model fed other crops (here: no mask channel, other sizes) cannot vote in the same frame.
    with pytest.raises(ValueError, match="mask_channel"):
        load_models([BUNDLED_MODEL, tiny_model], "cpu")


def test_a_run_of_several_members_trains_each_and_loads_as_one_ensemble(tiny_pairs, tiny_model, tmp_path):
    from dataclasses import replace

    from pix2grasp.datasets.problems import InputError
    from pix2grasp.generators.pix2pix.inference import Pix2PixModel, load_models

    cfg = TrainConfig.paper(steps=2, save_every=2, patch=16, ngf=4, ndf=4, batch_size=2, val_images=2, seed=7,
                            members=2)
    s = train(tiny_pairs, tmp_path / "ens", cfg, device="cpu", progress=False)
    assert [m["run"] for m in s["members"]] == [str(tmp_path / "ens" / f"member_{k}") for k in range(2)]
    assert s["seconds"] == pytest.approx(sum(m["seconds"] for m in s["members"]))
    models = load_models(tmp_path / "ens", "cpu")
    assert [(m.config.seed, m.config.members) for m in models] == [(7, 1), (8, 1)]
    # Other seeds, so other weights: two votes, not one counted twice.
    w0, w1 = (next(iter(m.G.state_dict().values())) for m in models)
    assert not np.array_equal(w0.numpy(), w1.numpy())
    # One model is one run: a run folder names its best.pt, an ensemble's must go through load_models.
    assert Pix2PixModel(tiny_model.parent, "cpu").step == Pix2PixModel(tiny_model, "cpu").step
    with pytest.raises(InputError, match="ensemble of 2 members"):
        Pix2PixModel(tmp_path / "ens", "cpu")
    with pytest.raises(InputError, match="holds an ensemble"):
        train(tiny_pairs, tmp_path / "ens", replace(cfg, members=1), device="cpu", progress=False)
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="not a trained run"):
        load_models(tmp_path / "empty", "cpu")
