"""Learner benchmarks: per-iteration speed, scaling, bandwidth CV, and the paper's comparison.

Run from the repository root:

    python benchmarks/bench_learner.py            # everything
    python benchmarks/bench_learner.py --quick    # smaller comparison

Pure numpy + the analytic surrogate (pih_drake.sim.surrogate); no Drake. Figures go into the
"Learner" section of BENCHMARKS.md.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout

from pih_drake.learning import (  # noqa: E402
    EliminationLearner,
    KDERepresentation,
    NaiveSampling,
    WilsonRepresentation,
    figure4_metrics,
)
from pih_drake.learning.bandwidth import (  # noqa: E402
    select_bandwidth,
    select_bandwidth_repeated,
)
from pih_drake.params import GridAxis, ParameterGrid  # noqa: E402
from pih_drake.sim.surrogate import SurrogateSimulator, full_points  # noqa: E402

SUR = SurrogateSimulator()


def drive(learner, iters, seed, pts):
    """Ask/tell ``iters`` times against the surrogate; perturbations from ``seed``."""
    uv = SUR.sample_perturbation(np.random.default_rng(seed), iters)
    for it in range(iters):
        i = learner.ask()
        learner.tell(i, bool(SUR.success(pts[i : i + 1], uv[it, :1], uv[it, 1:])[0]))


def time_iterations(learner, iters, seed, pts):
    """Wall time of each ask+tell (the simulator call is outside the timed span)."""
    uv = SUR.sample_perturbation(np.random.default_rng(seed), iters)
    dt = np.empty(iters)
    for it in range(iters):
        t0 = time.perf_counter()
        i = learner.ask()
        t1 = time.perf_counter()
        o = bool(SUR.success(pts[i : i + 1], uv[it, :1], uv[it, 1:])[0])
        t2 = time.perf_counter()
        learner.tell(i, o)
        t3 = time.perf_counter()
        dt[it] = (t1 - t0) + (t3 - t2)
    return dt * 1e3


def bench_paper_grid(n_prefill=3000, iters=2000):
    g = ParameterGrid.paper()
    pts = full_points(g)
    print(f"== ask+tell at G = {len(g)} after {n_prefill} outcomes (learner run on the surrogate)")
    for name, rep in [
        ("KDE (paper interval)", KDERepresentation()),
        ("KDE (wilson interval)", KDERepresentation(interval="wilson")),
        ("Wilson", WilsonRepresentation()),
    ]:
        learner = EliminationLearner(g, rep, rng=np.random.default_rng(0))
        drive(learner, n_prefill, 1, pts)
        dt = time_iterations(learner, iters, 2, pts)
        print(
            f"  {name:22s} median {np.median(dt):.3f} ms  p90 {np.percentile(dt, 90):.3f} ms"
            f"  ({iters} iterations)"
        )


def scaling_grid(total):
    """A 4-parameter grid of about ``total`` points (x, theta, phi, y)."""
    shapes = {10**5: (50, 40, 10, 5), 10**6: (100, 50, 20, 10)}
    nx, nt, nph, ny = shapes[total]
    return ParameterGrid(
        (
            GridAxis("x_mm", -5, 5, nx),
            GridAxis("theta_deg", 0, 30, nt),
            GridAxis("phi_deg", 0, 45, nph),
            GridAxis("y_mm", 5, 20, ny),
        ),
        fixed={},
    )


def bench_scaling(iters=100):
    for total in (10**5, 10**6):
        g = scaling_grid(total)
        pts = full_points(g)
        rep = KDERepresentation(bandwidth=(0.20, 0.93, 8.18, 2.0))
        learner = EliminationLearner(g, rep, rng=np.random.default_rng(0))
        rng = np.random.default_rng(1)
        idx = rng.integers(0, len(g), 3000)
        uv = SUR.sample_perturbation(rng, idx.size)
        rep.fit(idx, SUR.success(pts[idx], uv[:, 0], uv[:, 1]))
        dt = time_iterations(learner, iters, 2, pts)
        print(
            f"== ask+tell at G = {len(g)} {g.shape} (KDE, 3000 outcomes prefilled):"
            f" median {np.median(dt):.2f} ms  p90 {np.percentile(dt, 90):.2f} ms"
        )


def bench_cv():
    g = ParameterGrid.paper()
    sim = SUR.grid_simulator(g)
    rng = np.random.default_rng(0)
    idx = rng.integers(0, len(g), 5000)
    out = np.array([sim(int(i), 10_000 + k) for k, i in enumerate(idx)])
    t0 = time.perf_counter()
    res = select_bandwidth(g, idx, out)
    t1 = time.perf_counter()
    print(
        f"== bandwidth CV, coordinate descent on 5000 uniform grid samples: {t1 - t0:.2f} s,"
        f" {res.evaluations} CV evaluations, {res.sweeps} sweeps,"
        f" h = ({', '.join(f'{v:.3f}' for v in res.bandwidth)}), CV = {res.cv:.4f}"
    )
    t0 = time.perf_counter()
    rep = select_bandwidth_repeated(g, sim, repetitions=5, samples=5000, seed=0)
    t1 = time.perf_counter()
    runs = "; ".join("(" + ", ".join(f"{v:.2f}" for v in r.bandwidth) + ")" for r in rep.runs)
    print(
        f"== the paper's procedure (5 x 5000 samples, simulated + minimised): {t1 - t0:.2f} s,"
        f" mean h = ({', '.join(f'{v:.3f}' for v in rep.bandwidth)})  [paper: (0.20, 0.93, 8.18)]"
    )
    print(f"   runs: {runs}")


def fmt(v, budget):
    return f"{v}" if v is not None else f"> {budget}"


def bench_comparison(seeds, budget_kde, budget_ws, budget_naive, plot=None):
    g = ParameterGrid.paper()
    pts = full_points(g)
    truth = SUR.true_probability_on_grid(g)
    print(
        "== the paper's comparison on the surrogate (iterations to 80 % / 90 % rolling success"
        " over the last 150, and to < 2000 candidates)"
    )
    print("   paper: KDE 633 / 1610 / 722; Wilson 11668 / 12773 / > 20000")
    print(
        f"   surrogate: mean true success over the grid {truth.mean():.3f};"
        f" {np.mean(truth >= 0.99) * 100:.1f} % of points >= 0.99"
    )
    histories = {}
    for seed in seeds:
        for name, make, budget in [
            ("KDE", lambda s: EliminationLearner(g, KDERepresentation(), rng=s), budget_kde),
            (
                "KDE-wilson-interval",
                lambda s: EliminationLearner(g, KDERepresentation(interval="wilson"), rng=s),
                budget_kde,
            ),
            ("Wilson", lambda s: EliminationLearner(g, WilsonRepresentation(), rng=s), budget_ws),
            ("naive", lambda s: NaiveSampling(g, rng=s), budget_naive),
        ]:
            learner = make(seed)
            t0 = time.perf_counter()
            drive(learner, budget, 1000 + seed, pts)
            wall = time.perf_counter() - t0
            m = figure4_metrics(learner.history)
            if hasattr(learner, "best"):
                best = learner.best(10)
                best_txt = (
                    f"best[0] true {truth[best[0]]:.4f}, best10 true min {truth[best].min():.3f}"
                )
            else:
                best_txt = ""
            cand = learner.candidates().size
            if seed == seeds[0]:
                histories[name] = learner.history
            print(
                f"   seed {seed} {name:20s} 80%: {fmt(m['to_80'], budget):>7s}"
                f"  90%: {fmt(m['to_90'], budget):>7s}  <2000: {fmt(m['to_lt_2000'], budget):>7s}"
                f"  candidates at {budget}: {cand:5d}  {best_txt}  ({wall:.1f} s)"
            )
    if plot:
        plot_figure4(histories, plot)


def plot_figure4(histories, path):
    """The paper's Figure 4 for the first seed: candidates left and rolling success."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [n for n in ("Wilson", "KDE", "KDE-wilson-interval") if n in histories]
    fig, axes = plt.subplots(len(names), 1, figsize=(8, 2.6 * len(names)))
    for ax, name in zip(np.atleast_1d(axes), names):
        h = histories[name]
        it = np.arange(1, len(h) + 1)
        ax.plot(it, h.n_candidates, color="tab:blue", label="points in consideration")
        ax.set_ylabel("candidates", color="tab:blue")
        ax.set_ylim(0, 4100)
        ax2 = ax.twinx()
        ax2.plot(it, 100 * h.rolling_success(150), color="tab:red", lw=0.8)
        ax2.set_ylabel("success, last 150 [%]", color="tab:red")
        ax2.set_ylim(0, 100)
        ax.set_title(f"{name} (surrogate)")
        ax.set_xlabel("iteration")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"   Figure 4 written to {path}")


