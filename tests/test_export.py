import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pih_drake.export import (
    build_export,
    main,
    parse_urscript,
    pose_vector,
    to_json,
    to_json_data,
    to_urscript,
)
from pih_drake.kinematics import fk, pose_error
from pih_drake.params import ActionParams
from pih_drake.scenario import load_scenario
from pih_drake.trajectory import PlanningError, plan_insertion


@pytest.fixture(scope="module")
def ex():
    return build_export(ActionParams(1.2, 12.0, 0.0))


def test_json_joint_angles_reproduce_the_tcp_poses(ex):
    data = json.loads(to_json(ex))
    q = np.array(data["joint_positions"])
    X_BT = np.array(data["tcp_poses"])
    X_FT = np.array(data["cell"]["X_FT"])
    dp, dr = pose_error(fk(q) @ X_FT, X_BT)
    assert dp.max() < 1e-9 and dr.max() < 1e-9
    # ... and the TCP poses put the pipe where the planned path says, in the exported cell.
    X_BH, X_TP = np.array(data["cell"]["X_BH"]), np.array(data["cell"]["X_TP"])
    path = plan_insertion(ActionParams(**data["parameters"]))
    t = np.array(data["times"])
    np.testing.assert_allclose(X_BT @ X_TP, X_BH @ path.poses_at(t), atol=1e-12)
    np.testing.assert_allclose(np.array(data["pipe_poses_in_H"]), path.poses_at(t), atol=1e-15)


def test_json_metadata_names_parameters_units_cell_and_segments(ex):
    data = to_json_data(ex)
    assert data["format"] == "pih_drake.insertion" and data["version"] == 1
    assert data["parameters"] == {"x_mm": 1.2, "theta_deg": 12.0, "phi_deg": 0.0, "y_mm": 10.0}
    assert data["units"]["length"] == "m" and data["units"]["angle"] == "rad"
    assert data["cell"]["pipe"]["radius_m"] == 0.006
    assert [s["name"] for s in data["segments"]] == ["approach", "rotation", "insertion"]
    assert data["segments"][-1]["t_end"] == data["duration_s"]
    assert 0 <= data["times"][-1] - data["duration_s"] < 1 / 125
    np.testing.assert_allclose(np.diff(data["times"]), 1 / 125)
    assert data["rate_hz"] == 125.0 and data["robot"]["ik_branch_name"].startswith("shoulder")
    n = len(data["times"])
    assert np.array(data["joint_positions"]).shape == (n, 6)
    assert np.array(data["tcp_pose_vectors"]).shape == (n, 6)


def test_pose_vectors_are_ur_axis_angle_of_the_tcp_poses(ex):
    v = pose_vector(ex.joints.X_BT)
    np.testing.assert_allclose(v[:, :3], ex.joints.X_BT[:, :3, 3])
    R = Rotation.from_rotvec(v[:, 3:]).as_matrix()
    np.testing.assert_allclose(R, ex.joints.X_BT[:, :3, :3], atol=1e-12)


def test_urscript_numbers_read_back_match_the_joint_and_tcp_path(ex):
    text = to_urscript(ex)
    t, q = parse_urscript(text)
    np.testing.assert_allclose(t, ex.times, atol=1e-9)
    np.testing.assert_allclose(q, ex.q, atol=1e-9)
    dp, dr = pose_error(fk(q) @ ex.scenario.X_FT, ex.joints.X_BT)
    assert dp.max() < 1e-9 and dr.max() < 1e-9
    lines = text.splitlines()
    assert lines[0] == "def pih_insertion():" and lines[-1] == "end"
    assert sum(ln.strip().startswith("servoj(") for ln in lines) == len(ex.times) - 1
    assert sum("movement" in ln and "textmsg" in ln for ln in lines) == 3
    assert "set_tcp(p[0.0000000000, 0.0000000000, 0.1500000000," in text


def test_500_hz_export_for_e_series_and_other_rates_rejected():
    ex5 = build_export(ActionParams(-2.0, 20.0, 45.0), rate_hz=500.0)
    t, q = parse_urscript(to_urscript(ex5))
    assert np.allclose(np.diff(t), 0.002)
    np.testing.assert_allclose(q, ex5.q, atol=1e-9)
    with pytest.raises(PlanningError, match=r"rate_hz must be a controller rate \(125, 500\)"):
        build_export(ActionParams(0.0, 0.0), rate_hz=200.0)


def test_cli_writes_a_json_file(tmp_path):
    out = tmp_path / "ins.json"
    cmd = [sys.executable, "-m", "pih_drake.export", "--x", "1.2", "--theta", "12", "--phi", "0"]
    r = subprocess.run(
        cmd + ["--format", "json", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=Path(__file__).resolve().parents[1],
    )
    assert r.returncode == 0, r.stderr
    data = json.loads(out.read_text())
    assert data["parameters"]["theta_deg"] == 12.0 and len(data["times"]) > 100


def test_cli_prints_urscript_and_rejects_bad_parameters(capsys):
    assert main(["--x", "-0.87", "--theta", "5", "--format", "urscript"]) == 0
    out = capsys.readouterr()
    assert out.out.startswith("def pih_insertion():") and out.err == ""
    assert "ideal parts enter the bore." in out.out
    assert main(["--x", "1.2", "--theta", "nan"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: theta_deg must be in [0, 30]") and err.count("\n") == 1
    assert main(["--x", "7", "--theta", "5"]) == 2
    assert "x_mm must be in [-5, 5], got 7.0" in capsys.readouterr().err


def test_cli_reports_an_unreachable_cell_in_one_line(tmp_path, capsys):
    sc = tmp_path / "far.yaml"
    sc.write_text("poses:\n  X_WH: {translation: [1.5, 0.0, 0.2], rpy_deg: [0.0, -90.0, 0.0]}\n")
    assert main(["--x", "0", "--theta", "5", "--scenario", str(sc)]) == 2
    err = capsys.readouterr().err
    assert "out of reach of the UR5" in err and err.count("\n") == 1


def test_cli_warns_when_ideal_parts_would_hit_the_entry_face(capsys):
    # x + y sin(theta) = 1.2 + 10 sin(12 deg) = 3.28 mm > 0.4 mm clearance.
    assert main(["--x", "1.2", "--theta", "12", "--format", "urscript"]) == 0
    out = capsys.readouterr()
    assert out.err.startswith("warning: movement 3 runs +3.279 mm off the bore axis")
    assert "ideal parts hit the entry face!" in out.out
    ex = build_export(ActionParams(1.2, 12.0, 0.0))
    assert to_json_data(ex)["ideal_path"]["ideal_parts_enter_bore"] is False


def test_export_uses_the_given_cell(tmp_path):
    sc = load_scenario()
    ex = build_export(ActionParams(0.5, 8.0, 11.25), sc)
    assert np.array_equal(np.array(to_json_data(ex)["cell"]["X_BH"]), sc.X_BH)
