import numpy as np
import pytest

from pih_drake.config import ConfigError
from pih_drake.kinematics import (
    BRANCH_NAMES,
    KinematicsError,
    fk,
    fk_frames,
    ik,
    ik_branch,
    load_ur5,
    pose_error,
)


def _wrap(a):
    return np.pi - (np.pi - a) % (2 * np.pi)


def _random_reachable(n, seed=0):
    """Random configurations away from the three singularities, and their flange poses."""
    rng = np.random.default_rng(seed)
    kin = load_ur5()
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
    p.write_text("dh: {d_m: [0,0,0,0,0,0], a_m: [0,0,0,0,0,0]}\n")
    with pytest.raises(ConfigError, match="alpha_rad is required") as e:
        load_ur5(p)
    assert "\n" not in str(e.value)


def test_default_ur5_table_is_the_published_one():
    kin = load_ur5()
    np.testing.assert_allclose(kin.d, [0.089159, 0, 0, 0.10915, 0.09465, 0.0823])
    np.testing.assert_allclose(kin.a, [0, -0.425, -0.39225, 0, 0, 0])
    assert np.all(kin.velocity == pytest.approx(3.15))
