"""Nonholonomic differential-drive robot: dynamics and kinematics, eq. (1)-(11).

Two plants, both written on one robot (scalars in, tuples out, SI units); the engine maps
them over the ``(B, N)`` batch inside compiled code.

* the full constrained model, eq. (1)-(2), state ``(x_c, y_c, theta, xdot, ydot, thetadot)``;
* the reduced model, eq. (3)-(5), state ``(x_c, y_c, theta, v, omega, 0)``.

Derivation used (see ``docs/interpretation.md``): ``M_bar = S^T M S = diag(m, I_c + m a^2)``,
``B_bar = S^T B = (1/R_a) [[1, 1], [L, -L]]``, ``S^T A^T = 0``, and the exact reduced
Coriolis term ``S^T (M S_dot + V_m S) = 0`` (the paper's ``V_bar_m`` cancels against
``S^T M S_dot``).  The computed torque, eq. (9), keeps the paper's ``V_bar_m`` literally.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import kernel


@kernel
def full_rhs(x, y, th, xd, yd, thd, tau_r, tau_l, m, a, inertia, wheel_r, half_w):
    """Right-hand side of the constrained model, eq. (1)-(2).

    ``M(q) q_ddot = B(q) tau - V(q, q_dot) - A^T(q) lambda`` with the constraint force
    ``lambda = -m (xdot cos th + ydot sin th) thdot``. ``M`` is inverted in closed form.

    Returns
    -------
    tuple of 6 floats
        ``(xdot, ydot, thdot, xddot, yddot, thddot)`` (m/s, rad/s, m/s^2, rad/s^2).
    """
    c = math.cos(th)
    s = math.sin(th)
    lam = -m * (xd * c + yd * s) * thd
    f = (tau_r + tau_l) / wheel_r
    # r = B tau - V - A^T lambda, with A^T = (-sin, cos, -a).
    r1 = f * c - m * a * thd * thd * c + s * lam
    r2 = f * s - m * a * thd * thd * s - c * lam
    r3 = half_w * (tau_r - tau_l) / wheel_r + a * lam
    # Closed-form solve of M q_ddot = r (block elimination of the first two rows).
    thdd = (r3 - a * (s * r1 - c * r2)) / (inertia + m * a * a)
    xdd = (r1 - m * a * s * thdd) / m
    ydd = (r2 + m * a * c * thdd) / m
    return xd, yd, thd, xdd, ydd, thdd


@kernel
def wheel_force(tau_r, tau_l, inv_r, half_w):
    """Generalised force ``B_bar tau`` of eq. (5): ``((tau_R + tau_L) / R_a, L (tau_R - tau_L) / R_a)``.

    ``inv_r = 1 / R_a``. Returns the force along the heading (N) and the moment about C
    (N m); with the torque held over a sample they are computed once per step.
    """
    return (tau_r + tau_l) * inv_r, half_w * (tau_r - tau_l) * inv_r


@kernel
def full_rhs_cs(c, s, xd, yd, thd, f, gm, a, inv_m, inv_j):
    """:func:`full_rhs` with ``(c, s) = (cos th, sin th)``, the generalised force ``(f, gm)``
    of :func:`wheel_force` and reciprocals ``inv_m = 1 / m``, ``inv_j = 1 / (I_c + m a^2)``.

    The closed-form solve of eq. (1)-(2) simplified: with ``v = xdot c + ydot s`` and
    ``lambda = -m v thdot``, ``s r1 - c r2 = lambda`` makes the angular acceleration
    ``alpha = gm / (I_c + m a^2)``, a function of the torques alone (constant over a sample,
    so the second and third RK4 stages have the same heading rate and one rotation takes
    the third stage's heading to the fourth's), and

    ``xddot = (f/m - a thdot^2) c - (v thdot + a alpha) s``,
    ``yddot = (f/m - a thdot^2) s + (v thdot + a alpha) c``.

    Multiplications by reciprocals, no division. Returns
    ``(xdot, ydot, thdot, xddot, yddot, thddot)``; the position does not enter.
    """
    v = xd * c + yd * s
    alpha = gm * inv_j
    along = f * inv_m - a * thd * thd
    across = v * thd + a * alpha
    return xd, yd, thd, along * c - across * s, along * s + across * c, alpha


@kernel
def reduced_rhs_cs(c, s, v, w, f, gm, a, inv_m, inv_j):
    """:func:`reduced_rhs` with ``(c, s) = (cos th, sin th)``, the generalised force
    ``(f, gm)`` of :func:`wheel_force` and the reciprocals of :func:`full_rhs_cs`."""
    return c * v - a * s * w, s * v + a * c * w, w, f * inv_m, gm * inv_j, 0.0


@kernel
def reduced_rhs(x, y, th, v, w, tau_r, tau_l, m, a, inertia, wheel_r, half_w):
    """Right-hand side of the reduced model, eq. (3)-(5).

    ``q_dot = S v`` (eq. 3, 6) and ``M_bar v_dot = B_bar tau`` (eq. 5 with the exact,
    vanishing reduced Coriolis term).

    Returns
    -------
    tuple of 6 floats
        ``(xdot, ydot, thdot, vdot, omegadot, 0)``.
    """
    c = math.cos(th)
    s = math.sin(th)
    vd = (tau_r + tau_l) / (wheel_r * m)
    wd = half_w * (tau_r - tau_l) / (wheel_r * (inertia + m * a * a))
    return c * v - a * s * w, s * v + a * c * w, w, vd, wd, 0.0


@kernel
def computed_torque(u1, u2, v, w, m, a, inertia, wheel_r, half_w):
    """Computed torque, eq. (9): ``tau = B_bar^-1 (M_bar u + V_bar_m v)``.

    ``V_bar_m v = (m a omega^2, 0)`` as the paper writes it (``thetadot = omega``).

    Returns
    -------
    tuple of 2 floats
        ``(tau_R, tau_L)`` wheel torques (N m).
    """
    return computed_torque_cs(u1, u2, v, w, m, a, inertia, wheel_r, 1.0 / half_w)


@kernel
def computed_torque_cs(u1, u2, v, w, m, a, inertia, wheel_r, inv_hw):
    """:func:`computed_torque` with ``inv_hw = 1 / L`` precomputed (no division)."""
    force = m * u1 + m * a * w * w
    moment = (inertia + m * a * a) * u2 * inv_hw
    tau_r = 0.5 * wheel_r * (force + moment)
    tau_l = 0.5 * wheel_r * (force - moment)
    return tau_r, tau_l


@kernel
def body_velocity(s0, s3, s4, s5, full):
    """Body-frame velocity ``(v, omega)`` of eq. (8) from a native state.

    ``s0`` is theta; ``(s3, s4, s5)`` are ``(xdot, ydot, thetadot)`` for the full model or
    ``(v, omega, 0)`` for the reduced one. Inverts eq. (3): ``v = xdot cos th + ydot sin th``.
    """
    if full:
        return s3 * math.cos(s0) + s4 * math.sin(s0), s5
    return s3, s4


@kernel
def earth_velocity(s2, s3, s4, a, full):
    """Earth-frame velocity ``(xdot, ydot)`` of the centre C from a native state, eq. (3)."""
    if full:
        return s3, s4
    c = math.cos(s2)
    s = math.sin(s2)
    return c * s3 - a * s * s4, s * s3 + a * c * s4


def mass_matrix(theta: float, m: float, a: float, inertia: float) -> np.ndarray:
    """``M(q)`` of eq. (2), shape ``(3, 3)`` (kg, kg m, kg m^2)."""
    s, c = math.sin(theta), math.cos(theta)
    return np.array(
        [
            [m, 0.0, m * a * s],
            [0.0, m, -m * a * c],
            [m * a * s, -m * a * c, inertia + 2 * m * a * a],
        ]
    )


def constraint_residual(state: np.ndarray, a: float) -> np.ndarray:
    """Nonholonomic constraint ``A(q) q_dot`` (m/s) of a full-model state ``(..., 6)``.

    ``A(q) = (-sin th, cos th, -a)``; zero when the wheels do not slip sideways.
    """
    state = np.asarray(state, dtype=float)
    th, xd, yd, thd = state[..., 2], state[..., 3], state[..., 4], state[..., 5]
    return -np.sin(th) * xd + np.cos(th) * yd - a * thd


def to_native(pose_vel: np.ndarray, a: float, model: str) -> np.ndarray:
    """Convert ``(..., 5)`` rows ``(x, y, theta, v, omega)`` to the model's native state ``(..., 6)``.

    For the full model eq. (3) gives ``(xdot, ydot, thetadot) = S(q) (v, omega)``.
    """
    pv = np.asarray(pose_vel, dtype=float)
    out = np.zeros(pv.shape[:-1] + (6,))
    out[..., :3] = pv[..., :3]
    th, v, w = pv[..., 2], pv[..., 3], pv[..., 4]
    if model == "full":
        out[..., 3] = np.cos(th) * v - a * np.sin(th) * w
        out[..., 4] = np.sin(th) * v + a * np.cos(th) * w
        out[..., 5] = w
    else:
        out[..., 3] = v
        out[..., 4] = w
    return out


def from_native(state: np.ndarray, a, model: str) -> dict[str, np.ndarray]:
    """Split native states ``(..., 6)`` into named arrays (pose, body and earth velocity).

    ``a`` (m) is a float or an array broadcasting against ``state[..., 0]``.
    """
    st = np.asarray(state, dtype=float)
    th = st[..., 2]
    c, s = np.cos(th), np.sin(th)
    if model == "full":
        xd, yd = st[..., 3], st[..., 4]
        v, w = c * xd + s * yd, st[..., 5]
    else:
        v, w = st[..., 3], st[..., 4]
        xd, yd = c * v - a * s * w, s * v + a * c * w
    return {"x": st[..., 0], "y": st[..., 1], "theta": th, "v": v, "omega": w, "vx": xd, "vy": yd}
