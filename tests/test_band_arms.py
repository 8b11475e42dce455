"""The 2 x 2 x 2 band benchmark's sequential bookkeeping and reuse rule, on hand-made rows.

The episodes here are rows written by hand (success, peak force), served by (arm, grid index,
repetition); one test runs two real arms on one point in Drake.
"""

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest

from benchmarks import bench_band_arms as ba
from benchmarks import bench_fidelity as bf
from pih_drake.study.seeds import episode_seed

ROOT = Path(__file__).resolve().parents[1]

PAPER_M01 = ("paper", "150N", "m01_2ms")
PAPER_M01_CAP = ("paper", "none", "m01_2ms")
ONE_CONTACT = (PAPER_M01, PAPER_M01_CAP)


def _served(outcomes: dict):
    """A simulate of hand-made rows: ``outcomes[(arm, index, rep)] = (success, peak_N)``.

    Returns it and the list of (arm, index, rep, seed) it was asked for, in order.
    """
    asked = []

    def simulate(jobs):
        out = []
        for arm, j in jobs:
            i = int(j["stratum"][1:])
            rep = next(r for r in range(20) if episode_seed(0, "naive", i, r) == j["seed"])
            asked.append((arm, i, rep, j["seed"]))
            if (arm, i, rep) not in outcomes:
                out.append(None)
                continue
            ok, peak = outcomes[(arm, i, rep)]
            out.append(dict(j, config="/".join(arm), success=ok, peak_force_N=peak, cpu_s=1.0))
        return out

    return simulate, asked


def _points(n: int = 2):
    return ba.sub_grid()[:n]


def test_arms_name_step_margins_force_limit_and_perturbation_bound():
    assert len(ba.ARMS) == 12
    assert {a[0] for a in ba.ARMS} == {"paper", "wide"}
    assert {a[2] for a in ba.ARMS} == {"m01_2ms", "m0_1ms", "m0_1ms_res05"}
    c = ba.arm_config("paper", "none", "m0_1ms")
    assert c == {
        "sim": {"time_step_s": 0.001, "force_limit_N": 300.0},
        "scenario": {
            "contact.pipe.margin_m": 0.0,
            "contact.fitting.margin_m": 0.0,
            "contact.pipe.radius_compensation": "none",
            "contact.pipe.resolution_hint_m": 0.001,
        },
        "perturbation_max_mm": 0.35,
    }
    c = ba.arm_config("paper", "150N", "m0_1ms_res05")
    assert c["scenario"]["contact.pipe.resolution_hint_m"] == 0.0005
    assert bf.is_the_default(dict(c, sim={"time_step_s": 0.001}))  # the map's arm: the defaults
    c = ba.arm_config("wide", "150N", "m01_2ms")
    assert c == {
        "sim": {"time_step_s": 0.002, "force_limit_N": 150.0},
        "scenario": {
            "contact.pipe.margin_m": 1e-4,
            "contact.fitting.margin_m": 1e-4,
            "contact.pipe.radius_compensation": "none",
            "contact.pipe.resolution_hint_m": 0.001,
        },
        "perturbation_max_mm": 0.49,
    }


def test_reuse_only_an_episode_whose_peak_force_stayed_at_the_stop_or_below():
    assert ba.reusable({"success": False, "peak_force_N": 150.0})  # the stop never fired
    assert ba.reusable({"success": True, "peak_force_N": 12.0})
    assert not ba.reusable({"success": False, "peak_force_N": 150.5})
    assert not ba.reusable({"success": True, "peak_force_N": 151.0})  # whatever the outcome


def test_a_point_closes_at_its_first_failure_and_runs_no_more_repetitions():
    (i, _), (j, _) = _points()
    out = {(PAPER_M01, i, 0): (True, 10.0), (PAPER_M01, i, 1): (False, 40.0)}
    out |= {(PAPER_M01, j, r): (True, 10.0) for r in range(3)}
    simulate, asked = _served(out)
    led = ba.run_rounds(_points(), 3, simulate, arms=(PAPER_M01,))
    assert [(a[1], a[2]) for a in asked] == [(i, 0), (j, 0), (i, 1), (j, 1), (j, 2)]
    assert len(led.rows[PAPER_M01][i]) == 2 and led.open_points(PAPER_M01) == []
    (t,) = ba.table(led)
    assert (t["points_all_success"], t["points_open"], t["episodes_simulated"]) == (1, 0, 5)
    assert t["success_of_episodes_run"] == pytest.approx(4 / 5)


