"""Fidelity of a simulator configuration against the converged reference (margin 0, 0.5 ms, 0.25 mm).

A fixed, committed set of (parameters, seed) pairs, drawn the way a study draws them, is run
with a candidate configuration and compared, pair by pair, with the stored outcomes of the
reference configuration (``REFERENCE``: both hydroelastic margins 0, the 0.5 ms step, the
0.25 mm resolution hint, the paper's perturbation: the coarsest step and mesh whose halving
no longer changes the answers, ``converge`` shows it). The simulator's default (``DEFAULT``: margin 0, 1 ms, 0.5 mm; the
command checks that it is the defaults) is judged against it by issue 23's thresholds
(``DEFAULT_THRESHOLDS``). The wall-time ratio is measured in the same run, on a stratified
sample of the set that is simulated with the reference, the default, the first releases'
contact and the candidate on the same worker, interleaved.

    python -m benchmarks.bench_fidelity converge          # the convergence rows (below)
    python -m benchmarks.bench_fidelity reference         # benchmarks/fidelity/reference.csv
    python -m benchmarks.bench_fidelity compare --sim time_step_s=0.002 \
        --scenario contact.pipe.margin_m=0.00002        # any candidate against the reference
    python -m benchmarks.bench_fidelity make-set          # benchmarks/fidelity/set.csv

``converge``: the contact model's convergence at margin 0 (``CONVERGENCE``, every config
naming its step, margins, resolution hint and perturbation bound): the step rows (1 ms against
0.5 ms at the 0.5 mm and the 0.25 mm hint, 0.5 ms against 0.25 ms at 0.25 mm), the mesh rows
(the pipe's resolution hint 0.5 mm against 0.25 mm and 0.25 mm against 0.125 mm, at 1 ms and
at 0.5 ms), the default against the reference with the verdict of issue 23's thresholds, the
cheaper configurations tried against the default (the 1 mm hint, with and without the
mean-width radius; 2 ms; a 0.02 mm margin at 2 ms), the 1 mm hint's own step row and the first
releases' contact (0.1 mm margins at 2 ms, 1 mm hint), each as agreement with its Wilson 95 %
interval, successes lost and gained, per stratum and over the success strata, and the cost of
each configuration against the first releases' per episode, measured in the same run on the
same workers. ``--subset N`` takes a stratified subset of the set (``stratified_subset``);
``--report-only`` prints what the results file holds so far; ``--configs`` runs some of them;
``--any-code`` (with ``--report-only``) reads episodes logged by other code too, printing the
hashes read. ``reference`` writes the reference's outcomes (the same episodes as converge's
``m0_05ms_res025``, read from its log when it ran) to reference.csv.

The set (``make-set``, deterministic): the certified set of the paper study at the defaults
(docs/runs/paper: x = -1.18 mm, theta = 24.5 deg, phi = 0) and its eight grid neighbours at
phi = 0, 40 seeds each; 300 pairs from the success region and 200 from its border at phi = 0
and 11.25 deg (grid points whose success in the reference map, docs/runs/paper-map, is >= 0.5,
resp. in [0.05, 0.5)); 400 pairs uniform over the paper grid. Seeds start at 900 000 000, far
from every seed the tests and the documented scans use. The strata are a sampling design (where
the pairs are dense); the agreement is measured pair by pair. ``--set FILE`` runs ``converge`` on
another set (the summary names it): benchmarks/fidelity/set_first_releases.csv is the first set, whose strata came
from the first releases' scan (docs/scan.csv) and chosen set (x = -0.59 mm, theta = 28.6 deg),
the set of the figures measured before the map was re-derived.

``reference`` and ``compare`` are resumable: finished episodes are appended to a JSONL file
under benchmarks/results/ and skipped when the command is run again with the same
configuration and the same simulator code (pih_drake/*.py and models/, hashed).
"""

from __future__ import annotations

import argparse
import csv
import gzip
import json
import math
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from benchmarks.lib.fidelity_configs import (
    BASELINE,
    CONVERGED_REFERENCE,
    CONVERGENCE,
    COST_BASE,
    DEFAULT,
    DEFAULT_CONFIG,
    REFERENCE,
    code_hash,
    conf_hash,
    is_the_default,
    logged_name,
    parse_overrides,
    run_model,
)
from benchmarks.lib.fidelity_runs import read_log, results_any_code, run_jobs
from benchmarks.lib.fidelity_set import (
    CHOSEN,
    MAP_CSV,
    REF_CSV,
    RESULTS,
    SEED0,
    SET_CSV,
    STRATA,
    SUCCESS_STRATA,
    key,
    load_set,
    wilson_ci95,
)
from pih_drake.params import ParameterGrid

HERE = Path(__file__).resolve().parent
FIELDS = (
    "stratum",
    "x_mm",
    "theta_deg",
    "phi_deg",
    "y_mm",
    "seed",
    "success",
    "reason",
    "depth_mm",
    "peak_force_N",
    "sim_time_s",
    "wall_time_s",
)


