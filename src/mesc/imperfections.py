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
function of ``(game seed, object, sample, stream)``, the sample on the game's own clock
(``k - W.k0``: a game restarted in a running block, as the environments do, draws what it
draws alone) (:func:`draw64`, a counter-based
generator: three rounds of the SplitMix64 finaliser), so a game's noise is the same
whatever the batch, the block, the lane, the worker count, the chunk size or the Dask
cluster.  The game seed is ``Scenario.seed`` after :meth:`mesc.world.Scenario.realize` (in a
sweep ``game_seed(sweep seed, game)``), packed as the parameter row ``noise_seed``.
Normal deviates come from the Box-Muller transform of the two 32-bit halves of one draw
(:func:`normal_pair`: two independent standard normals, the x and y axis or the two wheels),
with an inlined logarithm (:func:`log_positive`) and the engine's polynomial ``sincos``
(:mod:`mesc._trig`) instead of libm's calls, so that the loops over the lanes that draw
them vectorise (libm's ``log``/``cos``/``sin`` are calls the compiler cannot vectorise).

**Vectorised stages.**  Every stage is a few passes over the lanes of one row (a robot or
an obstacle), each pass without branches (a lane whose value a pass does not change takes
it through a select), and each pass runs only where some lane of the block needs it (the
block-wide flags ``W.imp``, one per kind of imperfection: :data:`FLAG_POSITION_NOISE`...).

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
from numba.core import types
from numba.extending import intrinsic

from ._jit import jit, kernel, n_lanes
from ._trig import sincos
from .params import ROW
from .robot import earth_velocity

#: Streams of the counter-based generator (one per kind of random number).
STREAM_POSITION = 0
STREAM_VELOCITY = 1
STREAM_BIAS = 2
STREAM_DROPOUT = 3
STREAM_TORQUE = 4
STREAM_FORCE = 5
#: Number of streams.
N_STREAMS = 6

#: Flags of a block (``W.imp``): some lane has a sensing imperfection on positions, on the
#: target velocity, an actuator imperfection, a disturbance (the stages run); then which
#: passes of them some lane needs.
(
    FLAG_POSITION,
    FLAG_VELOCITY,
    FLAG_ACTUATION,
    FLAG_DISTURBANCE,
    FLAG_POSITION_NOISE,
    FLAG_VELOCITY_NOISE,
    FLAG_DELAY,
    FLAG_DROPOUT,
    FLAG_BIAS,
    FLAG_TORQUE_NOISE,
    FLAG_TORQUE_LIMIT,
    FLAG_WHEEL_LIMIT,
) = range(12)
#: Length of ``W.imp``.
N_FLAGS = 12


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
def stream_key(seed, obj, stream):
    """The key of ``(game seed, object, stream)``: the first two rounds of :func:`draw64`,
    the same at every sample (the stages keep them, ``W.keys``, and hash only the sample)."""
    h = mix64(np.uint64(np.int64(seed)))
    return mix64(h ^ ((np.uint64(obj) << np.uint64(8)) | np.uint64(stream)))


@kernel
def draw64(seed, obj, k, stream):
    """64 random bits of ``(game seed, object, sample k, stream)``: a pure function of its
    arguments (a counter-based generator), so independent of how the games are split."""
    return mix64(stream_key(seed, obj, stream) ^ np.uint64(k))


@kernel
def uniform_of(h):
    """A uniform deviate in (0, 1) (53 bits) of the random bits ``h``."""
    return (np.float64(h >> np.uint64(11)) + 0.5) * (2.0**-53)


@kernel
def uniform(seed, obj, k, stream):
    """A uniform deviate in (0, 1) (53 bits) of ``(seed, obj, k, stream)``."""
    return uniform_of(draw64(seed, obj, k, stream))


@intrinsic
def _bits(typingctx, x):
    """The IEEE 754 bits of a float64, as an int64 (a bit cast, no conversion)."""

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.int64))

    return types.int64(types.float64), codegen


