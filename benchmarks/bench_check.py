"""Feasibility-check speed (issue 7): labels per second for IK + resolved-rate (goal >= 1,000/s on 2 cores)
and with the pybullet replay, on labels of anukul scenes.

Run: python benchmarks/bench_check.py [--scenes 300] [--replay 50]
"""

import argparse
import tempfile
import time

import numpy as np

from pix2grasp.calibration import calibrate, simulate_observations
from pix2grasp.datasets import CornellDataset, corners_to_params
from pix2grasp.datasets.cameras import camera_setup
from pix2grasp.datasets.images import read_depth
from pix2grasp.generators.scenes.render import generate_scenes
from pix2grasp.robot_check.feasibility import GraspTargets, check_feasibility, grasp_targets


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenes", type=int, default=300)
    ap.add_argument("--replay", type=int, default=50)
    args = ap.parse_args()
    setup = camera_setup("anukul")
    cal, _ = calibrate(*simulate_observations(setup, 40, 0.001, 0), setup.intrinsics, setup.table_height)
    with tempfile.TemporaryDirectory() as d:
        generate_scenes(d, args.scenes, seed=3, camera="anukul", workers=2, progress=False)
        parts = []
        t0 = time.perf_counter()
        for s in CornellDataset(d):
            parts.append(grasp_targets(corners_to_params(s.positives), cal, read_depth(s.root / s.depth)))
        t_targets = time.perf_counter() - t0
    targets = GraspTargets(*(np.concatenate([getattr(p, f) for p in parts]) for f in
                             ("T_grasp", "T_pregrasp", "opening", "reason")))
    n = len(targets.reason)
    check_feasibility(GraspTargets(*(getattr(targets, f)[:4] for f in ("T_grasp", "T_pregrasp", "opening", "reason"))))
    t0 = time.perf_counter()
    r = check_feasibility(targets)
    dt = time.perf_counter() - t0
    print(f"{n} labels: robot poses from depth {n / t_targets:.0f} labels/s; IK + resolved-rate {n / dt:.0f} labels/s "
          f"({r.feasible.mean():.1%} feasible)")
    m = min(args.replay, n)
    sub = GraspTargets(*(getattr(targets, f)[:m] for f in ("T_grasp", "T_pregrasp", "opening", "reason")))
    t0 = time.perf_counter()
    check_feasibility(sub, replay=True, table_height=setup.table_height)
    print(f"with --replay on pybullet: {m / (time.perf_counter() - t0):.0f} labels/s")


if __name__ == "__main__":
    main()
