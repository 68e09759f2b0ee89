"""Imperfect robots (mesc.imperfections): analytic expectations, identities, configuration.

The statistical tests compare estimates with the configured values within confidence
intervals whose false-alarm probability is below 1e-4 each (the noise is a deterministic
function of the seeds, so a test that passes once passes always; a wrong generator or a
wrong scale fails it).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats

import mesc
from mesc import cli
from mesc.controllers import get_controller
from mesc.driver import games_of
from mesc.errors import ParameterError
from mesc.imperfections import (
    N_STREAMS,
    actuate,
    disturb,
    log_positive,
    measure,
    mix64,
    normal_pair,
    normals_of,
    stream_key,
    uniform,
    uniform_of,
    unmeasure,
)
from mesc.params import ROW, ActuationParams, DisturbanceParams, SensingParams
from mesc.scenario_file import dumps, loads, shipped
from mesc.stages import make_block
from mesc.summary import robustness_curves, robustness_figures, summarize
from mesc.sweep import SweepSpec, load_results, run_sweep
from mesc.world import Batch

DATA = Path(__file__).parent / "data"
Z = 4.0  # two-sided normal quantile of the intervals (false alarm 6e-5)


def _peg(duration_steps=300, **tables):
    base = shipped("PEG_random")
    sim = base.simulation.replace(duration=duration_steps * base.simulation.dt, record_every=0)
    return base.replace(simulation=sim, **tables)


def _block(scenarios):
    batch = Batch.from_scenarios(scenarios)
    nz = get_controller(batch.kinds[0]).state_size
    S, W = make_block(games_of(batch), np.arange(batch.size), batch.n_evaders, nz, 1.0, 0.25)
    return batch, S, W


def _std_within_ci(samples, sigma):
    """The sample standard deviation of zero-mean ``samples`` is consistent with ``sigma``
    (chi-square interval) and the mean with zero."""
    e = np.asarray(samples, dtype=float).ravel()
    n = e.size
    assert abs(e.mean()) < Z * sigma / math.sqrt(n), (e.mean(), sigma, n)
    q = (n - 1) * e.var(ddof=1) / sigma**2
    lo, hi = stats.chi2.ppf(3e-5, n - 1), stats.chi2.ppf(1 - 3e-5, n - 1)
    assert lo < q < hi, (math.sqrt(e.var(ddof=1)), sigma, n)


# ---------------------------------------------------------------- the generator


def test_generator_gives_standard_normals_and_uniforms():
    z = np.array([normal_pair(12345, j, k, 0) for j in range(20) for k in range(1000)])
    _std_within_ci(z, 1.0)
    # the two deviates of a pair, and neighbouring samples, are uncorrelated
    n = len(z)
    assert abs(np.corrcoef(z[:, 0], z[:, 1])[0, 1]) < Z / math.sqrt(n)
    assert abs(np.corrcoef(z[:-1, 0], z[1:, 0])[0, 1]) < Z / math.sqrt(n)
    # Gaussian shape: the fraction beyond 2 sigma
    tail = np.mean(np.abs(z) > 2.0)
    p = 2 * stats.norm.sf(2.0)
    assert abs(tail - p) < Z * math.sqrt(p * (1 - p) / z.size)
    u = np.array([uniform(7, j, k, 3) for j in range(10) for k in range(2000)])
    assert 0.0 < u.min() and u.max() < 1.0
    assert stats.kstest(u, "uniform").pvalue > 1e-4
    # a pure function of its key; other keys give other numbers
    assert normal_pair(1, 2, 3, 4) == normal_pair(1, 2, 3, 4)
    assert len({normal_pair(1, 2, 3, s) for s in range(6)} | {normal_pair(2, 2, 3, 4)}) == 7


def test_the_inlined_logarithm_is_within_an_ulp_of_libm():
    rng = np.random.default_rng(0)
    x = np.concatenate(
        [
            rng.uniform(0.0, 1.0, 100_000),
            (np.arange(1, 20_000) + 0.5) * 2.0**-32,  # the Box-Muller inputs near 0
            np.geomspace(1e-300, 1e300, 20_000),
            [1.0, 0.5, 2.0, math.sqrt(2.0), np.nextafter(1.0, 0.0), 2.0**-32 * 0.5],
        ]
    )
    got = np.array([log_positive(v) for v in x])
    ref = np.log(x)
    assert np.all(np.abs(got - ref) <= np.spacing(np.abs(ref))), np.max(
        np.abs(got - ref) / np.spacing(np.abs(ref))
    )
    assert log_positive(1.0) == 0.0


def test_the_stages_keys_give_the_generators_numbers():
    """The stages hash only the sample with the block's stream keys: the same numbers as
    the pure functions of (seed, object, sample, stream)."""
    batch, S, W = _block([_peg().realize(s) for s in (0, 5, 123456789)])
    seeds = W.P[ROW.noise_seed]
    assert W.keys.shape == (N_STREAMS, S.x.shape[0] + S.ox.shape[0], 3)
    for st in range(N_STREAMS):
        for j in (0, 3, 13):
            for ln in range(3):
                key = W.keys[st, j, ln]
                assert key == stream_key(seeds[ln], j, st)
                for k in (0, 1, 999, 2**40):
                    h = np.uint64(mix64(key ^ np.uint64(k)))
                    assert normals_of(h) == normal_pair(seeds[ln], j, k, st)
                    assert uniform_of(h) == uniform(seeds[ln], j, k, st)


# ---------------------------------------------------------------- sensing


def _measure_run(sensing, n_samples, games=8, measured=False, drive=None):
    """Call the sensing stage for ``n_samples`` samples on a block; returns the true and
    measured positions (samples, R + K, 2, lanes) and target velocities (samples, E, 2, lanes)."""
    sc = _peg(sensing=sensing)
    batch, S, W = _block([sc.realize(s) for s in range(games)])
    n_p, n_e = batch.n_pursuers, batch.n_evaders
    x0, y0, ox0, oy0 = S.x.copy(), S.y.copy(), S.ox.copy(), S.oy.copy()
    true, meas, vtrue, vmeas = [], [], [], []
    for k in range(n_samples):
        # a moving world: every sample different (positions and the evaders' commands)
        S.x[:] = x0 + 0.01 * k + (0.0 if drive is None else drive(k))
        S.y[:] = y0 - 0.02 * k
        S.ox[:] = ox0 + 0.005 * k
        S.oy[:] = oy0
        S.ux[n_p:] = 0.3 + 0.001 * k
        S.uy[n_p:] = -0.1 * math.sin(0.01 * k)
        t = np.concatenate([np.stack([S.x, S.y], 1), np.stack([S.ox, S.oy], 1)])
        vt = np.stack([S.ux[n_p:], S.uy[n_p:]], 1).copy()
        fm = measure(S, W, n_p, n_e, k, True, measured)
        m = np.concatenate([np.stack([S.x, S.y], 1), np.stack([S.ox, S.oy], 1)])
        vm = np.stack([W.mvx, W.mvy], 1).copy() if fm == 2 else vt
        unmeasure(S, W)
        # the true state is back, untouched
        back = np.concatenate([np.stack([S.x, S.y], 1), np.stack([S.ox, S.oy], 1)])
        assert np.array_equal(back, t)
        true.append(t)
        meas.append(m)
        vtrue.append(vt)
        vmeas.append(vm)
    return batch, np.array(true), np.array(meas), np.array(vtrue), np.array(vmeas)


def test_position_and_velocity_noise_have_the_configured_std_and_zero_mean():
    sp, sv = 0.2, 0.05
    batch, t, m, vt, vm = _measure_run(SensingParams(position_noise=sp, velocity_noise=sv), 400)
    _std_within_ci(m - t, sp)  # robots and obstacles, both axes
    _std_within_ci(vm - vt, sv)
    # white: no correlation from one sample to the next, nor between the axes
    e = m - t
    n = e[1:].size
    assert abs(np.corrcoef(e[1:].ravel(), e[:-1].ravel())[0, 1]) < Z / math.sqrt(n)
    assert abs(np.corrcoef(e[:, :, 0].ravel(), e[:, :, 1].ravel())[0, 1]) < Z / math.sqrt(n / 2)


def test_bias_is_constant_per_game_and_robot_with_the_configured_std():
    sb = 0.3
    batch, t, m, _, _ = _measure_run(SensingParams(bias=sb), 5, games=64)
    n_r = batch.n_robots
    off = m - t
    # constant in time (up to the rounding of x + b - x at positions of tens of metres)
    assert np.abs(off - off[0]).max() < 1e-12
    assert np.all(off[:, n_r:] == 0.0)  # obstacles have none
    _std_within_ci(off[0, :n_r], sb)


def test_delay_shifts_the_measurements_by_exactly_k_samples():
    dt = shipped("PEG_random").simulation.dt
    d = 7
    batch, t, m, vt, vm = _measure_run(SensingParams(delay=d * dt), 60)
    for k in range(60):
        assert np.array_equal(m[k], t[max(k - d, 0)])
        assert np.array_equal(vm[k], vt[max(k - d, 0)])
    # the measured-velocity feed-forward is delayed the same way
    batch, t, m, vt, vm = _measure_run(SensingParams(delay=3 * dt), 10, measured=True)
    assert np.array_equal(m[9], t[6])


def test_delay_shifts_a_recorded_closed_loop_response_by_exactly_k_samples():
    """Pure pursuit, ``u_i = v_t + k_pp (x_t - x_i)`` (no gradient, no gate): in a recorded
    game with a delay of d samples, each pursuer's recorded command at sample k is the law
    applied to the recorded (true) positions and evader command of sample k - d."""
    dt = shipped("PEG_random").simulation.dt
    base = _peg(200)
    base = base.replace(
        controller=base.controller.replace(kind="pure_pursuit").replace(k_pp=0.02),
        robot=base.robot.replace(speed_limit=20.0),
    )
    n_p = len(base.pursuers)
    for d in (0, 5):
        sc = base.replace(sensing=SensingParams(delay=d * dt)).realize(2)
        res = mesc.simulate(sc, record_every=1)
        pos, cmd = res.state[0, :, :, :2], res.command[0]
        speed = np.linalg.norm(cmd[:, :n_p], axis=2)
        assert speed.max() < sc.robot.speed_limit  # the command limit does not bind
        for k in range(len(res.t)):
            j = max(k - d, 0)
            want = cmd[j, n_p] + 0.02 * (pos[j, n_p] - pos[j, :n_p])
            assert np.array_equal(cmd[k, :n_p], want), (d, k)


def test_dropout_holds_the_last_value_at_the_configured_rate():
    p = 0.3
    batch, t, m, vt, vm = _measure_run(SensingParams(position_noise=0.1, dropout=p), 400)
    n_p, n_r = batch.n_pursuers, batch.n_robots
    same = np.all(m[1:] == m[:-1], axis=2)  # (samples - 1, R + K, lanes): held
    received = ~same
    rate = same.mean()
    n = same.size
    assert abs(rate - p) < Z * math.sqrt(p * (1 - p) / n), rate
    # one dropout event holds a robot's position and its velocity together
    held_v = np.all(vm[1:] == vm[:-1], axis=2)
    assert np.array_equal(held_v, same[:, n_p:n_r])
    assert received.any()


# ---------------------------------------------------------------- actuation, disturbance


def test_torque_noise_std_and_torque_limit_are_exact():
    sn, lim = 0.7, 3.0
    sc = _peg(actuation=ActuationParams(torque_noise=sn))
    _, S, W = _block([sc.realize(s) for s in range(8)])
    noise = []
    for k in range(400):
        S.tr[:] = 1.0
        S.tl[:] = -2.0
        actuate(S, W, k)
        noise.append(np.stack([S.tr - 1.0, S.tl + 2.0]))
    _std_within_ci(noise, sn)
    sc = _peg(actuation=ActuationParams(torque_limit=lim))
    _, S, W = _block([sc.realize(s) for s in range(4)])
    rng = np.random.default_rng(0)
    raw = rng.normal(0.0, 5.0, (2,) + S.tr.shape)
    S.tr[:], S.tl[:] = raw
    actuate(S, W, 0)
    assert np.array_equal(S.tr, np.clip(raw[0], -lim, lim))
    assert np.array_equal(S.tl, np.clip(raw[1], -lim, lim))


def test_torque_and_wheel_speed_limits_are_never_exceeded_in_a_game():
    lim_t, lim_w = 2.0, 12.0
    free = _peg(600)
    capped = free.replace(actuation=ActuationParams(torque_limit=lim_t, wheel_speed_limit=lim_w))
    r0 = mesc.simulate(capped.realize(3).replace(actuation=ActuationParams()), record_every=1)
    r1 = mesc.simulate(capped.realize(3), record_every=1)
    rb = capped.robot

    def wheels(res):
        st = res.state
        v = st[..., 3] * np.cos(st[..., 2]) + st[..., 4] * np.sin(st[..., 2])
        w = st[..., 5]
        return np.abs(np.stack([v + rb.half_width * w, v - rb.half_width * w])) / rb.wheel_radius

    assert np.nanmax(np.abs(r0.torque)) > lim_t and np.nanmax(wheels(r0)) > lim_w  # they bind
    assert np.nanmax(np.abs(r1.torque)) == lim_t
    # the wheel speed rebuilt from the recorded state: the limit up to its rounding
    assert np.nanmax(wheels(r1)) <= lim_w * (1 + 1e-12)
    assert np.nanmax(wheels(r1)) > 0.99 * lim_w


@pytest.mark.parametrize("tau", [0.0, 0.05])
def test_ou_force_has_the_configured_variance_and_correlation_time(tau):
    sigma, n = 2.0, 3000
    sc = _peg(disturbance=DisturbanceParams(force_noise=sigma, force_correlation=tau))
    batch, S, W = _block([sc.realize(s) for s in range(8)])
    dt = sc.simulation.dt
    W.cc[:] = 0.6
    W.sn[:] = 0.8
    f = np.empty((n, 2) + S.fx.shape)
    for k in range(n):
        disturb(S, W, k)
        f[k] = S.fx, S.fy
        # the generalised force S^T F on (v, omega)
        assert np.array_equal(W.fd, S.fx * 0.6 + S.fy * 0.8)
        assert np.array_equal(W.gd, capped_offset(sc) * (S.fy * 0.6 - S.fx * 0.8))
    a = math.exp(-dt / tau) if tau > 0 else 0.0
    series = f.reshape(n, -1)  # one column per robot, axis and lane
    m = series.shape[1]
    n_tot = n * m
    # variance: the sample variance of an AR(1) series has variance 2 s^4 (1 + a^2) / (1 - a^2) / N
    var = series.var()
    se_var = sigma**2 * math.sqrt(2 * (1 + a * a) / (1 - a * a) / n_tot)
    assert abs(var - sigma**2) < Z * se_var, (var, sigma**2)
    assert abs(series.mean()) < Z * sigma * math.sqrt((1 + a) / (1 - a) / n_tot)
    # lag-1 correlation a = exp(-T / tau), standard error sqrt((1 - a^2) / N)
    r1 = np.sum(series[1:] * series[:-1]) / np.sum(series[:-1] ** 2)
    assert abs(r1 - a) < Z * math.sqrt((1 - a * a) / n_tot), (r1, a)
    if tau > 0:
        tau_hat = -dt / math.log(r1)
        assert abs(tau_hat - tau) / tau < 0.05
        r10 = np.sum(series[10:] * series[:-10]) / np.sum(series[:-10] ** 2)
        assert abs(r10 - a**10) < Z * math.sqrt((1 + a**2) / (1 - a**2) / n_tot)


def capped_offset(sc):
    return sc.robot.axle_offset


# ---------------------------------------------------------------- identities


def _reference_outputs():
    out = {}
    kinds = ["modified", "standard", "robust", "true_esc", "pure_pursuit", "apollonius"]
    for kind in kinds:
        base = _peg()
        sc = base.replace(controller=base.controller.replace(kind=kind))
        res = mesc.simulate(Batch.from_scenarios([sc.realize(s) for s in range(5)]), check=False)
        out[f"{kind}_final"] = res.final_state
        out[f"{kind}_minima"] = res.minima
    for name in ["C1", "C2"]:
        base = shipped(name)
        sim = base.simulation.replace(duration=400 * base.simulation.dt, record_every=10)
        ctl = base.controller.replace(target_velocity="measured")
        res = mesc.simulate(base.replace(simulation=sim, controller=ctl), check=False)
        out[f"{name}_state"] = res.state
        out[f"{name}_torque"] = res.torque
    return out


def test_all_off_is_bit_identical_to_the_code_before_the_imperfections():
    """Outputs recorded with the commit before this module existed (b39b3eb, the function
    ``_reference_outputs`` run there, saved with ``np.savez``), for every built-in
    controller kind and both feed-forwards."""
    ref = np.load(DATA / "imperfections_off_b39b3eb.npz")
    now = _reference_outputs()
    assert sorted(ref.files) == sorted(now)
    for key in ref.files:
        assert np.array_equal(ref[key], now[key], equal_nan=True), key


def test_tables_with_defaults_are_the_tables_absent():
    text = dumps(shipped("C1"))
    assert "[sensing]" not in text  # all off: no table written
    with_tables = text + (
        "\n[sensing]\nposition_noise = 0.0\nvelocity_noise = 0.0\nbias = 0.0\ndelay = 0.0\n"
        "dropout = 0.0\n[actuation]\ntorque_limit = inf\nwheel_speed_limit = inf\n"
        "torque_noise = 0.0\n[disturbance]\nforce_noise = 0.0\nforce_correlation = 0.0\n"
    )
    assert loads(with_tables) == loads(text)


def test_off_lanes_of_a_noisy_block_take_the_same_arithmetic():
    """In a block where other lanes have every imperfection, a lane without any gives what
    its game gives alone, bit for bit (the selects of mesc.imperfections)."""
    dt = shipped("PEG_random").simulation.dt
    on = dict(
        sensing=SensingParams(0.05, 0.05, 0.02, 3 * dt, 0.1),
        actuation=ActuationParams(5.0, 20.0, 0.5),
        disturbance=DisturbanceParams(5.0, 0.5),
    )
    off = _peg()
    noisy = off.replace(**on)
    games = [noisy.realize(0), off.realize(1), noisy.realize(2), off.realize(3)]
    mixed = mesc.simulate(Batch.from_scenarios(games), check=False, block=4)
    alone = mesc.simulate(Batch.from_scenarios([off.realize(1), off.realize(3)]), check=False)
    assert np.array_equal(mixed.final_state[[1, 3]], alone.final_state)
    assert not np.array_equal(mixed.final_state[0], off_final(off, 0))


def test_games_with_different_imperfections_share_a_block_exactly():
    """Games with different delays, noise levels and dropout rates in one block (the
    delay's per-lane path) give, bit for bit, what each gives alone (one delay for all)."""
    dt = shipped("PEG_random").simulation.dt
    base = _peg(240)
    variants = [
        base.replace(
            sensing=SensingParams(sp, 0.05, 0.02, d * dt, drop),
            actuation=ActuationParams(tl, 25.0, 0.3),
            disturbance=DisturbanceParams(f, 0.2),
        )
        for sp, d, drop, tl, f in ((0.1, 0, 0.0, 6.0, 3.0), (0.05, 2, 0.2, math.inf, 0.0),
                                   (0.0, 5, 0.1, 4.0, 1.0))
    ]  # fmt: skip
    games = [v.realize(i) for i, v in enumerate(variants)] + [variants[1].realize(7)]
    mixed = mesc.simulate(Batch.from_scenarios(games), check=False, block=4)
    for i, g in enumerate(games):
        alone = mesc.simulate(g, record_every=0, check=False)
        assert np.array_equal(mixed.final_state[i], alone.final_state[0]), i
        assert np.array_equal(mixed.minima[i], alone.minima[0]), i


def off_final(sc, seed):
    return mesc.simulate(sc.realize(seed), record_every=0, check=False).final_state[0]


def _noisy_scenario():
    dt = shipped("PEG_random").simulation.dt
    base = _peg(240)
    return base.replace(
        sensing=SensingParams(0.1, 0.05, 0.05, 2 * dt, 0.2),
        actuation=ActuationParams(6.0, 25.0, 0.3),
        disturbance=DisturbanceParams(3.0, 0.2),
    )


def test_noise_does_not_depend_on_the_block_or_the_order_of_the_games():
    sc = _noisy_scenario()
    games = [sc.realize(s) for s in range(6)]
    a = mesc.simulate(Batch.from_scenarios(games), check=False)
    b = mesc.simulate(Batch.from_scenarios(games), check=False, block=1)
    c = mesc.simulate(Batch.from_scenarios(games[::-1]), check=False, block=4)
    assert np.array_equal(a.final_state, b.final_state)
    assert np.array_equal(a.final_state, c.final_state[::-1])
    assert np.array_equal(a.minima, c.minima[::-1])


def test_noisy_sweep_rows_do_not_depend_on_workers_chunks_or_dask(tmp_path):
    spec = SweepSpec(_noisy_scenario(), count=6, seed=9, chunk_size=6)
    run_sweep(spec, tmp_path / "ref")
    ref = load_results(tmp_path / "ref").reset_index(drop=True)
    assert ref["min_pursuer_pursuer_m"].nunique() == 6
    run_sweep(SweepSpec(_noisy_scenario(), count=6, seed=9, chunk_size=4), tmp_path / "c4")
    pd.testing.assert_frame_equal(load_results(tmp_path / "c4").reset_index(drop=True), ref)
    spec2 = SweepSpec(_noisy_scenario(), count=6, seed=9, chunk_size=2)
    run_sweep(spec2, tmp_path / "w2", workers=2)
    pd.testing.assert_frame_equal(load_results(tmp_path / "w2").reset_index(drop=True), ref)
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, host="127.0.0.1", processes=True, dashboard_address=None
    ) as cluster:
        spec3 = SweepSpec(_noisy_scenario(), count=6, seed=9, chunk_size=3)
        run_sweep(spec3, tmp_path / "dask", scheduler=cluster.scheduler_address)
    pd.testing.assert_frame_equal(load_results(tmp_path / "dask").reset_index(drop=True), ref)


