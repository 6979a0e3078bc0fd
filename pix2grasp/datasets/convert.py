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
from .drawing import contact_sheet, review_tile
from .images import read_rgb
from .jacquard import JacquardDataset
from .label_studio import read_review_export, review_summary, write_review_project
from .metric import Evaluation, evaluate_rectangles
from .problems import InputError, Problems
from .tables import read_table, samples_to_table, table_corners, table_parts, table_to_samples, write_table
from .trees import write_cornell_tree, write_jacquard_tree

__all__ = ["detect_format", "read_samples", "read_rectangle_table", "convert", "evaluate", "evaluation_sheet",
           "FORMATS"]

FORMATS = ("cornell", "jacquard", "parquet", "label-studio")


def detect_format(path) -> str:
    """'parquet', 'jacquard', 'cornell' or 'label-studio' for an existing path.

    A folder with Jacquard grasp files is Jacquard, one with Cornell label
    files Cornell, and a folder of ``*.parquet`` parts (and nothing else
    labelled) a Parquet table; a ``.json`` file is a Label Studio export.

    Raises
    ------
    InputError
        Missing path, or a folder with no Cornell or Jacquard label files.
    """
    path = Path(path)
    if path.is_file():
        if path.suffix.lower() == ".parquet":
            return "parquet"
        if path.suffix.lower() == ".json":
            return "label-studio"
        raise InputError(path, "not a Parquet file or a Label Studio export (expected .parquet, .json or a folder)")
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
    if fmt == "label-studio":
        raise InputError(path, "a Label Studio export: convert it first (pix2grasp convert EXPORT.json OUT)")
    if fmt == "parquet":
        return table_to_samples(read_table(path)), fmt
    if fmt == "jacquard":
        return list(JacquardDataset(path, problems)), fmt
    return list(CornellDataset(path, problems, require_images=require_images)), fmt


def read_rectangle_table(path, problems: Problems | None = None, require_images: bool = True) -> pa.Table:
    """A rectangle table (see :mod:`pix2grasp.datasets.tables`) from any supported dataset, or the table itself."""
    if isinstance(path, pa.Table):
        return path
    if detect_format(path) == "parquet":
        return read_table(path)
    samples, fmt = read_samples(path, problems, require_images)
    return samples_to_table(samples, source=fmt)


