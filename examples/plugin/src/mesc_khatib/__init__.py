"""Example mesc plug-ins (see docs/plugins.md of mesc).

* ``khatib``: pursuers steered by an artificial potential field, Khatib, "Real-time
  obstacle avoidance for manipulators and mobile robots", Int. J. Robotics Research 5(1),
  90-98 (1986): a linear attraction to a goal point (here the point at ``standoff`` from
  the target on the pursuer's line of sight, so that the team surrounds the target rather
  than hits it) and the FIRAS repulsion ``eta (1/rho - 1/rho0) / rho^2`` from every
  neighbour and obstacle closer than ``rho0`` (``rho``: distance to its surface).
* ``nearest_escape``: an evader that runs directly away from the nearest pursuer within
  ``range`` at ``speed``, the optimal evasion of the simple-motion pursuit game against one
  faster pursuer (Isaacs, *Differential Games*, Wiley 1965, ch. 1), and otherwise follows
  its schedule.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

from mesc.plugins import evader_strategy, pairwise_controller, rows


@dataclass(frozen=True)
class KhatibParams:
    """Parameters of the potential-field pursuers.

    Attributes
    ----------
    k_att : float
        Gain of the attraction to the goal point (1/s).
    standoff : float
        Distance of the goal point from the target (m).
    eta : float
        Gain of the FIRAS repulsion (m^3/s).
    rho0 : float
        Range of the repulsion, from the surface of what repels (m).
    """

    k_att: float = 0.5
    standoff: float = 3.0
    eta: float = 2.0
    rho0: float = 2.0

    def __post_init__(self) -> None:
        for name in ("k_att", "standoff", "eta", "rho0"):
            value = getattr(self, name)
            if not (isinstance(value, float | int) and math.isfinite(value) and value > 0):
                raise ValueError(f"`controller.{name}` must be a positive number, got {value!r}")


K = rows(KhatibParams)


@njit
def _firas(x, y, ox, oy, d, rho, p):
    """FIRAS repulsion from a point at centre distance ``d`` whose surface is ``rho`` away."""
    rho = max(rho, 1e-3)  # touching: the strongest push the speed limit lets through
    if rho >= p[K.rho0] or d == 0.0:
        return 0.0, 0.0
    mag = p[K.eta] * (1.0 / rho - 1.0 / p[K.rho0]) / (rho * rho)
    return mag * (x - ox) / d, mag * (y - oy) / d


@njit
def khatib_target(x, y, vx, vy, tx, ty, tvx, tvy, d, t, p):
    """The target's velocity plus the attraction to the goal point at ``standoff``."""
    dx = x - tx
    dy = y - ty
    if d > 0.0:
        gx = tx + p[K.standoff] * dx / d
        gy = ty + p[K.standoff] * dy / d
    else:
        gx, gy = tx + p[K.standoff], ty
    return tvx + p[K.k_att] * (gx - x), tvy + p[K.k_att] * (gy - y)


@njit
def khatib_neighbour(x, y, xj, yj, d, p):
    """Repulsion from a fellow pursuer (a point: its surface is its centre)."""
    return _firas(x, y, xj, yj, d, d, p)


@njit
def khatib_obstacle(x, y, ox, oy, d, radius, p):
    """Repulsion from an obstacle of ``radius``."""
    return _firas(x, y, ox, oy, d, d - radius, p)


KHATIB = pairwise_controller(
    "khatib",
    KhatibParams,
    khatib_target,
    khatib_neighbour,
    khatib_obstacle,
    summary="artificial potential field: attraction to a standoff point, FIRAS repulsion",
    reference="Khatib, Int. J. Robotics Research 5(1), 90-98 (1986)",
)


@dataclass(frozen=True)
class NearestEscapeParams:
    """Parameters of the nearest-pursuer escape.

    Attributes
    ----------
    speed : float
        Escape speed (m/s).
    range : float
        The evader reacts to pursuers closer than this (m).
    """

    speed: float = 1.8
    range: float = 12.0

    def __post_init__(self) -> None:
        for name in ("speed", "range"):
            value = getattr(self, name)
            if not (isinstance(value, float | int) and math.isfinite(value) and value > 0):
                raise ValueError(
                    f"`nearest_escape.{name}` must be a positive number, got {value!r}"
                )


E = rows(NearestEscapeParams)


@njit
def nearest_escape(x, y, X, Y, n_p, ln, base_vx, base_vy, p):
    """Away from the nearest pursuer within ``range`` at ``speed``; else the schedule."""
    best = p[E.range] * p[E.range]
    bx = 0.0
    by = 0.0
    for j in range(n_p):
        dx = x - X[j, ln]
        dy = y - Y[j, ln]
        d2 = dx * dx + dy * dy
        if 0.0 < d2 < best:
            best, bx, by = d2, dx, dy
    if bx == 0.0 and by == 0.0:
        return base_vx, base_vy
    s = p[E.speed] / math.sqrt(best)
    return bx * s, by * s


NEAREST_ESCAPE = evader_strategy(
    "nearest_escape", NearestEscapeParams, nearest_escape, uses_motion=True
)
