"""The fidelity benchmark's comparison logic, on a tiny stored set (no simulation)."""

import json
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
    label, ref_name, cand_name = bf.CONVERGENCE_ROWS[0]  # the step row at the default's mesh
    out = bf.print_convergence({ref_name: rows["ref"], cand_name: rows["cand"]})
    step = out["rows"][label]
    assert (step["agree"], step["lost"], step["gained"]) == (3, 1, 2)
    text = capsys.readouterr().out
    assert "3/6 = 0.500" in text and "lost 1, gained 2 (net -1)" in text
    assert "no pairs run by both yet" in text  # the mesh row has no results


def test_the_fidelity_default_is_the_simulators_default_and_the_reference_is_finer():
    assert bf.is_the_default(bf.DEFAULT)
    assert not bf.is_the_default(bf.REFERENCE)  # the converged reference: half step, half mesh
    assert not bf.is_the_default(bf.CONVERGENCE["m0_1ms"])  # another mesh
    assert not bf.is_the_default(bf.CONVERGENCE["m0_05ms_res05"])  # another step
    assert not bf.is_the_default(dict(bf.DEFAULT, perturbation_max_mm=0.49))  # wider draw
    ref, default = bf.REFERENCE, bf.DEFAULT
    assert ref["sim"]["time_step_s"] == default["sim"]["time_step_s"] / 2
    hint = "contact.pipe.resolution_hint_m"
    assert ref["scenario"][hint] == default["scenario"][hint] / 2


def test_the_flips_sign_test_is_the_two_sided_binomial_tail():
    assert bf.sign_test_p(0, 0) == 1.0
    assert bf.sign_test_p(7, 0) == pytest.approx(2 / 2**7)  # all seven one way: p = 0.016
    assert bf.sign_test_p(5, 2) == pytest.approx(2 * (1 + 7 + 21) / 2**7)  # 0.45
    assert bf.sign_test_p(2, 5) == bf.sign_test_p(5, 2)
    assert bf.sign_test_p(3, 3) == 1.0


def _neighbourhood_rows(k_ref: int, k_cand: int, n: int = 40) -> tuple[list[dict], list[dict]]:
    """The chosen set and its 8 neighbours, n seeds each: the chosen set with k_ref successes
    in the reference and k_cand in the candidate, the neighbours all successes in both."""
    ref, cand = [], []
    for p in range(bf.NEIGHBOURHOOD_POINTS):
        base = {
            "stratum": "chosen" if p == 0 else "neighbour",
            "x_mm": 0.3 * p,
            "theta_deg": 20.0,
            "phi_deg": 0.0,
            "y_mm": 10.0,
        }
        kr, kc = (k_ref, k_cand) if p == 0 else (n, n)
        ref += [dict(base, seed=100 * p + i, success=i < kr, reason="") for i in range(n)]
        cand += [dict(base, seed=100 * p + i, success=i < kc, reason="") for i in range(n)]
    return ref, cand


def test_the_default_verdict_applies_each_of_issue_23s_thresholds():
    ref, cand = _neighbourhood_rows(40, 40)
    v = bf.default_verdict(ref, cand)
    assert v["met"] and v["agreement"] == 1.0 and v["points"] == 9
    # a part of the neighbourhood is not a verdict, however well it agrees
    v = bf.default_verdict(ref[40:], cand[40:])
    assert v["points"] == 8 and v["agreement"] == 1.0 and not v["met"]
    # 4 of the chosen set's 40 lost: net +4, and 36/40 is outside [0.912, 1]
    v = bf.default_verdict(*_neighbourhood_rows(40, 36))
    assert not v["met"] and v["net_lost"] == 4 and not v["neighbourhood_within_ci"]
    # on a large set the bias alone fails it: 4 lost among 400 agreeing grid pairs
    grid = [
        {
            "stratum": "grid",
            "x_mm": 5.0,
            "theta_deg": 0.0,
            "phi_deg": 0.0,
            "y_mm": 10.0,
            "seed": 10_000 + i,
            "success": i < 4,
            "reason": "",
        }
        for i in range(400)
    ]
    lost = [dict(g, success=False) for g in grid]
    v = bf.default_verdict(ref + grid, cand + lost)
    assert v["agreement"] >= 0.985 and v["neighbourhood_within_ci"]
    assert v["net_lost"] == 4 and not v["met"]
    v = bf.default_verdict(ref + grid, cand + grid[:1] + lost[1:])  # 3 lost: within +-3
    assert v["met"]


