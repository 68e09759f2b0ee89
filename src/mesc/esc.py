"""Extremum seeking control laws, eq. (21)-(31).

The ESC output is each pursuer's desired earth-frame velocity ``(v_x, v_y)``, executed by
the moving-point autopilot (:mod:`mesc.autopilot`).

* attraction-repulsion functions ``h^it`` and ``g_ar^ij`` (eq. 25-26): the linear form
  ``d - delta`` that eq. (31) states for obstacles, used for all three terms;
* potentials ``J(d) = d^3/3 - delta d^2/2`` whose gradient is ``(x^i - x^j) (d - delta)``,
  summed into the performance function ``y`` (eq. 21-24, plus the obstacle term);
* the gradient (eq. 30-31) with the gates ``K^mod`` (``d < d_range``) and ``K^obs``
  (``d < r_obs``), squared distances compared against squared ranges;
* the control law ``u^i = x_t_dot - k grad_i J`` (eq. 29), clipped to the robot speed limit.

The standard ESC is the same gradient with ``d_range = inf`` (every pursuer pair
interacts), the modified ESC gates pursuer pairs by ``d_range`` (eq. 30).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._jit import kernel, n_lanes
from .controllers import ControllerKind, register_controller
from .params import ROW, EscParams
from .stages import clip_speed, target_feedforward

__all__ = ["attraction_repulsion", "clip_speed", "esc_gradient", "esc_law", "mesc_stage"]


@kernel
def attraction_repulsion(d, delta):
    """``h^it`` / ``g_ar^ij`` / ``g_ar^ik`` of eq. (25), (26), (31): ``d - delta`` (m).

    Positive (attraction) beyond ``delta``, zero at it, negative (repulsion) inside.
    """
    return d - delta


@kernel
def esc_law(gx, gy, vtx, vty, k):
    """Control law of eq. (29): ``u^i = x_t_dot - k grad_i J`` (m/s), before the speed limit."""
    return vtx - k * gx, vty - k * gy


@kernel
def esc_gradient(S, W, n_p, n_e):
    """``grad_{x^i} J`` of every pursuer of a block into ``W.gx``, ``W.gy`` (P, nl): eq. (30)
    with the obstacle term of eq. (31).

    The target term ``K_at (x^i - x^t) h^it``; pair terms ``K_aa (x^i - x^j) g_ar^ij`` of the
    pursuers of the same group within ``d_range`` (``K_ij^mod``; the standard ESC's range is
    infinite); pursuers of other groups (:mod:`mesc.allocation`) and obstacles within
    ``r_obs`` (``K_ik^obs``) enter ``K_ao (x^i - x^k) g_ar^ik``.  With one evader this is
    eq. (30)-(31) exactly.  Terms are added in index order: pairs, then obstacles.
    """
    nl = n_lanes(S.x)
    n_o = S.ox.shape[0]
    P = W.P
    sparse = n_o <= 63
    for i in range(n_p):
        for ln in range(nl):
            ti = n_p if n_e == 1 else n_p + S.grp[i, ln]  # one evader: no gather
            dx = S.x[i, ln] - S.x[ti, ln]
            dy = S.y[i, ln] - S.y[ti, ln]
            h = attraction_repulsion(W.dpe_ownd[i, ln], P[ROW.delta_it, ln])
            W.gx[i, ln] = P[ROW.k_at, ln] * dx * h
            W.gy[i, ln] = P[ROW.k_at, ln] * dy * h
        # a pair whose gate is shut in every lane adds nothing
        for j in range(n_p):
            lo, hi = min(i, j), max(i, j)
            if j == i or not W.pseen[lo, hi]:
                continue
            for ln in range(nl):
                dx = S.x[i, ln] - S.x[j, ln]
                dy = S.y[i, ln] - S.y[j, ln]
                d2 = W.dpp[lo, hi, ln]
                d = W.dppd[lo, hi, ln]
                same = (n_e == 1) or (S.grp[i, ln] == S.grp[j, ln])
                pair = same & (d2 < P[ROW.d_range2, ln])  # K_ij^mod of eq. (30)
                other = (not same) & (d2 < P[ROW.r_obs2, ln])  # a moving obstacle of eq. (31)
                g = attraction_repulsion(d, P[ROW.delta_ij, ln])
                go = attraction_repulsion(d, P[ROW.delta_ik, ln])
                kaa = P[ROW.k_aa, ln]
                kao = P[ROW.k_ao, ln]
                gx = W.gx[i, ln]
                gy = W.gy[i, ln]
                # a term or -0.0 added (x + -0.0 is x): a select that stores gx back unchanged
                # vectorises with masked stores, slow on AMD cores (mesc._jit.kept)
                W.gx[i, ln] = gx + (kaa * dx * g if pair else (kao * dx * go if other else -0.0))
                W.gy[i, ln] = gy + (kaa * dy * g if pair else (kao * dy * go if other else -0.0))
        if sparse:
            # obstacles in range are few (a pursuer has one within r_obs about 1 % of the
            # time): visit only those, lane by lane, from the sensing stage's bit mask
            for ln in range(nl):
                mk = W.mk[i, ln]
                if mk == 0:
                    continue
                gx = W.gx[i, ln]
                gy = W.gy[i, ln]
                for o in range(n_o):
                    if (mk >> o) & 1:  # K_ik^obs of eq. (31)
                        dx = S.x[i, ln] - S.ox[o, ln]
                        dy = S.y[i, ln] - S.oy[o, ln]
                        g = attraction_repulsion(math.sqrt(dx * dx + dy * dy), P[ROW.delta_ik, ln])
                        gx = gx + P[ROW.k_ao, ln] * dx * g
                        gy = gy + P[ROW.k_ao, ln] * dy * g
                W.gx[i, ln] = gx
                W.gy[i, ln] = gy
        else:
            for o in range(n_o):
                seen = False
                for ln in range(nl):
                    dx = S.x[i, ln] - S.ox[o, ln]
                    dy = S.y[i, ln] - S.oy[o, ln]
                    seen |= dx * dx + dy * dy < P[ROW.r_obs2, ln]
                if not seen:
                    continue
                for ln in range(nl):
                    dx = S.x[i, ln] - S.ox[o, ln]
                    dy = S.y[i, ln] - S.oy[o, ln]
                    d2 = dx * dx + dy * dy
                    g = attraction_repulsion(math.sqrt(d2), P[ROW.delta_ik, ln])
                    inside = d2 < P[ROW.r_obs2, ln]
                    W.gx[i, ln] = W.gx[i, ln] + (P[ROW.k_ao, ln] * dx * g if inside else -0.0)
                    W.gy[i, ln] = W.gy[i, ln] + (P[ROW.k_ao, ln] * dy * g if inside else -0.0)


@kernel
def mesc_stage(S, W, n_p, n_e, k, t, full, measured):
    """The controller stage of the kinds ``standard`` and ``modified`` (contract in
    :mod:`mesc.controllers`): :func:`esc_gradient`, then the law of eq. (29) with the
    target's feed-forward."""
    esc_gradient(S, W, n_p, n_e)
    for i in range(n_p):
        for ln in range(n_lanes(S.x)):
            vtx, vty = target_feedforward(S, W, i, ln, measured, full, n_e)
            S.ux[i, ln], S.uy[i, ln] = esc_law(W.gx[i, ln], W.gy[i, ln], vtx, vty, W.P[ROW.k, ln])


