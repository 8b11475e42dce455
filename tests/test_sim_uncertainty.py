"""The model's unknowns drawn per episode, and the weld and ``nominal`` reproducing today.

The draw itself is pure numpy (fast). The Drake tests run episodes on the default cell:
``tests/data/weld_episodes_0d13b50.json`` holds four episodes' results computed on the code
at commit 0d13b50 (before the compliant grasp and the unknowns existed), with
``EpisodeRunner().run(params, seed).to_dict()`` less the wall time.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from pih_drake.config import ConfigError
from pih_drake.sim.perturbation import sample_perturbation
from pih_drake.sim.settings import load_sim_settings
from pih_drake.sim.tcp_force import low_pass_step, tcp_wrench
from pih_drake.sim.uncertainty import (
    UNKNOWNS,
    ModelDraw,
    UncertaintyConfig,
    draw_unknowns,
    taught_hole_offset,
)

WELD_EPISODES = Path(__file__).parent / "data" / "weld_episodes_0d13b50.json"
CALM_OFF = {"deep_success_depth_m": None}  # the settings of 0d13b50 had no calm rule


def drawn(**ranges) -> UncertaintyConfig:
    """The default ranges, drawn, with ``ranges`` replacing some (None: not drawn)."""
    return dataclasses.replace(load_sim_settings().uncertainty, mode="drawn", **ranges)


def only(**ranges) -> UncertaintyConfig:
    """Drawn, with only the unknowns named in ``ranges``."""
    return UncertaintyConfig(mode="drawn", **{n: ranges.get(n) for n in UNKNOWNS})


def test_the_default_draws_and_nominal_draws_nothing_whatever_the_ranges():
    default = load_sim_settings().uncertainty
    assert default.mode == "drawn" and not draw_unknowns(default, 0).is_nominal
    config = dataclasses.replace(default, mode="nominal")
    for seed in (0, 1, 2**31):
        d = draw_unknowns(config, seed)
        assert d == ModelDraw() and d.is_nominal and d.as_dict() == {}
    assert config.ranges() == {}


def test_draw_is_deterministic_per_seed_and_differs_between_seeds():
    config = drawn()
    a, b = draw_unknowns(config, 12345), draw_unknowns(config, 12345)
    assert a == b
    assert draw_unknowns(config, 12346) != a


def test_every_unknown_stays_within_its_range_over_many_seeds():
    config = drawn()
    values = {n: [] for n in UNKNOWNS}
    for seed in range(2000):
        for n, v in draw_unknowns(config, seed).as_dict().items():
            values[n].append(v)
    for n in UNKNOWNS:
        lo, hi = getattr(config, n)
        v = np.array(values[n])
        assert len(v) == 2000 and v.min() >= lo and v.max() <= hi
        # uniform over the range: both ends' tenths are visited
        assert v.min() < lo + 0.1 * (hi - lo) and v.max() > hi - 0.1 * (hi - lo)


def test_one_unknown_draws_the_same_value_whether_the_others_are_drawn_or_not():
    all_on = draw_unknowns(drawn(), 99)
    alone = draw_unknowns(only(mu=drawn().mu), 99)
    assert alone.mu == all_on.mu
    assert alone.as_dict() == {"mu": all_on.mu}


def test_a_degenerate_range_fixes_the_value():
    d = draw_unknowns(only(grasp_tilt_deg=(0.5, 0.5), hole_x_mm=(-0.1, -0.1)), 3)
    assert d.grasp_tilt_deg == 0.5 and d.hole_x_mm == -0.1
    assert d.moves_grasp and d.moves_hole


def test_the_draw_does_not_touch_the_grasp_perturbation_stream():
    before = sample_perturbation(42)
    draw_unknowns(drawn(), 42)
    assert sample_perturbation(42) == before  # its own generator, not the seed's


def test_a_reversed_range_is_a_one_line_error_naming_the_field(tmp_path):
    f = tmp_path / "sim.yaml"
    f.write_text("uncertainty:\n  mode: drawn\n  mu: [0.5, 0.2]\n")
    with pytest.raises(ConfigError) as e:
        load_sim_settings(f)
    msg = str(e.value)
    assert "\n" not in msg and "mu" in msg and "low <= high" in msg


def test_an_unknown_mode_is_a_one_line_error(tmp_path):
    f = tmp_path / "sim.yaml"
    f.write_text("uncertainty:\n  mode: sometimes\n")
    with pytest.raises(ConfigError) as e:
        load_sim_settings(f)
    assert "\n" not in str(e.value) and "mode" in str(e.value)


def test_taught_hole_offset_moves_and_turns_the_frame_by_the_draw():
    assert np.array_equal(taught_hole_offset(ModelDraw()), np.eye(4))
    X = taught_hole_offset(ModelDraw(hole_x_mm=0.1, hole_y_mm=-0.2, hole_tilt_x_deg=0.25))
    assert np.allclose(X[:3, 3], [1e-4, -2e-4, 0.0])
    angle = math.degrees(math.acos(X[:3, 2] @ [0.0, 0.0, 1.0]))  # the bore axis turned
    assert angle == pytest.approx(0.25)
    assert np.allclose(X[:3, :3] @ X[:3, :3].T, np.eye(3))


def test_low_pass_step_converges_to_a_constant_input_with_its_time_constant():
    y, dt, tau = np.zeros(3), 1e-3, 8e-3
    for _ in range(8):  # one time constant (backward Euler: a little faster than 63 %)
        y = low_pass_step(y, np.array([100.0, 0.0, 0.0]), dt, tau)
    assert 60.0 < y[0] < 66.0
    assert np.array_equal(low_pass_step(np.zeros(3), np.ones(3), dt, 0.0), np.ones(3))


def test_tcp_wrench_inverts_the_jacobian_transpose():
    rng = np.random.default_rng(0)
    J = rng.normal(size=(6, 6))
    w = np.array([0.1, -0.2, 0.3, 10.0, -20.0, 30.0])
    assert np.allclose(tcp_wrench(J, J.T @ w), w)


# --- Drake: episodes ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def runner():
    """The fixed model (the weld, nothing drawn) of the pinned episodes."""
    from tests.fixed_model import fixed_runner

    return fixed_runner()


def _plain(d: dict) -> dict:
    return {k: None if isinstance(v, float) and math.isnan(v) else v for k, v in d.items()}


@pytest.mark.drake
def test_the_weld_and_nominal_reproduce_todays_episodes_bit_for_bit(runner):
    from pih_drake.params import ActionParams

    assert runner.scenario.gripper.grasp is None  # the weld, nothing drawn
    assert runner.settings.uncertainty.mode == "nominal"
    from pih_drake.sim.runner import EpisodeRunner

    # 0d13b50 had no calm rule: with it off the episodes are the same to the bit
    then = EpisodeRunner(runner.scenario, dataclasses.replace(runner.settings, **CALM_OFF))
    for case in json.loads(WELD_EPISODES.read_text()):
        params = ActionParams(*case["params"])
        r = then.run(params, seed=case["seed"])
        got = _plain(r.to_dict())
        got.pop("wall_time_s")
        assert got == case["result"], case["params"]
        assert r.diagnostics == {}
        if r.success:  # the calm rule only stops a success sooner
            now = runner.run(params, seed=case["seed"])
            assert (now.success, now.reason) == (True, r.reason)
            assert now.sim_time_s < r.sim_time_s and now.decided_by == "deep_calm"


@pytest.mark.drake
def test_a_drawn_friction_changes_the_wedged_episode_and_is_recorded(runner):
    from pih_drake.params import ActionParams
    from pih_drake.sim.runner import EpisodeRunner

    leader = json.loads(WELD_EPISODES.read_text())[0]  # stops at 150.3 N with the weld
    settings = dataclasses.replace(runner.settings, uncertainty=only(mu=(0.05, 0.05)))
    low = EpisodeRunner(runner.scenario, settings).run(
        ActionParams(*leader["params"]), seed=leader["seed"]
    )
    assert low.diagnostics == {"draw": {"mu": 0.05}}
    assert leader["result"]["reason"] == "excessive_force"
    assert low.peak_force_N < 140.0 and low.reason == "inserted"


@pytest.mark.drake
def test_the_compliant_grasp_inserts_the_welds_wedged_episode_and_records_its_slip(runner):
    from pih_drake.cell.scenario import scenario_from_data
    from pih_drake.params import ActionParams
    from pih_drake.sim.runner import EpisodeRunner

    leader = json.loads(WELD_EPISODES.read_text())[0]  # the weld: stopped at 150.3 N
    compliant = EpisodeRunner(scenario_from_data({}), runner.settings)  # the default cell
    r = compliant.run(ActionParams(*leader["params"]), seed=leader["seed"])
    assert r.success and r.peak_force_N < 100.0  # the pads gave instead of the arm
    slip = r.diagnostics["grasp_slip_pivot_deg"]
    assert 0.0 < abs(slip) < 20.0 and "grasp_slip_axial_mm" in r.diagnostics


@pytest.mark.drake
def test_a_pipe_pressed_on_the_entry_face_slides_in_the_pads_and_is_held_there(runner):
    # the stick points follow the slide in an episode: the pipe jams at the palm, and the
    # pads' set point stands within the elastic range of where the pipe slid to
    from pih_drake.cell.grasp import grasp_reach, palm_gap_m
    from pih_drake.cell.scenario import scenario_from_data
    from pih_drake.params import ActionParams
    from pih_drake.sim.runner import EpisodeRunner

    compliant = EpisodeRunner(scenario_from_data({}), runner.settings)  # nominal: no draw
    r = compliant.run(ActionParams(5.0, 0.0, 0.0), seed=3)  # straight onto the entry face
    assert r.reason == "jammed"
    stick, (axial, _) = compliant._rig.stick, compliant._rig.cell.grasp_dofs
    x = axial.get_translation(compliant._rig.plant_context)
    assert stick.slips > 0 and x == pytest.approx(-palm_gap_m(compliant.scenario), abs=1e-4)
    assert stick.s[0] == pytest.approx(
        x + grasp_reach(compliant.scenario.gripper.grasp)[0], abs=1e-5
    )
    assert r.diagnostics["grasp_slip_axial_mm"] == pytest.approx(-x * 1e3)
