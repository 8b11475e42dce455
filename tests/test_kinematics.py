import numpy as np
import pytest
import yaml

from pih_drake.cell.kinematics import (
    ARM_NAMES,
    ARMS_DIR,
    BRANCH_NAMES,
    KinematicsError,
    fk,
    fk_frames,
    ik,
    ik_branch,
    load_arm,
    load_arm_file,
    pose_error,
    pose_from_vector,
    pose_vector,
)
from pih_drake.config import ConfigError


def _wrap(a):
    return np.pi - (np.pi - a) % (2 * np.pi)


def _random_reachable(n, seed=0):
    """Random configurations away from the three singularities, and their flange poses."""
    rng = np.random.default_rng(seed)
    kin = load_arm_file()
    out = []
    while len(out) < n:
        q = rng.uniform(-np.pi, np.pi, 6)
        F = fk_frames(q, kin)
        p05 = F[5, :3, 3]
        if abs(np.sin(q[4])) > 0.05 and abs(np.sin(q[2])) > 0.05 and np.hypot(*p05[:2]) > 0.12:
            out.append(q)
    q = np.array(out)
    return q, fk(q, kin)


def test_flange_at_joint_zero_is_the_published_ur5_pose():
    # At q = 0 the UR5 is stretched out along -x_B: x = a2 + a3, y = -(d4 + d6), z = d1 - d5.
    X = fk(np.zeros(6))
    np.testing.assert_allclose(
        X[:3, 3], [-0.425 - 0.39225, -(0.10915 + 0.0823), 0.089159 - 0.09465], atol=1e-12
    )
    np.testing.assert_allclose(X[:3, :3], [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-12)


def test_fk_is_vectorised_and_matches_per_configuration_frames():
    q = np.random.default_rng(3).uniform(-3, 3, (5, 6))
    X = fk(q)
    for i in range(5):
        np.testing.assert_allclose(X[i], fk_frames(q[i])[-1], atol=1e-14)


def test_ik_round_trip_to_1e_9_on_every_branch_over_1000_poses():
    q, X = _random_reachable(1500)
    Q, valid = ik(X)
    assert Q.shape == (1500, 8, 6)
    for b in range(8):
        # 1000 random poses on which this branch exists (the other shoulder's elbow may not reach).
        on = np.flatnonzero(valid[:, b])[:1000]
        assert len(on) == 1000, BRANCH_NAMES[b]
        dp, dr = pose_error(fk(Q[on, b]), X[on])
        assert dp.max() < 1e-9 and dr.max() < 1e-9, (BRANCH_NAMES[b], dp.max(), dr.max())
    # The configuration the pose came from is one of the 8 solutions.
    dq = np.abs(_wrap(Q - q[:, None, :])).max(axis=2)
    assert np.nanmin(dq, axis=1).max() < 1e-8


def test_branches_are_distinct_solutions():
    _, X = _random_reachable(200, seed=1)
    Q, valid = ik(X)
    assert valid.all(axis=1).sum() > 100
    for i in np.flatnonzero(valid.all(axis=1)):
        d = np.abs(_wrap(Q[i][:, None] - Q[i][None])).max(axis=2)
        assert (d + np.eye(8) * 10).min() > 1e-3


def test_ik_branch_equals_the_branch_column_of_ik():
    _, X = _random_reachable(100, seed=2)
    Q, valid = ik(X)
    for b in range(8):
        qb, ok = ik_branch(X, b)
        assert np.array_equal(ok, valid[:, b])
        np.testing.assert_array_equal(qb[ok], Q[ok, b])
    q1, ok1 = ik_branch(X[0], 0)
    assert q1.shape == (6,) and bool(ok1)


def test_pose_out_of_reach_has_no_solution():
    X = np.eye(4)
    X[:3, 3] = [1.2, 0.0, 0.3]  # beyond a2 + a3 + wrist
    Q, valid = ik(X)
    assert not valid.any() and np.isnan(Q).all()
    X[:3, 3] = [0.0, 0.05, 0.3]  # wrist centre inside the shoulder cylinder (r < d4)
    assert not ik(X)[1].any()


def test_wrist_singular_pose_still_round_trips():
    q = np.array([0.3, -1.2, 1.1, -0.4, 0.0, 0.7])  # q5 = 0: only q4 + q6 is determined
    X = fk(q)
    Q, valid = ik(X)
    assert valid.any()
    dp, dr = pose_error(fk(Q[valid]), X[None])
    assert dp.max() < 1e-9 and dr.max() < 1e-9


def test_bad_inputs_are_one_line_errors(tmp_path):
    with pytest.raises(KinematicsError, match="branch must be an integer in"):
        ik_branch(np.eye(4), 8)
    with pytest.raises(KinematicsError, match="6 joint values"):
        fk(np.zeros(5))
    with pytest.raises(KinematicsError, match=r"shape \(\.\.\., 4, 4\)"):
        ik(np.eye(3))
    p = tmp_path / "ur.yaml"
    data = yaml.safe_load((ARMS_DIR / "ur5e.yaml").read_text())
    del data["dh"]["alpha_rad"]
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match="dh.alpha_rad is required") as e:
        load_arm_file(p)
    assert "\n" not in str(e.value)
    data = yaml.safe_load((ARMS_DIR / "ur5e.yaml").read_text())
    data["controller_rate_hz"] = 125.0
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match="controller_rate_hz must be 500 for a e-Series arm"):
        load_arm_file(p)
    with pytest.raises(ConfigError, match="arm must be one of ur5, ur5e, ur10e, ur3e, got 'ur7'"):
        load_arm("ur7")