@dataclass(frozen=True)
class PaperEscParams:
    """The paper's ESC has no parameters beyond the shared potentials (:class:`EscParams`)."""


register_controller(
    ControllerKind(
        "standard",
        PaperEscParams,
        mesc_stage,
        ignores_range=True,
        aliases=("esc",),
        summary="standard ESC: eq. (29)-(31), every pursuer pair interacts",
        reference="the paper, Section II.C, eq. (29)",
    )
)
register_controller(
    ControllerKind(
        "modified",
        PaperEscParams,
        mesc_stage,
        aliases=("mesc",),
        summary="modified ESC (MESC): eq. (30)-(31), pursuer pairs gated by d_range",
        reference="the paper, Section II.C, eq. (30)-(31)",
    )
)


# ---------------------------------------------------------------- NumPy-level API


def pair_potential(d: np.ndarray | float, delta: float) -> np.ndarray:
    """``J(d) = d^3/3 - delta d^2/2``: the potential whose gradient is ``(x^i-x^j)(d-delta)``.

    Minimum at ``d = delta`` (eq. 21-22 require it); units m^3.
    """
    d = np.asarray(d, dtype=float)
    return d**3 / 3.0 - delta * d**2 / 2.0


def performance(
    pursuers: np.ndarray, target: np.ndarray, obstacles: np.ndarray | None, esc: EscParams
) -> float:
    """Performance function ``y`` of eq. (24), plus the obstacle term of eq. (31).

    Pairs outside ``d_range`` (modified ESC) or obstacles outside ``r_obs`` contribute
    nothing, as in the gated gradient; away from the gates ``grad y`` is :func:`gradient`.

    Parameters
    ----------
    pursuers : ndarray, shape (N, 2)
        Pursuer positions (m).
    target : ndarray, shape (2,)
        Target position (m).
    obstacles : ndarray, shape (K, 2) or None
        Obstacle centres (m).
    """
    x = np.asarray(pursuers, dtype=float)
    t = np.asarray(target, dtype=float)
    y = esc.k_at * pair_potential(np.linalg.norm(x - t, axis=1), esc.delta_it).sum()
    d_range = math.inf if _ignores_range(esc) else esc.d_range
    n = len(x)
    for i in range(n - 1):
        for j in range(i + 1, n):
            d = float(np.linalg.norm(x[i] - x[j]))
            if d < d_range:
                y += esc.k_aa * pair_potential(d, esc.delta_ij)
    if obstacles is not None and len(obstacles):
        d = np.linalg.norm(x[:, None, :] - np.asarray(obstacles, float)[None], axis=2)
        y += esc.k_ao * np.where(d < esc.r_obs, pair_potential(d, esc.delta_ik), 0.0).sum()
    return float(y)


