"""The identification's minimiser (core/identification/scoring.py): bounded Fisher scoring."""

from __future__ import annotations

import numpy as np

from parachute_ros.core.identification.scoring import jacobian, minimize


def test_reaches_the_minimum_of_a_curved_valley_with_the_jacobian_there():
    # Rosenbrock's banana as residuals (scaled: the tolerance is 0.1 sigma in the metric of F)
    def fun(x):
        return 100.0 * np.array([10.0 * (x[1] - x[0] ** 2), 1.0 - x[0]]), np.ones(2)

    lo, hi = np.full(2, -5.0), np.full(2, 5.0)
    sol = minimize(fun, np.array([-1.2, 1.0]), lo, hi, max_iterations=100)
    assert sol.status == "converged"
    np.testing.assert_allclose(sol.x, [1.0, 1.0], atol=2e-3)
    x0 = sol.x[0]
    # central differences are exact for residuals quadratic in x
    np.testing.assert_allclose(sol.jac, 100.0 * np.array([[-20.0 * x0, 10.0], [-1.0, 0.0]]), rtol=1e-6, atol=1e-6)


def test_a_coordinate_is_held_at_its_bound_and_differenced_one_sided():
    def fun(x):
        return 10.0 * np.array([x[0] + 1.0, x[1] - 2.0, x[0] * x[1]]), np.ones(3)

    lo, hi = np.array([0.0, -5.0]), np.array([5.0, 5.0])
    sol = minimize(fun, np.array([1.0, 0.0]), lo, hi)
    assert sol.status == "converged"
    assert sol.x[0] == 0.0  # the unconstrained minimum lies at x0 < 0
    np.testing.assert_allclose(sol.x[1], 2.0, atol=0.01)  # 0.1 sigma (sigma = 1/10)
    jac, n = jacobian(fun, sol.x, fun(sol.x)[0], lo, hi, 1e-3)
    assert n == 4
    np.testing.assert_allclose(jac, 10.0 * np.array([[1.0, 0.0], [0.0, 1.0], [sol.x[1], 0.0]]), atol=1e-9)


def test_norms_of_2d_residuals_with_weight_2_reach_the_least_squares_solution():
    # e_k = |y_k - A_k theta| of 2-D whitened innovations (the accelerometer's pseudo-residual):
    # the minimiser of sum e^2 is the ordinary least-squares solution of the stacked vectors
    rng = np.random.default_rng(4)
    A = rng.normal(size=(400, 2, 3))
    theta = np.array([0.5, -1.0, 2.0])
    y = A @ theta + rng.normal(size=(400, 2))

    def fun(x):
        return np.linalg.norm(y - A @ x, axis=1), np.full(400, 2.0)

    sol = minimize(fun, np.zeros(3), np.full(3, -10.0), np.full(3, 10.0))
    assert sol.status == "converged"
    Af = A.reshape(800, 3)
    ls = np.linalg.lstsq(Af, y.reshape(800), rcond=None)[0]
    sigma = np.sqrt(np.diag(np.linalg.inv(Af.T @ Af)))
    assert np.all(np.abs(sol.x - ls) < 0.2 * sigma)
    # the Fisher information J'WJ of the norms is that of the vectors, A'A, within sampling
    F = sol.jac.T @ (sol.jac * sol.weights[:, None])
    np.testing.assert_allclose(np.diag(F), np.diag(Af.T @ Af), rtol=0.2)
