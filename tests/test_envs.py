"""Single-game PettingZoo and Gymnasium environments: layout, episodes, baselines, errors."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("pettingzoo")
pytest.importorskip("gymnasium")

import gymnasium as gym  # noqa: E402

import mesc  # noqa: E402
import mesc.envs as me  # noqa: E402
from mesc.envs import layout  # noqa: E402


def test_observation_layout_relative_normalised_and_masked():
    env = me.parallel_env("C1")
    obs, _ = env.reset()
    n_p, n_e, n_o = env.counts
    o = obs["pursuer_0"]
    assert o.shape == (layout.pursuer_size(n_p, n_e, n_o),) and o.dtype == np.float32
    assert o[0] == 1.0 and o[1] == 0.0  # heading 0
    e = layout.SELF
    # the evader 30 m, 30 m away: d / (L + |d|) with L = 10 m
    d = np.hypot(30.0, 30.0)
    assert o[e] == pytest.approx(30.0 / (10.0 + d)) and o[e + 1] == pytest.approx(30.0 / (10.0 + d))
    assert o[e + 4] == 1.0  # it is this pursuer's target
    mates = e + layout.EVADER
    assert o[mates + 4] == 0.0 and o[mates + layout.MATE + 4] == 0.0  # 21.6 m and 19.8 m > d_range
    obst = mates + layout.MATE * (n_p - 1)
    assert o[obst + 3 : -1 : layout.OBSTACLE].sum() == 0  # no obstacle within 7.55 m of (0, 0)
    assert o[-1] == 1.0  # all the episode left
    assert obs["evader_0"].shape == (layout.evader_size(n_p, n_o),)
    # a 100 m wider arena moves nothing in the observation of the same relative layout
    import dataclasses

    far = mesc.shipped("C1")

    def shifted(x):
        return dataclasses.replace(x, position=(x.position[0] + 100.0, x.position[1]))

    moved = far.replace(
        pursuers=tuple(map(shifted, far.pursuers)),
        evaders=tuple(map(shifted, far.evaders)),
        obstacles=tuple(map(shifted, far.obstacles)),
    )
    obs2, _ = me.parallel_env(moved).reset()
    np.testing.assert_allclose(obs2["pursuer_0"], o, atol=1e-6)


def test_termination_on_collision_and_truncation():
    sc = mesc.shipped("C1")
    short = sc.replace(simulation=sc.simulation.replace(duration=1.0))
    env = me.parallel_env(short, frame_skip=50)
    env.reset()
    steps = 0
    while env.agents:
        _, rew, term, trunc, info = env.step({a: np.zeros(2, np.float32) for a in env.agents})
        steps += 1
    assert steps == 4 and all(trunc.values()) and not any(term.values())
    assert info["pursuer_0"]["metrics"]["duration_s"] == pytest.approx(1.0)
    # drive pursuer 1 into pursuer 0: the contact ends the game for everyone, with the penalty
    close = sc.replace(pursuers=(mesc.Pursuer((0.0, 0.0)), mesc.Pursuer((1.0, 0.0), heading=np.pi)))
    env = me.parallel_env(close, frame_skip=10)
    env.reset()
    for _ in range(50):
        _, rew, term, trunc, info = env.step({"pursuer_1": np.array([-0.4, 0.0], np.float32)})
        if not env.agents:
            break
    assert all(term.values()) and rew["pursuer_0"] < -0.9 and rew["evader_0"] > 0.9
    assert (
        info["pursuer_0"]["collision"] and info["pursuer_0"]["metrics"]["collision_pursuer_pursuer"]
    )


def test_kind_policies_through_the_action_path_follow_the_engine():
    """The baselines as actions (limited command / v_max, multiplied back by the env): the
    game of ``simulate`` to the rounding of the commands."""
    sc = mesc.shipped("C1")
    sc = sc.replace(simulation=sc.simulation.replace(duration=10.0, record_every=0))
    _default_policies_play_simulate(sc, 1e-6)


def _default_policies_play_simulate(sc, atol: float, **kwargs) -> None:
    """Every acting agent of ``parallel_env(sc, **kwargs)`` on its default policy: the
    final positions of ``mesc.simulate(sc)`` within ``atol`` (m)."""
    env = me.parallel_env(
        sc, frame_skip=1, terminate_on_encircle=False, terminate_on_collision=False, **kwargs
    )
    obs, _ = env.reset()
    pol = me.default_policies(env)
    while env.agents:
        obs, *_ = env.step({a: pol[a](obs[a]) for a in env.agents})
    ref = mesc.simulate(sc, record_every=0)
    np.testing.assert_allclose(
        env.game.native_state()[0][:, :2], ref.final_state[0][:, :2], atol=atol, rtol=0
    )


def test_render_rgb_array_and_bad_inputs():
    env = me.parallel_env("C1", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (400, 400, 3) and frame.dtype == np.uint8 and frame.std() > 0
    env.close()
    with pytest.raises(mesc.ParameterError, match="frame_skip"):
        me.parallel_env("C1", frame_skip=0)
    with pytest.raises(mesc.ParameterError, match="render_mode"):
        me.parallel_env("C1", render_mode="video")
    with pytest.raises(mesc.ParameterError, match="kind = 'game'"):
        me.parallel_env("A")
    with pytest.raises(mesc.ParameterError, match="agents"):
        me.parallel_env(agents=["pursuer_9"])
    env = me.parallel_env("C1")
    with pytest.raises(mesc.ParameterError, match="reset"):
        env.step({})
    env.reset()
    with pytest.raises(mesc.ParameterError, match="pursuer_0"):
        env.step({"pursuer_0": np.array([np.nan, 0.0])})


def test_gym_env_runs_an_episode_and_reports_metrics():
    env = gym.make(
        "mesc/Pursuit-v0", scenario="C2", frame_skip=50, role="evader", opponent="robust"
    )
    obs, info = env.reset(seed=3)
    total, done = 0.0, False
    while not done:
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        total += r
        done = term or trunc
    assert np.isfinite(total) and "metrics" in info
    env.close()


def test_core_package_does_not_import_the_rl_libraries():
    code = "import sys, mesc; mesc.simulate(mesc.shipped('C1').replace(simulation=mesc.shipped('C1').simulation.replace(duration=0.1))); print('pettingzoo' in sys.modules, 'gymnasium' in sys.modules)"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.split()
    assert out == ["False", "False"]


def test_acting_agents_among_baseline_ones_reproduce_the_engine_with_two_groups():
    """Two evaders (flee, waypoints), two fixed groups: with pursuer 2 acting, the PettingZoo
    view is the batch of one with that learner (the action (0.5, -0.25) is the command
    (1.25, -0.625) m/s exactly); with no learner the batch is ``simulate`` bit for bit."""
    from mesc.evaders import Flee, Waypoints
    from mesc.params import EscParams
    from mesc.world import Evader, Pursuer, Scenario, Schedule, SimulationParams

    def game(kind):
        return Scenario(
            pursuers=(
                Pursuer((0.0, 0.0)),
                Pursuer((-4.0, 3.0)),
                Pursuer((3.0, -6.0), target=1),
                Pursuer((8.0, -2.0), target=1),
            ),
            evaders=(
                Evader((6.0, 6.0), Schedule.constant((0.5, 0.2)), strategy=Flee(speed=1.5)),
                Evader((10.0, -8.0), strategy=Waypoints(((16.0, -8.0), (16.0, 0.0)), speed=1.2)),
            ),
            controller=EscParams(kind=kind, target_velocity="measured"),
            simulation=SimulationParams(duration=5.0, record_every=0),
        )

    sc = game("modified")
    env = me.parallel_env(
        sc,
        agents=["pursuer_2"],
        frame_skip=1,
        terminate_on_encircle=False,
        terminate_on_collision=False,
    )
    env.reset()
    assert env.agents == ["pursuer_2"]
    while env.agents:
        env.step({"pursuer_2": np.array([0.5, -0.25], np.float32)})
    from mesc.envs.batched import GameBatch

    gb = GameBatch(sc, 1, learners=[2], frame_skip=1)
    gb.reset([0])
    for _ in range(gb.max_cycles):
        gb.step(np.array([[[1.25, -0.625]]]))
    np.testing.assert_array_equal(env.game.native_state(), gb.native_state())
    # and with no learner the same batch is simulate
    gb = GameBatch(sc, 1, learners=[], frame_skip=1)
    gb.reset([0])
    for _ in range(gb.max_cycles):
        gb.step(np.zeros((1, 0, 2)))
    ref = mesc.simulate(sc, record_every=0)
    np.testing.assert_array_equal(gb.native_state()[0], ref.final_state[0])


# the built-in kinds; every `agents` selection the environments accept: all, the evader
# alone, a pursuer alone (the others run by the driver)
_MODES = {"all": None, "evader": ["evader_0"], "pursuer": ["pursuer_1"]}


@pytest.mark.parametrize("mode", sorted(_MODES))
@pytest.mark.parametrize("kind", ["modified", "robust", "true_esc", "pure_pursuit", "apollonius"])
def test_every_kind_in_every_agents_mode_plays_the_game_of_simulate(kind, mode):
    """Agents on their default policies (the kind's and the motion's own commands, through
    the action path): the game of ``mesc.simulate``, for every controller kind and every
    agents selection.  A stateful kind (true ESC's filters) advanced its memory twice per
    sample when the pursuers were run by the driver and an agent's default policy asked for
    the baseline (0.75 m off after 2 s): the query leaves the memory alone now.  The
    tolerance is the rounding of the actions to float32 (a command / v_max)."""
    import dataclasses

    sc = mesc.shipped("PEG_random").realize(7)
    sc = sc.replace(
        controller=dataclasses.replace(sc.controller, kind=kind, options=None),
        simulation=sc.simulation.replace(duration=2.0, record_every=0),
    )
    agents = {} if _MODES[mode] is None else {"agents": _MODES[mode]}
    _default_policies_play_simulate(sc, 1e-5, **agents)
