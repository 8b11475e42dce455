import numpy as np
import pytest

from pih_drake.cell.scenario import load_scenario
from pih_drake.config import ConfigError


def test_default_scenario_loads_with_design_numbers():
    s = load_scenario()
    assert s.pipe.radius_m == 0.006 and s.fitting.bore_radius_m == 0.0064
    assert s.clearance_m == pytest.approx(0.0004)


def test_hole_frame_axes_follow_the_design():
    X_WH = load_scenario().poses.X_WH.matrix()
    R = X_WH[:3, :3]
    np.testing.assert_allclose(R[:, 0], [0, 0, 1], atol=1e-12)  # x_H is world up
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)


def _write(tmp_path, text):
    p = tmp_path / "s.yaml"
    p.write_text(text)
    return p


def test_unknown_key_is_a_one_line_error(tmp_path):
    with pytest.raises(ConfigError, match=r"pipe.radius is not a known key") as e:
        load_scenario(_write(tmp_path, "pipe: {radius: 0.006}\n"))
    assert "\n" not in str(e.value)


def test_a_key_holding_a_newline_is_quoted_in_the_one_line_error(tmp_path):
    # found by the long fuzz profile: a run.json key "\n" split the message in two
    with pytest.raises(ConfigError, match=r"pipe\.'a\\nb' is not a known key") as e:
        load_scenario(_write(tmp_path, 'pipe: {"a\\nb": 1, "\\t": 2}\n'))
    assert "\n" not in str(e.value) and "\t" not in str(e.value)


def test_negative_clearance_is_rejected(tmp_path):
    with pytest.raises(ConfigError, match="clearance"):
        load_scenario(_write(tmp_path, "fitting: {bore_radius_m: 0.005}\n"))


def test_wrong_type_names_the_field(tmp_path):
    with pytest.raises(ConfigError, match=r"pipe.length_m must be a number"):
        load_scenario(_write(tmp_path, "pipe: {length_m: long}\n"))


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_scenario(tmp_path / "nope.yaml")


def test_default_grasp_is_compliant_and_weld_or_null_the_weld():
    from pih_drake.cell.scenario import (
        GRIP_FORCE_RANGE_N,
        GraspConfig,
        scenario_from_data,
        study_scenario,
        welded,
    )

    default = load_scenario()
    assert default.gripper.grasp == GraspConfig()  # the compliant grasp's defaults
    # a null meant the weld before; now it would keep the default: the file must say which
    with pytest.raises(ConfigError, match=r"gripper.grasp: null is ambiguous: say weld .* or \{\}"):
        scenario_from_data({"gripper": {"grasp": None}})
    assert scenario_from_data({"gripper": None}).gripper.grasp == GraspConfig()
    assert scenario_from_data({"gripper": {"grasp": "weld"}}).gripper.grasp is None
    with pytest.raises(ConfigError, match=r"gripper.grasp must be a mapping .* or weld"):
        scenario_from_data({"gripper": {"grasp": "welded"}})
    assert welded(default).gripper.grasp is None
    assert welded(default).pipe == default.pipe and welded(default).poses == default.poses
    assert study_scenario(None, "weld") == welded(default)
    assert study_scenario(None, "scenario") == default

    g = scenario_from_data({"gripper": {"grasp": {}}}).gripper.grasp
    assert GRIP_FORCE_RANGE_N[0] <= g.grip_force_N <= GRIP_FORCE_RANGE_N[1]
    assert g.axial_slip_N == pytest.approx(2 * g.pad_mu * g.grip_force_N)
    assert g.pivot_slip_N_m == pytest.approx(g.pad_mu * g.grip_force_N * g.pad_contact_length_m / 2)


def test_a_calibrated_file_of_before_with_grasp_null_is_refused_in_one_line(tmp_path):
    p = tmp_path / "cell.yaml"
    p.write_text("arm: ur5\ngripper:\n  grasp_width_m: null\n  grasp: null\n")
    with pytest.raises(ConfigError) as e:
        load_scenario(p)
    msg = str(e.value)
    assert msg.startswith("cell.yaml: gripper.grasp: null is ambiguous") and "\n" not in msg


def test_a_scenario_written_out_loads_back_to_itself_weld_or_compliant(tmp_path):
    import yaml

    from pih_drake.cell.scenario import scenario_data, welded

    for sc in (load_scenario(), welded(load_scenario())):
        path = tmp_path / "cell.yaml"
        path.write_text(yaml.safe_dump(scenario_data(sc)))
        assert load_scenario(path) == sc


def test_grip_force_outside_the_2f85_range_is_a_one_line_error_naming_the_field(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text("gripper:\n  grasp:\n    grip_force_N: 300.0\n")
    with pytest.raises(ConfigError) as e:
        load_scenario(p)
    msg = str(e.value)
    assert "\n" not in msg and "gripper.grasp.grip_force_N" in msg and "[20, 235]" in msg
