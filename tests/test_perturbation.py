import numpy as np
import pytest
from scipy import stats

from pih_drake.sim.perturbation import (
    MAX_MM,
    SIGMA_MM,
    GraspPerturbation,
    sample_perturbation,
    truncated_normal,
)


def test_same_seed_gives_identical_perturbation():
    assert sample_perturbation(7) == sample_perturbation(7)
    assert sample_perturbation(7) != sample_perturbation(8)


def test_offsets_never_exceed_the_paper_maximum():
    p = np.array([[q.dx_mm, q.dy_mm] for q in map(sample_perturbation, range(5000))])
    assert np.abs(p).max() <= MAX_MM
    assert np.abs(p).max() > 0.48  # the tails up to the bound are reached


def test_offsets_follow_the_truncated_normal_of_the_design():
    p = np.array([[q.dx_mm, q.dy_mm] for q in map(sample_perturbation, range(4000))])
    a = MAX_MM / SIGMA_MM
    ref = stats.truncnorm(-a, a, loc=0.0, scale=SIGMA_MM)
    for col in p.T:
        assert stats.kstest(col, ref.cdf).pvalue > 1e-3
    # the two axes are independent
    assert abs(np.corrcoef(p.T)[0, 1]) < 0.05


def test_truncated_normal_rejects_nonsense_bounds():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="limit"):
        truncated_normal(rng, 0.35, 0.0)


@pytest.mark.parametrize("seed", [-1, 1.5, "3", True])
def test_bad_seed_is_a_one_line_error(seed):
    with pytest.raises(ValueError, match="seed must be a non-negative integer"):
        sample_perturbation(seed)


def test_radial_offset_and_metres():
    g = GraspPerturbation(0.3, 0.4)
    assert g.radial_mm == pytest.approx(0.5)
    assert g.as_m() == pytest.approx((3e-4, 4e-4))
