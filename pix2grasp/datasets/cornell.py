"""Cornell Grasping Dataset files: reader and writer of the usual tree.

Layout: ``<root>/<folder>/pcdXXXXr.png`` with ``pcdXXXXcpos.txt`` and
``pcdXXXXcneg.txt`` (4 lines ``x y`` per rectangle), optional ``pcdXXXXd.tiff``
depth (or the point cloud ``pcdXXXX.txt`` the dataset ships, read as that
depth would be), and an optional ``<root>/z.txt`` mapping image numbers to
object ids (one line per image: ``image_number object_id [description]``). Images with
other names follow the rule ``name.ext -> namecpos.txt``, so the same reader
takes Cornell exports of any image set.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .files import write_text_atomic
from .images import IMAGE_SUFFIXES
from .problems import InputError, Problems

__all__ = [
    "GraspSample",
    "CornellDataset",
    "cornell_depth_names",
    "read_cornell_rectangles",
    "format_cornell_rectangles",
    "write_cornell_rectangles",
    "label_path_for_image",
    "image_id_for_image",
    "write_cornell_sample",
    "write_object_ids",
]

_PCD_IMAGE = re.compile(r"^(pcd\d+)r$")
_EMPTY = np.zeros((0, 4, 2))


@dataclass
class GraspSample:
    """One labelled image: where it is and its rectangles.

    Attributes
    ----------
    image_id : str
        ``pcd0100`` for ``pcd0100r.png``; the stem otherwise.
    image : str
        Image path relative to ``root`` (POSIX separators).
    root : Path
        Dataset root.
    positives, negatives : ndarray, shape (N, 4, 2), float64
        Rectangle corners in Cornell order, pixels.
    depth : str or None
        Depth image path relative to ``root``.
    object_id : str or None
        Object identity, for object-wise splits.
    extra : dict
        Further per-image fields (category, camera, ...).
    """

    image_id: str
    image: str
    root: Path
    positives: np.ndarray = field(default_factory=lambda: _EMPTY.copy())
    negatives: np.ndarray = field(default_factory=lambda: _EMPTY.copy())
    depth: str | None = None
    object_id: str | None = None
    extra: dict = field(default_factory=dict)

    @property
    def image_path(self) -> Path:
        return self.root / self.image

    def read_image(self) -> np.ndarray:
        """The RGB image, (H, W, 3) uint8."""
        from .images import read_rgb

        return read_rgb(self.image_path)


def image_id_for_image(image_name) -> str:
    """Image id of an image file: ``pcd0123r.png -> pcd0123``, ``name.ext -> name``.

    Examples
    --------
    >>> image_id_for_image("01/pcd0123r.png"), image_id_for_image("cup.jpg")
    ('pcd0123', 'cup')
    """
    stem = Path(image_name).stem
    m = _PCD_IMAGE.match(stem)
    return m.group(1) if m else stem


def cornell_depth_names(image_name) -> list[str]:
    """Cornell's names for the depth of an image, in the order they are read.

    ``<id>d.tiff`` (the depth image the field's conversion writes, and every tree
    pix2grasp writes), then, for a Cornell-named image only, the point cloud the
    dataset ships, ``<id>.txt`` (:mod:`.point_clouds`): a ``notes.txt`` beside
    ``notes.png`` is not depth.

    Parameters
    ----------
    image_name : str or Path
        The image's file name (a path's folders are ignored).

    Returns
    -------
    names : list of str
        One or two file names, to be looked for beside the image.

    Examples
    --------
    >>> cornell_depth_names("01/pcd0123r.png")
    ['pcd0123d.tiff', 'pcd0123.txt']
    >>> cornell_depth_names("cup.png")
    ['cupd.tiff']
    """
    image_id = image_id_for_image(image_name)
    return [f"{image_id}d.tiff"] + ([f"{image_id}.txt"] if image_id != Path(image_name).stem else [])


def label_path_for_image(image_path, kind: str = "cpos") -> Path:
    """Label file beside an image: ``pcd0123r.png -> pcd0123cpos.txt``; ``name.ext -> namecpos.txt``.

    Parameters
    ----------
    image_path : str or Path
    kind : {'cpos', 'cneg'}

    Examples
    --------
    >>> label_path_for_image("01/pcd0123r.png").as_posix()
    '01/pcd0123cpos.txt'
    """
    if kind not in ("cpos", "cneg"):
        raise ValueError(f"label kind must be 'cpos' or 'cneg', got {kind!r}")
    p = Path(image_path)
    return p.with_name(f"{image_id_for_image(p.name)}{kind}.txt")


def read_cornell_rectangles(path, problems: Problems | None = None) -> np.ndarray:
    """Read one Cornell label file.

    Tolerates CRLF, trailing spaces, blank lines and empty files. A
    rectangle with any NaN corner is skipped and counted in ``problems``.

    Parameters
    ----------
    path : str or Path
    problems : Problems, optional
        Receives the NaN rectangles skipped.

    Returns
    -------
    corners : ndarray, shape (N, 4, 2), float64
        Pixels, Cornell corner order.

    Raises
    ------
    InputError
        Unreadable file, a line that is not two numbers, or a line count
        that is not a multiple of 4.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "pcd0001cpos.txt"
    >>> _ = f.write_bytes(b"1 2 \\r\\n3 4\\r\\n5 6\\r\\n7 8\\r\\n")
    >>> read_cornell_rectangles(f).shape
    (1, 4, 2)
    """
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8", errors="strict")
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(path, f"cannot read label file ({err.__class__.__name__}: {err})") from None
    lines = [ln.split() for ln in text.splitlines() if ln.strip()]
    if len(lines) % 4:
        raise InputError(path, f"{len(lines)} coordinate lines, not a multiple of 4")
    try:
        values = np.array([[float(v) for v in ln] for ln in lines], dtype=np.float64)
    except ValueError:
        bad = next(i for i, ln in enumerate(lines) if not _is_numeric(ln))
        raise InputError(path, f"line {bad + 1} is not numeric: {' '.join(lines[bad])!r}") from None
    if values.size == 0:
        return _EMPTY.copy()
    if values.ndim != 2 or values.shape[1] != 2:
        bad = next(i for i, ln in enumerate(lines) if len(ln) != 2)
        raise InputError(path, f"line {bad + 1} has {len(lines[bad])} values, expected 2")
    corners = values.reshape(-1, 4, 2)
    finite = np.isfinite(corners).all(axis=(1, 2))
    if not finite.all() and problems is not None:
        problems.add(path, f"{int((~finite).sum())} rectangle(s) with NaN corners", kind="NaN rectangles",
                     n=int((~finite).sum()))
    return corners[finite]


def _is_numeric(tokens) -> bool:
    try:
        [float(t) for t in tokens]
    except ValueError:
        return False
    return True


def _format_number(v: float) -> str:
    # Shortest text that reads back to the same float64, so files round-trip exactly.
    return np.format_float_positional(float(v), trim="-")


def format_cornell_rectangles(corners) -> str:
    """Cornell label text for corners (N, 4, 2): 4 lines ``x y`` per rectangle.

    Examples
    --------
    >>> format_cornell_rectangles([[[1, 2], [3, 4.5], [5, 6], [7, 8]]]).splitlines()[1]
    '3 4.5'
    """
    c = np.asarray(corners, dtype=np.float64).reshape(-1, 2)
    return "".join(f"{_format_number(x)} {_format_number(y)}\n" for x, y in c)


def write_cornell_rectangles(path, corners) -> None:
    """Write a Cornell label file atomically (an empty array gives an empty file)."""
    write_text_atomic(path, format_cornell_rectangles(corners))


def _read_object_ids(root: Path) -> dict[str, str]:
    z = root / "z.txt"
    if not z.is_file():
        return {}
    ids = {}
    for line in z.read_text(errors="replace").splitlines():
        tokens = line.split()
        if len(tokens) < 2:
            continue
        # Cornell's own z.txt names images by number; pix2grasp also writes plain image ids.
        key = f"pcd{int(tokens[0]):04d}" if tokens[0].isdigit() else tokens[0]
        ids[key] = tokens[1]
    return ids


def _read_objects(root: Path) -> tuple[dict[str, str], dict[str, str]]:
    """Object ids and categories from ``objects.parquet`` or its shard parts ``objects/`` (``pix2grasp scenes``)."""
    path = next((p for p in (root / "objects.parquet", root / "objects") if p.exists()), None)
    if path is None:
        return {}, {}
    import pyarrow.parquet as pq

    t = pq.read_table(path, columns=["image_id", "object_id", "category"])
    ids = t.column("image_id").to_pylist()
    return dict(zip(ids, t.column("object_id").to_pylist())), dict(zip(ids, t.column("category").to_pylist()))


def write_object_ids(root, object_ids: dict[str, str]) -> Path | None:
    """Write ``<root>/z.txt``: one ``image object_id`` line per image (numbers for ``pcd`` ids).

    Nothing is written for an empty mapping.
    """
    if not object_ids:
        return None
    lines = []
    for image_id, obj in sorted(object_ids.items()):
        m = re.match(r"^pcd(\d+)$", image_id)
        lines.append(f"{int(m.group(1)) if m else image_id} {obj}\n")
    path = Path(root) / "z.txt"
    write_text_atomic(path, "".join(lines))
    return path


class CornellDataset:
    """A lazy reader of a Cornell-format tree.

    Finding the images is cheap; labels are read when a sample is asked
    for. Files that cannot be used are reported through ``problems`` and
    skipped, so iteration always goes on.

    Parameters
    ----------
    root : str or Path
        Dataset root (the folder holding ``01/``, ``02/``, ... or the
        images themselves).
    problems : Problems, optional
        Collects what was skipped; a new one by default.
    require_images : bool
        When False, label files without an image beside them (predictions
        written by ``extract`` or another tool) are read too; their
        ``image`` is the label's name with the image id.

    Raises
    ------
    InputError
        The folder does not exist or holds no labelled image.

    Examples
    --------
    >>> ds = CornellDataset("../shared/data/cornell-sample")  # doctest: +SKIP
    >>> len(ds), ds[0].positives.shape  # doctest: +SKIP
    (20, (5, 4, 2))
    """

    def __init__(self, root, problems: Problems | None = None, require_images: bool = True):
        self.root = Path(root)
        self.problems = problems if problems is not None else Problems()
        if not self.root.is_dir():
            raise InputError(self.root, "no such folder")
        object_ids, self._categories = _read_objects(self.root)
        self._object_ids = {**object_ids, **_read_object_ids(self.root)}
        self.images: list[Path] = []
        for label in sorted(self.root.rglob("*cpos.txt")):
            image = _image_for_label(label)
            if image is None and not require_images:
                image = label.with_name(label.name[: -len("cpos.txt")] + ".png")
            if image is None:
                self.problems.add(label, "no image beside this label file", kind="labels without image")
                continue
            self.images.append(image)
        if not self.images:
            raise InputError(self.root, "no labelled images (*cpos.txt beside an image) in this folder")

    def __len__(self) -> int:
        return len(self.images)

    def __iter__(self):
        for i in range(len(self)):
            sample = self._load(i)
            if sample is not None:
                yield sample

    def __getitem__(self, i: int) -> GraspSample:
        sample = self._load(i)
        if sample is None:
            raise InputError(self.images[i], "labels unreadable (see the messages above)")
        return sample

    def _load(self, i: int) -> GraspSample | None:
        image = self.images[i]
        image_id = image_id_for_image(image.name)
        try:
            pos = read_cornell_rectangles(label_path_for_image(image, "cpos"), self.problems)
            neg_path = label_path_for_image(image, "cneg")
            neg = read_cornell_rectangles(neg_path, self.problems) if neg_path.is_file() else _EMPTY.copy()
        except InputError as err:
            self.problems.add_error(err, kind="bad label files")
            return None
        depth = next((p for p in map(image.with_name, cornell_depth_names(image.name)) if p.is_file()), None)
        return GraspSample(
            image_id=image_id,
            image=image.relative_to(self.root).as_posix(),
            root=self.root,
            positives=pos,
            negatives=neg,
            depth=depth.relative_to(self.root).as_posix() if depth else None,
            object_id=self._object_ids.get(image_id),
            extra={"category": self._categories[image_id]} if image_id in self._categories else {},
        )


def _image_for_label(label: Path) -> Path | None:
    stem = label.name[: -len("cpos.txt")]
    candidates = [label.with_name(f"{stem}r.png")] if stem.startswith("pcd") else []
    candidates += [label.with_name(stem + s) for s in IMAGE_SUFFIXES]
    return next((c for c in candidates if c.is_file()), None)


def write_cornell_sample(root, image_rel: str, positives, negatives=None) -> tuple[Path, Path]:
    """Write the two label files of one image inside a Cornell tree.

    Parameters
    ----------
    root : str or Path
        Dataset root.
    image_rel : str
        Image path relative to ``root`` (the image itself is not written).
    positives, negatives : array_like, shape (N, 4, 2)

    Returns
    -------
    cpos, cneg : Path
        The files written.
    """
    image = Path(root) / image_rel
    cpos = label_path_for_image(image, "cpos")
    cneg = label_path_for_image(image, "cneg")
    write_cornell_rectangles(cpos, positives)
    write_cornell_rectangles(cneg, _EMPTY if negatives is None else negatives)
    return cpos, cneg
