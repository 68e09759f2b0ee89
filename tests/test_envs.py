"""PettingZoo and Gymnasium environments: API tests, seeding, the MESC baseline."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("pettingzoo")
pytest.importorskip("gymnasium")

import gymnasium as gym  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402
from pettingzoo.test import parallel_api_test, parallel_seed_test  # noqa: E402

import mesc  # noqa: E402
import mesc.envs as me  # noqa: E402
from mesc.envs import layout  # noqa: E402


def test_pettingzoo_parallel_api_test():
    parallel_api_test(me.parallel_env("PEG_random", frame_skip=20), num_cycles=300)


def test_pettingzoo_seed_test():
    parallel_seed_test(lambda: me.parallel_env("PEG_random", frame_skip=20), num_cycles=100)


def test_gymnasium_check_env_on_registered_env():
    env = gym.make("mesc/Pursuit-v0", scenario="PEG_random", frame_skip=20)
    check_env(env.unwrapped, skip_render_check=False)
    env.close()


def test_mesc_policy_in_the_env_reproduces_mesc_run_on_c1():
    env = me.parallel_env(
        "C1", frame_skip=1, terminate_on_encircle=False, terminate_on_collision=False
    )
    obs, _ = env.reset()
    policies = me.default_policies(env)
    info = {}
    while env.agents:
        obs, _, _, _, info = env.step({a: policies[a](obs[a]) for a in env.agents})
    ours = info["pursuer_0"]["metrics"]
    ref = mesc.game_metrics(mesc.run_scenario("C1"))
    for key, value in ref.items():
        if isinstance(value, float):
            assert ours[key] == pytest.approx(value, abs=1e-9), key
        elif isinstance(value, list):
            assert np.allclose(ours[key], value, atol=1e-9), key
        else:
            assert ours[key] == value, key


def test_observation_layout_and_masks():
    env = me.parallel_env("C1")
    obs, _ = env.reset()
    n_p, n_e, n_o = env.counts
    o = obs["pursuer_0"]
    assert o.shape == (layout.pursuer_size(n_p, n_e, n_o),)
    assert o[0] == 0.0 and o[1] == 0.0 and o[2] == 1.0  # at (0, 0), heading 0
    e = layout.SELF
    assert o[e] == 30.0 and o[e + 1] == 30.0  # evader relative position
    assert o[e + 4] == 0.8485 and o[e + 5] == 0.8485  # its command
    mates = e + layout.EVADER
    assert o[mates + 4] == 0.0 and o[mates + layout.MATE + 4] == 0.0  # 21.6 m and 19.8 m > d_range
    obst = mates + layout.MATE * (n_p - 1)
    masks = o[obst + 3 :: layout.OBSTACLE][:n_o]
    assert masks.sum() == 0  # no obstacle within 7.55 m of (0, 0)
    assert obs["evader_0"].shape == (layout.evader_size(n_p, n_o),)


def test_reset_seed_draws_the_random_section():
    env = me.parallel_env("PEG_random")
    a, _ = env.reset(seed=1)
    b, _ = env.reset(seed=1)
    c, _ = env.reset(seed=2)
    assert np.array_equal(a["pursuer_1"], b["pursuer_1"])
    assert not np.array_equal(a["pursuer_1"], c["pursuer_1"])
    assert a["pursuer_0"][:2].tolist() == [0.0, 0.0]  # pursuer 0 always starts at the origin


def test_termination_on_collision_and_truncation():
    sc = mesc.shipped("C1")
    short = sc.replace(simulation=sc.simulation.replace(duration=1.0))
    env = me.parallel_env(short, frame_skip=50)
    obs, _ = env.reset()
    steps = 0
    while env.agents:
        obs, rew, term, trunc, info = env.step({a: np.zeros(2) for a in env.agents})
        steps += 1
    assert steps == 4 and all(trunc.values()) and not any(term.values())
    # drive pursuer 1 into pursuer 0: contact terminates everyone, with the penalty
    close = sc.replace(pursuers=(mesc.Pursuer((0.0, 0.0)), mesc.Pursuer((1.0, 0.0), heading=np.pi)))
    env = me.parallel_env(close, frame_skip=10)
    env.reset()
    for _ in range(50):
        obs, rew, term, trunc, info = env.step({"pursuer_1": np.array([-1.0, 0.0])})
        if not env.agents:
            break
    assert (
        all(term.values())
        and rew["pursuer_0"] < -5
        and info["pursuer_0"]["metrics"]["collision_pursuer_pursuer"]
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
    env = me.parallel_env("C1")
    env.reset()
    with pytest.raises(mesc.ParameterError, match="pursuer_0"):
        env.step({"pursuer_0": np.array([np.nan, 0.0])})


def test_gym_env_runs_an_episode_with_mesc_teammates():
    env = gym.make("mesc/Pursuit-v0", scenario="C2", frame_skip=50)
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


def test_default_policies_reproduce_the_engine_with_strategies_and_two_groups():
    """Two evaders (flee, waypoints), two fixed groups: the env's MESC and strategy policies
    give the engine's trajectory exactly (other groups seen as obstacles, as in the engine).

    With ``x_t_dot`` measured: acting simultaneously, a pursuer can observe only the
    evader's previous command, which a strategy changes at every sample.
    """
    from mesc.evaders import Flee, Waypoints
    from mesc.params import EscParams
    from mesc.world import Evader, Pursuer, Scenario, Schedule, SimulationParams

    sc = Scenario(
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
        controller=EscParams(target_velocity="measured"),
        simulation=SimulationParams(duration=15.0, record_every=0),
    )
    env = me.parallel_env(
        sc, frame_skip=1, terminate_on_encircle=False, terminate_on_collision=False
    )
    obs, _ = env.reset()
    policies = me.default_policies(env)
    while env.agents:
        obs, _, _, _, _ = env.step({a: policies[a](obs[a]) for a in env.agents})
    ref = mesc.simulate(sc, record_every=0)
    np.testing.assert_allclose(env._stepper.state, ref.final_state[0], rtol=0, atol=1e-9)
