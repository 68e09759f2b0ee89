"""Batched environments over the compiled driver: exactness against ``simulate`` and against
single environments, Gymnasium / PettingZoo / SB3 checks, roles, seeding, pickling."""

from __future__ import annotations

import dataclasses
import gc
import math
import pickle
import re
import warnings
import weakref

import numpy as np
import pytest

pytest.importorskip("pettingzoo")
gym = pytest.importorskip("gymnasium")

import mesc  # noqa: E402
import mesc.envs as me  # noqa: E402
from mesc.allocation import Allocation  # noqa: E402
from mesc.controllers import kinds  # noqa: E402
from mesc.envs.batched import GameBatch, default_scenario  # noqa: E402
from mesc.world import Evader, Schedule  # noqa: E402


def _bits(x) -> np.ndarray:
    x = np.ascontiguousarray(x)
    return x.view(np.uint64) if x.dtype == np.float64 else x


def _short(sc, seconds: float):
    return sc.replace(simulation=sc.simulation.replace(duration=seconds, record_every=0))


def _final(sc, seconds: float) -> np.ndarray:
    return mesc.simulate(_short(sc, seconds), record_every=0, check=False).final_state[0]


def test_a_batch_without_learners_is_simulate_also_in_a_restarted_lane():
    """No learner: every robot on the scenario's laws at every sample, so a lane is
    ``simulate`` bit for bit; a lane restarted mid-block (its game starting at the block's
    sample 210) too, with its metric times on the game's own clock."""
    tpl = default_scenario()
    gb = GameBatch(tpl, 3, learners=[], frame_skip=7)
    gb.reset([0, 1, 2])
    none = np.zeros((3, 0, 2))
    for _ in range(30):
        gb.step(none)
    gb.reset_lanes([1], [5])
    for _ in range(40):
        gb.step(none)
    st = gb.native_state()
    np.testing.assert_array_equal(_bits(st[0]), _bits(_final(tpl.realize(0), 70 * 7 * gb.dt)))
    np.testing.assert_array_equal(_bits(st[2]), _bits(_final(tpl.realize(2), 70 * 7 * gb.dt)))
    alone = mesc.simulate(_short(tpl.realize(5), 40 * 7 * gb.dt), record_every=0, check=False)
    np.testing.assert_array_equal(_bits(st[1]), _bits(alone.final_state[0]))
    m = gb.metrics(1)
    ref = mesc.game_metrics(alone)
    assert m["min_pursuer_obstacle_m"] == ref["min_pursuer_obstacle_m"]
    assert m["min_pursuer_evader_m"] == ref["min_pursuer_evader_m"]
    assert gb.time()[1] == pytest.approx(40 * 7 * gb.dt) and gb.time()[0] == pytest.approx(
        70 * 7 * gb.dt
    )


def test_a_run_of_restarted_lanes_is_the_same_given_in_any_order():
    """Restarting lanes 1-3 given as a run (assigned through a slice) or out of order (an
    index array) leaves the same block, bit for bit, and a restarted lane plays its seed's
    game as ``simulate`` does."""
    tpl = default_scenario()
    none = np.zeros((5, 0, 2))
    blocks = []
    for lanes, seeds in (([1, 2, 3], [7, 8, 9]), ([3, 1, 2], [9, 7, 8])):
        gb = GameBatch(tpl, 5, learners=[], frame_skip=3)
        gb.reset([0, 1, 2, 3, 4])
        for _ in range(20):
            gb.step(none)
        gb.reset_lanes(lanes, seeds)
        for _ in range(25):
            gb.step(none)
        blocks.append(gb)
    a, b = (gb.stepper for gb in blocks)
    for part_a, part_b in ((a.S, b.S), (a.G, b.G)):  # (the work arrays W hold scratch)
        for name, x, y in zip(part_a._fields, part_a, part_b, strict=True):
            np.testing.assert_array_equal(_bits(x), _bits(y), err_msg=name)
    final = _final(tpl.realize(8), 25 * 3 * blocks[0].dt)
    np.testing.assert_array_equal(_bits(blocks[0].native_state()[2]), _bits(final))


