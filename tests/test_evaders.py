"""Evader strategies (schedule, waypoints, flee, random walk) and moving obstacles."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from mesc.engine import MIN_PO, simulate
from mesc.errors import ScenarioError
from mesc.esc import formation_equilibrium, gradient
from mesc.evaders import (
    KIND_SCHEDULE,
    Flee,
    RandomWalk,
    Waypoints,
    flee_command,
    strategy_id,
    strategy_named,
)
from mesc.params import EscParams, SimulationParams
from mesc.scenario_file import dumps, loads
from mesc.world import Batch, Evader, Obstacle, Pursuer, Scenario, Schedule

KIND_WAYPOINTS = strategy_id(strategy_named("waypoints"))
KIND_FLEE = strategy_id(strategy_named("flee"))

DT = 0.005


def _sim(duration: float, model: str = "full") -> SimulationParams:
    return SimulationParams(duration=duration, model=model)


def _far_pursuer() -> tuple[Pursuer, ...]:
    """One pursuer 80 m away: it cannot come near the evader in a short run."""
    return (Pursuer((-80.0, -60.0)),)


def _flee_call(st, n_p, par, base=(0.0, 0.0), e_row=None):
    """The compiled kernel on a flee evader in row ``e_row`` (default: the last row)."""
    st = np.ascontiguousarray(st, dtype=float)
    row = st.shape[0] - 1 if e_row is None else e_row
    xy = np.ascontiguousarray(st[:, :2].T)  # (R, 1 lane): the block layout
    vx, vy, _ = flee_command(
        np.asarray(par, dtype=float), np.zeros((1, 2)), 0, 0, float(st[row, 0]),
        float(st[row, 1]), np.ascontiguousarray(st[:, :1]), np.ascontiguousarray(st[:, 1:2]),
        n_p, 0, float(base[0]), float(base[1]),
    )  # fmt: skip
    del xy
    return vx, vy


# ---------------------------------------------------------------- schedule (the paper)


def test_straight_line_command_is_the_schedule_velocity_exactly():
    """A lone straight-line evader is commanded exactly its schedule velocity at every sample."""
    v = (0.7, -0.3)
    sc = Scenario(_far_pursuer(), (Evader((0.0, 0.0), Schedule.constant(v)),), simulation=_sim(3.0))
    res = simulate(sc)
    cmd = res.command[0, :, 1]
    assert cmd.shape == (601, 2)
    assert np.all(cmd[:, 0] == v[0]) and np.all(cmd[:, 1] == v[1])


def test_piecewise_schedule_switches_at_listed_times():
    """Schedule (0, 1, 2.5): the evader command is v0 before t=1, v1 on [1, 2.5), v2 after."""
    vels = ((0.5, 0.0), (0.0, 0.5), (-0.3, -0.3))
    sched = Schedule((0.0, 1.0, 2.5), vels)
    sc = Scenario(_far_pursuer(), (Evader((0.0, 0.0), sched),), simulation=_sim(4.0))
    res = simulate(sc)
    cmd = res.command[0, :, 1]
    k1, k2 = 200, 500  # samples at t = 1.0 and t = 2.5 with dt = 0.005
    assert res.t[k1] == pytest.approx(1.0, abs=1e-12) and res.t[k2] == pytest.approx(2.5, abs=1e-12)
    np.testing.assert_array_equal(cmd[:k1], np.broadcast_to(vels[0], (k1, 2)))
    np.testing.assert_array_equal(cmd[k1:k2], np.broadcast_to(vels[1], (k2 - k1, 2)))
    np.testing.assert_array_equal(cmd[k2:], np.broadcast_to(vels[2], (len(cmd) - k2, 2)))
    # Schedule.at agrees with the engine at every sample
    np.testing.assert_array_equal(cmd, np.array([sched.at(t) for t in res.t]))


def test_schedule_above_speed_limit_is_clipped_keeping_direction():
    """A (3, 4) m/s schedule is commanded as speed_limit * (0.6, 0.8)."""
    sc = Scenario(
        _far_pursuer(), (Evader((0.0, 0.0), Schedule.constant((3.0, 4.0))),), simulation=_sim(0.5)
    )
    res = simulate(sc)
    vmax = sc.robot.speed_limit
    np.testing.assert_allclose(
        res.command[0, :, 1],
        np.broadcast_to((0.6 * vmax, 0.8 * vmax), (101, 2)),
        rtol=0,
        atol=1e-12,
    )


# ---------------------------------------------------------------- waypoints


def test_waypoints_initial_command_points_to_first_waypoint_at_speed():
    """At t=0 an evader at (1, 1) heading to (4, 5) at 1.5 m/s is commanded (0.9, 1.2)."""
    ev = Evader((1.0, 1.0), strategy=Waypoints(((4.0, 5.0), (0.0, 9.0)), speed=1.5))
    assert ev.heading == pytest.approx(math.atan2(4.0, 3.0), abs=1e-15)
    sc = Scenario(_far_pursuer(), (ev,), simulation=_sim(0.1))
    batch = Batch.from_scenarios([sc])
    assert batch.evader_kind[0, 0] == KIND_WAYPOINTS
    np.testing.assert_array_equal(batch.evader_par[0, 0], (1.5, 1.0, 0.0))
    res = simulate(sc)
    np.testing.assert_allclose(res.command[0, 0, 1], (0.9, 1.2), rtol=0, atol=1e-12)


def _waypoint_reference(xy, points, speed, reach, loop):
    """Pure-Python waypoint logic on recorded positions: (commands, waypoint index per sample)."""
    n = len(points)
    i = 0
    cmds = np.zeros((len(xy), 2))
    idx = np.zeros(len(xy), dtype=int)
    for k, (x, y) in enumerate(xy):
        if i < n:
            dx, dy = points[i][0] - x, points[i][1] - y
            if dx * dx + dy * dy < reach * reach:
                i += 1
                if i >= n and loop:
                    i = 0
                if i < n:
                    dx, dy = points[i][0] - x, points[i][1] - y
        idx[k] = i
        if i < n:
            d = math.hypot(dx, dy)
            cmds[k] = (speed * dx / d, speed * dy / d)
    return cmds, idx


def test_waypoints_visited_in_order_then_stop():
    """Square route: each waypoint is reached (< reach) in order, commands follow it, then stop."""
    pts = ((5.0, 0.0), (5.0, 5.0), (0.0, 5.0))
    speed, reach = 1.0, 0.5
    sc = Scenario(
        (),
        (Evader((0.0, 0.0), strategy=Waypoints(pts, speed=speed, reach=reach)),),
        kind="autopilot",
        simulation=_sim(20.0),
    )
    res = simulate(sc)
    xy = res.state[0, :, 0, :2]
    ref, idx = _waypoint_reference(xy, pts, speed, reach, loop=False)
    np.testing.assert_allclose(res.command[0, :, 0], ref, rtol=0, atol=1e-12)
    # the waypoint index runs 0, 1, 2, 3 (done) without skipping or going back
    assert set(np.diff(idx)) <= {0, 1} and idx[0] == 0 and idx[-1] == 3
    first_in = []
    for k, p in enumerate(pts):
        d = np.hypot(*(xy - p).T)
        switch = int(np.argmax(idx > k))  # first sample heading past waypoint k
        assert d[switch] < reach  # it switched because it arrived
        assert np.all(d[idx == k] >= reach)  # and not before
        first_in.append(int(np.argmax(d < reach)))
    assert first_in == sorted(first_in) and len(set(first_in)) == 3
    # after the last: zero command, and the robot has come to rest
    np.testing.assert_array_equal(res.command[0, -1, 0], (0.0, 0.0))
    s = res.states()
    assert math.hypot(s["vx"][0, -1, 0], s["vy"][0, -1, 0]) < 1e-2
    assert np.hypot(*(xy[-1] - pts[-1])) < reach + 0.5


def test_waypoints_loop_goes_back_to_first():
    """With loop = true, after the last waypoint the evader heads to the first again."""
    pts = ((4.0, 0.0), (4.0, 4.0))
    speed, reach = 1.0, 0.5
    sc = Scenario(
        (),
        (Evader((0.0, 0.0), strategy=Waypoints(pts, speed=speed, reach=reach, loop=True)),),
        kind="autopilot",
        simulation=_sim(16.0),
    )
    res = simulate(sc)
    xy = res.state[0, :, 0, :2]
    ref, idx = _waypoint_reference(xy, pts, speed, reach, loop=True)
    np.testing.assert_allclose(res.command[0, :, 0], ref, rtol=0, atol=1e-12)
    # index sequence 0 -> 1 -> 0 -> 1 ...: it went back to the first waypoint and reached it
    changes = idx[1:][np.diff(idx) != 0]
    assert list(changes[:3]) == [1, 0, 1]
    d0 = np.hypot(*(xy - pts[0]).T)
    back = int(np.flatnonzero(np.diff(idx) == -1)[0]) + 1
    assert d0[back:].min() < reach  # the first waypoint is reached a second time
    assert np.all(np.hypot(*res.command[0, :, 0].T) == pytest.approx(speed, abs=1e-12))


# ---------------------------------------------------------------- flee


def test_flee_kernel_hand_computed():
    """Flee kernel: base + gain * sum (x_e - x_p)/|x_e - x_p|^2 over pursuers in range, clipped."""
    e = (1.0, 2.0)
    par = (2.0, 10.0**2, 5.0)  # speed, range^2, gain
    # one pursuer at (-2, -2): offset (3, 4), d^2 = 25; one at (1, -10) out of range (12 m)
    st = [(-2.0, -2.0), (1.0, -10.0), e]
    vx, vy = _flee_call(st, 2, par, base=(0.1, 0.2))
    assert (vx, vy) == pytest.approx((0.1 + 5 * 3 / 25, 0.2 + 5 * 4 / 25), abs=1e-15)
    assert (vx, vy) == pytest.approx((0.7, 1.0), abs=1e-15)
    # the same with speed 1: (0.7, 1.0) scaled to unit length
    vx, vy = _flee_call(st, 2, (1.0, 100.0, 5.0), base=(0.1, 0.2))
    n = math.hypot(0.7, 1.0)
    assert (vx, vy) == pytest.approx((0.7 / n, 1.0 / n), abs=1e-15)
    # two pursuers in range add up: (4, 2) gives offset (-3, 0), d^2 = 9
    st2 = [(-2.0, -2.0), (4.0, 2.0), e]
    vx, vy = _flee_call(st2, 2, (5.0, 100.0, 5.0), base=(0.1, 0.2))
    assert (vx, vy) == pytest.approx((0.7 - 5.0 / 3.0, 1.0), abs=1e-14)


def test_flee_out_of_range_is_the_schedule_and_range_is_strict():
    """No pursuer closer than range: the command is the base velocity; range itself is out."""
    par = (3.0, 10.0**2, 5.0)
    assert _flee_call([(10.0, 0.0), (0.0, 0.0)], 1, par, base=(0.4, -0.2)) == (0.4, -0.2)
    assert _flee_call([(30.0, 30.0), (0.0, 0.0)], 1, par, base=(0.4, -0.2)) == (0.4, -0.2)
    vx, vy = _flee_call([(9.5, 0.0), (0.0, 0.0)], 1, par, base=(0.4, -0.2))
    assert (vx, vy) == pytest.approx((0.4 - 5.0 / 9.5, -0.2), abs=1e-15)
    # evaders are not pursuers: a second evader row is ignored
    st = [(9.5, 0.0), (0.0, 0.0), (0.5, 0.0)]
    assert _flee_call(st, 1, par, base=(0.0, 0.0), e_row=1) == pytest.approx(
        (-5.0 / 9.5, 0.0), abs=1e-15
    )


def test_flee_engine_initial_command_and_batch_encoding():
    """Engine at t=0: flee command (0.7, 1.0) for the hand case; par = (speed, range^2, gain)."""
    ev = Evader(
        (1.0, 2.0), Schedule.constant((0.1, 0.2)), strategy=Flee(speed=2.0, range=10.0, gain=5.0)
    )
    sc = Scenario((Pursuer((-2.0, -2.0)),), (ev,), simulation=_sim(0.1))
    batch = Batch.from_scenarios([sc])
    assert batch.evader_kind[0, 0] == KIND_FLEE
    np.testing.assert_array_equal(batch.evader_par[0, 0], (2.0, 100.0, 5.0))
    res = simulate(sc)
    np.testing.assert_allclose(res.command[0, 0, 1], (0.7, 1.0), rtol=0, atol=1e-14)


@pytest.fixture(scope="module")
def flee_run():
    """A chasing pursuer and a fleeing evader (strong gain: the speed clip is active)."""
    ev = Evader(
        (6.0, 0.0), Schedule.constant((0.2, 0.1)), strategy=Flee(speed=1.2, range=10.0, gain=20.0)
    )
    sc = Scenario((Pursuer((0.0, 0.0)),), (ev,), simulation=_sim(10.0))
    return sc, simulate(sc)


def test_flee_commands_over_a_run_match_formula_and_never_exceed_speed(flee_run):
    """Every recorded flee command is the clipped formula on recorded positions; |u| <= speed."""
    sc, res = flee_run
    fl = sc.evaders[0].strategy
    rel = res.state[0, :, 1, :2] - res.state[0, :, 0, :2]
    d2 = np.sum(rel**2, axis=1)
    inside = (d2 < fl.range**2)[:, None]
    raw = np.array([0.2, 0.1]) + np.where(inside, fl.gain * rel / d2[:, None], 0.0)
    n = np.hypot(*raw.T)[:, None]
    ref = np.where(n > fl.speed, raw * fl.speed / n, raw)
    cmd = res.command[0, :, 1]
    np.testing.assert_allclose(cmd, ref, rtol=0, atol=1e-12)
    speed = np.hypot(*cmd.T)
    assert speed.max() <= fl.speed * (1 + 1e-12)
    assert np.mean(np.abs(speed - fl.speed) < 1e-12) > 0.5  # clipped most of the time


def test_flee_ends_farther_from_a_static_pursuer_than_a_non_fleeing_evader():
    """A pursuer parked at delta_it from another (standing) evader stays still; the flee evader
    ends farther from it than the same evader without the strategy, and beyond range."""

    def run(strategy):
        ev = Evader((6.0, 0.0), Schedule.constant((0.2, 0.1)), strategy=strategy)
        sc = Scenario((Pursuer((0.0, 0.0)),), (Evader((0.0, -3.0)), ev), simulation=_sim(10.0))
        res = simulate(sc)
        # h = d - delta_it = 0 and a standing target: the pursuer's command is exactly zero
        np.testing.assert_array_equal(res.command[0, :, 0], 0.0)
        np.testing.assert_array_equal(res.state[0, :, 0, :2], 0.0)
        return float(np.hypot(*res.final_state[0, 2, :2]))

    plain = run(None)
    fled = run(Flee(speed=1.2, range=10.0, gain=20.0))
    assert plain == pytest.approx(math.hypot(6.0 + 2.0, 1.0), abs=0.3)  # drifted on its schedule
    assert fled > plain + 3.0
    assert fled > 10.0  # it fled out of the sensing range


# ---------------------------------------------------------------- random walk


def test_random_walk_schedule_structure():
    """Segments every period at speed; first keeps the heading; each turn within [-turn, turn]."""
    rw = RandomWalk(speed=1.3, period=2.0, turn=0.5)
    sched = rw.schedule(0.7, 21.0, np.random.default_rng(3))
    assert sched.times == tuple(2.0 * k for k in range(11))  # ceil(21 / 2) segments
    v = np.asarray(sched.velocities)
    np.testing.assert_allclose(np.hypot(*v.T), 1.3, rtol=0, atol=1e-12)
    np.testing.assert_allclose(v[0], (1.3 * math.cos(0.7), 1.3 * math.sin(0.7)), rtol=0, atol=1e-15)
    heads = np.unwrap(np.arctan2(v[:, 1], v[:, 0]))
    turns = np.diff(heads)
    assert np.all(np.abs(turns) <= 0.5 + 1e-12)
    assert np.all(np.abs(turns) > 0)  # a genuine draw, not a straight line
    # a duration of exactly one period is one segment
    assert rw.schedule(0.0, 2.0, np.random.default_rng(0)).times == (0.0,)


def test_random_walk_same_seed_same_schedule_other_seed_other():
    """Scenario.realize: same seed -> identical drawn schedule, different seed -> different."""
    ev = Evader((0.0, 0.0), heading=-0.4, strategy=RandomWalk(speed=1.0, period=1.0, turn=0.8))
    sc = Scenario(_far_pursuer(), (ev,), simulation=_sim(6.0), seed=5)
    a, b, c = sc.realize(), sc.realize(seed=5), sc.realize(seed=6)
    assert a.evaders[0].strategy is None and a.evaders[0].heading == -0.4
    assert a == b and a.evaders[0].motion == b.evaders[0].motion
    assert a.evaders[0].motion != c.evaders[0].motion
    assert a.evaders[0].motion.times == c.evaders[0].motion.times == tuple(map(float, range(6)))
    assert a.evaders[0].motion.velocities[0] == pytest.approx((math.cos(-0.4), math.sin(-0.4)))
    # the engine realizes it the same way and commands the drawn schedule
    res = simulate(sc)
    sched = a.evaders[0].motion
    np.testing.assert_array_equal(
        res.command[0, :, 1], np.array([sched.at(t + 1e-9) for t in res.t])
    )


# ---------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: Waypoints(points=[], speed=1), "waypoints.points"),
        (lambda: Waypoints(points=[(1, 2, 3)], speed=1), "waypoints.points"),
        (lambda: Waypoints(points=[(1, math.nan)], speed=1), "waypoints.points"),
        (lambda: Waypoints(points=[(1, 2)], speed=0), "waypoints.speed"),
        (lambda: Waypoints(points=[(1, 2)], speed=1, reach=-1), "waypoints.reach"),
        (lambda: Waypoints(points=[(1, 2)], speed=1, loop="yes"), "waypoints.loop"),
        (lambda: Flee(speed=-1), "flee.speed"),
        (lambda: Flee(speed=1, range=0), "flee.range"),
        (lambda: Flee(speed=1, gain=math.inf), "flee.gain"),
        (lambda: Flee(speed=True), "flee.speed"),
        (lambda: RandomWalk(speed=math.nan), "random_walk.speed"),
        (lambda: RandomWalk(speed=1, period=0), "random_walk.period"),
        (lambda: RandomWalk(speed=1, turn=-0.1), "random_walk.turn"),
        (lambda: Evader((0, 0), strategy="flee"), "strategy"),
    ],
)
def test_strategy_validation_names_the_field(make, field):
    """Bad strategy parameters raise ScenarioError naming the field."""
    with pytest.raises(ScenarioError, match=f"`{field}`"):
        make()


FILE = """
name = "ev"
[simulation]
duration = 2.0
[[pursuers]]
position = [0.0, 0.0]
[[evaders]]
position = [8.0, 0.0]
velocity = [0.3, 0.0]
flee = {{ {flee} }}
"""


@pytest.mark.parametrize(
    ("flee", "path"),
    [
        ("speed = -1.0", "evaders[0].flee.speed"),
        ('speed = "fast"', "evaders[0].flee.speed"),
        ("range = 3.0", "evaders[0].flee.speed"),  # missing
        ("speed = 1.0, range = 0.0", "evaders[0].flee.range"),
        ("speed = 1.0, gain = -2.0", "evaders[0].flee.gain"),
    ],
)
def test_scenario_file_flee_errors_name_the_path(flee, path):
    """A bad flee table in a file names the full path of the field."""
    with pytest.raises(ScenarioError, match=re.escape(f"`{path}`")):
        loads(FILE.format(flee=flee), "ev.toml")


def test_scenario_file_strategy_structure_errors():
    """Unknown strategy keys, two strategies, and waypoints with a velocity are rejected."""
    with pytest.raises(ScenarioError, match=re.escape("`evaders[0].flee.sped`")):
        loads(FILE.format(flee="sped = 1.0"))
    two = FILE.format(flee="speed = 1.0") + "random_walk = { speed = 1.0 }\n"
    with pytest.raises(ScenarioError, match="one strategy"):
        loads(two)
    wp = (
        FILE.format(flee="speed = 1.0")
        .replace("flee", "waypoints")
        .replace("speed = 1.0", "speed = 1.0, points = [[1.0, 1.0]]")
    )
    with pytest.raises(ScenarioError, match="takes no `velocity`"):
        loads(wp)


# ---------------------------------------------------------------- file round trip

ALL_STRATEGIES = """
name = "strategies"
[simulation]
duration = 3.0
seed = 4
[allocation]
rule = "balanced"
period = 1.5
[[pursuers]]
position = [0.0, 0.0]
[[pursuers]]
position = [0.0, 6.0]
[[pursuers]]
position = [-6.0, 0.0]
[[evaders]]
position = [10.0, 0.0]
waypoints = { points = [[12.0, 3.0], [9.0, 8.0]], speed = 1.1, reach = 0.7, loop = true }
[[evaders]]
position = [-10.0, 10.0]
schedule = [[0.0, 0.2, 0.0], [1.0, 0.0, -0.3]]
flee = { speed = 1.4, range = 12.0, gain = 3.0 }
[[evaders]]
position = [5.0, -12.0]
heading = 1.0
random_walk = { speed = 0.9, period = 0.5, turn = 0.4 }
[[obstacles]]
position = [3.0, 3.0]
radius = 0.8
velocity = [-0.4, 0.2]
"""


def test_round_trip_of_each_strategy_and_moving_obstacle():
    """loads(dumps(sc)) == sc with all three strategies, and the simulated numbers are identical."""
    sc = loads(ALL_STRATEGIES, "strategies.toml")
    assert isinstance(sc.evaders[0].strategy, Waypoints) and sc.evaders[0].strategy.loop
    assert sc.evaders[1].strategy == Flee(speed=1.4, range=12.0, gain=3.0)
    assert sc.evaders[1].motion == Schedule((0.0, 1.0), ((0.2, 0.0), (0.0, -0.3)))
    assert sc.evaders[2].strategy == RandomWalk(speed=0.9, period=0.5, turn=0.4)
    assert sc.obstacles[0].velocity == (-0.4, 0.2)
    again = loads(dumps(sc))
    assert again == sc
    a, b = simulate(sc), simulate(again)
    np.testing.assert_array_equal(a.state, b.state)
    np.testing.assert_array_equal(a.command, b.command)
    kinds = Batch.from_scenarios([sc]).evader_kind[0]
    assert list(kinds) == [KIND_WAYPOINTS, KIND_FLEE, KIND_SCHEDULE]


# ---------------------------------------------------------------- moving obstacles


@pytest.fixture(scope="module")
def moving_obstacle_run():
    """Three pursuers at the formation equilibrium around a slow constant-velocity evader; an
    obstacle crosses above the formation."""
    esc = EscParams(target_velocity="command")
    _, r = formation_equilibrium(3, esc)
    v = (0.3, 0.0)
    angles = np.deg2rad([90.0, 210.0, 330.0])
    pursuers = tuple(
        Pursuer((r * math.cos(a), r * math.sin(a)), heading=0.0, speed=0.3) for a in angles
    )
    sc = Scenario(
        pursuers,
        (Evader((0.0, 0.0), Schedule.constant(v), heading=0.0, speed=0.3),),
        (Obstacle((-8.0, 7.0), radius=0.5, velocity=(2.0, 0.0)),),
        controller=esc,
        simulation=_sim(8.0),
    )
    return sc, simulate(sc)


def _obstacle_at(sc, t):
    o = sc.obstacles[0]
    return np.asarray(o.position) + np.asarray(o.velocity) * t


def test_moving_obstacle_minimum_distance_matches_geometry(moving_obstacle_run):
    """minima[:, MIN_PO] and its time equal min over samples of |x_i(t) - (o_0 + v_o t)|."""
    sc, res = moving_obstacle_run
    t = res.t
    obs = np.asarray(sc.obstacles[0].position)[None] + np.outer(t, sc.obstacles[0].velocity)
    rel = res.state[0, :, :3, :2] - obs[:, None, :]
    d2 = (rel[..., 0] ** 2 + rel[..., 1] ** 2).min(axis=1)
    k = int(np.argmin(d2))
    assert res.minima[0, MIN_PO] == pytest.approx(math.sqrt(d2[k]), abs=1e-9)
    assert res.minima_t[0, MIN_PO] == pytest.approx(t[k], abs=1e-9)
    assert 1.0 < t[k] < 7.0  # an interior minimum: the obstacle came and went
    # a static obstacle left at its t = 0 position would be far from this answer
    static = np.sqrt(
        np.sum((res.state[0, :, :3, :2] - sc.obstacles[0].position) ** 2, axis=-1)
    ).min()
    assert static > res.minima[0, MIN_PO] + 1.0
    assert math.isnan(res.contact_t[0, MIN_PO])


def test_moving_obstacle_is_recorded_at_every_sample(moving_obstacle_run):
    """``Result.obstacles`` of a moving obstacle is o_0 + v_o t at every recorded sample, and
    a writable array of its own (only static obstacles are a one-row view)."""
    sc, res = moving_obstacle_run
    want = np.asarray(sc.obstacles[0].position)[None] + np.outer(res.t, sc.obstacles[0].velocity)
    np.testing.assert_allclose(res.obstacles[0, :, 0], want, rtol=0, atol=1e-9)
    assert res.obstacles.flags.writeable and res.obstacles.strides[1] != 0


def test_esc_sees_the_current_obstacle_position(moving_obstacle_run):
    """Pursuer commands equal x_t_dot - k grad J with the obstacle at o_0 + v_o t (clipped)."""
    sc, res = moving_obstacle_run
    esc, vmax = sc.controller, sc.robot.speed_limit
    k = int(round(res.minima_t[0, MIN_PO] / DT))
    checked_near = False
    for kk in (0, k // 2, k, k + 100):
        t = res.t[kk]
        pos = res.state[0, kk, :3, :2]
        tgt = res.state[0, kk, 3, :2]
        vt = res.command[0, kk, 3]
        np.testing.assert_array_equal(vt, (0.3, 0.0))
        g = gradient(pos, tgt, _obstacle_at(sc, t)[None], esc)
        u = vt - esc.k * g
        n = np.hypot(*u.T)[:, None]
        u = np.where(n > vmax, u * vmax / n, u)
        np.testing.assert_allclose(res.command[0, kk, :3], u, rtol=0, atol=1e-9)
        near = np.hypot(*(pos - _obstacle_at(sc, t)).T).min() < esc.r_obs
        if near:
            checked_near = True
            g0 = gradient(pos, tgt, np.asarray(sc.obstacles[0].position)[None], esc)
            assert np.abs(g0 - g).max() * esc.k > 1e-3  # the t = 0 position gives another law
    assert checked_near


def test_batch_of_mixed_strategies_equals_single_runs():
    """Games with different strategies and waypoint counts batched = each run alone, bit for bit."""
    sim = _sim(3.0)
    p = (Pursuer((-4.0, -3.0)),)
    games = [
        Scenario(
            p, (Evader((0.0, 0.0), strategy=Waypoints(((3.0, 0.0),), speed=1.0)),), simulation=sim
        ),
        Scenario(
            p,
            (
                Evader(
                    (1.0, 0.0),
                    strategy=Waypoints(((2.0, 2.0), (0.0, 3.0), (-2.0, 1.0)), speed=1.4, reach=0.3),
                ),
            ),
            simulation=sim,
        ),
        Scenario(
            p,
            (Evader((0.0, 1.0), Schedule.constant((0.3, 0.0)), strategy=Flee(1.5)),),
            simulation=sim,
        ),
        Scenario(p, (Evader((0.0, 2.0), Schedule.constant((0.5, 0.5))),), simulation=sim),
    ]
    batch = simulate(games)
    assert batch.batch.mwps.shape == (4, 1, 3, 2)
    for b, sc in enumerate(games):
        one = simulate(sc)
        np.testing.assert_array_equal(batch.state[b], one.state[0])
        np.testing.assert_array_equal(batch.command[b], one.command[0])
    # and the games do differ
    assert np.abs(batch.command[0, :, 1] - batch.command[1, :, 1]).max() > 0.1


@pytest.mark.parametrize(
    "strategy", [Waypoints(((9.0, 9.0),), 1.0), RandomWalk(speed=1.0)], ids=["waypoints", "walk"]
)
def test_an_unused_motion_next_to_a_strategy_is_rejected(strategy):
    """A motion the strategy would ignore is an error (and so files round-trip exactly)."""
    with pytest.raises(ScenarioError, match="`motion` is not used"):
        Evader((5.0, 0.0), Schedule.constant((1.0, 0.0)), strategy=strategy)


def test_realize_with_a_random_section_also_draws_the_walk():
    """A template with both `[random]` and a random-walk evader realizes to a concrete game:
    the walk becomes a schedule, and realizing again changes nothing."""
    from mesc.world import RandomSpec

    sc = Scenario(
        (Pursuer((0.0, 0.0)), Pursuer((5.0, 5.0))),
        (Evader((20.0, 0.0), heading=0.3, strategy=RandomWalk(speed=1.0, period=2.0)),),
        simulation=SimulationParams(duration=10.0),
        random=RandomSpec(pursuers=(1,), pursuer_box=((-10.0, 10.0), (-10.0, 10.0))),
    )
    game = sc.realize(5)
    assert game.random is None and game.evaders[0].strategy is None
    assert len(game.evaders[0].motion.times) == 5
    # nothing left to draw: only the seed, which keys the imperfections' noise, is set
    again = game.realize(6)
    assert again.seed == 6 and again.replace(seed=game.seed) == game
