"""The driver's contract: lane ``l`` of a block gives what the same game gives alone, bit
for bit (mesc.stages), whatever the block size and the games beside it."""

import numpy as np
import pytest

from mesc.driver import BLOCK as LANES
from mesc.engine import simulate
from mesc.errors import ParameterError, ScenarioError
from mesc.scenario_file import shipped
from mesc.sweep import game_seed
from mesc.world import Batch

FIELDS = (
    "final_state", "minima", "minima_t", "contact_t", "status", "fail_robot", "fail_time",
    "encircle_t", "encircle_t_evader", "group_final",
)  # fmt: skip


def _games(n, duration, seed=0, **sim):
    base = shipped("PEG_random")
    sc = base.replace(simulation=base.simulation.replace(duration=duration, record_every=0, **sim))
    return [sc.realize(game_seed(seed, i)) for i in range(n)]


def _same(games):
    batch = Batch.from_scenarios(games)
    a = simulate(batch, check=False, block=1)  # every game alone: a block of one
    b = simulate(batch, check=False, block=LANES)
    for name in FIELDS:
        x, y = np.asarray(getattr(a, name)), np.asarray(getattr(b, name))
        if x.dtype == np.float64:  # bit patterns: -0.0 is not 0.0, NaN payloads count
            x, y = x.view(np.uint64), y.view(np.uint64)
        np.testing.assert_array_equal(x, y, err_msg=name)
    return a


def test_random_games_identical_with_a_partial_last_block():
    """A full block and one of 13 games, 40 s of the paper's random game."""
    res = _same(_games(LANES + 13, 40.0))
    assert np.isfinite(res.minima).all()


def test_blow_ups_identical_robot_and_time():
    """Unbounded commands blow up (interpretation section 5): same robot, time and last state."""
    games = _games(40, 10.0, seed=1)
    games = [
        g.replace(robot=g.robot.replace(speed_limit=float("inf"), turn_rate_limit=float("inf")))
        if i % 3 == 0
        else g
        for i, g in enumerate(games)
    ]
    res = _same(games)
    assert res.status.sum() >= 10  # the unbounded ones did blow up


def test_per_game_parameters_reduced_model_and_standard_esc():
    """Gains and speed limits that differ per game, the reduced model, standard ESC."""
    games = _games(20, 20.0, seed=2, model="reduced")
    rng = np.random.default_rng(5)
    games = [
        g.replace(
            controller=g.controller.replace(
                kind="standard" if i % 2 else "modified", k_at=float(rng.uniform(5e-4, 2e-3))
            ),
            robot=g.robot.replace(speed_limit=float(rng.uniform(2.0, 3.0))),
        )
        for i, g in enumerate(games)
    ]
    _same(games)


def test_measured_target_velocity_full_model():
    games = [
        g.replace(controller=g.controller.replace(target_velocity="measured"))
        for g in _games(17, 15.0, seed=3)
    ]
    _same(games)


def test_every_kind_and_recording_in_blocks():
    """Recording, strategies and every controller kind run in blocks, lane = game alone;
    a batch mixing kinds runs each kind's driver on its games."""
    from mesc.controllers import kinds

    games = _games(6, 3.0)
    mixed = [
        g.replace(controller=g.controller.replace(kind=kinds()[i % len(kinds())]))
        for i, g in enumerate(games * 2)
    ]
    res = _same(mixed)
    assert np.isfinite(res.final_state).all()
    rec = simulate(Batch.from_scenarios(mixed), check=False, record_every=50, block=LANES)
    alone = simulate(mixed[3], check=False, record_every=50)
    np.testing.assert_array_equal(rec.state[3].view(np.uint64), alone.state[0].view(np.uint64))
    with pytest.raises(ParameterError, match="block"):
        simulate(games[0], block=LANES + 1)


@pytest.mark.parametrize(("n_p", "n_o"), [(1, 0), (2, 0), (5, 2)])
def test_robot_and_obstacle_counts(n_p, n_o):
    """One pursuer (no pairs), no obstacles, five pursuers: the edge shapes of the loops."""
    from mesc import Evader, Obstacle, Pursuer, Scenario, Schedule
    from mesc.params import SimulationParams

    rng = np.random.default_rng(n_p * 10 + n_o)
    games = []
    while len(games) < 18:
        ps = tuple(Pursuer(tuple(rng.uniform(-15, 15, 2).tolist())) for _ in range(n_p))
        obs = tuple(Obstacle(tuple(rng.uniform(20, 60, 2).tolist())) for _ in range(n_o))
        ev = Evader((30.0, 30.0), Schedule.constant((0.8, 0.8)))
        try:
            games.append(
                Scenario(ps, (ev,), obs, simulation=SimulationParams(duration=15.0, record_every=0))
            )
        except ScenarioError:  # a draw too close to another robot
            continue
    _same(games)


