"""How many of a run's episodes are decisive, and what the reference's physics says of them.

Reads a committed run's sample logs (default docs/runs/paper), picks the episodes that
``pih_drake.sim.decisive`` would simulate again (an excessive-force failure, or a success whose
peak came within ``--band`` of the force limit), and runs each on the run's model (its grasp
and its unknowns: the weld and nothing drawn for a run from before them) at today's default
physics and at the reference's (0.5 ms, the 0.25 mm hint), on ``--workers`` processes. It prints the
share of the run's episodes touched, how many change outcome, and the CPU of the second
simulations against the whole run's logged CPU::

    nice python -m benchmarks.bench_decisive                 # the paper study, band 0.1
    nice python -m benchmarks.bench_decisive --band 0.2 --run docs/runs/paper-method

Results are appended to benchmarks/results/decisive_RUN.jsonl (resumable: a killed run goes
on where it stopped).
"""

from __future__ import annotations

import argparse
import gzip
import json
import multiprocessing as mp
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"

_RUNNERS: dict = {}


def logged_rows(run: Path) -> list[dict]:
    """The episodes of a run's learn and resample logs (``.jsonl`` or ``.jsonl.gz``)."""
    rows = []
    for stage in ("learn", "resample"):
        for name in (f"{stage}.jsonl", f"{stage}.jsonl.gz"):
            f = run / name
            if f.is_file():
                raw = f.read_bytes()
                text = gzip.decompress(raw) if name.endswith(".gz") else raw
                for line in text.decode().splitlines():
                    d = json.loads(line)
                    if "reason" in d:
                        rows.append(dict(d, stage=stage))
    return rows


def decisive_rows(rows: list[dict], limit_N: float, band: float) -> list[dict]:
    """The rows ``pih_drake.sim.decisive.is_decisive`` picks, from their logged outcome."""
    out = []
    for r in rows:
        peak = (r.get("diag") or {}).get("peak_force_N", 0.0) or 0.0
        if r["reason"] == "excessive_force" or (r["success"] and peak >= (1 - band) * limit_N):
            out.append(r)
    return out


def _init(grasp: str, uncertainty) -> None:
    """The worker's runners on the run's model: its grasp and its unknowns."""
    import dataclasses

    from pih_drake.cell.scenario import study_scenario
    from pih_drake.sim.decisive import reference_scenario
    from pih_drake.sim.runner import EpisodeRunner
    from pih_drake.sim.settings import load_sim_settings

    st = dataclasses.replace(load_sim_settings(), uncertainty=uncertainty)
    sc = study_scenario(None, grasp)
    _RUNNERS["default"] = EpisodeRunner(sc, st)
    _RUNNERS["reference"] = EpisodeRunner(reference_scenario(sc, st.decisive), st)


def _episode(row: dict) -> dict:
    from pih_drake.params import ActionParams
    from pih_drake.sim.perturbation import (
        DEFAULT_RULE,
        SIGMA_MM,
        sample_perturbation,
        truncation_mm,
    )

    p = ActionParams(row["x_mm"], row["theta_deg"], row["phi_deg"], row["y_mm"])
    pert = sample_perturbation(row["seed"], SIGMA_MM, truncation_mm(DEFAULT_RULE, SIGMA_MM))
    out = {"stage": row["stage"], "sample": row["sample"], "seed": row["seed"]}
    out["logged"] = {"success": row["success"], "reason": row["reason"]}
    for name, runner in _RUNNERS.items():
        c0 = time.process_time()
        r = runner.run(p, seed=row["seed"], perturbation=pert)
        out[name] = {
            "success": bool(r.success),
            "reason": r.reason,
            "peak_force_N": r.peak_force_N,
            "cpu_s": time.process_time() - c0,
        }
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", type=Path, default=HERE.parent / "docs" / "runs" / "paper")
    ap.add_argument("--band", type=float, default=0.1, help="band share of the force limit")
    ap.add_argument("--limit", type=float, default=150.0, help="the run's force limit, N")
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args(argv)
    if not 0.0 <= a.band <= 1.0:
        ap.error(f"--band must be in [0, 1], got {a.band}")
    rows = logged_rows(a.run)
    if not rows:
        ap.error(f"--run: no sample log in {a.run}")
    picked = decisive_rows(rows, a.limit, a.band)
    log = RESULTS / f"decisive_{a.run.name}.jsonl"
    RESULTS.mkdir(parents=True, exist_ok=True)
    done = {}
    if log.exists():
        for line in log.read_text().splitlines():
            try:
                d = json.loads(line)
            except json.JSONDecodeError:
                continue  # a line cut by a kill
            done[(d["stage"], d["sample"])] = d
    todo = [r for r in picked if (r["stage"], r["sample"]) not in done]
    print(f"{a.run.name}: {len(picked)} of {len(rows)} episodes decisive at band {a.band:g}")
    if todo:
        ctx = mp.get_context("spawn")
        from pih_drake.study.rundir import RunDir

        sim = RunDir.open(a.run)[1].simulator  # the run's model (a run before it: the weld)
        model = (sim.grasp, sim.uncertainty)
        with ProcessPoolExecutor(a.workers, ctx, _init, model) as pool, log.open("a") as f:
            for d in pool.map(_episode, todo):
                f.write(json.dumps(d) + "\n")
                f.flush()
                done[(d["stage"], d["sample"])] = d
    res = [done[(r["stage"], r["sample"])] for r in picked]
    same_logged = sum(d["default"]["success"] == d["logged"]["success"] for d in res)
    flips = [d for d in res if d["default"]["success"] != d["reference"]["success"]]
    gained = sum(d["reference"]["success"] for d in flips)
    run_cpu = sum((r.get("diag") or {}).get("cpu_s", 0.0) or 0.0 for r in rows)
    ref_cpu = sum(d["reference"]["cpu_s"] for d in res)
    def_cpu = sum(d["default"]["cpu_s"] for d in res)
    print(f"  today's default repeats the logged outcome on {same_logged} of {len(res)}")
    print(
        f"  the reference changes {len(flips)} of {len(res)} outcomes: {gained} failures become"
        f" successes, {len(flips) - gained} successes failures"
    )
    for d in flips:
        print(
            f"    {d['stage']} sample {d['sample']}: {d['default']['reason']}"
            f" ({d['default']['peak_force_N']:.1f} N) -> {d['reference']['reason']}"
            f" ({d['reference']['peak_force_N']:.1f} N)"
        )
    share = ref_cpu / run_cpu if run_cpu else float("nan")
    print(
        f"  the second simulations cost {ref_cpu:.1f} s CPU ({ref_cpu / max(len(res), 1):.2f} s"
        f" each, {ref_cpu / max(def_cpu, 1e-9):.2f}x the default's), {100 * share:.1f} % of the"
        f" run's logged {run_cpu:.0f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
