"""Observations of the environments: relative to the agent, normalised, float32, in [-1, 1].

With ``L`` the batch's ``length_scale`` (m), ``v_max`` the speed of a full action (the speed
limit) and ``w_max`` the turn-rate limit, a relative position ``d = other - self`` (m, earth
frame, the frame of the actions) enters as ``d / (L + |d|)`` (:func:`mesc.envs.batched.bounded`:
linear near the agent, below 1 in norm at any distance), velocities as ``v / v_max`` and
turn rates as ``omega / w_max`` (clipped to [-1, 1]).  Pursuer ``i`` observes, in order:

=============================  ==========================================================
block                          entries
=============================  ==========================================================
self                           ``cos th, sin th, v, omega, vx, vy``
each evader ``e``              ``dx, dy, vx, vy, mine``; ``mine`` 1 if ``e`` is the
                               pursuer's target (always seen)
each other pursuer ``j``       ``dx, dy, vx, vy, seen``; seen if closer than ``d_range``
(index order, ``j != i``)      (eq. 30; a pursuer of another group within ``r_obs``, as
                               an obstacle), else the entries are 0
each obstacle ``k``            ``dx, dy, radius / L, seen``; seen within ``r_obs`` (eq. 31)
time                           the fraction of ``max_cycles`` left
=============================  ==========================================================

Evader ``e`` observes ``self``, every pursuer ``(dx, dy, vx, vy, seen)`` (seen within the
batch's ``evader_sight``, default everywhere), the obstacles as above, and the time.

Imperfect sensing (``[sensing]``): a pursuer observes what its controller measures at that
sample (:meth:`mesc.envs.batched.GameBatch.sensed`): every position (its own, the other
robots', the obstacles') is the measured one, so are ``seen`` and the distances, and an
evader's velocity is the measured target velocity where the controller feeds one forward
(``target_velocity = "measured"``).  Its self block (odometry) and the other pursuers'
velocities are true; so is everything an evader observes ("sensing concerns the
pursuers").
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .._jit import jit, kernel
from ..params import ROW

SELF = 6
EVADER = 5
MATE = 5
OBSTACLE = 4
TIME = 1


def pursuer_size(n_p: int, n_e: int, n_o: int) -> int:
    """Length of a pursuer's observation."""
    return SELF + EVADER * n_e + MATE * (n_p - 1) + OBSTACLE * n_o + TIME


def evader_size(n_p: int, n_o: int) -> int:
    """Length of an evader's observation."""
    return SELF + MATE * n_p + OBSTACLE * n_o + TIME


