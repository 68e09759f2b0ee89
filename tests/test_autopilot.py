"""Modified backstepping autopilot, eq. (12)-(20)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mesc import autopilot
from mesc.engine import simulate
from mesc.params import AutopilotParams, RobotParams, SimulationParams
from mesc.world import Evader, Schedule

AP = AutopilotParams()
DT = 0.005
coord = st.floats(-100.0, 100.0)
angle = st.floats(-20.0, 20.0)
speed = st.floats(-3.0, 3.0)


@given(x=coord, y=coord, vx=speed, vy=speed, k_way=st.floats(1.0, 500.0), dt=st.floats(1e-4, 0.1))
def test_waypoint_eq19_20(x, y, vx, vy, k_way, dt):
    assert autopilot.waypoint(x, y, vx, vy, k_way, dt) == (
        x + k_way * dt * vx,
        y + k_way * dt * vy,
    )


def test_waypoint_table_values():
    """k_way T = 197 * 0.005 = 0.985 s of look-ahead."""
    xr, yr = autopilot.waypoint(1.0, 2.0, 1.5, -0.5, 197.0, 0.005)
    assert xr == pytest.approx(1.0 + 0.985 * 1.5, abs=1e-14)
    assert yr == pytest.approx(2.0 - 0.985 * 0.5, abs=1e-14)


@given(x=coord, y=coord, th=angle, xr=coord, yr=coord, thr=angle)
def test_tracking_error_is_rotation_by_theta(x, y, th, xr, yr, thr):
    """Eq. (13): (e1, e2) = R(-theta) (q_r - q); e3 = theta_r - theta wrapped to (-pi, pi]."""
    e1, e2, e3 = autopilot.tracking_error(x, y, th, xr, yr, thr)
    rot = np.array([[math.cos(th), math.sin(th)], [-math.sin(th), math.cos(th)]])
    d = np.array([xr - x, yr - y])
    scale = 1e-12 * (1.0 + np.abs(d).max())
    np.testing.assert_allclose([e1, e2], rot @ d, rtol=0, atol=scale)
    # rotating back gives the earth-frame offset; the length is preserved
    np.testing.assert_allclose(rot.T @ np.array([e1, e2]), d, rtol=0, atol=scale)
    assert math.hypot(e1, e2) == pytest.approx(math.hypot(*d), rel=1e-12, abs=1e-12)
    # e3: within [-pi, pi] (float -pi lies inside the real interval (-pi, pi]) and congruent
    assert -math.pi <= e3 <= math.pi
    assert math.cos(e3) == pytest.approx(math.cos(thr - th), abs=1e-12)
    assert math.sin(e3) == pytest.approx(math.sin(thr - th), abs=1e-12)
    k = (thr - th - e3) / (2 * math.pi)
    assert abs(k - round(k)) < 1e-9


def test_tracking_error_wrap_boundary():
    """A heading error of exactly +pi stays +pi (closed end), just past it wraps to ~ -pi."""
    assert autopilot.tracking_error(0, 0, 0.0, 1, 0, math.pi)[2] == math.pi
    assert autopilot.tracking_error(0, 0, -math.pi / 2, 1, 0, math.pi / 2)[2] > 0
    e3 = autopilot.tracking_error(0, 0, 0.0, 1, 0, math.pi + 1e-6)[2]
    assert e3 == pytest.approx(-math.pi + 1e-6, abs=1e-12)
    assert autopilot.tracking_error(0, 0, 0.0, 1, 0, 2 * math.pi + 0.5)[2] == pytest.approx(0.5)


def _single_robot(make, vx, vy, heading, duration, model="reduced", robot=None):
    sc = make(
        evaders=(Evader((1.0, -2.0), Schedule.constant((vx, vy)), heading=heading),),
        robot=robot or RobotParams(),
        autopilot=AP,
        simulation=SimulationParams(dt=DT, duration=duration, model=model),
    )
    return simulate(sc)


@pytest.mark.parametrize("direction", [0.0, 0.7, -2.0, math.pi])
def test_speed_error_decays_with_k4(robots_only, direction):
    """Robot at rest heading along the command, |v_cmd| = 1.5 m/s: e1 = k_way T |v_cmd| stays
    constant, so v_c1 = k1 k_way T |v_cmd| and the speed error obeys e' = -k4 e (eq. 18).

    Fitted log-slope on t in [0.5, 5] s within 5% of -k4 = -1.48 (sampled: ln(1 - k4 T)/T)."""
    vx, vy = 1.5 * math.cos(direction), 1.5 * math.sin(direction)
    res = _single_robot(robots_only, vx, vy, math.atan2(vy, vx), 5.0)
    t = res.t
    v = res.state[0, :, 0, 3]
    v_target = AP.k1 * AP.k_way * DT * 1.5
    err = v_target - v
    assert err[0] == pytest.approx(v_target)
    assert np.all(err > 0)
    mask = (t >= 0.5) & (t <= 5.0 + 1e-9)
    slope, _ = np.polyfit(t[mask], np.log(err[mask]), 1)
    assert abs(slope - (-AP.k4)) <= 0.05 * AP.k4
    # the sampled loop is exactly geometric: (1 - k4 T) per sample
    assert slope == pytest.approx(math.log(1 - AP.k4 * DT) / DT, rel=1e-6)
    # no steering: omega stays 0 and the heading stays on the command
    assert np.max(np.abs(res.state[0, :, 0, 4])) < 1e-12
    np.testing.assert_allclose(res.state[0, :, 0, 2], math.atan2(vy, vx), atol=1e-12)


@pytest.mark.parametrize("model", ["reduced", "full"])
@pytest.mark.parametrize(("direction", "offset"), [(0.0, 1.0), (0.7, -1.2), (-2.0, 2.5)])
def test_steady_state_speed_and_heading(robots_only, model, direction, offset):
    """Command held: body speed -> k1 k_way T |cmd| = 0.985 |cmd| and heading -> atan2(vy, vx)
    from a start at rest turned away by ``offset`` rad (30 s, tol 1e-9)."""
    cmd = 1.5
    vx, vy = cmd * math.cos(direction), cmd * math.sin(direction)
    res = _single_robot(robots_only, vx, vy, direction + offset, 30.0, model)
    st_ = res.states()
    v_end = st_["v"][0, -1, 0]
    th_end = st_["theta"][0, -1, 0]
    assert v_end == pytest.approx(AP.k1 * AP.k_way * DT * cmd, abs=1e-9)
    assert v_end == pytest.approx(0.985 * cmd, abs=1e-9)
    assert abs(math.atan2(math.sin(th_end - direction), math.cos(th_end - direction))) < 1e-9
    assert abs(st_["omega"][0, -1, 0]) < 1e-9
    # earth velocity of C is then 0.985 of the command, in its direction
    np.testing.assert_allclose(
        [st_["vx"][0, -1, 0], st_["vy"][0, -1, 0]], [0.985 * vx, 0.985 * vy], atol=1e-8
    )


@given(
    th=angle, v=speed, w=st.floats(-5.0, 5.0), vx=speed, vy=speed,
    w_max=st.floats(0.1, 5.0),
)  # fmt: skip
def test_turn_rate_limit_bounds_omega_c(th, v, w, vx, vy, w_max):
    """``omega_c`` (vc2 of eq. 15) is clipped to +-turn_rate_limit; where it binds its
    derivative is dropped, u2 = k4 (w_max sign - omega); the linear channel is unaffected."""
    gains = (AP.k1, AP.k2, AP.k3, AP.k4, AP.k_way, DT)
    u1, u2, vc1, vc2 = autopilot.autopilot_command(3.0, -1.0, th, v, w, vx, vy, *gains, w_max)
    f1, f2, fc1, fc2 = autopilot.autopilot_command(3.0, -1.0, th, v, w, vx, vy, *gains, math.inf)
    assert abs(vc2) <= w_max
    assert (u1, vc1) == (f1, fc1)
    if abs(fc2) > w_max:
        assert vc2 == math.copysign(w_max, fc2)
        assert u2 == pytest.approx(AP.k4 * (vc2 - w), rel=1e-12, abs=1e-12)
    else:
        assert (u2, vc2) == (f2, fc2)


def test_turn_rate_limit_binds_for_large_heading_error():
    """Command perpendicular to the heading: unclipped omega_c = k2 vr e2 + k3 vr sin(e3)
    = 1.5 (8 * 0.985 * 1.5 + 1) = 19.23 rad/s, clipped to 3."""
    gains = (AP.k1, AP.k2, AP.k3, AP.k4, AP.k_way, DT)
    _, _, _, free = autopilot.autopilot_command(0, 0, 0.0, 0, 0, 0.0, 1.5, *gains, math.inf)
    assert free == pytest.approx(1.5 * (8 * 0.985 * 1.5 + 1), rel=1e-12)
    _, u2, _, vc2 = autopilot.autopilot_command(0, 0, 0.0, 0, 0, 0.0, -1.5, *gains, 3.0)
    assert vc2 == -3.0 and u2 == pytest.approx(-3.0 * AP.k4)


def test_engine_omega_respects_turn_rate_limit(robots_only):
    """In closed loop the robot's yaw rate follows the clipped command: |omega| <= w_max."""
    res = _single_robot(robots_only, 0.0, 1.5, 0.0, 5.0, robot=RobotParams(turn_rate_limit=2.0))
    omega = res.state[0, :, 0, 4]
    assert np.max(np.abs(omega)) <= 2.0 + 1e-9
    assert np.max(np.abs(omega)) > 1.0  # it did turn hard
