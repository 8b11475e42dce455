"""The learner comparison on the Drake cell (the simulator problem of the comparison).

The analytic landscapes of ``compare_learners`` have a known truth; the Drake cell does
not, and an episode costs about 0.1-1.5 s instead of microseconds. So this benchmark:

- runs a few learners (``--learners``, names of ``compare_learners.LEARNERS``) for a few
  seeds at a budget that fits in under an hour on 2 cores, every run as the paper's
  sequential loop (ask one, simulate, tell), all runs interleaved over ``--workers``
  processes that each build the Drake cell once;
- uses common random numbers by grid point: the k-th visit of run seed ``s`` to grid
  point ``p`` is the episode with simulation seed ``(s * 10007 + k) * 4096 + p``, for
  every learner. Two learners of the same seed that visit the same point as often see
  the same outcomes there, which both lowers the variance of the comparison and lets the
  episodes be shared (each distinct episode runs once);
- measures the recommendation with fresh episodes instead of a known truth: at half
  budget and at the end, each learner's single best point (``recommend()``) gets
  ``--resamples`` episodes with seeds ``10**12 + j * 4096 + p`` (shared by every run
  that recommends the same point). With n re-samples, "true success >= 0.99" cannot be
  resolved (40 of 40 successes is a Wilson interval of [0.91, 1]), so the Drake table
  reports the re-sampled success and its interval, not sims-to-0.99;
- also reports the paper's own curve: rolling success over the last 150 simulations, and
  the first simulation at which it reaches 0.8 and 0.9.

Every episode result is appended to ``--cache`` (JSONL) as it arrives, so the benchmark
can be killed and re-run: finished episodes are not simulated again, and the learners,
being seeded, replay to the same state.

Run from the repository root (2 worker processes):

    python -m benchmarks.compare_drake                  # the Drake table of BENCHMARKS.md (48 min)
    python -m benchmarks.compare_drake --quick          # smoke: 2 learners, 1 seed, 40 sims
    python -m benchmarks.compare_drake --report         # table and plot from the JSON

Writes benchmarks/results/compare_drake.json (local, not committed: ``--report`` reads it
back on the machine that ran the benchmark), docs/compare_drake.png and prints the table.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import multiprocessing as mp  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from benchmarks.compare_learners import LEARNERS, WINDOW  # noqa: E402
from pih_drake.learning.binomial import wilson_interval  # noqa: E402
from pih_drake.learning.history import first_iteration, rolling_success  # noqa: E402
from pih_drake.params import ParameterGrid  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_LEARNERS = [
    "KDE elim (paper)",
    "KDE elim + online CV bandwidth",
    "adaptive Wilson-KDE elim, 0.5-1x",
    "top-two Thompson",
    "Optuna TPE",
]
#: peers outside pih_drake get one seed (the per-point and TPE peers need thousands of
#: simulations on the analytic landscapes already; one run shows where they stand)
ONE_SEED = {"top-two Thompson", "Optuna TPE", "GP classifier + EI", "Thompson", "uniform + Beta"}
EVAL_BASE = 10**12


def learn_seed(seed: int, point: int, visit: int) -> int:
    """Simulation seed of run ``seed``'s ``visit``-th episode at grid ``point``."""
    return (seed * 10007 + visit) * 4096 + point


def eval_seed(point: int, j: int) -> int:
    """Simulation seed of the ``j``-th re-sample of ``point`` (shared by all runs)."""
    return EVAL_BASE + j * 4096 + point


def simulator_id(scenario: str | None) -> dict:
    """What the episodes depend on besides (parameters, seed) and the simulator code: the
    scenario file and the model files (content hashes). Delete the cache after changing
    ``pih_drake.sim.runner`` or ``pih_drake.trajectory.movements``."""
    import hashlib

    from pih_drake.cell.scenario import DEFAULT_SCENARIO, MODELS_DIR

    path = Path(scenario) if scenario else Path(DEFAULT_SCENARIO)
    models = hashlib.sha256()
    for f in sorted(MODELS_DIR.rglob("*")):
        if f.is_file():
            models.update(f.relative_to(MODELS_DIR).as_posix().encode() + f.read_bytes())
    return {
        "scenario": path.name,
        "scenario_sha256": hashlib.sha256(path.read_bytes()).hexdigest()[:16],
        "models_sha256": models.hexdigest()[:16],
    }


# --- worker side -------------------------------------------------------------------------------
_SIM = None


def _init_worker(scenario: str | None) -> None:
    global _SIM
    from dataclasses import replace

    from pih_drake.sim.settings import load_sim_settings
    from pih_drake.study.simulators import DrakeBackend, SimSpec

    # the fixed model its figures were made on: the weld, nothing drawn
    nominal = replace(load_sim_settings().uncertainty, mode="nominal")
    _SIM = DrakeBackend(
        SimSpec(backend="drake", scenario=scenario, uncertainty=nominal, grasp="weld")
    )


