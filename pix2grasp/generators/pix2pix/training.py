"""Pix2Pix training: step-based, checkpointed, resumable, validated by grasp accuracy, CPU or GPUs.

The paper's recipe (and the reference code's): vanilla GAN loss (BCE with
logits; LSGAN as an option), L1 weight 100, the discriminator's loss halved
(eq. 6), Adam 2e-4 with betas (0.5, 0.999), a constant learning rate then a
linear decay to zero, jitter-crop and flip augmentation. Augmentation is
applied to A and to the rectangle before B is drawn, so targets stay crisp.

Every batch is a function of ``(seed, step, rank)`` and the RNG states go
into each checkpoint, so ``resume`` continues exactly. A checkpoint is one
torch file: ``generator``, ``discriminator``, both optimizer states,
``step``, ``config`` (network sizes, crop policy, colours, thickness, the
median h and w of the training rectangles) and the RNG states; written to a
temporary file and renamed, so a half-written checkpoint never exists. With
``ema`` on, ``generator`` is the weights' moving average (what validation,
``best.pt`` and inference use) and ``generator_train`` the weights being trained.
With ``bn_batches`` > 0 (off by default) each checkpoint's ``generator`` carries BatchNorm
statistics recomputed for its own weights (:func:`recompute_batchnorm`), which
validation uses too; the run itself trains exactly as without them.
With ``rank='learned'`` the run fits a :class:`~pix2grasp.datasets.ranking.GraspRanker`
on the training pairs' masks and positives before the first step (its own
seeded RNG, so the generator's training is the same with it or without), and
every checkpoint carries it as ``ranker``; validation orders labels with it.
With ``mix`` (a second pairs folder, e.g. synthetic scenes) ``mix_per_batch``
places of every batch hold its pairs (:func:`mixed_pairs`): co-training. The
medians, the ranker, validation and BatchNorm's statistics stay the run's own pairs'.

Several GPUs (or CPU processes): launch with ``torchrun --nproc_per_node N``;
each rank draws its own batches, gradients are averaged by
DistributedDataParallel, and rank 0 alone writes.
"""

from __future__ import annotations

import copy
import json
import os
import platform
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import torch
from torch import nn

from ...datasets.drawing import RectangleStyle, contact_sheet, draw_rectangles
from ...datasets.files import atomic_path
from ...datasets.images import write_rgb
from ...datasets.problems import InputError
from ...datasets.ranking import GraspRanker, fit_ranker
from ...datasets.tables import write_table
from ...datasets.workers import blas_on_one_thread
from .config import TrainConfig
from .networks import define_D, define_G
from .pairs import PairData
from .tensors import to_tensor, to_uint8
from .views import first_views, undo_view_tensor, view_tensor

__all__ = ["train", "mixed_pairs", "load_checkpoint", "save_checkpoint", "run_checkpoints", "recompute_batchnorm",
           "resolve_device", "CHECKPOINT_FORMAT"]

CHECKPOINT_FORMAT = "pix2grasp-pix2pix"
CHECKPOINT_VERSION = 1


def resolve_device(device: str = "auto") -> torch.device:
    """``auto``: CUDA when present, else CPU."""
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(device)


def _gan_loss(mode: str):
    if mode == "vanilla":
        return nn.BCEWithLogitsLoss()
    if mode == "lsgan":
        return nn.MSELoss()
    raise ValueError(f"gan_mode must be 'vanilla' or 'lsgan', got {mode!r}")


def _lr_lambda(cfg: TrainConfig):
    start = int(cfg.steps * cfg.decay_start)

    def f(step):
        if step < start:
            return 1.0
        return max(0.0, 1.0 - (step - start) / max(1, cfg.steps - start))

    return f


def compute_platform() -> str:
    """What this process computes with: the torch build, the processor's vector instructions, the threads.

    A seeded run trains to the same weights again on the same platform. On another
    processor the kernels round differently (another vector width, another order of
    summation), and a GAN's training follows those last bits to other weights, so
    every checkpoint records the platform of its steps (``platform``).

    Returns
    -------
    platform : str

    Examples
    --------
    >>> compute_platform()  # doctest: +SKIP
    'torch 2.13.0+cpu, x86_64 AVX2, 2 threads'
    """
    return (f"torch {torch.__version__}, {platform.machine()} {torch.backends.cpu.get_cpu_capability()}, "
            f"{torch.get_num_threads()} threads")


def save_checkpoint(path, state: dict) -> Path:
    """Write a checkpoint atomically (temp file, then rename)."""
    with atomic_path(path) as tmp:
        torch.save(state, tmp)
    return Path(path)


def load_checkpoint(path, map_location="cpu") -> dict:
    """Read a pix2grasp checkpoint, refusing other formats, newer versions and corrupt files.

    Raises
    ------
    InputError
    """
    path = Path(path)
    try:
        state = torch.load(path, map_location=map_location, weights_only=False)
    except FileNotFoundError:
        raise InputError(path, "no such checkpoint") from None
    except Exception as err:  # torch raises many types for truncated or foreign files
        raise InputError(path, f"not a readable checkpoint ({err.__class__.__name__})") from None
    if not isinstance(state, dict) or state.get("format") != CHECKPOINT_FORMAT:
        raise InputError(path, "not a pix2grasp Pix2Pix checkpoint")
    if int(state.get("version", 0)) > CHECKPOINT_VERSION:
        raise InputError(path, f"checkpoint version {state['version']} is newer than this pix2grasp")
    return state


