import os
import socket
from dataclasses import asdict, replace

import numpy as np
import pyarrow.parquet as pq
import pytest
import torch

from pix2grasp.datasets.drawing import RectangleStyle
from pix2grasp.datasets.ranking import FEATURES
from pix2grasp.datasets.problems import InputError
from pix2grasp.generators.pix2pix.networks import count_parameters, define_D, define_G
from pix2grasp.generators.pix2pix.config import PAIRS_FIELDS, TrainConfig
from pix2grasp.generators.pix2pix.pairs import PairData
from pix2grasp.generators.pix2pix.training import load_checkpoint, train


def test_parameter_counts_equal_the_reference():
    assert count_parameters(define_G(256, 64)) == 54_413_955
    assert count_parameters(define_D(70, 64)) == 2_768_705
    assert count_parameters(define_D(16, 64)) == 139_585
    assert count_parameters(define_D(1, 64)) == 9_024


def test_unet_shapes_and_dropout_blocks():
    g = define_G(128, 8)
    assert g(torch.zeros(2, 3, 128, 128)).shape == (2, 3, 128, 128)
    drops = [m for m in g.modules() if isinstance(m, torch.nn.Dropout)]
    assert len(drops) == 2  # 7 downsamplings for 128 px: num_downs - 5 blocks with dropout (3 for unet_256)
    assert sum(isinstance(m, torch.nn.Dropout) for m in define_G(256, 8).modules()) == 3
    layer = define_G(64, 4, input_nc=4, head="layer")
    x = torch.rand(1, 4, 64, 64) * 2 - 1
    assert layer(x).shape == (1, 3, 64, 64)


class _FixedLayers(torch.nn.Module):
    """A stand-in U-Net whose output is given: a square region, coloured as the opening edge."""

    def __init__(self, size, box):
        super().__init__()
        out = -torch.ones(1, 3, size, size)
        y0, y1, x0, x1 = box
        out[:, 0, y0:y1, x0:x1] = 1  # the region
        out[:, 1] = 1  # colour mix: all opening (yellow)
        self.register_buffer("out", out)

    def forward(self, x):
        return self.out.expand(len(x), -1, -1, -1)


def test_region_head_draws_the_outline_of_its_region_only():
    g = define_G(32, 4, head="region", thickness=2)
    g.unet = _FixedLayers(32, (8, 20, 10, 26))
    a = torch.full((1, 3, 32, 32), -0.2)
    out = g(a)[0]
    painted = (out - a[0]).abs().amax(0) > 1e-6
    yellow = torch.tensor([1.0, 1.0, -1.0]).view(3, 1, 1)
    assert torch.allclose(out[:, painted], yellow.expand(3, 32, 32)[:, painted])
    rows, cols = painted.any(1).nonzero().flatten(), painted.any(0).nonzero().flatten()
    assert (rows.min(), rows.max(), cols.min(), cols.max()) == (7, 20, 9, 26)  # one pixel out, one in
    assert not painted[10:18, 12:24].any() and not painted[:6].any()  # the inside and the outside untouched
    image, layers = g(a, with_layers=True)
    assert torch.equal(image, g(a)) and layers.shape == (1, 2, 32, 32)


def test_region_loss_tells_the_edges_apart_by_the_style_colours():
    from pix2grasp.datasets.geometry import params_to_corners
    from pix2grasp.datasets.drawing import RectangleStyle, draw_rectangles, fill_rectangles
    from pix2grasp.generators.pix2pix.training import _region_l1

    # Magenta plates, blue openings: the plate colour has red and the opening colour none.
    style = RectangleStyle(opening_color=(0, 0, 255), plate_color=(255, 0, 255), thickness=2)
    a = np.full((32, 32, 3), 120, np.uint8)
    rect = params_to_corners(np.array([[16.0, 16.0, 0.3, 8.0, 16.0]]))
    drawn = draw_rectangles(a, rect, style)
    to_t = lambda x: torch.from_numpy(x).float().permute(2, 0, 1)[None] / 127.5 - 1  # noqa: E731
    targets, inputs = to_t(drawn)[:, None], to_t(a)
    regions = torch.from_numpy(fill_rectangles((32, 32), rect)).float()[None, None, None]
    opening = torch.from_numpy((drawn == (0, 0, 255)).all(-1)).float()[None, None]
    exact = torch.cat([regions[:, 0], opening], 1)
    assert _region_l1(exact, regions, targets, inputs, 10.0, style).item() == 0.0
    swapped = torch.cat([regions[:, 0], 1 - opening], 1)
    assert _region_l1(swapped, regions, targets, inputs, 10.0, style).item() > 0.01


