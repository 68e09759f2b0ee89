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

import numpy as np

from ._jit import kernel
from .params import (
    P_DIJ,
    P_DIK,
    P_DIT,
    P_DRANGE,
    P_KAA,
    P_KAO,
    P_KAT,
    P_ROBS,
    EscParams,
)


@kernel
def attraction_repulsion(d, delta):
    """``h^it`` / ``g_ar^ij`` / ``g_ar^ik`` of eq. (25), (26), (31): ``d - delta`` (m).

    Positive (attraction) beyond ``delta``, zero at it, negative (repulsion) inside.
    """
    return d - delta


@kernel
def esc_gradient(i, pos, n_pursuers, group, tx, ty, obs, n_obs, p):
    """``grad_{x^i} J`` of pursuer ``i``, eq. (30) with the obstacle term of eq. (31).

    The pair term couples pursuers of the same group (``group[j] == group[i]``, the evader
    they chase); pursuers of other groups enter the obstacle term like moving obstacles
    (:mod:`mesc.allocation`).  With one evader this is eq. (30)-(31) exactly.

    Parameters
    ----------
    i : int
        Pursuer index.
    pos : ndarray, shape (R, >=2)
        Robot positions (m) in columns 0 and 1; rows ``0..n_pursuers-1`` are the pursuers.
    group : ndarray of int, shape (>=n_pursuers,)
        Evader index each pursuer chases.
    tx, ty : float
        Position of the pursuer's target (m).
    obs : ndarray, shape (K, >=2)
        Obstacle centres (m); the first ``n_obs`` rows are used.
    p : ndarray, shape (N_PARAMS,)
        Packed parameters (:func:`mesc.params.pack`); ranges stored squared.

    Returns
    -------
    tuple of 2 floats
        The gradient (m^2-scaled by the weights, see eq. 24).
    """
    xi = pos[i, 0]
    yi = pos[i, 1]
    dx = xi - tx
    dy = yi - ty
    h = attraction_repulsion(math.sqrt(dx * dx + dy * dy), p[P_DIT])
    gx = p[P_KAT] * dx * h
    gy = p[P_KAT] * dy * h
    kaa = p[P_KAA]
    dij = p[P_DIJ]
    drange2 = p[P_DRANGE]
    kao = p[P_KAO]
    dik = p[P_DIK]
    robs2 = p[P_ROBS]
    gi = group[i]
    for j in range(n_pursuers):
        if j == i:
            continue
        dx = xi - pos[j, 0]
        dy = yi - pos[j, 1]
        d2 = dx * dx + dy * dy
        if group[j] == gi:
            if d2 < drange2:  # K_ij^mod of eq. (30)
                g = attraction_repulsion(math.sqrt(d2), dij)
                gx += kaa * dx * g
                gy += kaa * dy * g
        elif d2 < robs2:  # another group's pursuer: a moving obstacle of eq. (31)
            g = attraction_repulsion(math.sqrt(d2), dik)
            gx += kao * dx * g
            gy += kao * dy * g
    for k in range(n_obs):
        dx = xi - obs[k, 0]
        dy = yi - obs[k, 1]
        d2 = dx * dx + dy * dy
        if d2 < robs2:  # K_ik^obs of eq. (31)
            g = attraction_repulsion(math.sqrt(d2), dik)
            gx += kao * dx * g
            gy += kao * dy * g
    return gx, gy


@kernel
def clip_speed(vx, vy, speed_limit):
    """Scale a velocity command down to ``speed_limit`` (m/s), keeping its direction.

    The robot speed limit, the stability measure of docs/interpretation.md (``inf``
    disables it); applied to every command handed to an autopilot.
    """
    sp2 = vx * vx + vy * vy
    if sp2 > speed_limit * speed_limit:
        scale = speed_limit / math.sqrt(sp2)
        vx *= scale
        vy *= scale
    return vx, vy


@kernel
def esc_law(gx, gy, vtx, vty, k):
    """Control law of eq. (29): ``u^i = x_t_dot - k grad_i J`` (m/s), before the speed limit."""
    return vtx - k * gx, vty - k * gy


@kernel
def esc_command(gx, gy, vtx, vty, k, speed_limit):
    """Eq. (29) clipped to the robot speed limit (:func:`esc_law` then :func:`clip_speed`)."""
    ux, uy = esc_law(gx, gy, vtx, vty, k)
    return clip_speed(ux, uy, speed_limit)


# ---------------------------------------------------------------- NumPy-level API


def pair_potential(d: np.ndarray | float, delta: float) -> np.ndarray:
    """``J(d) = d^3/3 - delta d^2/2``: the potential whose gradient is ``(x^i-x^j)(d-delta)``.

    Minimum at ``d = delta`` (eq. 21-22 require it); units m^3.
    """
    d = np.asarray(d, dtype=float)
    return d**3 / 3.0 - delta * d**2 / 2.0


def _packed(esc: EscParams) -> np.ndarray:
    from .params import AutopilotParams, RobotParams, SimulationParams, pack

    return pack(RobotParams(), AutopilotParams(), esc, SimulationParams())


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
    d_range = esc.d_range if esc.kind != "standard" else math.inf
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

    Thin wrapper over the compiled :func:`esc_gradient` used by the engine.
    """
    x = np.ascontiguousarray(pursuers, dtype=float)
    obs = np.zeros((0, 2)) if obstacles is None else np.ascontiguousarray(obstacles, float)
    p = _packed(esc)
    out = np.empty_like(x)
    group = np.zeros(len(x), dtype=np.int64)
    for i in range(len(x)):
        out[i] = esc_gradient(
            i, x, len(x), group, float(target[0]), float(target[1]), obs, len(obs), p
        )
    return out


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
    d_range = esc.d_range if esc.kind != "standard" else math.inf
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
