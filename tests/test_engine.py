"""Batched engine (Fig. 4 loop): equivalences, symmetries, metrics, failures, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mesc.engine import MIN_PE, MIN_PO, MIN_PP, simulate
from mesc.errors import ParameterError, ScenarioError, SimulationDivergedError
from mesc.metrics import distance_series
from mesc.params import EscParams, RobotParams, SimulationParams
from mesc.reference import run_reference
from mesc.world import Evader, Obstacle, Pursuer, Scenario, Schedule

ARRAYS = ("state", "command", "torque", "final_state", "minima", "minima_t", "contact_t")


def _shift_pursuers(sc, offsets):
    return sc.replace(
        pursuers=tuple(
            Pursuer(tuple(np.add(p.position, d)), p.heading, p.speed, p.target)
            for p, d in zip(sc.pursuers, offsets, strict=True)
        )
    )


def _transform(sc, angle=0.0, shift=(0.0, 0.0)):
    """The whole game rotated by ``angle`` about the origin, then translated by ``shift``:
    positions, headings, evader velocities, obstacles (and their velocities)."""
    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, -s], [s, c]])

    def pos(p):
        return tuple(rot @ np.asarray(p) + np.asarray(shift))

    def vel(v):
        return tuple(rot @ np.asarray(v))

    return sc.replace(
        pursuers=tuple(
            Pursuer(pos(p.position), p.heading + angle, p.speed, p.target) for p in sc.pursuers
        ),
        evaders=tuple(
            Evader(
                pos(e.position),
                Schedule(e.motion.times, tuple(vel(v) for v in e.motion.velocities)),
                heading=e.heading + angle,
                speed=e.speed,
            )
            for e in sc.evaders
        ),
        obstacles=tuple(Obstacle(pos(o.position), o.radius, vel(o.velocity)) for o in sc.obstacles),
    )


def _all_distances(res):
    d = distance_series(res)
    return np.concatenate(
        [
            d["pursuer_pursuer"].ravel(),
            d["pursuer_evader"].ravel(),
            d["pursuer_obstacle"].ravel(),
        ]
    )


@pytest.fixture(scope="module")
def rich_scenario():
    """Two evaders, a switching schedule, an evader command above the speed limit (clipped), a
    moving obstacle, measured target velocity, standard ESC: branches C1 does not reach."""
    sched = Schedule((0.0, 2.5, 6.0), ((1.0, 0.2), (0.3, -1.1), (-0.8, 0.4)))
    return Scenario(
        pursuers=(
            Pursuer((-6.0, 1.0), heading=0.3),
            Pursuer((4.0, -7.0), heading=-1.0, speed=0.4, target=1),
            Pursuer((-3.0, -9.0), heading=2.0),
        ),
        evaders=(
            Evader((2.0, 3.0), sched),
            Evader((-1.0, -2.0), Schedule.constant((0.0, 3.2)), speed=0.5),  # > speed_limit
        ),
        obstacles=(
            Obstacle((3.0, -1.0), radius=0.8, velocity=(-0.3, 0.1)),
            Obstacle((-5.0, -4.0), radius=1.2),
        ),
        controller=EscParams(kind="standard", target_velocity="measured", r_obs=6.0),
        simulation=SimulationParams(duration=10.0, model="full"),
        name="rich",
    )


# ---------------------------------------------------------------- equivalences


def test_batch_equivalence_bit_for_bit(c1_short):
    base = c1_short(5.0)
    games = [
        base,
        _shift_pursuers(base, [(0.5, -0.25), (0.0, 1.0), (-2.0, 0.0)]),
        _shift_pursuers(base, [(3.0, 3.0), (-1.0, 0.5), (1.5, -1.5)]),
    ]
    batch = simulate(games)
    assert batch.state.shape == (3, 1001, 4, 6)
    for b, sc in enumerate(games):
        single = simulate(sc)
        for name in ARRAYS:
            np.testing.assert_array_equal(getattr(batch, name)[b], getattr(single, name)[0], name)
    # the games are genuinely different
    assert np.abs(batch.state[0] - batch.state[1]).max() > 0.1


@pytest.mark.parametrize("model", ["full", "reduced"])
def test_engine_matches_reference_c1(c1_short, model):
    """Compiled engine vs the plain-Python oracle, 2000 steps of C1: agreement to 1e-12."""
    sc = c1_short(10.0, model)
    res = simulate(sc)
    ref = run_reference(sc, 2000)
    assert ref.shape == res.state[0].shape == (2001, 4, 6)
    np.testing.assert_allclose(res.state[0], ref, rtol=0, atol=1e-12)


@pytest.mark.parametrize("model", ["full", "reduced"])
def test_engine_matches_reference_rich(rich_scenario, model):
    sc = rich_scenario.replace(simulation=SimulationParams(duration=10.0, model=model))
    res = simulate(sc)
    ref = run_reference(sc, 2000)
    np.testing.assert_allclose(res.state[0], ref, rtol=0, atol=1e-12)
    # the schedule switches happened: the evader's heading follows the third segment
    assert abs(res.command[0, -1, 3, 0] - (-0.8)) < 1e-15
    # the fast evader's command is clipped to speed_limit, keeping its direction
    clipped = np.broadcast_to([0.0, sc.robot.speed_limit], res.command[0, :, 4].shape)
    np.testing.assert_allclose(res.command[0, :, 4], clipped, rtol=0, atol=1e-15)


@settings(max_examples=6)
@given(perm=st.permutations(range(3)))
def test_permuting_pursuers_permutes_trajectories(c1_short, perm):
    sc = c1_short(5.0)
    sc_p = sc.replace(pursuers=tuple(sc.pursuers[i] for i in perm))
    res, res_p = simulate(sc), simulate(sc_p)
    perm = list(perm)
    np.testing.assert_allclose(res_p.state[0, :, :3], res.state[0][:, perm], rtol=0, atol=1e-9)
    np.testing.assert_allclose(res_p.state[0, :, 3], res.state[0, :, 3], rtol=0, atol=1e-9)
    np.testing.assert_allclose(res_p.minima, res.minima, rtol=0, atol=1e-9)


@settings(max_examples=5)
@given(shift=st.tuples(st.floats(-100.0, 100.0), st.floats(-100.0, 100.0)))
def test_translation_leaves_distances_unchanged(c1_short, shift):
    sc = c1_short(10.0)
    d0 = _all_distances(simulate(sc))
    moved = simulate(_transform(sc, 0.0, shift))
    np.testing.assert_allclose(_all_distances(moved), d0, rtol=0, atol=1e-8)
    np.testing.assert_allclose(
        moved.state[0, :, :, :2], simulate(sc).state[0, :, :, :2] + np.array(shift), atol=1e-8
    )


@settings(max_examples=5)
@given(angle=st.floats(-math.pi, math.pi))
def test_rotation_leaves_distances_unchanged(c1_short, angle):
    sc = c1_short(10.0)
    d0 = _all_distances(simulate(sc))
    d = _all_distances(simulate(_transform(sc, angle)))
    np.testing.assert_allclose(d, d0, rtol=0, atol=1e-7)


# ---------------------------------------------------------------- metrics, determinism


def test_online_minima_match_recorded_trajectory(c1_short):
    res = simulate(c1_short(40.0))
    d = distance_series(res)
    series = {
        MIN_PP: d["pursuer_pursuer"].min(axis=1),
        MIN_PE: d["pursuer_evader"].min(axis=(1, 2)),
        MIN_PO: d["pursuer_obstacle"].min(axis=(1, 2)),
    }
    for col, s in series.items():
        k = int(np.argmin(s))
        assert res.minima[0, col] == pytest.approx(s[k], rel=1e-13)
        assert res.minima_t[0, col] == pytest.approx(res.t[k], abs=1e-12)
    # contact flags agree with the minima: none of them comes within the radii sums here
    body = c1_short().robot.body_radius
    assert res.minima[0, MIN_PP] > 2 * body and np.isnan(res.contact_t[0, MIN_PP])
    assert res.minima[0, MIN_PO] > 1.0 + body and np.isnan(res.contact_t[0, MIN_PO])


def test_contact_time_is_first_touch():
    """Pursuer driven onto a static evader: contact_t is the first sample closer than 2 body."""
    sc = Scenario(
        pursuers=(Pursuer((-6.0, 0.0)),),
        evaders=(Evader((0.0, 0.0), Schedule.constant((0.0, 0.0))),),
        controller=EscParams(k_at=0.05, delta_it=0.1),
        simulation=SimulationParams(duration=20.0, model="reduced"),
    )
    res = simulate(sc)
    pe = distance_series(res)["pursuer_evader"][:, 0, 0]
    touch = np.flatnonzero(pe < 2 * sc.robot.body_radius)
    assert touch.size > 0
    assert res.contact_t[0, MIN_PE] == pytest.approx(res.t[touch[0]], abs=1e-12)


def test_runs_are_deterministic(c1_short):
    a, b = simulate(c1_short(5.0)), simulate(c1_short(5.0))
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), name)


def test_record_every_zero_records_nothing_metrics_equal(c1_short):
    sc = c1_short(5.0)
    full = simulate(sc, record_every=1)
    none = simulate(sc, record_every=0)
    assert none.t.shape == (0,)
    assert none.state.shape == (1, 0, 4, 6) and none.command.shape[1] == 0
    for name in ("final_state", "minima", "minima_t", "contact_t", "status"):
        np.testing.assert_array_equal(getattr(none, name), getattr(full, name), name)
    np.testing.assert_array_equal(full.final_state[0], full.state[0, -1])
    sparse = simulate(sc, record_every=7)
    np.testing.assert_array_equal(sparse.state, full.state[:, ::7])
    np.testing.assert_allclose(sparse.t, full.t[::7], rtol=0, atol=1e-12)
    with pytest.raises(ParameterError, match="record_every"):
        simulate(sc, record_every=-1)


# ---------------------------------------------------------------- divergence


@pytest.fixture(scope="module")
def unbounded_c1():
    """C1 with the paper's unbounded command: no speed limit, no turn-rate bound."""
    from mesc.experiments import scenario_c

    return scenario_c(1).replace(
        robot=RobotParams(speed_limit=math.inf, turn_rate_limit=math.inf),
        simulation=SimulationParams(duration=20.0, model="full"),
    )


