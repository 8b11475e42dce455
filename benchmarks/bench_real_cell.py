"""What the real cell's physics moves: success per point with the weld, the compliant grasp,
the unknowns drawn, and one unknown at a time at the ends of its range (issue 35).

Run from the repository root (``--workers`` processes, low priority; resumable: the pairs
already in ``--log`` are kept and not run again):

    nice python -m benchmarks.bench_real_cell --log real_cell.jsonl            # all configs
    nice python -m benchmarks.bench_real_cell --log small.jsonl --episodes 20 \\
        --configs weld compliant drawn mu_lo mu_hi grasp_tilt_deg_lo grasp_tilt_deg_hi

Each configuration gets its own process (Drake leaks a plant per build). Per point it runs
episodes in seed order until a sequential test decides (``decide``: the 95 % Wilson interval
lies wholly below or wholly at or above ``--target``), but not before ``--min-episodes``
(the first seeds are the point's known failures), or until ``--episodes`` are run. A point's
seeds start with the episodes that decided it before (the leader's three wedged seeds, the
fidelity set's near-stop seeds), then 0, 1, 2, ...; every configuration runs the same
seeds. The log holds one JSON line per episode; the table on stdout gives per point and
configuration the successes, the episodes, the decision and the peak forces, and per
configuration the mean wall time of an episode.

``--region`` runs the block of ``REGION_*`` instead (36 grid points around the certified sets
and the defaults' leader), each point 10 times closed at its first failure, and prints per
configuration how many points passed all 10, the robust region's size within the block::

    nice python -m benchmarks.bench_real_cell --log region.jsonl --region

Configurations (``config_names``): ``weld`` (today's cell), ``weld_tcp`` (the weld stopped by
the TCP force estimated from the joint torques alone, at the same limit), ``compliant``
(``gripper.grasp: {}``),
``drawn`` (compliant, every unknown drawn from models/default_sim.yaml's ranges), and per
unknown ``<name>_lo`` / ``<name>_hi`` (compliant, that unknown alone fixed at the end of its
range).
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import dataclasses
import json
import multiprocessing
import sys
from pathlib import Path

import numpy as np

from pih_drake.learning.binomial import wilson_interval
from pih_drake.sim.uncertainty import UNKNOWNS, UncertaintyConfig

#: (x_mm, theta_deg, phi_deg, y_mm) and the seeds that decided it before.
POINTS = {
    # the default study's leader: 3 of its 140 re-sampling episodes stopped at 150.3-151.0 N
    # (investigations/force_step.py)
    "leader": (
        (-1.176470588235294, 28.636363636363633, 0.0, 10.0),
        (2256092403, 3812485819, 524852290),
    ),
    # benchmarks/fidelity/reference.csv rows stopped at 150.4-151.0 N
    "neighbour": ((-0.8823529411764701, 23.18181818181818, 0.0, 10.0), (900000243, 900000275)),
    "region_phi0": ((-2.6470588235294117, 17.727272727272727, 0.0, 10.0), (900000609,)),
    "region_phi11": ((-2.941176470588235, 20.454545454545453, 11.25, 10.0), (900000602,)),
    # the set docs/runs/paper certifies on the fixed model (grid index 1585)
    "certified_committed": ((-1.176470588235294, 24.545454545454543, 0.0, 10.0), ()),
    # the set the paper study certifies on the fixed model (grid index 1486)
    "certified_today": ((-1.4705882352941178, 28.636363636363633, 11.25, 10.0), ()),
    # the best set of the paper study at the defaults, not certified (grid index 1830)
    "best_defaults": ((-0.5882352941176467, 28.636363636363633, 0.0, 10.0), ()),
}


#: The block whose robust share ``--region`` measures: grid points of ParameterGrid.paper()
#: around the sets certified on the fixed model and the defaults' leader (x = -0.59 mm,
#: theta = 28.6 deg, phi = 0), by index steps of x (0.29 mm) and theta (every third, 4.1 deg).
REGION_X_STEPS = range(11, 17)  # x = -1.76 ... -0.29 mm
REGION_THETA_STEPS = (15, 18, 21)  # theta = 20.5, 24.5, 28.6 deg
REGION_PHI_STEPS = (0, 1)  # phi = 0, 11.25 deg


def region_points(
    phi_steps: tuple[int, ...] = REGION_PHI_STEPS,
) -> dict[str, tuple[tuple[float, float, float, float], tuple[int, ...]]]:
    """The ``--region`` block's points by name (``r<grid index>``), no seeds of their own;
    ``phi_steps`` picks its phi slices (grid steps: 0 is phi = 0, 1 is 11.25 deg)."""
    from pih_drake.params import ParameterGrid

    grid = ParameterGrid.paper()
    out = {}
    for i in REGION_X_STEPS:
        for j in REGION_THETA_STEPS:
            for k in phi_steps:
                index = int(grid.flat_index((i, j, k)))
                p = grid.params(index)
                out[f"r{index}"] = ((p.x_mm, p.theta_deg, p.phi_deg, p.y_mm), ())
    return out


def all_points() -> dict:
    """The named points and the region's."""
    return POINTS | region_points()


