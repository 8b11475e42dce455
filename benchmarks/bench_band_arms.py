"""Which choice makes the success region narrow: the 2 x 2 x 2 table of issue 23, item 3.

Three choices, two arms each, on a fixed sub-grid around the band of the paper map (phi = 0,
x in [-3, 1] mm, theta in [10, 30] deg, the paper grid's points there), with the committed
map's seeds (docs/runs/paper-map: study seed 0, stage ``naive``, ``episode_seed(0, "naive",
index, rep)``), the same in every arm:

- perturbation: ``paper`` (each axis truncated at one sigma, 0.35 mm: ``per_axis_sigma``) or
  ``today`` (0.49 mm per axis: ``per_axis_mm``);
- force stop: ``150N`` (the default protective stop) or ``none`` (a cap at 300 N, so that
  nothing is forced through the edge);
- contact: ``today`` (the default margins at the 2 ms step) or ``margin0`` (margin 0 at 1 ms,
  the candidate new default).

Only the episodes the 150 N stop ended need running again without it: an episode whose
logged peak (window-averaged) force stayed at or below 150 N never met the stop, so at a
300 N cap it is the same episode; the others are re-simulated. Per arm the table gives the
points at 20 of 20 (every repetition a success) and the success over the sub-grid.

    python -m benchmarks.bench_band_arms                    # all 8 arms, 20 repetitions
    python -m benchmarks.bench_band_arms --every 4 --reps 5 # a thinned trial
    python -m benchmarks.bench_band_arms --report-only      # the table of what is logged

Resumable: episodes go to benchmarks/results/band_arms.jsonl, keyed by the arm's settings
and the simulator's code (as in ``bench_fidelity``).
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys

import numpy as np

from benchmarks import bench_fidelity as bf
from pih_drake.params import ParameterGrid
from pih_drake.sim.perturbation import SIGMA_MM, truncation_mm
from pih_drake.study.seeds import episode_seed

#: The sub-grid around the band (the paper grid's points inside these bounds).
PHI_DEG = 0.0
X_MM = (-3.0, 1.0)
THETA_DEG = (10.0, 30.0)
#: The committed map's study seed (docs/runs/paper-map/config.yaml).
MAP_SEED = 0
STOP_N = 150.0
CAP_N = 300.0
PERTURBATION = {
    "paper": truncation_mm("per_axis_sigma", SIGMA_MM),
    "today": truncation_mm("per_axis_mm", SIGMA_MM),
}
STOP = {"150N": STOP_N, "none": CAP_N}
CONTACT = {
    "today": {"sim": {}, "scenario": {}},
    "margin0": {"sim": {"time_step_s": 0.001}, "scenario": dict(bf.MARGIN_0)},
}
ARMS = tuple(itertools.product(PERTURBATION, STOP, CONTACT))


def arm_config(pert: str, stop: str, contact: str) -> dict:
    """The bench_fidelity configuration of one arm."""
    c = CONTACT[contact]
    return {
        "sim": {**c["sim"], "force_limit_N": STOP[stop]},
        "scenario": dict(c["scenario"]),
        "perturbation_max_mm": PERTURBATION[pert],
    }


def sub_grid(every: int = 1) -> list[tuple[int, np.ndarray]]:
    """(paper-grid index, (x, theta, phi)) of the sub-grid, every ``every``-th x and theta."""
    grid = ParameterGrid.paper()
    ax = [a.values for a in grid.axes]
    xs = [x for x in ax[0] if X_MM[0] - 1e-9 <= x <= X_MM[1] + 1e-9][::every]
    ts = [t for t in ax[1] if THETA_DEG[0] - 1e-9 <= t <= THETA_DEG[1] + 1e-9][::every]
    pts = grid.points
    out = []
    for x in xs:
        for t in ts:
            hit = np.flatnonzero(
                (abs(pts[:, 0] - x) < 1e-9)
                & (abs(pts[:, 1] - t) < 1e-9)
                & (abs(pts[:, 2] - PHI_DEG) < 1e-9)
            )
            out.append((int(hit[0]), pts[hit[0]]))
    return out


def jobs_of(points, reps: int) -> list[dict]:
    """The (parameters, seed) pairs: every point x repetition, the map's seeds."""
    return [
        dict(
            stratum=f"p{i}",
            x_mm=float(p[0]),
            theta_deg=float(p[1]),
            phi_deg=float(p[2]),
            y_mm=10.0,
            seed=episode_seed(MAP_SEED, "naive", i, rep),
        )
        for i, p in points
        for rep in range(reps)
    ]