def test_divergence_raises_naming_robot_and_time(unbounded_c1):
    with pytest.raises(SimulationDivergedError) as exc:
        simulate(unbounded_c1)
    err = exc.value
    assert err.robot in unbounded_c1.robot_names
    assert err.robot.startswith("pursuer ")
    assert err.game == 0
    assert 0 < err.time < 20.0
    msg = str(err)
    assert err.robot in msg and f"{err.time:.3f}" in msg


def test_divergence_without_check_reports_status(unbounded_c1):
    res = simulate(unbounded_c1, check=False)
    assert res.status.tolist() == [1]
    r = int(res.fail_robot[0])
    assert 0 <= r < 3  # a pursuer
    t_fail = float(res.fail_time[0])
    k_fail = int(round(t_fail / unbounded_c1.simulation.dt))
    assert 0 < k_fail <= unbounded_c1.simulation.n_steps
    # samples before the failure are recorded and finite; the ones never reached are NaN
    # (not zeros that would read as robots at the origin); the final state is the last good one
    for name in ("state", "command", "torque"):
        arr = getattr(res, name)
        assert np.all(np.isfinite(arr[0, :k_fail])), name
        assert np.all(np.isnan(arr[0, k_fail:])), name
    assert np.all(res.group[0, :k_fail] >= 0) and np.all(res.group[0, k_fail:] == -1)
    # static obstacles: their t = 0 positions at every sample, after the failure too (one
    # row in memory, a read-only view over the time axis)
    obs = np.array([o.position for o in unbounded_c1.obstacles])
    assert res.obstacles.shape == (1, res.t.size, obs.shape[0], 2)
    np.testing.assert_array_equal(res.obstacles[0], np.broadcast_to(obs, res.obstacles[0].shape))
    assert not res.obstacles.flags.writeable
    assert np.all(np.isfinite(res.final_state))
    assert np.array_equal(res.final_state[0], res.state[0, k_fail - 1])
    assert np.all(np.isfinite(res.minima))
    assert np.any(res.state[0, k_fail - 1] != 0)
    # the same error as check=True, raised by Result.check
    with pytest.raises(SimulationDivergedError) as exc:
        res.check()
    assert exc.value.robot == f"pursuer {r}" and exc.value.time == pytest.approx(t_fail)