def test_mixed_target_velocity_runs_in_groups_with_the_same_numbers():
    """`target_velocity` is read once per block: a batch mixing it runs in groups, and
    each game gives its numbers alone."""
    games = _games(16, 10.0, seed=4)
    games = [
        g.replace(controller=g.controller.replace(target_velocity="measured")) if i % 2 else g
        for i, g in enumerate(games)
    ]
    batch = Batch.from_scenarios(games)
    auto = simulate(batch, check=False)
    alone = [simulate(g, check=False) for g in games[:3]]
    for b, res in enumerate(alone):
        np.testing.assert_array_equal(
            auto.final_state[b].view(np.uint64), res.final_state[0].view(np.uint64)
        )


def test_obstacle_contacts_with_unequal_radii():
    """Pursuers without obstacle avoidance drive through discs of two sizes: the first
    contact times (found from the running minimum, then pair by pair) match the per-game
    kernel, also where a robot passes inside the larger reach of a small disc."""
    from mesc import Evader, Obstacle, Pursuer, Scenario, Schedule
    from mesc.params import EscParams, SimulationParams

    rng = np.random.default_rng(11)
    games = []
    while len(games) < 20:
        ps = tuple(Pursuer(tuple(rng.uniform(-15, 5, 2).tolist())) for _ in range(3))
        obs = (
            Obstacle(tuple(rng.uniform(6, 16, 2).tolist()), radius=1.5),
            Obstacle(tuple(rng.uniform(14, 26, 2).tolist()), radius=0.4),
            Obstacle(tuple(rng.uniform(14, 26, 2).tolist()), radius=0.4),
        )
        ev = Evader((30.0, 30.0), Schedule.constant((0.8, 0.8)))
        try:
            games.append(
                Scenario(
                    ps,
                    (ev,),
                    obs,
                    controller=EscParams(k_ao=0.0),
                    simulation=SimulationParams(duration=40.0, record_every=0),
                )  # fmt: skip
            )
        except ScenarioError:
            continue
    res = _same(games)
    hit = np.isfinite(res.contact_t[:, 2])
    assert hit.any() and not hit.all()
    # games without contact that came within the large disc's reach of some centre
    assert np.any(~hit & (res.minima[:, 2] < 1.5 + games[0].robot.body_radius))


def test_schedules_with_segments_fast_evaders_and_moving_obstacles():
    """Evader schedules of several segments (one faster than the speed limit, so the
    clipped command changes per segment) and obstacles that move in some blocks only."""
    from mesc import Evader, Obstacle, Schedule

    rng = np.random.default_rng(21)
    games = []
    for g in _games(2 * LANES + 6, 30.0, seed=6):
        times = (0.0, *np.sort(rng.uniform(1.0, 25.0, 3)).tolist())
        vels = tuple(tuple(rng.uniform(-2.0, 2.0, 2).tolist()) for _ in times[:-1]) + ((3.0, 1.0),)
        ev = g.evaders[0]
        games.append(
            g.replace(evaders=(Evader(ev.position, Schedule(times, vels), ev.heading, ev.speed),))
        )
    # game 5 of the first block and three of the last get moving obstacles, the middle
    # block has none
    for b in (5, 2 * LANES, 2 * LANES + 2, 2 * LANES + 5):
        obs = tuple(
            Obstacle(o.position, o.radius, tuple(rng.uniform(-0.5, 0.5, 2).tolist()))
            for o in games[b].obstacles
        )
        games[b] = games[b].replace(obstacles=obs)
    _same(games)


def test_games_and_environments_compile_each_driver_loop_once():
    """A game (``mesc.driver.run``) and the environments' stepping (``Stepper``) call the
    driver's observation and loops with one signature each: numba compiles a literal
    argument, such as a constant ``0``, as a signature of its own (tens of seconds each)."""
    from mesc.driver import compiled, compiled_single, step_loop
    from warm_cache import warm  # games and Stepper steps of the kind

    warm("modified")
    observe, drive = compiled("modified")[:2]
    loops = (compiled_single("modified"), step_loop("modified"), step_loop("modified", 1))
    for fn in (observe, drive, *loops):  # blocks of any size and of one game
        # what this process compiled or loaded, and what the disk cache holds (a driver
        # loaded from the cache does not load the loop it calls: its index tells)
        sigs = [str(s) for s in fn.signatures]
        sigs += [str(key[0]) for key in fn._cache.saved()]
        assert sigs
        assert not [s for s in sigs if "Literal" in s], sigs
