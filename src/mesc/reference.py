"""Plain-Python reference loop: an independent, straightforward transcription of one game.

No compilation, no batching: one game, a Python loop over time and over robots, the
equations written out again from the paper (the full model solves ``M(q) q_ddot = ...``
with :func:`numpy.linalg.solve` rather than in closed form).  It is the oracle the compiled
engine is tested against and the baseline of the benchmark.
"""

from __future__ import annotations

import math

import numpy as np

from .world import Scenario


def _wrap(angle: float) -> float:
    return math.atan2(math.sin(angle), math.cos(angle))


def _clip(vx: float, vy: float, limit: float) -> tuple[float, float]:
    speed = math.hypot(vx, vy)
    if speed > limit:
        return vx * limit / speed, vy * limit / speed
    return vx, vy


def _deriv(s: list[float], tau: tuple[float, float], sc: Scenario, full: bool) -> list[float]:
    rp = sc.robot
    m, a, inertia, rw, hw = rp.mass, rp.axle_offset, rp.inertia, rp.wheel_radius, rp.half_width
    x, y, th, s3, s4, s5 = s
    c, si = math.cos(th), math.sin(th)
    tr, tl = tau
    if full:  # eq. (1)-(2)
        xd, yd, thd = s3, s4, s5
        mass = np.array(
            [
                [m, 0, m * a * si],
                [0, m, -m * a * c],
                [m * a * si, -m * a * c, inertia + 2 * m * a * a],
            ]
        )
        v_term = np.array([m * a * thd**2 * c, m * a * thd**2 * si, 0.0])
        b_tau = np.array([c * (tr + tl), si * (tr + tl), hw * (tr - tl)]) / rw
        lam = -m * (xd * c + yd * si) * thd
        a_t = np.array([-si, c, -a])
        qdd = np.linalg.solve(mass, b_tau - v_term - a_t * lam)
        return [xd, yd, thd, float(qdd[0]), float(qdd[1]), float(qdd[2])]
    v, w = s3, s4  # eq. (3)-(5)
    return [
        c * v - a * si * w,
        si * v + a * c * w,
        w,
        (tr + tl) / (rw * m),
        hw * (tr - tl) / (rw * (inertia + m * a * a)),
        0.0,
    ]


def _torque(
    s: list[float], cmd: tuple[float, float], sc: Scenario, full: bool, dt: float
) -> tuple[float, float]:
    rp, ap = sc.robot, sc.autopilot
    x, y, th = s[0], s[1], s[2]
    if full:
        v, w = s[3] * math.cos(th) + s[4] * math.sin(th), s[5]
    else:
        v, w = s[3], s[4]
    vx, vy = cmd
    vr = math.hypot(vx, vy)
    thr = math.atan2(vy, vx) if vr > 1e-6 else th
    xr, yr = x + ap.k_way * dt * vx, y + ap.k_way * dt * vy  # eq. (19)-(20)
    e1 = math.cos(th) * (xr - x) + math.sin(th) * (yr - y)  # eq. (13)
    e2 = -math.sin(th) * (xr - x) + math.cos(th) * (yr - y)
    e3 = _wrap(thr - th)
    vc1 = ap.k1 * e1  # eq. (15), point target
    vc2 = ap.k2 * vr * e2 + ap.k3 * vr * math.sin(e3)
    ed = (w * e2, -w * e1, -w)  # eq. (14), waypoint carried by the robot
    vcd1 = ap.k1 * ed[0]  # eq. (17)
    vcd2 = ap.k2 * vr * ed[1] + ap.k3 * vr * math.cos(e3) * ed[2]
    if abs(vc2) > rp.turn_rate_limit:
        vc2 = math.copysign(rp.turn_rate_limit, vc2)
        vcd2 = 0.0
    u1 = vcd1 + ap.k4 * (vc1 - v)  # eq. (18)
    u2 = vcd2 + ap.k4 * (vc2 - w)
    m, a, inertia, hw, rw = rp.mass, rp.axle_offset, rp.inertia, rp.half_width, rp.wheel_radius
    # eq. (9): tau = B_bar^-1 (M_bar u + V_bar_m v)
    b_bar = np.array([[1.0, 1.0], [hw, -hw]]) / rw
    rhs = np.array([m * u1 + m * a * w * w, (inertia + m * a * a) * u2])
    tau = np.linalg.solve(b_bar, rhs)
    return float(tau[0]), float(tau[1])


