"""control.apf on hand cases."""

import numpy as np
import pytest

from control import apf


def test_repulsion_potential_and_force_by_hand():
    # r = 2, r0 = 4, k = 8: U = ½·8·(1/2 − 1/4)² = 0.25; |F| = 8·(1/4)/4 = 0.5
    assert apf.repulsion_potential(2.0, 8.0, 4.0) == pytest.approx(0.25)
    assert apf.repulsion_magnitude(2.0, 8.0, 4.0) == pytest.approx(0.5)
    assert apf.repulsion_potential(4.0, 8.0, 4.0) == 0.0
    assert apf.repulsion_magnitude(5.0, 8.0, 4.0) == 0.0


def test_the_force_is_the_negative_gradient_of_the_potential():
    r, h = np.linspace(0.5, 3.9, 30), 1e-6
    numeric = -(apf.repulsion_potential(r + h, 3.0, 4.0)
                - apf.repulsion_potential(r - h, 3.0, 4.0)) / (2 * h)
    np.testing.assert_allclose(apf.repulsion_magnitude(r, 3.0, 4.0), numeric, rtol=1e-5)


def test_a_circle_pushes_away_from_its_surface():
    # point at (5, 0), circle at the origin of radius 3: clearance 2, force along +x
    f = apf.circle_repulsion(np.array([[5.0, 0.0]]), np.array([[0.0, 0.0]]), np.array([3.0]),
                             8.0, 4.0)
    np.testing.assert_allclose(f, [[0.5, 0.0]])


def test_neighbours_repel_each_other_equally_and_not_themselves():
    x = np.array([[0.0, 0.0], [2.0, 0.0], [100.0, 0.0]])
    f = apf.neighbour_repulsion(x, 8.0, 4.0)
    np.testing.assert_allclose(f, [[-0.5, 0.0], [0.5, 0.0], [0.0, 0.0]])


def test_attraction_is_quadratic_near_and_conic_far():
    np.testing.assert_allclose(apf.attraction(np.array([3.0, 4.0]), 0.0, 2.0, 10.0), [-6, -8])
    far = apf.attraction(np.array([30.0, 40.0]), 0.0, 2.0, 10.0)
    np.testing.assert_allclose(far, [-12.0, -16.0])        # magnitude k d* = 20
