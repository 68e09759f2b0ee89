"""The world of a game: robots, evader motions, obstacles; and batches of games.

A :class:`Scenario` is one game described with Python objects.  A :class:`Batch` is ``B``
games packed as arrays with a leading batch axis, the form the engine consumes:

======================  ====================  ==========================================
array                   shape                 meaning
======================  ====================  ==========================================
``pose``                ``(B, R, 5)``         ``(x, y, theta, v, omega)`` at t = 0;
                                              rows ``0..P-1`` pursuers, then evaders
``target``              ``(B, P)`` int        evader index each pursuer chases
``evader_kind``         ``(B, E)`` int        0: piecewise-constant velocity schedule
``sched_t``             ``(B, E, S)``         segment start times (s), ascending
``sched_v``             ``(B, E, S, 2)``      segment velocities (m/s)
``sched_n``             ``(B, E)`` int        segments in use
``obs_pos``             ``(B, K, 2)``         obstacle centres at t = 0 (m)
``obs_vel``             ``(B, K, 2)``         obstacle velocities (m/s); 0 = static
``obs_radius``          ``(B, K)``            obstacle radii (m)
``params``              ``(B, N_PARAMS)``     packed parameters per game
======================  ====================  ==========================================
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .errors import ScenarioError
from .params import AutopilotParams, EscParams, RobotParams, SimulationParams, pack


def _vec2(name: str, value) -> tuple[float, float]:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise ScenarioError(f"`{name}` must be two finite numbers [x, y], got {value!r}")
    return float(arr[0]), float(arr[1])


def _real(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(f"`{name}` must be a finite number, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class Schedule:
    """Piecewise-constant velocity: ``velocities[k]`` from ``times[k]`` on (s, m/s).

    ``times[0]`` must be 0; the last velocity holds until the end of the game.
    """

    times: tuple[float, ...]
    velocities: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        times = tuple(_real(f"times[{k}]", t) for k, t in enumerate(self.times))
        vels = tuple(_vec2(f"velocities[{k}]", v) for k, v in enumerate(self.velocities))
        if not times or len(times) != len(vels):
            raise ScenarioError(
                f"`schedule` needs as many times as velocities (at least one), got "
                f"{len(times)} times and {len(vels)} velocities"
            )
        if times[0] != 0.0:
            raise ScenarioError(f"`schedule.times[0]` must be 0, got {times[0]!r}")
        if any(b <= a for a, b in zip(times, times[1:], strict=False)):
            raise ScenarioError(f"`schedule.times` must be strictly increasing, got {list(times)}")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "velocities", vels)

    @classmethod
    def constant(cls, velocity) -> Schedule:
        """A straight line at constant ``velocity`` (m/s)."""
        return cls((0.0,), (tuple(velocity),))

    def at(self, t: float) -> tuple[float, float]:
        """Velocity (m/s) in force at time ``t`` (s)."""
        k = int(np.searchsorted(np.asarray(self.times), t, side="right")) - 1
        return self.velocities[max(k, 0)]


@dataclass(frozen=True)
class Pursuer:
    """A pursuer robot's initial condition: position (m), heading (rad), speed (m/s)."""

    position: tuple[float, float]
    heading: float = 0.0
    speed: float = 0.0
    target: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _vec2("position", self.position))
        object.__setattr__(self, "heading", _real("heading", self.heading))
        object.__setattr__(self, "speed", _real("speed", self.speed))


@dataclass(frozen=True)
class Evader:
    """An evader robot: initial condition and its motion (a velocity schedule).

    The evader is a robot of the same kind as the pursuers, driven by the same autopilot;
    its motion gives the velocity command at each instant.
    """

    position: tuple[float, float]
    motion: Schedule
    heading: float | None = None
    speed: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _vec2("position", self.position))
        if self.heading is None:
            vx, vy = self.motion.velocities[0]
            object.__setattr__(self, "heading", math.atan2(vy, vx) if (vx or vy) else 0.0)
        object.__setattr__(self, "heading", _real("heading", self.heading))
        object.__setattr__(self, "speed", _real("speed", self.speed))


@dataclass(frozen=True)
class Obstacle:
    """A disc obstacle: centre (m), radius (m), constant velocity (m/s; zero = static)."""

    position: tuple[float, float]
    radius: float = 1.0
    velocity: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _vec2("position", self.position))
        object.__setattr__(self, "velocity", _vec2("velocity", self.velocity))
        r = _real("radius", self.radius)
        if r <= 0:
            raise ScenarioError(f"`radius` must be positive, got {self.radius!r}")
        object.__setattr__(self, "radius", r)


