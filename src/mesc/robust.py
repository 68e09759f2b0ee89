"""Robust MESC (beyond the paper): the modified ESC with its weaknesses repaired.

The faithful law (:mod:`mesc.esc`, eq. 29-31) has, as the Monte Carlo shows
(``docs/montecarlo.md``), jumps at the gates ``d_range`` and ``r_obs``, initial commands
of 15-20 m/s whose far-field attraction swamps every repulsion once clipped to the speed
limit, a repulsion ``(x_i - x_j)(d - delta)`` that vanishes at zero distance, and symmetric
local minima in front of obstacles.  The robust controller kind (``kind = "robust"``)
keeps the same potentials and adds, each a parameter of :class:`~mesc.params.EscParams`:

1. **smooth gates**: the steps ``K^mod``, ``K^obs`` become ``w(d) = s^2 (3 - 2 s)``,
   ``s = clip((R - d) / gate_width, 0, 1)`` (C1-continuous, 1 inside ``R - gate_width``);
2. **saturated attraction**: the target term's command ``a = -k K_at (x_i - x_t)(d - delta)``
   becomes ``a / sqrt(1 + |a|^2 / attraction_limit^2)``, so that near repulsions are not
   scaled away by the speed limit;
3. **barriers**: within ``barrier_range`` (m) of contact with another pursuer, an evader or
   an obstacle's surface, a push ``barrier_gain (1/g - 1/barrier_range)`` (m/s) along the
   line of centres, with ``g`` the gap to contact (centre distance minus the radii);
4. **tie-breaking**: each obstacle push gets a tangential part ``swirl`` times as large,
   turning counter-clockwise, so a pursuer cannot stall in a symmetric minimum.

The command is ``x_t_dot + a + (gated pair and obstacle terms of eq. 30-31) + barriers``,
clipped to the robot speed limit like every command.
"""

from __future__ import annotations

import math

from ._jit import kernel
from .esc import attraction_repulsion
from .params import (
    P_ATT_LIM,
    P_BAR_K,
    P_BAR_R,
    P_BODY_R,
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
def barrier(gap, reach, gain):
    """Barrier push (m/s) at ``gap`` (m) from contact: ``gain (1/gap - 1/reach)``, 0 beyond."""
    if gap >= reach:
        return 0.0
    g = max(gap, 1e-3)  # contact itself: a large, finite push
    return gain * (1.0 / g - 1.0 / reach)


@kernel
def robust_command(i, pos, n_pursuers, group, ti, vtx, vty, obs, obs_r, n_obs, p):
    """Command (m/s, before the speed limit) of pursuer ``i`` under the robust MESC.

    ``pos`` (R, >=2) robot positions (pursuers first, then evaders), ``ti`` the row of the
    pursuer's target, ``group`` (P,) the evader each pursuer chases (pursuers of other groups
    count as obstacles, as in :func:`mesc.esc.esc_gradient`), ``obs`` (K, >=2) obstacle centres and ``obs_r`` their radii (m).
    """
    k = p[P_KESC]
    body = p[P_BODY_R]
    width = p[P_GATE_W]
    breach = p[P_BAR_R]
    bgain = p[P_BAR_K]
    xi = pos[i, 0]
    yi = pos[i, 1]
    # 2. saturated attraction to the target
    dx = xi - pos[ti, 0]
    dy = yi - pos[ti, 1]
    d = math.sqrt(dx * dx + dy * dy)
    h = attraction_repulsion(d, p[P_DIT])
    ax = -k * p[P_KAT] * dx * h
    ay = -k * p[P_KAT] * dy * h
    lim = p[P_ATT_LIM]
    sat = 1.0 / math.sqrt(1.0 + (ax * ax + ay * ay) / (lim * lim))
    ux = vtx + ax * sat
    uy = vty + ay * sat
    # 3. barrier against every other robot (pursuers and evaders)
    n_r = pos.shape[0]
    for j in range(n_r):
        if j == i:
            continue
        dx = xi - pos[j, 0]
        dy = yi - pos[j, 1]
        d = math.sqrt(dx * dx + dy * dy)
        if d > 0.0:
            push = barrier(d - 2.0 * body, breach, bgain) / d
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
    # obstacles: gated term of eq. (31), barrier, and the swirl
    r_obs = math.sqrt(p[P_ROBS])
    swirl = p[P_SWIRL]
    for o in range(n_obs):
        dx = xi - obs[o, 0]
        dy = yi - obs[o, 1]
        d = math.sqrt(dx * dx + dy * dy)
        w = smooth_gate(d, r_obs, width)
        fx = 0.0
        fy = 0.0
        if w > 0.0:
            g = -k * p[P_KAO] * w * attraction_repulsion(d, p[P_DIK])
            fx += g * dx
            fy += g * dy
        if d > 0.0:
            push = barrier(d - obs_r[o] - body, breach, bgain) / d
            fx += push * dx
            fy += push * dy
        ux += fx - swirl * fy  # tangential part: the push rotated by +90 degrees
        uy += fy + swirl * fx
    return ux, uy