def config_names() -> list[str]:
    """Every configuration's name."""
    ends = [f"{n}_{e}" for n in UNKNOWNS for e in ("lo", "hi")]
    return ["weld", "weld_tcp", "compliant", "drawn", *ends]


def decide(successes: int, n: int, target: float) -> str:
    """``below`` / ``above`` once the 95 % Wilson interval excludes / reaches ``target``."""
    mean, half = wilson_interval(np.array([n]), np.array([successes]))
    if mean[0] + half[0] < target:
        return "below"
    if mean[0] - half[0] >= target:
        return "above"
    return ""


def point_seeds(first: tuple[int, ...], n: int) -> list[int]:
    """The point's own seeds, then 0, 1, 2, ... up to ``n`` seeds."""
    rest = [s for s in range(n + len(first)) if s not in first]
    return list(first[:n]) + rest[: max(0, n - len(first))]


def make_setup(name: str):
    """The (scenario, settings) of configuration ``name``."""
    from pih_drake.cell.scenario import load_scenario
    from pih_drake.sim.settings import fixed_model, load_sim_settings

    # the defaults: the compliant grasp, every unknown drawn; the weld rows: the fixed model
    scenario, settings = load_scenario(), load_sim_settings()
    weld, nominal = fixed_model(scenario, settings)
    if name == "weld":
        return weld, nominal
    if name == "weld_tcp":  # the robot's own stop alone, at the contact stop's limit
        limit = settings.force_limit_N
        return weld, dataclasses.replace(nominal, force_limit_N=1e6, tcp_force_limit_N=limit)
    ranges = settings.uncertainty
    if name == "compliant":
        return scenario, nominal
    if name == "drawn":
        return scenario, dataclasses.replace(
            settings, uncertainty=dataclasses.replace(ranges, mode="drawn")
        )
    unknown, end = name.rsplit("_", 1)
    if unknown not in UNKNOWNS or end not in ("lo", "hi"):
        raise ValueError(f"--configs: unknown configuration {name!r}")
    value = getattr(ranges, unknown)[0 if end == "lo" else 1]
    only = {n: ((value, value) if n == unknown else None) for n in UNKNOWNS}
    return scenario, dataclasses.replace(
        settings, uncertainty=UncertaintyConfig(mode="drawn", **only)
    )


def run_config(
    name: str,
    points: list[str],
    episodes: int,
    target: float,
    min_episodes: int,
    first_failure: bool = False,
) -> list[dict]:
    """Run one configuration's points (in a process of its own); with ``first_failure`` a
    point stops at its first failure (the region's test: all ``episodes`` or not)."""
    from pih_drake.params import ActionParams
    from pih_drake.sim.runner import EpisodeRunner

    runner = EpisodeRunner(*make_setup(name))
    rows = []
    named = all_points()
    for point in points:
        params, first = named[point]
        s = n = 0
        for seed in point_seeds(first, episodes):
            r = runner.run(ActionParams(*params), seed=seed)
            n, s = n + 1, s + int(r.success)
            rows.append(
                {
                    "config": name,
                    "point": point,
                    "seed": seed,
                    "success": r.success,
                    "reason": r.reason,
                    "peak_force_N": round(r.peak_force_N, 3),
                    "wall_time_s": round(r.wall_time_s, 3),
                    "diagnostics": r.diagnostics,
                }
            )
            if first_failure and not r.success:
                break
            if not first_failure and n >= min_episodes and decide(s, n, target):
                break
    return rows


def region_table(rows: list[dict], episodes: int) -> str:
    """Markdown table: per configuration, the block's points that passed all ``episodes``."""
    configs = list(dict.fromkeys(r["config"] for r in rows))
    phi_of = {name: point[0][2] for name, point in all_points().items()}
    out = [
        "| configuration | robust points (all episodes) | phi = 0 | phi = 11.25 | episodes"
        " | wall per episode |"
    ]
    out.append("| --- | --- | --- | --- | --- | --- |")
    for c in configs:
        sel = [r for r in rows if r["config"] == c]
        by: dict[str, list[dict]] = {}
        for r in sel:
            by.setdefault(r["point"], []).append(r)
        robust = [
            p for p, rs in by.items() if len(rs) >= episodes and all(r["success"] for r in rs)
        ]
        n0 = sum(phi_of[p] == 0.0 for p in robust)
        wall = sum(r["wall_time_s"] for r in sel) / len(sel)
        out.append(
            f"| {c} | {len(robust)} of {len(by)} | {n0} | {len(robust) - n0} | {len(sel)}"
            f" | {wall:.2f} s |"
        )
    return "\n".join(out)


