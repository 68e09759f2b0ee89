"""The simulation loop (Fig. 4): ESC -> moving-point autopilot -> robot, batch-first.

One compiled kernel advances ``B`` games in parallel (``numba.prange`` over games); each
game is one loop over sampled time.  At every sample ``t_k = k T``:

1. every evader's velocity command comes from its motion (schedule);
2. every pursuer's command comes from the (modified) ESC, eq. (29)-(31), evaluated on the
   snapshot of all positions at ``t_k`` (so the robot order does not matter);
3. every robot's autopilot computes wheel torques, eq. (12)-(20) and (9);
4. each robot's plant is integrated over ``[t_k, t_k + T]`` with the torque held (RK4).

Minimum distances (pursuer-pursuer, pursuer-evader, pursuer-obstacle, with their times) are
tracked online on squared distances; trajectories are recorded only when asked.  A state that
becomes non-finite, or a speed above ``divergence_speed``, stops that game and is reported
as a :class:`~mesc.errors.SimulationDivergedError` naming the robot and the time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from ._trig import sincos
from .allocation import allocate_balanced
from .autopilot import autopilot_torque_cs
from .errors import ParameterError, SimulationDivergedError
from .esc import clip_speed, esc_command, esc_gradient
from .evaders import evader_command
from .integrate import euler_step, rk4_step_cs
from .params import (
    P_A,
    P_ALLOC_PERIOD,
    P_ALLOC_RULE,
    P_BODY_R,
    P_DIJ,
    P_DIT,
    P_DIV_SPEED,
    P_DIV_TURN,
    P_DT,
    P_EULER,
    P_HALF_W,
    P_INERTIA,
    P_K1,
    P_K2,
    P_K3,
    P_K4,
    P_KESC,
    P_KWAY,
    P_MASS,
    P_MODEL_FULL,
    P_ROBUST,
    P_TRUE_ESC,
    P_TV_MEASURED,
    P_VMAX,
    P_WHEEL_R,
    P_WMAX,
)
from .robot import earth_velocity, to_native, wheel_force
from .robust import robust_command
from .true_esc import N_Z, measured_potential, true_esc_command
from .world import Batch, Scenario

#: Online metric columns of ``Result.minima`` / ``Result.minima_t``.
MIN_PP, MIN_PE, MIN_PO = 0, 1, 2


@njit(cache=True, nogil=True, error_model="numpy")
def _update_minima(st, n_p, n_r, obs, obs_r, n_o, body, t, mins, mins_t, contact_t):
    """Fold this sample's squared distances into the running minima and first contacts.

    Each category's minimum is accumulated in a register and stored once (a load-compare-
    store on ``mins`` per pair was a fifth of the step); contacts are looked for only until
    the first one of the category is found.
    """
    contact_pp = 4.0 * body * body
    m_pp = mins[MIN_PP]
    m_pe = mins[MIN_PE]
    m_po = mins[MIN_PO]
    look_pp = math.isnan(contact_t[MIN_PP])
    look_pe = math.isnan(contact_t[MIN_PE])
    look_po = math.isnan(contact_t[MIN_PO])
    hit_pp = False
    hit_pe = False
    hit_po = False
    for i in range(n_p):
        xi = st[i, 0]
        yi = st[i, 1]
        for j in range(i + 1, n_p):
            dx = xi - st[j, 0]
            dy = yi - st[j, 1]
            d2 = dx * dx + dy * dy
            m_pp = min(m_pp, d2)
            hit_pp |= d2 < contact_pp
        for j in range(n_p, n_r):
            dx = xi - st[j, 0]
            dy = yi - st[j, 1]
            d2 = dx * dx + dy * dy
            m_pe = min(m_pe, d2)
            hit_pe |= d2 < contact_pp
        for k in range(n_o):
            dx = xi - obs[k, 0]
            dy = yi - obs[k, 1]
            d2 = dx * dx + dy * dy
            m_po = min(m_po, d2)
            reach = obs_r[k] + body
            hit_po |= d2 < reach * reach
    if m_pp < mins[MIN_PP]:
        mins[MIN_PP] = m_pp
        mins_t[MIN_PP] = t
    if m_pe < mins[MIN_PE]:
        mins[MIN_PE] = m_pe
        mins_t[MIN_PE] = t
    if m_po < mins[MIN_PO]:
        mins[MIN_PO] = m_po
        mins_t[MIN_PO] = t
    if look_pp and hit_pp:
        contact_t[MIN_PP] = t
    if look_pe and hit_pe:
        contact_t[MIN_PE] = t
    if look_po and hit_po:
        contact_t[MIN_PO] = t


@njit(cache=True, nogil=True, error_model="numpy")
def _group_encircled(st, n_p, group, e, pe_lo2, pe_hi2, pp_lo2, pp_hi2):
    """Encirclement test of evader ``e`` by its group: 1 if every pursuer chasing it is
    within tolerance of delta_it from it and its nearest fellow of the group within
    tolerance of delta_ij (squared distances, no square root); 0 if not; -1 if no pursuer
    chases it."""
    ti = n_p + e
    members = 0
    for i in range(n_p):
        if group[i] != e:
            continue
        members += 1
        dx = st[i, 0] - st[ti, 0]
        dy = st[i, 1] - st[ti, 1]
        d2 = dx * dx + dy * dy
        if d2 < pe_lo2 or d2 > pe_hi2:
            return 0
        near = math.inf
        for j in range(n_p):
            if j != i and group[j] == e:
                dx = st[i, 0] - st[j, 0]
                dy = st[i, 1] - st[j, 1]
                d2 = dx * dx + dy * dy
                if d2 < near:
                    near = d2
        if near < math.inf and (near < pp_lo2 or near > pp_hi2):
            return 0
    return 1 if members > 0 else -1


@njit(cache=True, nogil=True, error_model="numpy")
def _encircled(st, n_p, target, pe_lo2, pe_hi2, pp_lo2, pp_hi2):
    """Every evader that is chased is encircled by its group (:func:`_group_encircled`)."""
    n_e = st.shape[0] - n_p
    for e in range(n_e):
        if _group_encircled(st, n_p, target, e, pe_lo2, pe_hi2, pp_lo2, pp_hi2) == 0:
            return False
    return True


@njit(cache=True, nogil=True, error_model="numpy")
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


@njit(cache=True, nogil=True, error_model="numpy")
def encircle_time(last_out, t, dt):
    """Time to encircle (s) seen at sample ``t``: the sample after the last one outside the
    tolerances (``last_out``, -1 if none), NaN if ``t`` itself was outside."""
    if last_out >= t:
        return math.nan
    return last_out + dt if last_out >= 0.0 else 0.0


@njit(cache=True, nogil=True, error_model="numpy")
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


@njit(cache=True, nogil=True, error_model="numpy")
def _encircle_times(b, t, dt, last_out, last_out_e, encircle_t, encircle_te):
    """Game ``b``'s times to encircle, whole game and per evader, at its last sample ``t``."""
    encircle_t[b] = encircle_time(last_out, t, dt)
    for e in range(last_out_e.shape[0]):
        encircle_te[b, e] = encircle_time(last_out_e[e], t, dt)


