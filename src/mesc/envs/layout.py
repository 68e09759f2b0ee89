"""Observation layout of the environments (one flat float64 vector per agent).

Pursuer ``i`` observes, in this order:

================================  =====================================================
block                             entries
================================  =====================================================
self                              ``x, y, cos th, sin th, v, omega`` (m, -, -, m/s, rad/s)
each evader ``e`` (always seen)   ``dx, dy, vx, vy, cmd_x, cmd_y``: position relative to
                                  the pursuer (m), measured velocity and latest velocity
                                  command (m/s; the ``x_t-dot`` of eq. 29)
each other pursuer ``j``          ``dx, dy, vx, vy, mask``; mask 1 if closer than
(index order, ``j != i``)         ``d_range`` (eq. 30), else 0 and the entries are 0;
                                  a pursuer chasing another evader is seen within
                                  ``r_obs`` instead (it counts as an obstacle,
                                  :mod:`mesc.allocation`)
each obstacle ``k``               ``dx, dy, radius, mask``; mask 1 if closer than
                                  ``r_obs`` (eq. 31)
================================  =====================================================

Evader ``e`` observes ``self``, then every pursuer ``(dx, dy, vx, vy, mask)`` with the mask
for ``d_range``, then the obstacles as above.  Relative positions are ``other - self``.
"""

from __future__ import annotations

import numpy as np

SELF = 6
EVADER = 6
MATE = 5
OBSTACLE = 4


def pursuer_size(n_p: int, n_e: int, n_o: int) -> int:
    """Length of a pursuer's observation."""
    return SELF + EVADER * n_e + MATE * (n_p - 1) + OBSTACLE * n_o


def evader_size(n_p: int, n_o: int) -> int:
    """Length of an evader's observation."""
    return SELF + MATE * n_p + OBSTACLE * n_o


def observe(stepper, last_cmd: np.ndarray) -> list[np.ndarray]:
    """Observation of every robot (engine order: pursuers, then evaders)."""
    from ..params import ROW

    st = stepper.named_state()
    x, y = st["x"], st["y"]
    vx, vy = st["vx"], st["vy"]
    n_p, n_r = stepper.n_p, stepper.n_r
    obs_c = stepper.obstacles_now()
    drange2, robs2 = stepper.p[ROW.d_range2], stepper.p[ROW.r_obs2]
    target = stepper.target
    out = []
    for r in range(n_r):
        parts = [
            x[r],
            y[r],
            np.cos(st["theta"][r]),
            np.sin(st["theta"][r]),
            st["v"][r],
            st["omega"][r],
        ]
        if r < n_p:
            for e in range(n_p, n_r):
                parts += [x[e] - x[r], y[e] - y[r], vx[e], vy[e], last_cmd[e, 0], last_cmd[e, 1]]
            mates = [j for j in range(n_p) if j != r]
        else:
            mates = list(range(n_p))
        for j in mates:
            dx, dy = x[j] - x[r], y[j] - y[r]
            same = r >= n_p or target[j] == target[r]
            seen = dx * dx + dy * dy < (drange2 if same else robs2)
            parts += [dx, dy, vx[j], vy[j], 1.0] if seen else [0.0, 0.0, 0.0, 0.0, 0.0]
        for k in range(obs_c.shape[0]):
            dx, dy = obs_c[k, 0] - x[r], obs_c[k, 1] - y[r]
            seen = dx * dx + dy * dy < robs2
            parts += [dx, dy, stepper.obs_r[k], 1.0] if seen else [0.0, 0.0, 0.0, 0.0]
        out.append(np.array(parts, dtype=np.float64))
    return out