@pytest.mark.parametrize("kind", kinds())
def test_evader_learner_against_every_kind_is_simulate(kind):
    """The learner is the evader; the pursuers run the registered kind ``kind`` through the
    driver at every 5 ms sample (not replaced by another law): an evader action that equals
    the scenario's constant velocity gives ``simulate``'s game bit for bit."""
    vel = (0.5 * 2.5, 0.25 * 2.5)  # action (0.5, 0.25) times the 2.5 m/s limit, exact
    base = default_scenario()
    base = base.replace(evaders=(Evader(base.evaders[0].position, Schedule.constant(vel)),))
    env = me.PursuitVectorEnv(2, base, role="evader", opponent=kind, frame_skip=10)
    env.reset(seed=[3, 4])
    for _ in range(25):
        _, _, term, trunc, _ = env.step(np.tile(np.array([0.5, 0.25], np.float32), (2, 1)))
        assert not (term.any() or trunc.any())
    game = base.replace(controller=base.controller.replace(kind=kind))
    for lane, seed in enumerate((3, 4)):
        np.testing.assert_array_equal(
            _bits(env.game.native_state()[lane]),
            _bits(_final(game.realize(seed), 250 * base.simulation.dt)),
        )


def _two_evaders(n_pursuers: int, duration: float) -> mesc.Scenario:
    """Two evaders, ``n_pursuers`` (at most 4) pursuers balanced between them."""
    from mesc.world import Pursuer

    at = ((0.0, 0.0), (-4.0, 3.0), (3.0, -6.0), (8.0, -2.0))[:n_pursuers]
    return mesc.Scenario(
        pursuers=tuple(Pursuer(p) for p in at),
        evaders=(
            Evader((6.0, 6.0), Schedule.constant((0.5, 0.2))),
            Evader((10.0, -8.0), Schedule.constant((0.3, -0.4))),
        ),
        allocation=Allocation("balanced", period=0.5),
        simulation=mesc.SimulationParams(duration=duration, record_every=0),
    )


def test_balanced_allocation_in_a_batch_is_simulate():
    sc = _two_evaders(4, 3.0)
    gb = GameBatch(sc, 2, learners=[], frame_skip=5)
    gb.reset([0, 0])
    for _ in range(40):
        gb.step(np.zeros((2, 0, 2)))
    gb.reset_lanes([1], [0])  # restarted at t = 1 s: its allocations follow its own clock
    for _ in range(80):
        gb.step(np.zeros((2, 0, 2)))
    np.testing.assert_array_equal(
        _bits(gb.native_state()[0]), _bits(_final(sc, 120 * 5 * sc.simulation.dt))
    )
    np.testing.assert_array_equal(
        _bits(gb.native_state()[1]), _bits(_final(sc, 80 * 5 * sc.simulation.dt))
    )


@pytest.mark.parametrize("role", ["pursuer", "evader"])
def test_make_vec_gives_the_numbers_of_single_envs_with_the_same_seeds(role):
    """The Gymnasium vector-env check: ``make_vec(vector_entry_point)`` against a
    ``SyncVectorEnv`` of single environments, the same seeds and actions, through several
    next-step autoresets (episodes of 12 steps, contacts ending some earlier)."""
    kw = dict(role=role, frame_skip=5, max_cycles=12)
    vec = gym.make_vec("mesc/Pursuit-v0", num_envs=3, vectorization_mode="vector_entry_point", **kw)
    ref = gym.make_vec("mesc/Pursuit-v0", num_envs=3, vectorization_mode="sync", **kw)
    assert isinstance(vec.unwrapped, me.PursuitVectorEnv)
    assert vec.metadata["autoreset_mode"] == ref.metadata["autoreset_mode"]
    assert vec.single_observation_space == ref.single_observation_space
    o1, _ = vec.reset(seed=11)
    o2, _ = ref.reset(seed=11)
    np.testing.assert_array_equal(o1, o2)
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(40):
        a = rng.uniform(-1, 1, (3, 2)).astype(np.float32)
        s1, s2 = vec.step(a), ref.step(a)
        for x, y in zip(s1[:4], s2[:4], strict=True):
            np.testing.assert_array_equal(x, y)
        ends += int(s1[2].sum() + s1[3].sum())
    assert ends >= 6  # the check went through restarts
    vec.close()
    ref.close()


