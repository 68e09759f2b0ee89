"""Robust MESC (beyond the paper): the modified ESC with its weaknesses repaired.

The faithful law (:mod:`mesc.esc`, eq. 29-31) has, as the Monte Carlo shows
(``docs/montecarlo.md``), jumps at the gates ``d_range`` and ``r_obs``, initial commands
of 15-20 m/s whose far-field attraction swamps every repulsion once clipped to the speed
limit, a repulsion ``(x_i - x_j)(d - delta)`` that vanishes at zero distance, and symmetric
local minima in front of obstacles.  The robust controller kind (``kind = "robust"``)
keeps the same potentials and adds, each a parameter of :class:`~mesc.params.EscParams`:

1. **smooth gates**: the steps ``K^mod``, ``K^obs`` become ``w(d) = s^2 (3 - 2 s)``,
   ``s = clip((R - d) / gate_width, 0, 1)`` (C1-continuous, 1 inside ``R - gate_width``);
2. **centred, saturated attraction**: the target pull ``(k K_at d + centering_gain)(d - delta_it)``
   along the line to the target (the faithful pull plus a spring that centres the formation on
   the evader, whose faithful stiffness is only ~0.03 1/s) is saturated smoothly at
   ``attraction_limit`` (m/s), ``a / sqrt(1 + a^2 / attraction_limit^2)``;
3. **bounded barriers**: within ``barrier_range`` (m) of contact with another robot or an
   obstacle's surface, a push ``barrier_gain (1/(g + barrier_softening) - 1/(barrier_range +
   barrier_softening)) (barrier_range - g) / barrier_range`` along the line of centres (``g``
   the gap, clipped at 0): C1 at the range, bounded at contact, so it cannot chatter;
4. **approach-only obstacle term**: the gated eq. (31) repulsion cancels only the command's
   component towards the obstacle (at most its own size), so pursuers slide past obstacles
   instead of being pushed back into the pockets between them;
5. **tie-breaking**: the sum ``P`` of the obstacle pushes gets a tangential part ``swirl |P|``
   on the side the command already leans to (counter-clockwise on a tie; the side blends
   over a tangential command of ``tie_speed`` m/s), one side for all obstacles so that the
   swirls of two obstacles cannot cancel in a pocket.

The command is ``x_t_dot + a + (gated pair terms of eq. 30) + robot barriers`` followed by
the obstacle terms (4, 5), a pure function of the current positions, clipped to the robot
speed limit like every command (stateless: the engine passes nothing new).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from . import _validate as v
from ._jit import kernel, n_lanes
from .controllers import ControllerKind, register_controller
from .esc import attraction_repulsion
from .params import ROW, field_rows
from .stages import target_feedforward


@dataclass(frozen=True)
class RobustParams:
    """Parameters of the robust MESC (``[controller]`` fields with ``kind = "robust"``).

    Attributes
    ----------
    gate_width : float
        Width of the smooth gates (m).
    attraction_limit : float
        Limit of the target attraction (m/s).
    barrier_gain, barrier_range : float
        Barrier gain (m^2/s) and range (m).
    swirl : float
        Tangential share of the obstacle push.
    centering_gain : float
        Stiffness of the spring ``centering_gain (d - delta_it)`` added to the target term
        (1/s).
    barrier_softening : float
        Offset (m) added to the gap in the barrier ``1/(gap + barrier_softening)``.
    tie_speed : float
        Tangential command speed (m/s) over which the swirl's side blends.
    """

    gate_width: float = 2.0
    attraction_limit: float = 2.5
    barrier_gain: float = 1.0
    barrier_range: float = 2.0
    swirl: float = 0.6
    centering_gain: float = 0.5
    barrier_softening: float = 0.25
    tie_speed: float = 0.2

    def __post_init__(self) -> None:
        for name in ("gate_width", "attraction_limit", "barrier_range"):
            v.positive(f"controller.{name}", getattr(self, name))
        v.non_negative("controller.barrier_gain", self.barrier_gain)
        v.non_negative("controller.swirl", self.swirl)
        v.non_negative("controller.centering_gain", self.centering_gain)
        v.positive("controller.barrier_softening", self.barrier_softening)
        v.positive("controller.tie_speed", self.tie_speed)


#: Rows of the robust kind's parameters in ``W.KP``.
KROW = field_rows(RobustParams)


@kernel
def smooth_gate(d, reach, width):
    """``w(d)``: 1 for ``d <= reach - width``, 0 for ``d >= reach``, smoothstep between."""
    if d >= reach:
        return 0.0
    if d <= reach - width:
        return 1.0
    s = (reach - d) / width
    return s * s * (3.0 - 2.0 * s)


@kernel
def barrier(gap, reach, gain, soft):
    """Barrier push (m/s) at ``gap`` (m) from contact, 0 beyond ``reach``, C1 there.

    ``gain (1/(g + soft) - 1/(reach + soft)) (reach - g) / reach`` with ``g = max(gap, 0)``:
    bounded by ``gain / soft`` at contact, slope bounded by about ``2 gain / soft^2``.
    """
    if gap >= reach:
        return 0.0
    g = max(gap, 0.0)
    return gain * (1.0 / (g + soft) - 1.0 / (reach + soft)) * (reach - g) / reach


@kernel
def robust_command(S, W, i, ln, vtx, vty):
    """Command (m/s, before the speed limit) of pursuer ``i`` in lane ``ln`` under the
    robust MESC (the module docstring), from the block's positions: robots ``S.x, S.y``
    (pursuers first, then evaders), groups ``S.grp`` (pursuers of other groups count as
    obstacles, as in :func:`mesc.esc.esc_gradient`), obstacles ``S.ox, S.oy`` with radii
    ``W.orad``; ``(vtx, vty)`` the target's feed-forward."""
    P = W.P
    KP = W.KP
    n_pursuers = S.grp.shape[0]
    ti = n_pursuers + S.grp[i, ln]
    k = P[ROW.k, ln]
    body = P[ROW.body_radius, ln]
    width = KP[KROW.gate_width, ln]
    breach = KP[KROW.barrier_range, ln]
    bgain = KP[KROW.barrier_gain, ln]
    soft = KP[KROW.barrier_softening, ln]
    xi = S.x[i, ln]
    yi = S.y[i, ln]
    # 2. saturated attraction to the target
    dx = xi - S.x[ti, ln]
    dy = yi - S.y[ti, ln]
    d = math.sqrt(dx * dx + dy * dy)
    h = attraction_repulsion(d, P[ROW.delta_it, ln])
    # faithful radial pull k K_at d (d - delta) plus the centring spring c (d - delta)
    a = (k * P[ROW.k_at, ln] * d + KP[KROW.centering_gain, ln]) * h
    lim = KP[KROW.attraction_limit, ln]
    sat = 1.0 / math.sqrt(1.0 + a * a / (lim * lim))
    ux = vtx
    uy = vty
    if d > 0.0:
        ux -= a * sat * dx / d
        uy -= a * sat * dy / d
    # 3. barrier against every other robot (pursuers and evaders)
    n_r = S.x.shape[0]
    d_range2 = P[ROW.d_range2, ln]
    for j in range(n_r):
        if j == i:
            continue
        dx = xi - S.x[j, ln]
        dy = yi - S.y[j, ln]
        d = math.sqrt(dx * dx + dy * dy)
        if d > 0.0:
            push = barrier(d - 2.0 * body, breach, bgain, soft) / d
            ux += push * dx
            uy += push * dy
        # 1. smoothly gated pair term of eq. (30); other groups' pursuers as obstacles
        if j < n_pursuers:
            if S.grp[j, ln] == S.grp[i, ln]:
                w = smooth_gate(d, math.sqrt(d_range2), width) if math.isfinite(d_range2) else 1.0
                g = k * P[ROW.k_aa, ln] * w * attraction_repulsion(d, P[ROW.delta_ij, ln])
            else:
                w = smooth_gate(d, math.sqrt(P[ROW.r_obs2, ln]), width)
                g = k * P[ROW.k_ao, ln] * w * attraction_repulsion(d, P[ROW.delta_ik, ln])
            if w > 0.0:
                ux -= g * dx
                uy -= g * dy
    # obstacles: the gated term of eq. (31) cancels only the approach (up to its size),
    # the barrier pushes out; their sum P is then turned, by the swirl, to one common side
    r_obs = math.sqrt(P[ROW.r_obs2, ln])
    u0x = ux
    u0y = uy
    px = 0.0
    py = 0.0
    for o in range(S.ox.shape[0]):
        dx = xi - S.ox[o, ln]
        dy = yi - S.oy[o, ln]
        d = math.sqrt(dx * dx + dy * dy)
        if d <= 0.0:
            continue
        nx = dx / d
        ny = dy / d
        push = barrier(d - W.orad[o, ln] - body, breach, bgain, soft)
        w = smooth_gate(d, r_obs, width)
        if w > 0.0:
            rep = max(
                -k * P[ROW.k_ao, ln] * w * d * attraction_repulsion(d, P[ROW.delta_ik, ln]), 0.0
            )
            push += min(rep, max(-(ux * nx + uy * ny), 0.0))
        ux += push * nx
        uy += push * ny
        px += push * nx
        py += push * ny
    pn = math.sqrt(px * px + py * py)
    if pn > 0.0:
        # the side of P that the command leans to (counter-clockwise on a tie), smoothly
        ct = (u0y * px - u0x * py) / pn
        side = min(max(1.0 + 2.0 * ct / KP[KROW.tie_speed, ln], -1.0), 1.0)
        sw = KP[KROW.swirl, ln] * side
        ux -= sw * py
        uy += sw * px
    return ux, uy


@kernel
def robust_stage(S, W, n_p, n_e, k, t, full, measured):
    """The controller stage of the kind ``robust`` (contract in :mod:`mesc.controllers`)."""
    for i in range(n_p):
        for ln in range(n_lanes(S.x)):
            vtx, vty = target_feedforward(S, W, i, ln, measured, full)
            S.ux[i, ln], S.uy[i, ln] = robust_command(S, W, i, ln, vtx, vty)


register_controller(
    ControllerKind(
        "robust",
        RobustParams,
        robust_stage,
        summary="robust MESC: smooth gates, saturated attraction, bounded barriers, swirl",
        reference="mesc (beyond the paper); docs/extensions.md",
    )
)