def _episode(key: str, params: dict, seed: int) -> tuple[str, dict]:
    from pih_drake.study.simulators import run_task

    r = run_task(_SIM, {"sample": 0, "params": params, "seed": seed})
    return key, {"success": bool(r["success"]), "reason": r["reason"], "wall_s": r["wall_s"]}


# --- driver side -------------------------------------------------------------------------------
class Cache:
    """Episode outcomes by key, appended to a JSONL file as they arrive (kill-safe).

    The first line names the simulator the outcomes belong to (scenario file and its
    content hash); a cache of another simulator is refused rather than mixed in.
    """

    def __init__(self, path: Path, simulator: dict):
        self.path = path
        self.data: dict[str, dict] = {}
        if path.exists() and path.stat().st_size:
            lines = path.read_text().splitlines()
            head = json.loads(lines[0]).get("simulator")
            if head != simulator:
                raise SystemExit(
                    f"--cache: {path} holds episodes of simulator {head}, not {simulator};"
                    " pass another --cache"
                )
            for line in lines[1:]:
                try:
                    row = json.loads(line)
                except json.JSONDecodeError:
                    continue  # a line cut by a kill
                self.data[row["key"]] = row
        path.parent.mkdir(parents=True, exist_ok=True)
        fresh = not path.exists() or not path.stat().st_size
        self._f = open(path, "a")
        if fresh:
            self._f.write(json.dumps({"simulator": simulator}) + "\n")
            self._f.flush()

    def add(self, key: str, result: dict) -> None:
        row = {"key": key, **result}
        self.data[key] = row
        self._f.write(json.dumps(row) + "\n")
        self._f.flush()

    def close(self) -> None:
        self._f.close()


class Run:
    """One learner, one seed, advanced one episode at a time as outcomes become known."""

    def __init__(self, name: str, seed: int, grid: ParameterGrid, budget: int):
        self.name, self.seed, self.budget = name, seed, budget
        t0 = time.perf_counter()
        self.peer = LEARNERS[name](grid, seed)
        self.learner_s = time.perf_counter() - t0
        self.visits: dict[int, int] = {}
        self.indices: list[int] = []
        self.outcomes: list[bool] = []
        self.recs: dict[int, int] = {}  # simulations -> recommended point
        self.pending: tuple[int, str] | None = None

    @property
    def done(self) -> bool:
        return len(self.outcomes) >= self.budget

    def next_key(self) -> tuple[int, str]:
        t0 = time.perf_counter()
        i = int(self.peer.ask())
        self.learner_s += time.perf_counter() - t0
        k = self.visits.get(i, 0)
        self.pending = (i, f"L:{learn_seed(self.seed, i, k)}")
        return self.pending

    def tell(self, success: bool, checkpoints: set[int]) -> None:
        i, _ = self.pending
        self.pending = None
        t0 = time.perf_counter()
        self.peer.tell(i, bool(success))
        self.visits[i] = self.visits.get(i, 0) + 1
        self.indices.append(i)
        self.outcomes.append(bool(success))
        if len(self.outcomes) in checkpoints:
            self.recs[len(self.outcomes)] = int(self.peer.recommend())
        self.learner_s += time.perf_counter() - t0


def simulate_all(grid, jobs, cache: Cache, pool, on_result) -> None:
    """Run ``jobs`` ({key: (point, seed)}) not in the cache; ``on_result(key)`` per result."""
    futs = {}
    for key, (p, seed) in jobs.items():
        if key in cache.data:
            on_result(key)
            continue
        futs[pool.submit(_episode, key, grid.params(p).as_dict(), seed)] = key
    while futs:
        done, _ = wait(list(futs), return_when=FIRST_COMPLETED)
        for f in done:
            key = futs.pop(f)
            k, res = f.result()
            cache.add(k, res)
            on_result(key)


def run_learning(runs: list[Run], grid, cache: Cache, pool, checkpoints: set[int], bar) -> None:
    """Advance every run to its budget; at most one episode per run in flight."""
    inflight: dict = {}  # future -> key
    waiting: dict[str, list[Run]] = {}

    def advance(run: Run) -> None:
        while not run.done:
            p, key = run.next_key()
            if key in cache.data:
                run.tell(cache.data[key]["success"], checkpoints)
                bar.update(1)
                continue
            if key not in waiting:
                waiting[key] = []
                seed = int(key[2:])
                inflight[pool.submit(_episode, key, grid.params(p).as_dict(), seed)] = key
            waiting[key].append(run)
            return

    for r in runs:
        advance(r)
    while inflight:
        done, _ = wait(list(inflight), return_when=FIRST_COMPLETED)
        for f in done:
            inflight.pop(f)
            key, res = f.result()
            cache.add(key, res)
            for r in waiting.pop(key):
                r.tell(res["success"], checkpoints)
                bar.update(1)
                advance(r)


