"""Parquet tables of grasp rectangles: one row per rectangle.

Columns (``schema_version`` 1, stored in the file metadata):

==============  =======  ======================================================
image_id        string   ``pcd0100`` for ``pcd0100r.png``
image           string   image path relative to the dataset root
label           string   ``positive`` or ``negative``
rect_index      int32    position in its label file (0 = top-ranked prediction)
x, y            float64  centre, px
theta           float64  rad, y-down, [-pi/2, pi/2)
h, w            float64  plate size and opening width, px
p0x .. p3y      float64  the corners in Cornell order, px (kept so that files
                         round-trip exactly, whatever the corners' shape)
source          string   where the rectangle came from (cornell, jacquard,
                         synthetic, pix2pix, geometric, ...)
object_id       string   object identity (nullable)
depth           string   depth image path relative to the root (nullable)
==============  =======  ======================================================

Exports into a new tree add ``source_image``: the image the row came from,
as a path relative to the source dataset's root (``source_root`` in the
metadata), and ``source_image_id``, its id there. Other columns (category,
route, score, status, feasibility, ...) pass through. The dataset root is
kept in the metadata so images can be found.

A table may be one file or a folder of parts (``part-00000-of-00004.parquet``
and so on, one per shard of a batch job): :func:`read_table` takes either and
gives one table, as ``pyarrow.dataset.dataset(folder)`` does, and
:func:`merge_tables` joins the parts into one file. ``read_table(path).to_pandas()``
is the DataFrame (with the ``pandas`` extra installed).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from .cornell import GraspSample
from .files import atomic_path
from .geometry import corners_to_params
from .problems import InputError

__all__ = [
    "SCHEMA_VERSION",
    "CORNER_COLUMNS",
    "samples_to_table",
    "table_to_samples",
    "table_corners",
    "write_table",
    "read_table",
    "part_path",
    "take_shard",
    "merge_tables",
]

SCHEMA_VERSION = 1
CORNER_COLUMNS = [f"p{i}{a}" for i in range(4) for a in "xy"]
REQUIRED = ["image_id", "image", "label", "rect_index", "x", "y", "theta", "h", "w", *CORNER_COLUMNS, "source"]


def _rect_columns(corners: np.ndarray) -> dict[str, np.ndarray]:
    corners = np.asarray(corners, dtype=np.float64).reshape(-1, 4, 2)
    params = corners_to_params(corners) if len(corners) else np.zeros((0, 5))
    cols = {k: params[:, i] for i, k in enumerate(["x", "y", "theta", "h", "w"])}
    flat = corners.reshape(-1, 8)
    cols.update({k: flat[:, i] for i, k in enumerate(CORNER_COLUMNS)})
    return cols


def samples_to_table(samples, source: str) -> pa.Table:
    """Rows of rectangles from :class:`GraspSample` objects.

    Parameters
    ----------
    samples : iterable of GraspSample
    source : str
        Value of the ``source`` column.

    Returns
    -------
    table : pyarrow.Table
        One row per rectangle (positives then negatives of each image);
        per-image ``extra`` fields become columns.
    """
    image_id, image, label, index, object_id, depth = [], [], [], [], [], []
    corners = []
    extra: dict[str, list] = {}
    n_rows = 0
    root = None
    for s in samples:
        root = root or s.root
        for lab, c in (("positive", s.positives), ("negative", s.negatives)):
            n = len(c)
            if n == 0:
                continue
            image_id += [s.image_id] * n
            image += [s.image] * n
            label += [lab] * n
            index += list(range(n))
            object_id += [s.object_id] * n
            depth += [s.depth] * n
            corners.append(np.asarray(c, dtype=np.float64).reshape(-1, 4, 2))
            for k, v in s.extra.items():
                extra.setdefault(k, [None] * n_rows)
            for k in extra:
                extra[k] += [s.extra.get(k)] * n
            n_rows += n
    all_corners = np.concatenate(corners) if corners else np.zeros((0, 4, 2))
    cols = {
        "image_id": pa.array(image_id, pa.string()),
        "image": pa.array(image, pa.string()),
        "label": pa.array(label, pa.string()),
        "rect_index": pa.array(index, pa.int32()),
        **{k: pa.array(v, pa.float64()) for k, v in _rect_columns(all_corners).items()},
        "source": pa.array([source] * n_rows, pa.string()),
        "object_id": pa.array(object_id, pa.string()),
        "depth": pa.array(depth, pa.string()),
    }
    for k, v in extra.items():
        cols[k] = pa.array(v)
    table = pa.table(cols)
    return table.replace_schema_metadata({"root": str(Path(root).resolve()) if root else ""})


def table_corners(table: pa.Table) -> np.ndarray:
    """Corners (N, 4, 2) of every row, from the eight corner columns."""
    return np.column_stack([table.column(k).to_numpy(zero_copy_only=False) for k in CORNER_COLUMNS]).reshape(
        -1, 4, 2
    )


def table_to_samples(table: pa.Table, root=None) -> list[GraspSample]:
    """Group rows back into one :class:`GraspSample` per image, in first-seen order.

    Parameters
    ----------
    table : pyarrow.Table
    root : str or Path, optional
        Dataset root; default the one stored in the metadata.
    """
    meta = {k.decode(): v.decode() for k, v in (table.schema.metadata or {}).items()}
    root = Path(root or meta.get("root") or ".")
    corners = table_corners(table)
    ids = np.array(table.column("image_id").to_pylist(), dtype=object)
    images = table.column("image").to_pylist()
    positive = np.array(table.column("label").to_pylist()) == "positive"
    def column(name):
        return table.column(name).to_pylist() if name in table.column_names else [None] * len(ids)

    object_ids, depths = column("object_id"), column("depth")
    if len(ids) == 0:
        return []
    _, first, inverse = np.unique(ids, return_index=True, return_inverse=True)
    order = np.lexsort((table.column("rect_index").to_numpy(), inverse))
    groups = np.split(order, np.cumsum(np.bincount(inverse))[:-1])
    out = []
    for g in np.argsort(first):
        idx, i0 = groups[g], first[g]
        out.append(
            GraspSample(
                image_id=ids[i0],
                image=images[i0],
                root=root,
                positives=corners[idx[positive[idx]]],
                negatives=corners[idx[~positive[idx]]],
                object_id=object_ids[i0],
                depth=depths[i0],
            )
        )
    return out


def write_table(path, table: pa.Table, kind: str = "rectangles") -> Path:
    """Write a table to Parquet atomically with ``schema_version`` and ``kind`` in its metadata."""
    path = Path(path)
    meta = dict(table.schema.metadata or {})
    meta[b"schema_version"] = str(SCHEMA_VERSION).encode()
    meta[b"pix2grasp"] = json.dumps({"kind": kind}).encode()
    with atomic_path(path) as tmp:
        pq.write_table(table.replace_schema_metadata(meta), tmp)
    return path


def take_shard(items, shard: tuple[int, int]) -> list:
    """Shard ``i`` of ``n``'s share of a list: items ``i, i + n, i + 2n, ...``.

    Raises
    ------
    ValueError
        Not ``0 <= i < n``.

    Examples
    --------
    >>> take_shard(list(range(7)), (1, 3))
    [1, 4]
    """
    i, n = shard
    if not (0 <= i < n):
        raise ValueError(f"shard must be I/N with 0 <= I < N, got {i}/{n}")
    return list(items)[i::n]


def part_path(base, shard: tuple[int, int]) -> Path:
    """Where shard ``i`` of ``n`` writes its part of the table ``base``.

    One shard (``n == 1``) writes ``base`` itself; shard ``i`` of ``n > 1``
    writes ``<base without .parquet>/part-<i>-of-<n>.parquet``, so that many
    machines can write into one shared folder without overwriting each other.

    Examples
    --------
    >>> part_path("out/annotations.parquet", (1, 4)).as_posix()
    'out/annotations/part-00001-of-00004.parquet'
    >>> part_path("out/annotations.parquet", (0, 1)).as_posix()
    'out/annotations.parquet'
    """
    base = Path(base)
    i, n = shard
    if n == 1:
        return base
    return base.with_suffix("") / f"part-{i:05d}-of-{n:05d}.parquet"


def table_parts(path) -> list[Path]:
    """The Parquet files a table consists of: the file itself, or a folder's ``*.parquet`` sorted."""
    path = Path(path)
    if path.is_dir():
        return sorted(p for p in path.glob("*.parquet") if not p.name.startswith("."))
    return [path]


