"""Shared fixtures: where the real sample data is, when it is there."""

import os
from pathlib import Path

import pytest

_HERE = Path(__file__).resolve().parent


def shared_data(name: str) -> Path:
    """Path of a real data sample, from $PIX2GRASP_DATA or ../shared/data beside the checkout; skip if absent."""
    candidates = []
    if os.environ.get("PIX2GRASP_DATA"):
        candidates.append(Path(os.environ["PIX2GRASP_DATA"]) / name)
    candidates.append(_HERE.parent.parent / "shared" / "data" / name)
    for c in candidates:
        if c.is_dir():
            return c
    pytest.skip(f"real data sample {name!r} not found (set PIX2GRASP_DATA or put it in ../shared/data)")


@pytest.fixture
def cornell_sample() -> Path:
    return shared_data("cornell-sample")


@pytest.fixture
def jacquard_sample() -> Path:
    return shared_data("jacquard-sample")


@pytest.fixture(scope="session")
def tiny_scenes(tmp_path_factory):
    """Eight synthetic scenes (cornell camera), rendered once per test session."""
    from pix2grasp.generators.scenes.render import generate_scenes

    out = tmp_path_factory.mktemp("scenes")
    generate_scenes(out, 8, seed=11, progress=False)
    return out


@pytest.fixture(scope="session")
def tiny_pairs(tiny_scenes, tmp_path_factory):
    """64 px pairs of the tiny scenes, split by object."""
    from pix2grasp.generators.pix2pix.pairs import make_pairs

    out = tmp_path_factory.mktemp("pairs")
    make_pairs(tiny_scenes, out, size=64, crop_size=300, split="object", val_fraction=0.25, progress=False)
    return out