def test_region_moments_read_a_rectangles_centre_sides_and_turn():
    from pix2grasp.datasets.drawing import fill_rectangles
    from pix2grasp.datasets.geometry import params_to_corners
    from pix2grasp.generators.pix2pix.training import _region_l1, _region_moments

    def region(x, y, theta):
        filled = fill_rectangles((64, 64), params_to_corners(np.array([[x, y, theta, 10.0, 30.0]])))
        return torch.from_numpy(filled).float()[None, None]

    along_x, along_y = _region_moments(region(30.0, 20.0, 0.0))[0], _region_moments(region(30.0, 20.0, np.pi / 2))[0]
    # Sides 30 (opening, along theta) and 10 px: 12 x variance = side**2, up to the pixel grid.
    assert np.allclose((along_x * 64)[:2], [30.5, 20.5], atol=0.6)
    assert np.allclose((along_x * 64**2)[2:], [30**2, 10**2, 0], rtol=0.12, atol=8)
    assert np.allclose((along_y * 64**2)[2:], [10**2, 30**2, 0], rtol=0.12, atol=8)
    turned = _region_moments(region(32.0, 32.0, 0.5))[0]
    assert turned[4] > 0.01  # y-down: a positive turn couples x and y positively
    # A half-painted blob over two positives costs the same per pixel against either; its moments are neither's.
    inputs, targets = torch.zeros(1, 3, 64, 64), torch.zeros(1, 2, 3, 64, 64)
    regions = torch.stack([region(20.0, 32.0, 0.0), region(44.0, 32.0, 0.0)], 1)
    blob = torch.cat([(regions[:, 0] + regions[:, 1]).clamp(max=1) * 0.5, torch.zeros(1, 1, 64, 64)], 1)
    plain = _region_l1(blob, regions, targets, inputs, 10.0, RectangleStyle())
    moments = _region_l1(blob, regions, targets, inputs, 10.0, RectangleStyle(), moment_weight=1.0)
    exact = torch.cat([regions[:, 0], torch.zeros(1, 1, 64, 64)], 1)
    assert torch.allclose(plain[0, 0], plain[0, 1]) and (moments - plain).min() > 0.1
    assert _region_l1(exact, regions, targets, inputs, 10.0, RectangleStyle(), 1.0)[0, 0] == 0.0


def test_region_head_trains_and_generates(tiny_pairs, tmp_path):
    from pix2grasp.generators.pix2pix.inference import Pix2PixModel

    s = train(tiny_pairs, tmp_path / "r", _cfg(head="region", mask_channel=True, edge_weight=10.0, best_of=2),
              device="cpu", progress=False)
    assert s["step"] == 6 and np.isfinite(s["loss_l1"]) and s["loss_l1"] > 0
    model = Pix2PixModel(tmp_path / "r" / "latest.pt", device="cpu")
    assert model.config.head == "region" and model.ranker is None  # the paper's recipe ranks by votes alone
    a = torch.zeros(1, 4, 64, 64)
    assert model.G(a).shape == (1, 3, 64, 64)


def _cfg(**kw):
    base = dict(steps=6, save_every=3, patch=16, ngf=4, ndf=4, batch_size=2, val_images=4, seed=3)
    base.update(kw)
    return TrainConfig.paper(**base)


def test_pairs_layout(tiny_pairs):
    from PIL import Image

    t = pq.read_table(tiny_pairs / "pairs.parquet").to_pylist()
    assert {r["split"] for r in t} >= {"train", "val"}
    ab = np.asarray(Image.open(tiny_pairs / t[0]["pair"]))
    assert ab.shape == (64, 128, 3)  # A|B side by side, the reference "aligned" layout
    # Object-wise: no object on both sides.
    sides = {}
    for r in t:
        sides.setdefault(r["object_id"], set()).add(r["split"])
    assert all(len(s) == 1 for s in sides.values())


def test_pairs_cut_in_two_processes_are_the_pairs_of_one(tiny_scenes, tmp_path):
    import shutil

    from pix2grasp.datasets.problems import Problems
    from pix2grasp.generators.pix2pix.pairs import make_pairs

    data = tmp_path / "scenes"
    shutil.copytree(tiny_scenes, data)
    broken = sorted(data.glob("*/pcd*r.png"))[3]
    broken.write_bytes(b"not a png")  # its error comes back from a worker, pickled
    out, problems = {}, {}
    for workers in (1, 2):
        problems[workers] = Problems(echo=None)
        out[workers] = make_pairs(data, tmp_path / f"pairs{workers}", size=64, crop_size=300, split="object",
                                  val_fraction=0.25, problems=problems[workers], progress=False, workers=workers)
    assert out[1]["images"] == out[2]["images"] == 7
    assert problems[2].counts == problems[1].counts == {"unreadable images": 1}
    assert out[2]["translation_right"] == out[1]["translation_right"]
    one, two = (pq.read_table(tmp_path / f"pairs{w}" / "pairs.parquet") for w in (1, 2))
    assert two.equals(one) and two.schema.metadata == one.schema.metadata
    files = sorted(p.relative_to(tmp_path / "pairs1") for p in (tmp_path / "pairs1").rglob("*.png"))
    assert len(files) > one.num_rows  # the masks and depth too
    assert files == sorted(p.relative_to(tmp_path / "pairs2") for p in (tmp_path / "pairs2").rglob("*.png"))
    assert all((tmp_path / "pairs1" / f).read_bytes() == (tmp_path / "pairs2" / f).read_bytes() for f in files)


