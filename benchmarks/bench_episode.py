"""Episode cost: build time, wall time per episode, real-time factor, memory.

    nice python -m benchmarks.bench_episode [--episodes 50] [--leak 500] [--compare 40]
    nice python -m benchmarks.bench_episode --against DIR [--against-random 40] [--nominal]

Prints the diagram build time, the median / p90 wall time per episode over random points of
ParameterGrid.paper() (random seeds), the real-time factor (simulated / wall time), the
outcome mix, the peak RSS, and the RSS growth over ``--leak`` further episodes (after a
warm-up of 20). Single process, single thread: one core.

``--compare N`` (default 40) also measures before against after in the same run: a second
runner with the simulator settings before the speed work (``BASELINE`` of
benchmarks/lib/fidelity_configs.py: the whole free approach simulated, success only at 10 mm,
penetration every 5th step) and the default runner, interleaved episode by episode, on the
successful tilted insertion of the paper study's chosen set (x = -0.588 mm, theta = 28.64 deg,
phi = 0; 10 seeds) and on N random grid points; wall and CPU time.

``--nominal`` runs this tree on the fixed model (the weld, nothing drawn): the defaults of
every checkout from before the real-cell defaults, so ``--against`` such a checkout
compares like with like in one command.

``--against DIR`` compares this tree's code with another checkout of the project (e.g.
``git worktree add ../old <commit>``) and does nothing else. This process runs as the
workers of this tree do (it starts itself again on jemalloc when the machine has it,
``pih_drake.sim.allocator``), the other checkout on the system allocator;
``PIH_DRAKE_ALLOCATOR=system`` runs both on it. Then a worker process runs the
other checkout's ``EpisodeRunner`` (``PYTHONPATH=DIR``), episode by episode interleaved with
this process's runner, on the tilted success (10 seeds), gross misses (x = +-5 mm, 5 seeds
each) and ``--against-random`` random grid points with random seeds. Every field of
``EpisodeResult`` but the wall time must be equal (NaN equal to NaN): the count of equal
results is printed, with the first differences, beside the count with the same outcome
(success and reason); a field only one side has is named, not compared. Then wall and CPU
time per episode, their ratio, and CPU time per simulated plant step, of both.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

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
    ap.add_argument("--against", type=Path, help="another checkout to compare results with")
    ap.add_argument("--against-random", type=int, default=40)
    ap.add_argument(
        "--nominal",
        action="store_true",
        help="run this tree on the fixed model (the weld, nothing drawn), the defaults before"
        " the real cell's: --against a checkout from before them compares like with like",
    )
    ap.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.serve:
        return serve()
    if a.against is not None:
        return against(a.against, a.against_random, a.seed, a.nominal)

    rss0 = rss_mb()
    t0 = time.perf_counter()

    runner = make_runner(a.nominal)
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
    from benchmarks.lib.fidelity_configs import BASELINE, build_runner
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


def serve() -> None:
    """Worker of ``--against``: run ``[x, theta, phi, y, seed]`` lines from stdin.

    Answers each with the result's dict and its CPU time, one JSON line (NaN as NaN).
    """
    import pih_drake
    from pih_drake.params import ActionParams
    from pih_drake.sim.runner import EpisodeRunner

    runner = EpisodeRunner()
    spent = _time_monitor()
    maps = Path("/proc/self/maps")
    jemalloc = maps.is_file() and "libjemalloc" in maps.read_text()
    print(
        json.dumps(
            {
                "package": str(Path(pih_drake.__file__).parent),
                "allocator": "jemalloc" if jemalloc else "system",
            }
        ),
        flush=True,
    )
    for line in sys.stdin:
        *p, seed = json.loads(line)
        c0, m0 = time.process_time(), spent[0]
        r = runner.run(ActionParams(*p), int(seed))
        d = r.to_dict() | {"cpu_s": time.process_time() - c0, "monitor_s": spent[0] - m0}
        print(json.dumps(d), flush=True)


def _time_monitor() -> list[float]:
    """Wrap the per-step monitor's ``__call__`` to sum its CPU time (in a one-item list).

    The monitor is ``pih_drake.sim.monitor.EpisodeMonitor``, or ``_Monitor`` in
    ``pih_drake.sim.runner`` before the runner was split.
    """
    import importlib.util

    if importlib.util.find_spec("pih_drake.sim.monitor") is not None:
        from pih_drake.sim.monitor import EpisodeMonitor as cls
    else:
        from pih_drake.sim.runner import _Monitor as cls
    spent, base = [0.0], cls.__call__

    def timed(self, context):
        c0 = time.process_time()
        try:
            return base(self, context)
        finally:
            spent[0] += time.process_time() - c0

    cls.__call__ = timed
    return spent


def _same(a: dict, b: dict) -> str:
    """The first key of both whose values differ (the measured times aside), or "".

    A field only one side has (a diagnostic added since) is not compared: ``against``
    names those fields.
    """
    for k in sorted((set(a) & set(b)) - {"wall_time_s", "cpu_s", "monitor_s"}):
        x, y = a[k], b[k]
        nan = isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y)
        if x != y and not nan:
            return f"{k}: {x!r} against {y!r}"
    return ""


def make_runner(nominal: bool):
    """This tree's ``EpisodeRunner``: the defaults, or the fixed model when ``nominal``."""
    from pih_drake.cell.scenario import load_scenario
    from pih_drake.sim.runner import EpisodeRunner
    from pih_drake.sim.settings import fixed_model, load_sim_settings

    if not nominal:
        return EpisodeRunner()
    return EpisodeRunner(*fixed_model(load_scenario(), load_sim_settings()))


