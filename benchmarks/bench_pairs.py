"""Pairs throughput: `make_pairs` of synthetic scenes in one process and in several, and whether they agree.

The pairs must be the same files for any number of workers; this prints the wall and CPU seconds of each and
fails if any file or the manifest differs.

Run: python benchmarks/bench_pairs.py [--scenes 200] [--workers 2] [--camera anukul]
"""

import argparse
import filecmp
import resource
import tempfile
import time
from pathlib import Path

import pyarrow.parquet as pq

from pix2grasp.datasets.problems import Problems
from pix2grasp.generators.pix2pix.pairs import make_pairs
from pix2grasp.generators.scenes.render import generate_scenes


def cpu_seconds() -> float:
    """CPU seconds of this process and of its finished children, user and system."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def differing_files(a: Path, b: Path) -> list[str]:
    """Files under ``a`` and ``b`` (relative paths) that one lacks or whose bytes differ; the manifest compared
    by content (its metadata names no folder of its own)."""
    names = {p.relative_to(a) for p in a.rglob("*.png")} | {p.relative_to(b) for p in b.rglob("*.png")}
    bad = [str(n) for n in sorted(names) if not ((a / n).is_file() and (b / n).is_file()
                                                  and filecmp.cmp(a / n, b / n, shallow=False))]
    one, two = pq.read_table(a / "pairs.parquet"), pq.read_table(b / "pairs.parquet")
    if not (one.equals(two) and one.schema.metadata == two.schema.metadata):
        bad.append("pairs.parquet")
    return bad


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenes", type=int, default=200)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--camera", default="anukul")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        generate_scenes(tmp / "scenes", args.scenes, seed=0, camera=args.camera, workers=2, progress=False)
        outs = {}
        for workers in sorted({1, args.workers}):
            outs[workers] = tmp / f"pairs_{workers}"
            wall, cpu = time.perf_counter(), cpu_seconds()
            s = make_pairs(tmp / "scenes", outs[workers], size=128, crop="object", crop_size=160, split="object",
                           val_fraction=0.15, test_fraction=0.15, problems=Problems(echo=None), progress=False,
                           workers=workers)
            wall, cpu = time.perf_counter() - wall, cpu_seconds() - cpu
            print(f"{s['images']} {args.camera} scenes -> {sum(s['pairs'].values())} pairs, {workers} worker(s): "
                  f"{wall:.1f} s wall, {cpu:.1f} s CPU, {s['images'] / wall:.1f} images/s")
        bad = differing_files(outs[1], outs[args.workers]) if args.workers != 1 else []
        print(f"{args.workers} workers against 1: " + (f"{len(bad)} files differ, e.g. {bad[:3]}" if bad
                                                         else "the same files and manifest"))
        if bad:
            raise SystemExit(1)


if __name__ == "__main__":
    main()