def test_gymnasium_and_sb3_checks_without_warnings():
    from gymnasium.utils.env_checker import check_env

    env = gym.make("mesc/Pursuit-v0", role="evader")
    assert env.spec.max_episode_steps == 1000
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=False)
    sb3 = pytest.importorskip("stable_baselines3.common.env_checker")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3.check_env(env.unwrapped, warn=True)


def test_pettingzoo_api_seed_state_and_render_tests():
    from pettingzoo.test import parallel_api_test, parallel_seed_test, render_test, state_test
    from pettingzoo.utils.conversions import parallel_to_aec

    parallel_api_test(me.parallel_env(frame_skip=20), num_cycles=200)
    parallel_seed_test(lambda: me.parallel_env(frame_skip=20), num_cycles=50)
    state_test(parallel_to_aec(me.parallel_env(frame_skip=20)), me.parallel_env(frame_skip=20))
    render_test(
        lambda render_mode=None: parallel_to_aec(
            me.parallel_env(frame_skip=20, render_mode=render_mode)
        )
    )
    assert "human" not in me.parallel_env().metadata["render_modes"] or __import__(
        "os"
    ).environ.get("DISPLAY")


def test_spaces_are_float32_bounded_and_observations_inside():
    env = me.BatchedParallelEnv(num_envs=16, frame_skip=20)
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(1)
    for _ in range(30):
        for a, o in obs.items():
            sp = env.observation_space(a)
            assert (
                sp.dtype == np.float32 and np.isfinite(sp.low).all() and np.isfinite(sp.high).all()
            )
            assert o.dtype == np.float32 and all(sp.contains(x) for x in o)
        obs, rew, *_ = env.step({a: rng.uniform(-1, 1, (16, 2)) for a in env.agents})
        for r in rew.values():  # dense terms are at most 1/max_cycles a step
            assert np.all(np.abs(r) <= 1.0 / env.game.max_cycles + 2.0)
    assert env.action_space("pursuer_0").dtype == np.float32
    assert env.state().shape == (16, env.state_space.shape[0])


def test_unseeded_reset_draws_a_new_game_and_seeded_reset_replays():
    env = me.parallel_env()
    a, _ = env.reset(seed=7)
    b, _ = env.reset()
    c, _ = env.reset(seed=7)
    assert not np.array_equal(a["pursuer_0"], b["pursuer_0"])
    np.testing.assert_array_equal(a["pursuer_0"], c["pursuer_0"])
    d, _ = env.reset()
    np.testing.assert_array_equal(b["pursuer_0"], d["pursuer_0"])  # the generator's next game


def test_envs_pickle_and_continue_the_same_game():
    env = me.parallel_env(frame_skip=10)
    env.reset(seed=2)
    act = {a: np.full(2, 0.3, np.float32) for a in env.agents}
    for _ in range(5):
        env.step(act)
    twin = pickle.loads(pickle.dumps(env))
    o1 = env.step(act)[0]
    o2 = twin.step(act)[0]
    for a in o1:
        np.testing.assert_array_equal(o1[a], o2[a])
    vec = me.PursuitVectorEnv(4)
    vec.reset(seed=0)
    pickle.loads(pickle.dumps(vec))


def test_deleted_envs_are_freed():
    env = me.parallel_env()
    env.observation_space("pursuer_0")
    ref = weakref.ref(env)
    del env
    gc.collect()
    assert ref() is None