def gradient(
    pursuers: np.ndarray, target: np.ndarray, obstacles: np.ndarray | None, esc: EscParams
) -> np.ndarray:
    """``grad_{x^i} J`` for every pursuer, eq. (30)-(31), shape ``(N, 2)``.

    Evaluated by the engine's own :func:`esc_gradient` on a block of one game.
    """
    from .driver import esc_gradient_now

    return esc_gradient_now(pursuers, target, obstacles, esc)


def _ignores_range(esc: EscParams) -> bool:
    from .controllers import get_controller

    return get_controller(esc.kind).ignores_range


def formation_equilibrium(n_pursuers: int, esc: EscParams) -> tuple[float, float]:
    """Analytic relative equilibrium of ``n`` pursuers around one target (no obstacles).

    The pursuers sit on a regular ``n``-gon of circumradius ``r`` centred on the target.
    By symmetry only the radial component of eq. (30) remains; pair ``m`` steps apart is at
    ``s_m = 2 r sin(pi m / n)`` and contributes ``r (1 - cos(2 pi m / n)) (s_m - delta_ij)``:

    ``K_at (r - delta_it) + K_aa sum_m K^mod(s_m) (1 - cos(2 pi m/n)) (s_m - delta_ij) = 0``.

    For ``n = 3``: ``K_at (r - delta_it) + 3 K_aa (sqrt(3) r - delta_ij) = 0``.

    With the gate, several radii may balance (for ``n >= 5`` the long diagonals may be in or
    out of range); the smallest is returned.

    Returns
    -------
    (side, radius) : tuple of float
        Nearest-neighbour pursuer distance ``s_1`` and pursuer-target distance ``r`` (m).
    """
    from scipy.optimize import brentq  # here, not at import: scipy costs 0.3 s to load

    from .errors import ParameterError

    if not isinstance(n_pursuers, int) or n_pursuers < 1:
        raise ParameterError(f"`n_pursuers` must be a positive integer, got {n_pursuers!r}")
    n = n_pursuers
    d_range = math.inf if _ignores_range(esc) else esc.d_range
    m = np.arange(1, n)
    chord = 2.0 * np.sin(np.pi * m / n)
    weight = 1.0 - np.cos(2.0 * np.pi * m / n)

    def radial(r: float) -> float:
        s = r * chord
        gate = s < d_range
        return esc.k_at * (r - esc.delta_it) + esc.k_aa * float(
            np.sum(np.where(gate, weight * (s - esc.delta_ij), 0.0))
        )

    # The gates make radial() piecewise continuous, so it may have several roots, and
    # sign changes at the gate jumps that are not roots. Scan outwards from r = 0 and return
    # the smallest true root: the formation that closes in from outside settles there.
    hi = 4.0 * max(esc.delta_it, esc.delta_ij)
    grid = np.linspace(1e-9, hi, 4001)
    values = [radial(float(x)) for x in grid]
    r = math.nan
    for lo_r, hi_r, f_lo, f_hi in zip(grid[:-1], grid[1:], values[:-1], values[1:], strict=True):
        if f_lo == 0.0:
            r = float(lo_r)
            break
        if f_lo * f_hi < 0.0:
            cand = brentq(radial, float(lo_r), float(hi_r), xtol=1e-14, rtol=1e-14)
            scale = esc.k_at * esc.delta_it + esc.k_aa * esc.delta_ij
            if abs(radial(cand)) <= 1e-9 * scale:
                r = float(cand)
                break
    if not math.isfinite(r):
        raise ParameterError(f"no formation equilibrium with radius below {hi:g} m for these gains")
    return (float(r * chord[0]) if n > 1 else math.nan), float(r)