@intrinsic
def _from_bits(typingctx, i):
    """The float64 whose IEEE 754 bits are the int64 ``i`` (a bit cast)."""

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.float64))

    return types.float64(types.int64), codegen


@kernel
def log_positive(x):
    """``ln x`` for a positive, finite, normal float ``x``: fdlibm's ``e_log.c`` algorithm
    (``x = 2^e m``, ``sqrt(2)/2 <= m < sqrt(2)``, ``ln m`` by its minimax series in
    ``s = (m - 1)/(m + 1)``; error below 1 ulp), without its branches for special values,
    so that it vectorises.  Maximum relative error against libm 2.2e-16 over (0, 1]
    (``tests/test_imperfections.py``)."""
    b = _bits(x)
    e = (b >> 52) - 1023
    m = _from_bits((b & 0x000FFFFFFFFFFFFF) | 0x3FF0000000000000)  # in [1, 2)
    big = m > 1.4142135623730951
    m = 0.5 * m if big else m
    de = np.float64(e + 1 if big else e)
    f = m - 1.0
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    # fdlibm's Lg1..Lg7
    t1 = w * (
        3.999999999940941908e-01 + w * (2.222219843214978396e-01 + w * 1.531383769920937332e-01)
    )
    t2 = z * (
        6.666666666666735130e-01
        + w
        * (2.857142874366239149e-01 + w * (1.818357216161805012e-01 + w * 1.479819860511658591e-01))
    )
    hfsq = 0.5 * f * f
    # ln 2 split in a part exact in products with e and the rest
    return de * 6.93147180369123816490e-01 - (
        (hfsq - (s * (hfsq + t2 + t1) + de * 1.90821492927058770002e-10)) - f
    )


@kernel
def normal_pair(seed, obj, k, stream):
    """Two independent standard normal deviates of ``(seed, obj, k, stream)``
    (:func:`normals_of` its :func:`draw64`)."""
    return normals_of(draw64(seed, obj, k, stream))


@kernel
def normals_of(h):
    """Two independent standard normal deviates of the random bits ``h``: the Box-Muller
    transform of its two 32-bit halves (|n| < 6.8), branch-free."""
    u1 = (np.float64(h >> np.uint64(32)) + 0.5) * (2.0**-32)
    u2 = np.float64(h & np.uint64(0xFFFFFFFF)) * (2.0**-32)
    r = math.sqrt(-2.0 * log_positive(u1))
    s, c = sincos(2.0 * math.pi * u2)
    return r * c, r * s


# ---------------------------------------------------------------- block set-up


@kernel
def block_flags(P, flags):
    """Set ``flags`` (:data:`N_FLAGS`,) from the parameter columns ``P`` (rows x lanes):
    which kinds of imperfection some lane of the block has (:data:`FLAG_POSITION`...)."""
    for f in range(N_FLAGS):
        flags[f] = False
    for ln in range(P.shape[1]):
        flags[FLAG_DELAY] |= P[ROW.delay_samples, ln] > 0.0
        flags[FLAG_DROPOUT] |= P[ROW.dropout, ln] > 0.0
        flags[FLAG_POSITION_NOISE] |= P[ROW.position_noise, ln] > 0.0
        flags[FLAG_VELOCITY_NOISE] |= P[ROW.velocity_noise, ln] > 0.0
        flags[FLAG_BIAS] |= P[ROW.bias, ln] > 0.0
        flags[FLAG_TORQUE_NOISE] |= P[ROW.torque_noise, ln] > 0.0
        flags[FLAG_TORQUE_LIMIT] |= P[ROW.torque_limit, ln] < math.inf
        flags[FLAG_WHEEL_LIMIT] |= P[ROW.wheel_speed_limit, ln] < math.inf
        flags[FLAG_DISTURBANCE] |= P[ROW.force_noise, ln] > 0.0
    timing = flags[FLAG_DELAY] | flags[FLAG_DROPOUT]
    flags[FLAG_POSITION] = timing | flags[FLAG_POSITION_NOISE] | flags[FLAG_BIAS]
    flags[FLAG_VELOCITY] = timing | flags[FLAG_VELOCITY_NOISE]
    flags[FLAG_ACTUATION] = (
        flags[FLAG_TORQUE_NOISE] | flags[FLAG_TORQUE_LIMIT] | flags[FLAG_WHEEL_LIMIT]
    )