def test_resume_gives_the_same_losses(tiny_pairs, tmp_path):
    straight = train(tiny_pairs, tmp_path / "a", _cfg(), device="cpu", progress=False)
    train(tiny_pairs, tmp_path / "b", _cfg(), device="cpu", progress=False, stop_after=3)
    resumed = train(tiny_pairs, tmp_path / "b", _cfg(), device="cpu", progress=False, resume=True)
    assert resumed["step"] == straight["step"] == 6
    for k in ("loss_d", "loss_g_gan", "loss_l1"):
        assert resumed[k] == pytest.approx(straight[k], rel=1e-6, abs=1e-7)
    a = load_checkpoint(tmp_path / "a" / "latest.pt")
    b = load_checkpoint(tmp_path / "b" / "latest.pt")
    for name, w in a["generator"].items():
        assert torch.equal(w, b["generator"][name]), name
    m = pq.read_table(tmp_path / "a" / "metrics.parquet").to_pydict()
    assert m["step"] == [3, 6] and np.isfinite(m["val_l1"]).all()
    assert (np.array(m["val_l1_nearest"]) <= np.array(m["val_l1"]) + 1e-6).all()  # the pair's own is one candidate
    # A run resumed under another recipe is refused, naming what changed: it would otherwise continue (or, finished,
    # return) weights of the old one. A longer schedule continues it.
    with pytest.raises(InputError, match="edge_weight 0.0 -> 5.0"):
        train(tiny_pairs, tmp_path / "b", _cfg(edge_weight=5.0), device="cpu", progress=False, resume=True)
    longer = train(tiny_pairs, tmp_path / "b", _cfg(steps=9), device="cpu", progress=False, resume=True)
    assert longer["step"] == 9
    # A shorter one is refused: the finished run would hand back weights of 9 steps as a run of 6.
    with pytest.raises(InputError, match="trained to step 9, past this run's 6 steps"):
        train(tiny_pairs, tmp_path / "b", _cfg(), device="cpu", progress=False, resume=True)
    from PIL import Image

    sheet = Image.open(tmp_path / "a" / "samples" / "step_0000006.png")
    assert sheet.size[0] == 4 * 2 * 64  # four columns of input | output
    state = load_checkpoint(tmp_path / "a" / "best.pt")
    for key in ("generator", "discriminator", "opt_g", "opt_d", "step", "config"):
        assert key in state
    assert state["config"]["median_h"] > 0 and state["config"]["style"]["thickness"] == 2
    # The widest openings annotate's span limit takes: the 95th percentile of the training pairs' own.
    rows = pq.read_table(tiny_pairs / "pairs.parquet").to_pylist()
    train_w = [r["w"] for r in rows if r["split"] == "train"]
    assert state["config"]["opening_p95"] == pytest.approx(np.percentile(train_w, 95), rel=1e-6)
    assert state["config"]["opening_p95"] > state["config"]["median_w"]
    # Exactly the fields named as the pairs' come from them: a recipe does not set them.
    meta = {"size": 96, "crop": "labels", "crop_size": 150, "style": {"thickness": 3}, "depth_mask": True,
            "translate_to": "centroid"}
    before, after = asdict(TrainConfig()), asdict(TrainConfig().with_pairs(meta, 5.0, 9.0, 17.0))
    assert {k for k in before if before[k] != after[k]} == set(PAIRS_FIELDS)


def test_without_validation_pairs_best_is_the_final_weights(tiny_scenes, tmp_path):
    from pix2grasp.generators.pix2pix.pairs import make_pairs

    make_pairs(tiny_scenes, tmp_path / "pairs", size=64, crop_size=300, split="object", val_fraction=0.0,
               progress=False)
    train(tmp_path / "pairs", tmp_path / "run", _cfg(), device="cpu", progress=False)
    best, latest = load_checkpoint(tmp_path / "run" / "best.pt"), load_checkpoint(tmp_path / "run" / "latest.pt")
    assert best["step"] == latest["step"] == 6 and best["best"]["step"] == 6
    for name, w in latest["generator"].items():
        assert torch.equal(w, best["generator"][name]), name


def test_bad_checkpoints_are_refused(tmp_path):
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(InputError, match="not a readable checkpoint"):
        load_checkpoint(tmp_path / "junk.pt")
    torch.save({"something": 1}, tmp_path / "other.pt")
    with pytest.raises(InputError, match="not a pix2grasp"):
        load_checkpoint(tmp_path / "other.pt")
    torch.save({"format": "pix2grasp-pix2pix", "version": 99}, tmp_path / "new.pt")
    with pytest.raises(InputError, match="newer"):
        load_checkpoint(tmp_path / "new.pt")


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _ddp_worker(rank, world, port, pairs, run):
    os.environ.update({"RANK": str(rank), "WORLD_SIZE": str(world), "LOCAL_RANK": str(rank),
                       "MASTER_ADDR": "127.0.0.1", "MASTER_PORT": str(port)})
    torch.set_num_threads(1)
    out = train(pairs, run, _cfg(steps=4, save_every=2), device="cpu", progress=False)
    torch.save({"step": out["step"]}, os.path.join(run, f"rank{rank}.pt"))
    torch.distributed.destroy_process_group()


