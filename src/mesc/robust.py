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

from ._jit import kernel
from .esc import attraction_repulsion
from .params import (
    P_ATT_LIM,
    P_BAR_K,
    P_BAR_R,
    P_BAR_SOFT,
    P_BODY_R,
    P_CENTER,
    P_DIJ,
    P_DIK,
    P_DIT,
    P_DRANGE,
    P_GATE_W,
    P_KAA,
    P_KAO,
    P_KAT,
    P_KESC,
    P_ROBS,
    P_SWIRL,
    P_TIE,
)  # fmt: skip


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
def robust_command(i, pos, n_pursuers, group, ti, vtx, vty, obs, obs_r, n_obs, p):
    """Command (m/s, before the speed limit) of pursuer ``i`` under the robust MESC.

    ``pos`` (R, >=2) robot positions (pursuers first, then evaders), ``ti`` the row of the
    pursuer's target, ``group`` (P,) the evader each pursuer chases (pursuers of other groups
    count as obstacles, as in :func:`mesc.esc.esc_gradient`), ``obs`` (K, >=2) obstacle centres
    and ``obs_r`` their radii (m).
    """
    k = p[P_KESC]
    body = p[P_BODY_R]
    width = p[P_GATE_W]
    breach = p[P_BAR_R]
    bgain = p[P_BAR_K]
    soft = p[P_BAR_SOFT]
    xi = pos[i, 0]
    yi = pos[i, 1]
    # 2. saturated attraction to the target
    dx = xi - pos[ti, 0]
    dy = yi - pos[ti, 1]
    d = math.sqrt(dx * dx + dy * dy)
    h = attraction_repulsion(d, p[P_DIT])
    # faithful radial pull k K_at d (d - delta) plus the centring spring c (d - delta)
    a = (k * p[P_KAT] * d + p[P_CENTER]) * h
    lim = p[P_ATT_LIM]
    sat = 1.0 / math.sqrt(1.0 + a * a / (lim * lim))
    ux = vtx
    uy = vty
    if d > 0.0:
        ux -= a * sat * dx / d
        uy -= a * sat * dy / d
    # 3. barrier against every other robot (pursuers and evaders)
    n_r = pos.shape[0]
    for j in range(n_r):
        if j == i:
            continue
        dx = xi - pos[j, 0]
        dy = yi - pos[j, 1]
        d = math.sqrt(dx * dx + dy * dy)
        if d > 0.0:
            push = barrier(d - 2.0 * body, breach, bgain, soft) / d
            ux += push * dx
            uy += push * dy
        # 1. smoothly gated pair term of eq. (30); other groups' pursuers as obstacles
        if j < n_pursuers:
            if group[j] == group[i]:
                w = (
                    smooth_gate(d, math.sqrt(p[P_DRANGE]), width)
                    if math.isfinite(p[P_DRANGE])
                    else 1.0
                )
                g = k * p[P_KAA] * w * attraction_repulsion(d, p[P_DIJ])
            else:
                w = smooth_gate(d, math.sqrt(p[P_ROBS]), width)
                g = k * p[P_KAO] * w * attraction_repulsion(d, p[P_DIK])
            if w > 0.0:
                ux -= g * dx
                uy -= g * dy
    # obstacles: the gated term of eq. (31) cancels only the approach (up to its size),
    # the barrier pushes out; their sum P is then turned, by the swirl, to one common side
    r_obs = math.sqrt(p[P_ROBS])
    u0x = ux
    u0y = uy
    px = 0.0
    py = 0.0
    for o in range(n_obs):
        dx = xi - obs[o, 0]
        dy = yi - obs[o, 1]
        d = math.sqrt(dx * dx + dy * dy)
        if d <= 0.0:
            continue
        nx = dx / d
        ny = dy / d
        push = barrier(d - obs_r[o] - body, breach, bgain, soft)
        w = smooth_gate(d, r_obs, width)
        if w > 0.0:
            rep = max(-k * p[P_KAO] * w * d * attraction_repulsion(d, p[P_DIK]), 0.0)
            push += min(rep, max(-(ux * nx + uy * ny), 0.0))
        ux += push * nx
        uy += push * ny
        px += push * nx
        py += push * ny
    pn = math.sqrt(px * px + py * py)
    if pn > 0.0:
        # the side of P that the command leans to (counter-clockwise on a tie), smoothly
        ct = (u0y * px - u0x * py) / pn
        side = min(max(1.0 + 2.0 * ct / p[P_TIE], -1.0), 1.0)
        sw = p[P_SWIRL] * side
        ux -= sw * py
        uy += sw * px
    return ux, uy
