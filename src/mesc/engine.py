"""Run games: :func:`simulate` and its plain-data :class:`Result`.

Every game runs through the one driver (:mod:`mesc.driver`): the closed loop of Fig. 4 as
a list of stages (:mod:`mesc.stages`) compiled once per controller kind, a single game being
a block of one and a batch blocks of up to 64 games on every core.  At every sample
``t_k = k T``: the obstacles move, the pursuers sense, the online metrics are updated, the
evaders' motions and the pursuers' controller give velocity commands (clipped to the speed
limit), every robot's autopilot computes wheel torques, eq. (12)-(20) and (9), and each
plant is integrated over ``[t_k, t_k + T]`` with the torque held (RK4).  A state that
becomes non-finite, or a speed above ``divergence_speed``, stops that game and is reported
as a :class:`~mesc.errors.SimulationDivergedError` naming the robot and the time.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._validate import distance_pair
from .errors import ParameterError, SimulationDivergedError
from .params import ROW
from .stages import MIN_PE, MIN_PO, MIN_PP
from .world import Batch, Scenario

__all__ = ["MIN_PE", "MIN_PO", "MIN_PP", "Result", "simulate"]


@dataclass(frozen=True)
class Result:
    """What a run produced.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Recorded sample times (s); empty when nothing was recorded.
    state : ndarray, shape (B, T, R, 6)
        Native states at those times (see :mod:`mesc.robot`).
    command : ndarray, shape (B, T, R, 2)
        Desired earth-frame velocity given to each autopilot (m/s).
    torque : ndarray, shape (B, T, R, 2)
        Wheel torques ``(tau_R, tau_L)`` (N m) applied from each sample on.
    final_state : ndarray, shape (B, R, 6)
        State at the end of the run.
    minima, minima_t : ndarray, shape (B, 3)
        Online minimum pursuer-pursuer, pursuer-evader, pursuer-obstacle centre distances (m)
        and the times (s) they occurred (``inf``/``nan`` where no such pair exists).
    contact_t : ndarray, shape (B, 3)
        First time (s) a pursuer touched another pursuer, an evader or an obstacle (centre
        distance below the sum of the radii); ``nan`` if never.
    status : ndarray, shape (B,)
        0 for a finished game, 1 for a numerical blow-up, 2 for a non-finite velocity
        command (a controller or evader strategy gave it, :meth:`command_source`).  A
        failed game's ``final_state`` is its last good sample, and its recorded samples
        after the failure are NaN.
    fail_robot, fail_time : ndarray, shape (B,)
        Robot index and time (s) of a blow-up (-1 / nan otherwise).
    batch : Batch
        The games that were run.
    encircle_t : ndarray, shape (B,)
        Time to encircle (s): the first sample from which, to the end of the run, every
        pursuer is within ``encircle_tolerance[0]`` of ``delta_it`` from its evader and
        within ``encircle_tolerance[1]`` of ``delta_ij`` from its nearest fellow pursuer;
        NaN if the game does not end encircled.
    encircle_tolerance : (float, float)
        The tolerances used (m).
    encircle_t_evader : ndarray, shape (B, E)
        Time to encircle (s) of each evader by the pursuers chasing it (same test, per
        group); NaN if it does not end encircled or nobody chases it at the end.
    group : ndarray of int, shape (B, T, P)
        Evader each pursuer chased at the recorded samples (:mod:`mesc.allocation`).
    group_final : ndarray of int, shape (B, P)
        The allocation at the end of the run.
    obstacles : ndarray, shape (B, T, K, 2)
        Obstacle centres at the recorded samples (m).  Where no obstacle of the batch
        moves, a read-only view of their positions over the time axis (one row in memory,
        ``np.broadcast_to``; ``np.array(result.obstacles)`` for a writable copy); moving
        ones are NaN after a game's failure, like the states.
    """

    t: np.ndarray
    state: np.ndarray
    command: np.ndarray
    torque: np.ndarray
    final_state: np.ndarray
    minima: np.ndarray
    minima_t: np.ndarray
    contact_t: np.ndarray
    status: np.ndarray
    fail_robot: np.ndarray
    fail_time: np.ndarray
    batch: Batch
    encircle_t: np.ndarray
    encircle_tolerance: tuple[float, float]
    encircle_t_evader: np.ndarray
    group: np.ndarray
    group_final: np.ndarray
    obstacles: np.ndarray

    @property
    def model(self) -> str:
        return self.batch.simulation.model

    def states(self) -> dict[str, np.ndarray]:
        """Recorded states as named arrays ``(B, T, R)``: x, y, theta, v, omega, vx, vy."""
        from .robot import from_native

        a = self.batch.params[:, ROW.axle_offset].reshape((-1,) + (1,) * (self.state.ndim - 2))
        return from_native(self.state, a, self.model)

    def waypoints(self) -> np.ndarray:
        """Waypoints of eq. (19)-(20), shape ``(B, T, R, 2)`` (m)."""
        from .autopilot import waypoint

        k = self.batch.params[:, ROW.k_way][:, None, None, None]
        xr, yr = waypoint.py_func(
            self.state[..., 0], self.state[..., 1], self.command[..., 0], self.command[..., 1],
            k[..., 0], self.batch.simulation.dt,
        )  # fmt: skip
        return np.stack([xr, yr], axis=-1)

    def scenario(self, b: int = 0) -> Scenario | None:
        """The scenario game ``b`` was built from (``None`` for a hand-packed batch)."""
        return None if self.batch.scenarios is None else self.batch.scenarios[b]

    def check(self) -> None:
        """Raise :class:`SimulationDivergedError` for the first game that blew up."""
        bad = np.flatnonzero(self.status != 0)
        if bad.size:
            b = int(bad[0])
            robot = int(self.fail_robot[b])
            source = self.command_source(b) if self.status[b] == 2 else None
            raise SimulationDivergedError(
                b, self.batch.names[robot], float(self.fail_time[b]), source
            )

    def command_source(self, b: int) -> str:
        """What computes the command of game ``b``'s failed robot: its controller kind or
        its evader strategy (with the plug-in it comes from)."""
        from .controllers import get_controller
        from .evaders import strategy_of

        robot = int(self.fail_robot[b])
        n_p = self.batch.n_pursuers
        if robot < n_p:
            spec: Any = get_controller(self.batch.kinds[b])
            what = f"controller kind {spec.name!r}"
        else:
            sc = self.scenario(b)
            strat = None if sc is None else sc.evaders[robot - n_p].strategy
            spec = strategy_of(strat)
            if spec is None:
                return "the evader's schedule"
            what = f"evader strategy {spec.name!r}"
        info = getattr(spec, "plugin", None)
        return what if info is None else f"{what} ({info.describe()})"


def simulate(
    games: Scenario | Batch | list[Scenario],
    *,
    record_every: int | None = None,
    check: bool = True,
    encircle_tolerance: tuple[float, float] = (1.0, 0.25),
    block: int | None = None,
) -> Result:
    """Run a batch of games in compiled code.

    Parameters
    ----------
    games : Scenario, list of Scenario, or Batch
        The games; one scenario is a batch of one.
    record_every : int, optional
        Record the trajectory every this many samples (1: every ``T``); 0 records nothing
        (metrics are still computed online). Default: ``simulation.record_every``.
    check : bool
        Raise :class:`SimulationDivergedError` if any game blew up (default). With
        ``False`` the caller inspects ``Result.status`` (as sweeps do).
    encircle_tolerance : (float, float)
        Tolerances (m) of the encirclement test: every pursuer within ``[0]`` of
        ``delta_it`` from its evader, and its nearest fellow pursuer within ``[1]`` of
        ``delta_ij`` (see ``Result.encircle_t``).
    block : int, optional
        Games advanced together (lanes of a block, at most 64); default: spread over the
        cores.  The numbers do not depend on it (tested).
    """
    from .driver import BLOCK, run

    if isinstance(games, Scenario):
        batch = Batch.from_scenarios([games])
    elif isinstance(games, Batch):
        batch = games
    elif isinstance(games, str | os.PathLike) or not hasattr(games, "__iter__"):
        raise ParameterError(
            "`games` must be a mesc.Scenario, a list of them or a Batch, got "
            f"{type(games).__name__} {games!r} (a file or a shipped game: mesc.load_scenario, "
            "mesc.shipped)"
        )
    else:
        batch = Batch.from_scenarios(list(games))
    if record_every is None:
        record_every = batch.simulation.record_every
    if (
        isinstance(record_every, bool)
        or not isinstance(record_every, (int, np.integer))
        or record_every < 0
    ):
        raise ParameterError(f"`record_every` must be a non-negative integer, got {record_every!r}")
    tol = distance_pair("encircle_tolerance", encircle_tolerance)
    if block is not None and (
        isinstance(block, bool)
        or not isinstance(block, (int, np.integer))
        or not 1 <= block <= BLOCK
    ):
        raise ParameterError(f"`block` must be an integer in 1..{BLOCK}, got {block!r}")
    out = run(batch, record_every=int(record_every), tol=tol, block=block)
    result = Result(batch=batch, encircle_tolerance=tol, **out)
    if check:
        result.check()
    return result