def table(rows: list[dict], target: float) -> str:
    """Markdown table: per point and configuration, successes / episodes and the decision."""
    configs = list(dict.fromkeys(r["config"] for r in rows))
    points = list(dict.fromkeys(r["point"] for r in rows))
    out = ["| point | " + " | ".join(configs) + " |", "|---" * (len(configs) + 1) + "|"]
    for p in points:
        cells = []
        for c in configs:
            sel = [r for r in rows if r["config"] == c and r["point"] == p]
            s = sum(r["success"] for r in sel)
            peak = max((r["peak_force_N"] for r in sel), default=0.0)
            d = decide(s, len(sel), target) or "open"
            cells.append(f"{s}/{len(sel)} {d}, peak {peak:.0f} N")
        out.append(f"| {p} | " + " | ".join(cells) + " |")
    walls = []
    for c in configs:
        sel = [r["wall_time_s"] for r in rows if r["config"] == c]
        walls.append(f"{sum(sel) / len(sel):.2f} s")
    out.append("| wall per episode | " + " | ".join(walls) + " |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--log", required=True, help="JSON-lines file to write (one row an episode)")
    ap.add_argument("--configs", nargs="*", default=config_names(), help="default: all")
    ap.add_argument("--points", nargs="*", default=list(POINTS), choices=list(POINTS))
    ap.add_argument(
        "--region",
        action="store_true",
        help="the block of REGION_*: each point --episodes times (default 10), closed at its"
        " first failure; prints the robust points per configuration",
    )
    ap.add_argument(
        "--region-phi",
        type=int,
        nargs="+",
        default=list(REGION_PHI_STEPS),
        choices=list(REGION_PHI_STEPS),
        help="--region: the block's phi slices as grid steps (0: phi = 0, 1: 11.25 deg)",
    )
    ap.add_argument("--episodes", type=int, default=40, help="most episodes per point")
    ap.add_argument("--min-episodes", type=int, default=20, help="fewest episodes per point")
    ap.add_argument("--target", type=float, default=0.99, help="the sequential test's rate")
    ap.add_argument("--workers", type=int, default=2, help="processes, one pair each")
    args = ap.parse_args(argv)
    for c in args.configs:
        if c not in config_names():
            print(f"--configs: unknown configuration {c!r} (one of {config_names()})")
            return 2
    if not 1 <= args.episodes <= 10000 or not 0.0 < args.target < 1.0 or args.workers < 1:
        print("--episodes must be in [1, 10000], --target in (0, 1), --workers >= 1")
        return 2
    if args.region:
        args.points = list(region_points(tuple(args.region_phi)))
        if "--episodes" not in (argv if argv is not None else sys.argv):
            args.episodes = 10
    log = Path(args.log)
    rows = [r for r in logged(log) if r["config"] in args.configs and r["point"] in args.points]
    done = {(r["config"], r["point"]) for r in rows}
    jobs = [(c, p) for c in args.configs for p in args.points if (c, p) not in done]
    print(
        f"{len(done)} of {len(done) + len(jobs)} (configuration, point) pairs in {log}",
        file=sys.stderr,
    )
    ctx = multiprocessing.get_context("spawn")
    # a process per pair (Drake leaks a plant per build); a pair's rows are appended whole,
    # and with --region a configuration's
    with (
        log.open("a") as f,
        cf.ProcessPoolExecutor(args.workers, mp_context=ctx, max_tasks_per_child=1) as pool,
    ):
        # the region's many short pairs: one process per configuration (a build costs ~1 s)
        groups: dict[str, list[str]] = {}
        for c, p in jobs:
            groups.setdefault(c if args.region else f"{c}\0{p}", []).append(p)
        futures = {
            pool.submit(
                run_config,
                key.split("\0")[0],
                pts,
                args.episodes,
                args.target,
                args.min_episodes,
                args.region,
            ): key.split("\0")[0]
            for key, pts in groups.items()
        }
        for fut in cf.as_completed(futures):
            got = fut.result()
            f.write("".join(json.dumps(r) + "\n" for r in got))
            f.flush()
            rows += got
            c = futures[fut]
            print(f"{c}: {sum(r['success'] for r in got)}/{len(got)}", file=sys.stderr)
    order = {
        (c, p): i for i, (c, p) in enumerate((c, p) for c in args.configs for p in args.points)
    }
    rows.sort(key=lambda r: order[(r["config"], r["point"])])
    print(region_table(rows, args.episodes) if args.region else table(rows, args.target))
    return 0


def logged(log: Path) -> list[dict]:
    """The rows of an earlier run of this log (none if it does not exist)."""
    if not log.is_file():
        return []
    return [json.loads(line) for line in log.read_text().splitlines() if line.strip()]


if __name__ == "__main__":
    raise SystemExit(main())
