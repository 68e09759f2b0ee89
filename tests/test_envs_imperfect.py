"""The environments' observations under imperfect sensing (docs/envs.md, docs/robustness.md).

A pursuer's observation is built from what its controller measures at that sample
(``GameBatch.sensed``: the sensing stage run at the sample the observation describes); an
evader's from the true state.  The statistical test compares an estimate with the
configured value within a chi-square interval of false-alarm probability 6e-5 (the noise is
a deterministic function of the seeds: a test that passes once passes always).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

pytest.importorskip("pettingzoo")
pytest.importorskip("gymnasium")

import mesc  # noqa: E402
import mesc.envs as me  # noqa: E402
from mesc.envs import layout  # noqa: E402
from mesc.envs.batched import GameBatch, default_scenario  # noqa: E402
from mesc.evaders import Flee  # noqa: E402
from mesc.imperfections import STREAM_POSITION, STREAM_VELOCITY, normal_pair  # noqa: E402
from mesc.params import ROW, SensingParams  # noqa: E402
from mesc.robot import earth_velocity  # noqa: E402
from mesc.world import Evader  # noqa: E402

DATA = Path(__file__).parent / "data"
DT = default_scenario().simulation.dt


def _reference_observations():
    """Observations of every kind of environment with every imperfection off: every agent
    acting (the driver holds all commands), a pursuer learner among MESC teammates and an
    evader learner, over a few steps of seeded random actions (restarts included)."""
    out = {}
    tpl = default_scenario()
    rng = np.random.default_rng(7)
    env = me.BatchedParallelEnv(tpl, 3, frame_skip=3)
    obs, _ = env.reset(seed=[0, 1, 2])
    seq = [obs]
    for _ in range(12):
        obs, *_ = env.step({a: rng.uniform(-1.0, 1.0, (3, 2)) for a in env.agents})
        seq.append(obs)
    for a in env.possible_agents:
        out[f"all_{a}"] = np.stack([o[a] for o in seq])
    out["all_state"] = env.state()
    for role, learner in (("pursuer", 1), ("evader", 0)):
        vec = me.PursuitVectorEnv(2, tpl, role=role, learner=learner, frame_skip=4)
        o, _ = vec.reset(seed=[3, 4])
        seq = [o]
        for _ in range(12):
            o, *_ = vec.step(rng.uniform(-1.0, 1.0, (2, 2)).astype(np.float32))
            seq.append(o)
        out[f"{role}_learner"] = np.stack(seq)
    return out


def _sensing(target_velocity="command", **kw):
    sc = default_scenario()
    return sc.replace(
        sensing=SensingParams(**kw),
        controller=sc.controller.replace(target_velocity=target_velocity),
    )


def _actions(env, rng):
    return {a: rng.uniform(-1.0, 1.0, (env.num_envs, 2)) for a in env.agents}


def _decode(u):
    """The relative vector ``d`` (m) of a bounded entry ``u = d / (L + |d|)``."""
    u = np.asarray(u, dtype=np.float64)
    n = np.hypot(u[..., 0], u[..., 1])
    L = 10.0
    return u * (L + L * n / (1.0 - n))[..., None]


def _expected(gb, x, y, ox, oy, vx=None, vy=None):
    """The pursuers' observations of ``gb`` built from given positions (and evader
    velocities) by the layout kernel."""
    st = gb._st
    S, W = st.S, st.W
    B = gb.num_envs
    rp = np.arange(gb.n_p)
    out_p = np.empty((B, gb.n_p, layout.pursuer_size(gb.n_p, gb.n_e, gb.n_o)), np.float32)
    out_e = np.empty((B, 0, layout.evader_size(gb.n_p, gb.n_o)), np.float32)
    none = np.empty((0, B))
    layout._observe(
        S.x, S.y, S.th, S.q3, S.q4, S.q5, st.full, W.P[ROW.axle_offset], S.grp, S.ox, S.oy,
        W.orad, W.P[ROW.d_range2], W.P[ROW.r_obs2], gb.evader_sight2, gb.length_scale, gb.vmax,
        gb.wmax, gb.steps, gb.max_cycles, rp, np.arange(0), out_p, out_e, x, y, ox, oy,
        none if vx is None else vx, none if vy is None else vy,
    )  # fmt: skip
    return out_p


def test_all_off_observations_are_bit_identical_to_the_code_before():
    """Recorded at commit 32c8726, before the observations saw the measurements (the
    function ``_reference_observations`` run there, saved with ``np.savez_compressed``)."""
    ref = np.load(DATA / "env_observations_off_32c8726.npz")
    now = _reference_observations()
    assert sorted(ref.files) == sorted(now)
    for key in ref.files:
        assert now[key].dtype == np.float32
        np.testing.assert_array_equal(ref[key].view(np.uint32), now[key].view(np.uint32), key)


def test_position_noise_in_the_observations_has_the_configured_std_and_is_the_measurement():
    """Every agent acting (no controller: the sensing stage runs for the observations).
    A pursuer's observation equals the layout of the true positions plus
    ``sigma_p n(seed, object, k)``, bit for bit (obstacles included), and the evader's
    relative position in it differs from the true one by the noise of two objects:
    standard deviation ``sqrt(2) sigma_p`` per axis, zero mean."""
    sp = 0.1
    env = me.BatchedParallelEnv(_sensing(position_noise=sp), 8, frame_skip=3)
    gb = env.game
    rng = np.random.default_rng(1)
    obs, _ = env.reset(seed=list(range(8)))
    diffs = []
    n_r = gb.n_r
    for _ in range(150):
        obs, *_ = env.step(_actions(env, rng))
        S, W = gb._st.S, gb._st.W
        k = gb._st.k
        noise = np.array(
            [
                [normal_pair(W.P[ROW.noise_seed, b], j, k, STREAM_POSITION) for b in range(8)]
                for j in range(n_r + gb.n_o)
            ]
        )  # (R + K, B, 2)
        mx, my = S.x + sp * noise[:n_r, :, 0], S.y + sp * noise[:n_r, :, 1]
        mox, moy = S.ox + sp * noise[n_r:, :, 0], S.oy + sp * noise[n_r:, :, 1]
        exp = _expected(gb, mx, my, mox, moy)
        for i in range(gb.n_p):
            np.testing.assert_array_equal(obs[f"pursuer_{i}"], exp[:, i])
        true_p, _ = layout.observe(gb, true_state=True)
        e = layout.SELF  # pursuer 0's evader entry: (dx, dy)
        diffs.append(_decode(obs["pursuer_0"][:, e : e + 2]) - _decode(true_p[:, 0, e : e + 2]))
    d = np.array(diffs).ravel()
    sigma = math.sqrt(2.0) * sp
    n = d.size
    assert abs(d.mean()) < 4.0 * sigma / math.sqrt(n), (d.mean(), n)
    q = (n - 1) * d.var(ddof=1) / sigma**2
    assert stats.chi2.ppf(3e-5, n - 1) < q < stats.chi2.ppf(1 - 3e-5, n - 1), d.std()


@pytest.mark.parametrize("target_velocity", ["command", "measured"])
def test_sensed_is_what_the_controller_measures_at_that_sample(target_velocity):
    """MESC pursuers (no learner): what the observations read at a sample is what the
    controller's sensing stage gives at that sample (the held measurement after the
    advance), with noise, bias, delay and dropout; and observing does not perturb the game
    (``simulate``'s numbers, bit for bit)."""
    sc = _sensing(target_velocity, position_noise=0.05, velocity_noise=0.1, bias=0.05,
                  delay=3 * DT, dropout=0.2)  # fmt: skip
    ev = sc.evaders[0]
    flee = Flee(speed=1.5, range=30.0)
    sc = sc.replace(evaders=(Evader(ev.position, ev.motion, ev.heading, ev.speed, flee),))
    gb = GameBatch(sc, 3, learners=[], frame_skip=1)
    gb.reset([0, 1, 2])
    none = np.zeros((3, 0, 2))
    n_r = gb.n_r
    seen_velocity = False
    for _ in range(80):
        x, y, ox, oy, vx, vy = (a.copy() for a in gb.sensed())
        layout.observe(gb)  # observing twice at a sample changes nothing
        gb.step(none)
        S, W = gb._st.S, gb._st.W
        np.testing.assert_array_equal(S.hx[:n_r], x)
        np.testing.assert_array_equal(S.hy[:n_r], y)
        np.testing.assert_array_equal(S.hx[n_r:], ox)
        np.testing.assert_array_equal(S.hy[n_r:], oy)
        if target_velocity == "measured":
            np.testing.assert_array_equal(W.mvx, vx)
            np.testing.assert_array_equal(W.mvy, vy)
            seen_velocity = True
        else:
            assert vx.shape == (0, 3)
    assert seen_velocity == (target_velocity == "measured")
    t = 80 * DT
    for lane in range(3):
        game = sc.realize(lane)
        game = game.replace(simulation=game.simulation.replace(duration=t, record_every=0))
        alone = mesc.simulate(game, record_every=0, check=False).final_state[0]
        np.testing.assert_array_equal(gb.native_state()[lane], alone)


def test_measured_target_velocity_is_observed():
    """``target_velocity = "measured"`` with velocity noise: a pursuer's evader velocity
    entries are the evader's earth-frame velocity plus ``sigma_v n(seed, evader, k)``."""
    sv = 0.2
    env = me.BatchedParallelEnv(_sensing("measured", velocity_noise=sv), 4, frame_skip=2)
    gb = env.game
    rng = np.random.default_rng(2)
    env.reset(seed=[4, 5, 6, 7])
    for _ in range(20):
        obs, *_ = env.step(_actions(env, rng))
        S, W = gb._st.S, gb._st.W
        k = gb._st.k
        row = gb.n_p
        a = W.P[ROW.axle_offset]
        v = np.array(
            [
                earth_velocity(S.th[row, b], S.q3[row, b], S.q4[row, b], a[b], gb._st.full)
                for b in range(4)
            ]
        )
        n = np.array(
            [normal_pair(W.P[ROW.noise_seed, b], row, k, STREAM_VELOCITY) for b in range(4)]
        )
        vx = (v[:, 0] + sv * n[:, 0])[None]
        vy = (v[:, 1] + sv * n[:, 1])[None]
        exp = _expected(gb, S.x, S.y, S.ox, S.oy, vx, vy)
        for i in range(gb.n_p):
            np.testing.assert_array_equal(obs[f"pursuer_{i}"], exp[:, i])
        true_p, _ = layout.observe(gb, true_state=True)
        assert not np.array_equal(true_p, exp)


def test_a_game_observes_the_same_alone_and_as_a_lane_of_a_batch():
    sc = _sensing("measured", position_noise=0.05, velocity_noise=0.1, bias=0.05,
                  delay=2 * DT, dropout=0.1)  # fmt: skip
    one = me.PursuitVectorEnv(1, sc, learner=0, frame_skip=3)
    many = me.PursuitVectorEnv(4, sc, learner=0, frame_skip=3)
    o1, _ = one.reset(seed=[5])
    o4, _ = many.reset(seed=[2, 5, 7, 9])
    rng = np.random.default_rng(3)
    np.testing.assert_array_equal(o1[0], o4[1])
    for _ in range(40):
        a = rng.uniform(-1.0, 1.0, (4, 2)).astype(np.float32)
        o1, r1, *_ = one.step(a[1:2])
        o4, r4, *_ = many.step(a)
        np.testing.assert_array_equal(o1[0], o4[1])
        assert r1[0] == r4[1]
    true_p, _ = layout.observe(one.game, [0], true_state=True)
    assert not np.array_equal(true_p[0, 0], o1[0])  # the observations are the measured ones


def test_the_evaders_observations_and_the_state_stay_true():
    """Every agent acting: sensing changes no trajectory, so with the same actions the
    evader's observations, the global state and the rewards are those of perfect sensing,
    bit for bit, while the pursuers' observations differ."""
    runs = []
    for sc in (_sensing(), _sensing(position_noise=0.1, bias=0.1, delay=2 * DT, dropout=0.2)):
        env = me.BatchedParallelEnv(sc, 3, frame_skip=2)
        rng = np.random.default_rng(4)
        obs, _ = env.reset(seed=[0, 1, 2])
        seq = [(obs, None, env.state())]
        for _ in range(30):
            obs, rew, *_ = env.step(_actions(env, rng))
            seq.append((obs, rew, env.state()))
        runs.append(seq)
    differ = False
    for (o0, r0, s0), (o1, r1, s1) in zip(*runs, strict=True):
        np.testing.assert_array_equal(o0["evader_0"], o1["evader_0"])
        np.testing.assert_array_equal(s0, s1)
        if r0 is not None:
            for a in r0:
                np.testing.assert_array_equal(r0[a], r1[a])
        differ |= not np.array_equal(o0["pursuer_0"], o1["pursuer_0"])
    assert differ


def test_delayed_observations_are_the_positions_of_d_samples_before():
    """A delay of 4 samples, no noise: at frame_skip 1 a pursuer observes the positions of
    4 samples before (of sample 0 before that); at frame_skip 3 (the sensors run at every
    sample also between the steps) the same observations at every third sample."""
    d = 4
    sc = _sensing(delay=d * DT)
    kw = dict(terminate_on_encircle=False, terminate_on_collision=False)
    fine = me.BatchedParallelEnv(sc, 2, frame_skip=1, max_cycles=300, **kw)
    coarse = me.BatchedParallelEnv(sc, 2, frame_skip=3, max_cycles=100, **kw)
    of, _ = fine.reset(seed=[0, 1])
    oc, _ = coarse.reset(seed=[0, 1])
    gb = fine.game
    history = [(gb._st.S.x.copy(), gb._st.S.y.copy(), gb._st.S.ox.copy(), gb._st.S.oy.copy())]
    rng = np.random.default_rng(5)
    for step in range(30):
        a = _actions(coarse, rng)
        for _ in range(3):
            of, *_ = fine.step(a)
            S = gb._st.S
            history.append((S.x.copy(), S.y.copy(), S.ox.copy(), S.oy.copy()))
            k = len(history) - 1
            exp = _expected(gb, *history[max(k - d, 0)])
            np.testing.assert_array_equal(of["pursuer_1"], exp[:, 1])
        oc, *_ = coarse.step(a)
        for agent in coarse.agents:
            np.testing.assert_array_equal(oc[agent], of[agent], f"{agent} at step {step}")


def test_a_restarted_game_measures_its_start_until_the_delay_has_passed():
    d = 10
    gb = GameBatch(_sensing(delay=d * DT), 2, frame_skip=2)
    gb.reset([0, 1])
    u = np.full((2, gb.n_r, 2), 0.5)
    for _ in range(5):
        gb.step(u)
    gb.reset_lanes([1], [9])
    S = gb._st.S
    start = S.x[:, 1].copy(), S.y[:, 1].copy(), S.ox[:, 1].copy(), S.oy[:, 1].copy()
    for _ in range(d // 2):  # samples 0, 2, ..., d - 2 of the restarted game
        x, y, ox, oy, _, _ = gb.sensed()
        for got, want in zip((x, y, ox, oy), start, strict=True):
            np.testing.assert_array_equal(got[:, 1], want)
        gb.step(u)
    assert not np.array_equal(gb._st.S.x[:, 1], start[0])  # the robots did move


@pytest.mark.parametrize("target_velocity", ["command", "measured"])
@pytest.mark.parametrize("delay", [0, 4])
def test_a_restarted_noisy_game_draws_what_it_draws_alone(delay, target_velocity):
    """Every random imperfection on (position and velocity noise, bias, dropout, torque
    noise, a correlated force), with and without a delay, the evader's command or its
    velocity fed forward: a game restarted in a running block (its lane's clock ``W.k0``)
    ends where the same game run alone by ``simulate`` ends, bit for bit."""
    from mesc.params import ActuationParams, DisturbanceParams

    tpl = _sensing(
        target_velocity,
        position_noise=0.1,
        velocity_noise=0.05,
        bias=0.02,
        dropout=0.1,
        delay=delay * DT,
    ).replace(
        actuation=ActuationParams(torque_noise=0.3),
        disturbance=DisturbanceParams(force_noise=2.0, force_correlation=0.2),
    )
    gb = GameBatch(tpl, 2, learners=[], frame_skip=5)
    gb.reset([0, 1])
    none = np.zeros((2, 0, 2))
    for _ in range(11):
        gb.step(none)
    gb.reset_lanes([1], [6])
    for _ in range(30):
        gb.step(none)
    sc = tpl.realize(6)
    alone = mesc.simulate(
        sc.replace(simulation=sc.simulation.replace(duration=30 * 5 * DT, record_every=0)),
        record_every=0,
        check=False,
    )
    np.testing.assert_array_equal(gb.native_state()[1], alone.final_state[0])