@jit
def stream_keys(P, n_obj):
    """The keys (:func:`stream_key`) of every stream, object and lane of a block:
    (streams, objects, lanes) from the parameter columns ``P`` (objects: the robots, then
    the obstacles)."""
    nl = n_lanes(P)
    keys = np.empty((N_STREAMS, n_obj, nl), dtype=np.uint64)
    for st in range(N_STREAMS):
        for j in range(n_obj):
            for ln in range(nl):
                keys[st, j, ln] = stream_key(P[ROW.noise_seed, ln], j, st)
    return keys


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
def _measure_rows(S, W, X, Y, SX, SY, j0, robots, k, kd_all):
    """Replace the true positions ``X, Y`` (rows x lanes) of objects ``j0, j0 + 1, ...``
    (robots, or obstacles: ``robots`` False, no bias) by their measurement at sample ``k``
    (module docstring), after saving them in ``SX, SY``, in branch-free passes over the
    lanes (vectorised): delayed, plus noise, plus bias, or the held one where the sample
    drops out; the hold updated.  ``kd_all``:
    the delay (samples) of every lane, or -1 where the lanes' delays differ."""
    P = W.P
    imp = W.imp
    nl = n_lanes(X)
    depth = S.bufx.shape[0]
    slot = k % depth
    for r in range(X.shape[0]):
        j = j0 + r
        for ln in range(nl):
            SX[r, ln] = X[r, ln]
            SY[r, ln] = Y[r, ln]
        if imp[FLAG_DELAY]:
            for ln in range(nl):
                S.bufx[slot, j, ln] = SX[r, ln]
                S.bufy[slot, j, ln] = SY[r, ln]
            if kd_all > 0:  # one delay in every lane: a contiguous copy
                src = max(k - kd_all, 0) % depth
                for ln in range(nl):
                    X[r, ln] = S.bufx[src, j, ln]
                    Y[r, ln] = S.bufy[src, j, ln]
            elif kd_all < 0:  # delays differ between the lanes
                for ln in range(nl):
                    kd = np.int64(P[ROW.delay_samples, ln])
                    src = max(k - kd, 0) % depth
                    X[r, ln] = S.bufx[src, j, ln] if kd > 0 else SX[r, ln]
                    Y[r, ln] = S.bufy[src, j, ln] if kd > 0 else SY[r, ln]
        if imp[FLAG_POSITION_NOISE]:
            for ln in range(nl):
                sp = P[ROW.position_noise, ln]
                n1, n2 = normals_of(mix64(W.keys[STREAM_POSITION, j, ln] ^ np.uint64(k - W.k0[ln])))
                # a term or -0.0 added (x + -0.0 is x): see mesc._jit.kept
                X[r, ln] = X[r, ln] + (sp * n1 if sp > 0.0 else -0.0)
                Y[r, ln] = Y[r, ln] + (sp * n2 if sp > 0.0 else -0.0)
        if robots and imp[FLAG_BIAS]:
            for ln in range(nl):
                on = P[ROW.bias, ln] > 0.0
                X[r, ln] = X[r, ln] + (W.bx[j, ln] if on else -0.0)
                Y[r, ln] = Y[r, ln] + (W.by[j, ln] if on else -0.0)
        if imp[FLAG_DROPOUT]:
            for ln in range(nl):
                pd = P[ROW.dropout, ln]
                kg = k - W.k0[ln]
                u = uniform_of(mix64(W.keys[STREAM_DROPOUT, j, ln] ^ np.uint64(kg)))
                drop = (pd > 0.0) & (kg > 0) & (u < pd)
                # both values loaded, then selected: a load in one arm of a conditional
                # expression kept the compiler from vectorising this loop (6.7x slower
                # alone, measured); a select, not kept() (positions may be -0.0)
                hx = S.hx[j, ln]
                hy = S.hy[j, ln]
                x = X[r, ln]
                y = Y[r, ln]
                X[r, ln] = hx if drop else x
                Y[r, ln] = hy if drop else y
        for ln in range(nl):
            S.hx[j, ln] = X[r, ln]
            S.hy[j, ln] = Y[r, ln]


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
    nl = n_lanes(S.x)
    n_r = S.x.shape[0]
    if W.imp[FLAG_POSITION]:
        kd_all = np.int64(W.P[ROW.delay_samples, 0])
        for ln in range(nl):
            kd_all = kd_all if np.int64(W.P[ROW.delay_samples, ln]) == kd_all else -1
        _measure_rows(S, W, S.x, S.y, W.sx, W.sy, 0, True, k, kd_all)
        _measure_rows(S, W, S.ox, S.oy, W.sox, W.soy, n_r, False, k, kd_all)
    if not W.imp[FLAG_VELOCITY]:
        return 1 if measured else 0
    P = W.P
    depth = S.bufvx.shape[0]
    slot = k % depth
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
            W.mvx[e, ln] = vx
            W.mvy[e, ln] = vy
        if W.imp[FLAG_DELAY]:
            for ln in range(nl):
                S.bufvx[slot, e, ln] = W.mvx[e, ln]
                S.bufvy[slot, e, ln] = W.mvy[e, ln]
            for ln in range(nl):
                kd = np.int64(P[ROW.delay_samples, ln])
                # on the game's clock: before t = delay its first sample (a restarted
                # lane's buffer holds the last game's before W.k0; that sample may be
                # the evader's command, which no start state gives)
                src = max(k - kd, W.k0[ln]) % depth
                W.mvx[e, ln] = S.bufvx[src, e, ln] if kd > 0 else S.bufvx[slot, e, ln]
                W.mvy[e, ln] = S.bufvy[src, e, ln] if kd > 0 else S.bufvy[slot, e, ln]
        if W.imp[FLAG_VELOCITY_NOISE]:
            for ln in range(nl):
                sv = P[ROW.velocity_noise, ln]
                n1, n2 = normals_of(
                    mix64(W.keys[STREAM_VELOCITY, row, ln] ^ np.uint64(k - W.k0[ln]))
                )
                W.mvx[e, ln] = W.mvx[e, ln] + (sv * n1 if sv > 0.0 else -0.0)
                W.mvy[e, ln] = W.mvy[e, ln] + (sv * n2 if sv > 0.0 else -0.0)
        if W.imp[FLAG_DROPOUT]:
            # the same event as the robot's position (one dropout covers both)
            for ln in range(nl):
                pd = P[ROW.dropout, ln]
                kg = k - W.k0[ln]
                u = uniform_of(mix64(W.keys[STREAM_DROPOUT, row, ln] ^ np.uint64(kg)))
                drop = (pd > 0.0) & (kg > 0) & (u < pd)
                W.mvx[e, ln] = S.hvx[e, ln] if drop else W.mvx[e, ln]
                W.mvy[e, ln] = S.hvy[e, ln] if drop else W.mvy[e, ln]
        for ln in range(nl):
            S.hvx[e, ln] = W.mvx[e, ln]
            S.hvy[e, ln] = W.mvy[e, ln]
    return 2


