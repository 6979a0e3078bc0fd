"""Inverse-kinematics benchmark on the Baxter left arm (issue 6 protocol).

1,000 targets = FK of configurations drawn uniformly inside the joint limits (paper and URDF
intersected), fixed seed; every solver starts from Baxter's neutral pose; success = position
error < 1 mm and rotation error < 0.5 deg and inside the limits, all measured with pix2grasp's
DH forward kinematics. Compared side by side: pix2grasp's batched N-R, the same N-R without
restarts (plain clamped N-R from neutral), roboticstoolbox-python's C++ ``ik_LM`` with restarts
(when installed: ``pip install roboticstoolbox-python``), and pybullet's
``calculateInverseKinematics`` with clamping and restarts.

Run: python benchmarks/bench_ik.py [--targets 1000] [--seed 0]
"""

import argparse
import time

import numpy as np

from pix2grasp.robot_check.ik import inverse_kinematics, pose_error
from pix2grasp.robot_check.kinematics import BAXTER_LEFT, GRIPPER_TOOL_LENGTH, NEUTRAL, forward_kinematics

ARM = BAXTER_LEFT


def judge(q, T):
    G = pose_error(T, forward_kinematics(q, ARM))
    pos, rot = np.linalg.norm(G[:, :3], axis=1), np.linalg.norm(G[:, 3:], axis=1)
    return (pos < 1e-3) & (rot < np.radians(0.5)) & ARM.within_limits(q)


def report(name, q, T, seconds, iterations):
    ok = judge(q, T)
    print(f"{name:44s} success {ok.mean():7.2%}   median iterations {np.median(iterations):5.1f}   "
          f"{len(T) / seconds:9.0f} solves/s")


def bench_pix2grasp(T):
    inverse_kinematics(T[:2])  # build the seed table once, as a long-running batch would
    for name, kw in (("pix2grasp N-R, batched (default)", {}),
                     ("pix2grasp N-R, no restarts (from neutral)", {"restarts": 0, "polish_iter": 0})):
        t0 = time.perf_counter()
        r = inverse_kinematics(T, **kw)
        report(name, r.q, T, time.perf_counter() - t0, r.iterations)
    from pix2grasp.robot_check import ik

    ik._SEED_TABLES.clear()  # a fresh process pays for the seed table once
    t0 = time.perf_counter()
    r = inverse_kinematics(T)
    report("pix2grasp N-R, cold start (builds seed table)", r.q, T, time.perf_counter() - t0, r.iterations)


def bench_rtb(T):
    try:
        import roboticstoolbox as rtb
        from roboticstoolbox import ET
    except ImportError:
        print("roboticstoolbox-python not installed: pip install roboticstoolbox-python")
        return
    ets = ET.tx(0)  # modified DH: Rx(alpha) tx(a) Rz(theta + offset) tz(d) per joint
    for i in range(ARM.n):
        if ARM.alpha[i]:
            ets *= ET.Rx(ARM.alpha[i])
        if ARM.a[i]:
            ets *= ET.tx(ARM.a[i])
        if ARM.offset[i]:
            ets *= ET.Rz(ARM.offset[i])
        ets *= ET.Rz(qlim=ARM.limits[i])
        if ARM.d[i]:
            ets *= ET.tz(ARM.d[i])
    ets *= ET.tz(ARM.tool)
    robot = rtb.Robot(ets)
    q = np.zeros((len(T), 7))
    its = np.zeros(len(T))
    t0 = time.perf_counter()
    for i in range(len(T)):
        sol = robot.ik_LM(T[i], q0=NEUTRAL, ilimit=30, slimit=100, tol=1e-10, joint_limits=True)
        q[i], its[i] = sol.q, sol.iterations
    report("roboticstoolbox ik_LM (C++, restarts)", q, T, time.perf_counter() - t0, its)


def bench_pybullet(T, restarts=10, seed=0):
    from pix2grasp.robot_check.simulator import BaxterSim

    sim = BaxterSim()
    p = sim._p
    lo, hi = ARM.limits[:, 0], ARM.limits[:, 1]
    W = sim.T_world_dh0
    # pybullet solves for left_gripper: move each target from L6 to the gripper tip along z7.
    Tg = T.copy()
    Tg[:, :3, 3] += Tg[:, :3, 2] * (GRIPPER_TOOL_LENGTH - ARM.tool)
    Tw = W @ Tg
    rng = np.random.default_rng(seed)
    movable = [j for j in range(p.getNumJoints(sim.robot)) if p.getJointInfo(sim.robot, j)[2] != p.JOINT_FIXED]
    arm_cols = [movable.index(j) for j in sim.arm_joints]
    from scipy.spatial.transform import Rotation

    q = np.zeros((len(T), 7))
    t0 = time.perf_counter()
    for i in range(len(T)):
        quat = Rotation.from_matrix(Tw[i, :3, :3]).as_quat()
        start = NEUTRAL
        for r in range(restarts + 1):
            sim.set_joints(start)
            sol = p.calculateInverseKinematics(sim.robot, sim.gripper_link, Tw[i, :3, 3].tolist(), quat.tolist(),
                                               maxNumIterations=100, residualThreshold=1e-6)
            q[i] = np.clip(np.array(sol)[arm_cols], lo, hi)
            if judge(q[i:i + 1], T[i:i + 1])[0]:
                break
            start = rng.uniform(lo, hi)
    report(f"pybullet calculateInverseKinematics (clamp, {restarts} restarts)", q, T,
           time.perf_counter() - t0, np.full(len(T), np.nan))
    sim.close()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--targets", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--skip-pybullet", action="store_true")
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    q_true = rng.uniform(ARM.limits[:, 0], ARM.limits[:, 1], (args.targets, 7))
    T = forward_kinematics(q_true, ARM)
    print(f"{args.targets} targets, seed {args.seed}, start from neutral, success = 1 mm / 0.5 deg / in limits")
    bench_pix2grasp(T)
    bench_rtb(T)
    if not args.skip_pybullet:
        bench_pybullet(T)


if __name__ == "__main__":
    main()
