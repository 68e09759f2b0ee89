"""Pure pursuit (beyond the paper): the classic baseline, ``kind = "pure_pursuit"``.

Each pursuer commands its target's velocity plus a proportional pull towards it,

``u^i = x_t_dot + k_pp (x_t - x^i)``,

clipped to the speed limit like every command.  It ignores the other pursuers and the
obstacles: the reference point against which the formation and avoidance terms of the
MESC are measured (it ends in contact with the evader by construction).

Reference: the proportional pursuit law of classical pursuit guidance, e.g. Shneydor,
*Missile Guidance and Pursuit* (Horwood, 1998), ch. 2 ("pure pursuit").
"""

from __future__ import annotations

from dataclasses import dataclass

from . import _validate as v
from ._jit import kernel, n_lanes
from .controllers import ControllerKind, register_controller
from .params import field_rows
from .stages import target_feedforward


@dataclass(frozen=True)
class PurePursuitParams:
    """Parameters of pure pursuit.

    Attributes
    ----------
    k_pp : float
        Gain of the pull towards the target (1/s).
    """

    k_pp: float = 0.5

    def __post_init__(self) -> None:
        v.positive("controller.k_pp", self.k_pp)


#: Rows of the kind's parameters in ``W.KP``.
KROW = field_rows(PurePursuitParams)


@kernel
def pure_pursuit_stage(S, W, n_p, n_e, k, t, full, measured):
    """The controller stage of ``pure_pursuit`` (contract in :mod:`mesc.controllers`)."""
    for i in range(n_p):
        for ln in range(n_lanes(S.x)):
            ti = n_p + S.grp[i, ln]
            vtx, vty = target_feedforward(S, W, i, ln, measured, full)
            gain = W.KP[KROW.k_pp, ln]
            S.ux[i, ln] = vtx + gain * (S.x[ti, ln] - S.x[i, ln])
            S.uy[i, ln] = vty + gain * (S.y[ti, ln] - S.y[i, ln])


register_controller(
    ControllerKind(
        "pure_pursuit",
        PurePursuitParams,
        pure_pursuit_stage,
        summary="pure pursuit: target velocity plus k_pp times the line of sight",
        reference="Shneydor, Missile Guidance and Pursuit (1998), ch. 2",
    )
)
