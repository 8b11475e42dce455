"""investigations/contact_quadrature.py: the exact and one-point elastic force of a polygon."""

import numpy as np
import pytest

from investigations.contact_quadrature import polygon_forces

SQUARE = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]])


def test_a_half_overlapping_square_has_force_that_one_point_misses():
    # p = x on [-1, 1]^2: the exact force is the integral of x over x > 0 (= 1), the centroid
    # sample p(0, 0) = 0 gives none
    exact, one_point = polygon_forces(SQUARE, SQUARE[:, 0].copy(), [4, 0, 1, 2, 3])
    assert exact == pytest.approx(1.0)
    assert one_point == 0.0


def test_a_fully_overlapping_polygon_is_integrated_exactly_by_one_point():
    p = 3.0 + SQUARE[:, 0] + 0.5 * SQUARE[:, 1]  # positive everywhere, mean 3
    exact, one_point = polygon_forces(SQUARE, p, [4, 0, 1, 2, 3])
    assert exact == pytest.approx(12.0)  # area 4 x mean 3
    assert one_point == pytest.approx(exact)


def test_a_mostly_negative_polygon_gets_no_one_point_force_but_an_exact_one():
    # p = x - 0.5: positive on the strip x in (0.5, 1], centroid value -0.5
    p = SQUARE[:, 0] - 0.5
    exact, one_point = polygon_forces(SQUARE, p, [4, 0, 1, 2, 3])
    assert exact == pytest.approx(2 * 0.5 * 0.5 / 2)  # strip height 2, width 0.5, mean 0.25
    assert one_point == 0.0


def test_several_polygons_add_up():
    X = np.vstack([SQUARE, SQUARE + [2.0, 0.0, 0.0]])
    p = np.r_[np.full(4, 1.0), np.full(4, -1.0)]
    exact, one_point = polygon_forces(X, p, [4, 0, 1, 2, 3, 4, 4, 5, 6, 7])
    assert exact == pytest.approx(4.0) and one_point == pytest.approx(4.0)