# -- the set -----------------------------------------------------------------------------
def map_success(phi: float, path: Path = MAP_CSV) -> dict[tuple[float, float], float]:
    """Success rate (successes / episodes) of each (x_mm, theta_deg) point of the map at phi."""
    out = {}
    for r in csv.DictReader(path.open()):
        if abs(float(r["phi_deg"]) - phi) < 1e-6 and int(r["n"]) > 0:
            out[(float(r["x_mm"]), float(r["theta_deg"]))] = int(r["successes"]) / int(r["n"])
    return out


def _grid_rates(pts: np.ndarray, sel: np.ndarray, phi: float) -> np.ndarray:
    """The map's success at the grid points ``sel`` (the map rounds to 6 digits: 1e-4 matches)."""
    rate = map_success(phi)
    xt = np.array(list(rate), dtype=float).reshape(-1, 2)
    values = np.array(list(rate.values()), dtype=float)
    out = []
    for k in sel:
        near = values[np.all(abs(xt - pts[k, :2]) < 1e-4, axis=1)]
        if len(near) != 1:
            raise SystemExit(f"bench_fidelity: grid point {pts[k]} is not once in {MAP_CSV.name}")
        out.append(near[0])
    return np.array(out)


def make_set() -> list[dict]:
    """The fidelity set (deterministic: a fixed generator seed)."""
    rng = np.random.default_rng(20261215)
    grid = ParameterGrid.paper()
    pts = grid.points  # columns x, theta, phi
    seed = iter(range(SEED0, SEED0 + 10**6))
    rows: list[dict] = []

    def add(stratum: str, p: np.ndarray, n: int = 1) -> None:
        for _ in range(n):
            rows.append(
                dict(
                    stratum=stratum,
                    x_mm=float(p[0]),
                    theta_deg=float(p[1]),
                    phi_deg=float(p[2]),
                    y_mm=10.0,
                    seed=next(seed),
                )
            )

    # the chosen set and its neighbours in x and theta
    ax = [a.values for a in grid.axes]
    i0 = int(np.argmin(abs(ax[0] - CHOSEN[0])))
    j0 = int(np.argmin(abs(ax[1] - CHOSEN[1])))
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            j = min(j0 + dj, len(ax[1]) - 1)
            if j != j0 + dj:
                continue
            add(
                "chosen" if di == dj == 0 else "neighbour",
                np.array([ax[0][i0 + di], ax[1][j], 0.0]),
                40,
            )
    # region and border, from the success map at phi = 0 and 11.25 deg
    region, border = [], []
    for phi in (0.0, 11.25):
        sel = np.flatnonzero(abs(pts[:, 2] - phi) < 1e-6)
        s = _grid_rates(pts, sel, phi)
        region += list(sel[s >= 0.5])
        border += list(sel[(s >= 0.05) & (s < 0.5)])
    for name, pool, n in (("region", region, 300), ("border", border, 200)):
        for k in rng.choice(pool, n, replace=True):
            add(name, pts[k])
    for k in rng.integers(0, len(pts), 400):
        add("grid", pts[k])
    return rows