def needs_rerun(row: dict) -> bool:
    """Whether an episode of the 150 N arm can change without the stop (its force passed it)."""
    return not row["success"] and row["peak_force_N"] > STOP_N


def table(results: dict[tuple, list[dict]], reps: int) -> list[dict]:
    """Per arm: points at ``reps`` of ``reps``, success over the sub-grid."""
    out = []
    for arm, rows in results.items():
        by: dict[str, list[bool]] = {}
        for r in rows:
            by.setdefault(r["stratum"], []).append(bool(r["success"]))
        full = [v for v in by.values() if len(v) == reps]
        out.append(
            {
                "perturbation": arm[0],
                "stop": arm[1],
                "contact": arm[2],
                "points": len(full),
                "points_all_success": sum(all(v) for v in full),
                "episodes": len(rows),
                "success": float(np.mean([r["success"] for r in rows])) if rows else float("nan"),
            }
        )
    return out


def print_table(rows: list[dict], reps: int) -> None:
    print(
        f"| perturbation | force stop | contact | points at {reps} of {reps} | success | episodes |"
    )
    print("| --- | --- | --- | --- | --- | --- |")
    for t in rows:
        print(
            f"| {t['perturbation']} | {t['stop']} | {t['contact']} | {t['points_all_success']} of"
            f" {t['points']} | {t['success']:.3f} | {t['episodes']} |"
        )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=20)
    ap.add_argument("--every", type=int, default=1, help="thin the sub-grid (a trial)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--report-only", action="store_true")
    ap.add_argument("--json", help="write the table here")
    a = ap.parse_args(argv)
    if a.reps < 1 or a.every < 1:
        raise SystemExit("--reps and --every must be >= 1")
    pairs = jobs_of(sub_grid(a.every), a.reps)
    tag = bf.code_hash()
    confs = {arm: arm_config(*arm) for arm in ARMS}
    names = {arm: "-".join(arm) + "-" + bf.conf_hash(dict(c, code=tag)) for arm, c in confs.items()}
    log = bf.RESULTS / "band_arms.jsonl"
    print(f"{len(pairs)} pairs per arm ({len(pairs) // a.reps} points x {a.reps}), log {log.name}")
    with_stop = [arm for arm in ARMS if arm[1] == "150N"]
    done = bf.read_log(log)
    if not a.report_only:  # first the arms with the stop, then the re-runs without it
        jobs = [(names[arm], p) for p in pairs for arm in with_stop]
        done.update(
            {
                (r["config"], bf.key(r)): r
                for r in bf.run_jobs(_named(confs, names), jobs, log, a.workers)
            }
        )
    results = {}
    for arm in ARMS:
        stopped = (arm[0], "150N", arm[2])
        rows = []
        for p in pairs:
            base = done.get((names[stopped], bf.key(p)))
            if base is None:
                continue
            if arm[1] == "150N" or not needs_rerun(base):
                rows.append(base)
            elif (names[arm], bf.key(p)) in done:
                rows.append(done[(names[arm], bf.key(p))])
        results[arm] = rows
    if not a.report_only:
        jobs = [
            (names[arm], p)
            for arm in ARMS
            if arm[1] == "none"
            for p in pairs
            if (names[(arm[0], "150N", arm[2])], bf.key(p)) in done
            and needs_rerun(done[(names[(arm[0], "150N", arm[2])], bf.key(p))])
        ]
        print(f"{len(jobs)} episodes the 150 N stop ended, re-run without it")
        bf.run_jobs(_named(confs, names), jobs, log, a.workers)
        return main([*(argv or sys.argv[1:]), "--report-only"])
    rows = table(results, a.reps)
    print_table(rows, a.reps)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 0


def _named(confs: dict, names: dict) -> dict:
    return {names[arm]: c for arm, c in confs.items()}


if __name__ == "__main__":
    sys.exit(main())