def observe(gb, robots=None, *, true_state: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Observations of the batch ``gb`` (:class:`~mesc.envs.batched.GameBatch`) for the
    robots ``robots`` (engine indices; default all): the pursuers among them
    ``(B, n, pursuer_size)`` and the evaders ``(B, m, evader_size)``, float32, in the order
    given (one compiled pass over the block's arrays).  The pursuers' observations see the
    measurements (module docstring), or the true state with ``true_state``."""
    st = gb._st
    S, W = st.S, st.W
    B, n_p, n_e, n_o = gb.num_envs, gb.n_p, gb.n_e, gb.n_o
    if robots is not None and type(robots) is not tuple:
        robots = tuple(int(r) for r in robots)
    rp, re = _rows(n_p, gb.n_r, robots)
    out_p = np.empty((B, rp.size, pursuer_size(n_p, n_e, n_o)), dtype=np.float32)
    out_e = np.empty((B, re.size, evader_size(n_p, n_o)), dtype=np.float32)
    if rp.size and not true_state:
        px, py, pox, poy, pvx, pvy = gb.sensed()
    else:
        none = np.empty((0, B))
        px, py, pox, poy, pvx, pvy = S.x, S.y, S.ox, S.oy, none, none
    _observe(
        S.x, S.y, S.th, S.q3, S.q4, S.q5, st.full, W.P[ROW.axle_offset], S.grp, S.ox, S.oy,
        W.orad, W.P[ROW.d_range2], W.P[ROW.r_obs2], gb.evader_sight2, gb.length_scale, gb.vmax,
        gb.wmax, gb.steps, gb.max_cycles, rp, re, out_p, out_e, px, py, pox, poy, pvx, pvy,
    )  # fmt: skip
    return out_p, out_e


@functools.lru_cache(maxsize=64)
def _rows(n_p: int, n_r: int, robots: tuple[int, ...] | None) -> tuple[np.ndarray, np.ndarray]:
    """The observing pursuers' and evaders' engine rows of ``robots`` (None: all), read-only
    (the same few are asked for at every step)."""
    rows = np.arange(n_r) if robots is None else np.asarray(robots, dtype=np.int64).reshape(-1)
    rp, re = rows[rows < n_p], rows[rows >= n_p]
    rp.setflags(write=False)
    re.setflags(write=False)
    return rp, re


@kernel
def _unit(v):
    return min(max(v, -1.0), 1.0)


@jit
def _observe(x, y, th, q3, q4, q5, full, a_off, grp, ox, oy, orad, drange2, robs2, sight2, L,
             vmax, wmax, steps, max_cycles, rp, re, out_p, out_e, px, py, pox, poy, pvx,
             pvy):  # fmt: skip
    """The observation table of the module docstring, game by game, of the pursuers ``rp``
    into ``out_p`` and the evaders ``re`` into ``out_e``.  The pursuers see the robot
    positions ``px, py`` (R, B), the obstacle centres ``pox, poy`` (K, B) (m) and, unless
    they are empty (0, B), the evaders' velocities ``pvx, pvy`` (E, B) (m/s); the evaders
    the true ``x, y, ox, oy``."""
    n_r, nb = x.shape
    n_p = grp.shape[0]
    n_e = n_r - n_p
    n_o = ox.shape[0]
    vx = np.empty(n_r)
    vy = np.empty(n_r)
    measured_v = pvx.shape[0] > 0
    for b in range(nb):
        a = a_off[b]
        for r in range(n_r):  # earth-frame velocities (the full model's states)
            if full:
                xd = q3[r, b]
                yd = q4[r, b]
            else:
                c = math.cos(th[r, b])
                s = math.sin(th[r, b])
                xd = c * q3[r, b] - a * s * q4[r, b]
                yd = s * q3[r, b] + a * c * q4[r, b]
            vx[r] = _unit(xd / vmax)
            vy[r] = _unit(yd / vmax)
        for row in range(rp.shape[0] + re.shape[0]):
            if row < rp.shape[0]:
                r = rp[row]
                out = out_p[b, row]
            else:
                r = re[row - rp.shape[0]]
                out = out_e[b, row - rp.shape[0]]
            X, Y, OX, OY = (px, py, pox, poy) if r < n_p else (x, y, ox, oy)
            c = math.cos(th[r, b])
            s = math.sin(th[r, b])
            if full:
                v = c * q3[r, b] + s * q4[r, b]
                w = q5[r, b]
            else:
                v = q3[r, b]
                w = q4[r, b]
            out[0] = c
            out[1] = s
            out[2] = _unit(v / vmax)
            out[3] = _unit(w / wmax)
            out[4] = vx[r]
            out[5] = vy[r]
            j = SELF
            if r < n_p:
                for e in range(n_e):
                    dx = X[n_p + e, b] - X[r, b]
                    dy = Y[n_p + e, b] - Y[r, b]
                    f = 1.0 / (L + math.sqrt(dx * dx + dy * dy))
                    out[j] = dx * f
                    out[j + 1] = dy * f
                    if measured_v:
                        out[j + 2] = _unit(pvx[e, b] / vmax)
                        out[j + 3] = _unit(pvy[e, b] / vmax)
                    else:
                        out[j + 2] = vx[n_p + e]
                        out[j + 3] = vy[n_p + e]
                    out[j + 4] = 1.0 if grp[r, b] == e else 0.0
                    j += EVADER
            for m in range(n_p):
                if m == r:
                    continue
                dx = X[m, b] - X[r, b]
                dy = Y[m, b] - Y[r, b]
                d2 = dx * dx + dy * dy
                if r < n_p:
                    seen = d2 < (drange2[b] if grp[m, b] == grp[r, b] else robs2[b])
                else:
                    seen = d2 < sight2
                if seen:
                    f = 1.0 / (L + math.sqrt(d2))
                    out[j] = dx * f
                    out[j + 1] = dy * f
                    out[j + 2] = vx[m]
                    out[j + 3] = vy[m]
                    out[j + 4] = 1.0
                else:
                    for q in range(MATE):
                        out[j + q] = 0.0
                j += MATE
            out[j : j + OBSTACLE * n_o] = 0.0  # the unseen ones' (most): one fill
            for k in range(n_o):
                dx = OX[k, b] - X[r, b]
                dy = OY[k, b] - Y[r, b]
                d2 = dx * dx + dy * dy
                if d2 < robs2[b]:
                    f = 1.0 / (L + math.sqrt(d2))
                    out[j] = dx * f
                    out[j + 1] = dy * f
                    out[j + 2] = min(orad[k, b] / L, 1.0)
                    out[j + 3] = 1.0
                j += OBSTACLE
            out[j] = min(max(1.0 - steps[b] / max_cycles, 0.0), 1.0)  # the time left
