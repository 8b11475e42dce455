"""Side-by-side comparison of learners on analytic landscapes with known truth.

Every learner runs through the same ask/tell loop with the same episode seeds (common
random numbers: episode ``t`` of run ``seed`` uses simulation seed ``1_000_003 * seed +
t`` whatever the learner asks). Per run it records, at checkpoints every ``--every``
simulations (every 5 for the first 200), the true success of the learner's top
recommendation, and the outcomes
(for the rolling success over the last 150). Metrics per learner over the seeds:

- sims_to_099: the first checkpoint from which the recommendation's true success is
  >= 0.99 at every later checkpoint up to the budget (not reached: censored);
- rolling success over the last 150 simulations at the end of the budget;
- true success of the final recommendation;
- the learner's own wall time (ask + tell + recommend, simulator excluded), ms/sim.

Run from the repository root (single core, low priority):

    nice python -m benchmarks.compare_learners            # the table
    nice python -m benchmarks.compare_learners --quick    # smoke run

Writes benchmarks/results/compare_learners.json, docs/compare_<landscape>.png and prints
the markdown table of BENCHMARKS.md.
"""

from __future__ import annotations

import os

# one BLAS thread: the machine is shared, and threaded OpenBLAS made the GP peer 30x slower
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from benchmarks.lib.landscapes import LANDSCAPES
from benchmarks.lib.peers import (
    ElimPeer,
    GPCPeer,
    NaivePeer,
    ThompsonPeer,
    TopTwoThompsonPeer,
    TPEPeer,
    UniformBetaPeer,
)
from pih_drake.learning import PAPER_BANDWIDTH, KDERepresentation, WilsonRepresentation
from pih_drake.learning.adaptive import AdaptiveKDERepresentation
from pih_drake.learning.history import ROLLING_WINDOW, rolling_success
from pih_drake.learning.online_cv import OnlineCVLearner
from pih_drake.learning.wilson_kde import WilsonKDERepresentation

ROOT = Path(__file__).resolve().parents[1]
WINDOW = ROLLING_WINDOW
TARGET = 0.99
#: checkpoints every 5 simulations up to here, then every ``--every``
EARLY = 200


def _elim(name, rep_factory):
    return name, lambda grid, seed: ElimPeer(name, grid, rep_factory(), seed)


#: name -> (factory(grid, seed), budget share, seeds share): slow peers get less.
LEARNERS = {
    "KDE elim (paper)": (lambda g, s: ElimPeer("", g, KDERepresentation(PAPER_BANDWIDTH), s)),
    "Wilson elim (paper)": (lambda g, s: ElimPeer("", g, WilsonRepresentation(), s)),
    "Wilson-KDE elim": (lambda g, s: ElimPeer("", g, WilsonKDERepresentation(PAPER_BANDWIDTH), s)),
    "Wilson-KDE elim, n_eff 2^(D/2)E": (
        lambda g, s: ElimPeer(
            "", g, WilsonKDERepresentation(PAPER_BANDWIDTH, n_eff="asymptotic"), s
        )
    ),
    "adaptive Wilson-KDE elim": (
        lambda g, s: ElimPeer("", g, AdaptiveKDERepresentation(PAPER_BANDWIDTH), s)
    ),
    "adaptive Wilson-KDE elim, 0.5-1x": (
        lambda g, s: ElimPeer(
            "", g, AdaptiveKDERepresentation(PAPER_BANDWIDTH, scales=(0.5, 1.0)), s
        )
    ),
    "KDE elim + online CV bandwidth": (
        lambda g, s: ElimPeer(
            "", g, KDERepresentation(PAPER_BANDWIDTH), s, learner_cls=OnlineCVLearner
        )
    ),
    "Wilson-KDE elim + online CV bandwidth": (
        lambda g, s: ElimPeer(
            "", g, WilsonKDERepresentation(PAPER_BANDWIDTH), s, learner_cls=OnlineCVLearner
        )
    ),
    "naive sampling": (lambda g, s: NaivePeer("", g, s)),
    "uniform + Beta": (lambda g, s: UniformBetaPeer("", g, s)),
    "Thompson": (lambda g, s: ThompsonPeer("", g, s)),
    "top-two Thompson": (lambda g, s: TopTwoThompsonPeer("", g, s)),
    "Optuna TPE": (lambda g, s: TPEPeer("", g, s)),
    "GP classifier + EI": (lambda g, s: GPCPeer("", g, s)),
}
#: peers too slow for the full budget/seeds on one core: (budget, seeds) caps
SLOW = {"Optuna TPE": (1200, 10), "GP classifier + EI": (800, 5)}
#: simulation budget per landscape (what the best learners need, with margin)
BUDGETS = {"surrogate": 3000, "plateau_cliff": 4000, "narrow_best": 6000}