def test_bad_input_raises_mesc_errors():
    with pytest.raises(mesc.ParameterError, match="num_envs"):
        me.BatchedParallelEnv(num_envs=0)
    with pytest.raises(mesc.ParameterError, match="opponent"):
        me.PursuitVectorEnv(2, role="evader", opponent="no_such_law")
    with pytest.raises(mesc.ParameterError, match="role"):
        me.PursuitVectorEnv(2, role="referee")
    with pytest.raises(mesc.ParameterError, match="learner"):
        me.PursuitVectorEnv(2, role="evader", learner=1)
    env = me.PursuitVectorEnv(2)
    with pytest.raises(mesc.ParameterError, match="reset"):
        env.step(np.zeros((2, 2)))
    env.reset(seed=0)
    with pytest.raises(mesc.ParameterError, match="finite"):
        env.step(np.array([[np.nan, 0.0], [0.0, 0.0]]))
    with pytest.raises(mesc.ParameterError, match="seeds"):
        env.reset(seed=[1])
    with pytest.raises(mesc.ParameterError, match=r"`seed` must be None.*got 1\.5"):
        env.reset(seed=1.5)
    # actions of the wrong shape are refused, not reshaped; the message says what is wrong
    for bad in (np.zeros(4), np.zeros((1, 4)), np.zeros((4, 1)), np.zeros((2, 3))):
        with pytest.raises(mesc.ParameterError, match=re.escape(f"got shape {bad.shape}")):
            env.step(bad)
    with pytest.raises(mesc.ParameterError, match="got a non-finite value"):
        env.step(np.array([[np.inf, 0.0], [0.0, 0.0]]))
    for tol in ((-1.0, -1.0), (math.nan, 0.25), 5, (1.0,)):
        with pytest.raises(mesc.ParameterError, match="encircle_tolerance"):
            me.PursuitVectorEnv(2, encircle_tolerance=tol)
    with pytest.raises(mesc.ParameterError, match="games"):
        mesc.simulate("C1")
    with pytest.raises(mesc.ScenarioError, match="scenario 1 of a batch must be a mesc.Scenario"):
        mesc.simulate([default_scenario().realize(0), "C1"])


def test_reset_at_refuses_lanes_that_are_not_game_indices():
    env = me.BatchedParallelEnv(num_envs=2)
    env.reset(seed=0)
    for bad, what in (
        ([5], "below 2"),
        ([-1], "below 2"),
        ([0.7], "integers"),
        ([1, 1], "distinct"),
    ):
        with pytest.raises(mesc.ParameterError, match=what):
            env.reset_at(bad, seed=[42] * len(bad))
    with pytest.raises(mesc.ParameterError, match="one seed per lane"):
        env.game.reset_lanes([0, 1], [3])
    assert env.game.time().tolist() == [0.0, 0.0]  # nothing restarted or stepped


@pytest.mark.parametrize("opponent", ["flee", "random_walk"])
def test_pursuer_learner_among_kind_teammates_and_an_evader_strategy(opponent):
    env = me.PursuitVectorEnv(3, role="pursuer", learner=1, opponent=opponent, frame_skip=20)
    names = {"flee": "Flee", "random_walk": "RandomWalk"}
    assert type(env.game.template.evaders[0].strategy).__name__ == names[opponent]
    obs, _ = env.reset(seed=0)
    assert env.robot == 1 and obs.shape == (3, env.single_observation_space.shape[0])
    for _ in range(10):
        obs, rew, term, trunc, info = env.step(env.action_space.sample())
    assert np.isfinite(rew).all() and info["t"].shape == (3,)
    single = gym.make("mesc/Pursuit-v0", opponent=opponent)
    single.reset(seed=0)
    single.step(single.action_space.sample())


def test_a_random_walk_covers_an_episode_longer_than_the_scenario():
    """The walk is drawn for ``max_cycles`` steps where they outlast the scenario's
    duration: its legs keep turning to the end (the last leg was held before)."""
    from mesc.evaders import RandomWalk

    sc = default_scenario()  # 50 s
    sc = sc.replace(evaders=(Evader((30.0, 30.0), strategy=RandomWalk(speed=1.25, period=2.0)),))
    gb = GameBatch(sc, 1, learners=[], frame_skip=10, max_cycles=2000)  # 100 s
    assert gb.template.simulation.duration == pytest.approx(100.0)
    times = gb.games()[0].evaders[0].motion.times
    assert times[-1] == pytest.approx(98.0) and len(times) == 50
    short = GameBatch(sc, 1, learners=[], frame_skip=10, max_cycles=500)  # 25 s: as it was
    assert short.template.simulation.duration == 50.0