def test_two_process_ddp_on_cpu(tiny_pairs, tmp_path):
    import torch.multiprocessing as mp

    run = tmp_path / "ddp"
    mp.spawn(_ddp_worker, args=(2, _free_port(), str(tiny_pairs), str(run)), nprocs=2, join=True)
    assert (run / "latest.pt").is_file() and (run / "best.pt").is_file()
    r0 = torch.load(run / "rank0.pt", weights_only=False)
    r1 = torch.load(run / "rank1.pt", weights_only=False)
    assert r0["step"] == r1["step"] == 4
    state = load_checkpoint(run / "latest.pt")
    assert state["step"] == 4
    assert all(torch.isfinite(w).all() for w in state["generator"].values() if w.is_floating_point())


def test_the_moving_average_of_the_generator_is_what_checkpoints_hand_on(tiny_pairs, tmp_path):
    from pix2grasp.generators.pix2pix.training import _Models

    m = _Models.build(_cfg(ema=0.9), torch.device("cpu"))
    before = {k: v.clone() for k, v in m.G_ema.state_dict().items()}
    with torch.no_grad():
        for p in m.G.parameters():
            p.add_(1.0)
    m.update_average(step=10_000)  # the ramp (1 + step) / (10 + step) is past 0.9: decay 0.9
    for k, v in m.G_ema.named_parameters():
        assert torch.allclose(v, 0.9 * before[k] + 0.1 * m.G.state_dict()[k]), k
    m.update_average(step=0)  # the first step: decay 1 / 10, the average is mostly G
    name, w = next(m.G_ema.named_parameters())
    now = m.G.state_dict()[name]
    assert torch.allclose(w, 0.1 * (0.9 * before[name] + 0.1 * now) + 0.9 * now)
    # Through train(): the checkpoint's generator is the average, the trained weights ride along, and
    # resuming continues both exactly.
    straight = train(tiny_pairs, tmp_path / "a", _cfg(ema=0.5), device="cpu", progress=False)
    train(tiny_pairs, tmp_path / "b", _cfg(ema=0.5), device="cpu", progress=False, stop_after=3)
    train(tiny_pairs, tmp_path / "b", _cfg(ema=0.5), device="cpu", progress=False, resume=True)
    a, b = load_checkpoint(tmp_path / "a" / "latest.pt"), load_checkpoint(tmp_path / "b" / "latest.pt")
    assert straight["step"] == 6
    assert any(not torch.equal(a["generator"][k], a["generator_train"][k]) for k in a["generator"])
    for key in ("generator", "generator_train"):
        for name, w in a[key].items():
            assert torch.equal(w, b[key][name]), (key, name)


def test_batchnorm_statistics_are_recomputed_for_the_saved_weights(tiny_pairs, tmp_path):
    from pix2grasp.generators.pix2pix.training import build_models, recompute_batchnorm

    plain = train(tiny_pairs, tmp_path / "a", _cfg(bn_batches=0), device="cpu", progress=False)
    fresh = train(tiny_pairs, tmp_path / "b", _cfg(bn_batches=3), device="cpu", progress=False)
    a, b = load_checkpoint(tmp_path / "a" / "latest.pt"), load_checkpoint(tmp_path / "b" / "latest.pt")
    # Training is untouched: the same losses and weights; only the statistics handed on differ.
    assert all(plain[k] == fresh[k] for k in ("loss_d", "loss_g_gan", "loss_l1"))
    stats = [k for k in a["generator"] if k.endswith(("running_mean", "running_var"))]
    assert stats and all(torch.equal(a["generator"][k], b["generator"][k]) for k in a["generator"] if k not in stats
                         and not k.endswith("num_batches_tracked"))
    assert any(not torch.equal(a["generator"][k], b["generator"][k]) for k in stats)
    # The statistics are the plain mean of the batches' own: the mean of their means, of their variances.
    cfg = TrainConfig.from_dict(b["config"])
    G, _ = build_models(cfg, "cpu")
    G.load_state_dict(a["generator"])
    norm = next(m for m in G.modules() if isinstance(m, torch.nn.BatchNorm2d))
    seen = []
    norm.register_forward_hook(lambda m, x, y: seen.append(x[0].detach().clone()))
    before, rng = {k: v.clone() for k, v in G.state_dict().items()}, torch.get_rng_state()
    data = PairData(tiny_pairs, "train")
    saved = recompute_batchnorm(G, data, cfg, RectangleStyle.from_dict(cfg.style), "cpu", 6)
    assert len(seen) == 3 and not saved.training
    twin = next(m for m in saved.modules() if isinstance(m, torch.nn.BatchNorm2d))
    assert torch.allclose(twin.running_mean, torch.stack([x.mean((0, 2, 3)) for x in seen]).mean(0), atol=1e-6)
    assert torch.allclose(twin.running_var, torch.stack([x.var((0, 2, 3)) for x in seen]).mean(0), atol=1e-6)
    assert twin.momentum == norm.momentum == 0.1
    assert all(torch.equal(v, before[k]) for k, v in G.state_dict().items())  # G itself is left as it was
    assert torch.equal(torch.get_rng_state(), rng)  # and so is the training's random stream
    # train's checkpoint holds what the function gives for the final step: seeded, the same twice.
    assert all(torch.equal(v, b["generator"][k]) for k, v in saved.state_dict().items())