def bench_batched(seeds, budget=3000, workers=(4, 8)):
    """KDE learner driven by ask(n)/tell(arrays), as n parallel workers would."""
    g = ParameterGrid.paper()
    pts = full_points(g)
    truth = SUR.true_probability_on_grid(g)
    print("== KDE with n parallel workers (ask(n), tell arrays); budget", budget)
    for n in workers:
        for seed in seeds:
            learner = EliminationLearner(g, KDERepresentation(), rng=seed)
            uv = SUR.sample_perturbation(np.random.default_rng(1000 + seed), budget + n)
            it = 0
            while it < budget:
                idx = learner.ask(n)
                learner.tell(idx, SUR.success(pts[idx], uv[it : it + n, 0], uv[it : it + n, 1]))
                it += n
            m = figure4_metrics(learner.history)
            print(
                f"   n = {n:2d} seed {seed}  80%: {fmt(m['to_80'], budget):>6s}"
                f"  90%: {fmt(m['to_90'], budget):>6s}  <2000: {fmt(m['to_lt_2000'], budget):>6s}"
                f"  best10 true min {truth[learner.best(10)].min():.3f}"
            )


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one seed, smaller budgets")
    ap.add_argument("--plot", metavar="PNG", help="also draw the paper's Figure 4 (first seed)")
    args = ap.parse_args()
    bench_paper_grid()
    bench_scaling()
    bench_cv()
    if args.quick:
        bench_comparison([0], 3000, 20000, 8050, plot=args.plot)
        bench_batched([0])
    else:
        bench_comparison([0, 1, 2], 3000, 20000, 20000, plot=args.plot)
        bench_batched([0, 1, 2])


if __name__ == "__main__":
    main()