def test_max_cycles_is_the_games_horizon_on_every_path():
    """``max_cycles`` (not Gymnasium's ``max_episode_steps``, which the single env does not
    see): the same truncation, time left and rewards in the single env, the sync vector env
    and the vector entry point."""
    kw = dict(num_envs=2, max_cycles=7)
    vec = gym.make_vec("mesc/Pursuit-v0", vectorization_mode="vector_entry_point", **kw)
    syn = gym.make_vec("mesc/Pursuit-v0", vectorization_mode="sync", **kw)
    one = gym.make("mesc/Pursuit-v0", max_cycles=7)
    o1, _ = vec.reset(seed=0)
    o2, _ = syn.reset(seed=0)
    o3, _ = one.reset(seed=0)
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(o1[0], o3)
    a = np.zeros((2, 2), np.float32)
    for _ in range(7):
        s1, s2 = vec.step(a), syn.step(a)
        s3 = one.step(a[0])
    for x, y in zip(s1[:4], s2[:4], strict=True):
        np.testing.assert_array_equal(x, y)
    assert s1[3].all() and s3[3] and one.unwrapped.game.max_cycles == 7
    np.testing.assert_array_equal(s1[0][0], s3[0])
    assert s1[1][0] == s3[1]
    assert s3[0][-1] == 0.0  # no time left
    vec.close()
    syn.close()


def test_env_bench_measures_every_size_and_the_single_env():
    from mesc.bench import format_env_bench, run_env_bench

    r = run_env_bench(sizes=(1, 8), seconds=0.05)
    assert [(row["num_envs"], row["frame_skip"]) for row in r["rows"]] == [
        (1, 1),
        (8, 1),
        (1, 10),
        (8, 10),
    ]
    for row in r["rows"]:  # in place: a part of the step's time
        assert row["env_steps_per_s"] > 0 and 0 < row["driver_share"] < 1
        assert row["driver_share_alone"] > 0
    assert r["single_env_steps_per_s"] > 0 and r["vmas_env_steps_per_s"] == {}
    table = format_env_bench(r)
    assert "make_vec('mesc/Pursuit-v0') | 8 | 10 |" in table and "parallel_env" in table


def test_torch_tensors_share_the_arrays_memory():
    torch = pytest.importorskip("torch")
    env = me.BatchedParallelEnv(num_envs=4, device="cpu", frame_skip=20)
    obs, _ = env.reset(seed=0)
    assert all(isinstance(o, torch.Tensor) and o.shape == (4, 62) for o in obs.values())
    obs, rew, term, trunc, _ = env.step({a: torch.zeros(4, 2) for a in env.agents})
    assert rew["pursuer_0"].dtype == torch.float64 and term["evader_0"].dtype == torch.bool
    arr = np.zeros((4, 2), dtype=np.float32)
    t = env._out(arr)  # the wrapping of every output: no copy
    arr[1, 1] = 5.0
    assert t[1, 1].item() == 5.0


def _templates():
    from mesc.evaders import RandomWalk
    from mesc.world import Obstacle

    tpl = default_scenario()
    fixed = tpl.replace(random=None)
    mixed = tpl.replace(  # a fixed obstacle before the drawn ones, pursuer 1 not drawn
        obstacles=(Obstacle((40.0, 40.0), 2.0),),
        random=dataclasses.replace(tpl.random, pursuers=(0, 2), obstacles=4),
        sensing=tpl.sensing.replace(position_noise=0.3),
    )
    e = tpl.evaders[0]
    walker = tpl.replace(
        evaders=(Evader(e.position, heading=e.heading, speed=e.speed, strategy=RandomWalk(1.0)),)
    )
    return {"default": tpl, "fixed": fixed, "mixed": mixed, "walker": walker}


