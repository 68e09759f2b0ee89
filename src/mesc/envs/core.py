"""A steppable game for the environments: external commands in, the engine's dynamics out.

:class:`GameStepper` holds one game's state and advances it by whole control periods with
the engine's own kernels (autopilot, plant, online minima, encirclement test), the commands
held over the periods.  Nothing here depends on PettingZoo or Gymnasium.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..engine import (
    _encircled,
    _integrate,
    _torques,
    _update_minima,
    encircle_bands,
    encircle_time,
)
from ..esc import clip_speed
from ..params import P_BODY_R, P_DIJ, P_DIT, P_DT, P_VMAX
from ..robot import from_native, to_native
from ..world import Batch, Scenario


@njit(cache=True, nogil=True, error_model="numpy")
def _advance(
    st, cmd, n_periods, k, p, n_p, target, obs_pos, obs_vel, obs_r, obs, tau, cs, nxt, mins,
    mins_t, contact_t, enc, enc_tol,
):  # fmt: skip
    """Advance ``n_periods`` samples from sample ``k``; returns (new k, diverged robot or -1).

    ``enc`` = [last sample time outside the encirclement tolerances, time to encircle].
    """
    dt = p[P_DT]
    n_r = st.shape[0]
    n_o = obs_pos.shape[0]
    body = p[P_BODY_R]
    vmax = p[P_VMAX]
    for r in range(n_r):
        cmd[r, 0], cmd[r, 1] = clip_speed(cmd[r, 0], cmd[r, 1], vmax)
    pe_lo2, pe_hi2, pp_lo2, pp_hi2 = encircle_bands(p[P_DIT], p[P_DIJ], enc_tol[0], enc_tol[1])
    for _ in range(n_periods):
        _torques(st, cmd, tau, cs, p)
        bad = _integrate(st, tau, cs, nxt, p)
        if bad >= 0:
            return k, bad
        k += 1
        t = k * dt
        for o in range(n_o):
            obs[o, 0] = obs_pos[o, 0] + obs_vel[o, 0] * t
            obs[o, 1] = obs_pos[o, 1] + obs_vel[o, 1] * t
        _update_minima(st, n_p, n_r, obs, obs_r, n_o, body, t, mins, mins_t, contact_t)
        if n_p > 0 and not _encircled(st, n_p, target, pe_lo2, pe_hi2, pp_lo2, pp_hi2):
            enc[0] = t
        enc[1] = encircle_time(enc[0], t, dt)
    return k, -1


class GameStepper:
    """One game, advanced by held velocity commands (the environments' simulator).

    Parameters
    ----------
    scenario : Scenario
        A concrete game (``scenario.realize(seed)`` first if it has a random section).
    encircle_tolerance : (float, float)
        As :func:`mesc.engine.simulate`.
    """

    def __init__(
        self, scenario: Scenario, encircle_tolerance: tuple[float, float] = (1.0, 0.25)
    ) -> None:
        self.scenario = scenario
        self.batch = Batch.from_scenarios([scenario])
        b = self.batch
        self.p = b.params[0]
        self.n_p = b.n_pursuers
        self.n_r = b.n_robots
        self.dt = float(self.p[P_DT])
        self.model = b.simulation.model
        self.a = float(b.params[0, 1])
        self.state = to_native(b.pose[0], self.a, self.model)
        self.target = b.target[0].copy()
        self.obs_pos = b.obs_pos[0].copy()
        self.obs_vel = b.obs_vel[0].copy()
        self.obs_r = b.obs_radius[0].copy()
        n_o = self.obs_pos.shape[0]
        self.obs_now = self.obs_pos.copy()
        self._tau = np.zeros((self.n_r, 2))
        self._cs = np.zeros((self.n_r, 2))
        self._nxt = np.zeros((self.n_r, 6))
        self.command = np.zeros((self.n_r, 2))
        self.minima = np.full(3, np.inf)
        self.minima_t = np.full(3, np.nan)
        self.contact_t = np.full(3, np.nan)
        self.enc = np.array([-1.0, np.nan])
        self.enc_tol = np.asarray(encircle_tolerance, dtype=float)
        self.k = 0
        self.failed_robot = -1
        # the t = 0 sample, as the engine does
        _update_minima(
            self.state,
            self.n_p,
            self.n_r,
            self.obs_now,
            self.obs_r,
            n_o,
            float(self.p[P_BODY_R]),
            0.0,
            self.minima,
            self.minima_t,
            self.contact_t,
        )
        if self.n_p:
            bands = encircle_bands(self.p[P_DIT], self.p[P_DIJ], *self.enc_tol)
            if not _encircled(self.state, self.n_p, self.target, *bands):
                self.enc[0] = 0.0
            self.enc[1] = 0.0 if self.enc[0] < 0.0 else math.nan

    @property
    def t(self) -> float:
        """Current time (s)."""
        return self.k * self.dt

    @property
    def n_steps(self) -> int:
        """Control periods in the scenario's duration."""
        return self.batch.simulation.n_steps

    def advance(self, commands: np.ndarray, n_periods: int = 1) -> int:
        """Hold ``commands`` (R, 2) (m/s, clipped to the speed limit) for ``n_periods``.

        Returns the index of a robot that diverged, or -1.
        """
        self.command[:] = commands
        self.k, bad = _advance(
            self.state, self.command, int(n_periods), self.k, self.p, self.n_p, self.target,
            self.obs_pos, self.obs_vel, self.obs_r, self.obs_now, self._tau, self._cs, self._nxt,
            self.minima, self.minima_t, self.contact_t, self.enc, self.enc_tol,
        )  # fmt: skip
        self.failed_robot = int(bad)
        return self.failed_robot

    def named_state(self) -> dict[str, np.ndarray]:
        """Current state as named arrays (R,): x, y, theta, v, omega, vx, vy."""
        return from_native(self.state, self.a, self.model)

    def obstacles_now(self) -> np.ndarray:
        """Obstacle centres at the current time (K, 2)."""
        return self.obs_pos + self.obs_vel * self.t

    @property
    def encircled(self) -> bool:
        return bool(np.isfinite(self.enc[1]))

    @property
    def collided(self) -> bool:
        return bool(np.any(np.isfinite(self.contact_t)))

    def metrics(self) -> dict:
        """The game metrics so far (the keys of ``metrics.json``)."""
        from ..engine import Result
        from ..metrics import game_metrics

        empty = np.zeros((1, 0, self.n_r, 6))
        res = Result(
            np.zeros(0), empty, empty[..., :2], empty[..., :2], self.state[None].copy(),
            np.sqrt(self.minima)[None], self.minima_t[None].copy(), self.contact_t[None].copy(),
            np.array([0 if self.failed_robot < 0 else 1]), np.array([self.failed_robot]),
            np.array([np.nan]), self.batch, self.enc[1:2].copy(),
            tuple(float(x) for x in self.enc_tol),
        )  # fmt: skip
        out = game_metrics(res)
        out["duration_s"] = self.t
        return out
