"""benchmarks/bench_real_cell.py: its configurations, seeds and sequential test."""

import pytest

from benchmarks import bench_real_cell as B
from pih_drake.sim.uncertainty import UNKNOWNS


def test_the_sequential_test_decides_only_when_the_interval_clears_the_target():
    assert B.decide(17, 20, 0.99) == "below"  # Wilson upper 0.95
    assert B.decide(20, 20, 0.99) == ""  # 20 of 20 cannot show 99 %
    assert B.decide(400, 400, 0.99) == "above"
    assert B.decide(19, 20, 0.5) == "above"


def test_point_seeds_start_with_the_known_failures_and_never_repeat():
    seeds = B.point_seeds((7, 900000243), 5)
    assert seeds == [7, 900000243, 0, 1, 2]
    assert B.point_seeds((2, 5), 4) == [2, 5, 0, 1]
    assert len(set(B.point_seeds((3,), 40))) == 40


def test_each_one_at_a_time_config_fixes_one_unknown_at_an_end_of_its_range():
    assert len(B.config_names()) == 4 + 2 * len(UNKNOWNS)
    scenario, settings = B.make_setup("mu_hi")
    u = settings.uncertainty
    assert scenario.gripper.grasp is not None and u.mode == "drawn"
    assert u.mu == (0.51, 0.51) and u.ranges() == {"mu": [0.51, 0.51]}
    weld, nominal = B.make_setup("weld")
    assert weld.gripper.grasp is None and nominal.uncertainty.mode == "nominal"
    _, tcp = B.make_setup("weld_tcp")  # the robot's stop instead of the contact-force stop
    assert tcp.tcp_force_limit_N == nominal.force_limit_N and tcp.force_limit_N == 1e6
    with pytest.raises(ValueError, match="unknown configuration"):
        B.make_setup("friction_hi")


def test_a_log_that_holds_every_pair_is_resumed_without_running_an_episode(tmp_path, capsys):
    import json

    log = tmp_path / "real_cell.jsonl"
    rows = [
        {
            "config": "weld",
            "point": "leader",
            "seed": s,
            "success": s not in (3, 4, 5),
            "reason": "r",
            "peak_force_N": 10.0 + s,
            "wall_time_s": 0.1,
            "diagnostics": {},
        }
        for s in range(20)
    ]
    log.write_text("".join(json.dumps(r) + "\n" for r in rows))
    assert B.main(["--log", str(log), "--configs", "weld", "--points", "leader"]) == 0
    out = capsys.readouterr()
    assert "1 of 1 (configuration, point) pairs" in out.err
    assert "| leader | 17/20 below, peak 29 N |" in out.out
    assert len(log.read_text().splitlines()) == 20  # nothing appended


def test_the_region_block_holds_the_certified_sets_and_counts_only_points_passing_every_episode(
    tmp_path, capsys
):
    import json

    block = B.region_points()
    assert len(block) == 36 and {"r1830", "r1486", "r1585"} <= set(block)
    # r1830 passes 10 of 10, r1486 fails at its 4th, r1585 has only 9 episodes (open)
    rows = [
        {"config": "drawn", "point": p, "seed": s, "success": ok, "reason": "r",
         "peak_force_N": 1.0, "wall_time_s": 0.1, "diagnostics": {}}
        for p, oks in (("r1830", [True] * 10), ("r1486", [True] * 3 + [False]),
                       ("r1585", [True] * 9))
        for s, ok in enumerate(oks)
    ]  # fmt: skip
    assert B.region_table(rows, 10).splitlines()[2] == "| drawn | 1 of 3 | 1 | 0 | 23 | 0.10 s |"
    log = tmp_path / "region.jsonl"
    log.write_text("".join(json.dumps(r) + "\n" for r in rows))
    # a log already holding one pair of each point named: nothing is run
    argv = ["--log", str(log), "--configs", "drawn", "--region"]
    rows_all = rows + [
        {**rows[0], "point": p} for p in block if p not in ("r1830", "r1486", "r1585")
    ]
    log.write_text("".join(json.dumps(r) + "\n" for r in rows_all))
    assert B.main(argv) == 0
    assert "| drawn | 1 of 36 |" in capsys.readouterr().out