@pytest.mark.parametrize("name", ["default", "fixed", "mixed", "walker"])
def test_restarted_games_pack_as_their_realised_scenarios(name):
    """A restart's arrays (drawn positions put into one packed game) are those of
    ``Batch.from_scenarios`` of the realised scenarios, bit for bit; a template that draws a
    random walk takes the scenarios' way (no packed game to patch)."""
    from mesc.driver import games_of
    from mesc.world import Batch

    tpl = _templates()[name]
    gb = GameBatch(tpl, 2, learners=[], frame_skip=1)
    seeds = np.array([0, 3, 17, 123456, 9, 2**31 + 5], dtype=np.int64)
    fast = gb._games_of(seeds)
    slow = games_of(Batch.from_scenarios([tpl.realize(int(s)) for s in seeds]))
    assert (gb._proto() is None) == (name == "walker")
    for field, a, b in zip(slow._fields, slow, fast, strict=True):
        assert a.shape == b.shape and a.dtype == b.dtype, field
        np.testing.assert_array_equal(_bits(a), _bits(b), err_msg=field)
    if name != "fixed":  # the draws differ from seed to seed
        assert not np.array_equal(fast.state[0], fast.state[1])


def test_rewards_are_the_formation_terms_and_the_one_off_events():
    """Each step's rewards against a NumPy reference: a pursuer gets ``-formation q /
    max_cycles`` with ``q = e / (e + L)`` of its formation error ``e`` (distance to its
    target off ``delta_it``, plus its nearest fellow's off ``delta_ij``) and the one-off
    term of the events first seen at that step, the same for every pursuer; the evader
    gets minus the mean of its pursuers' rewards."""
    from mesc.params import ROW

    tpl = _short(default_scenario(), 50.0)
    close = dataclasses.replace(tpl.random, pursuer_box=((20.0, 40.0), (20.0, 40.0)))
    tpl = tpl.replace(random=close, controller=tpl.controller.replace(kind="robust"))
    gb = GameBatch(tpl, 6, learners=[], frame_skip=20, max_cycles=200)
    gb.reset(list(range(6)))
    P = gb._st.W.P
    d_it, d_ij, L = P[ROW.delta_it], P[ROW.delta_ij], gb.length_scale
    w = gb.rewards.formation / gb.max_cycles
    seen_one = set()
    for _ in range(200):
        gb.step(np.zeros((6, 0, 2)))
        out = gb.outcome()
        st = gb.native_state()
        pos, grp = st[:, :, :2], gb.groups()
        n_p = gb.n_p
        for b in range(6):
            q = np.empty(n_p)
            for i in range(n_p):
                e = abs(np.linalg.norm(pos[b, i] - pos[b, n_p + grp[b, i]]) - d_it[b])
                mates = [j for j in range(n_p) if j != i and grp[b, j] == grp[b, i]]
                if mates:
                    near = min(np.linalg.norm(pos[b, i] - pos[b, j]) for j in mates)
                    e += abs(near - d_ij[b])
                q[i] = e / (e + L)
            one = out["rewards"][b, :n_p] + w * q
            np.testing.assert_allclose(one, one[0], rtol=0, atol=1e-12)
            seen_one.add(round(float(one[0]), 9))
            members = grp[b] == 0
            np.testing.assert_allclose(
                out["rewards"][b, n_p], -np.mean(out["rewards"][b, :n_p][members]), atol=1e-12
            )
        if (out["terminated"] | out["truncated"]).all():
            break
    assert seen_one <= {0.0, 1.0, -1.0}
    assert {1.0, -1.0} & seen_one, "no one-off event in these games: the test tests less"


