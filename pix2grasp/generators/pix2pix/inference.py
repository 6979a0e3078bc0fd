"""Batched Pix2Pix inference over images of any size, with the checkpoint's crop policy.

Eval mode by default; ``stochastic`` keeps dropout on (the paper's noise)
and draws several samples per image, each from its own seed; ``views`` runs
the generator on up to eight symmetries of each crop (:mod:`.views`).
:func:`load_models` loads several models that see the same crops, so that
their outputs vote together (an ensemble, e.g. of runs with other seeds).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import torch

from ...datasets.crop import SquareCrop
from ...datasets.depth import depth_channel, find_depth
from ...datasets.images import list_images, read_depth, read_rgb, write_rgb
from ...datasets.objects import grasp_prior, object_mask
from ...datasets.problems import InputError, Problems
from ...datasets.ranking import GraspRanker
from ...datasets.tables import write_table
from ...datasets.drawing import RectangleStyle
from .pairs import crop_for, stack_inputs
from .bundle import bundled_model
from .config import TrainConfig
from .tensors import to_tensor
from .training import build_models, generate_view, load_checkpoint, resolve_device, run_checkpoints
from .views import first_views

__all__ = ["Pix2PixModel", "generate_folder", "load_models", "SHARED_INPUT"]

#: What the models of an ensemble must agree on: the crop they are fed, its channels and the colours they draw.
SHARED_INPUT = ("crop", "crop_size", "size", "mask_channel", "depth_channel", "prior_channel", "style")


class Pix2PixModel:
    """A trained generator ready for inference.

    Parameters
    ----------
    checkpoint : str, Path or None
        A training checkpoint, an exported generator or a run folder (its
        ``best.pt``); None: the bundled model (:data:`~.bundle.BUNDLED_MODEL`).
        The folder of an ensemble is several models: :func:`load_models`.
    device : str
        ``auto`` uses CUDA when present.

    Attributes
    ----------
    config : TrainConfig
    style : RectangleStyle
        Colours and thickness the model draws with.
    ranker : GraspRanker or None
        The ranker fitted with the model (``TrainConfig.rank='learned'``); None if it has none.
    """

    def __init__(self, checkpoint=None, device: str = "auto"):
        self.device = resolve_device(device)
        if checkpoint is not None:
            found = run_checkpoints(checkpoint)
            if len(found) > 1:
                raise InputError(checkpoint, f"an ensemble of {len(found)} members: load it with load_models "
                                             f"(annotate -m {checkpoint}), or name one, e.g. {found[0]}")
            checkpoint = found[0]
        state = load_checkpoint(bundled_model() if checkpoint is None else checkpoint, map_location=self.device)
        self.config = TrainConfig.from_dict(state["config"])
        self.style = RectangleStyle.from_dict(self.config.style)
        self.G, _ = build_models(self.config, self.device)
        self.G.load_state_dict(state["generator"])
        self.G.eval()
        self.step = int(state["step"])
        self.ranker = GraspRanker.from_dict(state.get("ranker"))

    def crop(self, image: np.ndarray, scale: float = 1.0, mask: np.ndarray | None = None) -> SquareCrop:
        """The crop the model was trained with (``labels`` crops fall back to ``object``: no labels here).

        ``scale`` sets the window's side as a share of the training crop's
        (``crop_size``): below 1 the object fills more of the network's input.
        ``mask``: ``object_mask(image)`` when the caller has it already.
        """
        policy = "object" if self.config.crop == "labels" else self.config.crop
        return crop_for(image, policy, max(1, int(round(self.config.crop_size * scale))), self.config.size,
                        mask=mask)

    def prepare(self, image: np.ndarray, depth: np.ndarray | None = None, scale: float = 1.0,
                mask: np.ndarray | None = None):
        """Crop an image as in training: the crop, its RGB pixels, and the network input.

        The object-mask channel is computed on the whole image and then cropped, exactly as
        :func:`~.pairs.make_pairs` made it (a mask of the crop alone would take the object,
        which fills the middle of the crop, for the table). ``depth`` (H, W), metres, feeds
        the depth channel of a model trained with one (None: a flat channel). ``scale``
        and ``mask``: see :meth:`crop`.
        """
        c = self.config
        crop = self.crop(image, scale, mask)
        a = crop.apply(image)
        cropped = None
        if c.mask_channel or c.prior_channel:
            cropped = crop.apply((object_mask(image) if mask is None else mask).astype(np.uint8) * 255)
        net = stack_inputs(a, cropped if c.mask_channel else None,
                           depth_channel(depth, crop) if c.depth_channel else None,
                           grasp_prior(cropped) if c.prior_channel else None)
        return crop, a, net

    def read_batch(self, files, problems: Problems, depth_dir=None, scales=(1.0,), with_depth: bool = False):
        """Read and prepare images; unreadable files are reported and left out.

        A model with a depth channel, or trained on masks completed by depth
        (``depth_mask``), reads each image's depth where
        :func:`~pix2grasp.datasets.depth.find_depth` finds it (in ``depth_dir`` first);
        so does any model with ``with_depth`` (for the annotator's use).
        Each image is cropped once per scale (see :meth:`crop`); its object mask is found once.

        Returns
        -------
        files, images, depths : lists of equal length
            The readable files, their images and their depths (metres; None
            where neither the model nor ``with_depth`` asks for it, or the image has none).
        crops, inputs, net_inputs : lists, one per scale, each of one item per readable file
            The crops, the cropped RGB inputs and the network inputs.
        """
        kept, images, depths = [], [], []
        crops, inputs, nets = ([[] for _ in scales] for _ in range(3))
        cfg = self.config
        for f in files:
            try:
                img = read_rgb(f)
            except InputError as err:
                problems.add_error(err, kind="unreadable images")
                continue
            depth = None
            if with_depth or cfg.depth_channel or cfg.depth_mask:
                found = find_depth(f, depth_dir)
                depth = read_depth(found) if found else None
            kept.append(f)
            images.append(img)
            depths.append(depth)
            whole = (object_mask(img, depth=depth if cfg.depth_mask else None)
                     if cfg.crop != "center" or cfg.mask_channel or cfg.prior_channel else None)
            for k, scale in enumerate(scales):
                c, a, net = self.prepare(img, depth, scale, whole)
                crops[k].append(c)
                inputs[k].append(a)
                nets[k].append(net)
        return kept, images, depths, crops, inputs, nets

    @torch.no_grad()
    def generate(self, net_inputs: list[np.ndarray], stochastic: bool = False, seed: int = 0,
                 view: int = 0) -> np.ndarray:
        """Generated crops for network inputs from :meth:`prepare`.

        Parameters
        ----------
        net_inputs : list of ndarray, shape (S, S, C), uint8
        stochastic : bool
            Dropout on, seeded by ``seed``.
        view : int
            0-7: run the generator on that symmetry of the inputs (:mod:`.views`)
            and map its output back, so every view's rectangle is in the crop's frame.

        Returns
        -------
        ndarray, shape (N, S, S, 3), uint8
        """
        x = to_tensor(np.stack(net_inputs), self.device)
        if stochastic:
            torch.manual_seed(seed)
            for m in self.G.modules():  # dropout on, BatchNorm statistics frozen
                if isinstance(m, torch.nn.Dropout):
                    m.train()
        try:
            return generate_view(self.G, x, view)
        finally:
            self.G.eval()


def load_models(checkpoints=None, device: str = "auto") -> list[Pix2PixModel]:
    """One model, or several whose outputs vote together on the same crops (an ensemble).

    Parameters
    ----------
    checkpoints : str, Path, sequence of them, or None
        A model, or several (e.g. the ``best.pt`` of runs trained with other
        seeds); the folder of a run trained with ``members`` > 1 is all its
        members (:func:`~.training.run_checkpoints`); None (also as an item) or
        an empty sequence: the bundled model.
    device : str

    Returns
    -------
    models : list of Pix2PixModel
        In the order given; the first one's ranker, sizes and options are the ensemble's.

    Raises
    ------
    ValueError
        When the models differ in a field of :data:`SHARED_INPUT`: their
        rectangles would not be in one crop's frame, or not in one style.

    Examples
    --------
    >>> models = load_models([None, None], "cpu")  # the bundled model twice: every output counted twice
    >>> len(models), models[0].config.head
    (2, 'region')
    """
    if checkpoints is None or isinstance(checkpoints, (str, Path)):
        checkpoints = [checkpoints]
    checkpoints = [c for given in checkpoints for c in ([None] if given is None else run_checkpoints(given))]
    models = [Pix2PixModel(c, device) for c in checkpoints] or [Pix2PixModel(None, device)]
    first = models[0].config
    for c, m in zip(checkpoints[1:], models[1:]):
        differ = [f"{f} {getattr(m.config, f)!r} (first model: {getattr(first, f)!r})" for f in SHARED_INPUT
                  if getattr(m.config, f) != getattr(first, f)]
        if differ:
            raise ValueError(f"{c} cannot vote with the first model: it differs in {'; '.join(differ)}")
    return models


def generate_folder(checkpoint, images, out, *, batch_size: int = 8, device: str = "auto", stochastic: bool = False,
                    samples: int = 1, seed: int = 0, views: int = 1, problems: Problems | None = None,
                    progress: bool = True) -> dict:
    """Generate rectangles for every image of a folder.

    Writes ``OUT/fake/<stem>.png`` (``<stem>_<k>.png`` per output when
    stochastic or with ``views`` > 1; every view mapped back to the crop's
    frame), ``OUT/input/<stem>.png`` (the crop fed in) and
    ``OUT/generated.parquet`` (image, crop box, sample, view, output file), so
    that ``extract OUT/fake ... --inputs OUT/input`` reads the rectangles back
    (in crop pixels; the crop boxes map them to the images).

    Returns
    -------
    summary : dict
        ``images``, ``outputs``, ``skipped``, ``manifest``.
    """
    from ...datasets.progress import progress as progress_bar

    problems = problems if problems is not None else Problems()
    if samples < 1:
        raise ValueError("samples must be at least 1")
    view_list = first_views(views)
    model = Pix2PixModel(checkpoint, device)
    files = list_images(images)
    out = Path(out)
    rows = []
    n_samples = samples if stochastic else 1
    bar = progress_bar(len(files), "generate", "img", enabled=progress)
    for start in range(0, len(files), batch_size):
        batch, _, _, (crops,), (inputs,), (nets,) = model.read_batch(files[start : start + batch_size], problems)
        outputs = [(k, v) for k in range(n_samples) for v in view_list]
        for n, (k, v) in enumerate(outputs):
            fakes = model.generate(nets, stochastic, seed + k, view=v) if nets else []
            for f, c, a, fake in zip(batch, crops, inputs, fakes):
                name = f"fake/{f.stem}_{n}.png" if len(outputs) > 1 or stochastic else f"fake/{f.stem}.png"
                write_rgb(out / name, fake)
                if n == 0:
                    write_rgb(out / "input" / f"{f.stem}.png", a)
                rows.append({"image": str(f), "output": name, "sample": k, "view": v, "crop_x0": c.x0,
                             "crop_y0": c.y0, "crop_size": c.size, "size": c.out})
        bar.update(len(files[start : start + batch_size]))
    bar.close()
    write_table(out / "generated.parquet", pa.Table.from_pylist(rows) if rows else pa.table({"image": []}),
                kind="generated")
    return {"images": len({r["image"] for r in rows}), "outputs": len(rows), "skipped": problems.summary(),
            "manifest": str(out / "generated.parquet")}
