"""Integration layer: convergence order of RK4 (4) and explicit Euler (1)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mesc import integrate, robot

HORIZON = 2.0  # s
TORQUE = (2.0, 1.5)  # N m: omega goes from 1.5 to about 3 rad/s, v from 1 to 1.6 m/s


def _final(step, h, model, phys):
    m, a, inertia, wr, hw = phys
    s = tuple(float(x) for x in robot.to_native(np.array([0.3, -0.2, 0.4, 1.0, 1.5]), a, model))
    for _ in range(int(round(HORIZON / h))):
        s = step(*s, *TORQUE, h, m, a, inertia, wr, hw, model == "full")
    return np.array(s)


def _orders(step, h, model, phys):
    ref = _final(integrate.rk4_step, h / 64, model, phys)
    errs = [np.max(np.abs(_final(step, h / 2**k, model, phys) - ref)) for k in range(3)]
    return errs, [math.log2(errs[k] / errs[k + 1]) for k in range(2)]


@pytest.mark.parametrize("model", ["reduced", "full"])
def test_rk4_fourth_order(phys, model):
    """Errors at h, h/2, h/4 (h = 0.05 s) against h/64: ratio ~16, observed order in [3.7, 4.3]."""
    errs, orders = _orders(integrate.rk4_step, 0.05, model, phys)
    # the reference is converged well below the coarsest errors (not a round-off plateau)
    assert errs[-1] > 1e-11
    for p in orders:
        assert 3.7 < p < 4.3, (errs, orders)


@pytest.mark.parametrize("model", ["reduced", "full"])
def test_euler_first_order(phys, model):
    """Explicit Euler (h = 0.01 s): observed order in [0.9, 1.1]."""
    errs, orders = _orders(integrate.euler_step, 0.01, model, phys)
    for p in orders:
        assert 0.9 < p < 1.1, (errs, orders)
    # and it is far less accurate than RK4 at the same step
    assert errs[0] > 1e3 * np.max(
        np.abs(
            _final(integrate.rk4_step, 0.01, model, phys)
            - _final(integrate.rk4_step, 0.01 / 64, model, phys)
        )
    )


def test_rk4_exact_for_polynomial_velocity(phys):
    """Reduced model, constant torque: v, omega are linear and theta quadratic in t, which RK4
    integrates exactly (tol 1e-12)."""
    m, a, inertia, wr, hw = phys
    tr, tl = TORQUE
    vd = (tr + tl) / (wr * m)
    wd = hw * (tr - tl) / (wr * (inertia + m * a * a))
    s = (0.0, 0.0, 0.4, 1.0, 1.5, 0.0)
    h, n = 0.1, 20
    for _ in range(n):
        s = integrate.rk4_step(*s, tr, tl, h, m, a, inertia, wr, hw, False)
    t = h * n
    np.testing.assert_allclose(s[3], 1.0 + vd * t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(s[4], 1.5 + wd * t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(s[2], 0.4 + 1.5 * t + 0.5 * wd * t * t, rtol=0, atol=1e-12)
    assert s[5] == 0.0


def test_euler_step_is_one_explicit_step(phys):
    m, a, inertia, wr, hw = phys
    s = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6)
    d = robot.full_rhs(*s, 1.0, -1.0, m, a, inertia, wr, hw)
    e = integrate.euler_step(*s, 1.0, -1.0, 0.01, m, a, inertia, wr, hw, True)
    np.testing.assert_allclose(e, np.array(s) + 0.01 * np.array(d), rtol=0, atol=1e-15)


def test_small_angle_series_exact_to_rounding():
    """``small_sincos`` within one ulp of libm over |d| < SERIES_LIMIT (20,001 points)."""
    for d in np.linspace(-integrate.SERIES_LIMIT, integrate.SERIES_LIMIT, 20001)[1:-1]:
        sd, cd = integrate.small_sincos(float(d))
        assert abs(sd - math.sin(d)) <= math.ulp(math.sin(d))
        assert abs(cd - math.cos(d)) <= math.ulp(1.0)


def _textbook_rk4(s, tau, h, phys, full):
    """Classical RK4 on the literal right-hand side (libm trigonometry at every stage)."""
    m, a, inertia, wr, hw = phys
    rhs = robot.full_rhs if full else robot.reduced_rhs

    def f(x):
        return np.array(rhs(*(x if full else x[:5]), *tau, m, a, inertia, wr, hw))

    x = np.array(s)
    k1 = f(x)
    k2 = f(x + h / 2 * k1)
    k3 = f(x + h / 2 * k2)
    k4 = f(x + h * k3)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


@pytest.mark.parametrize("model", ["reduced", "full"])
@pytest.mark.parametrize("h", [0.005, 0.05])
def test_rk4_step_equals_textbook_rk4(phys, model, h):
    """The shared heading rotation of the last two stages, the simplified angular
    acceleration and the series give the textbook step to rounding (1e-14), with small
    (series) and large (libm) increments."""
    m, a, inertia, wr, hw = phys
    rng = np.random.default_rng(3)
    for _ in range(50):
        pv = np.array([*rng.uniform(-20, 20, 2), rng.uniform(-7, 7), *rng.uniform(-2, 2, 2)])
        s = tuple(float(x) for x in robot.to_native(pv, a, model))
        tau = tuple(float(x) for x in rng.uniform(-5, 5, 2))
        got = integrate.rk4_step(*s, *tau, h, m, a, inertia, wr, hw, model == "full")
        want = _textbook_rk4(s, tau, h, phys, model == "full")
        np.testing.assert_allclose(got, want, rtol=1e-14, atol=1e-14)
