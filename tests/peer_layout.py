"""What GG-CNN's and GR-ConvNet's dataset loaders rely on, restated as checks of a folder.

Their ``CornellDataset`` globs ``<root>/*/pcd*cpos.txt`` and takes depth and
image by swapping the ending for ``d.tiff`` and then ``r.png``; their
``JacquardDataset`` globs ``<root>/*/*_grasps.txt``, swaps ``grasps.txt`` for
``perfect_depth.tiff`` and then ``RGB.png``, and scales labels by
``output_size / 1024``. Depth is read with imageio as float metres.
"""

from pathlib import Path

import numpy as np
import tifffile
from PIL import Image


def _depth_ok(path: Path, shape) -> None:
    d = tifffile.imread(str(path))
    assert d.dtype == np.float32 and d.shape == shape, (path, d.dtype, d.shape)
    finite = d[np.isfinite(d) & (d > 0)]
    assert finite.size and 0.05 < np.median(finite) < 5.0, f"{path}: not metres (median {np.median(finite)})"


def _found(root, pattern: str, labels: str, depth: str, rgb: str):
    """(label, depth, image) paths as the peers derive them: glob, then swap the endings in turn."""
    grasp_files = sorted(Path(root).glob(pattern))
    assert grasp_files, f"{root}: no {pattern}"
    for g in grasp_files:
        d = Path(str(g).replace(labels, depth))
        r = Path(str(d).replace(depth, rgb))
        assert r.is_file() and d.is_file(), g
        yield g, d, r


def assert_cornell_tree(root) -> int:
    """Every label file the peers find has its image and depth; returns the number of images."""
    n = 0
    for g, depth, rgb in _found(root, "*/pcd*cpos.txt", "cpos.txt", "d.tiff", "r.png"):
        assert Path(str(g).replace("cpos.txt", "cneg.txt")).is_file(), g
        with Image.open(rgb) as im:
            assert im.format == "PNG" and im.mode == "RGB"
            shape = im.size[::-1]
        _depth_ok(depth, shape)
        lines = [ln.split() for ln in g.read_text().splitlines() if ln.strip()]
        assert lines and len(lines) % 4 == 0 and all(len(ln) == 2 for ln in lines)
        n += 1
    return n


def assert_jacquard_tree(root) -> int:
    """Every grasp file the peers find has a 1024 x 1024 image and depth; returns the number of images."""
    n = 0
    for g, depth, rgb in _found(root, "*/*_grasps.txt", "grasps.txt", "perfect_depth.tiff", "RGB.png"):
        with Image.open(rgb) as im:
            assert im.size == (1024, 1024) and im.mode == "RGB", (rgb, im.size)
        _depth_ok(depth, (1024, 1024))
        for line in g.read_text().splitlines():
            assert len([float(v) for v in line.split(";")]) == 5
        n += 1
    return n
