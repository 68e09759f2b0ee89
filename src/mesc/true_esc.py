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
from dataclasses import dataclass

import numpy as np

from . import _validate as v
from ._jit import kernel, n_lanes
from .controllers import ControllerKind, register_controller
from .params import ROW, field_rows
from .stages import target_feedforward


@dataclass(frozen=True)
class TrueEscParams:
    """Parameters of the perturbation-based ESC (``[controller]`` fields with
    ``kind = "true_esc"``).

    Attributes
    ----------
    dither_amplitude : float
        Dither radius ``a`` (m).
    dither_frequency : float
        Base dither frequency (rad/s).
    frequency_spread : float
        Per-pursuer frequency increment (fraction).
    highpass, lowpass : float
        High- and low-pass cut-offs (rad/s).
    """

    dither_amplitude: float = 0.5
    dither_frequency: float = 1.0
    frequency_spread: float = 0.15
    highpass: float = 0.5
    lowpass: float = 0.1

    def __post_init__(self) -> None:
        for name in ("dither_amplitude", "dither_frequency", "highpass", "lowpass"):
            v.positive(f"controller.{name}", getattr(self, name))
        v.non_negative("controller.frequency_spread", self.frequency_spread)


#: Rows of the true ESC's parameters in ``W.KP``.
KROW = field_rows(TrueEscParams)

#: Columns of the per-pursuer filter state ``z``: high-pass states of ``J`` and of the
#: position, demodulated signal, perturbation power (xx, xy, yy), the moving frame's offset.
Z_ETA, Z_EX, Z_EY, Z_CX, Z_CY, Z_PXX, Z_PXY, Z_PYY, Z_SX, Z_SY = range(10)
N_Z = 10


@kernel
def frozen_potential(d2, reach2, delta):
    """``J(d) = d^3/3 - delta d^2/2`` with ``d`` frozen at the range (squared inputs, m^3)."""
    d = math.sqrt(min(d2, reach2))
    return d * d * (d / 3.0 - 0.5 * delta)


@kernel
def measured_potential(S, W, i, ln):
    """``J_i``: the scalar pursuer ``i`` of lane ``ln`` measures (step 1 of the module
    docstring), from the block's positions (robots ``S.x, S.y``, groups ``S.grp``,
    obstacles ``S.ox, S.oy``)."""
    P = W.P
    n_pursuers = S.grp.shape[0]
    ti = n_pursuers + S.grp[i, ln]
    xi = S.x[i, ln]
    yi = S.y[i, ln]
    dx = xi - S.x[ti, ln]
    dy = yi - S.y[ti, ln]
    j_val = P[ROW.k_at, ln] * frozen_potential(dx * dx + dy * dy, math.inf, P[ROW.delta_it, ln])
    for j in range(n_pursuers):
        if j == i:
            continue
        dx = xi - S.x[j, ln]
        dy = yi - S.y[j, ln]
        d2 = dx * dx + dy * dy
        if S.grp[j, ln] == S.grp[i, ln]:
            j_val += P[ROW.k_aa, ln] * frozen_potential(
                d2, P[ROW.d_range2, ln], P[ROW.delta_ij, ln]
            )
        else:
            j_val += P[ROW.k_ao, ln] * frozen_potential(d2, P[ROW.r_obs2, ln], P[ROW.delta_ik, ln])
    for o in range(S.ox.shape[0]):
        dx = xi - S.ox[o, ln]
        dy = yi - S.oy[o, ln]
        j_val += P[ROW.k_ao, ln] * frozen_potential(
            dx * dx + dy * dy, P[ROW.r_obs2, ln], P[ROW.delta_ik, ln]
        )
    return j_val


@kernel
def dither_frequency(i, freq, spread):
    """``w_i`` (rad/s) of pursuer ``i``."""
    return freq * (1.0 + spread * i)


@kernel
def esc_estimate(z, i, ln, j_val, x, y, first, dt, amp, hp, lp):
    """Steps 2-4: update pursuer ``i``'s filter state ``z[i, :, ln]`` with the measurement
    ``j_val`` of its potential and of its own position ``(x, y)`` (m); ``first`` starts the
    high-pass filters at the measurement.  Returns the gradient estimate."""
    a_hp = dt * hp
    a_lp = dt * lp
    if first:
        z[i, Z_ETA, ln] = j_val
        z[i, Z_EX, ln] = x
        z[i, Z_EY, ln] = y
    hj = j_val - z[i, Z_ETA, ln]
    hx = x - z[i, Z_EX, ln]
    hy = y - z[i, Z_EY, ln]
    z[i, Z_ETA, ln] += a_hp * hj
    z[i, Z_EX, ln] += a_hp * hx
    z[i, Z_EY, ln] += a_hp * hy
    # demodulation by the measured perturbation, and its power (low-passed)
    z[i, Z_CX, ln] += a_lp * (hj * hx - z[i, Z_CX, ln])
    z[i, Z_CY, ln] += a_lp * (hj * hy - z[i, Z_CY, ln])
    z[i, Z_PXX, ln] += a_lp * (hx * hx - z[i, Z_PXX, ln])
    z[i, Z_PXY, ln] += a_lp * (hx * hy - z[i, Z_PXY, ln])
    z[i, Z_PYY, ln] += a_lp * (hy * hy - z[i, Z_PYY, ln])
    reg = 1e-3 * amp * amp  # keeps the 2x2 solve defined before excitation
    pxx = z[i, Z_PXX, ln] + reg
    pyy = z[i, Z_PYY, ln] + reg
    pxy = z[i, Z_PXY, ln]
    det = pxx * pyy - pxy * pxy
    gx = (pyy * z[i, Z_CX, ln] - pxy * z[i, Z_CY, ln]) / det
    gy = (pxx * z[i, Z_CY, ln] - pxy * z[i, Z_CX, ln]) / det
    return gx, gy