def test_a_step_leaves_in_d_the_gradient_of_its_own_loss_alone(tiny_pairs):
    import copy

    from pix2grasp.generators.pix2pix.tensors import to_tensor
    from pix2grasp.generators.pix2pix.training import _Models, _train_step

    cfg = _cfg(head="region", mask_channel=True, best_of=2)
    data = PairData(tiny_pairs, "train")
    cfg = cfg.with_pairs(data.meta, 10.0, 10.0)
    style, dev = RectangleStyle.from_dict(cfg.style), torch.device("cpu")
    m = _Models.build(cfg, dev)
    batch = data.batch([0, 1], np.random.default_rng(0), style, cfg.jitter, cfg.flip, True, 2, regions=True)
    G, D, rng = copy.deepcopy(m.G), copy.deepcopy(m.D), torch.get_rng_state()
    _train_step(m, batch, cfg, dev, style)
    # D's loss on the step's own fake (the same dropout draw), by hand: what D's weights hold a gradient of.
    torch.set_rng_state(rng)
    a, b = to_tensor(batch["a"]), to_tensor(batch["targets"][:, 0])
    G.train(), D.train()
    fake = G(a, with_layers=True)[0].detach()
    bce = torch.nn.BCEWithLogitsLoss()
    p_fake, p_real = D(torch.cat([a, fake], 1)), D(torch.cat([a, b], 1))
    (0.5 * (bce(p_fake, torch.zeros_like(p_fake)) + bce(p_real, torch.ones_like(p_real)))).backward()
    for (name, p), q in zip(m.D.named_parameters(), D.parameters()):
        assert p.requires_grad and torch.allclose(p.grad, q.grad, atol=1e-6), name


def test_init_takes_the_weights_and_starts_a_new_schedule(tiny_pairs, tmp_path):
    from pix2grasp.generators.pix2pix.training import _Models

    first = train(tiny_pairs, tmp_path / "a", _cfg(), device="cpu", progress=False)
    assert first["step"] == 6
    state = load_checkpoint(tmp_path / "a" / "latest.pt")
    cfg = TrainConfig.from_dict(state["config"])
    fresh = _Models.build(cfg, torch.device("cpu"))
    fresh.initialise_from(tmp_path / "a" / "latest.pt", torch.device("cpu"))
    for k, v in fresh.G.state_dict().items():
        assert torch.equal(v, state["generator"][k]), k
    assert fresh.opt_g.state_dict()["state"] == {} and fresh.sched_g.last_epoch == 0  # new optimiser and schedule
    # Fine-tuning through train(): counts its own steps from 0 and records where it started.
    tuned = train(tiny_pairs, tmp_path / "b", _cfg(steps=3, save_every=3, init=str(tmp_path / "a" / "latest.pt")),
                  device="cpu", progress=False)
    assert tuned["step"] == 3
    again = load_checkpoint(tmp_path / "b" / "latest.pt")
    assert again["config"]["init"].endswith("latest.pt") and again["sched_g"]["last_epoch"] == 3
    with pytest.raises(InputError, match="does not fit"):
        _Models.build(replace(cfg, ngf=8), torch.device("cpu")).initialise_from(tmp_path / "a" / "latest.pt",
                                                                                 torch.device("cpu"))


def test_mix_fills_its_places_of_every_batch_and_leaves_the_rest_as_they_were(tiny_pairs, tiny_scenes, tmp_path):
    from click.testing import CliRunner

    from pix2grasp.cli import main
    from pix2grasp.generators.pix2pix.pairs import make_pairs
    from pix2grasp.generators.pix2pix.training import _augmented_batch, _training_batch, mixed_pairs

    cfg = _cfg(batch_size=3, mix=str(tiny_pairs), mix_per_batch=1, head="region", mask_channel=True, best_of=2)
    data = PairData(tiny_pairs, "train")
    mix = mixed_pairs(cfg, data)
    # Blank the mix's images and masks in memory, so its places can be told apart from the run's own pairs.
    mix.A[:], mix.mask[:] = 0, 0
    style = RectangleStyle.from_dict(cfg.style)
    batch = _training_batch(data, mix, np.random.default_rng(5), style, cfg)
    assert batch["a"].shape[0] == batch["targets"].shape[0] == batch["regions"].shape[0] == 3
    assert (batch["a"][2] == 0).all() and all((batch["a"][k] != 0).any() for k in (0, 1))
    assert (batch["regions"][2] > 0).any()  # the mix's rectangles are its targets
    # Without a mix the batch is the one the step always drew: the same draws of the same stream.
    alone = _training_batch(data, None, np.random.default_rng(5), style, replace(cfg, mix=""))
    rng = np.random.default_rng(5)
    old = _augmented_batch(data, rng.integers(0, len(data), 3), rng, style, cfg)
    assert all(np.array_equal(alone[k], old[k]) for k in old)
    # train() co-trains and records the mix; a mix cut otherwise, or one that leaves no place, is refused.
    s = train(tiny_pairs, tmp_path / "m", replace(cfg, steps=2, save_every=2), device="cpu", progress=False)
    assert s["step"] == 2 and load_checkpoint(tmp_path / "m" / "latest.pt")["config"]["mix"] == str(tiny_pairs)
    info = CliRunner().invoke(main, ["info", str(tmp_path / "m" / "latest.pt")])
    assert info.exit_code == 0 and f"co-trained with 1 of each batch from {tiny_pairs}" in info.output
    other = tmp_path / "pairs32"
    make_pairs(tiny_scenes, other, size=32, crop_size=300, split="object", val_fraction=0.25, progress=False)
    with pytest.raises(InputError, match="cut them alike"):
        mixed_pairs(replace(cfg, mix=str(other)), data)
    with pytest.raises(InputError, match="at least one"):
        mixed_pairs(replace(cfg, mix_per_batch=3), data)