def test_actions_scale_as_numpys_clip_and_bad_commands_write_nothing():
    """The compiled action scaling is ``clip(a, -1, 1) * v_max`` bit for bit (the sign of
    a zero kept, float32 and float64 actions alike); a non-finite command is refused before
    any row of the driver's commands is written."""
    env = me.PursuitVectorEnv(5, role="evader", frame_skip=1)
    env.reset(seed=0)
    a = np.array([[-3.0, -1.0], [-0.0, 0.0], [0.25, 1.0], [7.5, -0.5], [1e-30, -1e30]])
    for dtype in (np.float32, np.float64):
        u = env.commands(a.astype(dtype))
        want = (np.clip(a.astype(dtype).astype(np.float64), -1.0, 1.0) * env.game.vmax)[:, None]
        assert u.shape == (5, 1, 2) and np.array_equal(_bits(u), _bits(want))
    gb = env.game
    gb.step(env.commands(a))
    before = gb._full.copy()
    bad = np.zeros((5, 1, 2))
    bad[3, 0, 1] = np.inf
    with pytest.raises(mesc.ParameterError, match="finite"):
        gb.step(bad)
    assert np.array_equal(_bits(gb._full), _bits(before))
    # a wrong number of actions is refused by both environments, nothing written
    with pytest.raises(mesc.ParameterError, match=r"5 x 2 .*\(4, 2\)"):
        env.commands(np.zeros((4, 2)))
    par = me.BatchedParallelEnv(num_envs=3)
    par.reset(seed=0)
    acts = {a: np.zeros((3, 2)) for a in par.possible_agents}
    acts[par.possible_agents[0]] = np.zeros((2, 2))
    with pytest.raises(mesc.ParameterError, match=r"3 x 2 .*\(2, 2\)"):
        par.commands(acts)
    par.close()


def test_formation_errors_of_a_batch_are_the_one_definition_against_numpy():
    """``GameBatch.formation_errors`` (B, P) and ``mesc.metrics.formation_errors`` of one
    game are the same kernel; both against a NumPy reference: the distance to the own
    evader off ``delta_it``, plus the nearest fellow of the group's off ``delta_ij``
    (none for a pursuer alone in its group), with two evaders and balanced groups."""
    from mesc.metrics import formation_errors
    from mesc.params import ROW

    gb = GameBatch(_two_evaders(3, 10.0), 2, learners=[], frame_skip=40)
    gb.reset([0, 0])
    gb.step(np.zeros((2, 0, 2)))
    gb.reset_lanes([1], [0])  # the two lanes at different times of the game
    P = gb._st.W.P
    seen_alone = False
    for _ in range(6):
        gb.step(np.zeros((2, 0, 2)))
        err = gb.formation_errors()
        pos, grp, n_p = gb.native_state()[:, :, :2], gb.groups(), gb.n_p
        assert err.shape == (2, n_p)
        for b in range(2):
            d_it, d_ij = P[ROW.delta_it, b], P[ROW.delta_ij, b]
            want = np.empty(n_p)
            for i in range(n_p):
                want[i] = abs(np.linalg.norm(pos[b, i] - pos[b, n_p + grp[b, i]]) - d_it)
                mates = [j for j in range(n_p) if j != i and grp[b, j] == grp[b, i]]
                seen_alone |= not mates
                if mates:
                    want[i] += abs(min(np.linalg.norm(pos[b, i] - pos[b, j]) for j in mates) - d_ij)
            np.testing.assert_allclose(err[b], want, rtol=0, atol=1e-12)
            one = formation_errors(pos[b], grp[b], n_p, d_it, d_ij)
            assert np.array_equal(_bits(one), _bits(err[b]))
    assert seen_alone, "no pursuer alone in its group: the test tests less"


def test_flags_are_the_block_state_after_every_step():
    """``encircled``, ``captured``, ``collided``, ``diverged`` (one compiled pass) against
    the block's state read with NumPy, at every step of games that end in each way."""
    tpl = default_scenario()
    close = dataclasses.replace(tpl.random, pursuer_box=((20.0, 40.0), (20.0, 40.0)))
    gb = GameBatch(tpl.replace(random=close), 8, learners=[], frame_skip=20, max_cycles=500)
    gb.reset(list(range(8)))
    seen = np.zeros(2, dtype=bool)
    for _ in range(500):
        gb.step(np.zeros((8, 0, 2)))
        S = gb._st.S
        t = gb._st.k * gb.dt
        assert np.array_equal(gb.encircled, (S.last_out < t) & S.active)
        assert np.array_equal(gb.captured, np.isfinite(S.contact_t[1]))
        assert np.array_equal(
            gb.collided, np.isfinite(S.contact_t[0]) | np.isfinite(S.contact_t[2])
        )
        assert np.array_equal(gb.diverged, ~S.active)
        seen |= [gb.encircled.any(), gb.captured.any()]
    assert seen[0] and seen[1], "no game encircled or captured: the test tests less"
