"""The simulation loop of :mod:`mesc.engine`, lane-major: blocks of games advanced together.

The per-game kernel (:func:`mesc.engine._run_game`) runs one game at a time; its inner loops
run over 4 robots and a dozen obstacles, too short for the processor's vector units.  Here a
block of ``LANES`` games is advanced together, every array has the game ("lane") as its
innermost axis and every loop body runs over the lanes, so the compiler vectorises it.  The
arithmetic per game is the per-game kernel's, operation for operation, so the results are
the same bit for bit (tested); rotations by a large angle, which the per-game kernel does
with library trigonometry, are redone for the lanes that need them with the same scalar step.

It covers the common case of sweeps, and :func:`mesc.engine.simulate` picks it by itself
when a batch qualifies (:func:`eligible`): nothing recorded, one evader on its schedule, the
paper's controller kinds (standard, modified), fixed targets, RK4, one target-velocity
setting for the whole batch ("measured" with the full model only).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ._trig import sincos
from .autopilot import autopilot_torque_cs
from .engine import encircle_bands, encircle_time, state_ok
from .errors import ParameterError
from .esc import clip_speed
from .integrate import SERIES_LIMIT, rk4_step_cs, rk4_step_series
from .params import (
    P_A,
    P_ALLOC_RULE,
    P_BODY_R,
    P_DIJ,
    P_DIK,
    P_DIT,
    P_DIV_SPEED,
    P_DIV_TURN,
    P_DRANGE,
    P_DT,
    P_EULER,
    P_HALF_W,
    P_INERTIA,
    P_K1,
    P_K2,
    P_K3,
    P_K4,
    P_KAA,
    P_KAO,
    P_KAT,
    P_KESC,
    P_KWAY,
    P_MASS,
    P_MODEL_FULL,
    P_ROBS,
    P_ROBUST,
    P_TRUE_ESC,
    P_TV_MEASURED,
    P_VMAX,
    P_WHEEL_R,
    P_WMAX,
)
from .robot import wheel_force

#: Games per block (a few vector registers of float64 per array).
LANES = 64
#: Fewest games for which the lane-major loop is used automatically.
MIN_BATCH = 16


def eligible(batch, record_every: int) -> bool:
    """Whether :func:`run_lanes` can run ``batch`` (see the module docstring)."""
    p = batch.params
    return bool(
        record_every == 0
        and batch.n_pursuers > 0
        and batch.n_robots - batch.n_pursuers == 1
        and np.all(batch.evader_kind == 0)
        and np.all(p[:, P_ROBUST] == 0.0)
        and np.all(p[:, P_TRUE_ESC] == 0.0)
        and np.all(p[:, P_ALLOC_RULE] == 0.0)
        and np.all(p[:, P_EULER] == 0.0)
        # read once per block: the same for every game (and measured needs the full model)
        and np.all(p[:, P_TV_MEASURED] == p[0, P_TV_MEASURED])
        and (p[0, P_TV_MEASURED] == 0.0 or np.all(p[:, P_MODEL_FULL] == 1.0))
    )


@njit(cache=True, nogil=True, error_model="numpy")
def _restore(new, old, active):
    """``new[:, lane] = old[:, lane]`` for the lanes that are no longer live."""
    for r in range(new.shape[0]):
        for ln in range(new.shape[1]):
            new[r, ln] = new[r, ln] if active[ln] else old[r, ln]


@njit(cache=True, nogil=True, error_model="numpy")
def _block(
    b0, nl, state, sched_t, sched_v, sched_n, obs_pos, obs_vel, obs_r, params, n_p, n_steps,
    enc_tol, mins, mins_t, contact_t, status, fail_robot, fail_t, encircle_t,
):  # fmt: skip
    n_r = state.shape[1]
    n_o = obs_pos.shape[1]
    e_row = n_p  # the one evader
    # lane-major copies: entity axes first, lanes last
    # the state, one array per component (x, y, theta, then the velocities), robots x lanes
    X0 = np.empty((n_r, nl))
    X1 = np.empty((n_r, nl))
    X2 = np.empty((n_r, nl))
    X3 = np.empty((n_r, nl))
    X4 = np.empty((n_r, nl))
    X5 = np.empty((n_r, nl))
    for r in range(n_r):
        for ln in range(nl):
            X0[r, ln] = state[b0 + ln, r, 0]
            X1[r, ln] = state[b0 + ln, r, 1]
            X2[r, ln] = state[b0 + ln, r, 2]
            X3[r, ln] = state[b0 + ln, r, 3]
            X4[r, ln] = state[b0 + ln, r, 4]
            X5[r, ln] = state[b0 + ln, r, 5]
    # the packed parameters, plus rows for the reciprocals of the plant (engine._integrate
    # computes them per sample: the same values)
    n_q = params.shape[1]
    Q_IM, Q_IJ, Q_IR, Q_IHW = n_q, n_q + 1, n_q + 2, n_q + 3
    P = np.empty((n_q + 4, nl))
    for q in range(n_q):
        for ln in range(nl):
            P[q, ln] = params[b0 + ln, q]
    for ln in range(nl):
        P[Q_IM, ln] = 1.0 / P[P_MASS, ln]
        P[Q_IJ, ln] = 1.0 / (P[P_INERTIA, ln] + P[P_MASS, ln] * P[P_A, ln] * P[P_A, ln])
        P[Q_IR, ln] = 1.0 / P[P_WHEEL_R, ln]
        P[Q_IHW, ln] = 1.0 / P[P_HALF_W, ln]
    O0 = np.empty((n_o, 2, nl))
    OV = np.empty((n_o, 2, nl))
    OR = np.empty((n_o, nl))
    for o in range(n_o):
        for ln in range(nl):
            O0[o, 0, ln] = obs_pos[b0 + ln, o, 0]
            O0[o, 1, ln] = obs_pos[b0 + ln, o, 1]
            OV[o, 0, ln] = obs_vel[b0 + ln, o, 0]
            OV[o, 1, ln] = obs_vel[b0 + ln, o, 1]
            OR[o, ln] = obs_r[b0 + ln, o]
    OB = np.empty((n_o, 2, nl))
    # the encirclement bands, squared (engine.encircle_bands)
    ENC = np.empty((4, nl))
    for ln in range(nl):
        ENC[0, ln], ENC[1, ln], ENC[2, ln], ENC[3, ln] = encircle_bands(
            P[P_DIT, ln], P[P_DIJ, ln], enc_tol[0], enc_tol[1]
        )
    # contact distances, squared (engine._update_minima): robot-robot, each obstacle, and
    # the largest obstacle one
    C_PP = np.empty(nl)
    C_PO = np.full(nl, -math.inf)
    REACH2 = np.empty((n_o, nl))
    for ln in range(nl):
        body = P[P_BODY_R, ln]
        C_PP[ln] = 4.0 * body * body
        for o in range(n_o):
            reach = OR[o, ln] + body
            REACH2[o, ln] = reach * reach
            C_PO[ln] = max(C_PO[ln], REACH2[o, ln])
    # every array a loop writes is an allocation of its own: rows of one array written in
    # the same loop look possibly overlapping to the compiler, which then does not vectorise
    CC = np.empty((n_r, nl))
    SN = np.empty((n_r, nl))
    U0 = np.empty((n_r, nl))
    U1 = np.empty((n_r, nl))
    F = np.empty((n_r, nl))
    G = np.empty((n_r, nl))
    N0 = np.empty((n_r, nl))
    N1 = np.empty((n_r, nl))
    N2 = np.empty((n_r, nl))
    N3 = np.empty((n_r, nl))
    N4 = np.empty((n_r, nl))
    N5 = np.empty((n_r, nl))
    GX = np.empty((n_p, nl))  # the gradient of eq. (30)-(31), per pursuer
    GY = np.empty((n_p, nl))
    BIG = np.empty((n_r, nl))
    m_min = np.empty((3, nl))
    m_t = np.empty((3, nl))
    c_t = np.empty((3, nl))
    ok = np.empty(nl, dtype=np.bool_)
    acc_pp = np.empty(nl)
    acc_pe = np.empty(nl)
    acc_po = np.empty(nl)
    # squared distances of this sample, shared by the minima, the encirclement and the ESC
    DPP = np.empty((n_p, n_p, nl))
    DPE = np.empty((n_p, nl))
    GP = np.empty((n_p, n_p, nl))  # g_ar of each pair (upper triangle)
    # per pursuer and lane, bit o set when obstacle o is within r_obs (up to 63 obstacles;
    # more are visited obstacle by obstacle)
    MK = np.zeros((n_p, nl), dtype=np.int64)
    sparse = n_o <= 63
    PSEEN = np.zeros((n_p, n_p), dtype=np.bool_)
    NEAR = np.empty(nl)
    FB = np.empty(nl, dtype=np.int64)
    active = np.ones(nl, dtype=np.bool_)
    last_out = np.full(nl, -1.0)
    t_end = np.zeros(nl)
    seg = np.zeros(nl, dtype=np.int64)
    for q in range(3):
        for ln in range(nl):
            m_min[q, ln] = mins[b0 + ln, q]
            m_t[q, ln] = mins_t[b0 + ln, q]
            c_t[q, ln] = contact_t[b0 + ln, q]
    # settings shared by the batch (equal simulation settings)
    dt = params[b0, P_DT]
    full = params[b0, P_MODEL_FULL] > 0.5
    measured = params[b0, P_TV_MEASURED] > 0.5
    div2 = params[b0, P_DIV_SPEED] * params[b0, P_DIV_SPEED]
    divw2 = params[b0, P_DIV_TURN] * params[b0, P_DIV_TURN]
    n_live = nl
    # static obstacles (every block of the paper's games): their positions O0 + 0 t are
    # the same numbers at every sample, computed once
    moving = False
    for o in range(n_o):
        for ln in range(nl):
            moving |= (OV[o, 0, ln] != 0.0) | (OV[o, 1, ln] != 0.0)
            OB[o, 0, ln] = O0[o, 0, ln] + OV[o, 0, ln] * 0.0
            OB[o, 1, ln] = O0[o, 1, ln] + OV[o, 1, ln] * 0.0
    for k in range(n_steps + 1):
        t = k * dt
        for o in range(n_o if moving else 0):
            for ln in range(nl):
                OB[o, 0, ln] = O0[o, 0, ln] + OV[o, 0, ln] * t
                OB[o, 1, ln] = O0[o, 1, ln] + OV[o, 1, ln] * t
        # online minima and first contacts (engine._update_minima); a contact needs no
        # test per pair: before a category's first contact every earlier sample was
        # clear, so this sample has one exactly when the running minimum falls below the
        # contact distance (for obstacles of unequal radii, below the largest, then the
        # lane's pairs are checked one by one)
        for ln in range(nl):
            acc_pp[ln] = m_min[0, ln]
            acc_pe[ln] = m_min[1, ln]
            acc_po[ln] = m_min[2, ln]
        # (the same passes start the ESC's gradient: a pair's g_ar, the same for both of
        # its pursuers, and each pursuer's target term)
        for i in range(n_p):
            for j in range(i + 1, n_p):
                seen = False
                for ln in range(nl):
                    dx = X0[i, ln] - X0[j, ln]
                    dy = X1[i, ln] - X1[j, ln]
                    d2 = dx * dx + dy * dy
                    DPP[i, j, ln] = d2
                    acc_pp[ln] = min(acc_pp[ln], d2)
                    seen |= d2 < P[P_DRANGE, ln]
                    GP[i, j, ln] = math.sqrt(d2) - P[P_DIJ, ln]
                PSEEN[i, j] = seen
            for ln in range(nl):
                dx = X0[i, ln] - X0[e_row, ln]
                dy = X1[i, ln] - X1[e_row, ln]
                d2 = dx * dx + dy * dy
                DPE[i, ln] = d2
                acc_pe[ln] = min(acc_pe[ln], d2)
                h = math.sqrt(d2) - P[P_DIT, ln]
                GX[i, ln] = P[P_KAT, ln] * dx * h
                GY[i, ln] = P[P_KAT, ln] * dy * h
            for ln in range(nl):
                MK[i, ln] = 0
            for o in range(n_o):
                # (with more than 63 obstacles the mask is not read; min keeps the shift
                # defined)
                bit = np.int64(1) << min(o, 63)
                for ln in range(nl):
                    dx = X0[i, ln] - OB[o, 0, ln]
                    dy = X1[i, ln] - OB[o, 1, ln]
                    d2 = dx * dx + dy * dy
                    acc_po[ln] = min(acc_po[ln], d2)
                    MK[i, ln] |= bit if d2 < P[P_ROBS, ln] else 0
        rescan = False
        for ln in range(nl):  # branch-free, so that it vectorises
            act = active[ln]
            a_pp = acc_pp[ln]
            a_pe = acc_pe[ln]
            a_po = acc_po[ln]
            new_pp = act & (a_pp < m_min[0, ln])
            new_pe = act & (a_pe < m_min[1, ln])
            new_po = act & (a_po < m_min[2, ln])
            m_t[0, ln] = t if new_pp else m_t[0, ln]
            m_t[1, ln] = t if new_pe else m_t[1, ln]
            m_t[2, ln] = t if new_po else m_t[2, ln]
            m_min[0, ln] = a_pp if new_pp else m_min[0, ln]
            m_min[1, ln] = a_pe if new_pe else m_min[1, ln]
            m_min[2, ln] = a_po if new_po else m_min[2, ln]
            hit_pp = act & (a_pp < C_PP[ln]) & math.isnan(c_t[0, ln])
            hit_pe = act & (a_pe < C_PP[ln]) & math.isnan(c_t[1, ln])
            c_t[0, ln] = t if hit_pp else c_t[0, ln]
            c_t[1, ln] = t if hit_pe else c_t[1, ln]
            rescan |= act & (a_po < C_PO[ln]) & math.isnan(c_t[2, ln])
        if rescan:
            for ln in range(nl):
                if active[ln] and acc_po[ln] < C_PO[ln] and math.isnan(c_t[2, ln]):
                    hit = False
                    for i in range(n_p):
                        for o in range(n_o):
                            dx = X0[i, ln] - OB[o, 0, ln]
                            dy = X1[i, ln] - OB[o, 1, ln]
                            hit |= dx * dx + dy * dy < REACH2[o, ln]
                    if hit:
                        c_t[2, ln] = t
        # encirclement (engine._group_encircled, one group)
        for ln in range(nl):
            ok[ln] = True
        for i in range(n_p):
            for ln in range(nl):
                d2 = DPE[i, ln]
                ok[ln] &= ~((d2 < ENC[0, ln]) | (d2 > ENC[1, ln]))
            if n_p > 1:
                for ln in range(nl):
                    NEAR[ln] = math.inf
                for j in range(n_p):
                    if j == i:
                        continue
                    lo, hi = min(i, j), max(i, j)
                    for ln in range(nl):
                        NEAR[ln] = min(NEAR[ln], DPP[lo, hi, ln])
                for ln in range(nl):
                    near = NEAR[ln]
                    ok[ln] &= ~((near < ENC[2, ln]) | (near > ENC[3, ln]))
        for ln in range(nl):
            last_out[ln] = t if active[ln] & ~ok[ln] else last_out[ln]
        if k == n_steps:
            break
        # 1. the evader's schedule
        for ln in range(nl):
            b = b0 + ln
            moved = k == 0
            while seg[ln] + 1 < sched_n[b, 0] and sched_t[b, 0, seg[ln] + 1] <= t + 1e-9 * dt:
                seg[ln] += 1
                moved = True
            if moved:  # the clipped command is the segment's: kept until the next one
                U0[e_row, ln], U1[e_row, ln] = clip_speed(
                    sched_v[b, 0, seg[ln], 0], sched_v[b, 0, seg[ln], 1], P[P_VMAX, ln]
                )
        # 2. pursuers: eq. (29)-(31) (esc.esc_gradient, esc.esc_command), one group, from
        # the target terms and pair g_ar of the minima passes; a pair whose gate is shut in
        # every lane adds nothing
        for i in range(n_p):
            for j in range(n_p):
                lo, hi = min(i, j), max(i, j)
                if j == i or not PSEEN[lo, hi]:
                    continue
                for ln in range(nl):
                    dx = X0[i, ln] - X0[j, ln]
                    dy = X1[i, ln] - X1[j, ln]
                    g = GP[lo, hi, ln]
                    inside = DPP[lo, hi, ln] < P[P_DRANGE, ln]
                    GX[i, ln] = GX[i, ln] + P[P_KAA, ln] * dx * g if inside else GX[i, ln]
                    GY[i, ln] = GY[i, ln] + P[P_KAA, ln] * dy * g if inside else GY[i, ln]
            if sparse:
                # obstacles in range are few (a pursuer has one within r_obs about 1 % of
                # the time): visit only those, lane by lane, from the bit mask of the
                # minima loop, in the per-game kernel's order
                for ln in range(nl):
                    mk = MK[i, ln]
                    if mk == 0:
                        continue
                    gx = GX[i, ln]
                    gy = GY[i, ln]
                    for o in range(n_o):
                        if (mk >> o) & 1:
                            dx = X0[i, ln] - OB[o, 0, ln]
                            dy = X1[i, ln] - OB[o, 1, ln]
                            g = math.sqrt(dx * dx + dy * dy) - P[P_DIK, ln]
                            gx = gx + P[P_KAO, ln] * dx * g
                            gy = gy + P[P_KAO, ln] * dy * g
                    GX[i, ln] = gx
                    GY[i, ln] = gy
            else:
                for o in range(n_o):
                    seen = False
                    for ln in range(nl):
                        dx = X0[i, ln] - OB[o, 0, ln]
                        dy = X1[i, ln] - OB[o, 1, ln]
                        seen |= dx * dx + dy * dy < P[P_ROBS, ln]
                    if not seen:
                        continue
                    for ln in range(nl):
                        dx = X0[i, ln] - OB[o, 0, ln]
                        dy = X1[i, ln] - OB[o, 1, ln]
                        d2 = dx * dx + dy * dy
                        g = math.sqrt(d2) - P[P_DIK, ln]
                        inside = d2 < P[P_ROBS, ln]
                        GX[i, ln] = GX[i, ln] + P[P_KAO, ln] * dx * g if inside else GX[i, ln]
                        GY[i, ln] = GY[i, ln] + P[P_KAO, ln] * dy * g if inside else GY[i, ln]
            over = False
            for ln in range(nl):
                if measured:  # full model: the earth velocity is the state (robot.earth_velocity)
                    vtx = X3[e_row, ln]
                    vty = X4[e_row, ln]
                else:
                    vtx = U0[e_row, ln]
                    vty = U1[e_row, ln]
                k_esc = P[P_KESC, ln]
                ux = vtx - k_esc * GX[i, ln]
                uy = vty - k_esc * GY[i, ln]
                U0[i, ln] = ux
                U1[i, ln] = uy
                vmax = P[P_VMAX, ln]
                over |= ux * ux + uy * uy > vmax * vmax
            if over:  # the speed limit binds in some lane: its square root and division
                for ln in range(nl):
                    U0[i, ln], U1[i, ln] = clip_speed(U0[i, ln], U1[i, ln], P[P_VMAX, ln])
        # 3. autopilot torques (engine._torques)
        for r in range(n_r):
            for ln in range(nl):
                s_, c_ = sincos(X2[r, ln])
                CC[r, ln] = c_
                SN[r, ln] = s_
                if full:
                    v = X3[r, ln] * c_ + X4[r, ln] * s_
                    w = X5[r, ln]
                else:
                    v = X3[r, ln]
                    w = X4[r, ln]
                tr, tl = autopilot_torque_cs(
                    X0[r, ln], X1[r, ln], c_, s_, v, w, U0[r, ln], U1[r, ln],
                    P[P_K1, ln], P[P_K2, ln], P[P_K3, ln], P[P_K4, ln], P[P_KWAY, ln], dt,
                    P[P_WMAX, ln], P[P_MASS, ln], P[P_A, ln], P[P_INERTIA, ln], P[P_WHEEL_R, ln],
                    P[Q_IHW, ln],
                )  # fmt: skip
                # the generalised force (engine._integrate): computed here, the plant loop
                # reads two arrays instead of four and stays under the compiler's limit of
                # run-time aliasing checks, which it needs to vectorise
                F[r, ln], G[r, ln] = wheel_force(tr, tl, P[Q_IR, ln], P[P_HALF_W, ln])
        # 4. plant (engine._integrate): RK4 by series rotations, redone where too large
        for r in range(n_r):
            for ln in range(nl):
                (
                    N0[r, ln], N1[r, ln], N2[r, ln], N3[r, ln], N4[r, ln], N5[r, ln], BIG[r, ln],
                ) = rk4_step_series(
                    X0[r, ln], X1[r, ln], X2[r, ln], X3[r, ln], X4[r, ln], X5[r, ln],
                    CC[r, ln], SN[r, ln], F[r, ln], G[r, ln], dt, P[P_A, ln], P[Q_IM, ln],
                    P[Q_IJ, ln], full,
                )  # fmt: skip
        big = False
        for r in range(n_r):
            for ln in range(nl):
                big |= BIG[r, ln] >= SERIES_LIMIT
        for r in range(n_r if big else 0):
            for ln in range(nl):
                if BIG[r, ln] >= SERIES_LIMIT:
                    (N0[r, ln], N1[r, ln], N2[r, ln], N3[r, ln], N4[r, ln], N5[r, ln]) = rk4_step_cs(
                        X0[r, ln], X1[r, ln], X2[r, ln], X3[r, ln], X4[r, ln], X5[r, ln],
                        CC[r, ln], SN[r, ln], F[r, ln], G[r, ln], dt, P[P_A, ln],
                        P[Q_IM, ln], P[Q_IJ, ln], full,
                    )  # fmt: skip
        # blow-up check (the first robot that fails, as engine._integrate), then commit
        for ln in range(nl):
            FB[ln] = -1
        for r in range(n_r):
            for ln in range(nl):
                good = state_ok(
                    N0[r, ln], N1[r, ln], N2[r, ln], N3[r, ln], N4[r, ln], N5[r, ln], full,
                    div2, divw2,
                )  # fmt: skip
                FB[ln] = r if (not good and FB[ln] < 0) else FB[ln]
        for ln in range(nl):
            if active[ln] and FB[ln] >= 0:
                active[ln] = False
                n_live -= 1
                status[b0 + ln] = 1
                fail_robot[b0 + ln] = FB[ln]
                fail_t[b0 + ln] = (k + 1) * dt
                t_end[ln] = t
        # commit by swapping buffers
        X0, N0 = N0, X0
        X1, N1 = N1, X1
        X2, N2 = N2, X2
        X3, N3 = N3, X3
        X4, N4 = N4, X4
        X5, N5 = N5, X5
        if n_live < nl:  # some lanes stopped (now or before): keep their last good state
            _restore(X0, N0, active)
            _restore(X1, N1, active)
            _restore(X2, N2, active)
            _restore(X3, N3, active)
            _restore(X4, N4, active)
            _restore(X5, N5, active)
        if n_live == 0:
            break
    t_last = n_steps * dt
    for ln in range(nl):
        b = b0 + ln
        te = t_last if active[ln] else t_end[ln]
        lo = last_out[ln]
        encircle_t[b] = encircle_time(lo, te, dt)
        for q in range(3):
            mins[b, q] = m_min[q, ln]
            mins_t[b, q] = m_t[q, ln]
            contact_t[b, q] = c_t[q, ln]
        for r in range(n_r):
            state[b, r, 0] = X0[r, ln]
            state[b, r, 1] = X1[r, ln]
            state[b, r, 2] = X2[r, ln]
            state[b, r, 3] = X3[r, ln]
            state[b, r, 4] = X4[r, ln]
            state[b, r, 5] = X5[r, ln]


@njit(cache=True, parallel=True, nogil=True, error_model="numpy")
def _run_blocks(
    state, sched_t, sched_v, sched_n, obs_pos, obs_vel, obs_r, params, n_p, n_steps, enc_tol,
    mins, mins_t, contact_t, status, fail_robot, fail_t, encircle_t,
):  # fmt: skip
    n_b = state.shape[0]
    n_blocks = (n_b + LANES - 1) // LANES
    for blk in prange(n_blocks):
        b0 = blk * LANES
        nl = min(LANES, n_b - b0)
        _block(
            b0, nl, state, sched_t, sched_v, sched_n, obs_pos, obs_vel, obs_r, params, n_p,
            n_steps, enc_tol, mins, mins_t, contact_t, status, fail_robot, fail_t, encircle_t,
        )  # fmt: skip


def run_lanes(batch, state, n_steps, tol, mins, mins_t, contact_t, status, fail_robot, fail_t,
              encircle_t):  # fmt: skip
    """Advance ``state`` (B, R, 6) in place over ``n_steps``, filling the online outputs
    like :func:`mesc.engine._run_batch` (nothing recorded).

    The outputs must come fresh, as :func:`mesc.engine.simulate` makes them: ``mins`` all
    ``+inf`` and ``contact_t`` all NaN (the contacts are found from the running minima,
    which holds only from the start of a game).
    """
    if not (np.all(np.isposinf(mins)) and np.all(np.isnan(contact_t))):
        raise ParameterError(
            "`run_lanes` needs fresh outputs: `mins` all +inf and `contact_t` all NaN"
        )
    _run_blocks(
        state, batch.sched_t, batch.sched_v, batch.sched_n, batch.obs_pos, batch.obs_vel,
        batch.obs_radius, batch.params, batch.n_pursuers, n_steps, tol, mins, mins_t,
        contact_t, status, fail_robot, fail_t, encircle_t,
    )  # fmt: skip
