"""Jacquard dataset files and their conversion to Cornell rectangles.

A Jacquard object folder ``<object-id>/`` holds ``<view>_<id>_RGB.png`` and
``<view>_<id>_grasps.txt`` with one grasp a line, ``x;y;theta_deg;opening;jaw``
in pixels with y down and CRLF endings. The angle is in the same y-down
frame as pix2grasp's: ``theta = +radians(theta_deg)`` (GG-CNN and
GR-ConvNet read it as ``-theta_deg``, because their angles are y-up). The
images decide this, not a convention: on the Jacquard samples the object's
chord along the opening fits inside the opening for about 90 % of the
grasps read with ``+`` and for under half read with ``-``. Consecutive
rows with the same ``x;y;theta`` are one grasp at several jaw sizes; each
row stays one rectangle, so files round-trip row for row.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .cornell import GraspSample
from .files import write_text_atomic
from .geometry import corners_to_params, params_to_corners, wrap_angle
from .problems import InputError, Problems

__all__ = [
    "JacquardDataset",
    "read_jacquard_grasps",
    "jacquard_to_params",
    "params_to_jacquard",
    "write_jacquard_grasps",
    "jacquard_names",
    "corners_to_jacquard",
]


def jacquard_to_params(rows) -> np.ndarray:
    """Jacquard rows (N, 5) ``x, y, theta_deg, opening, jaw`` to ``x, y, theta, h, w``.

    Examples
    --------
    >>> jacquard_to_params([[10, 20, 30, 30, 8]]).round(4).tolist()
    [[10.0, 20.0, 0.5236, 8.0, 30.0]]
    """
    r = np.asarray(rows, dtype=np.float64).reshape(-1, 5)
    return np.column_stack([r[:, 0], r[:, 1], wrap_angle(np.radians(r[:, 2])), r[:, 4], r[:, 3]])


def params_to_jacquard(params) -> np.ndarray:
    """``x, y, theta, h, w`` (N, 5) to Jacquard rows ``x, y, theta_deg, opening, jaw``.

    Angles come back in [-90, 90) degrees, Jacquard's range.
    """
    p = np.asarray(params, dtype=np.float64).reshape(-1, 5)
    deg = np.degrees(p[:, 2])
    return np.column_stack([p[:, 0], p[:, 1], deg, p[:, 4], p[:, 3]])


def read_jacquard_grasps(path) -> np.ndarray:
    """Read a ``_grasps.txt`` file to rows (N, 5) ``x, y, theta_deg, opening, jaw``.

    Raises
    ------
    InputError
        Unreadable file, or a line that is not five ``;``-separated numbers.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(path, f"cannot read grasp file ({err.__class__.__name__})") from None
    rows = []
    for k, line in enumerate(text.splitlines()):
        if not line.strip():
            continue
        parts = line.strip().split(";")
        try:
            values = [float(v) for v in parts]
        except ValueError:
            raise InputError(path, f"line {k + 1} is not numeric: {line.strip()!r}") from None
        if len(values) != 5:
            raise InputError(path, f"line {k + 1} has {len(values)} fields, expected x;y;theta;opening;jaw")
        rows.append(values)
    return np.array(rows, dtype=np.float64).reshape(-1, 5)


def _fmt(v: float) -> str:
    return np.format_float_positional(float(v), trim="-")


def write_jacquard_grasps(path, rows) -> None:
    """Write Jacquard rows (N, 5) with ``;`` separators and CRLF endings, atomically."""
    r = np.asarray(rows, dtype=np.float64).reshape(-1, 5)
    write_text_atomic(path, "".join(";".join(_fmt(v) for v in row) + "\r\n" for row in r))


def jacquard_names(image_id: str) -> tuple[str, str]:
    """File names ``(<id>_RGB.png, <id>_grasps.txt)`` of one Jacquard view."""
    return f"{image_id}_RGB.png", f"{image_id}_grasps.txt"


class JacquardDataset:
    """A lazy reader of a Jacquard tree (``<object-id>/<view>_<id>_grasps.txt``).

    Samples carry positives only (Jacquard has no negatives); the object id
    is the folder name, for object-wise splits.

    Examples
    --------
    >>> ds = JacquardDataset("../shared/data/jacquard-sample")  # doctest: +SKIP
    >>> ds[0].object_id  # doctest: +SKIP
    '1a9fa4c269cfcc1b738e43095496b061'
    """

    def __init__(self, root, problems: Problems | None = None):
        self.root = Path(root)
        self.problems = problems if problems is not None else Problems()
        if not self.root.is_dir():
            raise InputError(self.root, "no such folder")
        self.files = sorted(self.root.rglob("*_grasps.txt"))
        if not self.files:
            raise InputError(self.root, "no Jacquard grasp files (*_grasps.txt) in this folder")

    def __len__(self) -> int:
        return len(self.files)

    def __iter__(self):
        for f in self.files:
            sample = self._load(f)
            if sample is not None:
                yield sample

    def _load(self, f: Path) -> GraspSample | None:
        image_id = f.name[: -len("_grasps.txt")]
        image = f.with_name(jacquard_names(image_id)[0])
        if not image.is_file():
            self.problems.add(f, "no _RGB.png image beside this grasp file", kind="labels without image")
            return None
        try:
            rows = read_jacquard_grasps(f)
        except InputError as err:
            self.problems.add_error(err, kind="bad grasp files")
            return None
        mask = f.with_name(f"{image_id}_mask.png")
        depth = f.with_name(f"{image_id}_perfect_depth.tiff")
        return GraspSample(
            image_id=image_id,
            image=image.relative_to(self.root).as_posix(),
            root=self.root,
            positives=params_to_corners(jacquard_to_params(rows)),
            depth=depth.relative_to(self.root).as_posix() if depth.is_file() else None,
            object_id=f.parent.name if f.parent != self.root else image_id.split("_", 1)[-1],
            extra={"mask": mask.relative_to(self.root).as_posix()} if mask.is_file() else {},
        )


def corners_to_jacquard(corners) -> np.ndarray:
    """Corners (N, 4, 2) to Jacquard rows; the inverse of reading a Jacquard file."""
    return params_to_jacquard(corners_to_params(corners))
