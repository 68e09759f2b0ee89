"""Metrics of a game and of experiment A (definitions in docs/interpretation.md).

Distances are centre to centre (m), as in the paper.  Game metrics are computed from the
recorded trajectory; the engine's online minima (``Result.minima``) give the same values
and are what sweeps use.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from ._jit import jit, kept, kernel
from .params import ROW


def distance_series(result, b: int = 0) -> dict[str, np.ndarray]:
    """Distance time series of game ``b``.

    Returns
    -------
    dict
        ``pairs`` list of (i, j) pursuer pairs; ``pursuer_pursuer`` ``(T, n_pairs)``;
        ``pursuer_evader`` ``(T, P, E)``; ``pursuer_obstacle`` ``(T, P, K)`` (centre to
        centre, obstacles at their current positions); ``nearest_obstacle`` ``(T, P)``.
    """
    batch = result.batch
    n_p = batch.n_pursuers
    pos = result.state[b, :, :, :2]
    pairs = list(itertools.combinations(range(n_p), 2))
    pp = (
        np.stack([np.linalg.norm(pos[:, i] - pos[:, j], axis=-1) for i, j in pairs], axis=1)
        if pairs
        else np.zeros((len(result.t), 0))
    )
    pe = np.linalg.norm(pos[:, :n_p, None, :] - pos[:, None, n_p:, :], axis=-1)
    obs = result.obstacles[b]  # as the motion stage moved them
    po = np.linalg.norm(pos[:, :n_p, None, :] - obs[:, None, :, :], axis=-1)
    nearest = po.min(axis=2) if po.shape[2] else np.full(pe.shape[:2], np.inf)
    return {
        "pairs": pairs,
        "pursuer_pursuer": pp,
        "pursuer_evader": pe,
        "pursuer_obstacle": po,
        "nearest_obstacle": nearest,
    }


@kernel
def formation_error_block(x, y, grp, delta_it, delta_ij, err, near):
    """Each pursuer's formation error (m) in a block of games, into ``err`` (P, B):
    ``|d_target - delta_it|`` plus, if it has fellows in its group (the pursuers chasing
    the same evader), ``|d_nearest fellow - delta_ij|`` (the encirclement test's
    distances, docs/interpretation.md section 8).  The one definition: the environments'
    rewards and observations and :func:`formation_errors` call it.

    ``x, y`` (R, B) positions (m, pursuers first), ``grp`` (P, B) evader index per
    pursuer, ``delta_it, delta_ij`` (B,) (m); ``near`` (B,) is scratch.  Inner loops over
    the games, so that they vectorise.
    """
    n_p, nb = grp.shape
    for i in range(n_p):
        for b in range(nb):
            t = n_p + grp[i, b]
            dx = x[i, b] - x[t, b]
            dy = y[i, b] - y[t, b]
            err[i, b] = abs(math.sqrt(dx * dx + dy * dy) - delta_it[b])
            near[b] = math.inf
        for j in range(n_p):
            if j == i:
                continue
            for b in range(nb):
                dx = x[i, b] - x[j, b]
                dy = y[i, b] - y[j, b]
                d = math.sqrt(dx * dx + dy * dy)
                # (kept, -0.0: no write-back selects, which vectorise slowly; mesc._jit.kept)
                nr = kept(near[b])
                near[b] = min(nr, d) if grp[j, b] == grp[i, b] else nr
        for b in range(nb):
            err[i, b] = err[i, b] + (abs(near[b] - delta_ij[b]) if near[b] < math.inf else -0.0)


@jit
def block_formation_errors(x, y, grp, delta_it, delta_ij, err):
    """:func:`formation_error_block` called from Python (its scratch allocated here)."""
    formation_error_block(x, y, grp, delta_it, delta_ij, err, np.empty(grp.shape[1]))


def formation_errors(
    pos: np.ndarray, group: np.ndarray, n_p: int, delta_it: float, delta_ij: float
) -> np.ndarray:
    """Each pursuer's formation error (m), ``(P,)``, of one game
    (:func:`formation_error_block`).

    ``pos`` (R, 2) positions (pursuers first), ``group`` (P,) evader index per pursuer.
    """
    pos = np.asarray(pos, dtype=float)
    grp = np.asarray(group, dtype=np.int64).reshape(n_p, 1)
    err = np.empty((n_p, 1))
    block_formation_errors(
        np.ascontiguousarray(pos[:, 0:1]), np.ascontiguousarray(pos[:, 1:2]), grp,
        np.array([float(delta_it)]), np.array([float(delta_ij)]), err,
    )  # fmt: skip
    return err[:, 0]


def _opt(x: float) -> float | None:
    return None if not math.isfinite(x) else float(x)


def game_metrics(result, b: int = 0) -> dict:
    """Summary metrics of game ``b`` (the keys of ``metrics.json``).

    Minimum distances and their times are the engine's online minima (every sample ``T``,
    whatever was recorded); final distances come from the final state.  Collision flags
    compare centre distances with the sum of the radii (robot ``body_radius``, obstacle
    ``radius``), checked online at every sample.  The formation errors are the RMS
    deviations of the final pursuer-pursuer distances from ``delta_ij`` and of the final
    pursuer-target distances from ``delta_it``.
    """
    batch = result.batch
    p = batch.params[b]
    n_p = batch.n_pursuers
    pos = result.final_state[b, :, :2]
    out: dict = {}
    for key, col in (("pursuer_pursuer", 0), ("pursuer_evader", 1), ("pursuer_obstacle", 2)):
        out[f"min_{key}_m"] = _opt(result.minima[b, col])
        out[f"min_{key}_t_s"] = (
            _opt(result.minima_t[b, col]) if out[f"min_{key}_m"] is not None else None
        )
    pairs = list(itertools.combinations(range(n_p), 2))
    pp_final = np.array([np.linalg.norm(pos[i] - pos[j]) for i, j in pairs])
    group = result.group_final[b]
    same = np.array([group[i] == group[j] for i, j in pairs], dtype=bool)  # formation pairs
    pe_final = np.array([np.linalg.norm(pos[i] - pos[n_p + group[i]]) for i in range(n_p)])
    out["final_pursuer_pursuer_m"] = pp_final.tolist()
    out["final_pursuer_evader_m"] = pe_final.tolist()
    out["duration_s"] = float(batch.simulation.n_steps * batch.simulation.dt)
    for key, col in (("pursuer_pursuer", 0), ("pursuer_evader", 1), ("pursuer_obstacle", 2)):
        out[f"collision_{key}"] = bool(np.isfinite(result.contact_t[b, col]))
    out["collision"] = bool(np.any(np.isfinite(result.contact_t[b])))
    out["encircled"] = bool(np.isfinite(result.encircle_t[b]))
    out["time_to_encircle_s"] = _opt(result.encircle_t[b])
    out["encircle_tolerance_m"] = list(result.encircle_tolerance)
    n_e = batch.n_robots - n_p
    names = batch.names
    if n_e > 1:
        out["evaders"] = [
            {
                "name": names[n_p + e],
                "pursuers": [names[i] for i in range(n_p) if group[i] == e],
                "encircled": bool(np.isfinite(result.encircle_t_evader[b, e])),
                "time_to_encircle_s": _opt(result.encircle_t_evader[b, e]),
            }
            for e in range(n_e)
        ]
    sc = result.scenario(b)
    if n_p and sc is not None and sc.controller.kind in ("standard", "modified"):
        # the paper's laws only: the other kinds balance elsewhere
        from .esc import formation_equilibrium

        sizes = np.bincount(group, minlength=1)
        side, radius = formation_equilibrium(int(sizes.max()), sc.controller)
        out["analytic_pursuer_pursuer_m"] = _opt(side)
        out["analytic_pursuer_evader_m"] = _opt(radius)
    out["formation_error_pursuer_pursuer_m"] = (
        float(np.sqrt(np.mean((pp_final[same] - p[ROW.delta_ij]) ** 2))) if same.any() else None
    )
    out["formation_error_pursuer_evader_m"] = (
        float(np.sqrt(np.mean((pe_final - p[ROW.delta_it]) ** 2))) if pe_final.size else None
    )
    return out


# ---------------------------------------------------------------- experiment A


def step_response_metrics(
    t: np.ndarray,
    response: np.ndarray,
    command: np.ndarray,
    seg_starts: np.ndarray,
    band: float = 0.05,
) -> dict:
    """Settling time and steady-state mean-square error of a piecewise-constant command.

    Parameters
    ----------
    t : ndarray, shape (T,)
        Sample times (s).
    response, command : ndarray, shape (T,)
        Measured velocity and commanded velocity on one axis (m/s).
    seg_starts : ndarray, shape (S,)
        Start times (s) of the command segments (the first is 0).
    band : float
        Settling band as a fraction of the response's own step ``|y_final - y_start|``.

    Returns
    -------
    dict
        ``settling_times_s`` per segment whose command on this axis changes (NaN-free),
        their mean ``settling_time_s``, ``mse`` (mean over those segments and the
        unchanged ones of the per-segment steady-state MSE), ``segments`` used.

    Notes
    -----
    In a segment where the command steps, ``y_final`` is the response at the segment's
    last sample; the settling time is the first time after which ``|y - y_final|`` stays
    within ``band |y_final - y(t0)|``; the steady state is the samples from the settling
    time to the end of the segment.  A segment whose command does not change on this axis
    is steady state as a whole.  The MSE compares response and command.
    """
    edges = list(seg_starts) + [t[-1] + (t[1] - t[0])]
    settle, mses = [], []
    prev_cmd = 0.0
    for s in range(len(seg_starts)):
        mask = (t >= edges[s] - 1e-9) & (t < edges[s + 1] - 1e-9)
        tt, y, c = t[mask] - edges[s], response[mask], command[mask]
        if len(tt) < 2:
            continue
        cmd_value = float(c[0])
        steps = not math.isclose(cmd_value, prev_cmd, abs_tol=1e-12)
        prev_cmd = cmd_value
        if steps:
            y_final = y[-1]
            tol = band * abs(y_final - y[0])
            outside = np.flatnonzero(np.abs(y - y_final) > tol)
            k = 0 if outside.size == 0 else outside[-1] + 1
            settle.append(float(tt[min(k, len(tt) - 1)]))
            mses.append(float(np.mean((y[k:] - c[k:]) ** 2)))
        else:
            mses.append(float(np.mean((y - c) ** 2)))
    return {
        "settling_times_s": settle,
        "settling_time_s": float(np.mean(settle)) if settle else math.nan,
        "mse": float(np.mean(mses)),
    }
