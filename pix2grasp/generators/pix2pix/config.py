"""Pix2Pix training options, one source for the library, the command line, the demo and the benchmarks.

``TrainConfig()`` is the default recipe of ``pix2grasp train``, the winner
of ``benchmarks/real_photos.py`` (object-wise cross-validation on real
Cornell photographs) at CPU scale: the region head (the rectangle's region,
drawn as its outline), the object mask as a fourth input channel, extra L1
weight on the rectangle's pixels, the best-of-6 L1 loss and L1 x 1000, with
a small generator (ngf 16, ndf 16), batches of 4 and 1,000 steps, training
crops enlarged at random by up to a further quarter (``zoom``), the
rectangles' sizes as the generator draws them (``refine='none'``), and the
views' five best-supported rectangles ordered by a ranker learned from the
training labels (``rank='learned'``, :mod:`pix2grasp.datasets.ranking`);
one run (``members=1``; more vote together, :meth:`TrainConfig.member_configs`)
with BatchNorm's moving-average statistics (``bn_batches=0``), whose span
limit judges the object's top where depth shows one (``top_span``). It is
also the bundled model's recipe (``make model``).
``TrainConfig.paper()`` is the paper's exact recipe (``train --paper``): the
U-Net's own image output, RGB input, plain L1 x 100 against one target,
sizes fixed to the training medians, the best-supported rectangle first
(:data:`PAPER`, the fields an explicit flag must not contradict), at the
paper's scale (:data:`PAPER_SCALE`: ngf 64, batch 1, 100K steps, one run, BatchNorm's
moving averages, no zoom, the span limit on the whole mask, which explicit flags may change). ``HEADS`` are the
generator outputs to choose from, ``RANKS`` the orders of a model's labels.

Each field's ``metadata['help']`` is the help text of its ``train`` option.
The module is free of torch so the command line reads it without loading torch.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace

from ...datasets.drawing import RectangleStyle

__all__ = ["HEADS", "PAIRS_FIELDS", "PAPER", "PAPER_SCALE", "PREDATES", "RANKS", "RECIPE_FIELDS", "REFINES", "SCALES",
           "TrainConfig"]

HEADS = ("image", "layer", "region")
#: How a label's plate size h and opening w are set (:func:`pix2grasp.annotator.routing.refine`).
REFINES = ("fixed", "measured", "none")
#: How the voted rectangles of an image are ordered: by a ranker fitted on the training labels, or by votes alone.
RANKS = ("learned", "votes")
#: The fields :meth:`TrainConfig.with_pairs` takes from a pairs folder and its training rectangles, not a recipe.
PAIRS_FIELDS = ("size", "crop", "crop_size", "style", "median_h", "median_w", "opening_p95", "depth_mask",
                "translate_to")
#: The recipe fields: what ``--paper`` sets and an explicit flag must not contradict.
RECIPE_FIELDS = ("head", "mask_channel", "edge_weight", "moment_weight", "best_of", "lambda_l1", "refine", "rank")
#: The paper's values of the recipe fields.
PAPER = {"head": "image", "mask_channel": False, "edge_weight": 0.0, "moment_weight": 0.0, "best_of": 0,
         "lambda_l1": 100.0, "refine": "fixed", "rank": "votes"}
#: The crops inference runs the generator on, as shares of the training crop's side (``crop_size``). Training's
#: jitter enlarges each crop by ``1 + jitter`` before cutting the network's window, so training shows objects as a
#: crop of ``crop_size / (1 + jitter)`` (0.895 of it by default) would: these two crops bracket that scale.
SCALES = (0.8, 1.0)
#: The paper's scale, statistics and augmentation, and its span limit on the whole mask: what ``--paper`` sets unless
#: a flag says otherwise.
PAPER_SCALE = {"steps": 100_000, "save_every": 1000, "ngf": 64, "ndf": 64, "batch_size": 1, "members": 1,
               "bn_batches": 0, "zoom": 0.0, "top_span": False}
#: The fields added after runs were first recorded, each at the value that trains and labels as those runs did: what
#: a record without the field reads as (:meth:`TrainConfig.from_dict`), and what a run digest leaves out
#: (``benchmarks/real_photos.py``). The zoom and the span limit on the top differ from their defaults: those became
#: defaults on 2026-12-25, after runs without them.
PREDATES = {"member_objects": 1.0, "zoom": 0.0, "opening_p95": 0.0, "bn_batches": 0, "colour": 0.0, "depth_mask": False,
            "translate_to": "top", "top_span": False, "tilt": 0.0, "mix": "", "mix_per_batch": 1}


def _opt(default, help: str, **kw):
    return field(default=default, metadata={"help": help}, **kw)


@dataclass(frozen=True)
class TrainConfig:
    """Everything a run needs and a checkpoint records.

    :data:`PAIRS_FIELDS` (the crop, size and style, the training rectangles'
    medians and widest openings) come from the pairs (:meth:`with_pairs`);
    the rest are training choices, each documented by its
    ``metadata['help']``. Frozen: derive a changed copy with
    :func:`dataclasses.replace`.

    Examples
    --------
    >>> TrainConfig().head, TrainConfig.paper().head
    ('region', 'image')
    >>> TrainConfig.paper().ngf, TrainConfig.paper(steps=10).steps
    (64, 10)
    """

    steps: int = _opt(1000, "Training steps.")
    save_every: int = _opt(250, "Validate and checkpoint every N steps.")
    patch: int = _opt(70, "PatchGAN receptive field, px: 70, 16 or 1 (pixel GAN).")
    ngf: int = _opt(16, "Generator width (filters in the first layer).")
    ndf: int = _opt(16, "Discriminator width.")
    size: int = _opt(256, "Side of A and B, px (from the pairs).")
    batch_size: int = _opt(4, "Pairs per step.")
    lr: float = _opt(2e-4, "Adam learning rate.")
    beta1: float = _opt(0.5, "Adam beta1.")
    lambda_l1: float = _opt(1000.0, "Weight of the L1 term (the paper: 100).")
    gan_mode: str = _opt("vanilla", "GAN loss: 'vanilla' (cross-entropy) or 'lsgan' (least squares).")
    decay_start: float = _opt(0.5, "Share of the steps after which the learning rate decays linearly to 0.")
    head: str = _opt("region", "'image': the paper's U-Net output; 'layer': paint only the rectangle layer over A; "
                              "'region': paint the rectangle's region and draw its outline over A.")
    mask_channel: bool = _opt(True, "Feed the object mask as a fourth input channel.")
    depth_channel: bool = _opt(False, "Feed depth as a further input channel (per crop, mean removed, +-15 cm); "
                                      "images without depth get a flat channel.")
    prior_channel: bool = _opt(False, "Feed the baseline's grasp (centroid, across the minor axis, from the object "
                                      "mask) as a further input channel, drawn as a line; the generator learns where "
                                      "to depart from it.")
    edge_weight: float = _opt(5.0, "Extra L1 weight w on the rectangle's pixels (region head: a pixel is painted "
                                   "where it lies in a rectangle with probability at least 1 / (2 + w)).")
    moment_weight: float = _opt(0.0, "Region head: weight of an L1 between the painted region's moments (centre, "
                                     "spread, orientation) and the target's, in the best-of loss. 0: off.")
    best_of: int = _opt(6, "L1 against the nearest of up to K positives of the image (0: the pair's own only).")
    label_smoothing: float = _opt(0.0, "Real label for D is 1 - this.")
    jitter: float = _opt(30 / 256, "Random shift of the crop, as a share of its side.")
    zoom: float = _opt(0.25, "Random enlargement of each training crop on top of the jitter's, up to this share "
                             "(uniform), so objects are seen at a range of sizes. 0: off.")
    colour: float = _opt(0.0, "Random colours of each training crop of this strength s: brightness, contrast and "
                              "saturation scaled by U(1 - s, 1 + s), the hue turned by up to s x 180 deg; the "
                              "mask and the rectangles stay. 0: off.")
    flip: bool = _opt(True, "Random horizontal flips.")
    rotate: bool = _opt(False, "Random quarter turns on top of the flip (all eight views of the crop in training).")
    tilt: float = _opt(0.0, "Random in-plane turn of each training crop about its centre, up to this many degrees "
                            "either way (uniform), its rectangles with it: new poses that keep the camera's up, "
                            "which quarter turns (rotate) lose. 0: off.")
    val_views: int = _opt(8, "Views of each validation crop that vote, as annotate --views (1-8).")
    refine: str = _opt("none", "How annotate sizes this model's labels unless told otherwise, and how validation "
                               "scores them: 'none' (as drawn; best on real photos), 'fixed' (the training "
                               "medians: the paper's, best on synthetic scenes) or 'measured' (opening from the "
                               "object mask).")
    rank: str = _opt("learned", "How annotate orders this model's labels unless told otherwise, and how validation "
                                "picks each image's first: 'learned' (the five best-supported rectangles by a "
                                "ranker fitted on the training pairs' labels and masks) or 'votes' (the "
                                "best-supported first: the paper's).")
    ema: float = _opt(0.0, "Decay per step of a moving average of the generator's weights (e.g. 0.998: about "
                           "the last 500 steps); validation, best.pt and annotate use the average. 0: off.")
    bn_batches: int = _opt(0, "At each save, the generator's BatchNorm statistics are recomputed as a plain mean "
                              "over this many batches of augmented training pairs (dropout on, as in training), "
                              "so that they belong to the saved weights, not to a moving average of the last "
                              "few dozen batches; the weights being trained are untouched (on real photos it "
                              "helped three voting members, not one run). 0: keep the moving average (the "
                              "paper's).")
    seed: int = _opt(0, "Seed of the weights, batches and augmentation.")
    members: int = _opt(1, "Runs trained one after another on the same pairs with seeds seed, seed + 1, ..., each "
                           "into RUN/member_K with its own best.pt; `annotate -m RUN` lets them all vote. "
                           "1: one run, into RUN itself.")
    member_splits: bool = _opt(False, "Every member after the first draws its own validation objects from the "
                                      "pairs' train and val (--val-seed: its seed), so the members learn from and "
                                      "choose best.pt on other objects (off: on real photos it scored lower).")
    member_objects: float = _opt(1.0, "Share of the training pairs' objects each run learns from, a draw of its "
                                      "own seeded by the run's seed (whole objects): the members of an ensemble "
                                      "learn from different objects and together from all (bagging by object). "
                                      "1: every object.")
    val_seed: int = _opt(-1, "Draw the pairs' validation objects anew with this seed (as many, from the same train "
                             "and val pairs; test stays apart) before training. -1: the pairs' own split.")
    init: str = _opt("", "Start from this checkpoint's weights (G, and D where it fits) with a new optimiser and "
                         "schedule: fine-tuning, e.g. on real pairs after synthetic pre-training.")
    mix: str = _opt("", "A second pairs folder (e.g. synthetic scenes of the same crop and size) whose training "
                        "pairs take --mix-per-batch places of every batch: co-training, where --init pre-trains. "
                        "'': the pairs alone.")
    mix_per_batch: int = _opt(1, "Places of each batch that --mix's pairs take (the rest are PAIRS').")
    amp: bool = _opt(False, "Mixed precision on CUDA.")
    val_images: int = _opt(64, "Validation images scored at each save.")
    crop: str = _opt("object", "Crop policy (from the pairs).")
    crop_size: int = _opt(300, "Crop window in source pixels (from the pairs).")
    style: dict = field(default_factory=lambda: RectangleStyle().to_dict(),
                        metadata={"help": "Rectangle colours and thickness (from the pairs)."})
    median_h: float = _opt(0.0, "Median plate size of the training rectangles in the crop, px.")
    median_w: float = _opt(0.0, "Median opening of the training rectangles in the crop, px.")
    opening_p95: float = _opt(0.0, "95th percentile of the training rectangles' openings in the crop, px: the widest "
                                   "the jaws are taken to open (annotate's --span-limit). 0: unknown, no limit.")
    depth_mask: bool = _opt(False, "The pairs' object masks were completed by depth (from the pairs: pairs "
                                   "--depth-mask); annotate completes its masks by depth alike where it finds it.")
    translate_to: str = _opt("top", "Where annotate moves a translated label by default (from the pairs): 'top' where "
                                    "more of the training labels stay right moved to the object's top than to its "
                                    "centroid (a camera looking down), else 'centroid' (one at 45 deg).")
    top_span: bool = _opt(True, "The default of annotate --top-span for this model: its span limit judges the "
                                "object's top where depth shows one, the whole mask where not. Off: the whole mask "
                                "always.")

    @classmethod
    def paper(cls, **kw) -> "TrainConfig":
        """The paper's recipe (:data:`PAPER`) at its scale (:data:`PAPER_SCALE`), with any other fields given."""
        return cls(**{**PAPER, **PAPER_SCALE, **kw})

    @classmethod
    def from_dict(cls, d: dict) -> "TrainConfig":
        """A config from a checkpoint's or ``config.json``'s dict; unknown keys are ignored.

        A field the dict lacks (a record made before the field existed) reads as
        :data:`PREDATES` says where it names the field, else as its default: the
        value such runs were trained and labelled with.

        Examples
        --------
        >>> old = TrainConfig.from_dict({"head": "region", "edge_weight": 10.0})
        >>> old.zoom, old.top_span, old.edge_weight, TrainConfig().zoom
        (0.0, False, 10.0, 0.25)
        """
        names = {f.name for f in fields(cls)}
        return cls(**{**PREDATES, **{k: v for k, v in d.items() if k in names}})

    @classmethod
    def help(cls, name: str) -> str:
        """The help text of a field."""
        return next(f.metadata["help"] for f in fields(cls) if f.name == name)

    @classmethod
    def default(cls, name: str):
        """The default of a field."""
        return getattr(cls(), name)

    def member_configs(self) -> list["TrainConfig"]:
        """The runs of this recipe: one per member, seeds ``seed + k``, each with ``members`` 1.

        With ``member_splits``, member k > 0 also draws its validation objects
        with ``val_seed = seed + k``; the first keeps this config's split.

        Returns
        -------
        configs : list of TrainConfig, length ``members``

        Raises
        ------
        ValueError
            ``members`` is below 1.

        Examples
        --------
        >>> [(c.seed, c.members) for c in TrainConfig(seed=5, members=3).member_configs()]
        [(5, 1), (6, 1), (7, 1)]
        >>> [c.val_seed for c in TrainConfig(members=3, member_splits=True).member_configs()]
        [-1, 1, 2]
        """
        if self.members < 1:
            raise ValueError(f"members must be at least 1, got {self.members}")
        return [replace(self, seed=self.seed + k, members=1, member_splits=False,
                        val_seed=self.seed + k if self.member_splits and k > 0 else self.val_seed)
                for k in range(self.members)]

    @property
    def median_plate_px(self) -> float:
        """The training rectangles' median plate size in source-image pixels (``median_h`` is in crop pixels)."""
        return self.median_h * self.crop_size / self.size

    def with_pairs(self, meta: dict, median_h: float, median_w: float, opening_p95: float = 0.0) -> "TrainConfig":
        """This config with the :data:`PAIRS_FIELDS` of a pairs folder and its training rectangles."""
        return replace(self, size=int(meta["size"]), crop=meta["crop"], crop_size=int(meta["crop_size"]),
                       style=meta["style"], median_h=float(median_h), median_w=float(median_w),
                       opening_p95=float(opening_p95), depth_mask=bool(meta.get("depth_mask", False)),
                       translate_to=meta.get("translate_to", "top"))
