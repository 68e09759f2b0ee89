"""Integration layer: one sampled-data step of a robot with the torque held over the step.

The plant (``robot.full_rhs`` or ``robot.reduced_rhs``) is integrated with the classical
fourth-order Runge-Kutta method; explicit Euler is kept for comparisons (it breaks the
nonholonomic constraint of the full model, see docs/interpretation.md).

The heading enters the right-hand sides only through ``cos`` and ``sin``.  The RK4 stages
evaluate them at ``theta + d`` for small stage increments ``d``; they are formed from
``cos theta, sin theta`` by angle addition with a Taylor series of ``cos d, sin d`` (within
one ulp of libm for ``|d| < SERIES_LIMIT``), so a step costs no trigonometric call beyond the
one the autopilot already made.  Because the angular acceleration does not depend on the state
(the torque is held), the last two stages share one increment and the step needs two series.
"""

from __future__ import annotations

import math

from ._jit import kernel
from .robot import full_rhs_cs, reduced_rhs_cs, wheel_force

#: Increments (rad) below which the small-angle series is used (within one ulp there).
SERIES_LIMIT = 0.02
# 1/n! ratios of the series (numerical constants of the method, not tuning)
_I6, _I20, _I42 = 1.0 / 6.0, 1.0 / 20.0, 1.0 / 42.0
_I12, _I30 = 1.0 / 12.0, 1.0 / 30.0


@kernel
def small_sincos(d):
    """``(sin d, cos d)`` by their Taylor series through ``d^7`` and ``d^6``.

    For ``|d| < SERIES_LIMIT`` the truncation remainders (``d^9/9!`` and ``d^8/8!``, absolute)
    are below 1e-18, far under half an ulp; with the rounding of the evaluation the result
    is within one ulp of libm (tested).
    """
    # multiplications by the reciprocals, not divisions: a vector division costs as much
    # as the rest of the series
    d2 = d * d
    sd = d * (1.0 - d2 * _I6 * (1.0 - d2 * _I20 * (1.0 - d2 * _I42)))
    cd = 1.0 - d2 * 0.5 * (1.0 - d2 * _I12 * (1.0 - d2 * _I30))
    return sd, cd


@kernel
def _sincos_step(d, series_only):
    if series_only or abs(d) < SERIES_LIMIT:
        return small_sincos(d)
    return math.sin(d), math.cos(d)


@kernel
def _turn(c, s, sd, cd):
    """Angle addition: ``(cos(th + d), sin(th + d))`` from ``cos th, sin th, sin d, cos d``."""
    return c * cd - s * sd, s * cd + c * sd


@kernel
def _rhs(c, s, s3, s4, s5, f, gm, a, inv_m, inv_j, full):
    if full:
        return full_rhs_cs(c, s, s3, s4, s5, f, gm, a, inv_m, inv_j)
    return reduced_rhs_cs(c, s, s3, s4, f, gm, a, inv_m, inv_j)


@kernel
def _rk4(s0, s1, s2, s3, s4, s5, c, s, f, gm, h, a, inv_m, inv_j, full, series_only):
    a0, a1, a2, a3, a4, a5 = _rhs(c, s, s3, s4, s5, f, gm, a, inv_m, inv_j, full)
    g = 0.5 * h
    sd_, cd_ = _sincos_step(g * a2, series_only)
    cb, sb = _turn(c, s, sd_, cd_)
    b0, b1, b2, b3, b4, b5 = _rhs(
        cb, sb, s3 + g * a3, s4 + g * a4, s5 + g * a5, f, gm, a, inv_m, inv_j, full
    )
    # the angular acceleration depends on the torque alone (robot.full_rhs_cs,
    # robot.reduced_rhs_cs), so c2 == b2: the third stage's heading is th + g b2 and the
    # fourth's th + h c2 = th + 2 g b2, one rotation applied twice
    sd_, cd_ = _sincos_step(g * b2, series_only)
    cc, sc = _turn(c, s, sd_, cd_)
    c0, c1, c2, c3, c4, c5 = _rhs(
        cc, sc, s3 + g * b3, s4 + g * b4, s5 + g * b5, f, gm, a, inv_m, inv_j, full
    )
    cd, sd = _turn(cc, sc, sd_, cd_)
    d0, d1, d2, d3, d4, d5 = _rhs(
        cd, sd, s3 + h * c3, s4 + h * c4, s5 + h * c5, f, gm, a, inv_m, inv_j, full
    )
    w = h / 6.0
    big = max(abs(g * a2), abs(g * b2))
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
def rk4_step_cs(s0, s1, s2, s3, s4, s5, c, s, f, gm, h, a, inv_m, inv_j, full):
    """:func:`rk4_step` with ``(c, s) = (cos s2, sin s2)`` known, the generalised force
    ``(f, gm)`` of :func:`mesc.robot.wheel_force` (torque held over the step) and the
    reciprocals ``inv_m = 1 / m``, ``inv_j = 1 / (I_c + m a^2)``."""
    r = _rk4(s0, s1, s2, s3, s4, s5, c, s, f, gm, h, a, inv_m, inv_j, full, False)
    return r[0], r[1], r[2], r[3], r[4], r[5]


@kernel
def rk4_step_series(s0, s1, s2, s3, s4, s5, c, s, f, gm, h, a, inv_m, inv_j, full):
    """:func:`rk4_step_cs` with every heading rotation by the series (no branch, no call),
    for vectorised loops; also returns the largest increment ``|d|`` (rad) it rotated by.
    Where that is below ``SERIES_LIMIT`` the result is :func:`rk4_step_cs`'s, bit for bit."""
    return _rk4(s0, s1, s2, s3, s4, s5, c, s, f, gm, h, a, inv_m, inv_j, full, True)


@kernel
def rk4_step(s0, s1, s2, s3, s4, s5, tr, tl, h, m, a, inertia, wr, hw, full):
    """Advance one robot's native state by ``h`` seconds with RK4 (torque held).

    Returns
    -------
    tuple of 6 floats
        The state at ``t + h``.
    """
    f, gm = wheel_force(tr, tl, 1.0 / wr, hw)
    return rk4_step_cs(
        s0, s1, s2, s3, s4, s5, math.cos(s2), math.sin(s2), f, gm, h, a, 1.0 / m,
        1.0 / (inertia + m * a * a), full,
    )  # fmt: skip


@kernel
def euler_step(s0, s1, s2, s3, s4, s5, tr, tl, h, m, a, inertia, wr, hw, full):
    """Advance one robot's native state by ``h`` with explicit Euler (for comparison only)."""
    f, gm = wheel_force(tr, tl, 1.0 / wr, hw)
    a0, a1, a2, a3, a4, a5 = _rhs(
        math.cos(s2), math.sin(s2), s3, s4, s5, f, gm, a, 1.0 / m,
        1.0 / (inertia + m * a * a), full,
    )  # fmt: skip
    return s0 + h * a0, s1 + h * a1, s2 + h * a2, s3 + h * a3, s4 + h * a4, s5 + h * a5