@pytest.mark.parametrize("every", [3, 7])
def test_sparse_recording_of_a_failed_game_is_the_dense_one_subsampled(unbounded_c1, every):
    """Every ``every``-th row of the dense recording, the rows after the failure included
    (NaN, group -1; written by the record stage, the arrays are allocated unfilled)."""
    dense = simulate(unbounded_c1, check=False)
    sparse = simulate(unbounded_c1, record_every=every, check=False)
    assert sparse.t.size == dense.t[::every].size
    for name in ("state", "command", "torque", "group", "obstacles"):
        np.testing.assert_array_equal(
            getattr(sparse, name), getattr(dense, name)[:, ::every], err_msg=name
        )


def test_divergence_only_in_the_bad_game(c1_short, unbounded_c1):
    """In a batch, one blown-up game does not disturb its neighbour."""
    good = c1_short(20.0)
    bad = good.replace(robot=unbounded_c1.robot)
    res = simulate([good, bad], check=False)
    assert res.status.tolist() == [0, 1]
    np.testing.assert_array_equal(res.state[0], simulate(good).state[0])
    # the bad game's rows after its failure are NaN and group -1; the good game's are its own
    k_fail = int(round(float(res.fail_time[1]) / good.simulation.dt))
    for name in ("state", "command", "torque"):
        arr = getattr(res, name)
        assert np.all(np.isnan(arr[1, k_fail:])) and np.all(np.isfinite(arr[0])), name
    assert np.all(res.group[1, k_fail:] == -1) and np.all(res.group[0] >= 0)