@kernel
def true_esc_stage(S, W, n_p, n_e, k, t, full, measured):
    """The controller stage of the kind ``true_esc`` (contract in :mod:`mesc.controllers`):
    measure, estimate (step 5 of the module docstring) and command, for every pursuer.

    The position is measured relative to the integral of the feed-forward ``x_t_dot``
    (the frame moving with the target), where the potential is static.
    """
    P = W.P
    KP = W.KP
    z = S.z
    first = k == 0
    for i in range(n_p):
        for ln in range(n_lanes(S.x)):
            vtx, vty = target_feedforward(S, W, i, ln, measured, full)
            j_val = measured_potential(S, W, i, ln)
            if first:
                z[i, Z_SX, ln] = 0.0
                z[i, Z_SY, ln] = 0.0
            dt = P[ROW.dt, ln]
            amp = KP[KROW.dither_amplitude, ln]
            gx, gy = esc_estimate(
                z, i, ln, j_val, S.x[i, ln] - z[i, Z_SX, ln], S.y[i, ln] - z[i, Z_SY, ln], first,
                dt, amp, KP[KROW.highpass, ln], KP[KROW.lowpass, ln],
            )  # fmt: skip
            z[i, Z_SX, ln] += dt * vtx
            z[i, Z_SY, ln] += dt * vty
            w = dither_frequency(i, KP[KROW.dither_frequency, ln], KP[KROW.frequency_spread, ln])
            aw = amp * w
            kk = P[ROW.k, ln]
            S.ux[i, ln] = vtx - kk * gx + aw * math.cos(w * t)
            S.uy[i, ln] = vty - kk * gy - aw * math.sin(w * t)


register_controller(
    ControllerKind(
        "true_esc",
        TrueEscParams,
        true_esc_stage,
        state_size=N_Z,
        summary="perturbation-based (model-free) extremum seeking on the measured potential",
        reference="Krstic and Wang (2000), Automatica 36(4); Ariyur and Krstic (2003)",
    )
)


def seek_static(
    potential,
    x0,
    params: TrueEscParams,
    *,
    duration: float,
    dt: float = 0.005,
    gain: float = 1.0,
    index: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """Run the estimator on a single-integrator point ``x' = u`` and a static ``potential``.

    A minimal closed loop for studying the estimator without robots (and its test):
    ``u = -gain g_hat + dither velocity``, sampled every ``dt``.

    Parameters
    ----------
    potential : callable
        ``J(x)`` of a position ``(2,)`` (m) -> float.
    x0 : array_like, shape (2,)
        Start (m).
    params : TrueEscParams
        The estimator's settings.
    duration, dt : float
        Time and sampling time (s).
    gain : float
        Descent gain ``k`` (1/s per unit gradient).
    index : int
        Pursuer index ``i`` (selects its dither frequency).

    Returns
    -------
    (positions, estimates) : ndarray, shape (T + 1, 2) each
        Centre of the dither circle (the position minus the dither offset) and ``g_hat``.
    """
    n = int(round(duration / dt))
    w = float(params.dither_frequency * (1.0 + params.frequency_spread * index))
    amp = float(params.dither_amplitude)
    z = np.zeros((index + 1, N_Z, 1))
    x = np.asarray(x0, dtype=float) + amp * np.array([0.0, 1.0])  # on the dither circle
    centres = np.empty((n + 1, 2))
    est = np.empty((n + 1, 2))
    for k in range(n + 1):
        t = k * dt
        gx, gy = esc_estimate(
            z, index, 0, float(potential(x)), x[0], x[1], k == 0, dt, amp, params.highpass,
            params.lowpass,
        )  # fmt: skip
        centres[k] = x - amp * np.array([math.sin(w * t), math.cos(w * t)])
        est[k] = gx, gy
        u = np.array(
            [-gain * gx + amp * w * math.cos(w * t), -gain * gy - amp * w * math.sin(w * t)]
        )
        x = x + dt * u
    return centres, est