def _esc(
    i: int, states: list[list[float]], sc: Scenario, t: float, target_vel: tuple[float, float]
) -> tuple[float, float]:
    esc = sc.controller
    n_p = len(sc.pursuers)
    xi, yi = states[i][0], states[i][1]
    tgt = states[n_p + sc.pursuers[i].target]
    gx = gy = 0.0
    d = math.hypot(xi - tgt[0], yi - tgt[1])
    gx += esc.k_at * (xi - tgt[0]) * (d - esc.delta_it)  # eq. (30), target term
    gy += esc.k_at * (yi - tgt[1]) * (d - esc.delta_it)
    d_range = esc.d_range if esc.kind == "modified" else math.inf
    for j in range(n_p):
        if j != i:
            d = math.hypot(xi - states[j][0], yi - states[j][1])
            if sc.pursuers[j].target != sc.pursuers[i].target:  # other group: an obstacle
                if d < esc.r_obs:
                    gx += esc.k_ao * (xi - states[j][0]) * (d - esc.delta_ik)
                    gy += esc.k_ao * (yi - states[j][1]) * (d - esc.delta_ik)
            elif d < d_range:
                gx += esc.k_aa * (xi - states[j][0]) * (d - esc.delta_ij)
                gy += esc.k_aa * (yi - states[j][1]) * (d - esc.delta_ij)
    for o in sc.obstacles:  # eq. (31)
        ox, oy = o.position[0] + o.velocity[0] * t, o.position[1] + o.velocity[1] * t
        d = math.hypot(xi - ox, yi - oy)
        if d < esc.r_obs:
            gx += esc.k_ao * (xi - ox) * (d - esc.delta_ik)
            gy += esc.k_ao * (yi - oy) * (d - esc.delta_ik)
    return _clip(
        target_vel[0] - esc.k * gx, target_vel[1] - esc.k * gy, sc.robot.speed_limit
    )  # eq. (29)


def run_reference(sc: Scenario, n_steps: int | None = None) -> np.ndarray:
    """Simulate one game in plain Python.

    It covers the paper: standard and modified ESC, evaders on velocity schedules, fixed
    targets (with several evaders, other groups as obstacles).  The extensions (robust and
    true ESC, evader strategies, balanced allocation) are tested against hand-computed
    references of their own and are refused here rather than silently run as the paper's law.

    Returns
    -------
    ndarray, shape (n_steps + 1, R, 6)
        Native states at every sample (the layout of :class:`mesc.engine.Result.state`).
    """
    from .errors import ParameterError

    if sc.controller.kind not in ("standard", "modified"):
        raise ParameterError(
            f"the reference loop implements `controller.kind` 'standard' or 'modified', "
            f"got {sc.controller.kind!r}"
        )
    if sc.allocation.rule != "fixed" or any(e.strategy is not None for e in sc.evaders):
        raise ParameterError(
            "the reference loop implements fixed targets and scheduled evaders only "
            "(no `allocation.rule` 'balanced', no evader strategy)"
        )
    sim = sc.simulation
    full = sim.model == "full"
    dt = sim.dt
    steps = sim.n_steps if n_steps is None else n_steps
    a = sc.robot.axle_offset
    states: list[list[float]] = []
    for r in list(sc.pursuers) + list(sc.evaders):
        x, y = r.position
        th, v = r.heading, r.speed
        assert th is not None  # an evader's __post_init__ fills in its heading
        if full:
            states.append([x, y, th, math.cos(th) * v, math.sin(th) * v, 0.0])
        else:
            states.append([x, y, th, v, 0.0, 0.0])
    n_p = len(sc.pursuers)
    out = np.zeros((steps + 1, len(states), 6))
    out[0] = states
    for k in range(steps):
        t = k * dt
        cmds: list[tuple[float, float]] = []
        ev_cmds = [_clip(*e.motion.at(t + 1e-9 * dt), sc.robot.speed_limit) for e in sc.evaders]
        for i in range(n_p):
            ti = n_p + sc.pursuers[i].target
            if sc.controller.target_velocity == "measured":
                s = states[ti]
                tv = (
                    (s[3], s[4])
                    if full
                    else (
                        math.cos(s[2]) * s[3] - a * math.sin(s[2]) * s[4],
                        math.sin(s[2]) * s[3] + a * math.cos(s[2]) * s[4],
                    )
                )
            else:
                tv = ev_cmds[ti - n_p]
            cmds.append(_esc(i, states, sc, t, tv))
        cmds.extend(ev_cmds)
        new_states = []
        for s, cmd in zip(states, cmds, strict=True):
            tau = _torque(s, cmd, sc, full, dt)
            k1 = _deriv(s, tau, sc, full)
            k2 = _deriv([s[n] + dt / 2 * k1[n] for n in range(6)], tau, sc, full)
            k3 = _deriv([s[n] + dt / 2 * k2[n] for n in range(6)], tau, sc, full)
            k4 = _deriv([s[n] + dt * k3[n] for n in range(6)], tau, sc, full)
            new_states.append(
                [s[n] + dt / 6 * (k1[n] + 2 * k2[n] + 2 * k3[n] + k4[n]) for n in range(6)]
            )
        states = new_states
        out[k + 1] = states
    return out