# ---------------------------------------------------------------- validation


def test_simulation_params_validation():
    with pytest.raises(ParameterError, match=r"simulation\.dt.*0"):
        SimulationParams(dt=0)
    with pytest.raises(ParameterError, match=r"simulation\.dt.*smaller.*duration") as exc:
        SimulationParams(dt=1.0, duration=1.0)
    assert "1.0" in str(exc.value)
    with pytest.raises(ParameterError, match=r"simulation\.dt"):
        SimulationParams(dt=2.0, duration=1.0)
    with pytest.raises(ParameterError, match=r"simulation\.model.*'foo'") as exc:
        SimulationParams(model="foo")
    assert "'full'" in str(exc.value) and "'reduced'" in str(exc.value)
    with pytest.raises(ParameterError, match=r"simulation\.duration.*inf"):
        SimulationParams(duration=math.inf)


def test_robot_params_mass_message():
    with pytest.raises(ParameterError) as exc:
        RobotParams(mass=-1)
    assert "robot.mass" in str(exc.value) and "-1" in str(exc.value)


def test_world_validation():
    with pytest.raises(ScenarioError, match="radius.*0"):
        Obstacle((0.0, 0.0), radius=0.0)
    with pytest.raises(ScenarioError, match="radius.*-2"):
        Obstacle((0.0, 0.0), radius=-2.0)
    with pytest.raises(ScenarioError, match="evaders.*at least one"):
        Scenario(pursuers=(Pursuer((0.0, 0.0)),), evaders=())
    with pytest.raises(ScenarioError, match="strictly increasing"):
        Schedule((0.0, 5.0, 5.0), ((1.0, 0.0), (0.0, 1.0), (1.0, 1.0)))
    with pytest.raises(ScenarioError, match="strictly increasing"):
        Schedule((0.0, 5.0, 3.0), ((1.0, 0.0), (0.0, 1.0), (1.0, 1.0)))
    with pytest.raises(ScenarioError, match=r"times\[0\]"):
        Schedule((1.0,), ((1.0, 0.0),))
    with pytest.raises(ScenarioError, match="target"):
        Scenario(
            pursuers=(Pursuer((0.0, 0.0), target=1),),
            evaders=(Evader((5.0, 0.0), Schedule.constant((0.0, 0.0))),),
        )
    with pytest.raises(ScenarioError, match="position"):
        Pursuer((0.0, math.nan))


def test_batch_rejects_mismatched_games(c1_short):
    with pytest.raises(ScenarioError, match="simulation settings"):
        simulate([c1_short(5.0), c1_short(6.0)])
    sc = c1_short(5.0)
    with pytest.raises(ScenarioError, match="pursuers, evaders, obstacles"):
        simulate([sc, sc.replace(obstacles=sc.obstacles[:-1])])