def test_the_no_stop_arm_reuses_reruns_with_the_cap_and_runs_directly_after_the_stop_closed():
    (i, _), (j, _) = _points()
    out = {
        (PAPER_M01, i, 0): (True, 60.0),  # reused by the cap arm
        (PAPER_M01, i, 1): (False, 170.0),  # the stop fired: the cap arm re-simulates
        (PAPER_M01_CAP, i, 1): (True, 230.0),  # ... and succeeds at the cap
        (PAPER_M01_CAP, i, 2): (True, 20.0),  # the 150 N point closed: simulated directly
        (PAPER_M01, j, 0): (False, 30.0),  # a failure the stop did not make: the same episode
    }
    simulate, asked = _served(out)
    led = ba.run_rounds(_points(), 3, simulate, arms=ONE_CONTACT)
    assert [(a[0], a[1], a[2]) for a in asked] == [
        (PAPER_M01, i, 0),
        (PAPER_M01, j, 0),
        (PAPER_M01, i, 1),
        (PAPER_M01_CAP, i, 1),
        (PAPER_M01_CAP, i, 2),
    ]
    cap = led.rows[PAPER_M01_CAP]
    assert cap[i][0] is led.rows[PAPER_M01][i][0]  # the very episode of the 150 N arm
    assert [r["success"] for r in cap[i]] == [True] * 3 and cap[j] == led.rows[PAPER_M01][j]
    stop, nostop = ba.table(led)
    assert (stop["points_all_success"], nostop["points_all_success"]) == (0, 1)
    assert (stop["episodes_simulated"], nostop["episodes_simulated"]) == (3, 2)
    assert (stop["episodes_run"], nostop["episodes_run"]) == (3, 4)


def test_every_arm_gets_the_maps_seeds():
    (i, _), (j, _) = _points()
    out = {(a, k, r): (True, 10.0) for a in ba.ARMS for k in (i, j) for r in range(2)}
    out |= {(a, i, 0): (False, 200.0) for a in ba.ARMS}  # every stop fires: all simulated
    simulate, asked = _served(out)
    led = ba.run_rounds(_points(), 2, simulate)
    for a in ba.ARMS:
        seeds = {(k, r): s for arm, k, r, s in asked if arm == a}
        assert seeds == {(k, r): episode_seed(0, "naive", k, r) for k, r in seeds}
        # the wide 150 N arms close i at once and run j; the others take j's episodes (the
        # same offsets at j) and simulate (i, 0): the stop fired, the offsets differ at i
        assert set(seeds) == ({(i, 0), (j, 0), (j, 1)} if a[:2] == ("wide", "150N") else {(i, 0)})
    assert [t["points_all_success"] for t in ba.table(led)] == [1] * len(ba.ARMS)


def _logging(outcomes: dict, log: dict, kill_after: int | None = None):
    """A simulate that serves the episodes in ``log`` and simulates (and logs) the others,
    killed (KeyboardInterrupt) before its ``kill_after``-th new episode; it counts them."""
    fresh, _ = _served(outcomes)
    new = []

    def simulate(jobs):
        out = []
        for arm, j in jobs:
            k = (arm, j["seed"])
            if k not in log:
                if kill_after is not None and len(new) == kill_after:
                    raise KeyboardInterrupt
                (log[k],) = fresh([(arm, j)])
                new.append(k)
            out.append(log[k])
        return out

    return simulate, new


def _same(a: list[dict], b: list[dict]) -> bool:
    return json.dumps(a) == json.dumps(b)  # NaN (no episode simulated) equal to itself


