"""Reading any supported grasp dataset, and converting between them.

Cornell folder, Jacquard folder and Parquet table are recognised by what
the path is: a ``.parquet`` file, a folder holding ``*_grasps.txt``
(Jacquard), or a folder holding ``*cpos.txt`` (Cornell).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa

from .cornell import CornellDataset, GraspSample
from .jacquard import JacquardDataset
from .metric import Evaluation, evaluate_rectangles
from .problems import InputError, Problems
from .tables import read_table, samples_to_table, table_corners, table_parts, table_to_samples, write_table
from .trees import write_cornell_tree, write_jacquard_tree

__all__ = ["detect_format", "read_samples", "read_rectangle_table", "convert", "evaluate", "FORMATS"]

FORMATS = ("cornell", "jacquard", "parquet")


def detect_format(path) -> str:
    """'parquet', 'jacquard' or 'cornell' for an existing path.

    A folder with Jacquard grasp files is Jacquard, one with Cornell label
    files Cornell, and a folder of ``*.parquet`` parts (and nothing else
    labelled) a Parquet table.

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
    if table_parts(path):
        return "parquet"  # a folder of table parts, one per shard
    raise InputError(path, "folder holds no Cornell (*cpos.txt) or Jacquard (*_grasps.txt) labels, "
                           "nor Parquet parts")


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


def convert(src, dst, to: str | None = None, depth_dir=None, problems: Problems | None = None) -> dict:
    """Convert a grasp dataset between Cornell, Jacquard and Parquet.

    Folder outputs are complete trees that GG-CNN's and GR-ConvNet's loaders
    read unchanged: images (hard-linked where possible), labels, float32
    depth in metres whenever the image has depth, and ``labels.parquet``
    mapping every new file name to its ``source_image`` (see
    :mod:`pix2grasp.datasets.trees`).

    Parameters
    ----------
    src : str or Path
        Cornell folder, Jacquard folder, Parquet file or folder of Parquet parts.
    dst : str or Path
        Output folder, or ``.parquet`` file.
    to : {'cornell', 'jacquard', 'parquet'}, optional
        Output format; default from ``dst``'s suffix (``.parquet``) or Cornell.
    depth_dir : str or Path, optional
        Where else to look for each image's depth (see
        :func:`pix2grasp.datasets.depth.find_depth`).
    problems : Problems, optional

    Returns
    -------
    summary : dict
        ``from``, ``to``, ``images``, ``positives``, ``negatives``,
        ``dropped_negatives`` (Jacquard has none), ``with_depth`` (folder
        outputs), ``written`` (path), ``skipped``.

    Examples
    --------
    >>> convert("data/cornell", "labels.parquet")  # doctest: +SKIP
    {'from': 'cornell', 'to': 'parquet', 'images': 60, 'positives': 291, ...}
    """
    problems = problems if problems is not None else Problems()
    dst = Path(dst)
    to = to or ("parquet" if dst.suffix.lower() == ".parquet" else "cornell")
    if to not in FORMATS:
        raise ValueError(f"unknown output format {to!r}; choose one of {', '.join(FORMATS)}")
    samples, fmt = read_samples(src, problems)
    n_pos = sum(len(s.positives) for s in samples)
    n_neg = sum(len(s.negatives) for s in samples)
    summary = {"from": fmt, "to": to, "images": len(samples), "positives": n_pos, "negatives": n_neg,
               "dropped_negatives": n_neg if to == "jacquard" else 0, "written": str(dst)}
    if to == "parquet":
        write_table(dst, samples_to_table(samples, source=fmt))
    elif to == "cornell":
        summary["with_depth"] = write_cornell_tree(dst, samples, fmt, depth_dir, problems)["with_depth"]
    else:
        summary["with_depth"] = write_jacquard_tree(dst, samples, fmt, depth_dir=depth_dir,
                                                    problems=problems)["with_depth"]
    summary["skipped"] = problems.summary()
    return summary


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
        not predictions). Where the table has ``source_image_id`` (the
        output of ``annotate``), predictions are matched to ground truth by it.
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
    # Predictions written into a new tree (annotate) name the image they were made from.
    p_ids = p.column("source_image_id" if "source_image_id" in p.column_names else "image_id").to_pylist()
    result = evaluate_rectangles(
        table_corners(p),
        p_ids,
        p.column("rect_index").to_numpy(),
        table_corners(g),
        g.column("image_id").to_pylist(),
        top_k=top_k,
        iou_threshold=iou_threshold,
        angle_threshold=angle_threshold,
    )
    breakdown = {}
    for table, table_ids in ((g, g.column("image_id").to_pylist()), (p, p_ids)):
        ids = np.array(table_ids)
        for col in _category_columns(table):
            if col in breakdown:
                continue
            values = table.column(col).to_pylist()
            mapping = dict(zip(ids[::-1], values[::-1]))  # first row of each image wins
            breakdown[col] = result.breakdown(mapping)
    return result, breakdown
