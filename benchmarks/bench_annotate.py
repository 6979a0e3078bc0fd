"""Annotator speed (issue 5): extraction + centroid + routing + refinement per 256 px image on one core
(goal <= 5 ms), and `annotate` images per second including the generator.

Run: python benchmarks/bench_annotate.py [--checkpoint run/best.pt --images folder]
"""

import argparse
import tempfile
import time

import numpy as np


def per_image_ms(n=200, size=256, seed=0):
    import cv2

    from pix2grasp.annotator.extraction import extract_pose
    from pix2grasp.annotator.routing import refine, route, translate_to_centroid
    from pix2grasp.datasets.geometry import params_to_corners
    from pix2grasp.datasets.objects import object_mask, object_shape
    from pix2grasp.datasets.drawing import draw_rectangles

    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(n):
        a = np.clip(228 + rng.normal(0, 3, (size, size, 3)), 0, 255).astype(np.uint8)
        c = (int(rng.integers(90, 166)), int(rng.integers(90, 166)))
        axes = (int(rng.integers(20, 50)), int(rng.integers(12, 30)))
        cv2.ellipse(a, c, axes, float(rng.uniform(0, 180)), 0, 360, tuple(int(v) for v in rng.integers(20, 160, 3)), -1)
        p = [c[0], c[1], rng.uniform(-1.5, 1.5), rng.uniform(12, 25), rng.uniform(40, 80)]
        cases.append((a, draw_rectangles(a, params_to_corners(p))))
    times = []
    for a, g in cases:
        t0 = time.perf_counter()
        e = extract_pose(g, a)
        mask = object_mask(a, point=e.params[:2] if e.ok else None)
        shape = object_shape(mask)
        if e.ok and shape is not None:
            q = translate_to_centroid(e.params, shape.centroid) if route(shape)[0] == "regular" else e.params[None]
            refine(q, "fixed", h=18, w=50)
        times.append(time.perf_counter() - t0)
    return 1000 * float(np.median(times)), 1000 * float(np.percentile(times, 90))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--checkpoint", default=None)
    ap.add_argument("--images", default=None)
    args = ap.parse_args()
    from threadpoolctl import threadpool_limits

    import cv2
    import torch

    cv2.setNumThreads(1)
    torch.set_num_threads(1)
    with threadpool_limits(1):
        med, p90 = per_image_ms()
    print(f"extraction + centroid + routing + refinement, 256 px, one core: median {med:.2f} ms, p90 {p90:.2f} ms "
          f"(goal <= 5 ms)")
    if args.checkpoint and args.images:
        from pix2grasp.annotator.annotate import annotate

        torch.set_num_threads(2)
        with tempfile.TemporaryDirectory() as out:
            t0 = time.perf_counter()
            s = annotate(args.checkpoint, args.images, out, progress=False, device="cpu")
            dt = time.perf_counter() - t0
        print(f"annotate with the generator (2 threads): {s['images']} images in {dt:.1f} s = "
              f"{s['images'] / dt:.1f} images/s")


if __name__ == "__main__":
    main()
