"""Scene throughput: images per second including labels, 640x480 (issue 3 goal: >= 5/s with 2 workers).

Run: python benchmarks/bench_scenes.py [--count 200] [--workers 2] [--camera cornell]
"""

import argparse
import tempfile
import time

from pix2grasp.generators.scenes.render import generate_scenes


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--count", type=int, default=200)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--camera", default="cornell")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        s = generate_scenes(out, args.count, seed=args.seed, camera=args.camera, workers=args.workers, progress=False)
        wall = time.perf_counter() - t0
    print(f"{args.count} scenes, camera {args.camera}, {args.workers} workers: {wall:.1f} s wall, "
          f"{args.count / wall:.2f} images/s end to end (including worker start-up and tables), "
          f"{s['images_per_second']:.2f} images/s rendering loop; re-draws {s['redraws']}")


if __name__ == "__main__":
    main()