def test_depth_channel_reaches_the_generator(tiny_pairs, tiny_scenes, tmp_path):
    from pix2grasp.datasets.images import read_depth, read_rgb
    from pix2grasp.generators.pix2pix.inference import Pix2PixModel

    data = PairData(tiny_pairs, "train")
    assert (tiny_pairs / "depth").is_dir() and (data.depth != 128).any()  # the scenes' depth was written
    rng = np.random.default_rng(0)
    both = data.batch([0, 1], rng, RectangleStyle(), 0.1, True,
                      mask_channel=True, depth_channel=True)
    assert both["a"].shape == (2, 64, 64, 5)
    assert data.inputs([0], mask_channel=False, depth_channel=True).shape == (1, 64, 64, 4)
    # Objects stand above the table: the crop's middle is nearer than its mean.
    assert data.depth[:, 28:36, 28:36].mean() > 128
    train(tiny_pairs, tmp_path / "d", _cfg(depth_channel=True), device="cpu", progress=False)
    model = Pix2PixModel(tmp_path / "d" / "latest.pt", device="cpu")
    assert next(model.G.parameters()).shape[1] == 4  # RGB + depth (the paper's recipe has no mask channel)
    image = next(tiny_scenes.rglob("*r.png"))
    _, _, net = model.prepare(read_rgb(image), read_depth(image.with_name(image.name.replace("r.png", "d.tiff"))))
    assert net.shape == (64, 64, 4) and (net[..., 3] != 128).any()
    files, _, _, _, _, (nets,) = model.read_batch([image], None)
    assert np.array_equal(nets[0], net)  # read_batch finds the depth beside the image


def test_masks_completed_by_depth_travel_from_the_pairs_to_annotate(tiny_scenes, tmp_path):
    import json
    import shutil

    from pix2grasp.datasets.crop import SquareCrop
    from pix2grasp.datasets.images import read_depth, read_rgb, write_rgb
    from pix2grasp.datasets.objects import centroid, object_mask
    from pix2grasp.generators.pix2pix.inference import Pix2PixModel
    from pix2grasp.generators.pix2pix.pairs import make_pairs

    # The scenes with each object's right half painted table-white: colour alone loses it, depth does not.
    tree = tmp_path / "white"
    shutil.copytree(tiny_scenes, tree)
    for image in sorted((tree / "01").glob("*r.png")):
        rgb = read_rgb(image)
        mask = object_mask(rgb)
        right = mask & (np.arange(rgb.shape[1]) > centroid(mask)[0])
        rgb[right] = np.median(rgb[~mask], axis=0)
        write_rgb(image, rgb)
    make_pairs(tree, tmp_path / "pairs", size=64, crop_size=300, split="object", val_fraction=0.0,
               progress=False, depth_mask=True)
    table = pq.read_table(tmp_path / "pairs" / "pairs.parquet")
    assert json.loads(table.schema.metadata[b"pix2grasp_pairs"])["depth_mask"] is True
    row = table.slice(0, 1).to_pylist()[0]
    image = tree / row["image"]
    rgb, depth = read_rgb(image), read_depth(image.with_name(image.name.replace("r.png", "d.tiff")))
    box = SquareCrop(row["crop_x0"], row["crop_y0"], row["crop_size"], row["size"])
    written = PairData(tmp_path / "pairs", "train").mask[0]
    assert np.array_equal(written, box.apply(object_mask(rgb, depth=depth).astype(np.uint8) * 255))
    assert (written > 0).sum() > 1.3 * (box.apply(object_mask(rgb).astype(np.uint8)) > 0).sum()
    train(tmp_path / "pairs", tmp_path / "run", _cfg(), device="cpu", progress=False)
    model = Pix2PixModel(tmp_path / "run" / "latest.pt", device="cpu")
    assert model.config.depth_mask and not model.config.depth_channel
    _, _, depths, _, _, _ = model.read_batch([image], None)
    assert np.array_equal(depths[0], depth)  # read for the masks alone: the generator takes no depth channel