def convert(src, dst, *, to: str | None = None, depth_dir=None, image_root: str | None = None,
            problems: Problems | None = None) -> dict:
    """Convert a grasp dataset between Cornell, Jacquard, Parquet and Label Studio.

    Folder outputs are complete trees that GG-CNN's and GR-ConvNet's loaders
    read unchanged: images (hard-linked where possible), labels, float32
    depth in metres whenever the image has depth, and ``labels.parquet``
    mapping every new file name to its ``source_image`` (see
    :mod:`pix2grasp.datasets.trees`).

    Parameters
    ----------
    src : str or Path
        Cornell folder, Jacquard folder, Parquet file or folder of Parquet
        parts, or a Label Studio JSON export of a review project (read by
        :func:`pix2grasp.datasets.label_studio.read_review_export` into a
        Cornell tree).
    dst : str or Path
        Output folder, or ``.parquet`` file.
    to : {'cornell', 'jacquard', 'parquet', 'label-studio'}, optional
        Output format; default from ``dst``'s suffix (``.parquet``) or Cornell.
        ``label-studio`` writes a review project (``tasks.json``,
        ``config.xml``; :func:`pix2grasp.datasets.label_studio.write_review_project`).
    depth_dir : str or Path, optional
        Where else to look for each image's depth (see
        :func:`pix2grasp.datasets.depth.find_depth`).
    image_root : str, optional
        With ``to='label-studio'``: the URL the images are served under.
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
    if detect_format(src) == "label-studio":
        if to != "cornell":
            raise ValueError("a Label Studio export converts to a Cornell tree only (then convert that further)")
        s = read_review_export(src, dst, problems)
        return {"from": "label-studio", "to": "cornell", "written": str(dst), **s}
    if to == "label-studio":
        s = write_review_project(read_rectangle_table(src, problems), dst, image_root=image_root, problems=problems)
        return {"from": detect_format(src), "to": to, "written": str(dst), **s, "skipped": problems.summary()}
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


def _scored_tables(pred, gt, problems: Problems) -> tuple[pa.Table, pa.Table, list, dict | None]:
    """The predictions and ground-truth positives the metric compares, the predictions' ids in the
    ground truth's terms, and the human review's summary where the ground truth is one."""
    p = read_rectangle_table(pred, problems, require_images=False)
    g = read_rectangle_table(gt, problems)
    p_mask = np.array(p.column("label").to_pylist()) == "positive"
    if "status" in p.column_names:
        p_mask &= np.array(p.column("status").to_pylist()) == "ok"
    review = review_summary(g) if "review" in g.column_names else None
    g_mask = np.array(g.column("label").to_pylist()) == "positive"
    p, g = p.filter(pa.array(p_mask)), g.filter(pa.array(g_mask))
    return p, g, _prediction_ids(p, set(g.column("image_id").to_pylist())), review


def evaluation_sheet(pred, gt, evaluation: Evaluation, *, top_k: int = 1, limit: int = 48, columns: int = 6,
                     tile: int = 256, problems: Problems | None = None) -> np.ndarray:
    """A contact sheet of scored images, the wrong ones first: what the metric saw, to look at.

    Parameters
    ----------
    pred, gt
        As for :func:`evaluate`; the ground truth's images must be readable
        (its root is the folder, or the root stored with a table).
    evaluation : Evaluation
        :func:`evaluate`'s result for the same ``pred``, ``gt`` and ``top_k``.
    top_k : int
        How many of each image's labels were scored (they are drawn).
    limit : int
        At most this many images: every wrong one before any right one, each
        group in the evaluation's order.
    columns, tile : int
        Tiles per row, and each tile's side in px.
    problems : Problems, optional

    Returns
    -------
    sheet : ndarray, shape (rows * tile, columns * tile, 3), uint8
        One :func:`~pix2grasp.datasets.drawing.review_tile` per image (ground
        truth green, labels blue if right and red if wrong), captioned with
        the image id, the verdict and the best IoU of an angle-qualified label.

    Examples
    --------
    >>> result, _ = evaluate("out/labels/annotations.parquet", "cornell/")  # doctest: +SKIP
    >>> write_rgb("mistakes.png", evaluation_sheet("out/labels/annotations.parquet", "cornell/", result))  # doctest: +SKIP
    """
    problems = problems if problems is not None else Problems()
    p, g, p_ids, _ = _scored_tables(pred, gt, problems)
    if evaluation.images == 0:
        raise ValueError("no scored images to draw")
    meta = {k.decode(): v.decode() for k, v in (g.schema.metadata or {}).items()}
    root = Path(meta.get("root") or ".")
    g_ids = np.array(g.column("image_id").to_pylist(), dtype=object)
    p_ids = np.array(p_ids, dtype=object)
    g_corners, p_corners = table_corners(g), table_corners(p)
    p_rank = p.column("rect_index").to_numpy()
    image_of = dict(zip(g_ids[::-1], g.column("image").to_pylist()[::-1]))
    order = np.concatenate([np.flatnonzero(~evaluation.correct), np.flatnonzero(evaluation.correct)])[:limit]
    tiles, captions = [], []
    for i in order:
        name, right = evaluation.image_id[i], bool(evaluation.correct[i])
        labels = p_corners[(p_ids == name) & (p_rank < top_k)]
        tiles.append(review_tile(read_rgb(root / image_of[name]), g_corners[g_ids == name], labels, right, tile=tile))
        verdict = "right" if right else ("no label" if not evaluation.has_prediction[i] else "wrong")
        captions.append(f"{name} {verdict}" + (f" IoU {evaluation.best_iou[i]:.2f}" if len(labels) else ""))
    return contact_sheet(tiles, columns=min(columns, len(tiles)), captions=captions, tile=tile)


def _prediction_ids(pred: pa.Table, gt_ids: set) -> list:
    """The predictions' image ids in the ground truth's terms.

    ``annotate`` writes its labels into a tree of its own (``image_id``)
    and names the image each came from (``source_image_id``): against the
    source dataset the second matches, against a review of that tree the
    first. The column that matches more ground-truth images is used.
    """
    ids = pred.column("image_id").to_pylist()
    if "source_image_id" not in pred.column_names:
        return ids
    source = pred.column("source_image_id").to_pylist()
    return source if len(gt_ids & set(source)) > len(gt_ids & set(ids)) else ids


def _category_columns(table: pa.Table) -> list[str]:
    """Columns that group images: ``category``, ``route``, and any ``*_category``."""
    return [c for c in table.column_names if (c in ("category", "route") or c.endswith("_category"))
            and pa.types.is_string(table.schema.field(c).type)]


def evaluate(
    pred,
    gt,
    *,
    top_k: int = 1,
    iou_threshold: float = 0.25,
    angle_threshold: float = 30.0,
    problems: Problems | None = None,
) -> tuple[Evaluation, dict]:
    """Score predictions against ground truth with the rectangle metric.

    Parameters
    ----------
    pred : str, Path or pyarrow.Table
        A rectangle table, a folder of Cornell label files (the first rectangle of a file is the
        top-ranked one; images need not be there) or a Parquet of predictions
        (``rect_index`` = rank; rows with a ``status`` other than ``ok`` are
        not predictions). Where the table also has ``source_image_id`` (the
        output of ``annotate``), predictions are matched by whichever of the
        two ids names more ground-truth images.
    gt : str, Path or pyarrow.Table
        A Cornell or Jacquard folder, a Parquet table (file or parts) or a table; positives only.
    top_k, iou_threshold, angle_threshold
        See :func:`pix2grasp.datasets.metric.evaluate_rectangles`.

    Returns
    -------
    evaluation : Evaluation
    breakdown : dict
        ``column -> category -> {'images', 'correct', 'accuracy'}`` for every
        category-like string column of the ground truth or the predictions;
        and, when the ground truth is a human review (``review`` column, see
        :mod:`pix2grasp.datasets.label_studio`), ``'review'`` -> its
        :func:`~pix2grasp.datasets.label_studio.review_summary`.
    """
    problems = problems if problems is not None else Problems()
    p, g, p_ids, review = _scored_tables(pred, gt, problems)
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
    if review is not None:
        breakdown["review"] = review
    return result, breakdown
