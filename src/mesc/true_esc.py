"""True (perturbation-based) extremum seeking: a model-free controller kind, ``"true_esc"``.

The paper's "ESC" evaluates the gradient of eq. (30)-(31) in closed form.  Classical
extremum seeking (Krstic and Wang, 2000; Ariyur and Krstic, 2003) needs no gradient formula:
each pursuer only *measures* the scalar value of its own potential and estimates the
gradient from the response to a small periodic motion.  For pursuer ``i``, at every sample:

1. measure ``J_i``: the terms of eq. (24) and (31) that involve ``x^i`` (the target term,
   its group's pairs within ``d_range``, obstacles and other groups' pursuers within
   ``r_obs``), with ``J(d) = d^3/3 - delta d^2/2`` frozen beyond each range, so ``J_i`` is
   continuous and its gradient inside the ranges is eq. (30)-(31);
2. high-pass filter ``J_i`` and the pursuer's own position ``x^i`` (first order, cut-off
   ``highpass`` rad/s; the position measured in the frame moving with the feed-forward
   ``x_t_dot``, where the potential is static): ``hJ``, ``hx``;
3. demodulate by the perturbation: low-pass filter (cut-off ``lowpass`` rad/s) the products
   ``hJ hx`` and ``hx hx^T``, and take ``g_hat = (LPF(hx hx^T))^-1 LPF(hJ hx)``.  This is the
   classical demodulation by the dither, with the dither taken as the robot actually
   performs it (its own high-passed position) rather than as commanded: a nonholonomic
   robot executes the commanded circle with an amplitude and phase lag that change with its
   forward motion (measured: 0.41 m and 0.55 rad at rest for a 0.5 m, 1 rad/s command),
   and a fixed demodulation phase made the estimate rotate and the pursuers run away;
   normalising by the power makes the estimate independent of the amplitude;
4. command ``u = x_t_dot - k g_hat + a w_i (cos w_i t, -sin w_i t)``: the law of eq. (29)
   on the estimate, plus the dither velocity that moves the robot on a circle of radius
   ``a`` (m) at ``w_i = dither_frequency (1 + frequency_spread i)`` (distinct frequencies
   keep the pursuers' dithers apart).

Averaging gives ``g_hat -> grad J_i`` for a slowly varying ``J_i`` (tested on a static
quadratic in ``tests/test_true_esc.py``).  Every command is clipped to the speed limit.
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
    P_DT,
    P_KAA,
    P_KAO,
    P_KAT,
    P_KESC,
    P_ROBS,
    P_TE_AMP,
    P_TE_FREQ,
    P_TE_HP,
    P_TE_LP,
    P_TE_SPREAD,
)  # fmt: skip

#: Columns of the per-pursuer filter state ``z``: high-pass states of ``J`` and of the
#: position, demodulated signal, perturbation power (xx, xy, yy).
Z_ETA, Z_EX, Z_EY, Z_CX, Z_CY, Z_PXX, Z_PXY, Z_PYY, Z_SX, Z_SY = range(10)
N_Z = 10


@kernel
def frozen_potential(d2, reach2, delta):
    """``J(d) = d^3/3 - delta d^2/2`` with ``d`` frozen at the range (squared inputs, m^3)."""
    d = math.sqrt(min(d2, reach2))
    return d * d * (d / 3.0 - 0.5 * delta)


@kernel
def measured_potential(i, pos, n_pursuers, group, ti, obs, n_obs, p):
    """``J_i``: the scalar a pursuer measures (step 1 of the module docstring).

    ``pos`` (R, >=2) robot positions, ``group`` (P,) evader index per pursuer, ``ti`` the
    row of pursuer ``i``'s target, ``obs`` (K, >=2) obstacle centres (m).
    """
    xi = pos[i, 0]
    yi = pos[i, 1]
    dx = xi - pos[ti, 0]
    dy = yi - pos[ti, 1]
    j_val = p[P_KAT] * frozen_potential(dx * dx + dy * dy, math.inf, p[P_DIT])
    for j in range(n_pursuers):
        if j == i:
            continue
        dx = xi - pos[j, 0]
        dy = yi - pos[j, 1]
        d2 = dx * dx + dy * dy
        if group[j] == group[i]:
            j_val += p[P_KAA] * frozen_potential(d2, p[P_DRANGE], p[P_DIJ])
        else:
            j_val += p[P_KAO] * frozen_potential(d2, p[P_ROBS], p[P_DIK])
    for k in range(n_obs):
        dx = xi - obs[k, 0]
        dy = yi - obs[k, 1]
        j_val += p[P_KAO] * frozen_potential(dx * dx + dy * dy, p[P_ROBS], p[P_DIK])
    return j_val


@kernel
def dither_frequency(i, p):
    """``w_i`` (rad/s) of pursuer ``i``."""
    return p[P_TE_FREQ] * (1.0 + p[P_TE_SPREAD] * i)


@kernel
def esc_estimate(i, t, j_val, x, y, z, first, p):
    """Steps 2-4: update pursuer ``i``'s row of ``z`` (P, N_Z) with the measurement ``j_val``
    of its potential and of its own position ``(x, y)`` (m) at time ``t`` (s); ``first``
    starts the high-pass filters at the measurement.  Returns the gradient estimate."""
    dt = p[P_DT]
    a_hp = dt * p[P_TE_HP]
    a_lp = dt * p[P_TE_LP]
    if first:
        z[i, Z_ETA] = j_val
        z[i, Z_EX] = x
        z[i, Z_EY] = y
    hj = j_val - z[i, Z_ETA]
    hx = x - z[i, Z_EX]
    hy = y - z[i, Z_EY]
    z[i, Z_ETA] += a_hp * hj
    z[i, Z_EX] += a_hp * hx
    z[i, Z_EY] += a_hp * hy
    # demodulation by the measured perturbation, and its power (low-passed)
    z[i, Z_CX] += a_lp * (hj * hx - z[i, Z_CX])
    z[i, Z_CY] += a_lp * (hj * hy - z[i, Z_CY])
    z[i, Z_PXX] += a_lp * (hx * hx - z[i, Z_PXX])
    z[i, Z_PXY] += a_lp * (hx * hy - z[i, Z_PXY])
    z[i, Z_PYY] += a_lp * (hy * hy - z[i, Z_PYY])
    reg = 1e-3 * p[P_TE_AMP] * p[P_TE_AMP]  # keeps the 2x2 solve defined before excitation
    pxx = z[i, Z_PXX] + reg
    pyy = z[i, Z_PYY] + reg
    pxy = z[i, Z_PXY]
    det = pxx * pyy - pxy * pxy
    gx = (pyy * z[i, Z_CX] - pxy * z[i, Z_CY]) / det
    gy = (pxx * z[i, Z_CY] - pxy * z[i, Z_CX]) / det
    return gx, gy


@kernel
def true_esc_command(i, t, j_val, x, y, z, first, vtx, vty, p):
    """Step 5: the command (m/s, before the speed limit) of pursuer ``i`` at ``(x, y)``.

    The position is measured relative to the integral of the feed-forward ``x_t_dot``
    (the frame moving with the target), where the potential is static.
    """
    if first:
        z[i, Z_SX] = 0.0
        z[i, Z_SY] = 0.0
    gx, gy = esc_estimate(i, t, j_val, x - z[i, Z_SX], y - z[i, Z_SY], z, first, p)
    z[i, Z_SX] += p[P_DT] * vtx
    z[i, Z_SY] += p[P_DT] * vty
    w = dither_frequency(i, p)
    aw = p[P_TE_AMP] * w
    k = p[P_KESC]
    return vtx - k * gx + aw * math.cos(w * t), vty - k * gy - aw * math.sin(w * t)


def seek_static(
    potential,
    x0,
    params,
    *,
    duration: float,
    gain: float = 1.0,
    index: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """Run the estimator on a single-integrator point ``x' = u`` and a static ``potential``.

    A minimal closed loop for studying the estimator without robots (and its test):
    ``u = -gain g_hat + dither velocity``, sampled every ``params.simulation.dt``.

    Parameters
    ----------
    potential : callable
        ``J(x)`` of a position ``(2,)`` (m) -> float.
    x0 : array_like, shape (2,)
        Start (m).
    params : ndarray, shape (N_PARAMS,)
        Packed parameters (:func:`mesc.params.pack`) holding the ``true_esc`` settings.
    duration : float
        Time (s).
    gain : float
        Descent gain ``k`` (1/s per unit gradient).
    index : int
        Pursuer index ``i`` (selects its dither frequency).

    Returns
    -------
    (positions, estimates) : ndarray, shape (T + 1, 2) each
        Centre of the dither circle (the position minus the dither offset) and ``g_hat``.
    """
    p = np.asarray(params, dtype=float)
    dt = float(p[P_DT])
    n = int(round(duration / dt))
    w = float(p[P_TE_FREQ] * (1.0 + p[P_TE_SPREAD] * index))
    amp = float(p[P_TE_AMP])
    z = np.zeros((index + 1, N_Z))
    x = np.asarray(x0, dtype=float) + amp * np.array([0.0, 1.0])  # on the dither circle
    centres = np.empty((n + 1, 2))
    est = np.empty((n + 1, 2))
    for k in range(n + 1):
        t = k * dt
        gx, gy = esc_estimate(index, t, float(potential(x)), x[0], x[1], z, k == 0, p)
        centres[k] = x - amp * np.array([math.sin(w * t), math.cos(w * t)])
        est[k] = gx, gy
        u = np.array(
            [-gain * gx + amp * w * math.cos(w * t), -gain * gy - amp * w * math.sin(w * t)]
        )
        x = x + dt * u
    return centres, est
