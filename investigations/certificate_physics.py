"""A run's certificate re-simulated at other physics: its chosen set's re-sampling episodes.

The sequential race certifies a set on its own fresh episodes (docs/study.md). This re-runs
exactly those episodes (the same parameters and seeds, so the same grasp perturbations) with a
configuration of ``benchmarks.bench_fidelity`` (default its converged reference, 0.5 ms with
the 0.25 mm hint) and prints how many still succeed: does the certificate hold when the step
and the mesh are halved? A check re-runs the first few with the simulator's defaults, which
must give the logged outcomes (the run's physics: a run of other physics is refused).

    python -m investigations.certificate_physics docs/runs/paper
    python -m investigations.certificate_physics docs/runs/paper --config m0_05ms_res05

Episodes go to benchmarks/results/certificate_<run>.jsonl (resumable, not committed).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from benchmarks.lib.fidelity_configs import (
    CONVERGED_REFERENCE,
    CONVERGENCE,
    DEFAULT_CONFIG,
    code_hash,
    logged_name,
)
from benchmarks.lib.fidelity_runs import run_jobs
from benchmarks.lib.fidelity_set import RESULTS, key, wilson_ci95


def chosen_episodes(run_dir: Path) -> tuple[dict, list[dict]]:
    """The chosen set of a run and its logged re-sampling episodes as fidelity pairs."""
    from pih_drake.sim.runner import load_sim_settings
    from pih_drake.study.config import PerturbationConfig
    from pih_drake.study.rundir import RunDir
    from pih_drake.study.summary import summarize

    run, cfg = RunDir.open(run_dir)
    sim = cfg.simulator
    # the config's side of "the defaults"; the re-run check in main is the episodes' side
    if (
        sim.backend != "drake"
        or sim.scenario is not None
        or sim.resolved_force_limit_N != load_sim_settings().force_limit_N
        or sim.perturbation.resolved() != PerturbationConfig().resolved()
    ):
        raise SystemExit(f"{run_dir}: not a run of the simulator's defaults")
    s = summarize(run, cfg)
    if s.chosen is None:
        raise SystemExit(f"{run_dir}: no chosen set")
    idx = int(s.chosen["index"])
    keys = ("x_mm", "theta_deg", "phi_deg", "y_mm")
    pairs = [
        dict(
            {k: float(r[k]) for k in keys},
            stratum="chosen",
            seed=int(r["seed"]),
            logged=bool(r["success"]),
            logged_reason=r["reason"],
        )
        for r in run.log("resample").read()
        if int(r["index"]) == idx
    ]
    return s.chosen, pairs


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--config", default=CONVERGED_REFERENCE, choices=sorted(CONVERGENCE))
    ap.add_argument("--check", type=int, default=10, help="episodes re-run at the defaults")
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args(argv)
    chosen, pairs = chosen_episodes(a.run)
    n_ok = sum(p["logged"] for p in pairs)
    print(
        f"{a.run}: chosen grid index {chosen['index']}, {n_ok} of {len(pairs)} re-sampling "
        f"episodes succeeded in the run"
    )
    from benchmarks.lib.fidelity_configs import run_model

    # the run's own model: the fixed one (the weld, nothing drawn) or the defaults'
    model = run_model(a.run)
    tag = code_hash() + ("" if model == "fixed" else f"-{model}")
    names = {n: logged_name(n, tag) for n in {DEFAULT_CONFIG, a.config}}
    jobs = [(names[DEFAULT_CONFIG], p) for p in pairs[: a.check]]
    jobs += [(names[a.config], p) for p in pairs]
    log = RESULTS / f"certificate_{a.run.resolve().name}.jsonl"
    confs = {f: dict(CONVERGENCE[n], model=model) for n, f in names.items()}
    rows = run_jobs(confs, jobs, log, a.workers)
    by = {}
    for r in rows:
        by.setdefault(r["config"], []).append(r)
    logged = {key(p): p for p in pairs}
    check = by.get(names[DEFAULT_CONFIG], [])
    same = sum(r["reason"] == logged[key(r)]["logged_reason"] for r in check)
    print(f"the defaults re-run on {len(check)} of them: {same} give the logged reason")
    if same != len(check):
        raise SystemExit("the defaults do not reproduce the run's episodes: not comparable")
    got = by[names[a.config]]
    k = sum(r["success"] for r in got)
    flips = [r for r in got if r["success"] != logged[key(r)]["logged"]]
    lo, hi = wilson_ci95(k, len(got))
    print(
        f"at {a.config}: {k} of {len(got)} succeed (Wilson 95 % [{lo:.3f}, {hi:.3f}]); "
        f"{len(flips)} differ from the run"
    )
    for r in flips:
        print(
            f"  seed {r['seed']}: {logged[key(r)]['logged_reason']} -> {r['reason']} "
            f"({r['peak_force_N']:.1f} N)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