def test_the_grasp_prior_is_drawn_from_the_augmented_mask_and_reaches_the_generator(tiny_pairs, tiny_scenes,
                                                                                     tmp_path):
    from pix2grasp.datasets.images import read_rgb
    from pix2grasp.datasets.objects import centroid, grasp_prior, object_mask
    from pix2grasp.generators.pix2pix.inference import Pix2PixModel

    data = PairData(tiny_pairs, "train")
    batch = data.batch([0, 1, 2, 3], np.random.default_rng(1), RectangleStyle(), 0.2, True, mask_channel=True,
                       rotate=True, prior_channel=True)
    assert batch["a"].shape == (4, 64, 64, 5)  # RGB, mask, prior
    for a in batch["a"]:
        mask, prior = a[..., 3], a[..., 4]
        assert np.array_equal(prior, grasp_prior(mask)) and prior.any()  # jittered, flipped, turned with the mask
        cx, cy = centroid(mask > 0)
        assert prior[int(cy), int(cx)] == 255  # through the centroid
    assert data.inputs([0], mask_channel=False, prior_channel=True).shape == (1, 64, 64, 4)
    train(tiny_pairs, tmp_path / "p", _cfg(prior_channel=True), device="cpu", progress=False)
    model = Pix2PixModel(tmp_path / "p" / "latest.pt", device="cpu")
    assert next(model.G.parameters()).shape[1] == 4  # RGB + prior (the paper's recipe has no mask channel)
    image = read_rgb(next(tiny_scenes.rglob("*r.png")))
    crop, _, net = model.prepare(image)
    assert np.array_equal(net[..., 3], grasp_prior(crop.apply(object_mask(image).astype(np.uint8) * 255)))


def test_export_keeps_the_generator_in_fp16_with_its_provenance_and_ranker(tiny_pairs, tmp_path):
    from pix2grasp.generators.pix2pix.bundle import export_generator, weights_digest
    from pix2grasp.generators.pix2pix.inference import Pix2PixModel
    from pix2grasp.generators.pix2pix.pairs import PairData
    from pix2grasp.generators.pix2pix.training import checkpoint_info, compute_platform

    train(tiny_pairs, tmp_path / "a", _cfg(rank="learned"), device="cpu", progress=False)
    # The run fitted its ranker on every training image (not the validation ones) and each checkpoint carries it.
    fitted = load_checkpoint(tmp_path / "a" / "latest.pt")["ranker"]
    assert fitted["images"] == len(PairData(tiny_pairs, "train").first_per_image())
    slim = export_generator(tmp_path / "a" / "latest.pt", tmp_path / "g.pt", provenance={"data": "8 scenes"})
    state = load_checkpoint(slim)
    assert all(v.dtype == torch.float16 for v in state["generator"].values() if v.is_floating_point())
    assert "discriminator" not in state and "opt_g" not in state
    assert slim.stat().st_size < (tmp_path / "a" / "latest.pt").stat().st_size / 2
    p = checkpoint_info(slim)["provenance"]
    assert p["data"] == "8 scenes" and p["step"] == 6 and p["package_version"]
    assert p["weights_sha256"] == weights_digest(state["generator"])
    # The platform the run's steps were computed on goes with the weights: a seed repeats them only there.
    assert p["trained_on"] == checkpoint_info(tmp_path / "a" / "latest.pt")["platform"] == compute_platform()
    full, half = Pix2PixModel(tmp_path / "a" / "latest.pt", "cpu"), Pix2PixModel(slim, "cpu")
    x = torch.rand(1, 3, 64, 64) * 2 - 1
    with torch.no_grad():
        assert (full.G(x) - half.G(x)).abs().max() < 0.02  # fp16 weights, fp32 arithmetic
    assert half.ranker == full.ranker is not None and checkpoint_info(slim)["ranker"] == fitted["images"]
    assert checkpoint_info(slim)["ranker_features"] == len(FEATURES) == len(fitted["features"])
    # A slim file starts a fine-tuning like any checkpoint: the generator taken, the discriminator new.
    tuned = train(tiny_pairs, tmp_path / "b", _cfg(steps=3, save_every=3, init=str(slim)), device="cpu", progress=False)
    assert tuned["step"] == 3


def test_make_model_learns_from_every_real_image_seeded_and_says_so(tiny_scenes, tmp_path):
    from pix2grasp.bundling import make_bundled_model
    from pix2grasp.datasets.images import list_images

    def make(name):
        return load_checkpoint(make_bundled_model(tiny_scenes, tmp_path / name, tmp_path / f"{name}.pt", steps=2,
                                                  size=64, crop_size=300, progress=False, echo=lambda *_: None))

    state = make("a")
    p = state["provenance"]
    assert state["step"] == 2 and p["steps"] == "2 steps, final weights" and "no validation split" in p["recipe"]
    # The pairs' masks completed by depth (the scenes have it), as pairs' default: annotate completes them alike.
    assert state["config"]["depth_mask"] and "masks completed by depth" in p["recipe"]
    # No validation split: the ranker, fitted on the training images, saw every image of the folder.
    assert state["ranker"]["images"] == len(list_images(tiny_scenes)) and "every one learned from" in p["data"]
    assert not (tmp_path / "a" / "scenes").exists()  # no synthetic stage unless pretrain_steps asks for one
    assert make("b")["provenance"]["weights_sha256"] == p["weights_sha256"]  # seeded: the same weights again


