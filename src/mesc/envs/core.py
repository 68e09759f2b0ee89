"""A steppable game for the environments: the one driver with the commands fed from outside.

:class:`GameStepper` is a block of one game of :class:`mesc.driver.Stepper`: the same stages
as :func:`mesc.simulate` (autopilot, plant, online minima, encirclement test), the commands
held over whole control periods.  :meth:`GameStepper.baseline` gives what the scenario's own
controller kind and evader motions command now, computed by the engine's stages; fed back
one period per step it reproduces :func:`mesc.simulate` bit for bit, for every kind.
Nothing here depends on PettingZoo or Gymnasium.
"""

from __future__ import annotations

import numpy as np

from ..driver import Stepper
from ..params import ROW
from ..robot import from_native
from ..world import Batch, Scenario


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
        self._st = Stepper(self.batch, encircle_tolerance)
        b = self.batch
        self.p = b.params[0]
        self.n_p = b.n_pursuers
        self.n_r = b.n_robots
        self.dt = float(self.p[ROW.dt])
        self.model = b.simulation.model
        self.a = float(self.p[ROW.axle_offset])
        self.obs_r = b.obs_radius[0].copy()
        self.enc_tol = self._st.tol  # (float, float), as the stepper reads it
        self.failed_robot = -1
        self._baseline_k = -1
        self._baseline = np.zeros((self.n_r, 2))

    @property
    def k(self) -> int:
        """The current sample."""
        return self._st.k

    @property
    def t(self) -> float:
        """Current time (s)."""
        return self._st.t

    @property
    def n_steps(self) -> int:
        """Control periods in the scenario's duration."""
        return self._st.n_steps

    @property
    def state(self) -> np.ndarray:
        """Native states now, ``(R, 6)`` (see :mod:`mesc.robot`)."""
        S = self._st.S
        return np.stack([S.x[:, 0], S.y[:, 0], S.th[:, 0], S.q3[:, 0], S.q4[:, 0], S.q5[:, 0]], 1)

    @property
    def target(self) -> np.ndarray:
        """Evader index each pursuer chases now, ``(P,)``."""
        return self._st.S.grp[:, 0].copy()

    @property
    def command(self) -> np.ndarray:
        """The commands held over the last period (limited), ``(R, 2)`` (m/s)."""
        S = self._st.S
        return np.stack([S.ux[:, 0], S.uy[:, 0]], axis=1)

    def baseline(self) -> np.ndarray:
        """What the scenario's controller kind (pursuers) and motions (evaders) command at
        the current sample, ``(R, 2)`` (m/s, before the speed limit); computed once per
        sample (a kind with memory updates it then)."""
        if self._baseline_k != self.k:
            self._baseline = self._st.commands()[:, :, 0].copy()
            self._baseline_k = self.k
        return self._baseline

    def advance(self, commands: np.ndarray, n_periods: int = 1) -> int:
        """Hold ``commands`` (R, 2) (m/s, clipped to the speed limit) for ``n_periods``.

        Returns the index of a robot that diverged, or -1.
        """
        live = self._st.advance(np.asarray(commands, dtype=float)[:, :, None], int(n_periods))
        self.failed_robot = -1 if live else int(self._st.S.fail_robot[0])
        return self.failed_robot

    def named_state(self) -> dict[str, np.ndarray]:
        """Current state as named arrays (R,): x, y, theta, v, omega, vx, vy."""
        return from_native(self.state, self.a, self.model)

    def obstacles_now(self) -> np.ndarray:
        """Obstacle centres at the current time (K, 2), as the motion stage moved them."""
        S = self._st.S
        return np.stack([S.ox[:, 0], S.oy[:, 0]], axis=1)

    def _outputs(self) -> dict:
        return self._st.outputs()

    @property
    def encircled(self) -> bool:
        return bool(np.isfinite(self._outputs()["encircle_t"][0]))

    @property
    def collided(self) -> bool:
        return bool(np.any(np.isfinite(self._st.S.contact_t[:, 0])))

    def metrics(self) -> dict:
        """The game metrics so far (the keys of ``metrics.json``)."""
        from ..engine import Result
        from ..metrics import game_metrics

        out = self._outputs()
        empty = np.zeros((1, 0, self.n_r, 6))
        res = Result(
            t=np.zeros(0), state=empty, command=empty[..., :2], torque=empty[..., :2],
            batch=self.batch, encircle_tolerance=self.enc_tol,
            group=np.zeros((1, 0, self.n_p), dtype=np.int64),
            obstacles=np.zeros((1, 0, self.batch.n_obstacles, 2)), **out,
        )  # fmt: skip
        m = game_metrics(res)
        m["duration_s"] = self.t
        return m
