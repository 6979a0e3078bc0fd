"""Time the rectangle metric: 10,000 images x 5 ground-truth rectangles, one prediction each.

Goal (issue 2): under 1 s on a 2-core machine. Run: python benchmarks/bench_metric.py
"""

import time

import numpy as np

from pix2grasp.datasets import evaluate_rectangles
from pix2grasp.datasets.geometry import params_to_corners


def main(n_images: int = 10_000, per_image: int = 5, repeats: int = 5, seed: int = 0) -> None:
    rng = np.random.default_rng(seed)
    n = n_images * per_image
    gt = np.column_stack([rng.uniform(100, 540, n), rng.uniform(100, 380, n), rng.uniform(-np.pi / 2, np.pi / 2, n),
                          rng.uniform(10, 40, n), rng.uniform(20, 80, n)])
    gt_ids = np.repeat(np.array([f"pcd{i:05d}" for i in range(n_images)]), per_image)
    # One prediction per image: a noisy copy of one of its ground truths.
    pick = np.arange(n_images) * per_image + rng.integers(0, per_image, n_images)
    pred = gt[pick] + rng.normal(0, [8, 8, 0.4, 3, 6], (n_images, 5))
    pred_ids = gt_ids[pick]
    gt_c, pred_c = params_to_corners(gt), params_to_corners(pred)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = evaluate_rectangles(pred_c, pred_ids, np.zeros(n_images, int), gt_c, gt_ids)
        times.append(time.perf_counter() - t0)
    print(f"rectangle metric: {n_images} images x {per_image} ground truths, accuracy {result.accuracy:.3f}")
    print(f"best {min(times):.3f} s, median {np.median(times):.3f} s over {repeats} runs (goal < 1 s)")


if __name__ == "__main__":
    main()
