"""The generator that ships inside the package: weights only, in fp16, with where they came from.

``export_generator`` slims a training checkpoint to what inference needs (the
generator's weights in half precision, the config with its crop, style and
medians, the step and its validation, the ranker) and stores a ``provenance`` dict in the
same file: the data it was trained on, the steps and recipe, the package
version, and ``weights_sha256``, a digest of the weights themselves that
:func:`weights_digest` recomputes from a loaded file. It may also carry
``annotate`` defaults, the options the model is best used with. ``BUNDLED_MODEL`` is
the file ``make model`` writes into the package; ``annotate`` uses it when no
checkpoint is given. A slim file is an ordinary checkpoint to every reader
(``Pix2PixModel``, ``pix2grasp info``, ``train --init``, which then starts
the discriminator new).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import torch

from ...datasets.problems import InputError
from .training import CHECKPOINT_FORMAT, CHECKPOINT_VERSION, load_checkpoint, save_checkpoint

__all__ = ["BUNDLED_MODEL", "bundled_model", "export_generator", "weights_digest"]

BUNDLED_MODEL = Path(__file__).with_name("bundled") / "cornell-region.pt"


def weights_digest(generator: dict) -> str:
    """sha256 over a state dict's names, dtypes, shapes and bytes, in name order.

    Parameters
    ----------
    generator : dict of str to torch.Tensor

    Returns
    -------
    digest : str
        64 hex digits; the same for the same weights however the file was written.

    Examples
    --------
    >>> weights_digest({"w": torch.zeros(2, dtype=torch.float16)})[:12]
    'fe801b14c3c7'
    """
    h = hashlib.sha256()
    for name in sorted(generator):
        t = generator[name].detach().cpu().contiguous()
        h.update(f"{name}:{t.dtype}:{tuple(t.shape)};".encode())
        h.update(t.reshape(-1).view(torch.uint8).numpy().tobytes() if t.numel() else b"")
    return h.hexdigest()


def export_generator(checkpoint, out, *, provenance: dict) -> Path:
    """Write a checkpoint's generator alone, in fp16, with its provenance.

    Parameters
    ----------
    checkpoint : str or Path
        A training checkpoint (``best.pt``, ``latest.pt``).
    out : str or Path
        The slim file to write.
    provenance : dict
        JSON-able facts about the model: data, steps, recipe, command. The
        package version, the source checkpoint's step, the platform it was
        trained on (``trained_on``, where the checkpoint records it) and
        ``weights_sha256`` are added.

    Returns
    -------
    out : Path
    """
    from ... import __version__

    state = load_checkpoint(checkpoint)
    generator = {k: v.half() if v.is_floating_point() else v for k, v in state["generator"].items()}
    # ``init`` is a path on the training machine; the provenance says what the run started from.
    slim = {"format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION, "step": int(state["step"]),
            "config": {**state["config"], "init": ""}, "generator": generator,
            "metrics": state.get("metrics", {}), "ranker": state.get("ranker"),
            "provenance": {**provenance, "package_version": __version__, "step": int(state["step"]),
                           **({"trained_on": state["platform"]} if "platform" in state else {}),
                           "weights_sha256": weights_digest(generator)}}
    return save_checkpoint(out, slim)


def bundled_model() -> Path:
    """The packaged generator's path.

    Raises
    ------
    InputError
        This installation has none (``make model`` makes it).
    """
    if not BUNDLED_MODEL.is_file():
        raise InputError(BUNDLED_MODEL, "no bundled model in this installation: pass a checkpoint, or run `make model`")
    return BUNDLED_MODEL
