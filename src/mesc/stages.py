"""The stages of the closed loop (the paper's Fig. 4), each written once, on a block of games.

A *block* is ``nl`` games ("lanes") advanced together.  Every array of a block has the lane
as its innermost axis and every stage loops over the lanes innermost, so the compiler
vectorises the arithmetic; a single game is a block of one.  The contract, as scipy's for a
vectorised ``fun``: **lane ``l`` of a block gives, bit for bit, what the same game gives
alone** (no stage mixes lanes, except to skip work that every lane would skip; tested).

One sample ``t_k = k T`` of :func:`mesc.driver` runs, in this order:

=============  ===========================================  ============================
stage          what it does                                 function
=============  ===========================================  ============================
allocate       pursuer groups (rule ``balanced``)           :func:`allocate`
move           obstacles along their motions                :func:`move_obstacles`
sense          distances, sensing masks (d_range, r_obs)    :func:`sense`
metrics        online minima, contacts, encirclement        :func:`update_metrics`
evaders        evader commands (schedule or strategy)       :func:`evader_commands`
measure        what the controller sees (imperfect sensing) :func:`mesc.imperfections.measure`
controller     pursuer commands (the registered kind)       ``ControllerKind.stage``
unmeasure      the true positions back                      :func:`mesc.imperfections.unmeasure`
limit          speed limit on every command                 :func:`limit_commands`
autopilot      torques, eq. (12)-(20) and (9)               :func:`autopilot`
actuate        torque noise and saturation                  :func:`mesc.imperfections.actuate`
record         trajectory samples (when asked)              :func:`record`
disturb        random force on every robot                  :func:`mesc.imperfections.disturb`
plant          RK4 (or Euler) over ``[t_k, t_k + T]``       :func:`integrate`
wheel limit    the wheels' true speed limit                 :func:`mesc.imperfections.limit_wheels`
check          blow-up test, commit                         :func:`check_commit`
=============  ===========================================  ============================

The imperfection stages (:mod:`mesc.imperfections`) return at once where no game of the
block has an imperfection of their kind.

The first four form the *observation* of a sample (:func:`mesc.driver` runs them at t = 0
and after every step); the rest advance it.  Block data:

* :class:`BlockState` -- what persists from sample to sample (robot states, held commands,
  groups, motion counters, controller state ``z``, online metrics);
* :class:`BlockWork` -- what a block holds fixed (its parameters ``P`` (rows
  :data:`mesc.params.ROW` x lanes), the kind's parameters ``KP``, obstacle radii,
  encirclement bands) and the scratch the stages share (the sensed distances, which the
  metrics and the controllers both read).

Shapes: ``R`` robots (``P`` pursuers, then ``E`` evaders), ``K`` obstacles, ``M = E + K``
movers (evaders, then obstacles: they move through the same motion registry,
:mod:`mesc.evaders`).  Units SI; distances compared squared where no root is needed.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from ._jit import jit, kept, kernel, n_lanes
from ._trig import sincos
from .allocation import allocate_balanced, workspace
from .autopilot import autopilot_torque_cs
from .imperfections import (
    FLAG_BIAS,
    FLAG_DISTURBANCE,
    N_FLAGS,
    block_flags,
    delay_depth,
    draw_bias,
    stream_keys,
)
from .integrate import SERIES_LIMIT, euler_step, rk4_step_cs, rk4_step_series
from .params import ROW
from .robot import earth_velocity, wheel_force

#: Columns of the online minima and contact times: pursuer-pursuer, -evader, -obstacle.
MIN_PP, MIN_PE, MIN_PO = 0, 1, 2

#: The games a batch runs, game-major (from :class:`mesc.world.Batch`; see there).
Games = namedtuple(
    "Games",
    [
        "state",  # (B, R, 6) native states at t = 0
        "target",  # (B, P) int, evader index each pursuer chases at t = 0
        "params",  # (B, N_ROWS) packed parameters (mesc.params.ROW)
        "kparams",  # (B, NK) the controller kind's own parameters
        "mkind",  # (B, M) int, motion strategy id of each mover (0: schedule)
        "mpar",  # (B, M, 3) strategy parameters
        "mwps",  # (B, M, W, 2) waypoints (m)
        "mwps_n",  # (B, M) int, waypoints in use
        "sched_t",  # (B, M, S) schedule segment start times (s)
        "sched_v",  # (B, M, S, 2) schedule segment velocities (m/s)
        "sched_n",  # (B, M) int, segments in use
        "obs_pos",  # (B, K, 2) obstacle centres at t = 0 (m)
        "obs_r",  # (B, K) obstacle radii (m)
    ],
)

#: What persists in a block from sample to sample (lane-major, lane last).
BlockState = namedtuple(
    "BlockState",
    [
        "x", "y", "th", "q3", "q4", "q5",  # (R, nl) native state, see mesc.robot
        "ux", "uy",  # (R, nl) velocity commands held over the sample (m/s)
        "tr", "tl",  # (R, nl) wheel torques (N m)
        "grp",  # (P, nl) int, evader index each pursuer chases
        "seg",  # (M, nl) int, current schedule segment of each mover
        "wpi",  # (M, nl) int, current waypoint of each mover
        "ox", "oy",  # (K, nl) obstacle centres now (m)
        "opx", "opy",  # (K, nl) obstacle centres at the start of the segment (m)
        "oux", "ouy",  # (K, nl) obstacle velocity held over the sample (strategies)
        "z",  # (P, NZ, nl) controller state (kinds with memory)
        "mins", "mins_t", "contact_t",  # (3, nl) squared minima, their times, contacts
        "last_out",  # (nl,) last sample time outside the encirclement tolerances
        "last_out_e",  # (E, nl) the same per evader
        "active",  # (nl,) bool, the game has not blown up
        "fail_robot", "fail_t", "t_end",  # (nl,) blow-up robot, its time, last good time
        "next_alloc",  # (nl,) time of the next balanced allocation
        "k",  # (2,) int, the sample the block is at, and its live lanes
        "fail_cause",  # (nl,) int, why the lane stopped: 0 no, 1 blow-up, 2 bad command
        # imperfections (mesc.imperfections), at the end
        "bufx", "bufy",  # (D, R + K, nl) true positions of the last D samples (ring)
        "hx", "hy",  # (R + K, nl) the last position measurement received
        "bufvx", "bufvy",  # (D, E, nl) true target velocities of the last D samples
        "hvx", "hvy",  # (E, nl) the last target-velocity measurement received
        "fx", "fy",  # (R, nl) the random force on each robot (N, earth frame)
    ],
)  # fmt: skip

#: What a block holds fixed, and the scratch its stages share.
BlockWork = namedtuple(
    "BlockWork",
    [
        "idx",  # (nl,) int, game index of each lane
        "P",  # (N_ROWS, nl) parameters
        "KP",  # (NK, nl) the controller kind's parameters
        "orad", "reach2",  # (K, nl) obstacle radii, squared contact distances
        "c_po",  # (nl,) the largest of reach2 over the obstacles
        "enc",  # (4, nl) squared encirclement bands (encircle_bands)
        "moving",  # (1,) bool, some obstacle moves
        "cc", "sn",  # (R, nl) cos, sin of the heading
        "n0", "n1", "n2", "n3", "n4", "n5", "big",  # (R, nl) next state, largest rotation
        "dpp", "dppd",  # (P, P, nl) squared / plain pursuer-pursuer distances (i < j)
        "pseen",  # (P, P) bool, the pair is within sensing range in some lane
        "dpe",  # (P, E, nl) squared pursuer-evader distances
        "dpe_own", "dpe_ownd",  # (P, nl) squared / plain distance to the own target
        "mk",  # (P, nl) int, bit o set when obstacle o is within r_obs (o < 63)
        "nearo",  # (P, nl) squared distance to the nearest obstacle
        "gx", "gy",  # (P, nl) scratch of the controller stage
        "acc",  # (3, nl) scratch of the metrics stage
        "ok", "oke",  # (nl,) bool scratch
        "mem",  # (nl,) int scratch
        "near",  # (nl,) scratch
        "fb",  # (nl,) int, first robot that failed the check
        "pos2", "grp1",  # (R, 2), (P,) scratch of the allocation
        "alloc",  # mesc.allocation.AllocWork, the assignment's scratch
        # imperfections (mesc.imperfections), at the end
        "imp",  # (N_FLAGS,) bool, some lane has imperfections of each kind (FLAG_*)
        "bx", "by",  # (R, nl) each robot's position bias
        "sx", "sy", "sox", "soy",  # (R, nl), (K, nl) true positions while measured ones rule
        "mvx", "mvy",  # (E, nl) the measured target velocities
        "fd", "gd",  # (R, nl) generalised force of the disturbance (N, N m); plus the wheels'
        # after integrate
        "keys",  # (streams, R + K, nl) uint64, the random streams' keys (stream_keys)
        "k0",  # (nl,) int, the block's sample at which each lane's game started
    ],
)  # fmt: skip

#: Trajectory recording of a batch (game-major; zero-length time axis when not recorded).
Record = namedtuple("Record", ["every", "state", "command", "torque", "group", "obstacles"])


@kernel
def encircle_bands(delta_it, delta_ij, tol_pe, tol_pp):
    """Squared bands of the encirclement test (docs/interpretation.md section 8).

    Returns ``(pe_lo2, pe_hi2, pp_lo2, pp_hi2)``: a pursuer's squared distance to its
    evader within ``[max(delta_it - tol_pe, 0), delta_it + tol_pe]`` squared, and to its
    nearest fellow pursuer within the same band around ``delta_ij`` with ``tol_pp`` (m^2).
    """
    pe_lo = max(delta_it - tol_pe, 0.0)
    pe_hi = delta_it + tol_pe
    pp_lo = max(delta_ij - tol_pp, 0.0)
    pp_hi = delta_ij + tol_pp
    return pe_lo * pe_lo, pe_hi * pe_hi, pp_lo * pp_lo, pp_hi * pp_hi


@kernel
def encircle_time(last_out, t, dt):
    """Time to encircle (s) seen at sample ``t``: the sample after the last one outside the
    tolerances (``last_out``, -1 if none), NaN if ``t`` itself was outside."""
    if last_out >= t:
        return math.nan
    return last_out + dt if last_out >= 0.0 else 0.0


@kernel
def state_ok(s0, s1, s2, s3, s4, s5, full, div2, divw2):
    """A native state is finite, with speed and turn rate within the divergence bounds
    (squared, ``div2``, ``divw2``).  NaN fails every comparison, so NaN gives False."""
    if full:
        sp2 = s3 * s3 + s4 * s4
        w2 = s5 * s5
    else:
        sp2 = s3 * s3
        w2 = s4 * s4
    return (sp2 <= div2) & (w2 <= divw2) & math.isfinite(s0 + s1 + s2)


@kernel
def clip_speed(vx, vy, speed_limit):
    """Scale a velocity command down to ``speed_limit`` (m/s), keeping its direction.

    The command limit (``robot.speed_limit``), the stability measure of
    docs/interpretation.md (``inf`` disables it); applied to every command handed to an
    autopilot (:func:`limit_commands`).
    """
    sp2 = vx * vx + vy * vy
    # scaled by 1.0 below the limit (the same bits), not left as they are: a command
    # written back unchanged vectorises with masked stores (mesc._jit.kept)
    scale = speed_limit / math.sqrt(sp2) if sp2 > speed_limit * speed_limit else 1.0
    return vx * scale, vy * scale


# ---------------------------------------------------------------- block construction


@kernel
def obstacle_still(G, b, m):
    """Whether motion ``m`` of game ``b`` of ``G`` stays put: a schedule whose every segment
    has zero velocity (a strategy's object is taken to move)."""
    still = G.mkind[b, m] == 0
    for s in range(G.sched_n[b, m]):
        still &= (G.sched_v[b, m, s, 0] == 0.0) & (G.sched_v[b, m, s, 1] == 0.0)
    return still


@jit
def obstacles_move(G, n_e):
    """Whether some obstacle of some game of ``G`` moves (:func:`obstacle_still`)."""
    for b in range(G.obs_pos.shape[0]):
        for o in range(G.obs_pos.shape[1]):
            if not obstacle_still(G, b, n_e + o):
                return True
    return False


@jit
def make_block(G, idx, n_e, nz, tol_pe, tol_pp):
    """The block of the games ``idx`` (nl,) of ``G`` (:data:`Games`) at t = 0, before the
    first observation: ``(BlockState, BlockWork)``."""
    nl = idx.shape[0]
    n_r = G.state.shape[1]
    n_p = n_r - n_e
    n_o = G.obs_pos.shape[1]
    n_m = n_e + n_o
    n_q = G.params.shape[1]
    n_k = G.kparams.shape[1]
    x = np.empty((n_r, nl))
    y = np.empty((n_r, nl))
    th = np.empty((n_r, nl))
    q3 = np.empty((n_r, nl))
    q4 = np.empty((n_r, nl))
    q5 = np.empty((n_r, nl))
    for r in range(n_r):
        for ln in range(nl):
            b = idx[ln]
            x[r, ln] = G.state[b, r, 0]
            y[r, ln] = G.state[b, r, 1]
            th[r, ln] = G.state[b, r, 2]
            q3[r, ln] = G.state[b, r, 3]
            q4[r, ln] = G.state[b, r, 4]
            q5[r, ln] = G.state[b, r, 5]
    grp = np.empty((n_p, nl), dtype=np.int64)
    for i in range(n_p):
        for ln in range(nl):
            grp[i, ln] = G.target[idx[ln], i]
    P = np.empty((n_q, nl))
    for q in range(n_q):
        for ln in range(nl):
            P[q, ln] = G.params[idx[ln], q]
    KP = np.empty((n_k, nl))
    for q in range(n_k):
        for ln in range(nl):
            KP[q, ln] = G.kparams[idx[ln], q]
    ox = np.empty((n_o, nl))
    oy = np.empty((n_o, nl))
    orad = np.empty((n_o, nl))
    reach2 = np.empty((n_o, nl))
    c_po = np.full(nl, -math.inf)
    moving = np.zeros(1, dtype=np.bool_)
    for o in range(n_o):
        for ln in range(nl):
            b = idx[ln]
            ox[o, ln] = G.obs_pos[b, o, 0]
            oy[o, ln] = G.obs_pos[b, o, 1]
            orad[o, ln] = G.obs_r[b, o]
            body = P[ROW.body_radius, ln]
            reach = orad[o, ln] + body
            reach2[o, ln] = reach * reach
            c_po[ln] = max(c_po[ln], reach2[o, ln])
            moving[0] |= not obstacle_still(G, b, n_e + o)
    imp = np.zeros(N_FLAGS, dtype=np.bool_)
    block_flags(P, imp)
    depth = delay_depth(P)
    bx = np.zeros((n_r, nl))
    by = np.zeros((n_r, nl))
    if imp[FLAG_BIAS]:
        draw_bias(P, bx, by)
    enc = np.empty((4, nl))
    for ln in range(nl):
        enc[0, ln], enc[1, ln], enc[2, ln], enc[3, ln] = encircle_bands(
            P[ROW.delta_it, ln], P[ROW.delta_ij, ln], tol_pe, tol_pp
        )
    S = BlockState(
        x, y, th, q3, q4, q5,
        np.zeros((n_r, nl)), np.zeros((n_r, nl)), np.zeros((n_r, nl)), np.zeros((n_r, nl)),
        grp, np.zeros((n_m, nl), dtype=np.int64), np.zeros((n_m, nl), dtype=np.int64),
        ox, oy, ox.copy(), oy.copy(), np.zeros((n_o, nl)), np.zeros((n_o, nl)),
        np.zeros((n_p, max(nz, 1), nl)),
        np.full((3, nl), np.inf), np.full((3, nl), np.nan), np.full((3, nl), np.nan),
        np.full(nl, -1.0), np.full((n_e, nl), -1.0), np.ones(nl, dtype=np.bool_),
        np.full(nl, -1, dtype=np.int64), np.full(nl, np.nan), np.zeros(nl), np.zeros(nl),
        np.array([0, nl], dtype=np.int64), np.zeros(nl, dtype=np.int64),
        np.zeros((depth, n_r + n_o, nl)), np.zeros((depth, n_r + n_o, nl)),
        np.zeros((n_r + n_o, nl)), np.zeros((n_r + n_o, nl)),
        np.zeros((depth, n_e, nl)), np.zeros((depth, n_e, nl)),
        np.zeros((n_e, nl)), np.zeros((n_e, nl)), np.zeros((n_r, nl)), np.zeros((n_r, nl)),
    )  # fmt: skip
    # every array a loop writes is an allocation of its own: rows of one array written in
    # the same loop look possibly overlapping to the compiler, which then does not vectorise
    W = BlockWork(
        idx.copy(), P, KP, orad, reach2, c_po, enc, moving,
        np.empty((n_r, nl)), np.empty((n_r, nl)),
        np.empty((n_r, nl)), np.empty((n_r, nl)), np.empty((n_r, nl)), np.empty((n_r, nl)),
        np.empty((n_r, nl)), np.empty((n_r, nl)), np.empty((n_r, nl)),
        np.zeros((n_p, n_p, nl)), np.zeros((n_p, n_p, nl)), np.zeros((n_p, n_p), dtype=np.bool_),
        np.zeros((n_p, n_e, nl)), np.zeros((n_p, nl)), np.zeros((n_p, nl)),
        np.zeros((n_p, nl), dtype=np.int64), np.full((n_p, nl), np.inf),
        np.zeros((n_p, nl)), np.zeros((n_p, nl)), np.empty((3, nl)),
        np.empty(nl, dtype=np.bool_), np.empty(nl, dtype=np.bool_), np.empty(nl, dtype=np.int64),
        np.empty(nl), np.empty(nl, dtype=np.int64), np.empty((n_r, 2)), np.empty(n_p, dtype=np.int64),
        workspace(n_p, n_e),
        imp, bx, by, np.zeros((n_r, nl)), np.zeros((n_r, nl)), np.zeros((n_o, nl)),
        np.zeros((n_o, nl)), np.zeros((n_e, nl)), np.zeros((n_e, nl)), np.zeros((n_r, nl)),
        np.zeros((n_r, nl)), stream_keys(P, n_r + n_o), np.zeros(nl, dtype=np.int64),
    )  # fmt: skip
    return S, W


@jit
def store_block(S, W, n_e, final, mins, mins_t, contact_t, status, fail_robot, fail_t,
                encircle_t, encircle_te, group_final):  # fmt: skip
    """Write a block's results into the batch outputs (game-major, rows ``W.idx``)."""
    nl = W.idx.shape[0]
    n_r = S.x.shape[0]
    n_p = S.grp.shape[0]
    dt = W.P[ROW.dt, 0]
    t_last = S.k[0] * dt
    for ln in range(nl):
        b = W.idx[ln]
        te = t_last if S.active[ln] else S.t_end[ln]
        encircle_t[b] = encircle_time(S.last_out[ln], te, dt)
        for e in range(n_e):
            encircle_te[b, e] = encircle_time(S.last_out_e[e, ln], te, dt)
        for q in range(3):
            mins[b, q] = S.mins[q, ln]
            mins_t[b, q] = S.mins_t[q, ln]
            contact_t[b, q] = S.contact_t[q, ln]
        status[b] = 0 if S.active[ln] else S.fail_cause[ln]
        fail_robot[b] = S.fail_robot[ln]
        fail_t[b] = S.fail_t[ln]
        for r in range(n_r):
            final[b, r, 0] = S.x[r, ln]
            final[b, r, 1] = S.y[r, ln]
            final[b, r, 2] = S.th[r, ln]
            final[b, r, 3] = S.q3[r, ln]
            final[b, r, 4] = S.q4[r, ln]
            final[b, r, 5] = S.q5[r, ln]
        for i in range(n_p):
            group_final[b, i] = S.grp[i, ln]


# ---------------------------------------------------------------- observation stages


@kernel
def allocate(S, W, n_p, n_e, t):
    """Balanced allocation (:mod:`mesc.allocation`) in the lanes whose rule asks for it now."""
    nl = n_lanes(S.x)
    n_r = S.x.shape[0]
    for ln in range(nl):
        if W.P[ROW.alloc_balanced, ln] > 0.5 and t >= S.next_alloc[ln] - 1e-9 * W.P[ROW.dt, ln]:
            for r in range(n_r):
                W.pos2[r, 0] = S.x[r, ln]
                W.pos2[r, 1] = S.y[r, ln]
            allocate_balanced(W.pos2, n_p, n_e, W.grp1, W.alloc)
            for i in range(n_p):
                S.grp[i, ln] = W.grp1[i]
            S.next_alloc[ln] += W.P[ROW.alloc_period, ln]


@kernel
def move_obstacles(S, W, G, MOTION, n_p, n_e, k, t):
    """Obstacle centres at ``t = k T`` along their motions.

    A schedule is integrated in closed form, ``c = c_seg + v_seg (t - t_seg)`` (a constant
    velocity: ``c_0 + v t``); a strategy's velocity (:mod:`mesc.evaders`) is held over each
    sample like a robot's command.  Static obstacles are placed once.
    """
    if not W.moving[0] and k > 0:
        return
    nl = n_lanes(S.x)
    n_o = S.ox.shape[0]
    dt = W.P[ROW.dt, 0]
    for o in range(n_o):
        m = n_e + o
        for ln in range(nl):
            b = W.idx[ln]
            if G.mkind[b, m] == 0:
                s = S.seg[m, ln]
                while s + 1 < G.sched_n[b, m] and G.sched_t[b, m, s + 1] <= t + 1e-9 * dt:
                    span = G.sched_t[b, m, s + 1] - G.sched_t[b, m, s]
                    S.opx[o, ln] += G.sched_v[b, m, s, 0] * span
                    S.opy[o, ln] += G.sched_v[b, m, s, 1] * span
                    s += 1
                S.seg[m, ln] = s
                t0 = G.sched_t[b, m, s]
                S.ox[o, ln] = S.opx[o, ln] + G.sched_v[b, m, s, 0] * (t - t0)
                S.oy[o, ln] = S.opy[o, ln] + G.sched_v[b, m, s, 1] * (t - t0)
            else:
                if k > 0:
                    S.ox[o, ln] += dt * S.oux[o, ln]
                    S.oy[o, ln] += dt * S.ouy[o, ln]
                s = S.seg[m, ln]
                while s + 1 < G.sched_n[b, m] and G.sched_t[b, m, s + 1] <= t + 1e-9 * dt:
                    s += 1
                S.seg[m, ln] = s
                vx, vy, S.wpi[m, ln] = MOTION(
                    G.mkind[b, m], G.mpar[b, m], G.mwps[b, m], G.mwps_n[b, m], S.wpi[m, ln],
                    S.ox[o, ln], S.oy[o, ln], S.x, S.y, n_p, ln,
                    G.sched_v[b, m, s, 0], G.sched_v[b, m, s, 1],
                )  # fmt: skip
                S.oux[o, ln] = vx
                S.ouy[o, ln] = vy


@kernel
def sense(S, W, n_p, n_e):
    """What the pursuers sense at this sample, shared by the metrics and the controllers.

    Squared and plain pursuer-pursuer distances, whether a pair is within the pair-sensing
    range (``d_range``; ``r_obs`` too for pursuers of other groups) in any lane, squared
    pursuer-evader distances (all, and to the own target), the nearest obstacle and the
    bit mask of the obstacles within ``r_obs``.
    """
    nl = n_lanes(S.x)
    n_o = S.ox.shape[0]
    P = W.P
    for i in range(n_p):
        for j in range(i + 1, n_p):
            seen = False
            for ln in range(nl):
                dx = S.x[i, ln] - S.x[j, ln]
                dy = S.y[i, ln] - S.y[j, ln]
                d2 = dx * dx + dy * dy
                W.dpp[i, j, ln] = d2
                W.dppd[i, j, ln] = math.sqrt(d2)
                gate = (
                    P[ROW.d_range2, ln] if n_e == 1 else max(P[ROW.d_range2, ln], P[ROW.r_obs2, ln])
                )
                seen |= d2 < gate
            W.pseen[i, j] = seen
        for e in range(n_e):
            row = n_p + e
            for ln in range(nl):
                dx = S.x[i, ln] - S.x[row, ln]
                dy = S.y[i, ln] - S.y[row, ln]
                W.dpe[i, e, ln] = dx * dx + dy * dy
        for ln in range(nl):
            d2 = W.dpe[i, 0, ln] if n_e == 1 else W.dpe[i, S.grp[i, ln], ln]
            W.dpe_own[i, ln] = d2
            W.dpe_ownd[i, ln] = math.sqrt(d2)
            W.mk[i, ln] = 0
            W.nearo[i, ln] = math.inf
        if nl >= 8:  # obstacle by obstacle, the lanes' loop innermost (it vectorises)
            for o in range(n_o):
                for ln in range(nl):
                    W.nearo[i, ln], W.mk[i, ln] = _near_obstacle(
                        S.x[i, ln] - S.ox[o, ln], S.y[i, ln] - S.oy[o, ln], P[ROW.r_obs2, ln],
                        kept(W.nearo[i, ln]), W.mk[i, ln], o,
                    )  # fmt: skip
        else:  # a narrow block (a single game): the obstacles innermost, in registers
            for ln in range(nl):
                near = math.inf
                mk = np.int64(0)
                for o in range(n_o):
                    near, mk = _near_obstacle(
                        S.x[i, ln] - S.ox[o, ln], S.y[i, ln] - S.oy[o, ln], P[ROW.r_obs2, ln],
                        near, mk, o,
                    )  # fmt: skip
                W.nearo[i, ln] = near
                W.mk[i, ln] = mk


@kernel
def _near_obstacle(dx, dy, r_obs2, near, mk, o):
    """The nearest obstacle so far (squared distance ``near``) and the bit mask ``mk`` of
    those within ``r_obs`` (squared ``r_obs2``), with obstacle ``o`` at ``(dx, dy)`` from
    the pursuer (m); the same bits in either loop order of :func:`sense`."""
    d2 = dx * dx + dy * dy
    # (with more than 63 obstacles the mask is not read; min keeps the shift defined)
    bit = np.int64(1) << min(o, 63)
    return min(near, d2), mk | (bit if d2 < r_obs2 else 0)


@kernel
def update_metrics(S, W, n_p, n_e, t):
    """Online minima, first contacts and the encirclement test of this sample.

    A contact needs no test per pair: before a category's first contact every earlier
    sample was clear, so this sample has one exactly when the running minimum falls below
    the contact distance (for obstacles of unequal radii, below the largest, and then the
    lane's pairs are checked one by one).  Encirclement: every pursuer of an evader's
    group within tolerance of ``delta_it`` from it and its nearest fellow of the group
    within tolerance of ``delta_ij``; the game is encircled when every evader that is
    chased is (docs/interpretation.md section 8).
    """
    nl = n_lanes(S.x)
    n_o = S.ox.shape[0]
    acc = W.acc
    for ln in range(nl):
        acc[0, ln] = S.mins[0, ln]
        acc[1, ln] = S.mins[1, ln]
        acc[2, ln] = S.mins[2, ln]
    # (kept(): the unchanged values stored unconditionally, see mesc._jit.kept)
    for i in range(n_p):
        for j in range(i + 1, n_p):
            for ln in range(nl):
                acc[0, ln] = min(kept(acc[0, ln]), W.dpp[i, j, ln])
        for e in range(n_e):
            for ln in range(nl):
                acc[1, ln] = min(kept(acc[1, ln]), W.dpe[i, e, ln])
        for ln in range(nl):
            acc[2, ln] = min(kept(acc[2, ln]), W.nearo[i, ln])
    rescan = False
    for ln in range(nl):  # branch-free, so that it vectorises
        act = S.active[ln]
        a_pp = acc[0, ln]
        a_pe = acc[1, ln]
        a_po = acc[2, ln]
        new_pp = act & (a_pp < S.mins[0, ln])
        new_pe = act & (a_pe < S.mins[1, ln])
        new_po = act & (a_po < S.mins[2, ln])
        S.mins_t[0, ln] = t if new_pp else kept(S.mins_t[0, ln])
        S.mins_t[1, ln] = t if new_pe else kept(S.mins_t[1, ln])
        S.mins_t[2, ln] = t if new_po else kept(S.mins_t[2, ln])
        S.mins[0, ln] = a_pp if new_pp else kept(S.mins[0, ln])
        S.mins[1, ln] = a_pe if new_pe else kept(S.mins[1, ln])
        S.mins[2, ln] = a_po if new_po else kept(S.mins[2, ln])
        c2 = W.P[ROW.contact2, ln]
        hit_pp = act & (a_pp < c2) & math.isnan(S.contact_t[0, ln])
        hit_pe = act & (a_pe < c2) & math.isnan(S.contact_t[1, ln])
        S.contact_t[0, ln] = t if hit_pp else kept(S.contact_t[0, ln])
        S.contact_t[1, ln] = t if hit_pe else kept(S.contact_t[1, ln])
        rescan |= act & (a_po < W.c_po[ln]) & math.isnan(S.contact_t[2, ln])
    if rescan:
        for ln in range(nl):
            if S.active[ln] and acc[2, ln] < W.c_po[ln] and math.isnan(S.contact_t[2, ln]):
                hit = False
                for i in range(n_p):
                    for o in range(n_o):
                        dx = S.x[i, ln] - S.ox[o, ln]
                        dy = S.y[i, ln] - S.oy[o, ln]
                        hit |= dx * dx + dy * dy < W.reach2[o, ln]
                if hit:
                    S.contact_t[2, ln] = t
    # encirclement, group by group
    for ln in range(nl):
        W.ok[ln] = n_p > 0
    for e in range(n_e):
        for ln in range(nl):
            W.oke[ln] = True
            W.mem[ln] = 0
        for i in range(n_p):
            for ln in range(nl):
                W.near[ln] = math.inf
            for j in range(n_p):
                if j == i:
                    continue
                lo, hi = min(i, j), max(i, j)
                for ln in range(nl):
                    fellow = (n_e == 1) or (S.grp[j, ln] == S.grp[i, ln])
                    near = kept(W.near[ln])
                    W.near[ln] = min(near, W.dpp[lo, hi, ln]) if fellow else near
            for ln in range(nl):
                member = (n_e == 1) or (S.grp[i, ln] == e)
                d2 = W.dpe[i, e, ln]
                near = W.near[ln]
                bad = (d2 < W.enc[0, ln]) | (d2 > W.enc[1, ln])
                bad |= (near < math.inf) & ((near < W.enc[2, ln]) | (near > W.enc[3, ln]))
                W.oke[ln] &= ~(member & bad)
                W.mem[ln] += 1 if member else 0
        for ln in range(nl):
            chased = W.mem[ln] > 0
            enc_e = chased & W.oke[ln]
            S.last_out_e[e, ln] = t if S.active[ln] & ~enc_e else kept(S.last_out_e[e, ln])
            W.ok[ln] &= ~(chased & ~W.oke[ln])
    for ln in range(nl):
        S.last_out[ln] = t if S.active[ln] & ~W.ok[ln] else kept(S.last_out[ln])


# ---------------------------------------------------------------- command stages


@kernel
def evader_commands(S, W, G, MOTION, n_p, n_e, t):
    """Every evader's command at ``t``: its schedule, or its strategy (:mod:`mesc.evaders`,
    dispatched by ``MOTION``), before the speed limit.

    Returns the time (s) until which these commands stay what they are: the earliest start
    of a next schedule segment over the block's evaders and lanes (``inf`` when none
    follows), or ``-inf`` when some evader follows a strategy (recomputed at every sample).
    Until then a sample with ``t + 1e-9 T`` below it gives the same commands, bit for bit.
    """
    nl = n_lanes(S.x)
    dt = W.P[ROW.dt, 0]
    until = math.inf
    for e in range(n_e):
        row = n_p + e
        for ln in range(nl):
            b = W.idx[ln]
            s = S.seg[e, ln]
            while s + 1 < G.sched_n[b, e] and G.sched_t[b, e, s + 1] <= t + 1e-9 * dt:
                s += 1
            S.seg[e, ln] = s
            vx = G.sched_v[b, e, s, 0]
            vy = G.sched_v[b, e, s, 1]
            if s + 1 < G.sched_n[b, e]:
                until = min(until, G.sched_t[b, e, s + 1])
            if G.mkind[b, e] != 0:  # a strategy; the paper's schedule needs no call
                until = -math.inf
                vx, vy, S.wpi[e, ln] = MOTION(
                    G.mkind[b, e], G.mpar[b, e], G.mwps[b, e], G.mwps_n[b, e], S.wpi[e, ln],
                    S.x[row, ln], S.y[row, ln], S.x, S.y, n_p, ln, vx, vy,
                )  # fmt: skip
            S.ux[row, ln] = vx
            S.uy[row, ln] = vy
    return until


@kernel
def target_feedforward(S, W, i, ln, measured, full, n_e=2):
    """``x_t-dot`` of eq. (29) for pursuer ``i`` in lane ``ln``: its target's held command
    (``target_velocity = "command"``) or its current earth-frame velocity (``"measured"``);
    with ``measured == 2`` the sensing stage's measurement of either
    (:func:`mesc.imperfections.measure`).  ``n_e``: the number of evaders, when known (one:
    the target row is fixed)."""
    n_p = S.grp.shape[0]
    if measured == 2:
        e = 0 if n_e == 1 else S.grp[i, ln]
        return W.mvx[e, ln], W.mvy[e, ln]
    ti = n_p if n_e == 1 else n_p + S.grp[i, ln]
    if measured:
        return earth_velocity(
            S.th[ti, ln], S.q3[ti, ln], S.q4[ti, ln], W.P[ROW.axle_offset, ln], full
        )
    return S.ux[ti, ln], S.uy[ti, ln]


@kernel
def limit_commands(S, W, r0, r1):
    """The speed limit on the commands of robots ``r0..r1-1`` (:func:`mesc.esc.clip_speed`)."""
    nl = n_lanes(S.x)
    for r in range(r0, r1):
        over = False
        for ln in range(nl):
            vmax = W.P[ROW.speed_limit, ln]
            over |= S.ux[r, ln] * S.ux[r, ln] + S.uy[r, ln] * S.uy[r, ln] > vmax * vmax
        if over:  # the limit binds in some lane: its square root and division
            for ln in range(nl):
                S.ux[r, ln], S.uy[r, ln] = clip_speed(
                    S.ux[r, ln], S.uy[r, ln], W.P[ROW.speed_limit, ln]
                )


# ---------------------------------------------------------------- advancing stages


@kernel
def autopilot(S, W, full):
    """Every robot's autopilot torques for its held command, eq. (12)-(20) and (9)
    (:func:`mesc.autopilot.autopilot_torque_cs`), and the generalised force of eq. (5)."""
    n_r, nl = S.x.shape[0], n_lanes(S.x)
    P = W.P
    for r in range(n_r):
        for ln in range(nl):
            s_, c_ = sincos(S.th[r, ln])
            W.cc[r, ln] = c_
            W.sn[r, ln] = s_
            if full:  # eq. (3) inverted: v = xdot cos th + ydot sin th
                v = S.q3[r, ln] * c_ + S.q4[r, ln] * s_
                w = S.q5[r, ln]
            else:
                v = S.q3[r, ln]
                w = S.q4[r, ln]
            tr, tl = autopilot_torque_cs(
                S.x[r, ln], S.y[r, ln], c_, s_, v, w, S.ux[r, ln], S.uy[r, ln],
                P[ROW.k1, ln], P[ROW.k2, ln], P[ROW.k3, ln], P[ROW.k4, ln], P[ROW.k_way, ln],
                P[ROW.dt, ln], P[ROW.turn_rate_limit, ln], P[ROW.mass, ln],
                P[ROW.axle_offset, ln], P[ROW.inertia, ln], P[ROW.wheel_radius, ln],
                P[ROW.inv_half_width, ln],
            )  # fmt: skip
            # four outputs: a loop that writes more arrays does not vectorise (the compiler
            # gives up on the run-time checks that they do not overlap)
            S.tr[r, ln] = tr
            S.tl[r, ln] = tl


@kernel
def record(S, W, rec, k):
    """Store sample ``k`` of every lane (state, command, torque, groups, obstacles).

    Every row of the recording is written here or by :func:`record_rest` (the arrays are
    allocated unfilled): a lane whose game has failed records NaN and group -1.  Obstacles
    are recorded at every sample where ``rec.obstacles`` has the time axis of the states
    (some obstacle moves), else once, at ``k = 0`` (:func:`mesc.driver.run`).
    """
    if rec.every <= 0 or k % rec.every != 0:
        return
    kk = k // rec.every
    n_r, nl = S.x.shape[0], n_lanes(S.x)
    n_p = S.grp.shape[0]
    timed = obstacles_timed(rec)
    for ln in range(nl):
        b = W.idx[ln]
        if not S.active[ln]:
            record_gap(rec, b, kk, timed)
            continue
        for r in range(n_r):
            rec.state[b, kk, r, 0] = S.x[r, ln]
            rec.state[b, kk, r, 1] = S.y[r, ln]
            rec.state[b, kk, r, 2] = S.th[r, ln]
            rec.state[b, kk, r, 3] = S.q3[r, ln]
            rec.state[b, kk, r, 4] = S.q4[r, ln]
            rec.state[b, kk, r, 5] = S.q5[r, ln]
            rec.command[b, kk, r, 0] = S.ux[r, ln]
            rec.command[b, kk, r, 1] = S.uy[r, ln]
            rec.torque[b, kk, r, 0] = S.tr[r, ln]
            rec.torque[b, kk, r, 1] = S.tl[r, ln]
        for i in range(n_p):
            rec.group[b, kk, i] = S.grp[i, ln]
        if timed or kk == 0:
            for o in range(S.ox.shape[0]):
                rec.obstacles[b, kk, o, 0] = S.ox[o, ln]
                rec.obstacles[b, kk, o, 1] = S.oy[o, ln]


@kernel
def obstacles_timed(rec):
    """Whether ``rec`` records the obstacles at every sample (some obstacle moves), not
    once (:func:`mesc.driver.run`)."""
    return rec.obstacles.shape[1] == rec.state.shape[1]


@kernel
def record_gap(rec, b, kk, timed):
    """Row ``kk`` of game ``b`` of the recording as a failed game's: NaN, group -1 (and the
    obstacles NaN where they are recorded at every sample)."""
    for r in range(rec.state.shape[2]):
        for c in range(6):
            rec.state[b, kk, r, c] = np.nan
        for c in range(2):
            rec.command[b, kk, r, c] = np.nan
            rec.torque[b, kk, r, c] = np.nan
    for i in range(rec.group.shape[2]):
        rec.group[b, kk, i] = -1
    if timed:
        for o in range(rec.obstacles.shape[2]):
            for c in range(2):
                rec.obstacles[b, kk, o, c] = np.nan


@jit
def record_rest(S, W, rec):
    """The rows of the recording after the block's last sample ``S.k[0]``, where every lane
    failed before the end: as a failed game's (:func:`record_gap`)."""
    # a function of its own, not a kernel: inlined into the prange loop of
    # mesc.driver._drive (numba 0.68), its stores were lost (tests/test_engine.py)
    if rec.every <= 0:
        return
    timed = obstacles_timed(rec)
    for kk in range((S.k[0] + rec.every - 1) // rec.every, rec.state.shape[1]):
        for ln in range(n_lanes(S.x)):
            record_gap(rec, W.idx[ln], kk, timed)


@kernel
def _rk4_series_lane(S, W, r, ln, f, g, dt, full):
    """Robot ``r`` of lane ``ln`` over one sample with the generalised forces ``f, g`` held
    (:func:`mesc.integrate.rk4_step_series`), into ``W.n0..n5`` and ``W.big``."""
    P = W.P
    (
        W.n0[r, ln], W.n1[r, ln], W.n2[r, ln], W.n3[r, ln], W.n4[r, ln], W.n5[r, ln],
        W.big[r, ln],
    ) = rk4_step_series(
        S.x[r, ln], S.y[r, ln], S.th[r, ln], S.q3[r, ln], S.q4[r, ln], S.q5[r, ln],
        W.cc[r, ln], W.sn[r, ln], f, g, dt, P[ROW.axle_offset, ln],
        P[ROW.inv_mass, ln], P[ROW.inv_inertia, ln], full,
    )  # fmt: skip


@kernel
def integrate(S, W, full, euler):
    """Every robot over one sample with its torque held, into ``W.n0..n5``.

    RK4 with the heading rotations by their series (:func:`mesc.integrate.rk4_step_series`,
    branch-free), redone with library trigonometry where a rotation was too large for it;
    explicit Euler for comparisons.  A random force (:func:`mesc.imperfections.disturb`)
    adds its generalised force to the wheels' (eq. 5), held over the sample like them.
    """
    n_r, nl = S.x.shape[0], n_lanes(S.x)
    P = W.P
    dt = P[ROW.dt, 0]
    dist = W.imp[FLAG_DISTURBANCE]
    if euler:
        for r in range(n_r):
            for ln in range(nl):
                tr = S.tr[r, ln]
                tl = S.tl[r, ln]
                if dist and P[ROW.force_noise, ln] > 0.0:  # the force as wheel torques
                    half = 0.5 * P[ROW.wheel_radius, ln]
                    turn = W.gd[r, ln] * P[ROW.inv_half_width, ln]
                    tr = tr + half * (W.fd[r, ln] + turn)
                    tl = tl + half * (W.fd[r, ln] - turn)
                (W.n0[r, ln], W.n1[r, ln], W.n2[r, ln], W.n3[r, ln], W.n4[r, ln], W.n5[r, ln]) = euler_step(
                    S.x[r, ln], S.y[r, ln], S.th[r, ln], S.q3[r, ln], S.q4[r, ln], S.q5[r, ln],
                    tr, tl, dt, P[ROW.mass, ln], P[ROW.axle_offset, ln],
                    P[ROW.inertia, ln], P[ROW.wheel_radius, ln], P[ROW.half_width, ln], full,
                )  # fmt: skip
        return
    # two loops rather than a test inside one: with the test the compiler does not vectorise
    for r in range(n_r if dist else 0):
        for ln in range(nl):
            f, g = wheel_force(
                S.tr[r, ln], S.tl[r, ln], P[ROW.inv_wheel_radius, ln], P[ROW.half_width, ln]
            )
            # W.fd, W.gd are 0 where a lane has no force (disturb); they become the total
            W.fd[r, ln] = f + W.fd[r, ln]
            W.gd[r, ln] = g + W.gd[r, ln]
    # a separate pass: the step reading the torques and the force in one loop reads too
    # many arrays for the compiler to vectorise it (a third of a step slower, measured)
    for r in range(n_r if dist else 0):
        for ln in range(nl):
            _rk4_series_lane(S, W, r, ln, W.fd[r, ln], W.gd[r, ln], dt, full)
    for r in range(0 if dist else n_r):
        for ln in range(nl):
            f, g = wheel_force(
                S.tr[r, ln], S.tl[r, ln], P[ROW.inv_wheel_radius, ln], P[ROW.half_width, ln]
            )
            _rk4_series_lane(S, W, r, ln, f, g, dt, full)
    big = False
    for r in range(n_r):
        for ln in range(nl):
            big |= W.big[r, ln] >= SERIES_LIMIT
    for r in range(n_r if big else 0):
        for ln in range(nl):
            if W.big[r, ln] >= SERIES_LIMIT:
                f, g = wheel_force(
                    S.tr[r, ln], S.tl[r, ln], P[ROW.inv_wheel_radius, ln], P[ROW.half_width, ln]
                )
                if dist and P[ROW.force_noise, ln] > 0.0:  # the total, from above
                    f = W.fd[r, ln]
                    g = W.gd[r, ln]
                (W.n0[r, ln], W.n1[r, ln], W.n2[r, ln], W.n3[r, ln], W.n4[r, ln], W.n5[r, ln]) = rk4_step_cs(
                    S.x[r, ln], S.y[r, ln], S.th[r, ln], S.q3[r, ln], S.q4[r, ln], S.q5[r, ln],
                    W.cc[r, ln], W.sn[r, ln], f, g, dt, P[ROW.axle_offset, ln],
                    P[ROW.inv_mass, ln], P[ROW.inv_inertia, ln], full,
                )  # fmt: skip


@kernel
def _copy(new, old):
    """``old[:, :] = new`` (loops: the drivers are compiled without reference counting)."""
    for r in range(new.shape[0]):
        for ln in range(n_lanes(new)):
            old[r, ln] = new[r, ln]


@kernel
def _commit(new, old, active, all_live):
    """``old[:, lane] = new[:, lane]`` for the live lanes (all: a plain copy)."""
    if all_live:
        _copy(new, old)
        return
    for r in range(new.shape[0]):
        for ln in range(n_lanes(new)):
            old[r, ln] = new[r, ln] if active[ln] else old[r, ln]


@kernel
def check_commit(S, W, full, k):
    """Blow-up check of the step from sample ``k``, then commit it in the live lanes.

    A lane fails when any robot's new state is non-finite or above the divergence bounds;
    it keeps its last good state (one consistent instant), with the first failing robot and
    the time ``(k + 1) T`` reported, and the cause: 2 when that robot's command of sample
    ``k`` was not finite (a controller or evader strategy gave it: reported at ``k T``),
    else 1.  Returns the number of live lanes.
    """
    n_r, nl = S.x.shape[0], n_lanes(S.x)
    P = W.P
    dt = P[ROW.dt, 0]
    div2 = P[ROW.divergence_speed, 0] * P[ROW.divergence_speed, 0]
    divw2 = P[ROW.divergence_turn_rate, 0] * P[ROW.divergence_turn_rate, 0]
    bad = False
    for ln in range(nl):
        W.fb[ln] = -1
    for r in range(n_r):
        for ln in range(nl):
            good = state_ok(
                W.n0[r, ln], W.n1[r, ln], W.n2[r, ln], W.n3[r, ln], W.n4[r, ln], W.n5[r, ln],
                full, div2, divw2,
            )  # fmt: skip
            W.fb[ln] = r if (not good and W.fb[ln] < 0) else W.fb[ln]
            bad |= not good
    if not bad and S.k[1] == nl:  # nothing failed, now or before: commit every lane
        _copy(W.n0, S.x)
        _copy(W.n1, S.y)
        _copy(W.n2, S.th)
        _copy(W.n3, S.q3)
        _copy(W.n4, S.q4)
        _copy(W.n5, S.q5)
        return nl
    live = 0
    for ln in range(nl):
        if S.active[ln] and W.fb[ln] >= 0:
            r = W.fb[ln]
            S.active[ln] = False
            S.fail_robot[ln] = r
            finite = math.isfinite(S.ux[r, ln] + S.uy[r, ln])  # its command of sample k
            S.fail_cause[ln] = 1 if finite else 2
            S.fail_t[ln] = (k + 1) * dt if finite else k * dt
            S.t_end[ln] = k * dt
        live += 1 if S.active[ln] else 0
    S.k[1] = live
    every = live == nl
    _commit(W.n0, S.x, S.active, every)
    _commit(W.n1, S.y, S.active, every)
    _commit(W.n2, S.th, S.active, every)
    _commit(W.n3, S.q3, S.active, every)
    _commit(W.n4, S.q4, S.active, every)
    _commit(W.n5, S.q5, S.active, every)
    return live
