"""Quieting native libraries: pybullet writes to the C-level stdout, which Python's redirects do not reach."""

from __future__ import annotations

import os
import sys
from contextlib import contextmanager

__all__ = ["quiet_native_output"]


@contextmanager
def quiet_native_output():
    """Silence C-level stdout/stderr (pybullet prints a warning per URDF link while loading)."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, devnull):
            os.close(fd)
