"""Reading any supported grasp dataset, and converting between them.

Cornell folder, Jacquard folder and Parquet table are recognised by what
the path is: a ``.parquet`` file, a folder holding ``*_grasps.txt``
(Jacquard), or a folder holding ``*cpos.txt`` (Cornell).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa

from .cornell import CornellDataset, GraspSample, write_cornell_sample, write_object_ids
from .jacquard import JacquardDataset, corners_to_jacquard, jacquard_names, write_jacquard_grasps
from .metric import Evaluation, evaluate_rectangles
from .problems import InputError, Problems
from .tables import read_table, samples_to_table, table_corners, table_to_samples, write_table

__all__ = ["detect_format", "read_samples", "read_rectangle_table", "convert", "evaluate", "FORMATS"]

FORMATS = ("cornell", "jacquard", "parquet")


def detect_format(path) -> str:
    """'parquet', 'jacquard' or 'cornell' for an existing path.

    Raises
    ------
    InputError
        Missing path, or a folder with no Cornell or Jacquard label files.
    """
    path = Path(path)
    if path.is_file():
        if path.suffix.lower() == ".parquet":
            return "parquet"
        raise InputError(path, "not a Parquet file (expected a .parquet file or a dataset folder)")
    if not path.is_dir():
        raise InputError(path, "no such file or folder")
    if next(path.rglob("*_grasps.txt"), None) is not None:
        return "jacquard"
    if next(path.rglob("*cpos.txt"), None) is not None:
        return "cornell"
    raise InputError(path, "folder holds no Cornell (*cpos.txt) or Jacquard (*_grasps.txt) labels")


def read_samples(path, problems: Problems | None = None, require_images: bool = True) -> tuple[list[GraspSample], str]:
    """All samples of a dataset in any supported format, and that format's name."""
    problems = problems if problems is not None else Problems()
    fmt = detect_format(path)
    if fmt == "parquet":
        return table_to_samples(read_table(path)), fmt
    if fmt == "jacquard":
        return list(JacquardDataset(path, problems)), fmt
    return list(CornellDataset(path, problems, require_images=require_images)), fmt


def read_rectangle_table(path, problems: Problems | None = None, require_images: bool = True) -> pa.Table:
    """A rectangle table (see :mod:`pix2grasp.datasets.tables`) from any supported dataset."""
    if detect_format(path) == "parquet":
        return read_table(path)
    samples, fmt = read_samples(path, problems, require_images)
    return samples_to_table(samples, source=fmt)


def _copy(src: Path, dst: Path) -> None:
    if src.is_file() and not dst.exists():
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, dst)


