"""Batch-aware selection for parallel workers: does it save simulations?

Rounds of ``ask(B)`` -> B simulations -> ``tell`` (B parallel workers) with the plain
``EliminationLearner`` (weighted draw without replacement from one estimate) and with
``BatchAwareLearner`` (fantasised outcomes between picks), against the sequential
learner (B = 1). Same landscapes, seeds, budgets and metric (simulations until the
top recommendation's true success is >= 0.99 and stays so) as compare_learners.

    nice python -m benchmarks.compare_batch [--batch 8] [--seeds 10]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from benchmarks.compare_learners import BUDGETS, sims_to_target
from benchmarks.lib.landscapes import LANDSCAPES
from pih_drake.learning import PAPER_BANDWIDTH, EliminationLearner, KDERepresentation
from pih_drake.learning.batch import BatchAwareLearner
from pih_drake.learning.wilson_kde import WilsonKDERepresentation

REPS = {
    "KDE (paper)": lambda: KDERepresentation(PAPER_BANDWIDTH),
    "Wilson-KDE": lambda: WilsonKDERepresentation(PAPER_BANDWIDTH),
}


def run(land, rep, cls, batch, seed, budget, every):
    learner = cls(land.grid, rep, rng=np.random.default_rng(seed))
    base = 1_000_003 * seed
    t, checks, truth = 0, [], []
    while t < budget:
        idx = [int(learner.ask())] if batch == 1 else learner.ask(batch).tolist()
        outs = [land.simulate(i, base + t + k) for k, i in enumerate(idx)]
        learner.tell(idx, outs)
        t += len(idx)
        if t % every == 0 or t >= budget:
            checks.append(t)
            truth.append(float(land.truth[learner.best(k=1)[0]]))
    return sims_to_target(checks, truth)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--seeds", type=int, default=10)
    args = ap.parse_args(argv)
    b = args.batch
    every = 3 * b
    print("| landscape | representation | selection | reached | sims to >= 0.99, median (IQR) |")
    print("| --- | --- | --- | --- | --- |")
    for lname, cls_l in LANDSCAPES.items():
        land = cls_l()
        budget = BUDGETS[lname]
        for rname, rep in REPS.items():
            for label, cls, bb in (
                ("sequential", EliminationLearner, 1),
                (f"plain ask({b})", EliminationLearner, b),
                (f"batch-aware ask({b})", BatchAwareLearner, b),
            ):
                t0 = time.perf_counter()
                hits = [run(land, rep(), cls, bb, s, budget, every) for s in range(args.seeds)]
                c = np.array([h if h is not None else budget for h in hits], float)
                reached = sum(h is not None for h in hits)
                q = np.percentile(c, [25, 50, 75])
                mark = "" if 2 * reached > len(hits) else ">"
                print(
                    f"| {lname} | {rname} | {label} | {reached}/{len(hits)} | "
                    f"{mark}{q[1]:.0f} ({q[0]:.0f}-{q[2]:.0f}) |  [{time.perf_counter() - t0:.0f} s]",
                    flush=True,
                )


if __name__ == "__main__":
    main()