@kernel
def unmeasure(S, W):
    """Undo :func:`measure`: the true positions back into ``S`` (the plant, the metrics)."""
    if not W.imp[FLAG_POSITION]:
        return
    for r in range(S.x.shape[0]):
        for ln in range(n_lanes(S.x)):
            S.x[r, ln] = W.sx[r, ln]
            S.y[r, ln] = W.sy[r, ln]
    for o in range(S.ox.shape[0]):
        for ln in range(n_lanes(S.ox)):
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
    nl = n_lanes(S.x)
    for r in range(S.x.shape[0]):
        if W.imp[FLAG_TORQUE_NOISE]:
            for ln in range(nl):
                sn = P[ROW.torque_noise, ln]
                n1, n2 = normals_of(mix64(W.keys[STREAM_TORQUE, r, ln] ^ np.uint64(k - W.k0[ln])))
                # a term or -0.0 added (x + -0.0 is x): see mesc._jit.kept
                S.tr[r, ln] = S.tr[r, ln] + (sn * n1 if sn > 0.0 else -0.0)
                S.tl[r, ln] = S.tl[r, ln] + (sn * n2 if sn > 0.0 else -0.0)
        if W.imp[FLAG_TORQUE_LIMIT]:
            for ln in range(nl):
                lim = P[ROW.torque_limit, ln]
                S.tr[r, ln] = saturate(S.tr[r, ln], lim)
                S.tl[r, ln] = saturate(S.tl[r, ln], lim)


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
    the autopilot stage; zero in the lanes without a force)."""
    if not W.imp[FLAG_DISTURBANCE]:
        return
    P = W.P
    for r in range(S.x.shape[0]):
        # two passes, the force then its projection, each over few arrays: compiled
        # alone, the one pass over ten arrays did not vectorise (3x slower); inlined in
        # the driver both forms measured the same (docs/robustness.md, Cost)
        for ln in range(n_lanes(S.x)):
            sig = P[ROW.force_noise, ln]
            on = sig > 0.0
            kg = k - W.k0[ln]
            n1, n2 = normals_of(mix64(W.keys[STREAM_FORCE, r, ln] ^ np.uint64(kg)))
            decay = P[ROW.force_decay, ln]
            gain = P[ROW.force_gain, ln]
            fx = ou_step(S.fx[r, ln], n1, kg, sig, decay, gain)
            fy = ou_step(S.fy[r, ln], n2, kg, sig, decay, gain)
            S.fx[r, ln] = fx if on else 0.0
            S.fy[r, ln] = fy if on else 0.0
        for ln in range(n_lanes(S.x)):
            fx = S.fx[r, ln]
            fy = S.fy[r, ln]
            c = W.cc[r, ln]
            s = W.sn[r, ln]
            W.fd[r, ln] = fx * c + fy * s
            W.gd[r, ln] = P[ROW.axle_offset, ln] * (fy * c - fx * s)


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
    if not W.imp[FLAG_WHEEL_LIMIT]:
        return
    P = W.P
    # both models computed and selected (a test of ``full`` in the loop keeps it scalar)
    for r in range(S.x.shape[0]):
        for ln in range(n_lanes(S.x)):
            lim = P[ROW.wheel_speed_limit, ln]
            s, c = sincos(W.n2[r, ln])
            n3 = W.n3[r, ln]
            n4 = W.n4[r, ln]
            n5 = W.n5[r, ln]
            v = n3 * c + n4 * s if full else n3
            w = n5 if full else n4
            rad = P[ROW.wheel_radius, ln]
            pr, pl = wheel_speeds(v, w, P[ROW.inv_wheel_radius, ln], P[ROW.half_width, ln])
            over = (abs(pr) > lim) | (abs(pl) > lim)  # never where lim is inf
            pr = saturate(pr, lim)
            pl = saturate(pl, lim)
            v = 0.5 * rad * (pr + pl)
            w = 0.5 * rad * (pr - pl) * P[ROW.inv_half_width, ln]
            a = P[ROW.axle_offset, ln]
            W.n3[r, ln] = (v * c - a * w * s if full else v) if over else n3
            W.n4[r, ln] = (v * s + a * w * c if full else w) if over else n4
            W.n5[r, ln] = w if (over and full) else n5