def run_one(landscape, factory, seed: int, budget: int, every: int) -> dict:
    """One learner, one seed: checkpoints, recommendation truth, outcomes, wall time."""
    t_learn = 0.0
    t0 = time.perf_counter()
    peer = factory(landscape.grid, seed)
    t_learn += time.perf_counter() - t0
    outcomes = np.zeros(budget, dtype=bool)
    checks, rec_truth, recs = [], [], []
    base = 1_000_003 * seed
    for t in range(budget):
        t0 = time.perf_counter()
        i = peer.ask()
        t_learn += time.perf_counter() - t0
        o = landscape.simulate(i, base + t)
        t0 = time.perf_counter()
        peer.tell(i, o)
        t_learn += time.perf_counter() - t0
        outcomes[t] = o
        if (t + 1) % (5 if t < EARLY else every) == 0 or t + 1 == budget:
            t0 = time.perf_counter()
            r = peer.recommend()
            t_learn += time.perf_counter() - t0
            checks.append(t + 1)
            recs.append(int(r))
            rec_truth.append(float(landscape.truth[r]))
    return {
        "checks": checks,
        "rec_truth": rec_truth,
        "recs": recs,
        "outcomes": outcomes.astype(int).tolist(),
        "learner_s": t_learn,
    }


def sims_to_target(checks, rec_truth, target: float = TARGET):
    """First checkpoint from which the recommendation stays >= target; None if not."""
    ok = np.asarray(rec_truth) >= target
    if not ok[-1]:
        return None
    bad = np.flatnonzero(~ok)
    return int(checks[0] if bad.size == 0 else checks[bad[-1] + 1])


def summarise(runs: list[dict], budget: int) -> dict:
    hits = [sims_to_target(r["checks"], r["rec_truth"]) for r in runs]
    reached = [h for h in hits if h is not None]
    censored = np.array([h if h is not None else budget for h in hits], dtype=float)
    final_roll = [float(rolling_success(r["outcomes"], WINDOW)[-1]) for r in runs]
    final_truth = [r["rec_truth"][-1] for r in runs]
    ms = [1e3 * r["learner_s"] / budget for r in runs]
    return {
        "seeds": len(runs),
        "budget": budget,
        "reached": len(reached),
        "sims_to_099": hits,
        "sims_to_099_median": float(np.median(censored)),
        "sims_to_099_q25": float(np.percentile(censored, 25)),
        "sims_to_099_q75": float(np.percentile(censored, 75)),
        "final_rolling_mean": float(np.mean(final_roll)),
        "final_rolling_sd": float(np.std(final_roll)),
        "final_truth_mean": float(np.mean(final_truth)),
        "final_truth_min": float(np.min(final_truth)),
        "ms_per_sim_mean": float(np.mean(ms)),
    }


def fmt_row(name: str, s: dict) -> str:
    b = s["budget"]
    med = s["sims_to_099_median"]
    cens = "" if s["reached"] * 2 > s["seeds"] else ">"
    iq = f"{s['sims_to_099_q25']:.0f}-{s['sims_to_099_q75']:.0f}"
    return (
        f"| {name} | {b} x {s['seeds']} | {s['reached']}/{s['seeds']} | {cens}{med:.0f} ({iq}) | "
        f"{s['final_rolling_mean']:.3f} ± {s['final_rolling_sd']:.3f} | "
        f"{s['final_truth_mean']:.4f} (min {s['final_truth_min']:.4f}) | "
        f"{s['ms_per_sim_mean']:.2f} |"
    )


TABLE_HEAD = (
    "| learner | budget x seeds | reached 0.99 | sims to >= 0.99, median (IQR) | "
    "rolling success, last 150 | true success of final rec. (min) | learner ms/sim |\n"
    "| --- | --- | --- | --- | --- | --- | --- |"
)


def at_budget(runs: list[dict], sims: int) -> float | None:
    """Median true success of the recommendation at checkpoint ``sims`` (None if beyond)."""
    vals = [r["rec_truth"][r["checks"].index(sims)] for r in runs if sims in r["checks"]]
    return float(np.median(vals)) if len(vals) == len(runs) else None


