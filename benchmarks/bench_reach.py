"""Whole-grid reachability of the default cell, with the figures it rests on.

Plans every point of ParameterGrid.paper(), maps it to the arm (``--arm``, default the UR5)
and solves the joint path on the default IK branch at 125 Hz (and optionally 500 Hz), then prints the time taken, the
largest joint speed per joint (against the limit), the joint ranges used, the path
durations and the IK throughput. Run from the repository root:

    python benchmarks/bench_reach.py [--rate 125] [--profile trapezoid] [--arm ur5]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from pih_drake.cell.kinematics import ARM_NAMES, fk, ik, ik_branch, load_arm
from pih_drake.cell.scenario import load_scenario
from pih_drake.params import ParameterGrid
from pih_drake.trajectory.movements import default_timing, joint_path, plan_insertion


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rate", type=float, default=125.0)
    ap.add_argument("--profile", default="trapezoid", choices=("trapezoid", "quintic"))
    ap.add_argument("--arm", default="ur5", choices=ARM_NAMES)
    args = ap.parse_args()
    sc = dataclasses.replace(load_scenario(), arm=args.arm)
    kin, grid = load_arm(args.arm), ParameterGrid.paper()
    timing = dataclasses.replace(default_timing(), profile=args.profile)

    t0 = time.perf_counter()
    qd_max = np.zeros(6)
    q_lo, q_hi = np.full(6, np.inf), np.full(6, -np.inf)
    durations, contact, samples = [], [], 0
    for i in range(len(grid)):
        path = plan_insertion(grid.params(i), sc, timing)
        jp = joint_path(path, sc, rate_hz=args.rate, kin=kin)
        qd_max = np.maximum(qd_max, jp.qd_max)
        q_lo, q_hi = np.minimum(q_lo, jp.q.min(0)), np.maximum(q_hi, jp.q.max(0))
        durations.append(path.duration)
        contact.append(path.duration - path.segment_times[1])
        samples += len(jp.times)
    wall = time.perf_counter() - t0
    durations, contact = np.array(durations), np.array(contact)

    print(
        f"{kin.model}: grid points: {len(grid)}, all reachable on branch 0, {samples} joint samples "
        f"at {args.rate:g} Hz, profile {args.profile}"
    )
    print(
        f"wall time (plan + map + IK + checks): {wall:.2f} s ({wall / len(grid) * 1e3:.2f} ms/point)"
    )
    print(
        "max joint speed rad/s: "
        + " ".join(f"{v:.3f}" for v in qd_max)
        + f"  (limit {kin.velocity[0]:.2f}; largest fraction {np.max(qd_max / kin.velocity):.2f})"
    )
    print(
        "joint range deg: "
        + " ".join(f"[{a:.1f}, {b:.1f}]" for a, b in zip(np.degrees(q_lo), np.degrees(q_hi)))
    )
    print(
        f"path duration s: min {durations.min():.3f} mean {durations.mean():.3f} "
        f"max {durations.max():.3f}"
    )
    print(
        f"first touch -> end (movements 2 + 3) s: min {contact.min():.3f} "
        f"mean {contact.mean():.3f} max {contact.max():.3f}"
    )

    rng = np.random.default_rng(0)
    X = fk(rng.uniform(-np.pi, np.pi, (100_000, 6)))
    t0 = time.perf_counter()
    ik(X)
    t_all = time.perf_counter() - t0
    t0 = time.perf_counter()
    ik_branch(X, 0)
    t_one = time.perf_counter() - t0
    print(
        f"IK throughput: all 8 branches {len(X) / t_all / 1e3:.0f} k poses/s, "
        f"one branch {len(X) / t_one / 1e3:.0f} k poses/s"
    )


if __name__ == "__main__":
    main()
