"""The quasi-static peg-in-hole prediction (benchmarks.lib.quasistatic_model) on hand-checked cases."""

import math

import numpy as np
import pytest

from benchmarks.lib import quasistatic_model as qs

D_PEG, D_HOLE = 0.012, 0.0128  # the cell's pipe and bore (clearance 0.4 mm)


def rig(L=0.0, mu=0.3, kx=1e4, kt=10.0):
    return qs.Rig(D_PEG, D_HOLE, kx, kt, L, mu)


def run(r, theta0_deg, gap=0.05e-3, depth=0.03, step=1e-5):
    """Start as the Drake rig does: corner `gap` from the wall, deepest point above the face."""
    th0 = math.radians(theta0_deg)
    x0 = -r.R + r.r * math.cos(th0) + gap
    zc0 = -r.r * math.sin(th0) - 0.5e-3 - r.L_m * math.cos(th0)
    return qs.trajectory(r, th0, x0, np.arange(zc0, zc0 + depth, step))


def test_clearance_definitions():
    r = rig()
    assert r.clearance_m == pytest.approx(0.4e-3)
    assert r.clearance_ratio == pytest.approx(0.8 / 12.8)


def test_two_point_length_by_hand():
    # theta = 8 deg: (12.8 - 12 cos 8) / sin 8 = 0.91678 / 0.139173 = 6.5874 mm.
    assert qs.two_point_length(D_PEG, D_HOLE, math.radians(8)) == pytest.approx(6.5874e-3, rel=1e-4)
    # small angle: 2c / theta = 0.8 mm / 0.139626 = 5.7296 mm; exact is longer by ~d theta / 2
    small = qs.two_point_length_small_angle(D_PEG, D_HOLE, math.radians(8))
    assert small == pytest.approx(5.7296e-3, rel=1e-4)
    th = math.radians(2)
    approx = 0.8e-3 / th + D_PEG * th / 2
    assert qs.two_point_length(D_PEG, D_HOLE, th) == pytest.approx(approx, rel=1e-3)


def test_wedging_range_by_hand():
    # mu 0.5: d sqrt(1.25) = 13.4164 mm; arccos(12.8 / 13.4164) = 17.44 deg around atan 0.5
    lo, hi = qs.wedging_angle_range(D_PEG, D_HOLE, 0.5)
    assert math.degrees(lo) == pytest.approx(26.565 - 17.44, abs=0.02)
    assert math.degrees(hi) == pytest.approx(26.565 + 17.44, abs=0.02)
    # at the range's ends two-point contact starts exactly at l = mu d
    for th in (lo, hi):
        assert qs.two_point_length(D_PEG, D_HOLE, th) == pytest.approx(0.5 * D_PEG, rel=1e-9)
    # no wedging at all below mu = sqrt(D^2/d^2 - 1) = 0.3712 (large clearance ratio)
    assert qs.wedging_angle_range(D_PEG, D_HOLE, 0.37) is None
    assert qs.wedging_angle_range(D_PEG, D_HOLE, 0.372) is not None
    # Whitney's small-angle threshold (D - d) / (mu d) = 0.8 / 6 rad = 7.64 deg: below the exact
    assert qs.wedging_angle_small_angle(D_PEG, D_HOLE, 0.5) == pytest.approx(0.8 / 6)
    assert qs.wedging_angle_small_angle(D_PEG, D_HOLE, 0.0) == math.inf


def test_no_friction_never_wedges_or_jams():
    r = rig(L=0.05, mu=0.0)
    for th in (3, 8, 16):
        t = run(r, th)
        assert "two-point" in set(t["phase"])
        assert not ({"wedged", "jammed"} & set(t["phase"]))
        two = t["phase"] == "two-point"
        # without friction the insertion force is the edge normal's axial part: f2 sin(theta)
        np.testing.assert_allclose(
            t["Fz_N"][two], t["f2_N"][two] * np.sin(t["theta_rad"][two]), rtol=1e-9
        )
    assert not qs.wedging_possible(1e-6, 0.0, D_PEG)