@njit(cache=True, nogil=True, error_model="numpy")
def _torques(st, cmd, tau, cs, p):
    """Step 3 of the loop: every robot's autopilot torques for its held command.

    Writes ``tau`` (R, 2) and the headings' ``(cos, sin)`` into ``cs`` (R, 2).
    """
    full = p[P_MODEL_FULL] > 0.5
    inv_hw = 1.0 / p[P_HALF_W]
    for r in range(st.shape[0]):
        s, c = sincos(st[r, 2])
        cs[r, 0] = c
        cs[r, 1] = s
        if full:  # eq. (3) inverted: v = xdot cos th + ydot sin th
            v = st[r, 3] * c + st[r, 4] * s
            w = st[r, 5]
        else:
            v = st[r, 3]
            w = st[r, 4]
        tau[r, 0], tau[r, 1] = autopilot_torque_cs(
            st[r, 0], st[r, 1], c, s, v, w, cmd[r, 0], cmd[r, 1],
            p[P_K1], p[P_K2], p[P_K3], p[P_K4], p[P_KWAY], p[P_DT], p[P_WMAX],
            p[P_MASS], p[P_A], p[P_INERTIA], p[P_WHEEL_R], inv_hw,
        )  # fmt: skip


@njit(cache=True, nogil=True, error_model="numpy")
def _integrate(st, tau, cs, nxt, p):
    """Step 4 of the loop: integrate every robot over one sample with its torque held.

    All robots are integrated into ``nxt`` first and checked; only if none diverged is the
    step committed to ``st``, so a failed game keeps one consistent instant.  Returns the
    index of the first robot that diverged (non-finite, or speed / turn rate above the
    ``divergence_*`` bounds), or -1.
    """
    full = p[P_MODEL_FULL] > 0.5
    euler = p[P_EULER] > 0.5
    dt = p[P_DT]
    m, a, inertia, wr, hw = p[P_MASS], p[P_A], p[P_INERTIA], p[P_WHEEL_R], p[P_HALF_W]
    inv_m = 1.0 / m
    inv_j = 1.0 / (inertia + m * a * a)
    inv_r = 1.0 / wr
    div2 = p[P_DIV_SPEED] * p[P_DIV_SPEED]
    divw2 = p[P_DIV_TURN] * p[P_DIV_TURN]
    n_r = st.shape[0]
    for r in range(n_r):
        if euler:
            s0, s1, s2, s3, s4, s5 = euler_step(
                st[r, 0], st[r, 1], st[r, 2], st[r, 3], st[r, 4], st[r, 5],
                tau[r, 0], tau[r, 1], dt, m, a, inertia, wr, hw, full,
            )  # fmt: skip
        else:
            f, gm = wheel_force(tau[r, 0], tau[r, 1], inv_r, hw)
            s0, s1, s2, s3, s4, s5 = rk4_step_cs(
                st[r, 0], st[r, 1], st[r, 2], st[r, 3], st[r, 4], st[r, 5], cs[r, 0],
                cs[r, 1], f, gm, dt, a, inv_m, inv_j, full,
            )  # fmt: skip
        nxt[r, 0] = s0
        nxt[r, 1] = s1
        nxt[r, 2] = s2
        nxt[r, 3] = s3
        nxt[r, 4] = s4
        nxt[r, 5] = s5
    for r in range(n_r):
        if not state_ok(
            nxt[r, 0], nxt[r, 1], nxt[r, 2], nxt[r, 3], nxt[r, 4], nxt[r, 5], full, div2, divw2
        ):
            return r
    st[:, :] = nxt
    return -1


