"""Depth images from Cornell's point clouds (``pcdXXXX.txt``).

The Cornell Grasping Dataset as published ships no depth image: beside each
``pcdXXXXr.png`` lies ``pcdXXXX.txt``, an ASCII point cloud in the PCD v0.7
format, one line ``x y z rgb index`` per point the Kinect saw, in millimetres,
``index`` the point's pixel (``row * 640 + col``). GG-CNN and GR-ConvNet
convert each cloud once into ``pcdXXXXd.tiff``: the distance of every point
from the camera (``sqrt(x^2 + y^2 + z^2)``), in metres, at its pixel, and the
pixels no point reached filled by Navier-Stokes inpainting (OpenCV's
``INPAINT_NS``, radius 1, on the image padded by a reflected 1-pixel border
and scaled into [-1, 1]). :func:`point_cloud_depth` makes the same image, so
a folder of the dataset as published gives pix2grasp the depth its ``d.tiff``
would (:func:`pix2grasp.datasets.images.read_depth` reads ``.txt`` through it,
and :func:`pix2grasp.datasets.depth.find_depth` finds ``pcdXXXX.txt`` beside
its image after ``pcdXXXXd.tiff``); ``pix2grasp convert`` writes it as
``d.tiff`` once, for the peers' loaders and for speed (about 0.4 s a cloud).

A cloud without an ``index`` field is taken as organised (``HEIGHT`` rows of
``WIDTH`` points, the image's own shape), its points in pixel order.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .problems import InputError

__all__ = ["CORNELL_SHAPE", "read_point_cloud", "point_cloud_depth", "fill_missing_depth"]

#: The Cornell images' shape (rows, columns): the frame a cloud's ``index`` counts pixels in.
CORNELL_SHAPE = (480, 640)


def _header(path: Path) -> tuple[dict, int]:
    """The PCD header's fields (upper-case keys, their words) and the number of lines before the data."""
    head = {}
    with open(path, encoding="ascii", errors="replace") as f:
        for n, line in enumerate(f, 1):
            words = line.split()
            if not words or words[0].startswith("#"):
                continue
            head[words[0].upper()] = words[1:]
            if words[0].upper() == "DATA":
                return head, n
    raise InputError(path, "not a PCD point cloud: no DATA line")


