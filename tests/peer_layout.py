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


def assert_cornell_tree(root) -> int:
    """Every label file the peers find has its image and depth; returns the number of images."""
    grasp_files = sorted(Path(root).glob("*/pcd*cpos.txt"))
    assert grasp_files, f"{root}: no */pcd*cpos.txt"
    for g in grasp_files:
        depth = Path(str(g).replace("cpos.txt", "d.tiff"))
        rgb = Path(str(depth).replace("d.tiff", "r.png"))
        assert rgb.is_file() and depth.is_file(), g
        assert Path(str(g).replace("cpos.txt", "cneg.txt")).is_file(), g
        with Image.open(rgb) as im:
            assert im.format == "PNG" and im.mode == "RGB"
            shape = im.size[::-1]
        _depth_ok(depth, shape)
        lines = [ln.split() for ln in g.read_text().splitlines() if ln.strip()]
        assert lines and len(lines) % 4 == 0 and all(len(ln) == 2 for ln in lines)
    return len(grasp_files)


def assert_jacquard_tree(root) -> int:
    """Every grasp file the peers find has a 1024 x 1024 image and depth; returns the number of images."""
    grasp_files = sorted(Path(root).glob("*/*_grasps.txt"))
    assert grasp_files, f"{root}: no */*_grasps.txt"
    for g in grasp_files:
        depth = Path(str(g).replace("grasps.txt", "perfect_depth.tiff"))
        rgb = Path(str(depth).replace("perfect_depth.tiff", "RGB.png"))
        assert rgb.is_file() and depth.is_file(), g
        with Image.open(rgb) as im:
            assert im.size == (1024, 1024) and im.mode == "RGB", (rgb, im.size)
        _depth_ok(depth, (1024, 1024))
        for line in g.read_text().splitlines():
            assert len([float(v) for v in line.split(";")]) == 5
    return len(grasp_files)