def test_the_paper_flag_sets_the_papers_scale_where_no_flag_says_otherwise(tiny_pairs, tmp_path):
    import json

    from click.testing import CliRunner

    from pix2grasp.cli import main

    r = CliRunner().invoke(main, ["train", str(tiny_pairs), str(tmp_path / "p"), "--paper", "--ngf", "4", "--ndf", "4",
                                  "--steps", "2", "--save-every", "2", "--patch", "16", "--device", "cpu"])
    assert r.exit_code == 0, r.output
    cfg = json.loads((tmp_path / "p" / "config.json").read_text())
    assert (cfg["head"], cfg["ngf"], cfg["steps"], cfg["batch_size"]) == ("image", 4, 2, 1)  # batch: the paper's


def test_a_member_may_draw_its_own_validation_objects(tiny_pairs):
    own = {s: PairData(tiny_pairs, s) for s in ("train", "val", "test")}
    objects = {s: {r["object_id"] for r in d.rows} for s, d in own.items()}
    draws = []
    for seed in range(6):
        new = {s: {r["object_id"] for r in PairData(tiny_pairs, s, val_seed=seed).rows} for s in ("train", "val", "test")}
        assert len(new["val"]) == len(objects["val"]) and not new["val"] & new["train"]  # as many, none on two sides
        assert new["train"] | new["val"] == objects["train"] | objects["val"] and new["test"] == objects["test"]
        draws.append(frozenset(new["val"]))
    assert len(set(draws)) > 1  # the seed draws other objects
    cfgs = TrainConfig(members=3, member_splits=True).member_configs()
    assert [(c.seed, c.val_seed, c.member_splits) for c in cfgs] == [(0, -1, False), (1, 1, False), (2, 2, False)]


def test_members_may_learn_from_draws_of_their_own_objects(tiny_pairs, tmp_path):
    everything = {r["object_id"] for r in PairData(tiny_pairs, "train").rows}
    draws = []
    for seed in range(6):
        half = PairData(tiny_pairs, "train", share=0.5, share_seed=seed)
        drawn = {r["object_id"] for r in half.rows}
        assert drawn < everything and len(drawn) == round(0.5 * len(everything))
        # Whole objects: every pair of a drawn object, none of the others.
        assert len(half) == sum(r["object_id"] in drawn for r in PairData(tiny_pairs, "train").rows)
        draws.append(frozenset(drawn))
    assert len(set(draws)) > 1
    # Each member of an ensemble learns (and fits its ranker) on the draw its own seed makes.
    train(tiny_pairs, tmp_path / "bag", _cfg(steps=2, save_every=2, rank="learned", members=2, member_objects=0.5),
          device="cpu", progress=False)
    for k, seed in enumerate((3, 4)):
        fitted = load_checkpoint(tmp_path / "bag" / f"member_{k}" / "latest.pt")
        assert fitted["config"]["member_objects"] == 0.5 and fitted["config"]["seed"] == seed
        assert fitted["ranker"]["images"] == len(PairData(tiny_pairs, "train", share=0.5,
                                                          share_seed=seed).first_per_image())
    from click.testing import CliRunner

    from pix2grasp.cli import main

    said = CliRunner().invoke(main, ["info", str(tmp_path / "bag" / "member_1" / "latest.pt")])
    assert said.exit_code == 0 and "learned from a draw of 50% of the training objects (seed 4)" in said.output


def _boxes_on_their_side(root, label_row: float):
    """Four images of a red box lying on its side, its top a 12 px strip 5 cm up, labelled across row ``label_row``."""
    from pix2grasp.datasets.cornell import write_cornell_sample
    from pix2grasp.datasets.geometry import params_to_corners
    from pix2grasp.datasets.images import write_depth, write_rgb

    for k in range(4):
        img = np.full((240, 320, 3), 226, np.uint8)
        x0 = 100 + 10 * k
        img[100:140, x0 : x0 + 80] = (150, 30, 40)
        yy, xx = np.mgrid[0:240, 0:320]
        depth = (1.0 + 0.0004 * yy + 0.0001 * xx).astype(np.float32)
        depth[100:112, x0 : x0 + 80] -= 0.05
        depth[112:140, x0 : x0 + 80] -= np.linspace(0.03, 0.0, 28, dtype=np.float32)[:, None]
        name = f"pcd01{k:02d}r.png"
        write_rgb(root / "01" / name, img)
        write_depth(root / "01" / f"pcd01{k:02d}d.tiff", depth)
        write_cornell_sample(root, f"01/{name}", params_to_corners([[x0 + 40, label_row, np.pi / 2, 10, 20]]))


@pytest.mark.parametrize("label_row, target", [(106.0, "top"), (120.0, "centroid")])
def test_pairs_learn_where_translated_labels_stay_right(tmp_path, label_row, target):
    from pix2grasp.generators.pix2pix.pairs import make_pairs

    _boxes_on_their_side(tmp_path / "data", label_row)
    s = make_pairs(tmp_path / "data", tmp_path / "pairs", size=64, crop_size=160, val_fraction=0.0, progress=False)
    # Labels across the top strip stay right only moved to the top's centroid; labels across the middle, to the mask's.
    right = s["translation_right"]
    assert s["translate_to"] == target and right["labels"] == 4
    assert (right["top"] > right["centroid"]) == (target == "top")
    assert TrainConfig().with_pairs(PairData(tmp_path / "pairs", "train").meta, 1.0, 1.0).translate_to == target
