"""Integration layer: one sampled-data step of a robot with the torque held over the step.

The plant (``robot.full_rhs`` or ``robot.reduced_rhs``) is integrated with the classical
fourth-order Runge-Kutta method; explicit Euler is kept for comparisons (it breaks the
nonholonomic constraint of the full model, see docs/interpretation.md).
"""

from __future__ import annotations

from ._jit import kernel
from .robot import full_rhs, reduced_rhs


@kernel
def _rhs(s0, s1, s2, s3, s4, s5, tr, tl, m, a, inertia, wr, hw, full):
    if full:
        return full_rhs(s0, s1, s2, s3, s4, s5, tr, tl, m, a, inertia, wr, hw)
    return reduced_rhs(s0, s1, s2, s3, s4, tr, tl, m, a, inertia, wr, hw)


@kernel
def rk4_step(s0, s1, s2, s3, s4, s5, tr, tl, h, m, a, inertia, wr, hw, full):
    """Advance one robot's native state by ``h`` seconds with RK4 (torque held).

    Returns
    -------
    tuple of 6 floats
        The state at ``t + h``.
    """
    a0, a1, a2, a3, a4, a5 = _rhs(s0, s1, s2, s3, s4, s5, tr, tl, m, a, inertia, wr, hw, full)
    g = 0.5 * h
    b0, b1, b2, b3, b4, b5 = _rhs(
        s0 + g * a0, s1 + g * a1, s2 + g * a2, s3 + g * a3, s4 + g * a4, s5 + g * a5,
        tr, tl, m, a, inertia, wr, hw, full,
    )  # fmt: skip
    c0, c1, c2, c3, c4, c5 = _rhs(
        s0 + g * b0, s1 + g * b1, s2 + g * b2, s3 + g * b3, s4 + g * b4, s5 + g * b5,
        tr, tl, m, a, inertia, wr, hw, full,
    )  # fmt: skip
    d0, d1, d2, d3, d4, d5 = _rhs(
        s0 + h * c0, s1 + h * c1, s2 + h * c2, s3 + h * c3, s4 + h * c4, s5 + h * c5,
        tr, tl, m, a, inertia, wr, hw, full,
    )  # fmt: skip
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
def euler_step(s0, s1, s2, s3, s4, s5, tr, tl, h, m, a, inertia, wr, hw, full):
    """Advance one robot's native state by ``h`` with explicit Euler (for comparison only)."""
    a0, a1, a2, a3, a4, a5 = _rhs(s0, s1, s2, s3, s4, s5, tr, tl, m, a, inertia, wr, hw, full)
    return s0 + h * a0, s1 + h * a1, s2 + h * a2, s3 + h * a3, s4 + h * a4, s5 + h * a5