def test_report_only_with_any_code_reads_episodes_logged_by_other_code(
    tmp_path, monkeypatch, capsys
):
    rows = _tiny()
    log = tmp_path / "fidelity_converge.jsonl"
    with log.open("w") as f:
        for name, rs in (
            ("m0_05ms_res05-aaaaaaaaaaaa", rows["ref"]),
            ("m0_1ms_res05-bbbbbbbbbbbb", rows["cand"]),
        ):
            for r in rs:
                f.write(json.dumps(dict(r, config=name)) + "\n")
    monkeypatch.setattr(bf, "RESULTS", tmp_path)
    pairs = [
        {k: r[k] for k in ("stratum", "x_mm", "theta_deg", "phi_deg", "y_mm", "seed")}
        for r in rows["ref"]
    ]
    names = ["m0_1ms_res05", "m0_05ms_res05"]
    strict = bf.convergence(pairs, 1, names, report_only=True)
    assert strict["rows"][bf.CONVERGENCE_ROWS[0][0]]["n"] == 0  # other code: not read
    loose = bf.convergence(pairs, 1, names, report_only=True, any_code=True)
    assert loose["rows"][bf.CONVERGENCE_ROWS[0][0]]["agree"] == 3
    assert "m0_05ms_res05-aaaaaaaaaaaa" in capsys.readouterr().out


def test_convergence_prints_each_configs_own_cpu_per_episode(capsys):
    rows = _tiny()
    out = bf.print_convergence({"m0_1ms_res05": rows["ref"], "m0_1ms_mw": rows["cand"]})
    mean = sum(r["cpu_s"] for r in rows["cand"]) / len(rows["cand"])
    assert out["cpu_per_episode_s"]["m0_1ms_mw"] == pytest.approx(mean)
    assert f"m0_1ms_mw {mean:.2f} s" in capsys.readouterr().out


def test_the_fidelity_set_is_drawn_from_the_committed_map_around_the_paper_studys_set():
    from pih_drake.study.rundir import RunDir
    from pih_drake.study.summary import summarize

    run, cfg = RunDir.open(bf.HERE.parent / "docs" / "runs" / "paper")
    s = summarize(run, cfg)
    assert tuple(s.grid.points[s.chosen["index"]]) == pytest.approx(bf.CHOSEN)
    rows = bf.make_set()
    assert [bf.key(r) for r in rows] == [bf.key(p) for p in bf.load_set()]  # set.csv is it
    chosen = [r for r in rows if r["stratum"] == "chosen"]
    assert len(chosen) == 40 and {bf.key(r)[:3] for r in chosen} == {
        tuple(round(v, 9) for v in bf.CHOSEN)
    }
    rate = {phi: bf.map_success(phi) for phi in (0.0, 11.25)}

    def success(r):  # the map's rate at the pair's grid point
        (v,) = [
            v
            for (x, t), v in rate[r["phi_deg"]].items()
            if abs(x - r["x_mm"]) < 1e-4 and abs(t - r["theta_deg"]) < 1e-4
        ]
        return v

    assert all(success(r) >= 0.5 for r in rows if r["stratum"] == "region")
    assert all(0.05 <= success(r) < 0.5 for r in rows if r["stratum"] == "border")


def test_the_stored_reference_holds_an_outcome_for_every_pair_of_the_set():
    ref = bf.load_reference()
    assert sorted(ref) == sorted(bf.key(p) for p in bf.load_set())


def test_the_fidelity_configs_run_on_the_fixed_model_unless_they_name_the_defaults():
    from benchmarks.lib.fidelity_configs import resolve

    sc, st = resolve({"sim": {}, "scenario": {}})
    assert sc.gripper.grasp is None and st.uncertainty.mode == "nominal"
    sc, st = resolve({"sim": {}, "scenario": {}, "model": "defaults"})
    assert sc.gripper.grasp is not None and st.uncertainty.mode == "drawn"
    with pytest.raises(SystemExit, match="model must be fixed or defaults"):
        resolve({"sim": {}, "scenario": {}, "model": "real"})


def test_logged_failures_come_from_the_runs_made_on_the_model_asked_for():
    runs = Path(bf.HERE.parent / "docs" / "runs")
    assert bf.run_model(runs / "real-cell") == "defaults"
    assert bf.run_model(runs / "paper") == bf.run_model(runs / "band-arms") == "fixed"
    fixed = bf.logged_failures(50)
    drawn = bf.logged_failures(50, "defaults")
    assert len(fixed) == len(drawn) == 50
    assert not {bf.key(p) for p in fixed} & {bf.key(p) for p in drawn}
