"""The analysis's L-BFGS-B: scipy's algorithm (same iterations, same point to rounding),
without the BLAS kernels that make scipy's iterates depend on the CPU."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import optimize

from mi_gabor.analysis.lbfgsb import minimize


def _rosenbrock(x):
    f = np.sum(100.0 * (x[1:] - x[:-1] ** 2) ** 2 + (1.0 - x[:-1]) ** 2)
    g = np.zeros_like(x)
    g[:-1] = -400.0 * x[:-1] * (x[1:] - x[:-1] ** 2) - 2.0 * (1.0 - x[:-1])
    g[1:] += 200.0 * (x[1:] - x[:-1] ** 2)
    return f, g


def _bounds(n):
    # boxes, upper bounds only and free variables, so that every kind is active somewhere
    return [(-1.5, 1.2) if i % 3 == 0 else ((None, 0.8) if i % 3 == 1 else (None, None))
            for i in range(n)]


@pytest.mark.parametrize("n", [2, 10, 60])
@pytest.mark.parametrize("maxiter", [5, 30, 400])
def test_follows_scipy_on_a_bounded_rosenbrock(n, maxiter):
    x0 = np.random.default_rng(n).uniform(-2.0, 2.0, n)
    # Tolerances that stop before the rounding floor: there a line search wanders among
    # points one ulp apart, and which ones it tries turns on the last bit of every sum.
    opts = {"maxiter": maxiter, "ftol": 1e-10, "gtol": 1e-6}
    ref = optimize.minimize(_rosenbrock, x0, jac=True, method="L-BFGS-B", bounds=_bounds(n),
                            options=opts)
    got = minimize(_rosenbrock, x0, _bounds(n), **opts)
    # The same path: as many iterations and evaluations, and the same point up to the
    # rounding that scipy's BLAS and this module's sums do differently (1e-10 is far
    # below any step of the path, far above the rounding).
    assert (got.nit, got.nfev) == (ref.nit, ref.nfev)
    assert np.max(np.abs(got.x - ref.x)) < 1e-10
    assert got.fun == pytest.approx(ref.fun, rel=1e-10, abs=1e-14)
    lo = np.array([-np.inf if a is None else a for a, _ in _bounds(n)])
    hi = np.array([np.inf if b is None else b for _, b in _bounds(n)])
    assert np.all(got.x >= lo) and np.all(got.x <= hi)


def test_a_bounded_quadratic_converges_to_its_constrained_minimum():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(30, 30))
    h = a @ a.T / 30 + 0.1 * np.eye(30)
    c = rng.normal(size=30)

    def q(x):
        return 0.5 * x @ h @ x + c @ x, h @ x + c

    got = minimize(q, np.zeros(30), [(-0.3, 0.3)] * 30, maxiter=500, ftol=1e-15, gtol=1e-10)
    ref = optimize.minimize(q, np.zeros(30), jac=True, method="L-BFGS-B",
                            bounds=[(-0.3, 0.3)] * 30,
                            options={"maxiter": 500, "ftol": 1e-15, "gtol": 1e-10})
    assert got.message.startswith("CONVERGENCE")
    assert np.abs(got.x).max() == pytest.approx(0.3)  # some bounds are active
    assert np.allclose(got.x, ref.x, atol=1e-7)
    # KKT: the projected gradient vanishes.
    g = h @ got.x + c
    pg = np.where(got.x <= -0.3, np.minimum(g, 0), np.where(got.x >= 0.3, np.maximum(g, 0), g))
    assert np.abs(pg).max() < 1e-8


def test_stops_where_asked():
    x0 = np.full(4, -1.0)
    assert minimize(_rosenbrock, x0, maxiter=3).nit == 3
    start = minimize(_rosenbrock, np.ones(4))  # a minimum: projected gradient 0
    assert start.nit == 0 and start.message.startswith("CONVERGENCE")
    with pytest.raises(ValueError, match="bound"):
        minimize(_rosenbrock, x0, [(1.0, 0.0)] * 4)


def test_a_free_variable_with_a_zero_gradient_stays_put():
    # x1 does not enter f: its gradient is exactly 0 (-g is -0.0), which must not read
    # as a breakpoint at -inf along the Cauchy path (it did once: NaN steps).
    def f(x):
        return (x[0] - 2.0) ** 2 + (x[2] + 1.0) ** 2, np.array([2 * (x[0] - 2.0), 0.0,
                                                              2 * (x[2] + 1.0)])

    got = minimize(f, np.array([0.0, 0.3, 0.0]), [(-1.0, 1.0), (None, None), (-0.5, None)])
    assert np.all(np.isfinite(got.x)) and got.message.startswith("CONVERGENCE")
    assert got.x.tolist() == [1.0, 0.3, -0.5]
