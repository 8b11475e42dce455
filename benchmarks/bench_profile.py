"""Where an episode's time goes: the shares of Drake's step (geometry, solve, the rest), the
per-step monitor, planning and reset.

    nice python -m benchmarks.bench_profile [--successes 12] [--failures 24] [--rate 250]
        [--nominal]

Runs a study-like mix of episodes in one process, built once: ``--successes`` seeds at the
paper study's best set at the defaults (x = -0.59 mm, theta = 28.6 deg, phi = 0: 129 of 130
in docs/runs/real-cell), and ``--failures`` random points of ``ParameterGrid.paper()`` with
random seeds (mostly failures). ``--nominal`` runs them on the fixed model (the weld, nothing
drawn).
The process is sampled by py-spy with ``--native`` (``pip install py-spy``; on PATH or
``--py-spy``), which sees into Drake's C++; each sample is filed by the first matching frame
from the root (``classify``). Without py-spy, Python's cProfile gives the coarse shares only
(step, monitor, planning, other; Drake's step is then one call). The build of the diagram
and the imports are left out of the shares.

Printed: the episode count and outcome mix, CPU per episode, and the shares in per cent of
the samples, for the successes and the failures separately and together.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np

#: The paper study's best set at the defaults (docs/runs/real-cell, grid index 1830).
CHOSEN = (-0.5882352941176472, 28.636363636363637, 0.0)

#: Samples of the process's start (imports, the diagram's build, once per worker): left out.
BUILD = ("EpisodeRunner.__init__", "_find_and_load", "jobs (")
#: Python parts, found anywhere in the stack (the monitor calls into Drake: that time is the
#: monitor's).
PYTHON_PARTS = (
    ("monitor", ("EpisodeMonitor.",)),
    ("planning", ("EpisodeRunner._plan ", "plan_insertion", "joint_path (", "_start_time")),
)
#: The parts of Drake's step (under ``Simulator::AdvanceTo``), in priority order: the first
#: one any frame of the sample names (geometry and the solver never call each other; both are
#: called from the SAP driver's problem assembly).
STEP_PARTS = (
    (
        "step: hydroelastic geometry",
        ("CalcGeometryContactData", "ComputeContactSurface", "geometry::internal"),
    ),
    ("step: SAP solve", ("SapSolver<", "SapModel<")),
    ("step: dynamics", ("MultibodyTree<", "CalcReactionForces", "ArticulatedBody")),
    ("step: assembly", ("SapDriver<", "DiscreteUpdateManager<", "SapContactProblem<")),
)


def classify(frames: list[str]) -> str:
    """The category of one sample, ``frames`` from the root to the leaf ("" for the build)."""
    if any(k in f for f in frames for k in BUILD):
        return ""
    for name, keys in PYTHON_PARTS:
        if any(k in f for f in frames for k in keys):
            return name
    if any("AdvanceTo" in f for f in frames):
        for name, keys in STEP_PARTS:
            if any(k in f for f in frames for k in keys):
                return name
        return "step: other (events, caches, state copies)"
    if any("EpisodeRunner._advance" in f for f in frames):
        return "reset"
    return "other (results, the episode loop, garbage collection)"


def shares(counts: Counter) -> dict[str, float]:
    """Per cent of the samples per category."""
    n = sum(counts.values())
    return {k: 100.0 * v / n for k, v in counts.most_common()} if n else {}


def jobs(n_success: int, n_fail: int, seed: int) -> list[tuple[str, tuple, int]]:
    """``(kind, params, seed)``: successes at the best set, then random grid points."""
    from pih_drake.params import ParameterGrid

    grid = ParameterGrid.paper()
    rng = np.random.default_rng(seed)
    out = [("success", (*CHOSEN, 10.0), 1_000_000 + k) for k in range(n_success)]
    for i, s in zip(rng.integers(0, len(grid), n_fail), rng.integers(0, 2**31 - 1, n_fail)):
        p = grid.params(int(i))
        out.append(("random", (p.x_mm, p.theta_deg, p.phi_deg, p.y_mm), int(s)))
    return out


def run_episodes(todo: list, rows_json: Path | None, nominal: bool = False) -> list[dict]:
    """Run the episodes in this process, built once; their outcomes and CPU times (also
    written to ``rows_json`` when given, for the parent of a profiled child)."""
    import dataclasses

    from pih_drake.cell.scenario import load_scenario
    from pih_drake.params import ActionParams
    from pih_drake.sim.runner import EpisodeRunner, load_sim_settings
    from pih_drake.sim.settings import fixed_model

    scenario, settings = load_scenario(), load_sim_settings()
    if nominal:
        scenario, settings = fixed_model(scenario, settings)
    # no wall-time limit: a busy machine (or the sampler) must not cut one
    runner = EpisodeRunner(scenario, dataclasses.replace(settings, max_wall_s=3600))
    out = []
    for kind, p, s in todo:
        c0 = time.process_time()
        r = runner.run(ActionParams(*p), s)
        out.append(
            dict(kind=kind, reason=r.reason, success=r.success, cpu_s=time.process_time() - c0)
        )
    if rows_json is not None:
        rows_json.write_text(json.dumps(out))
    return out


def child(args) -> None:
    """The profiled process (``--child``): the episodes of one kind."""
    todo = [j for j in jobs(args.successes, args.failures, args.seed) if j[0] == args.kind]
    run_episodes(todo, Path(args.marks), args.nominal)


def read_raw(path: Path) -> Counter:
    """Samples by category from py-spy's raw (collapsed) output: ``a;b;c count`` lines."""
    counts: Counter = Counter()
    for line in path.read_text().splitlines():
        stack, _, n = line.rpartition(" ")
        if stack and n.isdigit():
            kind = classify(stack.split(";"))
            if kind:
                counts[kind] += int(n)
    return counts


