"""Cornell-style point clouds (ASCII PCD, mm, a pixel index a point) written from a depth image, for tests."""

from pathlib import Path

import numpy as np

HEADER = ("# .PCD v.7 - Point Cloud Data file format\nFIELDS x y z rgb index\nSIZE 4 4 4 4 4\nTYPE F F F F U\n"
          "COUNT 1 1 1 1 1\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA ascii\n")


def write_cloud(path: Path, depth: np.ndarray, seen: np.ndarray, seed: int = 0) -> None:
    """A Cornell-style cloud of ``depth`` (metres) at the ``seen`` pixels: points in mm along random rays."""
    index = np.flatnonzero(seen)
    rays = np.random.default_rng(seed).normal(size=(len(index), 3))
    rays[:, 0] = np.abs(rays[:, 0]) + 2.0  # mostly along the optical axis, as Cornell's x is
    xyz = rays / np.linalg.norm(rays, axis=1, keepdims=True) * depth.ravel()[index, None] * 1000.0
    rows = np.column_stack([xyz, np.zeros(len(index)), index])
    with open(path, "w") as f:
        f.write(HEADER.format(n=len(index)))
        np.savetxt(f, rows, fmt=["%.4f", "%.4f", "%.4f", "%d", "%d"])