def equal_budget_table(all_results: dict, points=(100, 400, 800, 1200)) -> str:
    """Median true success of each learner's recommendation after the same simulations."""
    head = "| learner | " + " | ".join(f"{ln} @ {p}" for ln in all_results for p in points)
    lines = [head + " |", "| --- " * (1 + len(points) * len(all_results)) + "|"]
    names = list(next(iter(all_results.values())))
    for name in names:
        cells = []
        for res in all_results.values():
            for p in points:
                v = at_budget(res[name], p) if name in res else None
                cells.append("-" if v is None else f"{v:.3f}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot(landscape_name: str, results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a0, a1, a2) = plt.subplots(3, 1, figsize=(9, 11), sharex=True)
    for k, (name, runs) in enumerate(results.items()):
        col = (
            plt.cm.tab10(k) if k < 10 else ("black", "magenta", "lime", "saddlebrown")[(k - 10) % 4]
        )
        ls = "-" if k < 10 else "--"
        checks = np.array(runs[0]["checks"])
        truth = np.array([r["rec_truth"] for r in runs])
        a0.plot(checks, np.mean(truth >= TARGET, axis=0), color=col, ls=ls, label=name)
        a1.plot(checks, np.median(truth, axis=0), color=col, ls=ls, label=name)
        a1.fill_between(
            checks,
            np.percentile(truth, 25, axis=0),
            np.percentile(truth, 75, axis=0),
            color=col,
            alpha=0.10,
        )
        roll = np.array([rolling_success(r["outcomes"], WINDOW) for r in runs]).mean(axis=0)
        a2.plot(np.arange(1, roll.size + 1), roll, color=col, ls=ls, label=name)
    a0.set_ylabel(f"share of seeds whose\nrecommendation is >= {TARGET}")
    a0.set_ylim(-0.02, 1.02)
    a0.set_title(f"{landscape_name}: learners on the paper's 35 x 23 x 5 grid")
    a1.axhline(TARGET, color="k", lw=0.8, ls=":")
    a1.set_ylabel("true success of recommendation\n(median, IQR band)")
    a1.set_ylim(0.8, 1.005)
    a2.set_ylabel(f"rolling success, last {WINDOW}\n(mean over seeds)")
    a2.set_xlabel("simulations")
    a2.set_ylim(0.0, 1.01)
    a0.legend(fontsize=7, loc="upper left", ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--budget", type=int, default=None, help="default: BUDGETS per landscape")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--every", type=int, default=25)
    ap.add_argument("--landscapes", nargs="*", default=list(LANDSCAPES))
    ap.add_argument("--learners", nargs="*", default=list(LEARNERS))
    ap.add_argument("--quick", action="store_true", help="2 seeds, budget 600, no slow peers")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "compare_learners.json"))
    ap.add_argument("--plots", default=str(ROOT / "docs"))
    ap.add_argument(
        "--merge", action="store_true", help="re-run --learners, keep the rest from --out"
    )
    ap.add_argument("--report", action="store_true", help="only tables and plots from --out")
    args = ap.parse_args(argv)
    if args.quick:
        args.seeds, args.budget = 2, 600
        args.learners = [n for n in args.learners if n not in SLOW]
    warnings.filterwarnings("ignore")
    all_results: dict = {}
    all_summary: dict = {}
    if args.report:  # tables and plots from --out, no runs
        args.merge, args.learners = True, []
    if args.merge:  # re-run some learners, keep the others' results from --out
        old = json.loads(Path(args.out).read_text())
        all_results, all_summary = old["runs"], old["summary"]
    t_start = time.perf_counter()
    for lname in args.landscapes:
        land = LANDSCAPES[lname]()
        print(f"\n## {land.summary()}", flush=True)
        res, summ = all_results.get(lname, {}), all_summary.get(lname, {})
        for name in args.learners:
            budget, seeds = args.budget or BUDGETS.get(lname, 3000), args.seeds
            if name in SLOW:
                budget, seeds = min(budget, SLOW[name][0]), min(seeds, SLOW[name][1])
            t0 = time.perf_counter()
            runs = [run_one(land, LEARNERS[name], s, budget, args.every) for s in range(seeds)]
            res[name] = runs
            summ[name] = summarise(runs, budget)
            print(fmt_row(name, summ[name]) + f"  [{time.perf_counter() - t0:.0f} s]", flush=True)
        all_results[lname] = res
        all_summary[lname] = summ
        if args.plots:
            Path(args.plots).mkdir(parents=True, exist_ok=True)
            plot(lname, res, Path(args.plots) / f"compare_{lname}.png")
    print(f"\ntotal {time.perf_counter() - t_start:.0f} s")
    print("\n### at equal budgets (median true success of the recommendation)\n")
    print(equal_budget_table(all_results))
    for lname, summ in all_summary.items():
        print(f"\n### {lname}\n\n{TABLE_HEAD}")
        for name, s in summ.items():
            print(fmt_row(name, s))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"args": vars(args), "summary": all_summary, "runs": all_results}))


if __name__ == "__main__":
    main()
