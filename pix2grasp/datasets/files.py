"""Atomic file writes (a temp file beside the target, then a rename), and cheap file copies."""

from __future__ import annotations

import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

__all__ = ["atomic_path", "write_text_atomic", "link_or_copy"]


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