def summarise(runs: list[Run], cache: Cache, n_eval: int, budget: int) -> dict:
    """Per learner: re-sampled recommendation success, rolling success, learner time."""

    def rec_stats(p: int) -> dict:
        s = sum(cache.data[f"E:{eval_seed(p, j)}"]["success"] for j in range(n_eval))
        mid, hw = wilson_interval(np.array([n_eval]), np.array([s]))
        lo, hi = float(mid[0] - hw[0]), float(mid[0] + hw[0])
        return {"point": p, "successes": int(s), "n": n_eval, "lo": lo, "hi": hi}

    out: dict[str, dict] = {}
    for name in dict.fromkeys(r.name for r in runs):
        rs = [r for r in runs if r.name == name]
        roll = [rolling_success(np.array(r.outcomes), WINDOW) for r in rs]

        def first_at(level, roll=roll):  # simulation number, full windows only
            hits = [first_iteration(rr[WINDOW - 1 :], lambda v: v >= level) for rr in roll]
            return [None if h is None else h + WINDOW - 1 for h in hits]

        out[name] = {
            "seeds": [r.seed for r in rs],
            "budget": budget,
            "recs": {str(c): [rec_stats(r.recs[c]) for r in rs] for c in sorted(rs[0].recs)},
            "final_rolling": [float(rr[-1]) for rr in roll],
            "rolling_08": first_at(0.8),
            "rolling_09": first_at(0.9),
            "success_rate": [float(np.mean(r.outcomes)) for r in rs],
            "ms_per_sim": [1e3 * r.learner_s / budget for r in rs],
            # online-CV learners: (outcomes, selected bandwidth) per re-selection
            "bandwidths": [
                getattr(getattr(r.peer, "learner", None), "bandwidth_history", None) for r in rs
            ],
        }
    return out


def table(summary: dict) -> str:
    head = (
        "| learner | budget x seeds | rec. at half budget: re-sampled successes | "
        "final rec.: re-sampled successes (Wilson 95 %) | rolling success, last 150 | "
        "first sim with rolling >= 0.8 / 0.9 | success rate overall | learner ms/sim |\n"
        "| --- | --- | --- | --- | --- | --- | --- | --- |"
    )
    lines = [head]
    for name, s in summary.items():
        cks = sorted(s["recs"], key=int)
        half, final = s["recs"][cks[0]], s["recs"][cks[-1]]

        def recs(rs):
            return ", ".join(f"{r['successes']}/{r['n']}" for r in rs)

        ival = ", ".join(f"[{r['lo']:.3f}, {r['hi']:.3f}]" for r in final)
        first = ", ".join(
            f"{a if a else '-'} / {b if b else '-'}"
            for a, b in zip(s["rolling_08"], s["rolling_09"])
        )
        lines.append(
            f"| {name} | {s['budget']} x {len(s['seeds'])} | {recs(half)} @ {cks[0]} | "
            f"{recs(final)} {ival} | {', '.join(f'{v:.3f}' for v in s['final_rolling'])} | "
            f"{first} | {', '.join(f'{v:.3f}' for v in s['success_rate'])} | "
            f"{np.mean(s['ms_per_sim']):.2f} |"
        )
    return "\n".join(lines)