def run_checkpoints(path) -> list[Path]:
    """The checkpoints a path names: a file itself, a run folder's ``best.pt``, or an ensemble's, one per member.

    Parameters
    ----------
    path : str or Path
        A checkpoint file, a run folder (``RUN/best.pt``) or the folder of a
        run trained with ``members`` > 1 (``RUN/member_K/best.pt``).

    Returns
    -------
    checkpoints : list of Path
        One, or one per member in the order of K (of their seeds).

    Raises
    ------
    InputError
        A folder with neither.

    Examples
    --------
    >>> run_checkpoints("run/best.pt")
    [PosixPath('run/best.pt')]
    """
    path = Path(path)
    if not path.is_dir():
        return [path]
    if (path / "best.pt").is_file():
        return [path / "best.pt"]
    members = sorted(path.glob("member_*/best.pt"), key=lambda p: int(p.parent.name.removeprefix("member_")))
    if not members:
        raise InputError(path, "a folder with no best.pt and no member_K/best.pt: not a trained run")
    return members


def checkpoint_info(path) -> dict:
    """What a checkpoint is and where it came from, for ``pix2grasp info``.

    Returns
    -------
    info : dict
        ``path``, ``sha256`` (of the file), ``megabytes``, ``step``, ``parameters`` (generator),
        ``config`` (the run's :class:`TrainConfig` as a dict: recipe, size, crop, style, medians,
        ``init``), ``metrics`` (its validation at that step), ``best`` (the run's best step),
        ``ranker`` (the images it was fitted on, 0 for none), ``ranker_features`` (how many of
        :data:`~pix2grasp.datasets.ranking.FEATURES` it weighs, 0 for none), ``platform`` (what its steps were
        computed on, :func:`compute_platform`; None in checkpoints from before 2026-12-18) and
        ``provenance`` (an exported generator's data, steps, recipe and package version; else None).

    Examples
    --------
    >>> checkpoint_info("run/best.pt")["config"]["head"]  # doctest: +SKIP
    'layer'
    """
    import hashlib

    path = Path(path)
    state = load_checkpoint(path)
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    n_params = int(sum(v.numel() for v in state["generator"].values() if torch.is_floating_point(v)))
    return {"path": str(path), "sha256": digest, "megabytes": path.stat().st_size / 1e6, "step": int(state["step"]),
            "parameters": n_params, "config": state["config"], "metrics": state.get("metrics", {}),
            "best": state.get("best"), "ranker": int((state.get("ranker") or {}).get("images", 0)),
            "ranker_features": len((state.get("ranker") or {}).get("weights", ())),
            "platform": state.get("platform"), "provenance": state.get("provenance")}


def build_models(cfg: TrainConfig, device):
    style = RectangleStyle.from_dict(cfg.style)
    in_nc = 3 + int(cfg.mask_channel) + int(cfg.depth_channel) + int(cfg.prior_channel)
    G = define_G(cfg.size, cfg.ngf, in_nc, cfg.head, plate_color=style.plate_color,
                 opening_color=style.opening_color, thickness=style.thickness).to(device)
    D = define_D(cfg.patch, cfg.ndf, in_nc + 3).to(device)
    return G, D


