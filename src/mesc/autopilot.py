"""Modified backstepping autopilot for a moving-point input, eq. (12)-(20).

The autopilot turns a desired earth-frame velocity ``(v_x, v_y)`` (the ESC output, or an
evader's motion) into wheel torques:

1. waypoint ``q_r`` carried ahead of the robot, eq. (19)-(20);
2. tracking error ``e_p``, eq. (12)-(13);
3. kinematic velocity command ``v_c``, eq. (15);
4. its derivative ``v_c_dot``, eq. (16)-(17), with the error rate of eq. (14);
5. auxiliary input ``u``, eq. (18), and the computed torque, eq. (9).

Interpretation (the paper does not give ``theta_r, v_r, omega_r`` of the moving waypoint;
evidence in ``docs/interpretation.md``): ``theta_r = atan2(v_y, v_x)``, ``omega_r = 0``;
the waypoint is a *point* target, so the longitudinal channel of eq. (15) has no
feed-forward (``v_c1 = k1 e1``, and ``k_way T k1 = 0.985`` sets the cruise speed) while the
steering gains of the second row use ``v_r = |(v_x, v_y)|``; the error rate of eq. (14) is
evaluated with the waypoint's true motion (carried rigidly while the command is held), which
gives ``e_p_dot = (omega e2, -omega e1, -omega)``.
"""

from __future__ import annotations

import math

from ._jit import kernel
from .robot import computed_torque, computed_torque_cs


@kernel
def waypoint(x, y, vx, vy, k_way, dt):
    """Moving destination point, eq. (19)-(20): ``x_r = x + k_way T v_x`` (m)."""
    return x + k_way * dt * vx, y + k_way * dt * vy


@kernel
def tracking_error(x, y, th, xr, yr, thr):
    """Tracking error in the robot frame, eq. (12)-(13); ``e3`` wrapped to (-pi, pi]."""
    c = math.cos(th)
    s = math.sin(th)
    dx = xr - x
    dy = yr - y
    e3 = math.atan2(math.sin(thr - th), math.cos(thr - th))
    return c * dx + s * dy, -s * dx + c * dy, e3


@kernel
def autopilot_command(x, y, th, v, w, vx, vy, k1, k2, k3, k4, k_way, dt, w_max):
    """Auxiliary input ``u`` of eq. (18) for a desired earth-frame velocity ``(vx, vy)``.

    Parameters
    ----------
    x, y, th : float
        Robot pose (m, m, rad).
    v, w : float
        Body-frame linear (m/s) and angular (rad/s) velocity, eq. (8).
    vx, vy : float
        Desired earth-frame velocity (m/s).
    k1, k2, k3, k4, k_way, dt : float
        Table II gains, waypoint constant and sampling time T (s).
    w_max : float
        Bound on ``omega_c`` (rad/s); where it binds, ``omega_c`` is constant and its
        derivative in eq. (17) is zero.

    Returns
    -------
    tuple of 4 floats
        ``(u1, u2, vc1, vc2)``: auxiliary input (m/s^2, rad/s^2) and the kinematic command
        ``v_c`` of eq. (15) (m/s, rad/s).
    """
    return autopilot_command_cs(
        x, y, math.cos(th), math.sin(th), v, w, vx, vy, k1, k2, k3, k4, k_way, dt, w_max
    )


@kernel
def autopilot_command_cs(x, y, c, s, v, w, vx, vy, k1, k2, k3, k4, k_way, dt, w_max):
    """:func:`autopilot_command` with the heading given as ``c = cos th, s = sin th``.

    ``theta_r = atan2(v_y, v_x)`` enters only through ``sin e3`` and ``cos e3``, which are
    formed from the command direction and ``(c, s)`` without any inverse trigonometry:
    ``sin e3 = (v_y c - v_x s) / v_r``, ``cos e3 = (v_x c + v_y s) / v_r``.  The pose
    ``(x, y)`` does not enter (the waypoint is carried with the robot).
    """
    vr = math.sqrt(vx * vx + vy * vy)
    # eq. (19)-(20) in eq. (12)-(13): q_r - q = k_way T (v_x, v_y), so the position cancels
    # and e1, e2 are the command's components along and across the heading
    along = vx * c + vy * s
    across = vy * c - vx * s
    lead = k_way * dt
    e1 = lead * along
    e2 = lead * across
    # Below 1 um/s the command direction is meaningless: hold the current heading (e3 = 0).
    if vr > 1e-6:
        inv_vr = 1.0 / vr  # one division, not two
        sin_e3 = across * inv_vr
        cos_e3 = along * inv_vr
    else:
        sin_e3 = 0.0
        cos_e3 = 1.0
    # eq. (15): point target (no longitudinal feed-forward), omega_r = 0.
    vc1 = k1 * e1
    vc2 = k2 * vr * e2 + k3 * vr * sin_e3
    # eq. (14) for a waypoint carried rigidly by the robot (command held over the step).
    ed1 = w * e2
    ed2 = -w * e1
    ed3 = -w
    # eq. (16)-(17) with constant references.
    vcd1 = k1 * ed1
    vcd2 = k2 * vr * ed2 + k3 * vr * cos_e3 * ed3
    if vc2 > w_max:
        vc2 = w_max
        vcd2 = 0.0
    elif vc2 < -w_max:
        vc2 = -w_max
        vcd2 = 0.0
    # eq. (18)
    u1 = vcd1 + k4 * (vc1 - v)
    u2 = vcd2 + k4 * (vc2 - w)
    return u1, u2, vc1, vc2


@kernel
def autopilot_torque(
    x, y, th, v, w, vx, vy, k1, k2, k3, k4, k_way, dt, w_max, m, a, inertia, wr, hw
):
    """Wheel torques ``(tau_R, tau_L)`` (N m) for a desired velocity: eq. (18) then eq. (9)."""
    u1, u2, _, _ = autopilot_command(x, y, th, v, w, vx, vy, k1, k2, k3, k4, k_way, dt, w_max)
    return computed_torque(u1, u2, v, w, m, a, inertia, wr, hw)


@kernel
def autopilot_torque_cs(
    x, y, c, s, v, w, vx, vy, k1, k2, k3, k4, k_way, dt, w_max, m, a, inertia, wr, inv_hw
):
    """:func:`autopilot_torque` with the heading given as ``(cos th, sin th)`` and
    ``inv_hw = 1 / L`` precomputed."""
    u1, u2, _, _ = autopilot_command_cs(x, y, c, s, v, w, vx, vy, k1, k2, k3, k4, k_way, dt, w_max)
    return computed_torque_cs(u1, u2, v, w, m, a, inertia, wr, inv_hw)
