"""How work shares the cores: tasks over processes, and BLAS kept off torch's threads.

Scenes render and pairs are cut one image at a time, each independent of the
others, so the cores of a small machine can share them
(:func:`map_in_processes`). Workers are always spawned, never forked: a forked
child inherits pybullet clients and the thread pools of OpenMP (torch,
OpenCV), which it cannot use.

numpy and OpenCV each bring an OpenBLAS whose threads, after every call, spin
for a while waiting for the next: on 2 cores they take a core from whatever
runs next. The package's numpy work is many small arrays, which one thread does
as fast, so its tasks, training and annotation run BLAS on one thread
(:func:`blas_on_one_thread`). Measured on 2 cores, the same files and labels
either way: the demo's pairs of 400 scenes took 36-42 s in one process with
BLAS on two threads (68 s of CPU), 27 s with it on one (31 s), and 16-21 s in
two processes of one thread each (``benchmarks/bench_pairs.py``); ``annotate``
of its 60 held-out images 20-23 s (32-37 s of CPU), 14-15 s (20-21 s) with
BLAS on one thread. Its training steps, torch's convolutions, did not change
beyond the machine's noise.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable, Iterator, Sequence

from .progress import progress as progress_bar

__all__ = ["blas_on_one_thread", "map_in_processes"]

#: Read by OpenMP and OpenBLAS as a process loads them, so set before a worker starts.
_ONE_THREAD = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def blas_on_one_thread(fn: Callable) -> Callable:
    """``fn`` with the OpenBLAS libraries loaded when it is called (numpy's, OpenCV's) on one thread.

    torch's own thread pool (OpenMP) and its MKL are left as they are, and the
    libraries' threads are restored when ``fn`` returns.

    Parameters
    ----------
    fn : callable

    Returns
    -------
    callable
        ``fn``, same signature and docstring.

    Examples
    --------
    >>> from threadpoolctl import threadpool_info
    >>> @blas_on_one_thread
    ... def blas_threads():
    ...     return {i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}
    >>> blas_threads() <= {1}  # every OpenBLAS loaded runs on one thread
    True
    """
    @functools.wraps(fn)
    def on_one_thread(*args, **kwargs):
        with _one_blas_thread():
            return fn(*args, **kwargs)

    return on_one_thread


def _one_blas_thread():
    """A context in which the OpenBLAS libraries loaded so far run on one thread."""
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1, user_api="blas")


def _start_worker(initializer: Callable | None, initargs: tuple) -> None:
    """A worker's first call: OpenCV's own thread pool to one thread, then the caller's ``initializer``."""
    import cv2

    cv2.setNumThreads(1)
    if initializer is not None:
        initializer(*initargs)


def _spawn_pool(workers: int, initializer: Callable | None, initargs: tuple):
    """A pool of ``workers`` spawned processes, each started with :data:`_ONE_THREAD` in its environment."""
    import multiprocessing as mp

    saved = {key: os.environ.get(key) for key in _ONE_THREAD}
    os.environ.update(_ONE_THREAD)
    try:
        return mp.get_context("spawn").Pool(workers, initializer=_start_worker, initargs=(initializer, initargs))
    finally:  # this process keeps its own threads
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key)
            else:
                os.environ[key] = value


def map_in_processes(fn: Callable, tasks: Sequence, workers: int, desc: str, unit: str = "it", *,
                     progress: bool = True, initializer: Callable | None = None, initargs: tuple = (),
                     ordered: bool = True, chunksize: int = 4) -> Iterator:
    """Yield ``fn(task)`` for every task, computed here or in ``workers`` spawned processes.

    Parameters
    ----------
    fn : callable
        A module-level function (workers import it by name) of one task.
    tasks : sequence
        Picklable arguments, one per call.
    workers : int
        Processes, each on one thread; 1 or fewer computes every task in this
        process, in order, with BLAS on one thread (:func:`blas_on_one_thread`).
        Spawned workers import the script that started them: one that calls
        this with ``workers`` > 1 must do so under ``if __name__ == "__main__":``.
    desc, unit : str
        The progress bar's name and what one task is.
    progress : bool
        Show the bar (:func:`~pix2grasp.datasets.progress.progress`).
    initializer : callable, optional
        Called with ``initargs`` once in each process that computes tasks
        (this one too where ``workers`` is 1), before its first task.
    ordered : bool
        Yield the results in the order of ``tasks``; else as they finish.
    chunksize : int
        Tasks handed to a worker at once.

    Returns
    -------
    results : iterator
        ``fn``'s results, one per task.

    Examples
    --------
    >>> list(map_in_processes(abs, [-2, 3, -1], workers=1, desc="abs", progress=False))
    [2, 3, 1]
    """
    if not tasks:
        return
    bar = progress_bar(len(tasks), desc, unit, enabled=progress)
    try:
        if workers <= 1 or len(tasks) <= 1:
            if initializer is not None:
                initializer(*initargs)
            with _one_blas_thread():
                for task in tasks:
                    yield fn(task)
                    bar.update()
            return
        with _spawn_pool(min(workers, len(tasks)), initializer, initargs) as pool:
            run = pool.imap if ordered else pool.imap_unordered
            for result in run(fn, tasks, chunksize=chunksize):
                yield result
                bar.update()
    finally:
        bar.close()
