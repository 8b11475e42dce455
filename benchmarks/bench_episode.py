"""Episode cost: build time, wall time per episode, real-time factor, memory.

    nice python -m benchmarks.bench_episode [--episodes 50] [--leak 500] [--compare 40]

Prints the diagram build time, the median / p90 wall time per episode over random points of
ParameterGrid.paper() (random seeds), the real-time factor (simulated / wall time), the
outcome mix, the peak RSS, and the RSS growth over ``--leak`` further episodes (after a
warm-up of 20). Single process, single thread: one core.

``--compare N`` (default 40) also measures before against after in the same run: a second
runner with the simulator settings before the speed work (``bench_fidelity.BASELINE``: the
whole free approach simulated, success only at 10 mm, penetration every 5th step) and the
default runner, interleaved episode by episode, on the successful tilted insertion of the
paper study's chosen set (x = -0.588 mm, theta = 28.64 deg, phi = 0; 10 seeds) and on N random
grid points; wall and CPU time.
"""

from __future__ import annotations

import argparse
import resource
import time
from collections import Counter

import numpy as np

from pih_drake.params import ParameterGrid


def rss_mb() -> float:
    """Current resident set size (MB) from /proc/self/statm."""
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * resource.getpagesize() / 2**20


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--leak", type=int, default=500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--compare", type=int, default=40)
    a = ap.parse_args()

    rss0 = rss_mb()
    t0 = time.perf_counter()
    from pih_drake.sim.runner import EpisodeRunner

    runner = EpisodeRunner()
    build = time.perf_counter() - t0
    print(f"build (import + diagram): {build:.2f} s (diagram only {runner.build_time_s:.2f} s)")
    print(f"RSS before import {rss0:.0f} MB, after build {rss_mb():.0f} MB")

    grid = ParameterGrid.paper()
    rng = np.random.default_rng(a.seed)
    idx = rng.integers(0, len(grid), a.episodes)
    seeds = rng.integers(0, 2**31 - 1, a.episodes)
    walls, sims, reasons = [], [], Counter()
    fit_rows = []  # (free sim s, contact sim s, 1) -> wall s
    for i, s in zip(idx, seeds):
        r = runner.run(grid.params(int(i)), int(s))
        walls.append(r.wall_time_s)
        sims.append(r.sim_time_s)
        reasons[r.reason] += 1
        fit_rows.append((r.sim_time_s - r.contact_time_s, r.contact_time_s, 1.0, r.wall_time_s))
    walls, sims = np.array(walls), np.array(sims)
    print(
        f"{a.episodes} episodes at random grid points: wall median {np.median(walls):.3f} s, "
        f"p90 {np.percentile(walls, 90):.3f} s, max {walls.max():.3f} s; "
        f"simulated median {np.median(sims):.2f} s; real-time factor "
        f"{sims.sum() / walls.sum():.2f} (simulated s per wall s)"
    )
    print(f"outcomes: {dict(reasons)}")

    # the straight insertion (all contact on success), for reference
    from pih_drake.params import ActionParams

    rs = [runner.run(ActionParams(0.0, 0.0, 0.0), s) for s in range(10)]
    w = [r.wall_time_s for r in rs]
    print(f"straight insertion x=0 theta=0 phi=0, 10 seeds: wall median {np.median(w):.3f} s")
    fit_rows += [
        (r.sim_time_s - r.contact_time_s, r.contact_time_s, 1.0, r.wall_time_s) for r in rs
    ]
    A = np.array(fit_rows)
    coef, *_ = np.linalg.lstsq(A[:, :3], A[:, 3], rcond=None)
    print(
        f"wall-time model over those {len(A)} episodes (least squares): "
        f"{coef[0]:.3f} s per simulated s of free motion, {coef[1]:.3f} s per simulated s "
        f"in contact, {coef[2] * 1e3:.0f} ms per episode fixed (planning, IK, reset)"
    )

    if a.compare:
        compare(runner, grid, a.compare, a.seed)

    if a.leak:
        for k in range(20):
            runner.run(grid.params(int(rng.integers(len(grid)))), k)
        before = rss_mb()
        t1 = time.perf_counter()
        for _ in range(a.leak):
            runner.run(grid.params(int(rng.integers(len(grid)))), int(rng.integers(2**31 - 1)))
        after = rss_mb()
        print(
            f"RSS over {a.leak} more episodes: {before:.1f} -> {after:.1f} MB "
            f"(growth {after - before:+.1f} MB) in {time.perf_counter() - t1:.0f} s"
        )
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak RSS {peak:.0f} MB")


def compare(after, grid, n: int, seed: int) -> None:
    """Before/after, interleaved in this process: wall and CPU time per episode."""
    from benchmarks.bench_fidelity import BASELINE, build_runner
    from pih_drake.params import ActionParams

    before = build_runner(BASELINE)
    rng = np.random.default_rng(seed + 1)
    tilted = [(ActionParams(-0.5882352941176472, 28.636363636363637, 0.0), s) for s in range(10)]
    rand = [
        (grid.params(int(i)), int(s))
        for i, s in zip(rng.integers(0, len(grid), n), rng.integers(0, 2**31 - 1, n))
    ]
    for name, jobs in (
        ("successful tilted insertion (10 seeds)", tilted),
        (f"{n} random grid points", rand),
    ):
        t = {"before": ([], []), "after": ([], [])}
        same = 0
        done = []  # the after runner's results
        for p, s in jobs:
            out = {}
            for label, r in (("before", before), ("after", after)):
                c0 = time.process_time()
                res = r.run(p, s)
                t[label][0].append(res.wall_time_s)
                t[label][1].append(time.process_time() - c0)
                out[label] = res.success
                if label == "after":
                    done.append(res)
            same += out["before"] == out["after"]
        (wb, cb), (wa, ca) = t["before"], t["after"]
        print(
            f"{name}: wall median before {np.median(wb):.3f} s, after {np.median(wa):.3f} s "
            f"({np.sum(wb) / np.sum(wa):.2f}x in total); CPU median before {np.median(cb):.3f} s,"
            f" after {np.median(ca):.3f} s ({np.sum(cb) / np.sum(ca):.2f}x); same outcome "
            f"{same}/{len(jobs)}"
        )
        dt = after.time_step_s
        span = np.array([(r.start_time_s, r.sim_time_s) for r in done])
        steps = np.array([(r.sim_time_s - r.start_time_s) / dt for r in done])
        contact = np.array([r.contact_time_s / dt for r in done])
        print(
            f"  after: simulated from {span[:, 0].min():.3f}-{span[:, 0].max():.3f} s to "
            f"{span[:, 1].min():.3f}-{span[:, 1].max():.3f} s of the path, "
            f"{steps.min():.0f}-{steps.max():.0f} plant steps, {contact.min():.0f}-"
            f"{contact.max():.0f} of them with contact force"
        )


if __name__ == "__main__":
    main()