def test_a_deterministic_scenario_with_noise_is_not_identical_games(tmp_path):
    sc = shipped("C1")
    sc = sc.replace(
        simulation=sc.simulation.replace(duration=0.5), sensing=SensingParams(position_noise=0.1)
    )
    spec = SweepSpec(sc, count=3, seed=1, chunk_size=3)
    run_sweep(spec, tmp_path / "s", allow_identical=False)
    df = load_results(tmp_path / "s")
    assert df["final_pe_0_m"].nunique() == 3


# ---------------------------------------------------------------- configuration


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: SensingParams(position_noise=-0.1), "sensing.position_noise"),
        (lambda: SensingParams(dropout=1.5), "sensing.dropout"),
        (lambda: SensingParams(delay=math.inf), "sensing.delay"),
        (lambda: ActuationParams(torque_limit=0.0), "actuation.torque_limit"),
        (lambda: ActuationParams(wheel_speed_limit=-1.0), "actuation.wheel_speed_limit"),
        (lambda: ActuationParams(torque_noise=math.nan), "actuation.torque_noise"),
        (lambda: DisturbanceParams(force_noise=-1.0), "disturbance.force_noise"),
        (lambda: DisturbanceParams(force_correlation=-1.0), "disturbance.force_correlation"),
    ],
)
def test_invalid_values_name_the_field(make, field):
    with pytest.raises(ParameterError, match=f"`{field}`"):
        make()


