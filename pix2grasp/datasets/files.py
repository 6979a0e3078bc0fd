"""Atomic file writes (a temp file beside the target, then a rename), cheap file copies, and the options a
resumable output folder was made with."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

__all__ = ["atomic_path", "write_text_atomic", "link_or_copy", "claim_folder"]


@contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path``; rename it over ``path`` on success.

    A crash or an exception leaves ``path`` as it was, never half-written.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> with atomic_path(d / "a.txt") as tmp:
    ...     _ = tmp.write_text("hi")
    >>> (d / "a.txt").read_text()
    'hi'
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp)
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_text_atomic(path, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def link_or_copy(src, dst) -> Path:
    """Put the file ``src`` at ``dst`` as a hard link where the filesystem allows, else as a copy.

    A dataset export then costs no space for its images. An existing ``dst``
    is left as it is (a resumed export); the copy is atomic.

    Parameters
    ----------
    src, dst : str or Path

    Returns
    -------
    dst : Path

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp()); _ = (d / "a").write_text("x")
    >>> link_or_copy(d / "a", d / "b" / "a").read_text()
    'x'
    """
    src, dst = Path(src), Path(dst)
    if dst.exists():
        return dst
    dst.parent.mkdir(parents=True, exist_ok=True)
    try:
        os.link(src, dst)
    except OSError:  # another filesystem, or one without hard links
        with atomic_path(dst) as tmp:
            shutil.copy2(src, tmp)
    return dst


def claim_folder(path, options: dict, what: str) -> None:
    """Record the options a resumable output is made with at ``path``; refuse to go on with other ones.

    A command that resumes from the files its folder holds would otherwise mix
    them with results of other options and report the mixture as its own.

    Parameters
    ----------
    path : str or Path
        The record, a JSON file inside the output folder (written when absent).
    options : dict
        JSON-serialisable values that decide the output's contents (not, for
        example, the number of workers).
    what : str
        What the folder holds, for the error: ``'a demo'``, ``'labels'``.

    Raises
    ------
    InputError
        ``path`` records other options; the message names each one that
        changed, ``'name recorded -> asked'``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> claim_folder(d / "options.json", {"steps": 300}, "a demo")
    >>> claim_folder(d / "options.json", {"steps": 300}, "a demo")  # the same: it may resume
    >>> claim_folder(d / "options.json", {"steps": 2000}, "a demo")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    pix2grasp.datasets.problems.InputError: ...: this folder holds a demo made with other options (steps 300 -> 2000), which would be reused: write into a new folder, or delete this one
    """
    from .problems import InputError

    path = Path(path)
    # Through JSON, so that tuples compare with the lists a record reads back as.
    options = json.loads(json.dumps(options))
    if not path.is_file():
        write_text_atomic(path, json.dumps(options, indent=2))
        return
    recorded = json.loads(path.read_text())
    changed = [f"{key} {recorded.get(key)!r} -> {value!r}" for key, value in options.items()
               if recorded.get(key) != value]
    if changed:
        raise InputError(path, f"this folder holds {what} made with other options ({', '.join(changed)}), "
                         "which would be reused: write into a new folder, or delete this one")