@dataclass(frozen=True)
class Scenario:
    """One game: robots, obstacles and every parameter, passed explicitly."""

    pursuers: tuple[Pursuer, ...]
    evaders: tuple[Evader, ...]
    obstacles: tuple[Obstacle, ...] = ()
    robot: RobotParams = field(default_factory=RobotParams)
    autopilot: AutopilotParams = field(default_factory=AutopilotParams)
    controller: EscParams = field(default_factory=EscParams)
    simulation: SimulationParams = field(default_factory=SimulationParams)
    name: str = "game"

    def __post_init__(self) -> None:
        object.__setattr__(self, "pursuers", tuple(self.pursuers))
        object.__setattr__(self, "evaders", tuple(self.evaders))
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        if not self.evaders:
            raise ScenarioError("`evaders` must hold at least one evader, got none")
        for i, p in enumerate(self.pursuers):
            if not 0 <= p.target < len(self.evaders):
                raise ScenarioError(
                    f"`pursuers[{i}].target` must be an evader index in 0..{len(self.evaders) - 1},"
                    f" got {p.target!r}"
                )

    @property
    def robot_names(self) -> list[str]:
        """Names of the robots in engine order (pursuers, then evaders)."""
        return [f"pursuer {i}" for i in range(len(self.pursuers))] + [
            f"evader {i}" for i in range(len(self.evaders))
        ]

    def replace(self, **changes) -> Scenario:
        """A copy with some fields changed."""
        from dataclasses import replace

        return replace(self, **changes)


@dataclass
class Batch:
    """``B`` games as arrays (see the module docstring for shapes and units)."""

    pose: np.ndarray
    target: np.ndarray
    evader_kind: np.ndarray
    sched_t: np.ndarray
    sched_v: np.ndarray
    sched_n: np.ndarray
    obs_pos: np.ndarray
    obs_vel: np.ndarray
    obs_radius: np.ndarray
    params: np.ndarray
    n_pursuers: int
    simulation: SimulationParams
    robot: RobotParams
    names: list[str]

    @property
    def size(self) -> int:
        """Number of games ``B``."""
        return self.pose.shape[0]

    @property
    def n_robots(self) -> int:
        """Robots per game ``R`` (pursuers and evaders)."""
        return self.pose.shape[1]

    @classmethod
    def from_scenarios(cls, scenarios: Sequence[Scenario]) -> Batch:
        """Pack games with equal robot and obstacle counts and equal simulation settings."""
        if not scenarios:
            raise ScenarioError("a batch needs at least one scenario, got none")
        first = scenarios[0]
        shape = (len(first.pursuers), len(first.evaders), len(first.obstacles))
        for b, sc in enumerate(scenarios):
            if (len(sc.pursuers), len(sc.evaders), len(sc.obstacles)) != shape:
                raise ScenarioError(
                    f"scenario {b} has (pursuers, evaders, obstacles) = "
                    f"{(len(sc.pursuers), len(sc.evaders), len(sc.obstacles))}, expected {shape} "
                    "like scenario 0"
                )
            if sc.simulation != first.simulation:
                raise ScenarioError(f"scenario {b} has other simulation settings than scenario 0")
        n_p, n_e, n_o = shape
        bsz = len(scenarios)
        n_seg = max(len(e.motion.times) for sc in scenarios for e in sc.evaders)
        pose = np.zeros((bsz, n_p + n_e, 5))
        target = np.zeros((bsz, n_p), dtype=np.int64)
        kind = np.zeros((bsz, n_e), dtype=np.int64)
        sched_t = np.full((bsz, n_e, n_seg), np.inf)
        sched_v = np.zeros((bsz, n_e, n_seg, 2))
        sched_n = np.zeros((bsz, n_e), dtype=np.int64)
        obs_pos = np.zeros((bsz, n_o, 2))
        obs_vel = np.zeros((bsz, n_o, 2))
        obs_r = np.zeros((bsz, n_o))
        params = np.zeros(
            (bsz, len(pack(first.robot, first.autopilot, first.controller, first.simulation)))
        )
        for b, sc in enumerate(scenarios):
            for i, p in enumerate(sc.pursuers):
                pose[b, i] = (*p.position, p.heading, p.speed, 0.0)
                target[b, i] = p.target
            for j, e in enumerate(sc.evaders):
                pose[b, n_p + j] = (*e.position, e.heading, e.speed, 0.0)
                s = len(e.motion.times)
                sched_t[b, j, :s] = e.motion.times
                sched_v[b, j, :s] = e.motion.velocities
                sched_n[b, j] = s
            for k, o in enumerate(sc.obstacles):
                obs_pos[b, k] = o.position
                obs_vel[b, k] = o.velocity
                obs_r[b, k] = o.radius
            params[b] = pack(sc.robot, sc.autopilot, sc.controller, sc.simulation)
        return cls(
            pose, target, kind, sched_t, sched_v, sched_n, obs_pos, obs_vel, obs_r, params,
            n_p, first.simulation, first.robot, first.robot_names,
        )  # fmt: skip