def _read_one(path: Path, require) -> pa.Table:
    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowInvalid) as err:
        raise InputError(path, f"not a readable Parquet file ({err.__class__.__name__})") from None
    meta = table.schema.metadata or {}
    version = int(meta.get(b"schema_version", b"0"))
    if version > SCHEMA_VERSION:
        raise InputError(path, f"schema_version {version} is newer than this pix2grasp ({SCHEMA_VERSION})")
    missing = [c for c in require if c not in table.column_names]
    if missing:
        raise InputError(path, f"missing columns {', '.join(missing)}")
    return table


def read_table(path, require=REQUIRED) -> pa.Table:
    """Read a pix2grasp Parquet table, or a folder of its parts, checking schema version and columns.

    Parameters
    ----------
    path : str or Path
        A ``.parquet`` file, or a folder of ``*.parquet`` parts (one per shard).
    require : sequence of str
        Columns every part must have.

    Returns
    -------
    table : pyarrow.Table
        The parts' rows in part order, columns unified (a column missing from
        a part is null there); the first part's metadata.

    Raises
    ------
    InputError
        Unreadable file, an empty folder, a newer schema version, or missing columns.

    Examples
    --------
    >>> df = read_table("out/annotated/annotations.parquet").to_pandas()  # doctest: +SKIP
    """
    path = Path(path)
    parts = table_parts(path)
    if not parts:
        raise InputError(path, "folder holds no Parquet parts (*.parquet)")
    tables = [_read_one(p, require) for p in parts]
    if len(tables) == 1:
        return tables[0]
    meta = tables[0].schema.metadata
    merged = pa.concat_tables([t.replace_schema_metadata(None) for t in tables], promote_options="default")
    return merged.replace_schema_metadata(meta)


def merge_tables(src, dst, require=REQUIRED) -> dict:
    """Join a folder of table parts into one Parquet file.

    Parameters
    ----------
    src : str or Path
        A folder of parts (or one file).
    dst : str or Path
        The ``.parquet`` file to write.

    Returns
    -------
    summary : dict
        ``parts``, ``rows``, ``images`` (distinct ``image_id``), ``written``.
    """
    parts = table_parts(src)
    table = read_table(src, require)
    meta = dict(table.schema.metadata or {})
    kind = json.loads(meta.get(b"pix2grasp", b"{}")).get("kind", "rectangles")
    write_table(dst, table, kind=kind)
    images = len(set(table.column("image_id").to_pylist())) if "image_id" in table.column_names else 0
    return {"parts": len(parts), "rows": table.num_rows, "images": images, "written": str(dst)}