def test_frozen_with_defaults_off():
    s, a, d = SensingParams(), ActuationParams(), DisturbanceParams()
    assert (s.position_noise, s.velocity_noise, s.bias, s.delay, s.dropout) == (0.0,) * 5
    assert (a.torque_limit, a.wheel_speed_limit, a.torque_noise) == (math.inf, math.inf, 0.0)
    assert (d.force_noise, d.force_correlation) == (0.0, 0.0)
    with pytest.raises(AttributeError):
        s.delay = 1.0  # type: ignore[misc]


def test_validate_errors_exit_2_with_one_line(tmp_path, capsys):
    text = dumps(shipped("C1"))
    cases = [
        ("[sensing]\ndropout = 2.0\n", "`sensing.dropout`", "2.0"),
        ("[sensing]\ndelay = 0.0123\n", "`sensing.delay`", "0.0123"),
        ("[actuation]\ntorque_limit = -3\n", "`actuation.torque_limit`", "-3"),
        ("[disturbance]\nforce_nois = 1.0\n", "`disturbance.force_nois`", "force_noise"),
    ]
    for i, (table, field, value) in enumerate(cases):
        f = tmp_path / f"bad{i}.toml"
        f.write_text(text + "\n" + table)
        assert cli.main(["validate", str(f)]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1, err
        assert str(f) in err and field in err and value in err, err


def test_every_field_is_settable_and_a_grid_axis(tmp_path, capsys):
    argv = ["validate", "C1", "--show"]
    for key, value in [
        ("sensing.position_noise", "0.1"), ("sensing.velocity_noise", "0.2"),
        ("sensing.bias", "0.05"), ("sensing.delay", "0.01"), ("sensing.dropout", "0.1"),
        ("actuation.torque_limit", "4"), ("actuation.wheel_speed_limit", "20"),
        ("actuation.torque_noise", "0.5"), ("disturbance.force_noise", "2"),
        ("disturbance.force_correlation", "0.3"),
    ]:  # fmt: skip
        argv += ["--set", f"{key}={value}"]
    assert cli.main(argv) == 0
    sc = loads(capsys.readouterr().out)
    assert sc.sensing == SensingParams(0.1, 0.2, 0.05, 0.01, 0.1)
    assert sc.actuation == ActuationParams(4.0, 20.0, 0.5)
    assert sc.disturbance == DisturbanceParams(2.0, 0.3)
    assert loads(dumps(sc)) == sc
    base = _peg(100)
    grid = {
        "sensing.position_noise": [0.0, 0.3],
        "actuation.torque_noise": [0.0, 0.5],
        "disturbance.force_noise": [0.0, 4.0],
    }
    spec = SweepSpec(base, count=2, seed=3, chunk_size=8, grid=grid)
    run_sweep(spec, tmp_path / "g")
    df = load_results(tmp_path / "g")
    assert len(df) == 16
    assert set(df["sensing_position_noise"]) == {0.0, 0.3}
    # the all-off point is the plain game; the others differ from it
    plain = mesc.simulate(base.realize(int(df.loc[0, "seed"])), record_every=0, check=False)
    assert df.loc[0, "min_pursuer_pursuer_m"] == plain.minima[0, 0]
    summaries, text = summarize(tmp_path / "g")
    assert "robustness: modified against sensing.position_noise" in text
    curves = json.loads((tmp_path / "g" / "summary" / "robustness.json").read_text())
    assert {c["axis"] for c in curves} == set(grid) and len(curves) == 3 * 4
    for key in grid:
        assert (tmp_path / "g" / "summary" / f"robustness_{key.replace('.', '_')}.png").exists()
    # (the minimum pursuer-pursuer distance of these 0.5 s games may be the one at t = 0)
    assert df.groupby("grid_point")["final_pe_0_m"].first().nunique() == 8


def test_robustness_curves_count_rates_with_wilson_intervals(tmp_path):
    rng = np.random.default_rng(5)
    n = 40
    df = pd.DataFrame(
        {
            "controller_kind": np.repeat(["modified", "robust"], 2 * n),
            "sensing_delay": np.tile(np.repeat([0.0, 0.05], n), 2),
            "collision_free": rng.random(4 * n) < 0.7,
            "encircled": rng.random(4 * n) < 0.4,
        }
    )
    df["time_to_encircle_s"] = np.where(df["encircled"], rng.uniform(10, 90, 4 * n), np.nan)
    grid = {"controller.kind": ["modified", "robust"], "sensing.delay": [0.05, 0.0]}
    curves = robustness_curves(df, grid, "modified")
    assert [(c["axis"], c["kind"]) for c in curves] == [
        ("sensing.delay", "modified"),
        ("sensing.delay", "robust"),
    ]
    for c in curves:
        assert [p["value"] for p in c["points"]] == [0.0, 0.05]
        for p in c["points"]:
            g = df[(df["controller_kind"] == c["kind"]) & (df["sensing_delay"] == p["value"])]
            assert p["games"] == n
            for r in ("collision_free", "encircled"):
                k = int(g[r].sum())
                ci = stats.binomtest(k, n).proportion_ci(method="wilson")
                assert p[r]["count"] == k and p[r]["rate"] == k / n
                assert p[r]["ci95"] == [ci.low, ci.high]
            t = g["time_to_encircle_s"].dropna().to_numpy()
            assert p["time_to_encircle_s"]["q50"] == np.quantile(t, 0.5)
            assert p["time_to_encircle_s"]["q25"] == np.quantile(t, 0.25)
    names = robustness_figures(curves, tmp_path)
    assert names == ["robustness_sensing_delay.png"] and (tmp_path / names[0]).stat().st_size