@njit(cache=True, nogil=True, error_model="numpy")
def _run_game(
    b, state, n_p, target, ev_kind, ev_par, wps, wps_n, sched_t, sched_v, sched_n, obs_pos,
    obs_vel, obs_r, p, n_steps,
    rec_every, rec_state, rec_cmd, rec_tau, rec_grp, mins, mins_t, contact_t, status, fail_robot,
    fail_t, enc_tol, encircle_t, encircle_te, group_final,
):  # fmt: skip
    st = state[b]
    n_r = st.shape[0]
    n_e = n_r - n_p
    n_o = obs_pos.shape[1]
    cmd = np.zeros((n_r, 2))
    tau = np.zeros((n_r, 2))
    nxt = np.zeros((n_r, 6))
    cs = np.zeros((n_r, 2))
    obs = np.zeros((n_o, 2))
    seg = np.zeros(n_e, dtype=np.int64)
    wp_idx = np.zeros(n_e, dtype=np.int64)
    dt = p[P_DT]
    full = p[P_MODEL_FULL] > 0.5
    measured = p[P_TV_MEASURED] > 0.5
    robust = p[P_ROBUST] > 0.5
    true_esc = p[P_TRUE_ESC] > 0.5
    z = np.zeros((n_p, N_Z))  # true ESC filter states (mesc.true_esc)
    kesc, vmax = p[P_KESC], p[P_VMAX]
    a = p[P_A]
    pe_lo2, pe_hi2, pp_lo2, pp_hi2 = encircle_bands(p[P_DIT], p[P_DIJ], enc_tol[0], enc_tol[1])
    grp = target[b].copy()
    balanced = p[P_ALLOC_RULE] > 0.5 and n_p > 0
    period = p[P_ALLOC_PERIOD]
    next_alloc = 0.0
    last_out = -1.0
    last_out_e = np.full(n_e, -1.0)
    body = p[P_BODY_R]
    obs_rb, mins_b, mins_tb, contact_tb = obs_r[b], mins[b], mins_t[b], contact_t[b]
    for k in range(n_steps + 1):
        t = k * dt
        if balanced and t >= next_alloc - 1e-9 * dt:  # mesc.allocation, rule "balanced"
            allocate_balanced(st, n_p, n_e, grp)
            next_alloc += period
        for o in range(n_o):
            obs[o, 0] = obs_pos[b, o, 0] + obs_vel[b, o, 0] * t
            obs[o, 1] = obs_pos[b, o, 1] + obs_vel[b, o, 1] * t
        _update_minima(st, n_p, n_r, obs, obs_rb, n_o, body, t, mins_b, mins_tb, contact_tb)
        all_in = n_p > 0
        for e in range(n_e):
            ok = _group_encircled(st, n_p, grp, e, pe_lo2, pe_hi2, pp_lo2, pp_hi2)
            if ok != 1:
                last_out_e[e] = t
                if ok == 0:
                    all_in = False
        if not all_in:
            last_out = t
        # 1. evader commands: schedules and strategies (mesc.evaders)
        for e in range(n_e):
            while seg[e] + 1 < sched_n[b, e] and sched_t[b, e, seg[e] + 1] <= t + 1e-9 * dt:
                seg[e] += 1
            vx = sched_v[b, e, seg[e], 0]
            vy = sched_v[b, e, seg[e], 1]
            if ev_kind[b, e] != 0:  # a strategy; the paper's schedule needs no call
                vx, vy = evader_command(
                    ev_kind[b, e], ev_par[b, e], wps[b, e], wps_n[b, e], wp_idx[e : e + 1],
                    n_p + e, st, n_p, vx, vy,
                )  # fmt: skip
            cmd[n_p + e, 0], cmd[n_p + e, 1] = clip_speed(vx, vy, vmax)
        # 2. pursuer commands from the ESC, eq. (29)-(31)
        for i in range(n_p):
            ti = n_p + grp[i]
            if measured:
                vtx, vty = earth_velocity(st[ti, 2], st[ti, 3], st[ti, 4], a, full)
            else:
                vtx = cmd[ti, 0]
                vty = cmd[ti, 1]
            if robust:
                ux, uy = robust_command(i, st, n_p, grp, ti, vtx, vty, obs, obs_rb, n_o, p)
                cmd[i, 0], cmd[i, 1] = clip_speed(ux, uy, vmax)
            elif true_esc:
                j_val = measured_potential(i, st, n_p, grp, ti, obs, n_o, p)
                ux, uy = true_esc_command(i, t, j_val, st[i, 0], st[i, 1], z, k == 0, vtx, vty, p)
                cmd[i, 0], cmd[i, 1] = clip_speed(ux, uy, vmax)
            else:
                gx, gy = esc_gradient(i, st, n_p, grp, st[ti, 0], st[ti, 1], obs, n_o, p)
                cmd[i, 0], cmd[i, 1] = esc_command(gx, gy, vtx, vty, kesc, vmax)
        # 3. autopilot torques
        _torques(st, cmd, tau, cs, p)
        if rec_every > 0 and k % rec_every == 0:
            kk = k // rec_every
            rec_state[b, kk] = st
            rec_cmd[b, kk] = cmd
            rec_tau[b, kk] = tau
            rec_grp[b, kk] = grp
        if k == n_steps:
            _encircle_times(b, t, dt, last_out, last_out_e, encircle_t, encircle_te)
            group_final[b] = grp
            break
        # 4. plant, torque held over the sample
        bad = _integrate(st, tau, cs, nxt, p)
        if bad >= 0:
            status[b] = 1
            fail_robot[b] = bad
            fail_t[b] = (k + 1) * dt
            if rec_every > 0:  # samples never reached are NaN, not zeros
                for kk in range(k // rec_every + 1, rec_state.shape[1]):
                    rec_state[b, kk] = np.nan
                    rec_cmd[b, kk] = np.nan
                    rec_tau[b, kk] = np.nan
                    rec_grp[b, kk] = -1
            _encircle_times(b, t, dt, last_out, last_out_e, encircle_t, encircle_te)
            group_final[b] = grp
            return


@njit(cache=True, parallel=True, error_model="numpy")
def _run_batch(
    state, n_p, target, ev_kind, ev_par, wps, wps_n, sched_t, sched_v, sched_n, obs_pos, obs_vel,
    obs_r, params, n_steps,
    rec_every, rec_state, rec_cmd, rec_tau, rec_grp, mins, mins_t, contact_t, status, fail_robot,
    fail_t, enc_tol, encircle_t, encircle_te, group_final,
):  # fmt: skip
    for b in prange(state.shape[0]):
        _run_game(
            b, state, n_p, target, ev_kind, ev_par, wps, wps_n, sched_t, sched_v, sched_n, obs_pos,
            obs_vel, obs_r, params[b],
            n_steps, rec_every, rec_state, rec_cmd, rec_tau, rec_grp, mins, mins_t, contact_t,
            status, fail_robot, fail_t, enc_tol, encircle_t, encircle_te, group_final,
        )  # fmt: skip


@dataclass
class Result:
    """What a run produced.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Recorded sample times (s); empty when nothing was recorded.
    state : ndarray, shape (B, T, R, 6)
        Native states at those times (see :mod:`mesc.robot`).
    command : ndarray, shape (B, T, R, 2)
        Desired earth-frame velocity given to each autopilot (m/s).
    torque : ndarray, shape (B, T, R, 2)
        Wheel torques ``(tau_R, tau_L)`` (N m) applied from each sample on.
    final_state : ndarray, shape (B, R, 6)
        State at the end of the run.
    minima, minima_t : ndarray, shape (B, 3)
        Online minimum pursuer-pursuer, pursuer-evader, pursuer-obstacle centre distances (m)
        and the times (s) they occurred (``inf``/``nan`` where no such pair exists).
    contact_t : ndarray, shape (B, 3)
        First time (s) a pursuer touched another pursuer, an evader or an obstacle (centre
        distance below the sum of the radii); ``nan`` if never.
    status : ndarray, shape (B,)
        0 for a finished game, 1 for a numerical blow-up (its ``final_state`` is the last
        good sample, and its recorded samples after the failure are NaN).
    fail_robot, fail_time : ndarray, shape (B,)
        Robot index and time (s) of a blow-up (-1 / nan otherwise).
    batch : Batch
        The games that were run.
    encircle_t : ndarray, shape (B,)
        Time to encircle (s): the first sample from which, to the end of the run, every
        pursuer is within ``encircle_tolerance[0]`` of ``delta_it`` from its evader and
        within ``encircle_tolerance[1]`` of ``delta_ij`` from its nearest fellow pursuer;
        NaN if the game does not end encircled.
    encircle_tolerance : (float, float)
        The tolerances used (m).
    encircle_t_evader : ndarray, shape (B, E)
        Time to encircle (s) of each evader by the pursuers chasing it (same test, per
        group); NaN if it does not end encircled or nobody chases it at the end.
    group : ndarray of int, shape (B, T, P)
        Evader each pursuer chased at the recorded samples (:mod:`mesc.allocation`).
    group_final : ndarray of int, shape (B, P)
        The allocation at the end of the run.
    """

    t: np.ndarray
    state: np.ndarray
    command: np.ndarray
    torque: np.ndarray
    final_state: np.ndarray
    minima: np.ndarray
    minima_t: np.ndarray
    contact_t: np.ndarray
    status: np.ndarray
    fail_robot: np.ndarray
    fail_time: np.ndarray
    batch: Batch
    encircle_t: np.ndarray
    encircle_tolerance: tuple[float, float] = (1.0, 0.25)
    encircle_t_evader: np.ndarray | None = None
    group: np.ndarray | None = None
    group_final: np.ndarray | None = None

    @property
    def model(self) -> str:
        return self.batch.simulation.model

    def states(self) -> dict[str, np.ndarray]:
        """Recorded states as named arrays ``(B, T, R)``: x, y, theta, v, omega, vx, vy."""
        from .robot import from_native

        a = self.batch.params[:, P_A].reshape((-1,) + (1,) * (self.state.ndim - 2))
        return from_native(self.state, a, self.model)

    def waypoints(self) -> np.ndarray:
        """Waypoints of eq. (19)-(20), shape ``(B, T, R, 2)`` (m)."""
        from .params import P_KWAY as kw

        k = self.batch.params[:, kw][:, None, None, None]
        return self.state[..., :2] + k * self.batch.simulation.dt * self.command

    def scenario(self, b: int = 0) -> Scenario | None:
        """The scenario game ``b`` was built from (``None`` for a hand-packed batch)."""
        return None if self.batch.scenarios is None else self.batch.scenarios[b]

    def metrics(self, b: int = 0) -> dict:
        """Metrics of game ``b``: game metrics, or tracking metrics for an autopilot test."""
        sc = self.scenario(b)
        if sc is not None and sc.kind == "autopilot":
            from .experiments import metrics_a

            return metrics_a(self, b)
        from .metrics import game_metrics

        return game_metrics(self, b)

    def to_dataset(self, b: int = 0):
        """Game ``b``'s trajectory as a labelled :class:`xarray.Dataset` (units in attrs)."""
        from .trajectory import to_dataset

        return to_dataset(self, b, self.scenario(b), self.metrics(b))

    def to_pandas(self, b: int = 0):
        """Game ``b``'s robot trajectories as a long :class:`pandas.DataFrame` (time, robot)."""
        ds = self.to_dataset(b)
        names = [k for k, v in ds.data_vars.items() if v.dims == ("time", "robot")]
        return ds[names].to_dataframe()

    def plot(self, b: int = 0) -> dict:
        """Figures of game ``b`` (matplotlib figures keyed by name; nothing is shown)."""
        from . import plotting as pl

        sc = self.scenario(b)
        if sc is not None and sc.kind == "autopilot":
            return {
                "path_vs_waypoint": pl.plot_path_vs_waypoint(self, b=b),
                "velocity_x": pl.plot_velocity_tracking(self, "x", b=b),
                "velocity_y": pl.plot_velocity_tracking(self, "y", b=b),
            }
        figs = {
            "trajectories": pl.plot_trajectories(
                self, b, title=f"{sc.name if sc else 'game'}: trajectories"
            )
        }
        if self.batch.n_pursuers > 1:
            figs["pursuer_pursuer"] = pl.plot_distances(self, "pursuer_pursuer", b)
        if self.batch.n_pursuers:
            figs["pursuer_evader"] = pl.plot_distances(self, "pursuer_evader", b)
        if self.batch.obs_pos.shape[1] and self.batch.n_pursuers:
            figs["nearest_obstacle"] = pl.plot_distances(self, "nearest_obstacle", b)
        return figs

    def animate(self, path: str | None = None, b: int = 0, **options):
        """Animate game ``b`` (a GIF at ``path`` if given); see :func:`mesc.plotting.animate_game`."""
        from .plotting import animate_game

        return animate_game(self, path, b, **options)

    def check(self) -> None:
        """Raise :class:`SimulationDivergedError` for the first game that blew up."""
        bad = np.flatnonzero(self.status != 0)
        if bad.size:
            b = int(bad[0])
            raise SimulationDivergedError(
                b, self.batch.names[self.fail_robot[b]], float(self.fail_time[b])
            )


def simulate(
    games: Scenario | Batch | list[Scenario],
    *,
    record_every: int | None = None,
    check: bool = True,
    encircle_tolerance: tuple[float, float] = (1.0, 0.25),
    lanes: bool | None = None,
) -> Result:
    """Run a batch of games in compiled code.

    Parameters
    ----------
    games : Scenario, list of Scenario, or Batch
        The games; one scenario is a batch of one.
    record_every : int, optional
        Record the trajectory every this many samples (1: every ``T``); 0 records nothing
        (metrics are still computed online). Default: ``simulation.record_every``.
    check : bool
        Raise :class:`SimulationDivergedError` if any game blew up (default). With
        ``False`` the caller inspects ``Result.status`` (as sweeps do).
    encircle_tolerance : (float, float)
        Tolerances (m) of the encirclement test: every pursuer within ``[0]`` of
        ``delta_it`` from its evader, and its nearest fellow pursuer within ``[1]`` of
        ``delta_ij`` (see ``Result.encircle_t``).
    lanes : bool, optional
        Use the lane-major loop (:mod:`mesc.lanes`: blocks of games advanced together, the
        same numbers bit for bit) or the per-game kernel.  Default: lane-major for batches
        of 16 games or more that it covers (:func:`mesc.lanes.eligible`); ``True`` raises if
        it does not cover the batch, ``False`` always runs game by game.
    """
    if isinstance(games, Scenario):
        batch = Batch.from_scenarios([games])
    elif isinstance(games, Batch):
        batch = games
    else:
        batch = Batch.from_scenarios(list(games))
    if record_every is None:
        record_every = batch.simulation.record_every
    if (
        isinstance(record_every, bool)
        or not isinstance(record_every, (int, np.integer))
        or record_every < 0
    ):
        raise ParameterError(f"`record_every` must be a non-negative integer, got {record_every!r}")
    sim = batch.simulation
    n_steps = sim.n_steps
    bsz, n_r = batch.size, batch.n_robots
    state = to_native(batch.pose, batch.robot.axle_offset, sim.model)
    if sim.model == "full":
        # per-game axle offsets: convert each game with its own a
        for b in range(bsz):
            state[b] = to_native(batch.pose[b], float(batch.params[b, P_A]), sim.model)
    n_rec = n_steps // record_every + 1 if record_every else 0
    rec_state = np.zeros((bsz, n_rec, n_r, 6))
    rec_cmd = np.zeros((bsz, n_rec, n_r, 2))
    rec_tau = np.zeros((bsz, n_rec, n_r, 2))
    mins = np.full((bsz, 3), np.inf)
    mins_t = np.full((bsz, 3), np.nan)
    contact_t = np.full((bsz, 3), np.nan)
    encircle_t = np.full(bsz, np.nan)
    encircle_te = np.full((bsz, n_r - batch.n_pursuers), np.nan)
    rec_grp = np.zeros((bsz, n_rec, batch.n_pursuers), dtype=np.int64)
    group_final = batch.target.copy()
    tol = np.asarray(encircle_tolerance, dtype=float)
    if tol.shape != (2,) or not np.all(np.isfinite(tol)) or np.any(tol <= 0):
        raise ParameterError(
            f"`encircle_tolerance` must be two positive distances (m), got {encircle_tolerance!r}"
        )
    status = np.zeros(bsz, dtype=np.int64)
    fail_robot = np.full(bsz, -1, dtype=np.int64)
    fail_t = np.full(bsz, np.nan)
    from . import lanes as lane_mod

    covered = lane_mod.eligible(batch, int(record_every))
    if lanes and not covered:
        raise ParameterError(
            "`lanes=True` needs record_every = 0, at least one pursuer, one evader on a "
            "schedule, standard or modified ESC, fixed targets, RK4 and one target_velocity "
            "for the whole batch ('measured' with the full model only)"
        )
    use_lanes = covered and (lanes or (lanes is None and bsz >= lane_mod.MIN_BATCH))
    if use_lanes:
        lane_mod.run_lanes(
            batch,
            state,
            n_steps,
            tol,
            mins,
            mins_t,
            contact_t,
            status,
            fail_robot,
            fail_t,
            encircle_t,
        )
        encircle_te[:, 0] = encircle_t
    else:
        _run_batch(
            state, batch.n_pursuers, batch.target, batch.evader_kind, batch.evader_par,
            batch.waypoints, batch.waypoints_n, batch.sched_t, batch.sched_v, batch.sched_n,
            batch.obs_pos, batch.obs_vel, batch.obs_radius, batch.params, n_steps,
            int(record_every), rec_state, rec_cmd, rec_tau, rec_grp, mins, mins_t, contact_t,
            status, fail_robot, fail_t, tol, encircle_t, encircle_te, group_final,
        )  # fmt: skip
    t = np.arange(n_rec) * record_every * sim.dt
    result = Result(
        t, rec_state, rec_cmd, rec_tau, state, np.sqrt(mins), mins_t, contact_t, status,
        fail_robot, fail_t, batch, encircle_t, tuple(float(x) for x in tol), encircle_te, rec_grp,
        group_final,
    )  # fmt: skip
    if check:
        result.check()
    return result