def convert(src, dst, to: str | None = None, copy_images: bool = True, problems: Problems | None = None) -> dict:
    """Convert a grasp dataset between Cornell, Jacquard and Parquet.

    Parameters
    ----------
    src : str or Path
        Cornell folder, Jacquard folder, or Parquet file.
    dst : str or Path
        Output folder, or ``.parquet`` file.
    to : {'cornell', 'jacquard', 'parquet'}, optional
        Output format; default from ``dst``'s suffix (``.parquet``) or Cornell.
    copy_images : bool
        Copy images (and depth) into folder outputs when the source has them.
    problems : Problems, optional

    Returns
    -------
    summary : dict
        ``from``, ``to``, ``images``, ``positives``, ``negatives``,
        ``dropped_negatives`` (Jacquard has none), ``written`` (path), ``skipped``.

    Examples
    --------
    >>> convert("data/cornell", "labels.parquet")  # doctest: +SKIP
    {'from': 'cornell', 'to': 'parquet', 'images': 20, 'positives': 104, ...}
    """
    problems = problems if problems is not None else Problems()
    dst = Path(dst)
    to = to or ("parquet" if dst.suffix.lower() == ".parquet" else "cornell")
    if to not in FORMATS:
        raise ValueError(f"unknown output format {to!r}; choose one of {', '.join(FORMATS)}")
    samples, fmt = read_samples(src, problems)
    n_pos = sum(len(s.positives) for s in samples)
    n_neg = sum(len(s.negatives) for s in samples)
    if to == "parquet":
        write_table(dst, samples_to_table(samples, source=fmt))
    elif to == "cornell":
        for s in samples:
            # Jacquard's <id>_RGB.png becomes <id>.png so the Cornell image id stays <id>.
            image = s.image if fmt != "jacquard" else Path(s.image).with_name(f"{s.image_id}.png").as_posix()
            write_cornell_sample(dst, image, s.positives, s.negatives)
            if copy_images:
                _copy(s.image_path, dst / image)
                if s.depth:
                    _copy(s.root / s.depth, dst / Path(image).with_name(f"{s.image_id}d.tiff"))
        write_object_ids(dst, {s.image_id: s.object_id for s in samples if s.object_id is not None})
    else:
        for s in samples:
            folder = dst / (s.object_id or Path(s.image).parent.as_posix())
            image_name, grasp_name = jacquard_names(s.image_id)
            write_jacquard_grasps(folder / grasp_name, corners_to_jacquard(s.positives))
            if copy_images:
                _copy(s.image_path, folder / image_name)
    return {
        "from": fmt,
        "to": to,
        "images": len(samples),
        "positives": n_pos,
        "negatives": n_neg,
        "dropped_negatives": n_neg if to == "jacquard" else 0,
        "written": str(dst),
        "skipped": problems.summary(),
    }


def _category_columns(table: pa.Table) -> list[str]:
    """Columns that group images: ``category``, ``route``, and any ``*_category``."""
    return [c for c in table.column_names if (c in ("category", "route") or c.endswith("_category"))
            and pa.types.is_string(table.schema.field(c).type)]


def evaluate(
    pred,
    gt,
    top_k: int = 1,
    iou_threshold: float = 0.25,
    angle_threshold: float = 30.0,
    problems: Problems | None = None,
) -> tuple[Evaluation, dict]:
    """Score predictions against ground truth with the rectangle metric.

    Parameters
    ----------
    pred : str or Path
        A folder of Cornell label files (the first rectangle of a file is the
        top-ranked one; images need not be there) or a Parquet of predictions
        (``rect_index`` = rank; rows with a ``status`` other than ``ok`` are
        not predictions).
    gt : str or Path
        A Cornell or Jacquard folder, or a Parquet table; positives only.
    top_k, iou_threshold, angle_threshold
        See :func:`pix2grasp.datasets.metric.evaluate_rectangles`.

    Returns
    -------
    evaluation : Evaluation
    breakdown : dict
        ``column -> category -> {'images', 'correct', 'accuracy'}`` for every
        category-like string column of the ground truth or the predictions.
    """
    problems = problems if problems is not None else Problems()
    p = read_rectangle_table(pred, problems, require_images=False)
    g = read_rectangle_table(gt, problems)
    p_mask = np.array(p.column("label").to_pylist()) == "positive"
    if "status" in p.column_names:
        p_mask &= np.array(p.column("status").to_pylist()) == "ok"
    g_mask = np.array(g.column("label").to_pylist()) == "positive"
    p, g = p.filter(pa.array(p_mask)), g.filter(pa.array(g_mask))
    result = evaluate_rectangles(
        table_corners(p),
        p.column("image_id").to_pylist(),
        p.column("rect_index").to_numpy(),
        table_corners(g),
        g.column("image_id").to_pylist(),
        top_k=top_k,
        iou_threshold=iou_threshold,
        angle_threshold=angle_threshold,
    )
    breakdown = {}
    for table in (g, p):
        ids = np.array(table.column("image_id").to_pylist())
        for col in _category_columns(table):
            if col in breakdown:
                continue
            values = table.column(col).to_pylist()
            mapping = dict(zip(ids[::-1], values[::-1]))  # first row of each image wins
            breakdown[col] = result.breakdown(mapping)
    return result, breakdown