def against(other: Path, n_random: int, seed: int, nominal: bool = False) -> None:
    """Results and cost of this tree's runner against another checkout's, interleaved."""
    from pih_drake.params import ActionParams
    from pih_drake.sim import allocator

    # this tree as its workers run (on jemalloc when installed), the other as it ran
    allocator.reexec_with_allocator()
    env = dict(os.environ, PYTHONPATH=str(other.resolve()))
    if env.pop("_PIH_DRAKE_REEXEC", None):
        env.pop("LD_PRELOAD", None)
    worker = subprocess.Popen(
        [sys.executable, str(Path(__file__).resolve()), "--serve"],
        cwd=other,
        env=env,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    before = json.loads(worker.stdout.readline())
    print(
        f"before: {before['package']} ({before.get('allocator', 'system')} allocator); after: "
        f"this tree ({allocator.loaded_allocator()} allocator"
        + ("; the fixed model: --nominal" if nominal else "")
        + ")"
    )
    runner = make_runner(nominal)
    spent = _time_monitor()
    grid = ParameterGrid.paper()
    rng = np.random.default_rng(seed + 2)
    tilted = (-0.5882352941176472, 28.636363636363637, 0.0, 10.0)
    jobs = [(*tilted, s) for s in range(10)]
    jobs += [(x, 0.0, 0.0, 10.0, s) for x in (5.0, -5.0) for s in range(5)]
    for i, s in zip(rng.integers(0, len(grid), n_random), rng.integers(0, 2**31 - 1, n_random)):
        p = grid.params(int(i))
        jobs.append((p.x_mm, p.theta_deg, p.phi_deg, p.y_mm, int(s)))
    rows, diffs, reasons, same_outcome, only = [], [], Counter(), 0, set()
    dt = runner.time_step_s
    for job in jobs:
        worker.stdin.write(json.dumps(job) + "\n")
        worker.stdin.flush()
        c0, m0 = time.process_time(), spent[0]
        r = runner.run(ActionParams(*job[:4]), job[4])
        after = r.to_dict() | {"cpu_s": time.process_time() - c0, "monitor_s": spent[0] - m0}
        before = json.loads(worker.stdout.readline())
        why = _same(before, after)
        only |= set(before) ^ set(after)
        same_outcome += (before["success"], before["reason"]) == (r.success, r.reason)
        if why:
            diffs.append(f"{job}: {why}")
        reasons[r.reason] += 1
        steps = max(1.0, (r.sim_time_s - r.start_time_s) / dt)
        # each side's own steps: an earlier stop simulates fewer of them
        steps_before = max(1.0, (before["sim_time_s"] - before.get("start_time_s", 0.0)) / dt)
        rows.append(
            (
                before["wall_time_s"],
                after["wall_time_s"],
                before["cpu_s"],
                after["cpu_s"],
                before["monitor_s"],
                after["monitor_s"],
                steps_before,
                steps,
            )
        )
    worker.stdin.close()
    worker.wait()
    A = np.array(rows)
    print(
        f"{len(jobs) - len(diffs)}/{len(jobs)} results equal in every field but the wall time; "
        f"{same_outcome}/{len(jobs)} with the same outcome (success and reason)"
    )
    if only:
        print(f"fields only one side has (not compared): {', '.join(sorted(only))}")
    print(f"outcomes: {dict(reasons)}")
    for d in diffs[:5]:
        print(f"  differs: {d}")
    print(
        f"wall per episode median before {np.median(A[:, 0]):.4f} s, after "
        f"{np.median(A[:, 1]):.4f} s ({A[:, 0].sum() / A[:, 1].sum():.3f}x in total); CPU "
        f"median before {np.median(A[:, 2]):.4f} s, after {np.median(A[:, 3]):.4f} s "
        f"({A[:, 2].sum() / A[:, 3].sum():.3f}x)"
    )
    print(
        f"CPU per episode, in total: before {A[:, 2].mean():.4f} s, after {A[:, 3].mean():.4f} s: "
        f"ratio before / after {A[:, 2].sum() / A[:, 3].sum():.3f}"
    )
    sb, sa = A[:, 6].sum(), A[:, 7].sum()
    print(
        f"CPU per simulated plant step, in total: before {A[:, 2].sum() / sb * 1e6:.1f} us, "
        f"after {A[:, 3].sum() / sa * 1e6:.1f} us; of it in the per-step monitor: before "
        f"{A[:, 4].sum() / sb * 1e6:.2f} us, after {A[:, 5].sum() / sa * 1e6:.2f} us "
        f"({int(sb)} steps before, {int(sa)} after)"
    )


if __name__ == "__main__":
    main()
