"""Bad-input bookkeeping: one line per problem, the batch goes on, a summary at the end."""

from __future__ import annotations

import sys
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

__all__ = ["InputError", "Problems"]


class InputError(ValueError):
    """A file that cannot be used, with the file and the problem named.

    Examples
    --------
    >>> str(InputError("a/pcd0100cpos.txt", "5 lines, not a multiple of 4"))
    'a/pcd0100cpos.txt: 5 lines, not a multiple of 4'
    """

    def __init__(self, path, problem: str):
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")

    def __reduce__(self):
        # Rebuilt from its two parts, not from the message: workers hand their errors back pickled.
        return type(self), (self.path, self.problem)


def _stderr(line: str) -> None:
    print(line, file=sys.stderr)


@dataclass
class Problems:
    """Collects skipped files and rectangles with a reason each.

    Parameters
    ----------
    echo : callable, optional
        Called with a one-line message per problem (default: print to
        stderr); ``None`` keeps quiet.

    Examples
    --------
    >>> p = Problems(echo=None)
    >>> p.add("x.txt", "non-numeric line 3", kind="bad label file")
    >>> p.counts
    Counter({'bad label file': 1})
    """

    echo: Callable[[str], None] | None = _stderr
    records: list[tuple[str, str, str]] = field(default_factory=list)
    counts: Counter = field(default_factory=Counter)

    def add(self, path, problem: str, kind: str | None = None, n: int = 1) -> None:
        """Record ``n`` skipped items of ``kind`` in ``path`` with a one-line reason."""
        kind = kind or problem
        self.records.append((str(path), problem, kind))
        self.counts[kind] += n
        if self.echo is not None:
            self.echo(f"skipped {Path(path)}: {problem}")

    def add_error(self, err: InputError, kind: str) -> None:
        """Record an :class:`InputError`."""
        self.add(err.path, err.problem, kind=kind)

    def summary(self) -> str:
        """One line: what was skipped and why, or 'nothing skipped'."""
        if not self.counts:
            return "nothing skipped"
        return "skipped: " + ", ".join(f"{n} {kind}" for kind, n in sorted(self.counts.items()))