def _edge_weights(b_real: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
    """1 where B differs from A (the drawn rectangle), 0 elsewhere: (..., 1, S, S) for B (..., 3, S, S)."""
    return ((b_real - a[..., :3, :, :]).abs().amax(dim=-3, keepdim=True) > 0.05).float()


def _region_moments(region: torch.Tensor) -> torch.Tensor:
    """Centre and second moments of soft regions, in units of their side.

    Parameters
    ----------
    region : Tensor, shape (..., 1, S, S)
        Weights in [0, 1].

    Returns
    -------
    Tensor, shape (..., 5)
        ``cx, cy`` and ``12 Sxx, 12 Syy, 12 Sxy``: a uniform ``w x h`` rectangle along x gives
        ``w**2, h**2, 0``, so the spread reads as the squared sides the annotator reads back.

    Examples
    --------
    >>> region = torch.zeros(1, 1, 8, 8)
    >>> region[..., 2:4, 0:8] = 1  # 8 wide, 2 high, centred at (4, 3) px
    >>> (_region_moments(region) * torch.tensor([8, 8, 64, 64, 64])).squeeze().tolist()
    [4.0, 3.0, 63.0, 3.0, 0.0]
    """
    side = region.shape[-1]
    grid = (torch.arange(side, device=region.device, dtype=region.dtype) + 0.5) / side
    mass = region.sum(dim=(-3, -2, -1)).clamp_min(1e-6)
    wx, wy = region.sum(dim=(-3, -2)), region.sum(dim=(-3, -1))  # marginals along x and y: (..., S)
    cx, cy = (wx * grid).sum(-1) / mass, (wy * grid).sum(-1) / mass
    dx, dy = grid - cx[..., None], grid - cy[..., None]
    sxx, syy = (wx * dx**2).sum(-1) / mass, (wy * dy**2).sum(-1) / mass
    sxy = (region[..., 0, :, :] * dy[..., :, None] * dx[..., None, :]).sum(dim=(-2, -1)) / mass
    return torch.stack([cx, cy, 12 * sxx, 12 * syy, 12 * sxy], dim=-1)


def _region_l1(layers: torch.Tensor, regions: torch.Tensor, targets: torch.Tensor, a: torch.Tensor,
               edge_weight: float, style: RectangleStyle, moment_weight: float = 0.0) -> torch.Tensor:
    """The region head's L1 to each of K targets, (N, K).

    The region layer against the filled rectangle, and the colour mix, on the target's lines only,
    against which edge it is (1 opening, 0 plate); both edge-weighted, since a rectangle and its lines
    are rare pixels. The image itself is not compared: its L1 would pay the head for painting inside
    its outline wherever a line might be, which it learns to do with a textured region. With
    ``moment_weight``, also the L1 between the region's moments and the target's
    (:func:`_region_moments`): per pixel, a blob over where several positives lie costs little, but
    its centre, spread and orientation are those of none of them.

    Parameters
    ----------
    layers : (N, 2, S, S)
        Region and colour mix in [0, 1].
    regions : (N, K, 1, S, S)
        The targets' rectangles filled, 0 or 1.
    targets : (N, K, 3, S, S)
        A with each target drawn, in [-1, 1].
    a : (N, C, S, S)
        The inputs.
    edge_weight : float
    style : RectangleStyle
        Its colours tell the two edges apart.
    moment_weight : float
        Weight of the moments' L1 (centre in crop sides, spread in squared crop sides); 0 leaves it out.
    """
    region, mix = layers[:, None, :1], layers[:, None, 1:2]
    lines = _edge_weights(targets, a.unsqueeze(1))
    def colour(rgb):
        return to_tensor(np.reshape(rgb, (1, 1, 3)).astype(np.float32), targets.device).to(targets.dtype)

    to_opening = (targets - colour(style.opening_color)).abs().sum(dim=-3, keepdim=True)
    to_plate = (targets - colour(style.plate_color)).abs().sum(dim=-3, keepdim=True)
    opening = (to_opening < to_plate).float()
    fill = ((region - regions).abs() * (1.0 + edge_weight * regions)).mean(dim=(2, 3, 4))
    edges = ((mix - opening).abs() * lines * (1.0 + edge_weight)).mean(dim=(2, 3, 4))
    if not moment_weight:
        return fill + edges
    moments = (_region_moments(region) - _region_moments(regions)).abs().sum(-1)
    return fill + edges + moment_weight * moments


@dataclass
class _Models:
    """The generator, the discriminator and what updates them: everything a checkpoint restores."""

    G: nn.Module
    D: nn.Module
    opt_g: torch.optim.Optimizer
    opt_d: torch.optim.Optimizer
    sched_g: torch.optim.lr_scheduler.LambdaLR
    sched_d: torch.optim.lr_scheduler.LambdaLR
    scaler: torch.amp.GradScaler
    #: The moving average of G's weights (``cfg.ema`` > 0), else None.
    G_ema: nn.Module | None = None
    ema: float = 0.0

    @classmethod
    def build(cls, cfg: TrainConfig, dev: torch.device) -> "_Models":
        torch.manual_seed(cfg.seed)
        G, D = build_models(cfg, dev)
        if dev.type == "cuda":
            G = G.to(memory_format=torch.channels_last)
            D = D.to(memory_format=torch.channels_last)
        opt_g = torch.optim.Adam(G.parameters(), lr=cfg.lr, betas=(cfg.beta1, 0.999))
        opt_d = torch.optim.Adam(D.parameters(), lr=cfg.lr, betas=(cfg.beta1, 0.999))
        scaler = torch.amp.GradScaler("cuda", enabled=cfg.amp and dev.type == "cuda")
        return cls(G, D, opt_g, opt_d, torch.optim.lr_scheduler.LambdaLR(opt_g, _lr_lambda(cfg)),
                   torch.optim.lr_scheduler.LambdaLR(opt_d, _lr_lambda(cfg)), scaler,
                   copy.deepcopy(G).requires_grad_(False) if cfg.ema > 0 else None, cfg.ema)

    def initialise_from(self, path, dev: torch.device) -> None:
        """Take the weights of another run's checkpoint; the optimisers and schedules stay new.

        The generator must have the same architecture (size, ngf, head, input channels); the
        discriminator's weights are taken when they fit (same patch and ndf) and left new otherwise.

        Raises
        ------
        InputError
            Not a checkpoint, or a generator of another shape.
        """
        state = load_checkpoint(path, map_location=dev)
        try:
            self.G.load_state_dict(state["generator"])
        except RuntimeError as err:
            raise InputError(path, f"its generator does not fit this config ({str(err).splitlines()[0]})") from None
        if self.G_ema is not None:
            self.G_ema.load_state_dict(state["generator"])
        try:
            self.D.load_state_dict(state["discriminator"])
        except (KeyError, RuntimeError):
            pass  # none (a slim, exported generator) or another (patch, ndf): a new one learns against it

    def distribute(self, dev: torch.device) -> None:
        """Wrap G and D in DistributedDataParallel: gradients are averaged over the ranks."""
        from torch.nn.parallel import DistributedDataParallel as DDP

        ids = [dev.index] if dev.type == "cuda" else None
        self.G, self.D = DDP(self.G, device_ids=ids), DDP(self.D, device_ids=ids)

    def plain(self) -> tuple[nn.Module, nn.Module]:
        """G and D without their DistributedDataParallel wrappers."""
        return getattr(self.G, "module", self.G), getattr(self.D, "module", self.D)

    @property
    def generator(self) -> nn.Module:
        """The generator that validation scores and checkpoints hand on: the moving average when kept."""
        return self.G_ema if self.G_ema is not None else self.plain()[0]

    @torch.no_grad()
    def update_average(self, step: int) -> None:
        """Move the average towards G after ``step`` updates (a no-op without ``ema``).

        The decay ramps up as ``(1 + step) / (10 + step)`` to ``ema``, so that the first
        steps' random weights do not linger in the average.
        """
        if self.G_ema is None:
            return
        decay = min(self.ema, (1 + step) / (10 + step))
        for avg, now in zip(self.G_ema.state_dict().values(), self.plain()[0].state_dict().values()):
            if avg.is_floating_point():
                avg.lerp_(now, 1.0 - decay)
            else:
                avg.copy_(now)  # BatchNorm's batch counter

    def state(self, saved: nn.Module) -> dict:
        """Everything a checkpoint restores; ``saved``: the generator it hands on (:attr:`generator`, or a copy
        with recomputed BatchNorm statistics)."""
        g, d = self.plain()
        trained = {"generator_train": g.state_dict()} if self.G_ema is not None else {}
        return {"generator": saved.state_dict(), **trained, "discriminator": d.state_dict(),
                "opt_g": self.opt_g.state_dict(), "opt_d": self.opt_d.state_dict(),
                "sched_g": self.sched_g.state_dict(), "sched_d": self.sched_d.state_dict(),
                "scaler": self.scaler.state_dict()}

    def load(self, state: dict) -> None:
        self.G.load_state_dict(state.get("generator_train", state["generator"]))
        if self.G_ema is not None:
            self.G_ema.load_state_dict(state["generator"])
        self.D.load_state_dict(state["discriminator"])
        for name in ("opt_g", "opt_d", "sched_g", "sched_d"):
            getattr(self, name).load_state_dict(state[name])
        self.scaler.load_state_dict(state.get("scaler", {}))


def _distributed(device: str) -> tuple[int, int, torch.device]:
    """(rank, world size, device) of this process; joins the process group under torchrun."""
    rank = int(os.environ.get("RANK", 0))
    world = int(os.environ.get("WORLD_SIZE", 1))
    dev = resolve_device(device)
    if world > 1:
        import torch.distributed as dist

        if not dist.is_initialized():
            dist.init_process_group("nccl" if dev.type == "cuda" else "gloo")
        if dev.type == "cuda":
            dev = torch.device("cuda", int(os.environ.get("LOCAL_RANK", 0)))
            torch.cuda.set_device(dev)
    return rank, world, dev


def _train_step(m: _Models, batch: dict, cfg: TrainConfig, dev: torch.device, style: RectangleStyle) -> dict:
    """One D update and one G update on a batch of pixels (:meth:`PairData.batch`); the step's losses.

    References
    ----------
    The paper's eq. 6 (D's loss, halved) and eq. 8 (G's: GAN term + lambda x L1). The L1 is taken
    against the nearest of the targets (best-of; one target unless asked), so that the generator
    commits to one grasp instead of averaging all of them into a smear; the region head's L1 is on
    its region and edge colours (:func:`_region_l1`). D is frozen for G's update, as the reference
    pix2pix code freezes it (``set_requires_grad(netD, False)``).
    """
    gan = _gan_loss(cfg.gan_mode)
    use_amp = cfg.amp and dev.type == "cuda"
    region_head = cfg.head == "region"
    a, targets = to_tensor(batch["a"], dev), to_tensor(batch["targets"], dev)
    b = targets[:, 0]
    if dev.type == "cuda":
        a, b = a.contiguous(memory_format=torch.channels_last), b.contiguous(memory_format=torch.channels_last)
    m.G.train()
    m.D.train()
    with torch.autocast(dev.type, enabled=use_amp):
        fake, layers = m.G(a, with_layers=True) if region_head else (m.G(a), None)
    m.opt_d.zero_grad(set_to_none=True)
    with torch.autocast(dev.type, enabled=use_amp):
        pred_fake = m.D(torch.cat([a, fake.detach()], 1))
        pred_real = m.D(torch.cat([a, b], 1))
        loss_d = 0.5 * (gan(pred_fake, torch.zeros_like(pred_fake))
                        + gan(pred_real, torch.full_like(pred_real, 1.0 - cfg.label_smoothing)))
    m.scaler.scale(loss_d).backward()
    m.scaler.step(m.opt_d)
    m.opt_g.zero_grad(set_to_none=True)
    # G's loss reaches G through D, but D's own weights need no gradient from it: the next D step would discard
    # it. Frozen (as the reference pix2pix does), D's backward skips its weight gradients; G's are computed as before.
    critic = m.plain()[1].requires_grad_(False)
    try:
        with torch.autocast(dev.type, enabled=use_amp):
            pred = critic(torch.cat([a, fake], 1))
            loss_gan = gan(pred, torch.ones_like(pred))
            if region_head:
                regions = torch.from_numpy(batch["regions"]).to(dev).movedim(-1, -3)
                per = _region_l1(layers.float(), regions, targets.float(), a, cfg.edge_weight, style,
                                 cfg.moment_weight)
            else:
                w = 1.0 + cfg.edge_weight * _edge_weights(targets, a.unsqueeze(1)) if cfg.edge_weight else 1.0
                per = ((fake.float().unsqueeze(1) - targets.float()).abs() * w).mean(dim=(2, 3, 4))
            loss_l1 = per.min(dim=1).values.mean()
            loss_g = loss_gan + cfg.lambda_l1 * loss_l1
        m.scaler.scale(loss_g).backward()
    finally:
        critic.requires_grad_(True)
    m.scaler.step(m.opt_g)
    m.scaler.update()
    m.sched_g.step()
    m.sched_d.step()
    m.update_average(m.sched_g.last_epoch)
    return {"loss_d": loss_d.item(), "loss_g_gan": loss_gan.item(), "loss_l1": loss_l1.item()}


#: What a resumed run may change: a longer schedule, or checkpoints at other steps.
_RESUMABLE_CHANGES = ("steps", "save_every")


def _recipe_changes(saved: dict, cfg: TrainConfig) -> list[str]:
    """The options in which ``cfg`` differs from a checkpoint's ``saved`` config, as ``'name saved -> new'``.

    An option the checkpoint predates counts at the value runs trained with before it existed
    (:meth:`TrainConfig.from_dict`, as a checkpoint is read).

    Parameters
    ----------
    saved : dict
        A checkpoint's ``config``.
    cfg : TrainConfig
        The config a run is to continue with (its pairs' fields filled in).

    Returns
    -------
    changes : list of str
        Empty when the run can continue as it was trained; ``steps`` and ``save_every`` may always change.

    Examples
    --------
    >>> from dataclasses import asdict, replace
    >>> cfg = TrainConfig()
    >>> _recipe_changes(asdict(replace(cfg, steps=10)), cfg)
    []
    >>> _recipe_changes(asdict(cfg), replace(cfg, edge_weight=3.0))
    ['edge_weight 5.0 -> 3.0']
    """
    before = asdict(TrainConfig.from_dict(saved))
    return [f"{key} {before[key]!r} -> {new!r}" for key, new in asdict(cfg).items()
            if key not in _RESUMABLE_CHANGES and before[key] != new]


class _Checkpointer:
    """A run folder's checkpoints: ``config.json``, ``latest.pt``, ``best.pt`` and one per save.

    A checkpoint holds the models' and optimisers' states, the step, the RNG, the
    config (with the drawing and crop parameters), the step's metrics and the
    ``best`` pointer, so that a resumed run continues exactly.
    """

    def __init__(self, run: Path, cfg: TrainConfig, ranker: GraspRanker | None = None):
        self.run, self.cfg, self.ranker = run, cfg, ranker
        self.best: dict | None = None

    def resume(self, m: _Models, dev: torch.device) -> int:
        """Load ``latest.pt`` into ``m``; the step it was saved at (0 when there is none)."""
        if not (self.run / "latest.pt").is_file():
            return 0
        state = load_checkpoint(self.run / "latest.pt", map_location=dev)
        changed = _recipe_changes(state["config"], self.cfg)
        if changed:
            # Continuing would give weights of neither recipe, and a finished run would return its old weights.
            raise InputError(self.run / "latest.pt", "trained with another recipe (" + ", ".join(changed)
                             + "): resume it with its own options, or train into a new run folder")
        if int(state["step"]) > self.cfg.steps:
            # A finished run would hand back weights trained past this schedule, as if they were of it.
            raise InputError(self.run / "latest.pt", f"trained to step {state['step']}, past this run's "
                             f"{self.cfg.steps} steps: resume it with at least {state['step']}, or train into a "
                             "new run folder")
        m.load(state)
        torch.set_rng_state(state["torch_rng"])
        self.best = state.get("best")
        return int(state["step"])

    def start(self) -> None:
        self.run.mkdir(parents=True, exist_ok=True)
        with atomic_path(self.run / "config.json") as tmp:
            tmp.write_text(json.dumps(asdict(self.cfg), indent=2))

    def save(self, step: int, m: _Models, saved: nn.Module, metrics: dict, sheet: np.ndarray | None = None) -> None:
        """Write this step's checkpoint, ``latest.pt``, the metrics row and the sample sheet;
        ``best.pt`` when its accuracy (or -L1) is the best so far, every time when there is no validation.
        ``saved``: the generator the checkpoint hands on (see :meth:`_Models.state`)."""
        if sheet is not None:
            write_rgb(self.run / "samples" / f"step_{step:07d}.png", sheet)
        _append_metrics(self.run / "metrics.parquet", metrics)
        key = metrics.get("accuracy", -metrics["val_l1"])
        state = {"format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION, "step": step, "config": asdict(self.cfg),
                 **m.state(saved), "torch_rng": torch.get_rng_state(), "metrics": metrics, "best": self.best,
                 "ranker": self.ranker.to_dict() if self.ranker else None, "platform": compute_platform()}
        # Without validation pairs (val_l1 NaN) no step is better than another: best.pt is the latest weights.
        if self.best is None or key > self.best["key"] or not np.isfinite(key):
            self.best = {"key": float(key), "step": step}
            state["best"] = self.best
            save_checkpoint(self.run / "best.pt", state)
        save_checkpoint(self.run / "checkpoints" / f"step_{step:07d}.pt", state)
        save_checkpoint(self.run / "latest.pt", state)


@blas_on_one_thread
def train(
    pairs,
    run,
    config: TrainConfig,
    *,
    device: str = "auto",
    resume: bool = False,
    score_fn: Callable | None = None,
    progress: bool = True,
    stop_after: int | None = None,
) -> dict:
    """Train Pix2Pix on pairs, writing checkpoints and metrics into ``run``.

    Parameters
    ----------
    pairs : str or Path
        A folder from :func:`~.pairs.make_pairs`.
    run : str or Path
        The run folder: ``config.json``, ``checkpoints/step_XXXXXXX.pt``,
        ``latest.pt``, ``best.pt``, ``metrics.parquet``, and ``samples/step_XXXXXXX.png``
        (validation inputs beside the generator's outputs, at each save).
        With ``config.members`` > 1, one such folder per member,
        ``run/member_K`` (:meth:`TrainConfig.member_configs`), trained one
        after another; :func:`run_checkpoints` finds their ``best.pt``.
    config : TrainConfig
        Crop, size, style and medians are taken from the pairs.
    device : str
        ``auto``, ``cpu``, ``cuda``, ``cuda:1``...
    resume : bool
        Continue from ``run/latest.pt`` exactly.
    score_fn : callable, optional
        ``score_fn(fake, data, index, config, ranker=None) -> dict`` of validation
        metrics with at least ``accuracy`` (the annotator's); validation L1 is
        always recorded. ``best.pt`` follows ``accuracy`` when given, else the L1;
        pairs without a validation split (``val_fraction`` 0) make it the final weights.
    stop_after : int, optional
        Stop after this many steps of this call (tests use it to interrupt).

    Returns
    -------
    summary : dict
        ``step``, ``seconds``, ``seconds_per_step``, last losses and metrics, paths;
        for an ensemble, ``members`` (each member's summary), ``seconds`` their sum.

    References
    ----------
    The paper's training of Pix2Pix (eq. 6 to 9, by :func:`_train_step`).
    Members that vote are an ensemble of independently seeded runs, not in
    the paper.
    """
    # A folder holds one run or one ensemble: run_checkpoints would read the one and miss the other.
    if config.members != 1 and (Path(run) / "best.pt").is_file():
        raise InputError(run, "holds one run (best.pt) already: train an ensemble into another folder")
    if config.members == 1 and any(Path(run).glob("member_*/best.pt")):
        raise InputError(run, "holds an ensemble (member_K/) already: train one run into another folder")
    kw = dict(device=device, resume=resume, score_fn=score_fn, progress=progress, stop_after=stop_after)
    if config.members == 1:
        return _train_run(pairs, Path(run), config, label="train", **kw)
    configs = config.member_configs()
    members = [_train_run(pairs, Path(run) / f"member_{k}", member, label=f"train {k + 1}/{len(configs)}", **kw)
               for k, member in enumerate(configs)]
    seconds = sum(m["seconds"] for m in members)
    return {"members": members, "step": min(m["step"] for m in members), "seconds": seconds,
            "seconds_per_step": seconds / max(sum(m["step"] for m in members), 1), "best": None, "run": str(run)}


def _train_run(pairs, run: Path, config: TrainConfig, *, device, resume, score_fn, progress, stop_after,
               label: str) -> dict:
    """One run of :func:`train` (``config.members`` is 1); ``label`` names its progress bar."""
    from ...datasets.progress import progress as progress_bar

    rank, world, dev = _distributed(device)
    data = PairData(pairs, "train", config.val_seed, share=config.member_objects, share_seed=config.seed)
    if len(data) == 0:
        raise InputError(pairs, "no training pairs")
    val = PairData(pairs, "val", config.val_seed)
    h_train, w_train = _sides(data.corners)
    cfg = config.with_pairs(data.meta, np.median(h_train), np.median(w_train), np.percentile(w_train, 95))
    style = RectangleStyle.from_dict(cfg.style)
    mix = mixed_pairs(cfg, data)
    models = _Models.build(cfg, dev)
    ranker = fit_training_ranker(data, cfg) if cfg.rank == "learned" else None
    checkpoints = _Checkpointer(run, cfg, ranker)
    step = checkpoints.resume(models, dev) if resume else 0
    if step == 0 and cfg.init:
        models.initialise_from(cfg.init, dev)
    if step == 0 and rank == 0:
        checkpoints.start()
    if world > 1:
        models.distribute(dev)
    target = min(step + (stop_after if stop_after is not None else cfg.steps - step), cfg.steps)
    bar = progress_bar(target - step, label, "step", enabled=progress and rank == 0)
    t0, start_step, losses = time.perf_counter(), step, {}
    while step < target:
        rng = np.random.default_rng([cfg.seed, step, rank])
        batch = _training_batch(data, mix, rng, style, cfg)
        losses = _train_step(models, batch, cfg, dev, style)
        step += 1
        bar.set_postfix(d=losses["loss_d"], g=losses["loss_g_gan"], l1=losses["loss_l1"])
        bar.update()
        if step % cfg.save_every == 0 or step == cfg.steps:
            if rank == 0:
                saved = recompute_batchnorm(models.generator, data, cfg, style, dev, step) if cfg.bn_batches \
                    else models.generator
                metrics, sheet = validate(saved, val, cfg, dev, score_fn, ranker)
                checkpoints.save(step, models, saved,
                                 {**metrics, "step": step, **losses, "seconds": time.perf_counter() - t0}, sheet)
            if world > 1:
                torch.distributed.barrier()
    bar.close()
    seconds = time.perf_counter() - t0
    return {"step": step, "seconds": seconds, "seconds_per_step": seconds / max(step - start_step, 1), **losses,
            "best": checkpoints.best, "run": str(run)}


def mixed_pairs(cfg: TrainConfig, data: PairData) -> PairData | None:
    """The training pairs of ``cfg.mix`` that co-train beside ``data`` (None without ``mix``).

    Parameters
    ----------
    cfg : TrainConfig
        ``mix`` (a pairs folder, '' for none) and ``mix_per_batch``.
    data : PairData
        The run's own training pairs: the mix must be cut at their crop and size.

    Returns
    -------
    PairData or None

    Raises
    ------
    InputError
        The mix has no training pairs, or another crop or size; or ``mix_per_batch`` leaves
        no place in a batch for the run's own pairs.

    Examples
    --------
    >>> mixed_pairs(TrainConfig(), None) is None  # no mix: the run's pairs alone
    True
    """
    if not cfg.mix:
        return None
    if not 1 <= cfg.mix_per_batch < cfg.batch_size:
        raise InputError(cfg.mix, f"mix_per_batch {cfg.mix_per_batch} must leave the pairs at least one of the "
                                  f"batch's {cfg.batch_size} places")
    mix = PairData(cfg.mix, "train")
    if len(mix) == 0:
        raise InputError(cfg.mix, "no training pairs to mix in")
    theirs, ours = ((m.get("size"), m.get("crop_size")) for m in (mix.meta, data.meta))
    if theirs != ours:
        raise InputError(cfg.mix, f"pairs of size {theirs[0]} px from {theirs[1]} px crops, where the training "
                                  f"pairs have {ours[0]} px from {ours[1]} px: cut them alike")
    return mix


def _training_batch(data: PairData, mix: PairData | None, rng: np.random.Generator, style: RectangleStyle,
                    cfg: TrainConfig) -> dict:
    """One step's batch: ``cfg.batch_size`` pairs drawn from ``data``, or, with ``mix``, ``cfg.mix_per_batch`` of
    them from ``mix`` after the rest from ``data`` (the rectangles drawn in ``data``'s style either way)."""
    if mix is None:
        return _augmented_batch(data, rng.integers(0, len(data), cfg.batch_size), rng, style, cfg)
    own = _augmented_batch(data, rng.integers(0, len(data), cfg.batch_size - cfg.mix_per_batch), rng, style, cfg)
    mixed = _augmented_batch(mix, rng.integers(0, len(mix), cfg.mix_per_batch), rng, style, cfg)
    return {key: np.concatenate([own[key], mixed[key]]) for key in own}


def _augmented_batch(data: PairData, index, rng: np.random.Generator, style: RectangleStyle, cfg: TrainConfig,
                     targets: bool = True) -> dict:
    """A training batch of ``data``, augmented as ``cfg`` says; without ``targets``, only the alternatives and
    regions the loss alone needs are left out (the inputs are the same draw)."""
    return data.batch(index, rng, style, cfg.jitter, cfg.flip, cfg.mask_channel, cfg.best_of if targets else 0,
                      cfg.rotate, regions=targets and cfg.head == "region", depth_channel=cfg.depth_channel,
                      prior_channel=cfg.prior_channel, zoom=cfg.zoom, colour=cfg.colour, tilt=cfg.tilt)


#: Third entry of the seed of the batches :func:`recompute_batchnorm` draws: no training rank uses it, so they are
#: never a training step's batches.
_BATCHNORM_STREAM = 0xB47C


@torch.no_grad()
def recompute_batchnorm(G: nn.Module, data: PairData, cfg: TrainConfig, style: RectangleStyle, device,
                        step: int) -> nn.Module:
    """A copy of ``G`` whose BatchNorm statistics are a plain mean over augmented training batches.

    BatchNorm's running statistics are a moving average (momentum 0.1) over the last
    few dozen batches of 4, each taken with the weights of its own step: a noisy
    estimate, and one of weights that are no longer the saved ones. Here they are
    reset and accumulated with equal weight over ``cfg.bn_batches`` batches of
    ``cfg.batch_size`` training pairs, augmented as in training (jitter, flip, dropout
    on), with the weights being saved. ``G`` itself, the torch RNG and the training's
    batches are untouched, so training goes on as it would have without this.

    Parameters
    ----------
    G : nn.Module
        The generator at this step (its BatchNorm layers are ``nn.BatchNorm2d``).
    data : PairData
        The training pairs.
    cfg : TrainConfig
        ``bn_batches``, ``batch_size``, ``seed`` and the augmentation fields.
    style : RectangleStyle
    device : torch.device
    step : int
        The step being saved: with ``cfg.seed``, the seed of the batches drawn.

    Returns
    -------
    nn.Module
        A copy of ``G`` in eval mode; its weights are ``G``'s, its statistics new.

    References
    ----------
    Ioffe and Szegedy (2015), BatchNorm's population statistics at inference; Izmailov et al.
    (2018), the statistics recomputed for weights that no batch was run with.

    Examples
    --------
    >>> saved = recompute_batchnorm(G, data, cfg, style, "cpu", 1000)  # doctest: +SKIP
    """
    saved = copy.deepcopy(G)
    norms = [(m, m.momentum) for m in saved.modules() if isinstance(m, nn.BatchNorm2d)]
    for m, _ in norms:
        m.reset_running_stats()
        m.momentum = None  # a cumulative, equally weighted mean
    rng = np.random.default_rng([cfg.seed, step, _BATCHNORM_STREAM])
    devices = [device] if torch.device(device).type == "cuda" else []
    with torch.random.fork_rng(devices=devices):
        torch.manual_seed(int(rng.integers(2**31)))
        saved.train()
        for _ in range(cfg.bn_batches):
            index = rng.integers(0, len(data), cfg.batch_size)
            saved(to_tensor(_augmented_batch(data, index, rng, style, cfg, targets=False)["a"], device))
    for m, momentum in norms:
        m.momentum = momentum
    return saved.eval()


def fit_training_ranker(data: PairData, cfg: TrainConfig) -> GraspRanker:
    """The ranker of a run: fitted on each training image's mask and positives (crop pixels), seeded by the run.

    References
    ----------
    :func:`pix2grasp.datasets.ranking.fit_ranker`.
    """
    first = data.first_per_image()
    return fit_ranker([data.mask[i] > 127 for i in first], [data.positives[i] for i in first], seed=cfg.seed)


def _sides(corners: np.ndarray):
    """Plate sizes h = |p1 p2| and openings w = |p0 p1| of corners (N, 4, 2)."""
    h = np.linalg.norm(corners[:, 2] - corners[:, 1], axis=1)
    w = np.linalg.norm(corners[:, 1] - corners[:, 0], axis=1)
    return h, w


def _append_metrics(path: Path, metrics: dict) -> None:
    row = pa.Table.from_pylist([metrics])
    if path.is_file():
        old = pq.read_table(path)
        row = pa.concat_tables([old, row.cast(old.schema)]) if set(old.column_names) == set(row.column_names) \
            else pa.concat_tables([old, row], promote_options="default")
    write_table(path, row, kind="metrics")


@torch.no_grad()
def generate_batch(G: nn.Module, a: torch.Tensor, batch_size: int = 16) -> torch.Tensor:
    """Run the generator on inputs (N, C, S, S) in chunks; returns (N, 3, S, S) in [-1, 1]."""
    out = [G(a[i : i + batch_size]) for i in range(0, len(a), batch_size)]
    return torch.cat(out) if out else a[:, :3]


def generate_view(G: nn.Module, a: torch.Tensor, k: int) -> np.ndarray:
    """The generator's outputs on view ``k`` of inputs (N, C, S, S), turned back: (N, S, S, 3) uint8."""
    return to_uint8(undo_view_tensor(generate_batch(G, view_tensor(a, k)), k))


def validate(G: nn.Module, val: PairData, cfg: TrainConfig, device, score_fn=None,
             ranker: GraspRanker | None = None) -> tuple[dict, np.ndarray | None]:
    """Validation L1 on one pair per val image, and ``score_fn``'s grasp metrics on the same images.

    ``val_l1`` is against the pair's own rectangle, ``val_l1_nearest`` against the
    nearest positive of the image (what the best-of loss trains for). ``score_fn``
    gets the generator's outputs on ``cfg.val_views`` views, mapped back, (N, V, S, S, 3),
    and the run's ``ranker``.

    Returns
    -------
    metrics : dict
    sheet : ndarray (H, W, 3) uint8 or None
        Input | output side by side for the first 16 images (what ``run/samples/`` keeps).
    """
    if len(val) == 0:
        return {"val_l1": float("nan")}, None
    index = val.first_per_image()[: cfg.val_images]
    style = RectangleStyle.from_dict(cfg.style)
    G.eval()
    a = to_tensor(val.inputs(index, cfg.mask_channel, cfg.depth_channel, cfg.prior_channel), device)
    fake = generate_batch(G, a)
    b = to_tensor(np.stack([draw_rectangles(val.A[i], val.corners[i : i + 1], style) for i in index]), device)
    nearest = [min(float((fake[j] - to_tensor(draw_rectangles(val.A[i], p[None], style), device)).abs().mean())
                   for p in val.positives[i]) for j, i in enumerate(index)]
    metrics = {"val_l1": float((fake - b).abs().mean()), "val_l1_nearest": float(np.mean(nearest))}
    out = to_uint8(fake)
    if score_fn is not None:
        # Views as uint8 as soon as they are made: at 256 px, eight float copies of the batch are large.
        views = [out] + [generate_view(G, a, k) for k in first_views(max(cfg.val_views, 1))[1:]]
        metrics.update(score_fn(np.stack(views, axis=1), val, index, cfg, ranker=ranker))
    G.train()
    sheet = contact_sheet([np.concatenate([val.A[i], o], axis=1) for i, o in zip(index[:16], out)], columns=4,
                          captions=[val.rows[i]["image_id"] for i in index[:16]], tile=2 * val.size)
    return metrics, sheet
