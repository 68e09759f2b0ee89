"""Integration layer: one sampled-data step of a robot with the torque held over the step.

The plant (``robot.full_rhs`` or ``robot.reduced_rhs``) is integrated with the classical
fourth-order Runge-Kutta method; explicit Euler is kept for comparisons (it breaks the
nonholonomic constraint of the full model, see docs/interpretation.md).

The heading enters the right-hand sides only through ``cos`` and ``sin``.  The RK4 stages
evaluate them at ``theta + d`` for a small stage increment ``d``; :func:`rotate` forms them
from ``cos theta, sin theta`` by the angle-addition formulas with a Taylor series of
``cos d, sin d`` (exact to rounding for ``|d| < 0.05``), so a step costs no trigonometric
call beyond the one the autopilot already made.
"""

from __future__ import annotations

import math

from ._jit import kernel
from .robot import full_rhs_cs, reduced_rhs_cs

#: Increments (rad) below which :func:`rotate` uses its series.
SERIES_LIMIT = 0.05
# 1/n! ratios of the series (numerical constants of the method, not tuning)
_I6, _I20, _I42, _I72 = 1.0 / 6.0, 1.0 / 20.0, 1.0 / 42.0, 1.0 / 72.0
_I12, _I30, _I56, _I90 = 1.0 / 12.0, 1.0 / 30.0, 1.0 / 56.0, 1.0 / 90.0


@kernel
def rotate_series(c, s, d):
    """:func:`rotate` by the series alone (exact to rounding for ``|d| < SERIES_LIMIT``)."""
    # multiplications by the reciprocals, not divisions: a vector division costs as much
    # as the rest of the series (the lane-major loop runs 1.7x faster this way)
    d2 = d * d
    sd = d * (1.0 - d2 * _I6 * (1.0 - d2 * _I20 * (1.0 - d2 * _I42 * (1.0 - d2 * _I72))))
    cd = 1.0 - d2 * 0.5 * (
        1.0 - d2 * _I12 * (1.0 - d2 * _I30 * (1.0 - d2 * _I56 * (1.0 - d2 * _I90)))
    )
    return c * cd - s * sd, s * cd + c * sd


@kernel
def _rotate(c, s, d, series_only):
    if series_only or abs(d) < SERIES_LIMIT:
        return rotate_series(c, s, d)
    sd = math.sin(d)
    cd = math.cos(d)
    return c * cd - s * sd, s * cd + c * sd


@kernel
def rotate(c, s, d):
    """``(cos(th + d), sin(th + d))`` from ``c = cos th``, ``s = sin th`` and an increment ``d``.

    For ``|d| < 0.05`` rad the series are truncated after the ``d^9`` / ``d^10`` terms
    (remainder below 1e-21); larger increments call ``math.sin``/``math.cos``.
    """
    return _rotate(c, s, d, False)


@kernel
def _rhs(c, s, s3, s4, s5, tr, tl, m, a, inv_j, inv_r, hw, full):
    if full:
        return full_rhs_cs(c, s, s3, s4, s5, tr, tl, m, a, inv_j, inv_r, hw)
    return reduced_rhs_cs(c, s, s3, s4, tr, tl, m, a, inv_j, inv_r, hw)


@kernel
def _rk4(s0, s1, s2, s3, s4, s5, c, s, tr, tl, h, m, a, inv_j, inv_r, hw, full, series_only):
    a0, a1, a2, a3, a4, a5 = _rhs(c, s, s3, s4, s5, tr, tl, m, a, inv_j, inv_r, hw, full)
    g = 0.5 * h
    cb, sb = _rotate(c, s, g * a2, series_only)
    b0, b1, b2, b3, b4, b5 = _rhs(
        cb, sb, s3 + g * a3, s4 + g * a4, s5 + g * a5, tr, tl, m, a, inv_j, inv_r, hw, full
    )
    cc, sc = _rotate(c, s, g * b2, series_only)
    c0, c1, c2, c3, c4, c5 = _rhs(
        cc, sc, s3 + g * b3, s4 + g * b4, s5 + g * b5, tr, tl, m, a, inv_j, inv_r, hw, full
    )
    cd, sd = _rotate(c, s, h * c2, series_only)
    d0, d1, d2, d3, d4, d5 = _rhs(
        cd, sd, s3 + h * c3, s4 + h * c4, s5 + h * c5, tr, tl, m, a, inv_j, inv_r, hw, full
    )
    w = h / 6.0
    big = max(abs(g * a2), max(abs(g * b2), abs(h * c2)))
    return (
        s0 + w * (a0 + 2.0 * b0 + 2.0 * c0 + d0),
        s1 + w * (a1 + 2.0 * b1 + 2.0 * c1 + d1),
        s2 + w * (a2 + 2.0 * b2 + 2.0 * c2 + d2),
        s3 + w * (a3 + 2.0 * b3 + 2.0 * c3 + d3),
        s4 + w * (a4 + 2.0 * b4 + 2.0 * c4 + d4),
        s5 + w * (a5 + 2.0 * b5 + 2.0 * c5 + d5),
        big,
    )


@kernel
def rk4_step_cs(s0, s1, s2, s3, s4, s5, c, s, tr, tl, h, m, a, inv_j, inv_r, hw, full):
    """:func:`rk4_step` with ``(c, s) = (cos s2, sin s2)`` known and reciprocals
    ``inv_j = 1 / (I_c + m a^2)``, ``inv_r = 1 / R_a`` precomputed."""
    r = _rk4(s0, s1, s2, s3, s4, s5, c, s, tr, tl, h, m, a, inv_j, inv_r, hw, full, False)
    return r[0], r[1], r[2], r[3], r[4], r[5]


@kernel
def rk4_step_series(s0, s1, s2, s3, s4, s5, c, s, tr, tl, h, m, a, inv_j, inv_r, hw, full):
    """:func:`rk4_step_cs` with every heading rotation by the series (no branch, no call),
    for vectorised loops; also returns the largest stage increment ``|d|`` (rad).  Where
    that is below ``SERIES_LIMIT`` the result is :func:`rk4_step_cs`'s, bit for bit."""
    return _rk4(s0, s1, s2, s3, s4, s5, c, s, tr, tl, h, m, a, inv_j, inv_r, hw, full, True)


@kernel
def rk4_step(s0, s1, s2, s3, s4, s5, tr, tl, h, m, a, inertia, wr, hw, full):
    """Advance one robot's native state by ``h`` seconds with RK4 (torque held).

    Returns
    -------
    tuple of 6 floats
        The state at ``t + h``.
    """
    inv_j = 1.0 / (inertia + m * a * a)
    return rk4_step_cs(
        s0,
        s1,
        s2,
        s3,
        s4,
        s5,
        math.cos(s2),
        math.sin(s2),
        tr,
        tl,
        h,
        m,
        a,
        inv_j,
        1.0 / wr,
        hw,
        full,
    )


@kernel
def euler_step(s0, s1, s2, s3, s4, s5, tr, tl, h, m, a, inertia, wr, hw, full):
    """Advance one robot's native state by ``h`` with explicit Euler (for comparison only)."""
    inv_j = 1.0 / (inertia + m * a * a)
    a0, a1, a2, a3, a4, a5 = _rhs(
        math.cos(s2), math.sin(s2), s3, s4, s5, tr, tl, m, a, inv_j, 1.0 / wr, hw, full
    )
    return s0 + h * a0, s1 + h * a1, s2 + h * a2, s3 + h * a3, s4 + h * a4, s5 + h * a5