def test_one_point_force_equals_spring_reaction():
    r = rig(L=0.02, mu=0.3)
    t = run(r, 8.0)
    one = np.flatnonzero(t["phase"] == "one-point B")
    assert len(one) > 5
    i = one[len(one) // 2]
    th, f2 = t["theta_rad"][i], t["f2_N"][i]
    assert f2 > 0 and t["f1_N"][i] == 0
    # lateral: the spring pushes back what the edge's normal and friction push sideways
    assert t["Fx_N"][i] == pytest.approx(f2 * (math.cos(th) - 0.3 * math.sin(th)), rel=1e-6)
    # moment about C: the edge force acts l behind the tip: M = f2 (l - L + mu r)
    assert t["M_Nm"][i] == pytest.approx(f2 * (t["l_m"][i] - 0.02 + 0.3 * r.r), rel=1e-6)
    # the edge stays on the peg's side (gap zero)
    x_c = t["x_c_m"][i]
    z_c = t["z_tip_m"][i] - 0.02 * math.cos(th)
    assert qs.gaps(r, x_c, z_c, th)[1] == pytest.approx(0.0, abs=1e-9)


def test_one_point_force_matches_small_angle_formula():
    # f2 ~ (x_T0 + l theta0 - c) / (1/K_x + (l - L)(l - L + mu r) / K_theta) at small angles
    r = rig(L=0.0, mu=0.3, kx=1e4, kt=10.0)
    th0 = math.radians(2.0)
    x0 = 0.0  # tip centred: the edge meets the side at l = c / theta0 = 11.46 mm
    t = qs.trajectory(r, th0, x0, np.arange(-0.001, 0.013, 1e-5))
    i = np.flatnonzero(t["phase"] == "one-point B")[-1]
    length = t["l_m"][i]
    delta = x0 + length * th0 - r.clearance_m - r.r * (1 - math.cos(th0))
    f_small = delta / (1 / r.K_x_N_m + length * (length + r.mu * r.r) / r.K_theta_Nm_rad)
    assert t["f2_N"][i] == pytest.approx(f_small, rel=0.03)
    onset = qs.events(t)["one_point_depth_m"]
    l1 = (r.R - r.r * math.cos(th0)) / math.sin(th0)  # side length where the edge meets it
    assert onset == pytest.approx(l1 * math.cos(th0) - r.r * math.sin(th0), abs=1.5e-5)


def test_two_point_state_obeys_geometry_and_force_rises():
    r = rig(L=0.0, mu=0.3)
    t = run(r, 8.0)
    two = np.flatnonzero(t["phase"] == "two-point")
    th, length = t["theta_rad"][two], t["l_m"][two]
    np.testing.assert_allclose(length * np.sin(th) + D_PEG * np.cos(th), D_HOLE, atol=1e-10)
    assert np.all(np.diff(th) < 0)  # the peg straightens as it goes in
    ev = qs.events(t)
    # tilt kept through the short one-point phase: onset near the rigid-geometry length
    assert ev["l_two_point_m"] == pytest.approx(
        qs.two_point_length(D_PEG, D_HOLE, math.radians(8)), rel=0.01
    )
    fz = t["Fz_N"][two]
    assert fz[50] > 5 * max(t["Fz_N"][two[0] - 1], 0.1)  # insertion force rises in two-point
    # more friction, more force at the same depth
    t5 = run(rig(L=0.0, mu=0.5), 7.0)
    t1 = run(rig(L=0.0, mu=0.1), 7.0)
    k = np.flatnonzero(t5["phase"] == "two-point")[100]
    assert t5["Fz_N"][k] > 2 * t1["Fz_N"][k]


def test_wedging_when_two_point_starts_shallower_than_mu_d():
    t = run(rig(L=0.0, mu=0.5), 12.0)  # l2 = 5.11 mm < mu d = 6 mm
    ev = qs.events(t)
    assert ev["stall"] == "wedged"
    assert ev["l_two_point_m"] < 0.5 * D_PEG
    assert np.isinf(t["Fz_N"][-1])
    assert qs.events(run(rig(L=0.0, mu=0.3), 12.0))["stall"] == ""  # mu d = 3.6 mm < 4.45 mm


def test_far_compliance_centre_jams():
    r = rig(L=0.05, mu=0.3)
    th = math.radians(12.0)
    # sin th [(1 - mu^2)(L sin th + r cos th) + 2 mu (L cos th - r sin th)] by hand:
    # 0.20791 * [0.91 * 0.016265 + 0.6 * 0.047660] = 9.023 mm, above l2 = 5.11 mm
    assert qs.jam_length(r, th) == pytest.approx(9.023e-3, rel=1e-3)
    small = math.radians(1.0)  # small angles: theta ((1 - mu^2) r + 2 mu L)
    assert qs.jam_length(r, small) == pytest.approx(small * (0.91 * 0.006 + 0.6 * 0.05), rel=0.03)
    assert qs.jam_length(r, th) > qs.two_point_length(D_PEG, D_HOLE, th)
    assert qs.events(run(r, 12.0))["stall"] == "jammed"
    assert qs.events(run(rig(L=0.0, mu=0.3), 12.0))["stall"] == ""  # at the tip: no jam


def test_two_point_state_lies_on_the_jamming_line():
    # compliance centre at the tip, a small tilt: Whitney's small-angle line holds closely
    r = rig(L=0.0, mu=0.3)
    t = run(r, 3.5, depth=0.038)
    i = np.flatnonzero(t["phase"] == "two-point")[-1]
    fz = t["Fz_N"][i]
    m = t["M_Nm"][i] / (r.r * fz)
    line = qs.jamming_line_moment(r, t["l_m"][i], t["Fx_N"][i] / fz)
    assert m == pytest.approx(line, rel=0.05)


def test_bad_input_is_rejected():
    with pytest.raises(ValueError, match="peg_diameter_m"):
        qs.Rig(0.013, D_HOLE, 1e4, 10.0, 0.0, 0.3)
    with pytest.raises(ValueError, match="K_x_N_m"):
        qs.Rig(D_PEG, D_HOLE, 0.0, 10.0, 0.0, 0.3)
    with pytest.raises(ValueError, match="tip_x0_m"):
        qs.trajectory(rig(), 0.1, -0.001, np.array([0.0]))


def test_rig_cache_tag_follows_the_settings_not_the_variant_name():
    from benchmarks import quasistatic as rig_bench
    from pih_drake.cell.scenario import load_scenario

    cell = load_scenario()
    spelled_out = rig_bench.Variant(
        cell.contact.pipe.margin_m, cell.sim.time_step_s, cell.contact.pipe.resolution_hint_m
    )
    assert rig_bench.settings_tag(rig_bench.Variant(), 0.3) == rig_bench.settings_tag(
        spelled_out, 0.3
    )
    tags = {
        rig_bench.settings_tag(v, 0.3)
        for v in [
            rig_bench.Variant(),
            rig_bench.Variant(margin_m=1e-4, time_step_s=0.002),
            rig_bench.Variant(margin_m=1e-4),
            rig_bench.Variant(time_step_s=0.0005),
            rig_bench.Variant(resolution_hint_m=1e-3),
        ]
    }
    assert len(tags) == 5
    assert rig_bench.settings_tag(rig_bench.Variant(), 0.3) != rig_bench.settings_tag(
        rig_bench.Variant(), 0.5
    )


def test_force_at_25_mm_deviation_is_undefined_where_the_theory_jams():
    from benchmarks.quasistatic import fz25_deviation

    assert fz25_deviation(27.9, 27.1) == pytest.approx(0.8 / 27.1)
    assert fz25_deviation(51.3, None) is None  # the theory jams: it does not apply
    assert fz25_deviation(None, 27.1) == math.inf  # stalled where the theory slides on