def test_default_ur5_table_is_the_published_one():
    kin = load_arm_file()
    np.testing.assert_allclose(kin.d, [0.089159, 0, 0, 0.10915, 0.09465, 0.0823])
    np.testing.assert_allclose(kin.a, [0, -0.425, -0.39225, 0, 0, 0])
    assert np.all(kin.velocity == pytest.approx(np.pi))  # 180 deg/s (UR5 user manual)
    assert kin.model == "UR5" and kin.series == "CB3" and kin.controller_rate_hz == 125.0


#: UR's published nominal DH tables (d, a in metres; alpha = pi/2, 0, 0, pi/2, -pi/2, 0 for
#: all), typed here from UR's "DH parameters for calculations of kinematics and dynamics"
#: article independently of models/arms/*.yaml.
PUBLISHED_DH = {
    "ur5": ([0.089159, 0, 0, 0.10915, 0.09465, 0.0823], [0, -0.425, -0.39225, 0, 0, 0]),
    "ur5e": ([0.1625, 0, 0, 0.1333, 0.0997, 0.0996], [0, -0.425, -0.3922, 0, 0, 0]),
    "ur10e": ([0.1807, 0, 0, 0.17415, 0.11985, 0.11655], [0, -0.6127, -0.57155, 0, 0, 0]),
    "ur3e": ([0.15185, 0, 0, 0.13105, 0.08535, 0.0921], [0, -0.24355, -0.2132, 0, 0, 0]),
}


def _published_fk(arm, q):
    """Plain-loop standard DH product of the published table (not the package's code)."""
    d, a = PUBLISHED_DH[arm]
    alpha = [np.pi / 2, 0, 0, np.pi / 2, -np.pi / 2, 0]
    T = np.eye(4)
    for i in range(6):
        ct, st, ca, sa = np.cos(q[i]), np.sin(q[i]), np.cos(alpha[i]), np.sin(alpha[i])
        T = T @ np.array(
            [
                [ct, -st * ca, st * sa, a[i] * ct],
                [st, ct * ca, -ct * sa, a[i] * st],
                [0, sa, ca, d[i]],
                [0, 0, 0, 1],
            ]
        )
    return T


@pytest.mark.parametrize("arm", ARM_NAMES)
def test_fk_of_each_arm_matches_its_published_dh_table(arm):
    kin = load_arm(arm)
    rng = np.random.default_rng(3)
    for q in rng.uniform(-2 * np.pi, 2 * np.pi, (50, 6)):
        np.testing.assert_allclose(fk(q, kin), _published_fk(arm, q), atol=1e-14)
    # The zero configuration: arm stretched along -x_B, flange at (a2 + a3, -(d4 + d6), d1 - d5).
    d, a = PUBLISHED_DH[arm]
    np.testing.assert_allclose(
        fk(np.zeros(6), kin)[:3, 3], [a[1] + a[2], -(d[3] + d[5]), d[0] - d[4]], atol=1e-15
    )


@pytest.mark.parametrize("arm", ["ur5e", "ur10e", "ur3e"])
def test_ik_round_trips_on_every_branch_of_each_e_series_arm(arm):
    kin = load_arm(arm)
    rng = np.random.default_rng(5)
    q = rng.uniform(-np.pi, np.pi, (300, 6))
    q = q[(np.abs(np.sin(q[:, 4])) > 0.05) & (np.abs(np.sin(q[:, 2])) > 0.05)]
    X = fk(q, kin)
    Q, valid = ik(X, kin)
    assert valid.any(axis=1).all()
    dp, dr = pose_error(fk(Q[valid], kin), np.repeat(X[:, None], 8, axis=1)[valid])
    assert dp.max() < 1e-9 and dr.max() < 1e-9
    # The configuration itself is one of the 8 solutions.
    near = np.abs(_wrap(Q - q[:, None, :])).max(axis=2)
    assert np.nanmin(near, axis=1).max() < 1e-7


def test_the_same_joint_angles_put_a_ur5e_tcp_elsewhere_than_a_ur5():
    q = np.radians([161.0, -92.0, 116.0, -11.0, 72.0, -3.0])
    X_FT = np.eye(4)
    X_FT[2, 3] = 0.15
    d = np.linalg.norm(
        (fk(q, load_arm("ur5")) @ X_FT)[:3, 3] - (fk(q, load_arm("ur5e")) @ X_FT)[:3, 3]
    )
    assert 0.05 < d < 0.1  # the 68-76 mm


def test_ur_pose_vectors_round_trip_and_agree_with_scipy():
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(1)
    rv = Rotation.random(200, random_state=2).as_rotvec()
    rv[:3] = [[np.pi, 0, 0], [0, 0, 1e-12], [0, -np.pi + 1e-9, 0]]  # half turns and identity
    p = np.concatenate([rng.normal(size=(200, 3)), rv], axis=1)
    X = pose_from_vector(p)
    np.testing.assert_allclose(X[:, :3, :3], Rotation.from_rotvec(rv).as_matrix(), atol=1e-12)
    back = pose_from_vector(pose_vector(X))
    np.testing.assert_allclose(back, X, atol=1e-12)
    assert np.all(np.linalg.norm(pose_vector(X)[:, 3:], axis=1) <= np.pi + 1e-12)


def test_the_scenarios_arm_choices_are_the_arm_model_files():
    import typing

    from pih_drake.cell.scenario import Scenario

    arms = typing.get_args(typing.get_type_hints(Scenario)["arm"])
    assert arms == ARM_NAMES
    assert sorted(p.stem for p in ARMS_DIR.glob("*.yaml")) == sorted(ARM_NAMES)
    for arm in ARM_NAMES:
        kin = load_arm(arm)
        assert (ARMS_DIR.parent / kin.urdf).is_file()
        assert kin.controller_rate_hz == (125.0 if kin.series == "CB3" else 500.0)
