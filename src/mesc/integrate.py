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


@kernel
def rotate(c, s, d):
    """``(cos(th + d), sin(th + d))`` from ``c = cos th``, ``s = sin th`` and an increment ``d``.

    For ``|d| < 0.05`` rad the series are truncated after the ``d^9`` / ``d^10`` terms
    (remainder below 1e-21); larger increments call ``math.sin``/``math.cos``.
    """
    if abs(d) < 0.05:
        d2 = d * d
        sd = d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0 * (1.0 - d2 / 72.0))))
        cd = 1.0 - d2 / 2.0 * (
            1.0 - d2 / 12.0 * (1.0 - d2 / 30.0 * (1.0 - d2 / 56.0 * (1.0 - d2 / 90.0)))
        )
    else:
        sd = math.sin(d)
        cd = math.cos(d)
    return c * cd - s * sd, s * cd + c * sd


@kernel
def _rhs(c, s, s3, s4, s5, tr, tl, m, a, inv_j, inv_r, hw, full):
    if full:
        return full_rhs_cs(c, s, s3, s4, s5, tr, tl, m, a, inv_j, inv_r, hw)
    return reduced_rhs_cs(c, s, s3, s4, tr, tl, m, a, inv_j, inv_r, hw)


@kernel
def rk4_step_cs(s0, s1, s2, s3, s4, s5, c, s, tr, tl, h, m, a, inv_j, inv_r, hw, full):
    """:func:`rk4_step` with ``(c, s) = (cos s2, sin s2)`` known and reciprocals
    ``inv_j = 1 / (I_c + m a^2)``, ``inv_r = 1 / R_a`` precomputed."""
    a0, a1, a2, a3, a4, a5 = _rhs(c, s, s3, s4, s5, tr, tl, m, a, inv_j, inv_r, hw, full)
    g = 0.5 * h
    cb, sb = rotate(c, s, g * a2)
    b0, b1, b2, b3, b4, b5 = _rhs(
        cb, sb, s3 + g * a3, s4 + g * a4, s5 + g * a5, tr, tl, m, a, inv_j, inv_r, hw, full
    )
    cc, sc = rotate(c, s, g * b2)
    c0, c1, c2, c3, c4, c5 = _rhs(
        cc, sc, s3 + g * b3, s4 + g * b4, s5 + g * b5, tr, tl, m, a, inv_j, inv_r, hw, full
    )
    cd, sd = rotate(c, s, h * c2)
    d0, d1, d2, d3, d4, d5 = _rhs(
        cd, sd, s3 + h * c3, s4 + h * c4, s5 + h * c5, tr, tl, m, a, inv_j, inv_r, hw, full
    )
    w = h / 6.0
    return (
        s0 + w * (a0 + 2.0 * b0 + 2.0 * c0 + d0),
        s1 + w * (a1 + 2.0 * b1 + 2.0 * c1 + d1),
        s2 + w * (a2 + 2.0 * b2 + 2.0 * c2 + d2),
        s3 + w * (a3 + 2.0 * b3 + 2.0 * c3 + d3),
        s4 + w * (a4 + 2.0 * b4 + 2.0 * c4 + d4),
        s5 + w * (a5 + 2.0 * b5 + 2.0 * c5 + d5),
    )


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