def test_a_run_killed_and_resumed_makes_the_same_decisions_without_rerunning():
    pts = _points()
    rng = np.random.default_rng(3)
    out = {
        (a, k, r): (bool(rng.random() < 0.8), float(rng.choice([50.0, 200.0])))
        for a in ba.ARMS
        for k, _ in pts
        for r in range(4)
    }
    whole, every = _logging(out, {})
    full = ba.run_rounds(pts, 4, whole)
    log: dict = {}
    killed, first = _logging(out, log, kill_after=len(every) // 2)
    with pytest.raises(KeyboardInterrupt):
        ba.run_rounds(pts, 4, killed)
    resume, rest = _logging(out, log)
    resumed = ba.run_rounds(pts, 4, resume)
    assert _same(ba.table(resumed), ba.table(full))
    assert len(first) == len(every) // 2 and sorted(first + rest) == sorted(every)
    assert sum(t["points_open"] for t in ba.table(full)) == 0


def test_both_rules_draw_the_same_offsets_exactly_when_the_wide_ones_are_within_one_sigma():
    paper, wide = ("paper", "150N", "m01_2ms"), ("wide", "150N", "m01_2ms")
    same = 0
    for seed in range(2000):
        w = ba.perturbation_of(wide, seed)
        inside = max(abs(w.dx_mm), abs(w.dy_mm)) <= 0.35
        assert (ba.perturbation_of(paper, seed) == w) == inside
        same += inside
    assert 0.6 < same / 2000 < 0.72  # (P(|z| < 1) / P(|z| < 1.4)) ** 2 = 0.66


def test_the_paper_arm_takes_the_wide_arms_episode_of_the_same_offsets():
    wide, paper = ("wide", "150N", "m01_2ms"), ("paper", "150N", "m01_2ms")
    (i, _), (j, _) = _points()  # i: repetition 0's offsets differ; every other one the same
    out = {(a, k, r): (True, 10.0) for a in (wide, paper) for k in (i, j) for r in range(3)}
    out[(wide, i, 0)] = (False, 170.0)  # offsets the paper's bound rejects
    out[(wide, j, 1)] = (False, 170.0)  # the same offsets in both: the same failure
    simulate, asked = _served(out)
    led = ba.run_rounds(_points(), 3, simulate, arms=(wide, paper))
    # i: the paper arm's own repetition 0, then its own 1 and 2 (wide closed i); j: wide's
    assert sorted((k, r) for a, k, r, _ in asked if a == paper) == [(i, 0), (i, 1), (i, 2)]
    assert led.rows[paper][j] == led.rows[wide][j] and led.rows[paper][j][1] is led.rows[wide][j][1]
    assert [t["episodes_simulated"] for t in ba.table(led)] == [3, 3]
    assert [t["points_all_success"] for t in ba.table(led)] == [0, 1]


def test_expected_sequential_episodes_against_every_order():
    for n, k in ((4, 2), (5, 3), (4, 4), (3, 0)):
        for reps in range(1, n + 1):
            orders = list(itertools.permutations([True] * k + [False] * (n - k)))
            brute = np.mean([next((t + 1 for t in range(reps) if not o[t]), reps) for o in orders])
            assert ba.expected_sequential_episodes(k, n, reps) == pytest.approx(brute)
    assert ba.expected_sequential_episodes(19, 20, 20) == pytest.approx(21 / 2)
    assert ba.expected_sequential_episodes(20, 20, 20) == 20
    with pytest.raises(ValueError):
        ba.expected_sequential_episodes(3, 2, 2)


def test_the_maps_cost_on_the_sub_grid():
    est = ba.map_estimate(ba.sub_grid(), 20)
    assert est["points"] == len(ba.sub_grid()) == 14 * 15
    # the committed map closes a point at its 2nd failure, so fewer than 20 episodes each
    assert est["episodes_without_closing"] <= 20 * est["points"]
    assert 20 * est["points_all_success"] < est["episodes"] < est["episodes_without_closing"]
    thin = ba.map_estimate(ba.sub_grid(2), 20)
    assert thin["points"] == 7 * 8 and thin["episodes"] < est["episodes"]


def test_the_committed_map_agrees_with_its_arm_of_the_committed_table():
    """docs/runs/paper-map (today's defaults) and the arm paper/150N/m0_1ms_res05 of
    docs/runs/band-arms ran the same episodes (the map's seeds), so the same points are at
    20 of 20 on the thinned sub-grid."""
    table = json.loads((ROOT / "docs" / "runs" / "band-arms" / "table.json").read_text())
    arm = next(r for r in table if (r["perturbation"], r["stop"], r["contact"]) == ba.MAP_ARM)
    assert ba.map_estimate(ba.sub_grid(2), 20)["points_all_success"] == arm["points_all_success"]


def test_sub_grid_is_the_band_at_phi_0():
    pts = np.array([p for _, p in ba.sub_grid()])
    assert set(pts[:, 2]) == {0.0}
    assert pts[:, 0].min() >= -3 and pts[:, 0].max() <= 1
    assert pts[:, 1].min() >= 10 and pts[:, 1].max() <= 30
    assert math.isclose(pts[:, 0].min(), -2.941176, abs_tol=1e-5)


@pytest.mark.drake
def test_two_real_arms_on_one_point_logged_and_resumed(tmp_path):
    pytest.importorskip("pydrake")
    arms = (PAPER_M01, ("paper", "150N", "m0_1ms"))
    names = {a: "-".join(a) for a in arms}
    confs = {names[a]: ba.arm_config(*a) for a in arms}
    log = tmp_path / "band.jsonl"
    pts = [p for p in ba.sub_grid() if abs(p[1][0] + 0.588235) < 1e-5 and p[1][1] > 28][:1]
    sim = ba.LoggedPool(confs, names, log, 1, run=True)
    try:
        led = ba.run_rounds(pts, 2, sim, arms=arms)
    finally:
        sim.close()
    rows = log.read_text().splitlines()
    assert 2 <= len(rows) <= 4
    again = ba.run_rounds(pts, 2, ba.LoggedPool(confs, names, log, 1, run=False), arms=arms)
    assert ba.table(again) == ba.table(led)
    for a in arms:
        (i, _) = pts[0]
        got = led.rows[a][i]
        assert [r["seed"] for r in got] == [episode_seed(0, "naive", i, r) for r in range(len(got))]
        assert all(r["config"] == names[a] and r["cpu_s"] > 0 for r in got)
    assert bf.key(led.rows[arms[0]][i][0]) == bf.key(led.rows[arms[1]][i][0])


def test_an_archived_log_is_read_compressed_and_its_arms_matched_by_prefix(tmp_path):
    import gzip

    rows = [
        {
            "config": "paper-150N-m0_1ms-aaaaaaaaaaaa",
            "x_mm": 0.0,
            "theta_deg": 10.0,
            "phi_deg": 0.0,
            "seed": 1,
        },
        {
            "config": "wide-none-m01_2ms-bbbbbbbbbbbb",
            "x_mm": 0.0,
            "theta_deg": 10.0,
            "phi_deg": 0.0,
            "seed": 1,
        },
    ]
    log = tmp_path / "band_arms.jsonl.gz"
    log.write_bytes(gzip.compress("".join(json.dumps(r) + "\n" for r in rows).encode()))
    done = bf.read_log(log)
    assert {n for n, _ in done} == {r["config"] for r in rows}
    names = {arm: "-".join(arm) + "-ffffffffffff" for arm in ba.ARMS}
    matched = ba.archived_names(done, names)
    assert matched[("paper", "150N", "m0_1ms")] == "paper-150N-m0_1ms-aaaaaaaaaaaa"
    assert matched[("wide", "none", "m01_2ms")] == "wide-none-m01_2ms-bbbbbbbbbbbb"
    # m0_1ms is not a prefix of m0_1ms_res05's name: that arm is not in the archive
    assert matched[("paper", "150N", "m0_1ms_res05")] == "paper-150N-m0_1ms_res05-ffffffffffff"
    # an arm the archive lacks keeps today's name (its points are then simply not logged)
    assert matched[("paper", "none", "m0_1ms")] == "paper-none-m0_1ms-ffffffffffff"


def test_contacts_option_runs_only_those_arms(capsys):
    assert ba.main(["--every", "4", "--reps", "2", "--estimate", "--contacts", "m0_1ms_res05"]) == 0
    assert "x 2 repetitions x 4 arms" in capsys.readouterr().out
    assert ba.main(["--every", "4", "--reps", "2", "--estimate"]) == 0
    assert "x 2 repetitions x 12 arms" in capsys.readouterr().out