def with_py_spy(py_spy: str, args) -> dict[str, Counter]:
    """Profile each kind of episode in its own process under py-spy; samples by category."""
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for kind in ("success", "random"):
            raw, marks = Path(tmp) / f"{kind}.txt", Path(tmp) / f"{kind}.json"
            cmd = [
                py_spy,
                "record",
                "--native",
                "--format",
                "raw",
                "--rate",
                str(args.rate),
                "-o",
                str(raw),
                "--",
                sys.executable,
                "-m",
                "benchmarks.bench_profile",
                "--child",
                "--kind",
                kind,
                "--marks",
                str(marks),
                *("--successes", str(args.successes), "--failures", str(args.failures)),
                *("--seed", str(args.seed)),
                *(("--nominal",) if args.nominal else ()),
            ]
            subprocess.run(cmd, check=True, capture_output=True, env=dict(os.environ))
            out[kind] = (read_raw(raw), json.loads(marks.read_text()))
    return out


def with_cprofile(args) -> dict[str, tuple[Counter, list]]:
    """The coarse shares from cProfile's cumulative times (no view into Drake)."""
    out = {}
    for kind in ("success", "random"):
        todo = [j for j in jobs(args.successes, args.failures, args.seed) if j[0] == kind]
        prof = cProfile.Profile()
        prof.enable()
        rows = run_episodes(todo, None, args.nominal)
        prof.disable()
        st = pstats.Stats(prof)
        cum: Counter = Counter()
        for (file, _, func), (_, _, _, ct, _) in st.stats.items():
            tag = f"{func} ({file})"
            if "AdvanceTo" in func:
                cum["step"] = max(cum["step"], ct)
            elif "__call__" in func and "monitor.py" in file:
                cum["monitor"] = max(cum["monitor"], ct)
            elif func in ("plan_insertion", "joint_path", "_start_time") and "pih_drake" in tag:
                cum["planning"] += ct
        total = sum(r["cpu_s"] for r in rows)
        # the monitor runs inside AdvanceTo: the step's own share is the rest of it
        cum["step"] -= cum["monitor"]
        cum["other"] = max(0.0, total - sum(cum.values()))
        out[kind] = (Counter({k: int(v * 1e6) for k, v in cum.items()}), rows)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--successes", type=int, default=12)
    ap.add_argument("--failures", type=int, default=24)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rate", type=int, default=250, help="py-spy samples per second")
    ap.add_argument("--py-spy", default=shutil.which("py-spy"), help="py-spy executable")
    ap.add_argument("--cprofile", action="store_true", help="use cProfile even with py-spy")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--kind", help=argparse.SUPPRESS)
    ap.add_argument("--marks", help=argparse.SUPPRESS)
    ap.add_argument(
        "--nominal", action="store_true", help="the fixed model (the weld, nothing drawn)"
    )
    a = ap.parse_args()
    if a.child:
        return child(a)
    tool = "cProfile" if a.cprofile or not a.py_spy else "py-spy --native"
    res = with_cprofile(a) if tool == "cProfile" else with_py_spy(a.py_spy, a)
    print(f"profiler: {tool}")
    total: Counter = Counter()
    for kind, (counts, rows) in res.items():
        total += counts
        cpu = np.array([r["cpu_s"] for r in rows])
        mix = dict(Counter(r["reason"] for r in rows))
        label = "episodes at the best set" if kind == "success" else "random grid points"
        print(
            f"{len(rows)} {label}: CPU per episode mean {cpu.mean():.3f} s, median "
            f"{np.median(cpu):.3f} s; outcomes {mix}"
        )
        for name, pc in shares(counts).items():
            print(f"  {pc:5.1f} %  {name}")
    print("all episodes together (samples pooled):")
    for name, pc in shares(total).items():
        print(f"  {pc:5.1f} %  {name}")


if __name__ == "__main__":
    main()