def read_point_cloud(path) -> tuple[np.ndarray, np.ndarray | None, tuple[int, int] | None]:
    """Read an ASCII PCD point cloud's points and pixel indices.

    Parameters
    ----------
    path : str or Path
        A PCD v0.7 file with ``DATA ascii`` and fields ``x y z`` (Cornell's ``pcdXXXX.txt``).

    Returns
    -------
    xyz : ndarray, shape (N, 3), float64
        The points, in the file's unit (Cornell: millimetres).
    index : ndarray, shape (N,), int64, or None
        Each point's pixel, ``row * width + col``, where the file has an ``index`` field.
    organised : (rows, cols) or None
        ``(HEIGHT, WIDTH)`` for a cloud with more than one row (its points in pixel order).

    Raises
    ------
    InputError
        The file is missing, not a PCD cloud, binary, or lacks ``x y z``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "pcd0100.txt"
    >>> _ = f.write_text("FIELDS x y z rgb index\\nWIDTH 2\\nHEIGHT 1\\nPOINTS 2\\nDATA ascii\\n"
    ...                  "1000 0 0 0 5\\n0 600 800 0 6\\n")
    >>> xyz, index, organised = read_point_cloud(f)
    >>> xyz.shape, index.tolist(), organised
    ((2, 3), [5, 6], None)
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "no such point cloud")
    head, skip = _header(path)
    if [w.lower() for w in head["DATA"]] != ["ascii"]:
        raise InputError(path, f"PCD data {' '.join(head['DATA'])!r}: only ascii clouds are read "
                               "(save it with pcl_convert_pcd_ascii_binary ... 0, or as a depth image)")
    fields = [w.lower() for w in head.get("FIELDS", [])]
    if any(c != "1" for c in head.get("COUNT", [])):
        raise InputError(path, "PCD fields with COUNT other than 1 are not read")
    if not {"x", "y", "z"} <= set(fields):
        raise InputError(path, f"PCD fields {' '.join(fields) or 'missing'}: x, y and z are needed")
    try:
        data = np.loadtxt(path, skiprows=skip, ndmin=2)
    except ValueError as err:
        raise InputError(path, f"unreadable PCD points ({err})") from None
    if data.shape[1] != len(fields):
        raise InputError(path, f"{data.shape[1]} numbers a point for {len(fields)} fields")
    xyz = data[:, [fields.index(c) for c in "xyz"]]
    index = data[:, fields.index("index")].astype(np.int64) if "index" in fields else None
    rows, cols = (int(head.get(k, ["1"])[0]) for k in ("HEIGHT", "WIDTH"))
    return xyz, index, ((rows, cols) if rows > 1 else None)


def fill_missing_depth(depth: np.ndarray) -> np.ndarray:
    """Fill the pixels of a depth image that no point reached, as the field's Cornell conversion does.

    Parameters
    ----------
    depth : ndarray, shape (H, W), float
        Depth, metres; 0 or NaN where nothing was seen.

    Returns
    -------
    filled : ndarray, shape (H, W), float32
        The seen pixels unchanged; the others by Navier-Stokes inpainting (radius 1), on the
        image padded by a reflected 1-pixel border and scaled into [-1, 1], as OpenCV needs.

    Raises
    ------
    ValueError
        No pixel was seen.

    Examples
    --------
    >>> d = np.full((8, 8), 1.2, np.float32); d[3, 4] = 0
    >>> round(float(fill_missing_depth(d)[3, 4]), 3)
    1.2
    """
    import cv2

    d = np.nan_to_num(np.asarray(depth, np.float32), nan=0.0)
    if not d.any():
        raise ValueError("no pixel has depth: nothing to fill from")
    if d.all():
        return d
    # OpenCV's inpainting mishandles the image edge; a reflected border gives it neighbours there.
    padded = cv2.copyMakeBorder(d, 1, 1, 1, 1, cv2.BORDER_REFLECT_101)
    scale = float(np.abs(padded).max())
    filled = cv2.inpaint(padded / scale, (padded == 0).astype(np.uint8), 1, cv2.INPAINT_NS)[1:-1, 1:-1] * scale
    return np.where(d != 0, d, filled).astype(np.float32)


def point_cloud_depth(path, shape: tuple[int, int] = CORNELL_SHAPE, fill: bool = True) -> np.ndarray:
    """A depth image from a Cornell point cloud: each point's distance from the camera at its pixel.

    Parameters
    ----------
    path : str or Path
        An ASCII PCD cloud (:func:`read_point_cloud`), in millimetres.
    shape : (rows, cols)
        The image the ``index`` field counts pixels in (Cornell's 480 x 640); an organised
        cloud gives its own.
    fill : bool
        Fill the pixels no point reached (:func:`fill_missing_depth`), as ``d.tiff`` is;
        False leaves them 0.

    Returns
    -------
    depth : ndarray, shape (rows, cols), float32
        Metres.

    Raises
    ------
    InputError
        An unreadable cloud, an index outside ``shape``, or a cloud without a seen point.

    References
    ----------
    The Cornell-to-``d.tiff`` conversion of GG-CNN (Morrison et al., 2018), which
    GR-ConvNet reads too.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "pcd0100.txt"
    >>> _ = f.write_text("FIELDS x y z rgb index\\nDATA ascii\\n1000 0 0 0 5\\n0 600 800 0 6\\n")
    >>> d = point_cloud_depth(f, shape=(2, 4), fill=False)
    >>> d.tolist()
    [[0.0, 0.0, 0.0, 0.0], [0.0, 1.0, 1.0, 0.0]]
    """
    xyz, index, organised = read_point_cloud(path)
    if index is None:
        if organised is None or organised[0] * organised[1] != len(xyz):
            raise InputError(path, "a PCD cloud without an index field must be organised (HEIGHT x WIDTH points)")
        shape, index = organised, np.arange(len(xyz))
    rows, cols = shape
    if len(index) and (index.min() < 0 or index.max() >= rows * cols):
        raise InputError(path, f"point indices up to {index.max()} do not fit a {rows} x {cols} image")
    distance = np.linalg.norm(xyz, axis=1) / 1000.0  # mm -> m
    seen = np.isfinite(distance)
    depth = np.zeros(rows * cols, np.float32)
    depth[index[seen]] = distance[seen]
    depth = depth.reshape(rows, cols)
    if not fill:
        return depth
    try:
        return fill_missing_depth(depth)
    except ValueError:
        raise InputError(path, "the cloud has no finite point") from None