def write_csv(path: Path, rows: list[dict]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(FIELDS)
        for r in rows:
            w.writerow(
                [
                    f"{r[k]:.6g}"  # diagnostics rounded; the parameters exact (they are keys)
                    if isinstance(r[k], float)
                    and k in ("depth_mm", "peak_force_N")
                    or k.endswith("_s")
                    else r[k]
                    for k in FIELDS
                ]
            )


def load_reference() -> dict:
    out = {}
    for r in csv.DictReader(REF_CSV.open()):
        d = dict(r)
        for k in ("x_mm", "theta_deg", "phi_deg", "y_mm", "depth_mm", "peak_force_N"):
            d[k] = float(d[k])
        d["seed"] = int(d["seed"])
        d["success"] = d["success"] == "True"
        d["wall_time_s"] = float(d["wall_time_s"])
        out[key(d)] = d
    return out


# -- report -------------------------------------------------------------------------------
def _rate(rows: list[dict]) -> str:
    n, k = len(rows), sum(r["success"] for r in rows)
    if n == 0:
        return "0/0"
    lo, hi = wilson_ci95(k, n)
    return f"{k}/{n} = {k / n:.3f} [{lo:.3f}, {hi:.3f}]"


def report(ref: dict, cand: list[dict], timing: dict) -> dict:
    pairs = [(ref[key(c)], c) for c in cand]
    agree = [r["success"] == c["success"] for r, c in pairs]
    out = {"n": len(pairs), "agreement": float(np.mean(agree))}
    print(
        f"outcome agreement, all {len(pairs)} pairs: {np.mean(agree):.4f} ({len(pairs) - sum(agree)} flips)"
    )
    for s in ("chosen", "neighbour", "region", "border", "grid"):
        sub = [(r, c) for r, c in pairs if r["stratum"] == s]
        if sub:
            a = np.mean([r["success"] == c["success"] for r, c in sub])
            out[f"agreement_{s}"] = float(a)
            print(
                f"  {s:9s} {len(sub):4d} pairs: agreement {a:.4f}; success reference "
                f"{_rate([r for r, _ in sub])}, candidate {_rate([c for _, c in sub])}"
            )
    succ = [(r, c) for r, c in pairs if r["stratum"] in ("chosen", "neighbour", "region")]
    a = np.mean([r["success"] == c["success"] for r, c in succ])
    out["agreement_success_region"] = float(a)
    print(f"  success region (chosen + neighbours + region, {len(succ)} pairs): agreement {a:.4f}")
    flips = Counter(
        f"{r['reason']} -> {c['reason']}" for r, c in pairs if r["success"] != c["success"]
    )
    print("flips by reason (reference -> candidate):", dict(flips) or "none")
    out["flips"] = dict(flips)
    # bias: the chosen set and each neighbour, reference against candidate intervals
    print("chosen set and neighbours (40 seeds each), success reference vs candidate:")
    pts = neighbourhood([r for r, _ in pairs], cand)
    ok = bool(pts) and all(p["inside"] for p in pts)
    for p in pts:
        print(
            f"  x {p['x_mm']:+.2f} theta {p['theta_deg']:5.2f}: {p['reference']}/{p['n']} vs "
            f"{p['candidate']}/{p['n']} {'' if p['inside'] else '(outside the reference 95 % interval)'}"
        )
    out["neighbourhood_within_ci"] = bool(ok)
    cw = [c["wall_time_s"] for c in cand]
    print(
        f"candidate wall time: median {np.median(cw):.3f} s, mean {np.mean(cw):.3f} s per episode"
    )
    for n, (tr, tc, cr, cc, k) in timing.items():
        out[f"speedup_wall_vs_{n}"], out[f"speedup_cpu_vs_{n}"] = tr / tc, cr / cc
        print(
            f"time against the {n}, same run, {k} pairs interleaved on the same workers: "
            f"wall {tr:.1f} s vs {tc:.1f} s = {tr / tc:.2f}x; CPU {cr:.1f} s vs {cc:.1f} s = "
            f"{cr / cc:.2f}x"
        )
    return out


def timing_sample(pairs: list[dict], n: int) -> list[dict]:
    """Every k-th pair of the set (the set is stratified, so the sample is too)."""
    if n <= 0:
        return []
    step = max(1, len(pairs) // n)
    return pairs[::step][:n]


#: What the default must meet against the reference (issue 23): agreement over the set and
#: over its success strata, the bias in successes (lost - gained), and the chosen set and its
#: 8 neighbours inside the reference's 95 % intervals.
DEFAULT_THRESHOLDS = {"agreement": 0.985, "success_strata": 0.975, "abs_net_lost": 3}
#: The chosen set and its 8 grid neighbours: the verdict needs all of them.
NEIGHBOURHOOD_POINTS = 9
#: The rows printed: (label, reference config, candidate config).
CONVERGENCE_ROWS = (
    ("step: 1 ms vs 0.5 ms, margin 0, 0.5 mm hint", "m0_05ms_res05", DEFAULT_CONFIG),
    (
        "mesh: resolution hint 0.5 mm vs 0.25 mm, margin 0, 1 ms",
        "m0_1ms_res025",
        DEFAULT_CONFIG,
    ),
    (
        "mesh: resolution hint 0.25 mm vs 0.125 mm, margin 0, 1 ms",
        "m0_1ms_res0125",
        "m0_1ms_res025",
    ),
    ("step: 1 ms vs 0.5 ms, margin 0, 0.25 mm hint", CONVERGED_REFERENCE, "m0_1ms_res025"),
    (
        "the reference's step: 0.5 ms vs 0.25 ms, 0.25 mm hint",
        "m0_025ms_res025",
        CONVERGED_REFERENCE,
    ),
    (
        "the reference's mesh: resolution hint 0.25 mm vs 0.125 mm, 0.5 ms",
        "m0_05ms_res0125",
        CONVERGED_REFERENCE,
    ),
    (
        "mesh: resolution hint 0.5 mm vs 0.25 mm, margin 0, 0.5 ms",
        CONVERGED_REFERENCE,
        "m0_05ms_res05",
    ),
    (
        "the default (1 ms, 0.5 mm) vs the reference (0.5 ms, 0.25 mm)",
        CONVERGED_REFERENCE,
        DEFAULT_CONFIG,
    ),
    ("the default vs the finest run (0.25 ms, 0.25 mm)", "m0_025ms_res025", DEFAULT_CONFIG),
    ("mesh: resolution hint 1 mm vs 0.5 mm (the default), 1 ms", DEFAULT_CONFIG, "m0_1ms"),
    (
        "candidate: 1 mm hint, mean-width radius, vs the default",
        DEFAULT_CONFIG,
        "m0_1ms_mw",
    ),
    ("step: 1 ms vs 0.5 ms, margin 0, 1 mm hint", "m0_05ms", "m0_1ms"),
    (
        "the first releases' contact (0.1 mm margins, 2 ms, 1 mm hint) vs the default",
        DEFAULT_CONFIG,
        "m01_2ms",
    ),
    ("step: 2 ms vs 1 ms, margin 0, 0.5 mm hint", DEFAULT_CONFIG, "m0_2ms_res05"),
    ("step: 2 ms vs 1 ms, margin 0, 1 mm hint", "m0_1ms", "m0_2ms"),
    (
        "candidate: 0.02 mm margins at 2 ms vs the default",
        DEFAULT_CONFIG,
        "m002_2ms_res05",
    ),
)


def stratified_subset(pairs: list[dict], n: int) -> list[dict]:
    """``n`` pairs of the set, each stratum in proportion to its size, evenly spaced in it.

    The shares are rounded by the largest remainder so that they add up to ``n``; within a
    stratum the pairs are taken at even spacing in set order (deterministic).
    """
    if n >= len(pairs):
        return list(pairs)
    by: dict[str, list[dict]] = {}
    for p in pairs:
        by.setdefault(p["stratum"], []).append(p)
    exact = {s: n * len(v) / len(pairs) for s, v in by.items()}
    take = {s: int(e) for s, e in exact.items()}
    for s in sorted(exact, key=lambda s: take[s] - exact[s])[: n - sum(take.values())]:
        take[s] += 1
    out = []
    for s, v in by.items():
        out += [v[i * len(v) // take[s]] for i in range(take[s])]
    return out


def compare_outcomes(ref: list[dict], cand: list[dict]) -> dict:
    """Pair-by-pair agreement of candidate outcomes with reference outcomes, with intervals.

    Args:
        ref, cand: episode rows (``stratum``, the pair's key fields, ``success``) of the same
            pairs; only pairs present in both are compared.

    Returns:
        ``n``, ``agree``, ``agreement`` and its Wilson 95 % interval ``agreement_ci``; ``lost``
        (reference successes the candidate fails), ``gained`` (the reverse) and ``net_lost``
        (lost - gained: the bias in successes); the success rates of both with intervals; the
        same agreement per stratum and over the success strata (``by_stratum``,
        ``success_strata``).
    """
    rb = {key(r): r for r in ref}
    pairs = [(rb[key(c)], c) for c in cand if key(c) in rb]

    def tally(sub: list[tuple[dict, dict]]) -> dict:
        n = len(sub)
        agree = sum(r["success"] == c["success"] for r, c in sub)
        lost = sum(r["success"] and not c["success"] for r, c in sub)
        gained = sum(c["success"] and not r["success"] for r, c in sub)
        kr, kc = sum(r["success"] for r, _ in sub), sum(c["success"] for _, c in sub)
        nan = (float("nan"), float("nan"))
        return {
            "n": n,
            "agree": agree,
            "agreement": agree / n if n else float("nan"),
            "agreement_ci": wilson_ci95(agree, n) if n else nan,
            "lost": lost,
            "gained": gained,
            "net_lost": lost - gained,
            "success_reference": kr,
            "success_candidate": kc,
            "success_reference_ci": wilson_ci95(kr, n) if n else nan,
            "success_candidate_ci": wilson_ci95(kc, n) if n else nan,
        }

    out = tally(pairs)
    out["by_stratum"] = {
        s: tally([(r, c) for r, c in pairs if r["stratum"] == s])
        for s in STRATA
        if any(r["stratum"] == s for r, _ in pairs)
    }
    out["success_strata"] = tally([(r, c) for r, c in pairs if r["stratum"] in SUCCESS_STRATA])
    return out


def cost_ratio(rows_a: list[dict], rows_b: list[dict]) -> dict:
    """Per-episode cost of configuration a against b on the pairs both ran (CPU and wall)."""
    ba = {key(r): r for r in rows_a}
    common = [(ba[key(r)], r) for r in rows_b if key(r) in ba]
    out = {"n": len(common)}
    for f in ("cpu_s", "wall_time_s"):
        a, b = [x[f] for x, _ in common], [y[f] for _, y in common]
        out[f] = {
            "a_mean": float(np.mean(a)) if a else float("nan"),
            "b_mean": float(np.mean(b)) if b else float("nan"),
            "ratio": float(sum(a) / sum(b)) if b and sum(b) > 0 else float("nan"),
        }
    return out


def sign_test_p(lost: int, gained: int) -> float:
    """Two-sided sign test of the flips: the chance of a split at least this uneven if a flip
    went either way with probability 1/2 (no bias)."""
    n, k = lost + gained, min(lost, gained)
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2**n
    return min(1.0, 2 * tail)


def neighbourhood(ref: list[dict], cand: list[dict]) -> list[dict]:
    """The chosen set and each neighbour: the reference's and the candidate's successes, and
    whether the candidate's rate is inside the reference's Wilson 95 % interval."""
    rb = {key(r): r for r in ref}
    by_pt: dict[tuple, list] = {}
    for c in cand:
        r = rb.get(key(c))
        if r is not None and r["stratum"] in ("chosen", "neighbour"):
            by_pt.setdefault((r["x_mm"], r["theta_deg"], r["phi_deg"]), []).append((r, c))
    out = []
    for (x, t, ph), sub in sorted(by_pt.items()):
        kr, kc, n = sum(r["success"] for r, _ in sub), sum(c["success"] for _, c in sub), len(sub)
        lo, hi = wilson_ci95(kr, n)
        out.append(
            {
                "x_mm": x,
                "theta_deg": t,
                "phi_deg": ph,
                "n": n,
                "reference": kr,
                "candidate": kc,
                "inside": bool(lo <= kc / n <= hi),
            }
        )
    return out


def default_verdict(ref: list[dict], cand: list[dict]) -> dict:
    """The default (``cand``) against the reference by ``DEFAULT_THRESHOLDS``."""
    t = compare_outcomes(ref, cand)
    pts = neighbourhood(ref, cand)
    th = DEFAULT_THRESHOLDS
    v = {
        "n": t["n"],
        "agreement": t["agreement"],
        "success_strata": t["success_strata"]["agreement"],
        "net_lost": t["net_lost"],
        "sign_test_p": sign_test_p(t["lost"], t["gained"]),
        "points": len(pts),
        "neighbourhood_within_ci": bool(pts) and all(p["inside"] for p in pts),
        "neighbourhood": pts,
    }
    v["met"] = bool(
        v["points"] == NEIGHBOURHOOD_POINTS  # a subset of the set is not a verdict
        and v["agreement"] >= th["agreement"]
        and v["success_strata"] >= th["success_strata"]
        and abs(v["net_lost"]) <= th["abs_net_lost"]
        and v["neighbourhood_within_ci"]
    )
    return v


def _tally_line(t: dict) -> str:
    lo, hi = t["agreement_ci"]
    return (
        f"{t['agree']}/{t['n']} = {t['agreement']:.3f} [{lo:.3f}, {hi:.3f}], "
        f"lost {t['lost']}, gained {t['gained']} (net {t['net_lost']:+d}); sign test p "
        f"{sign_test_p(t['lost'], t['gained']):.3f}; success "
        f"{t['success_reference']} -> {t['success_candidate']}"
    )


def print_convergence(results: dict[str, list[dict]]) -> dict:
    """Print the convergence rows, the default's verdict and the cost of each config against
    the first releases' contact (``COST_BASE``); return them."""
    out: dict = {"rows": {}, "cost_vs_base": {}}
    out["default_is_default"] = is_the_default(DEFAULT)
    print(
        f"the reference: {CONVERGED_REFERENCE} (converged); the default: {DEFAULT_CONFIG}, "
        + (
            "which is the simulator's defaults (scenario, settings and perturbation)"
            if out["default_is_default"]
            else "which is NOT the simulator's defaults: the default row judges another config"
        )
    )
    for label, ref_name, cand_name in CONVERGENCE_ROWS:
        t = compare_outcomes(results.get(ref_name, []), results.get(cand_name, []))
        out["rows"][label] = t
        print(f"{label} ({cand_name} against {ref_name}):")
        if not t["n"]:
            print("  no pairs run by both yet")
            continue
        print(f"  all {_tally_line(t)}")
        print(f"  success strata {_tally_line(t['success_strata'])}")
        for s, ts in t["by_stratum"].items():
            print(f"    {s:9s} {_tally_line(ts)}")
    v = default_verdict(*(results.get(n, []) for n in (CONVERGED_REFERENCE, DEFAULT_CONFIG)))
    if v["n"]:
        out["default_verdict"] = v
        print(
            f"the default against the reference, issue 23's thresholds: agreement "
            f"{v['agreement']:.3f} (>= {DEFAULT_THRESHOLDS['agreement']}), success strata "
            f"{v['success_strata']:.3f} (>= {DEFAULT_THRESHOLDS['success_strata']}), net "
            f"{v['net_lost']:+d} (within +-{DEFAULT_THRESHOLDS['abs_net_lost']}; the flips' "
            f"sign test p = {v['sign_test_p']:.2f}), chosen set and neighbours inside the "
            f"reference's 95 % intervals: {v['neighbourhood_within_ci']} ({v['points']} of "
            f"{NEIGHBOURHOOD_POINTS} points) -> {'MET' if v['met'] else 'NOT MET'}"
        )
    for name in CONVERGENCE:
        if name == COST_BASE or not results.get(name):
            continue
        c = cost_ratio(results[name], results.get(COST_BASE, []))
        out["cost_vs_base"][name] = c
        if c["n"]:
            cpu, wall = c["cpu_s"], c["wall_time_s"]
            print(
                f"cost of {name} against {COST_BASE}, {c['n']} pairs of the same run: CPU "
                f"{cpu['a_mean']:.2f} s vs {cpu['b_mean']:.2f} s per episode = {cpu['ratio']:.2f}x; "
                f"wall {wall['a_mean']:.2f} s vs {wall['b_mean']:.2f} s = {wall['ratio']:.2f}x"
            )
    # each config's own mean, also when its episodes and the base's ran in different runs
    out["cpu_per_episode_s"] = {
        n: float(np.mean([r["cpu_s"] for r in rows])) for n, rows in results.items() if rows
    }
    print(
        "CPU per episode (mean over its logged pairs): "
        + ", ".join(f"{n} {v:.2f} s" for n, v in out["cpu_per_episode_s"].items())
    )
    return out


def convergence(
    pairs: list[dict], workers: int, names: list[str], report_only: bool, any_code: bool = False
) -> dict:
    """Run (or, ``report_only``, read) the convergence configs on ``pairs`` and print the rows.

    The episodes go to one resumable JSONL log; each config's name there carries the hash of
    its overrides and of the simulator's code, so a code change starts afresh. The configs
    run interleaved pair by pair on the same workers (their costs are comparable), in the
    order of ``names`` (the first rows first when the run is cut short). ``any_code`` (with
    ``report_only``) reads each config's episodes whatever code and override hash they were
    logged with, and prints the hashes it read: for logs gathered across commits whose
    changes leave those configs' episodes as they were.
    """
    tag = code_hash()
    full = {n: logged_name(n, tag) for n in names}
    log = RESULTS / "fidelity_converge.jsonl"
    print(f"convergence on {len(pairs)} pairs, log {log.name}: {full}")
    if report_only:
        done = read_log(log)
        if any_code:
            results, used = results_any_code(done, names, pairs)
            print("read whatever the code (--any-code):", used)
        else:
            results = {
                n: [done[(f, key(p))] for p in pairs if (f, key(p)) in done]
                for n, f in full.items()
            }
    else:
        # interleaved pair by pair: the rows of these come out comparable when cut short
        pairwise = (
            "m0_1ms_res05",
            "m0_05ms_res05",
            "m0_1ms_res025",
            "m0_1ms_res0125",
            "m0_05ms_res025",
            "m0_05ms_res0125",
            "m0_1ms",
            "m0_05ms",
            "m0_1ms_mw",
            "m01_2ms",
        )
        first = [n for n in names if n in pairwise]
        jobs = [(full[n], p) for p in pairs for n in first]
        jobs += [(full[n], p) for n in names if n not in first for p in pairs]
        rows = run_jobs({f: CONVERGENCE[n] for n, f in full.items()}, jobs, log, workers)
        results = {n: [r for r in rows if r["config"] == f] for n, f in full.items()}
    print({n: len(v) for n, v in results.items()}, "episodes per config")
    return print_convergence(results)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "command", choices=["make-set", "reference", "compare", "early-check", "converge"]
    )
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--sim", nargs="*", default=[], help="SimSettings overrides key=value")
    ap.add_argument("--scenario", nargs="*", default=[], help="scenario overrides a.b.c=value")
    ap.add_argument("--timing", type=int, default=90, help="pairs timed with all configs")
    ap.add_argument("--limit", type=int, default=0, help="only the first N pairs (a quick look)")
    ap.add_argument(
        "--timing-only",
        action="store_true",
        help="compare: only the timed sample (outcomes from an early-check of the same config)",
    )
    ap.add_argument("--json", type=Path, help="write the summary here")
    ap.add_argument(
        "--pairs",
        choices=["set", "logged"],
        default="set",
        help="early-check: the fidelity set, or the failures logged in docs/runs (every "
        "excessive-force failure, then the deepest others, --logged-n in all)",
    )
    ap.add_argument("--logged-n", type=int, default=1000, help="early-check --pairs logged")
    ap.add_argument(
        "--model",
        choices=["fixed", "defaults"],
        default="fixed",
        help="early-check: the fixed model (the weld, nothing drawn; the fidelity set's) or the"
        " defaults (compliant, unknowns drawn); --pairs logged then takes the failures of the"
        " committed runs made on that model",
    )
    ap.add_argument(
        "--physics",
        choices=["default", "reference"],
        default="default",
        help="early-check: the candidate's step and mesh (reference: the converged reference's, "
        "under the --sim and --scenario overrides)",
    )
    ap.add_argument(
        "--set",
        type=Path,
        default=SET_CSV,
        help="converge: the pairs (default benchmarks/fidelity/set.csv; "
        "set_first_releases.csv is the first set)",
    )
    ap.add_argument(
        "--subset", type=int, default=0, help="converge: a stratified subset of N pairs"
    )
    ap.add_argument(
        "--configs",
        nargs="*",
        default=list(CONVERGENCE),
        choices=list(CONVERGENCE),
        help="converge: the configs to run (default all)",
    )
    ap.add_argument(
        "--report-only", action="store_true", help="converge: report the logged episodes only"
    )
    ap.add_argument(
        "--any-code",
        action="store_true",
        help="converge --report-only: read each config's episodes whatever code they ran with",
    )
    a = ap.parse_args(argv)
    if a.set.resolve() != SET_CSV.resolve() and a.command != "converge":
        # reference.csv holds the reference's outcomes on set.csv alone; make-set writes set.csv
        ap.error(f"--set: only with converge (reference.csv is {SET_CSV.name}'s)")

    if a.command == "make-set":
        rows = make_set()
        SET_CSV.parent.mkdir(parents=True, exist_ok=True)
        with SET_CSV.open("w", newline="") as f:
            w = csv.DictWriter(f, ["stratum", "x_mm", "theta_deg", "phi_deg", "y_mm", "seed"])
            w.writeheader()
            w.writerows(rows)
        print(
            f"{len(rows)} pairs -> {SET_CSV.relative_to(HERE.parent)}: {dict(Counter(r['stratum'] for r in rows))}"
        )
        return 0
    if not a.set.is_file():
        ap.error(f"--set: no such file {a.set}")
    pairs = logged_failures(a.logged_n, a.model) if a.pairs == "logged" else load_set(a.set)
    if a.pairs == "logged" and a.command != "early-check":
        ap.error("--pairs logged: only with early-check")
    if a.limit:
        pairs = timing_sample(pairs, a.limit)
    if a.command == "converge":
        if a.subset:
            pairs = stratified_subset(pairs, a.subset)
        print(f"the set: {a.set.name} ({len(pairs)} pairs)")
        if a.set.resolve() != SET_CSV.resolve():
            shared = {key(p) for p in pairs} & {key(p) for p in load_set()}
            print(f"  {len(shared)} of its pairs are also in {SET_CSV.name}")
        summary = convergence(pairs, a.workers, a.configs, a.report_only, a.any_code)
        summary["set"] = a.set.name
        if a.json:
            a.json.write_text(json.dumps(summary, indent=1))
        return 0
    if a.command == "reference":
        # the converge log's own name for the reference: a converge run's episodes are reused
        name = logged_name(CONVERGED_REFERENCE)
        rows = run_jobs(
            {name: REFERENCE},
            [(name, p) for p in pairs],
            RESULTS / "fidelity_converge.jsonl",
            a.workers,
        )
        if not a.limit:
            write_csv(REF_CSV, rows)
            print(f"{len(rows)} reference outcomes -> {REF_CSV.relative_to(HERE.parent)}")
        print(
            "success by stratum:",
            {
                s: _rate([r for r in rows if r["stratum"] == s])
                for s in ("chosen", "neighbour", "region", "border", "grid")
            },
        )
        return 0
    cand = {"sim": parse_overrides(a.sim), "scenario": parse_overrides(a.scenario)}
    if a.command == "early-check":
        # The candidate with both early rules watched, not judged: the episode goes on to the
        # success depth in straight motion (or the end), and the monitor notes when each rule
        # would have called a success. A rule that held in an episode failing in the end
        # would have called a failure a success.
        if a.physics == "reference":
            cand = {
                "sim": REFERENCE["sim"] | cand["sim"],
                "scenario": REFERENCE["scenario"] | cand["scenario"],
            }
        cand["sim"]["early_rules_stop"] = False
        cand["sim"].setdefault("deep_success_depth_m", DEEP_CHECKED_M)
        if a.model != "fixed":
            cand["model"] = a.model
    # the results file is keyed by the configuration and the code: a code change starts afresh
    name = "candidate-" + conf_hash(dict(cand, code=code_hash()))
    print(f"candidate {name}: {json.dumps(cand)}")
    tsample = timing_sample(pairs, a.timing) if a.command == "compare" else []
    # the log names each timed configuration by its role and its overrides' hash: a changed
    # REFERENCE (or DEFAULT) is not read from the episodes of the one before
    roles = {"reference": REFERENCE, "default": DEFAULT, "baseline": BASELINE}
    logged = {r: f"{r}-{conf_hash(c)}" for r, c in roles.items()}
    confs = {logged[r]: c for r, c in roles.items()} | {name: cand}
    # the timed sample first, the four configurations interleaved on the same workers
    jobs = [(n, p) for p in tsample for n in (*logged.values(), name)]
    timed = {key(t) for t in tsample}
    if not a.timing_only:
        jobs += [(name, p) for p in pairs if key(p) not in timed]
    else:
        pairs = tsample  # agreement on the timed sample only
    rows = run_jobs(confs, jobs, RESULTS / f"fidelity_{name}.jsonl", a.workers)
    by = {n: {key(r): r for r in rows if r["config"] == n} for n in confs}
    if a.command == "early-check":
        mine = [by[name][key(p)] for p in pairs]
        summary = {"candidate": cand, "early": early_check(mine)}
        if a.pairs == "set" and REF_CSV.exists():
            # the outcomes with the rules judged: a watched rule that held is a success
            judged = [dict(r, success=r["success"] or _held(r["early_rule_s"])) for r in mine]
            summary |= report(load_reference(), judged, {})
        if a.json:
            a.json.write_text(json.dumps(summary, indent=1))
        return 0
    if not REF_CSV.exists():
        print(f"no {REF_CSV.name}: run the reference command first")
        return 1
    ref = load_reference()
    tref = list(by[logged["reference"]].values())
    mismatch = sum(ref[key(r)]["success"] != r["success"] for r in tref)
    if tref:
        print(f"{mismatch} of {len(tref)} re-run reference episodes differ from the stored ones")
    timing = {}
    for n in roles:
        ks = [key(t) for t in tsample]
        if ks:
            timing[n] = tuple(
                sum(by[c][k][f] for k in ks)
                for f in ("wall_time_s", "cpu_s")
                for c in (logged[n], name)
            ) + (len(ks),)
    summary = report(ref, [by[name][key(p)] for p in pairs], timing)
    summary["candidate"] = cand
    if a.json:
        a.json.write_text(json.dumps(summary, indent=1))
    return 0


#: The calm rule's depth checked by ``early-check`` when the candidate names none (issue 37).
DEEP_CHECKED_M = 0.001


def _held(t_s) -> bool:
    """A watched rule's time: a number when it held (NaN, or None from JSON, when not)."""
    return isinstance(t_s, float) and t_s == t_s


def logged_failures(n: int, model: str = "fixed") -> list[dict]:
    """The failing episodes logged by the committed runs made on ``model``
    (docs/runs/*/*.jsonl.gz), once each: every excessive-force failure, then the others by
    their logged whole-end-face depth, deepest first, ``n`` in all (all runs are Drake's
    default cell and perturbation rule)."""
    runs = HERE.parent / "docs" / "runs"
    seen: dict[tuple, dict] = {}
    logs = [f for f in sorted(runs.glob("*/*.jsonl.gz")) if run_model(f.parent) == model]
    for f in logs:
        for line in gzip.decompress(f.read_bytes()).decode().splitlines():
            d = json.loads(line)
            if "reason" not in d or d.get("success") or d["reason"] == "unreachable":
                continue
            p = dict(
                stratum=f"logged_{d['reason']}",
                **{k: float(d.get(k, 10.0)) for k in ("x_mm", "theta_deg", "phi_deg", "y_mm")},
                seed=int(d["seed"]),
            )
            ins = (d.get("diag") or {}).get("insert_depth_m")
            p["logged_insert_depth_mm"] = ins * 1e3 if isinstance(ins, float) else -math.inf
            seen.setdefault(key(p), p)
    rows = sorted(
        seen.values(),
        key=lambda p: (p["stratum"] != "logged_excessive_force", -p["logged_insert_depth_mm"]),
    )
    out = rows[:n]
    print(
        f"logged failures: {len(seen)} in docs/runs, {len(out)} taken: "
        f"{dict(Counter(p['stratum'] for p in out))}"
    )
    return out


def early_check(rows: list[dict]) -> dict:
    """Both early success rules, watched on ``rows`` (episodes run to the end).

    A rule that held in an episode that fails in the end would have called a failure a
    success (a false success). For the early rule, whose test is the whole end face's depth,
    the margin is printed too: how far the deepest failing end face stayed short of its
    threshold (``insert_depth_mm`` is the largest depth of the end face's shallowest rim
    point past the entry face with its centre inside the bore). For the successes: how many
    each rule decides, and the simulated time after it (what it saves).
    """
    fails = [r for r in rows if not r["success"]]
    succ = [r for r in rows if r["success"]]
    deep = sorted(
        (r["insert_depth_mm"] for r in fails if _finite(r["insert_depth_mm"])), reverse=True
    )
    out = {
        "episodes": len(rows),
        "failures": len(fails),
        "failures_by_reason": dict(Counter(r["reason"] for r in fails)),
        "max_failure_insert_depth_mm": deep[0] if deep else None,
        "deepest_failure_insert_depths_mm": deep[:10],
    }
    print(
        f"early-stop check: {len(rows)} episodes, {len(fails)} failures "
        f"{out['failures_by_reason']}; {len(deep)} failures had the end-face centre inside the "
        f"bore; the deepest whole end face got {deep[0] if deep else math.nan:.3f} mm past the "
        f"entry face (the 10 deepest: {', '.join(f'{d:.3f}' for d in deep[:10])})"
    )
    for d in (0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 1.0):
        n = sum(x >= d for x in deep)
        out[f"failures_at_or_below_{d:g}mm"] = n
        print(f"  an early rule at {d:g} mm would have been wrong for {n} of them")
    for rule, field in (("early rule", "early_rule_s"), ("calm rule", "deep_rule_s")):
        false = [r for r in fails if _held(r.get(field))]
        fired = [r for r in succ if _held(r.get(field))]
        saved = [r["sim_time_s"] - r[field] for r in fired]
        span = [r["sim_time_s"] - r.get("start_time_s", 0.0) for r in fired]
        out[rule] = {
            "false_successes": len(false),
            "successes_decided": len(fired),
            "sim_s_saved": float(np.sum(saved)) if saved else 0.0,
            "sim_s_simulated": float(np.sum(span)) if span else 0.0,
        }
        print(
            f"  {rule}: held in {len(false)} of {len(fails)} failures (false successes) and "
            f"{len(fired)} of {len(succ)} successes, {np.sum(saved) if saved else 0.0:.2f} of "
            f"their {np.sum(span) if span else 0.0:.2f} simulated s after it"
        )
        for r in false[:5]:
            print(
                f"    false success: x={r['x_mm']:.4f} theta={r['theta_deg']:.4f} "
                f"phi={r['phi_deg']:.4f} seed={r['seed']} {r['reason']} at {r[field]:.3f} s"
            )
    both = sum(_held(r.get("early_rule_s")) or _held(r.get("deep_rule_s")) for r in succ)
    print(f"  either rule: {both} of {len(succ)} successes")
    starts = [r.get("start_time_s", 0.0) for r in rows]
    out["started_at_0"] = sum(t == 0.0 for t in starts)
    print(
        f"  {out['started_at_0']} of {len(rows)} episodes simulated from t = 0 (a start in "
        "contact, or no free approach to skip)"
    )
    return out


def _finite(x) -> bool:
    return isinstance(x, float) and math.isfinite(x)


if __name__ == "__main__":
    sys.exit(main())
