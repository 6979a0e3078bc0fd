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
