"""Imperfect robots: sensing noise, delay, dropout, actuator limits and disturbances.

The paper's game assumes perfect, instantaneous knowledge of every position and velocity and
ideal actuators.  The scenario tables ``[sensing]``, ``[actuation]`` and ``[disturbance]``
(:class:`mesc.params.SensingParams`, :class:`mesc.params.ActuationParams`,
:class:`mesc.params.DisturbanceParams`) add what it leaves out, each as a stage of the one
driver (:mod:`mesc.driver`), written once:

=============  ===============================================  =========================
stage          what it does                                     where in Fig. 4
=============  ===============================================  =========================
measure        what the pursuers' controller sees: positions    before the controller
               (robots, obstacles) and the target velocity,     (then undone: the plant
               delayed, biased, noisy, with dropouts            and the metrics keep the
                                                                true state)
actuate        torque noise, then saturation of each wheel      after the autopilot
disturb        Ornstein-Uhlenbeck force on every robot          before the plant
limit_wheels   the wheels' true speed limit on the new state    after the plant
=============  ===============================================  =========================

Defaults are all off, and then every stage returns at once (a block-wide flag): the
arithmetic is exactly today's.  In a block where some lane has an imperfection and another
has none, the second lane takes the same values through selects (``x if off else x + n``),
so lane ``l`` still gives, bit for bit, what its game gives alone.

**Randomness independent of how the work is split.**  Every random number is a pure
function of ``(game seed, object, sample, stream)`` (:func:`draw64`, a counter-based
generator: three rounds of the SplitMix64 finaliser), so a game's noise is the same
whatever the batch, the block, the lane, the worker count, the chunk size or the Dask
cluster.  The game seed is ``Scenario.seed`` after :meth:`mesc.world.Scenario.realize` (in a
sweep ``game_seed(sweep seed, game)``), packed as the parameter row ``noise_seed``.
Normal deviates come from the Box-Muller transform of the two 32-bit halves of one draw
(:func:`normal_pair`: two independent standard normals, the x and y axis or the two wheels).

**The measurement model** (docs/robustness.md).  Every robot's and obstacle's position is
measured once per sample and the measurement is shared by every pursuer's controller (a
common positioning system): ``x_meas(k) = x(k - d) + b + sigma_p n(k)``, with the delay
``d = sensing.delay / T`` samples (before ``t = d T`` the measurement of ``t = 0``), the
per-game bias ``b`` of each robot (drawn once, standard deviation ``sensing.bias`` per
axis; obstacles have none) and white noise ``n``.  With probability ``sensing.dropout`` a
robot's or obstacle's measurement is missing at a sample (from the second sample on) and
the last one received is held; one dropout event covers the position and velocity of a
robot.  The target velocity of eq. (29) (the feed-forward ``x_t-dot``: the evader's command
or its measured velocity, ``controller.target_velocity``) is measured the same way with
``sensing.velocity_noise``, no bias.  The controllers' own position enters through the same
measurement; the autopilot (eq. 12-20) and the plant use the true state (odometry), and so
do the online metrics, the allocation and the evaders' strategies.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import kernel
from .params import ROW
from .robot import earth_velocity

#: Streams of the counter-based generator (one per kind of random number).
STREAM_POSITION = 0
STREAM_VELOCITY = 1
STREAM_BIAS = 2
STREAM_DROPOUT = 3
STREAM_TORQUE = 4
STREAM_FORCE = 5

#: Flags of a block (``W.imp``): some lane has a sensing imperfection on positions, on the
#: target velocity, an actuator imperfection, a disturbance.
FLAG_POSITION, FLAG_VELOCITY, FLAG_ACTUATION, FLAG_DISTURBANCE = range(4)


# ---------------------------------------------------------------- counter-based generator


@kernel
def mix64(z):
    """The SplitMix64 finaliser (Steele, Lea and Flood 2014): a bijection of 64-bit words
    whose outputs for neighbouring inputs are statistically independent."""
    z = z + np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@kernel
def draw64(seed, obj, k, stream):
    """64 random bits of ``(game seed, object, sample k, stream)``: a pure function of its
    arguments (a counter-based generator), so independent of how the games are split."""
    h = mix64(np.uint64(np.int64(seed)))
    h = mix64(h ^ ((np.uint64(obj) << np.uint64(8)) | np.uint64(stream)))
    return mix64(h ^ np.uint64(k))


@kernel
def uniform(seed, obj, k, stream):
    """A uniform deviate in (0, 1) (53 bits) of ``(seed, obj, k, stream)``."""
    return (np.float64(draw64(seed, obj, k, stream) >> np.uint64(11)) + 0.5) * (2.0**-53)


@kernel
def normal_pair(seed, obj, k, stream):
    """Two independent standard normal deviates of ``(seed, obj, k, stream)``: the
    Box-Muller transform of the two 32-bit halves of one draw (|n| < 6.8)."""
    h = draw64(seed, obj, k, stream)
    u1 = (np.float64(h >> np.uint64(32)) + 0.5) * (2.0**-32)
    u2 = np.float64(h & np.uint64(0xFFFFFFFF)) * (2.0**-32)
    r = math.sqrt(-2.0 * math.log(u1))
    a = 2.0 * math.pi * u2
    return r * math.cos(a), r * math.sin(a)


# ---------------------------------------------------------------- block set-up


@kernel
def block_flags(P, flags):
    """Set ``flags`` (4,) from the parameter columns ``P`` (rows x lanes): which kinds of
    imperfection some lane of the block has (:data:`FLAG_POSITION`...)."""
    for f in range(4):
        flags[f] = False
    for ln in range(P.shape[1]):
        timing = (P[ROW.delay_samples, ln] > 0.0) | (P[ROW.dropout, ln] > 0.0)
        flags[FLAG_POSITION] |= timing | (P[ROW.position_noise, ln] > 0.0) | (P[ROW.bias, ln] > 0.0)
        flags[FLAG_VELOCITY] |= timing | (P[ROW.velocity_noise, ln] > 0.0)
        flags[FLAG_ACTUATION] |= (
            (P[ROW.torque_noise, ln] > 0.0)
            | (P[ROW.torque_limit, ln] < math.inf)
            | (P[ROW.wheel_speed_limit, ln] < math.inf)
        )
        flags[FLAG_DISTURBANCE] |= P[ROW.force_noise, ln] > 0.0


@kernel
def delay_depth(P):
    """Samples the measurement buffers keep: the longest delay of the block, plus one."""
    d = 0.0
    for ln in range(P.shape[1]):
        d = max(d, P[ROW.delay_samples, ln])
    return int(d) + 1


@kernel
def draw_bias(P, bx, by):
    """Each robot's position bias of the games of a block (R, nl), drawn once per game:
    ``sensing.bias`` times a standard normal per axis (stream ``STREAM_BIAS``, sample 0)."""
    for r in range(bx.shape[0]):
        for ln in range(bx.shape[1]):
            sb = P[ROW.bias, ln]
            n1, n2 = normal_pair(P[ROW.noise_seed, ln], r, 0, STREAM_BIAS)
            bx[r, ln] = sb * n1 if sb > 0.0 else 0.0
            by[r, ln] = sb * n2 if sb > 0.0 else 0.0


# ---------------------------------------------------------------- stages


@kernel
def _measure_one(S, W, j, ln, k, slot, depth, x, y):
    """The measurement of object ``j`` (robots, then obstacles) in lane ``ln`` at sample
    ``k`` whose true position ``(x, y)`` was just stored in ``slot``; updates the hold."""
    P = W.P
    n_r = S.x.shape[0]
    kd = np.int64(P[ROW.delay_samples, ln])
    src = max(k - kd, 0) % depth
    mx = S.bufx[src, j, ln] if kd > 0 else x
    my = S.bufy[src, j, ln] if kd > 0 else y
    seed = P[ROW.noise_seed, ln]
    sp = P[ROW.position_noise, ln]
    if sp > 0.0:
        n1, n2 = normal_pair(seed, j, k, STREAM_POSITION)
        mx = mx + sp * n1
        my = my + sp * n2
    if j < n_r and P[ROW.bias, ln] > 0.0:
        mx = mx + W.bx[j, ln]
        my = my + W.by[j, ln]
    pd = P[ROW.dropout, ln]
    if pd > 0.0 and k > 0:
        if uniform(seed, j, k, STREAM_DROPOUT) < pd:
            mx = S.hx[j, ln]
            my = S.hy[j, ln]
    S.hx[j, ln] = mx
    S.hy[j, ln] = my
    return mx, my


@kernel
def measure(S, W, n_p, n_e, k, full, measured):
    """The sensing stage: what the pursuers' controller sees at sample ``k``.

    Positions (flag :data:`FLAG_POSITION`): the true ones of every robot and obstacle are
    stored in the delay buffer and saved in ``W.sx, W.sy, W.sox, W.soy``; ``S.x, S.y,
    S.ox, S.oy`` then hold the measurements (module docstring) until :func:`unmeasure`.
    The target velocity (flag :data:`FLAG_VELOCITY`): each evader's feed-forward (its
    command, or its earth-frame velocity when ``measured``), measured into ``W.mvx,
    W.mvy`` (E, nl).  Returns the feed-forward mode the controller is called with: 2 (read
    the measured velocity, :func:`mesc.stages.target_feedforward`) when the velocity is
    measured, else ``measured`` (1: the evader's velocity, 0: its command).
    """
    nl = S.x.shape[1]
    n_r = S.x.shape[0]
    n_o = S.ox.shape[0]
    depth = S.bufx.shape[0]
    slot = k % depth
    if W.imp[FLAG_POSITION]:
        for r in range(n_r):
            for ln in range(nl):
                x = S.x[r, ln]
                y = S.y[r, ln]
                W.sx[r, ln] = x
                W.sy[r, ln] = y
                S.bufx[slot, r, ln] = x
                S.bufy[slot, r, ln] = y
                S.x[r, ln], S.y[r, ln] = _measure_one(S, W, r, ln, k, slot, depth, x, y)
        for o in range(n_o):
            j = n_r + o
            for ln in range(nl):
                x = S.ox[o, ln]
                y = S.oy[o, ln]
                W.sox[o, ln] = x
                W.soy[o, ln] = y
                S.bufx[slot, j, ln] = x
                S.bufy[slot, j, ln] = y
                S.ox[o, ln], S.oy[o, ln] = _measure_one(S, W, j, ln, k, slot, depth, x, y)
    if not W.imp[FLAG_VELOCITY]:
        return 1 if measured else 0
    P = W.P
    for e in range(n_e):
        row = n_p + e
        for ln in range(nl):
            if measured:
                vx, vy = earth_velocity(
                    S.th[row, ln], S.q3[row, ln], S.q4[row, ln], P[ROW.axle_offset, ln], full
                )
            else:
                vx = S.ux[row, ln]
                vy = S.uy[row, ln]
            S.bufvx[slot, e, ln] = vx
            S.bufvy[slot, e, ln] = vy
            kd = np.int64(P[ROW.delay_samples, ln])
            src = max(k - kd, 0) % depth
            mx = S.bufvx[src, e, ln] if kd > 0 else vx
            my = S.bufvy[src, e, ln] if kd > 0 else vy
            seed = P[ROW.noise_seed, ln]
            sv = P[ROW.velocity_noise, ln]
            if sv > 0.0:
                n1, n2 = normal_pair(seed, row, k, STREAM_VELOCITY)
                mx = mx + sv * n1
                my = my + sv * n2
            pd = P[ROW.dropout, ln]
            if pd > 0.0 and k > 0:
                if uniform(seed, row, k, STREAM_DROPOUT) < pd:
                    mx = S.hvx[e, ln]
                    my = S.hvy[e, ln]
            S.hvx[e, ln] = mx
            S.hvy[e, ln] = my
            W.mvx[e, ln] = mx
            W.mvy[e, ln] = my
    return 2


@kernel
def unmeasure(S, W):
    """Undo :func:`measure`: the true positions back into ``S`` (the plant, the metrics)."""
    if not W.imp[FLAG_POSITION]:
        return
    for r in range(S.x.shape[0]):
        for ln in range(S.x.shape[1]):
            S.x[r, ln] = W.sx[r, ln]
            S.y[r, ln] = W.sy[r, ln]
    for o in range(S.ox.shape[0]):
        for ln in range(S.ox.shape[1]):
            S.ox[o, ln] = W.sox[o, ln]
            S.oy[o, ln] = W.soy[o, ln]


@kernel
def saturate(value, limit):
    """``value`` clipped to ``[-limit, limit]`` (NaN stays NaN: the blow-up check sees it)."""
    return limit if value > limit else (-limit if value < -limit else value)


@kernel
def actuate(S, W, k):
    """The actuators at sample ``k``: each wheel's torque plus white noise
    (``actuation.torque_noise`` N m, stream ``STREAM_TORQUE``), then saturated at
    ``actuation.torque_limit``; ``S.tr, S.tl`` become the torques applied (and recorded)."""
    if not W.imp[FLAG_ACTUATION]:
        return
    P = W.P
    for r in range(S.x.shape[0]):
        for ln in range(S.x.shape[1]):
            tr = S.tr[r, ln]
            tl = S.tl[r, ln]
            sn = P[ROW.torque_noise, ln]
            if sn > 0.0:
                n1, n2 = normal_pair(P[ROW.noise_seed, ln], r, k, STREAM_TORQUE)
                tr = tr + sn * n1
                tl = tl + sn * n2
            lim = P[ROW.torque_limit, ln]
            S.tr[r, ln] = saturate(tr, lim)
            S.tl[r, ln] = saturate(tl, lim)


@kernel
def ou_step(f_prev, n, k, sigma, decay, gain):
    """One sample of the Ornstein-Uhlenbeck force: ``f_k = a f_{k-1} + sigma sqrt(1 - a^2)
    n_k`` with ``a = exp(-T / tau)`` (``decay``; ``gain = sigma sqrt(1 - a^2)``), the exact
    discretisation of ``df = -f/tau dt + sigma sqrt(2/tau) dW``; ``f_0 = sigma n_0`` (the
    stationary law).  Variance ``sigma^2`` at every sample, correlation ``a^|lag|``."""
    return sigma * n if k == 0 else decay * f_prev + gain * n


@kernel
def disturb(S, W, k):
    """The random force on every robot over the sample from ``k`` (earth frame, held over
    the sample, ``S.fx, S.fy``: :func:`ou_step`), as the generalised force it exerts on the
    reduced coordinates ``(v, omega)`` of eq. (3)-(5): ``S^T F = (F_x cos th + F_y sin th,
    a (F_y cos th - F_x sin th))`` into ``W.fd, W.gd`` (the heading's cosine and sine from
    the autopilot stage)."""
    if not W.imp[FLAG_DISTURBANCE]:
        return
    P = W.P
    for r in range(S.x.shape[0]):
        for ln in range(S.x.shape[1]):
            sig = P[ROW.force_noise, ln]
            if sig > 0.0:
                n1, n2 = normal_pair(P[ROW.noise_seed, ln], r, k, STREAM_FORCE)
                decay = P[ROW.force_decay, ln]
                gain = P[ROW.force_gain, ln]
                fx = ou_step(S.fx[r, ln], n1, k, sig, decay, gain)
                fy = ou_step(S.fy[r, ln], n2, k, sig, decay, gain)
                S.fx[r, ln] = fx
                S.fy[r, ln] = fy
                c = W.cc[r, ln]
                s = W.sn[r, ln]
                W.fd[r, ln] = fx * c + fy * s
                W.gd[r, ln] = P[ROW.axle_offset, ln] * (fy * c - fx * s)
            else:
                W.fd[r, ln] = 0.0
                W.gd[r, ln] = 0.0


@kernel
def wheel_speeds(v, w, inv_r, half_w):
    """Wheel angular speeds ``(phi_R, phi_L) = ((v + L omega) / R_a, (v - L omega) / R_a)``
    (rad/s), the inverse of eq. (3)'s ``v = R_a (phi_R + phi_L)/2``, ``omega = R_a (phi_R -
    phi_L) / (2 L)``."""
    return (v + half_w * w) * inv_r, (v - half_w * w) * inv_r


@kernel
def limit_wheels(S, W, full):
    """The wheels' true speed limit (``actuation.wheel_speed_limit`` rad/s) on the state at
    the end of the sample (``W.n0..n5``): a wheel faster than its motor allows is set to
    the limit (each wheel on its own), and the velocities are rebuilt from the wheels
    (eq. 3 and 6-8; the full model's earth velocities on the constraint)."""
    if not W.imp[FLAG_ACTUATION]:
        return
    P = W.P
    for r in range(S.x.shape[0]):
        for ln in range(S.x.shape[1]):
            lim = P[ROW.wheel_speed_limit, ln]
            if lim < math.inf:
                if full:
                    c = math.cos(W.n2[r, ln])
                    s = math.sin(W.n2[r, ln])
                    v = W.n3[r, ln] * c + W.n4[r, ln] * s
                    w = W.n5[r, ln]
                else:
                    c = 1.0
                    s = 0.0
                    v = W.n3[r, ln]
                    w = W.n4[r, ln]
                rad = P[ROW.wheel_radius, ln]
                hw = P[ROW.half_width, ln]
                pr, pl = wheel_speeds(v, w, P[ROW.inv_wheel_radius, ln], hw)
                if abs(pr) > lim or abs(pl) > lim:
                    pr = saturate(pr, lim)
                    pl = saturate(pl, lim)
                    v = 0.5 * rad * (pr + pl)
                    w = 0.5 * rad * (pr - pl) * P[ROW.inv_half_width, ln]
                    if full:
                        a = P[ROW.axle_offset, ln]
                        W.n3[r, ln] = v * c - a * w * s
                        W.n4[r, ln] = v * s + a * w * c
                        W.n5[r, ln] = w
                    else:
                        W.n3[r, ln] = v
                        W.n4[r, ln] = w