def plot(outcomes: dict[str, list[list[bool]]], path: Path) -> None:
    """Rolling success (full windows only) per run, one colour per learner."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 4.8))
    for k, (name, runs) in enumerate(outcomes.items()):
        for j, o in enumerate(runs):
            rr = rolling_success(np.array(o, dtype=bool), WINDOW)[WINDOW - 1 :]
            label = f"{name} ({len(runs)} seed{'s' if len(runs) > 1 else ''})" if j == 0 else None
            t = np.arange(WINDOW, WINDOW + rr.size)
            ax.plot(t, rr, color=plt.cm.tab10(k), lw=1.2, label=label)
    ax.set_xlabel("simulations (Drake episodes)")
    ax.set_ylabel(f"rolling success, last {WINDOW}")
    ax.set_ylim(0, 1.01)
    ax.set_xlim(0, None)
    ax.set_title("Learners on the Drake cell, paper grid (one line per seed)")
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def outcomes_by_learner(detail: dict) -> dict[str, list[list[bool]]]:
    """``{"name / seed": {"outcomes": ...}}`` of the JSON as ``{name: [outcomes per seed]}``."""
    out: dict[str, list[list[bool]]] = {}
    for key, run in detail.items():
        name = key.rsplit(" / ", 1)[0]
        out.setdefault(name, []).append([bool(o) for o in run["outcomes"]])
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--learners", nargs="*", default=DEFAULT_LEARNERS)
    ap.add_argument("--seeds", type=int, default=4, help="seeds of the pih_drake learners")
    ap.add_argument("--budget", type=int, default=1000)
    ap.add_argument("--resamples", type=int, default=40, help="episodes per recommendation")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--scenario", default=None, help="cell scenario YAML (default cell)")
    ap.add_argument("--quick", action="store_true", help="2 learners, 1 seed, 40 sims, 5 evals")
    ap.add_argument("--cache", help="episode cache (default benchmarks/results/...jsonl)")
    ap.add_argument("--out", help="results JSON (default benchmarks/results/...json)")
    ap.add_argument("--plot", default=str(ROOT / "docs/compare_drake.png"))
    ap.add_argument("--report", action="store_true", help="only the table and plot from --out")
    args = ap.parse_args(argv)
    stem = "compare_drake_quick" if args.quick else "compare_drake"
    results = ROOT / "benchmarks" / "results"
    args.cache = args.cache or str(results / f"{stem}_episodes.jsonl")
    args.out = args.out or str(results / f"{stem}.json")
    if args.report:
        saved = json.loads(Path(args.out).read_text())
        print(json.dumps(saved["cost"]) + "\n")
        print(table(saved["summary"]))
        if args.plot:
            plot(outcomes_by_learner(saved["runs"]), Path(args.plot))
        return
    if args.quick:
        args.learners, args.seeds, args.budget, args.resamples = DEFAULT_LEARNERS[:2], 1, 40, 5
        args.plot = ""
    for name in args.learners:
        if name not in LEARNERS:
            raise SystemExit(f"--learners: unknown learner {name!r}; known: {list(LEARNERS)}")
    warnings.filterwarnings("ignore")
    from tqdm import tqdm

    grid = ParameterGrid.paper()
    cache = Cache(Path(args.cache), simulator_id(args.scenario))
    checkpoints = {args.budget // 2, args.budget}
    runs = [
        Run(n, s, grid, args.budget)
        for n in args.learners
        for s in range(1 if n in ONE_SEED else args.seeds)
    ]
    t0 = time.perf_counter()
    n0 = len(cache.data)
    ctx = mp.get_context("spawn")  # Drake needs a clean interpreter per worker
    with ProcessPoolExecutor(args.workers, ctx, _init_worker, (args.scenario,)) as pool:
        with tqdm(total=len(runs) * args.budget, desc="learn", unit="sim") as bar:
            run_learning(runs, grid, cache, pool, checkpoints, bar)
        t_learn = time.perf_counter() - t0
        recs = sorted({p for r in runs for p in r.recs.values()})
        jobs = {
            f"E:{eval_seed(p, j)}": (p, eval_seed(p, j))
            for p in recs
            for j in range(args.resamples)
        }
        with tqdm(total=len(jobs), desc="re-sample", unit="sim") as bar:
            simulate_all(grid, jobs, cache, pool, lambda _key: bar.update(1))
    cache.close()
    wall = time.perf_counter() - t0
    summary = summarise(runs, cache, args.resamples, args.budget)
    learn_keys = {f"L:{learn_seed(r.seed, i, k)}" for r in runs for i, k in _visits(r)}
    cost = {
        "learning_requests": len(runs) * args.budget,
        "distinct_learning_episodes": len(learn_keys),
        "resample_episodes": len(jobs),
        "simulated_this_call": len(cache.data) - n0,
        "episode_wall_s_total": float(sum(cache.data[k]["wall_s"] for k in learn_keys | set(jobs))),
        "wall_s_this_call": wall,
        "wall_s_learning_this_call": t_learn,
        "workers": args.workers,
    }
    print(f"\n{json.dumps(cost)}\n")
    print(table(summary))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    detail = {
        f"{r.name} / {r.seed}": {"indices": r.indices, "outcomes": [int(o) for o in r.outcomes]}
        for r in runs
    }
    out.write_text(
        json.dumps({"args": vars(args), "cost": cost, "summary": summary, "runs": detail})
    )
    if args.plot:
        plot(outcomes_by_learner(detail), Path(args.plot))


def _visits(run: Run):
    """(point, visit number) of every episode of ``run``, in order."""
    seen: dict[int, int] = {}
    for i in run.indices:
        k = seen.get(i, 0)
        seen[i] = k + 1
        yield i, k


if __name__ == "__main__":
    main()
