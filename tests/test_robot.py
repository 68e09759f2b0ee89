"""Robot dynamics and kinematics, eq. (1)-(11): analytic motions and model consistency."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mesc import autopilot, integrate, robot
from mesc.engine import simulate
from mesc.errors import ParameterError
from mesc.experiments import scenario_a
from mesc.params import RobotParams

H = 0.005  # the paper's sampling time T (s)


def _run(s, n, h, torque, phys, full, step=integrate.rk4_step):
    """Integrate one robot ``n`` steps; ``torque(k, s)`` gives ``(tau_R, tau_L)`` held over step k."""
    m, a, inertia, wr, hw = phys
    out = np.empty((n + 1, 6))
    s = tuple(float(x) for x in s)
    out[0] = s
    for k in range(n):
        tr, tl = torque(k, s)
        s = step(*s, tr, tl, h, m, a, inertia, wr, hw, full)
        out[k + 1] = s
    return out


def _zero(k, s):
    return 0.0, 0.0


# ---------------------------------------------------------------- analytic motions


@pytest.mark.parametrize("model", ["reduced", "full"])
@pytest.mark.parametrize("heading", [0.0, 0.9, -2.4])
def test_straight_line_constant_speed(phys, model, heading):
    """Zero torque, omega = 0: x = x0 + v cos(th) t, y = y0 + v sin(th) t (tol 1e-9 m)."""
    a = phys[1]
    v, n = 1.7, 2000
    s0 = robot.to_native(np.array([3.0, -4.0, heading, v, 0.0]), a, model)
    out = _run(s0, n, H, _zero, phys, model == "full")
    t = np.arange(n + 1) * H
    np.testing.assert_allclose(out[:, 0], 3.0 + v * math.cos(heading) * t, rtol=0, atol=1e-9)
    np.testing.assert_allclose(out[:, 1], -4.0 + v * math.sin(heading) * t, rtol=0, atol=1e-9)
    np.testing.assert_allclose(out[:, 2], heading, rtol=0, atol=1e-15)
    body = robot.from_native(out, a, model)
    np.testing.assert_allclose(body["v"], v, rtol=0, atol=1e-12)
    np.testing.assert_allclose(body["omega"], 0.0, rtol=0, atol=1e-15)


@pytest.mark.parametrize("model", ["reduced", "full"])
def test_pure_rotation(phys, model):
    """v = 0, omega const, zero torque: theta = theta0 + omega t; C circles A at radius a.

    The centre of mass C sits a = 1e-5 m ahead of the axle, so its position moves by at most
    2a: x - x0 = a (cos th - cos th0), y - y0 = a (sin th - sin th0).
    """
    a = phys[1]
    th0, w, n = 0.4, 1.3, 2000
    s0 = robot.to_native(np.array([1.0, 2.0, th0, 0.0, w]), a, model)
    out = _run(s0, n, H, _zero, phys, model == "full")
    t = np.arange(n + 1) * H
    th = th0 + w * t
    np.testing.assert_allclose(out[:, 2], th, rtol=0, atol=1e-11)
    assert np.max(np.hypot(out[:, 0] - 1.0, out[:, 1] - 2.0)) <= 2 * a * (1 + 1e-9)
    np.testing.assert_allclose(out[:, 0] - 1.0, a * (np.cos(th) - math.cos(th0)), atol=1e-14)
    np.testing.assert_allclose(out[:, 1] - 2.0, a * (np.sin(th) - math.sin(th0)), atol=1e-14)
    body = robot.from_native(out, a, model)
    np.testing.assert_allclose(body["v"], 0.0, atol=1e-14)
    np.testing.assert_allclose(body["omega"], w, rtol=1e-14)


def _arc_centre(x0, y0, th0, v0, w0, a):
    """Centre of the circle traced by C at constant (v, omega) (reduced model, eq. 3)."""
    r = v0 / w0
    return np.array(
        [x0 - r * math.sin(th0) - a * math.cos(th0), y0 + r * math.cos(th0) - a * math.sin(th0)]
    )


def test_constant_curvature_arc_zero_torque(phys):
    """Zero torque keeps (v, omega): C stays on a circle of radius hypot(v/omega, a) (1e-9 m)."""
    a = phys[1]
    x0, y0, th0, v0, w0 = 2.0, -1.0, 0.3, 1.2, 0.4
    n = int(math.ceil(2 * math.pi / w0 / H))  # one revolution
    out = _run((x0, y0, th0, v0, w0, 0.0), n, H, _zero, phys, False)
    d = np.linalg.norm(out[:, :2] - _arc_centre(x0, y0, th0, v0, w0, a), axis=1)
    np.testing.assert_allclose(d, math.hypot(v0 / w0, a), rtol=0, atol=1e-9)


def test_constant_curvature_arc_computed_torque(phys):
    """Eq. (9) with u = 0: a circle of radius v/omega up to the paper's V_bar_m term.

    ``computed_torque`` keeps ``V_bar_m v = (m a omega^2, 0)`` literally, while the reduced
    plant's exact Coriolis term is zero, so the loop sees ``v_dot = a omega^2`` (1.6e-6 m/s^2
    here) and the path is a slow spiral: over one revolution (t_end = 2 pi / omega) the distance
    to the centre drifts by at most ``a omega t_end`` = 6.3e-5 m. Tolerances: the drift bound
    (+1e-9 m) against the circle, 1e-9 m against the exact spiral.
    """
    m, a, inertia, wr, hw = phys
    x0, y0, th0, v0, w0 = 2.0, -1.0, 0.3, 1.2, 0.4
    n = int(math.ceil(2 * math.pi / w0 / H))
    t = np.arange(n + 1) * H

    def torque(k, s):
        return robot.computed_torque(0.0, 0.0, s[3], s[4], m, a, inertia, wr, hw)

    out = _run((x0, y0, th0, v0, w0, 0.0), n, H, torque, phys, False)
    # omega is untouched, v grows at a omega^2 (the V_bar_m force)
    np.testing.assert_allclose(out[:, 4], w0, rtol=0, atol=1e-15)
    alpha = a * w0 * w0
    np.testing.assert_allclose(out[:, 3], v0 + alpha * t, rtol=0, atol=1e-12)
    # circle of radius v0/omega, within the stated drift bound
    d = np.linalg.norm(out[:, :2] - _arc_centre(x0, y0, th0, v0, w0, a), axis=1)
    bound = a * w0 * t[-1]
    assert np.max(np.abs(d - math.hypot(v0 / w0, a))) <= bound + 1e-9
    assert bound < 1e-4
    # exact spiral: axle point A' = (v0 + alpha t) e^{i theta}, C = A + a e^{i theta}
    e0 = np.exp(1j * th0)
    ewt = np.exp(1j * w0 * t)
    a_pt = (x0 + 1j * y0 - a * e0) + e0 * (
        ((v0 + alpha * t) * ewt - v0) / (1j * w0) + alpha * (ewt - 1) / w0**2
    )
    c_pt = a_pt + a * e0 * ewt
    np.testing.assert_allclose(out[:, 0] + 1j * out[:, 1], c_pt, rtol=0, atol=1e-9)


# ---------------------------------------------------------------- full vs reduced


def test_full_and_reduced_models_agree(phys):
    """Same initial condition and torques: the full (eq. 1-2) and reduced (eq. 3-5) models
    describe the same motion (the exact reduced Coriolis term vanishes).

    Integrated with RK4 at T = 0.005 s for 10 s with torques that keep |omega| < 1.4 rad/s;
    agreement to 1e-8 (m, rad, m/s), and the gap is RK4 discretisation: halving the step
    shrinks it by about 2^4.
    """
    a = phys[1]
    pv = np.array([1.0, 2.0, 0.3, 0.5, 0.2])

    def torque(h):
        return lambda k, s: (1.0 + 0.3 * math.sin(k * h), 1.0 + 0.3 * math.cos(2 * k * h))

    gaps = []
    for h in (H, H / 2):
        n = int(round(10.0 / h))
        full = robot.from_native(
            _run(robot.to_native(pv, a, "full"), n, h, torque(h), phys, True), a, "full"
        )
        red = robot.from_native(
            _run(robot.to_native(pv, a, "reduced"), n, h, torque(h), phys, False), a, "reduced"
        )
        gap = max(float(np.max(np.abs(full[k] - red[k]))) for k in full)
        gaps.append(gap)
        if h == H:
            assert gap < 1e-8
            # the motion is not trivial: it turns and accelerates
            assert np.ptp(red["theta"]) > 1.0 and np.ptp(red["v"]) > 0.5
    assert 8.0 < gaps[0] / gaps[1] < 32.0


# ---------------------------------------------------------------- nonholonomic constraint


def _closed_loop_a(sc, step):
    """Experiment A (one robot, Table III schedule) on the full model, in a Python loop."""
    rp, ap, sim = sc.robot, sc.autopilot, sc.simulation
    m, a, inertia, wr, hw = rp.mass, rp.axle_offset, rp.inertia, rp.wheel_radius, rp.half_width
    sched = sc.evaders[0].motion
    dt = sim.dt
    s0 = robot.to_native(np.array([0.0, 0.0, sc.evaders[0].heading, 0.0, 0.0]), a, "full")

    def torque(k, s):
        vx, vy = sched.at(k * dt + 1e-9 * dt)
        v, w = robot.body_velocity(s[2], s[3], s[4], s[5], True)
        return autopilot.autopilot_torque(
            s[0], s[1], s[2], v, w, vx, vy, ap.k1, ap.k2, ap.k3, ap.k4, ap.k_way, dt,
            rp.turn_rate_limit, m, a, inertia, wr, hw,
        )  # fmt: skip

    return _run(s0, sim.n_steps, dt, torque, (m, a, inertia, wr, hw), True, step=step)


def test_full_model_keeps_nonholonomic_constraint():
    """200 s of experiment A on the full model: |A(q) q_dot| < 1e-6 m/s with RK4 (engine),
    while explicit Euler in the same closed loop breaks it by orders of magnitude more."""
    sc = scenario_a()
    assert sc.simulation.model == "full" and sc.simulation.duration == 200.0
    a = sc.robot.axle_offset
    res = simulate(sc)
    engine_traj = res.state[0, :, 0, :]
    rk4_res = np.max(np.abs(robot.constraint_residual(engine_traj, a)))
    assert rk4_res < 1e-6
    # the robot did move and turn (the residual is not trivially zero)
    assert np.ptp(engine_traj[:, 0]) > 50 and np.ptp(engine_traj[:, 2]) > 3
    # the same loop in Python with RK4 reproduces the engine, with Euler it drifts
    rk4_traj = _closed_loop_a(sc, integrate.rk4_step)
    np.testing.assert_allclose(rk4_traj, engine_traj, rtol=0, atol=1e-9)
    euler_traj = _closed_loop_a(sc, integrate.euler_step)
    euler_res = np.max(np.abs(robot.constraint_residual(euler_traj, a)))
    assert euler_res > 1e-4
    assert euler_res > 1e4 * rk4_res


# ---------------------------------------------------------------- eq. (2) matrices

masses = st.floats(1.0, 200.0)
offsets = st.floats(0.0, 0.3)
inertias = st.floats(0.05, 20.0)
angles = st.floats(-10.0, 10.0)


@given(th=angles, m=masses, a=offsets, inertia=inertias)
def test_mass_matrix_symmetric_positive_definite(th, m, a, inertia):
    mm = robot.mass_matrix(th, m, a, inertia)
    assert mm.shape == (3, 3)
    np.testing.assert_array_equal(mm, mm.T)
    eig = np.linalg.eigvalsh(mm)
    # Schur complement of the m I_2 block is I_c + m a^2 > 0
    assert eig.min() > 0
    np.testing.assert_allclose(np.linalg.det(mm), m * m * (inertia + m * a * a), rtol=1e-9)


@given(th=angles, m=masses, a=offsets, inertia=inertias)
def test_reduced_inertia_is_s_transpose_m_s(th, m, a, inertia):
    """``M_bar = S^T M S = diag(m, I_c + m a^2)`` (eq. 4-6), the mass the reduced model uses."""
    s = np.array([[math.cos(th), -a * math.sin(th)], [math.sin(th), a * math.cos(th)], [0, 1]])
    mbar = s.T @ robot.mass_matrix(th, m, a, inertia) @ s
    np.testing.assert_allclose(mbar, np.diag([m, inertia + m * a * a]), rtol=1e-12, atol=1e-9)


vel = st.floats(-5.0, 5.0)
tau = st.floats(-20.0, 20.0)


@given(
    th=angles, xd=vel, yd=vel, thd=vel, tr=tau, tl=tau,
    m=masses, a=offsets, inertia=inertias, wr=st.floats(0.02, 0.5), hw=st.floats(0.05, 1.0),
)  # fmt: skip
def test_full_rhs_solves_eq2(th, xd, yd, thd, tr, tl, m, a, inertia, wr, hw):
    """``full_rhs`` is M q_dd = B tau - V - A^T lambda, eq. (1)-(2), checked by numpy.solve."""
    c, s = math.cos(th), math.sin(th)
    out = robot.full_rhs(1.5, -2.0, th, xd, yd, thd, tr, tl, m, a, inertia, wr, hw)
    assert out[:3] == (xd, yd, thd)
    b = np.array([[c, c], [s, s], [hw, -hw]]) / wr
    v_term = np.array([m * a * thd**2 * c, m * a * thd**2 * s, 0.0])
    a_t = np.array([-s, c, -a])
    lam = -m * (xd * c + yd * s) * thd
    rhs = b @ np.array([tr, tl]) - v_term - a_t * lam
    qdd = np.linalg.solve(robot.mass_matrix(th, m, a, inertia), rhs)
    scale = np.abs(rhs).max() / min(m, inertia) + 1e-12
    np.testing.assert_allclose(np.array(out[3:]), qdd, rtol=1e-9, atol=1e-11 * scale)


@given(th=angles, v=vel, w=vel, tr=tau, tl=tau, a=offsets)
def test_full_rhs_projects_onto_reduced_rhs(phys, th, v, w, tr, tl, a):
    """On the constraint manifold the full model's body acceleration is the reduced one."""
    m, _, inertia, wr, hw = phys
    full = robot.to_native(np.array([0.0, 0.0, th, v, w]), a, "full")
    d = robot.full_rhs(*full, tr, tl, m, a, inertia, wr, hw)
    r = robot.reduced_rhs(0.0, 0.0, th, v, w, tr, tl, m, a, inertia, wr, hw)
    c, s = math.cos(th), math.sin(th)
    # v = xd c + yd s  =>  v_dot = xdd c + ydd s + thd (-xd s + yd c)
    vdot = d[3] * c + d[4] * s + d[2] * (-full[3] * s + full[4] * c)
    np.testing.assert_allclose(d[:3], r[:3], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(vdot, r[3], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(d[5], r[4], rtol=1e-9, atol=1e-9)
    # constraint residual stays zero to first order: A q_dd + A_dot q_dot = 0
    a_dot_qd = -c * d[2] * full[3] - s * d[2] * full[4]
    np.testing.assert_allclose(-s * d[3] + c * d[4] - a * d[5] + a_dot_qd, 0.0, atol=1e-9)


@given(th=angles, v=vel, w=vel, a=offsets)
def test_native_round_trip(th, v, w, a):
    for model in ("full", "reduced"):
        nat = robot.to_native(np.array([0.5, -0.5, th, v, w]), a, model)
        back = robot.from_native(nat, a, model)
        np.testing.assert_allclose([back["v"], back["omega"]], [v, w], atol=1e-12)
        bv = robot.body_velocity(nat[2], nat[3], nat[4], nat[5], model == "full")
        np.testing.assert_allclose(bv, [v, w], atol=1e-12)
        ev = robot.earth_velocity(nat[2], nat[3], nat[4], a, model == "full")
        np.testing.assert_allclose(ev, [back["vx"], back["vy"]], atol=1e-12)
    assert robot.constraint_residual(robot.to_native(np.array([0, 0, th, v, w]), a, "full"), a) == (
        pytest.approx(0.0, abs=1e-12)
    )


def test_robot_params_validation():
    with pytest.raises(ParameterError, match=r"robot\.mass") as exc:
        RobotParams(mass=-1)
    assert "-1" in str(exc.value)
    with pytest.raises(ParameterError, match=r"robot\.axle_offset"):
        RobotParams(axle_offset=-1e-3)
    with pytest.raises(ParameterError, match=r"robot\.speed_limit.*nan"):
        RobotParams(speed_limit=float("nan"))
    assert RobotParams(speed_limit=math.inf).speed_limit == math.inf
