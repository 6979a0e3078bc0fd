"""Progress of long work: a bar on a terminal, a few plain lines in a log.

A tqdm bar redraws itself with a carriage return on every update. Written to
a file (a batch job's log, ``cmd > log 2>&1``) those redraws pile up into
megabytes; :func:`progress` therefore shows a bar only when standard error is
a terminal and otherwise prints one plain line every 10 % of the work or
every 30 s, whichever comes first.
"""

from __future__ import annotations

import math
import sys
import time

__all__ = ["progress", "track", "LineProgress"]


class LineProgress:
    """A tqdm-like counter that prints ``desc: n/total (pct) elapsed, rate`` lines now and then.

    Parameters
    ----------
    total : int
        Number of items (steps, images).
    desc : str
        Name printed at the start of each line.
    unit : str
        What one item is.
    every_fraction : float
        Print when this share of ``total`` has passed since the last line.
    every_seconds : float
        Print at the latest after this many seconds.
    stream : file-like
        Where the lines go (default ``sys.stderr``).
    initial : int
        Items already done (a resumed run).

    Examples
    --------
    >>> import io
    >>> s = io.StringIO()
    >>> p = LineProgress(total=20, desc="work", unit="img", stream=s)
    >>> for _ in range(20):
    ...     p.update()
    >>> p.close()
    >>> len(s.getvalue().splitlines())
    10
    """

    def __init__(self, total: int, desc: str = "", unit: str = "it", every_fraction: float = 0.1,
                 every_seconds: float = 30.0, stream=None, initial: int = 0):
        self.total, self.desc, self.unit = int(total), desc, unit
        self.n = self._n0 = int(initial)
        self._step = max(1, math.ceil(every_fraction * self.total))
        self._every_seconds = every_seconds
        self._stream = stream if stream is not None else sys.stderr
        self._t0 = self._last_t = time.monotonic()
        self._last_n = self.n
        self._postfix = ""

    def update(self, n: int = 1) -> None:
        """Count ``n`` more items; print a line when 10 % or 30 s have passed."""
        self.n += n
        now = time.monotonic()
        if self.n - self._last_n >= self._step or now - self._last_t >= self._every_seconds:
            self._print(now)

    def set_postfix(self, **values) -> None:
        """Values shown at the end of the next line (losses, say)."""
        self._postfix = ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in values.items())

    def close(self) -> None:
        """Print the last line, unless the last update already did."""
        if self.n != self._last_n:
            self._print(time.monotonic())

    def _print(self, now: float) -> None:
        elapsed = now - self._t0
        rate = (self.n - self._n0) / elapsed if elapsed > 0 else 0.0
        pct = f" ({self.n / self.total:.0%})" if self.total else ""
        tail = f", {self._postfix}" if self._postfix else ""
        print(f"{self.desc}: {self.n}/{self.total} {self.unit}{pct}, {elapsed:.0f} s, {rate:.3g} {self.unit}/s{tail}",
              file=self._stream, flush=True)
        self._last_n, self._last_t = self.n, now


def progress(total: int, desc: str, unit: str = "it", enabled: bool = True, stream=None):
    """A progress counter with ``update(n)``, ``set_postfix(**kw)`` and ``close()``.

    Parameters
    ----------
    total : int
    desc, unit : str
    enabled : bool
        False gives a counter that prints nothing (tests, worker processes).
    stream : file-like, optional
        Default ``sys.stderr``; a bar is drawn only when it is a terminal.

    Returns
    -------
    counter : tqdm.tqdm or LineProgress

    Examples
    --------
    >>> bar = progress(3, "work", enabled=False)
    >>> bar.update(3); bar.close()
    """
    stream = stream if stream is not None else sys.stderr
    if enabled and not _is_terminal(stream):
        return LineProgress(total, desc, unit, stream=stream)
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, disable=not enabled, file=stream)


def _is_terminal(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


def track(items, desc: str, unit: str = "it", enabled: bool = True):
    """Iterate over a sized collection with :func:`progress` counting each item.

    Examples
    --------
    >>> [x for x in track([1, 2], "work", enabled=False)]
    [1, 2]
    """
    bar = progress(len(items), desc, unit, enabled)
    try:
        for item in items:
            yield item
            bar.update()
    finally:
        bar.close()
