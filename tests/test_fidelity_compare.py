"""The fidelity benchmark's comparison logic, on a tiny stored set (no simulation)."""

from collections import Counter
from pathlib import Path

import pytest

from benchmarks import bench_fidelity as bf
from pih_drake.learning.binomial import wilson_interval

TINY = Path(__file__).resolve().parent / "data" / "fidelity_tiny.jsonl"


def _tiny() -> dict[str, list[dict]]:
    done = bf.read_log(TINY)  # the line cut by a kill is skipped
    return {n: [d for (c, _), d in done.items() if c == n] for n in ("ref", "cand")}


def test_agreement_lost_and_gained_with_wilson_intervals():
    rows = _tiny()
    assert len(rows["ref"]) == len(rows["cand"]) == 6
    t = bf.compare_outcomes(rows["ref"], rows["cand"])
    assert (t["n"], t["agree"], t["lost"], t["gained"], t["net_lost"]) == (6, 3, 1, 2, -1)
    assert (t["success_reference"], t["success_candidate"]) == (3, 4)
    m, h = wilson_interval(6, 3, 1.96)
    assert t["agreement_ci"] == pytest.approx((m - h, m + h))
    assert t["agreement_ci"][0] < 0.5 < t["agreement_ci"][1]
    # the success strata: chosen, neighbour and region (4 pairs, one lost, one gained)
    s = t["success_strata"]
    assert (s["n"], s["agree"], s["lost"], s["gained"]) == (4, 2, 1, 1)
    assert t["by_stratum"]["grid"]["gained"] == 1 and t["by_stratum"]["border"]["agree"] == 1


def test_only_pairs_run_by_both_are_compared():
    rows = _tiny()
    t = bf.compare_outcomes(rows["ref"], rows["cand"][:2])
    assert (t["n"], t["agree"], t["lost"]) == (2, 1, 1)
    assert bf.compare_outcomes(rows["ref"], [])["n"] == 0


def test_cost_ratio_per_episode_on_common_pairs():
    rows = _tiny()
    c = bf.cost_ratio(rows["ref"], rows["cand"])
    assert c["n"] == 6
    assert c["cpu_s"]["ratio"] == pytest.approx(2.0)
    assert c["wall_time_s"]["a_mean"] == pytest.approx(4.0)


def test_stratified_subset_keeps_the_strata_shares_of_the_fidelity_set():
    pairs = bf.load_set()
    sub = bf.stratified_subset(pairs, 200)
    assert len(sub) == 200 and len({bf.key(p) for p in sub}) == 200
    full, got = Counter(p["stratum"] for p in pairs), Counter(p["stratum"] for p in sub)
    for s, n in full.items():
        assert abs(got[s] - 200 * n / len(pairs)) < 1
    assert bf.stratified_subset(pairs, 200) == sub  # deterministic
    assert bf.stratified_subset(pairs, 5000) == pairs


def test_convergence_rows_are_printed_from_the_results(capsys):
    rows = _tiny()
    out = bf.print_convergence({"m0_05ms": rows["ref"], "m0_1ms": rows["cand"]})
    step = out["rows"][bf.CONVERGENCE_ROWS[0][0]]
    assert (step["agree"], step["lost"], step["gained"]) == (3, 1, 2)
    text = capsys.readouterr().out
    assert "3/6 = 0.500" in text and "lost 1, gained 2 (net -1)" in text
    assert "no pairs run by both yet" in text  # the mesh row has no results
