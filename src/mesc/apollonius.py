"""Apollonius (constant-bearing) interception (beyond the paper), ``kind = "apollonius"``.

Each pursuer heads at ``speed`` for the point where it meets its target if the target
keeps its velocity ``v_t``: the first time ``tau > 0`` with

``|x_t + v_t tau - x^i| = speed tau``

(the point lies on the Apollonius circle of the two speeds), so the command is
``u^i = (x_t + v_t tau - x^i) / tau``, of magnitude ``speed``.  With ``r = x_t - x^i``:
``(|v_t|^2 - speed^2) tau^2 + 2 (r . v_t) tau + |r|^2 = 0``.  Where no such point exists
(a faster target running away) it heads straight at the target at ``speed``.  This is the
parallel-navigation law that is optimal for a pursuer faster than a target moving in a
straight line; like pure pursuit it ignores the other robots and the obstacles.

References: Isaacs, *Differential Games* (Wiley, 1965), the "two-car"/"isotropic rocket"
interception and the Apollonius circle; Shneydor, *Missile Guidance and Pursuit* (1998),
ch. 5 ("parallel navigation").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from . import _validate as v
from ._jit import kernel, n_lanes
from .controllers import ControllerKind, register_controller
from .params import field_rows
from .stages import target_feedforward


@dataclass(frozen=True)
class ApolloniusParams:
    """Parameters of the interception law.

    Attributes
    ----------
    speed : float
        The pursuer's interception speed (m/s); keep it at or below the speed limit.
    """

    speed: float = 2.5

    def __post_init__(self) -> None:
        v.positive("controller.speed", self.speed)


#: Rows of the kind's parameters in ``W.KP``.
KROW = field_rows(ApolloniusParams)


@kernel
def intercept_time(rx, ry, vx, vy, speed):
    """Smallest ``tau > 0`` (s) with ``|r + v tau| = speed tau``; ``inf`` if none."""
    a = vx * vx + vy * vy - speed * speed
    b = rx * vx + ry * vy  # half the linear coefficient
    c = rx * rx + ry * ry
    if c == 0.0:
        return 0.0
    if abs(a) < 1e-12 * (speed * speed):  # equal speeds: one root
        return -c / (2.0 * b) if b < 0.0 else math.inf
    disc = b * b - a * c
    if disc < 0.0:
        return math.inf
    sq = math.sqrt(disc)
    t1 = (-b - sq) / a
    t2 = (-b + sq) / a
    lo = min(t1, t2)
    hi = max(t1, t2)
    if lo > 0.0:
        return lo
    return hi if hi > 0.0 else math.inf


@kernel
def apollonius_stage(S, W, n_p, n_e, k, t, full, measured):
    """The controller stage of ``apollonius`` (contract in :mod:`mesc.controllers`)."""
    for i in range(n_p):
        for ln in range(n_lanes(S.x)):
            ti = n_p + S.grp[i, ln]
            vtx, vty = target_feedforward(S, W, i, ln, measured, full)
            speed = W.KP[KROW.speed, ln]
            rx = S.x[ti, ln] - S.x[i, ln]
            ry = S.y[ti, ln] - S.y[i, ln]
            tau = intercept_time(rx, ry, vtx, vty, speed)
            if tau == 0.0:
                S.ux[i, ln] = vtx
                S.uy[i, ln] = vty
            elif math.isfinite(tau):
                S.ux[i, ln] = (rx + vtx * tau) / tau
                S.uy[i, ln] = (ry + vty * tau) / tau
            else:  # no interception point: straight at the target
                d = math.sqrt(rx * rx + ry * ry)
                S.ux[i, ln] = speed * rx / d
                S.uy[i, ln] = speed * ry / d


register_controller(
    ControllerKind(
        "apollonius",
        ApolloniusParams,
        apollonius_stage,
        summary="constant-bearing interception at `speed` (the Apollonius-circle point)",
        reference="Isaacs, Differential Games (1965); Shneydor (1998), ch. 5",
    )
)
