"""Evader strategies (beyond the paper, which has a straight-line evader).

=============  ====================================================================
strategy       velocity command at time t
=============  ====================================================================
schedule       the evader's piecewise-constant schedule (straight line: one segment;
               Table III: eleven) -- the paper's evader
waypoints      ``speed`` towards the current waypoint; the next one once within
               ``reach``; after the last, stop (or start over with ``loop``)
flee           its schedule plus ``gain * sum (x_e - x_p) / |x_e - x_p|^2`` over the
               pursuers closer than ``range`` (repulsion growing as 1/d), clipped to
               ``speed`` (choose it below the pursuers' speed limit)
random walk    drawn when the game is realized: a schedule of ``period``-long
               segments at ``speed``, each heading the previous one plus a uniform
               turn in ``[-turn, turn]`` rad, from the game's seed
=============  ====================================================================

Every command is then clipped to the robot speed limit and executed by the evader's own
autopilot, like a pursuer's.

Strategies are registered (:func:`register_strategy`): a frozen dataclass of parameters
(the table in a scenario file, ``[evaders.waypoints]``), how it is packed, and a compiled
kernel.  Obstacles move through the same registry (``[obstacles.waypoints]``, a
``schedule``...).  The kernels' contract::

    kernel(par, wp, n_wp, wpi, x, y, X, Y, n_p, ln, base_vx, base_vy) -> (vx, vy, wpi)

``par`` (3,) the packed parameters, ``wp`` (W, 2) the waypoints (``n_wp`` in use), ``wpi``
the mover's waypoint counter, ``(x, y)`` its position (m), ``X``, ``Y`` (R, nl) every robot's
position in the block (pursuers are rows ``0..n_p-1``, lane ``ln``), ``base_v*`` its
schedule's velocity now (m/s).  Returns its velocity command and the new counter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._jit import kernel, specialise
from .errors import ScenarioError
from .stages import clip_speed

KIND_SCHEDULE = 0


def _vec2(name: str, value) -> tuple[float, float]:
    if type(value) is tuple and len(value) == 2:  # the common case, without NumPy (sweeps)
        x, y = value
        if type(x) is float and type(y) is float and math.isfinite(x) and math.isfinite(y):
            return value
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


def _pos(name: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
        raise ScenarioError(f"`{name}` must be a positive number, got {v!r}")
    return float(v)


@dataclass(frozen=True)
class Waypoints:
    """Visit ``points`` (m) in order at ``speed`` (m/s); ``reach`` (m) counts as arrived."""

    points: tuple[tuple[float, float], ...]
    speed: float
    reach: float = 1.0
    loop: bool = False

    def __post_init__(self) -> None:
        pts = np.asarray(self.points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) == 0 or not np.all(np.isfinite(pts)):
            raise ScenarioError(
                f"`waypoints.points` must be a non-empty list of [x, y], got {self.points!r}"
            )
        object.__setattr__(self, "points", tuple(map(tuple, pts.tolist())))
        object.__setattr__(self, "speed", _pos("waypoints.speed", self.speed))
        object.__setattr__(self, "reach", _pos("waypoints.reach", self.reach))
        if not isinstance(self.loop, bool):
            raise ScenarioError(f"`waypoints.loop` must be true or false, got {self.loop!r}")


@dataclass(frozen=True)
class Flee:
    """Flee the pursuers sensed within ``range`` (m), at most ``speed`` (m/s)."""

    speed: float
    range: float = 10.0
    gain: float = 5.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "speed", _pos("flee.speed", self.speed))
        object.__setattr__(self, "range", _pos("flee.range", self.range))
        object.__setattr__(self, "gain", _pos("flee.gain", self.gain))


@dataclass(frozen=True)
class RandomWalk:
    """``period``-long straight segments at ``speed``, turning by up to ``turn`` rad each."""

    speed: float
    period: float = 5.0
    turn: float = 0.8

    def __post_init__(self) -> None:
        object.__setattr__(self, "speed", _pos("random_walk.speed", self.speed))
        object.__setattr__(self, "period", _pos("random_walk.period", self.period))
        object.__setattr__(self, "turn", _pos("random_walk.turn", self.turn))

    def schedule(self, heading: float, duration: float, rng: np.random.Generator):
        """Draw the walk as a :class:`~mesc.world.Schedule` covering ``duration`` (s)."""
        n = max(1, int(math.ceil(duration / self.period)))
        turns = rng.uniform(-self.turn, self.turn, size=n)
        turns[0] = 0.0
        heads = heading + np.cumsum(turns)
        times = tuple(float(k * self.period) for k in range(n))
        vels = tuple((self.speed * math.cos(h), self.speed * math.sin(h)) for h in heads)
        return Schedule(times, vels)


@kernel
def waypoints_command(par, wp, n_wp, wpi, x, y, X, Y, n_p, ln, base_vx, base_vy):
    """``speed`` towards the current waypoint; the next one within ``reach``; after the
    last, stop (or start over with ``loop``).  ``par = (speed, reach, loop)``."""
    i = wpi
    if i >= n_wp:
        return 0.0, 0.0, i
    dx = wp[i, 0] - x
    dy = wp[i, 1] - y
    d2 = dx * dx + dy * dy
    if d2 < par[1] * par[1]:
        i += 1
        if i >= n_wp:
            if par[2] > 0.5:
                i = 0
            else:
                return 0.0, 0.0, i
        dx = wp[i, 0] - x
        dy = wp[i, 1] - y
        d2 = dx * dx + dy * dy
    if d2 == 0.0:
        return 0.0, 0.0, i
    s = par[0] / math.sqrt(d2)
    return dx * s, dy * s, i


@kernel
def flee_command(par, wp, n_wp, wpi, x, y, X, Y, n_p, ln, base_vx, base_vy):
    """The schedule plus ``gain sum (x_e - x_p) / |x_e - x_p|^2`` over the pursuers within
    ``range``, clipped to ``speed``.  ``par = (speed, range^2, gain)``."""
    rx = 0.0
    ry = 0.0
    for p in range(n_p):
        dx = x - X[p, ln]
        dy = y - Y[p, ln]
        d2 = dx * dx + dy * dy
        if 0.0 < d2 < par[1]:
            rx += dx / d2
            ry += dy / d2
    vx, vy = clip_speed(base_vx + par[2] * rx, base_vy + par[2] * ry, par[0])
    return vx, vy, wpi


# ---------------------------------------------------------------- the registry


@dataclass(frozen=True)
class MotionStrategy:
    """A registered motion strategy of evaders (and obstacles).

    Attributes
    ----------
    name : str
        Its table name in scenario files (``[evaders.<name>]``).
    params : type
        Its frozen parameter dataclass (the table's fields).
    kernel : numba dispatcher or None
        The compiled command (contract in the module docstring); ``None`` for a strategy
        that is drawn into a schedule when the game is realized (``realize``).
    pack : callable
        ``pack(params) -> (par, points)``: three floats and a list of waypoints.
    uses_motion : bool
        The strategy reads the mover's schedule (``velocity`` / ``schedule`` in the file).
    realize : callable or None
        ``realize(params, heading, duration, rng) -> Schedule``.
    plugin : mesc.plugins.PluginInfo or None
        Where a plug-in comes from (``None`` for the built-in strategies).
    """

    name: str
    params: type
    kernel: Any
    pack: Any
    uses_motion: bool = False
    realize: Any = None
    plugin: Any = None


_STRATEGIES: dict[str, MotionStrategy] = {}
_IDS: dict[str, int] = {}


def register_strategy(strategy: MotionStrategy, *, replace: bool = False) -> MotionStrategy:
    """Register a motion strategy (built-ins below; a plug-in calls this once)."""
    if strategy.name in _STRATEGIES and not replace:
        raise ScenarioError(f"motion strategy {strategy.name!r} is already registered")
    _IDS.setdefault(strategy.name, len(_IDS) + 1)
    _STRATEGIES[strategy.name] = strategy
    global _dispatch
    _dispatch = None
    return strategy


def register_evader(
    name: str, params: type, command: Any, *, uses_motion: bool = False, replace: bool = False
) -> MotionStrategy:
    """Register an evader plug-in: ``command(x, y, X, Y, n_p, ln, base_vx, base_vy, p) ->
    (vx, vy)`` with a frozen dataclass of at most three float parameters (contract in
    :mod:`mesc.plugins`).  Returns the registered strategy."""
    from .plugins import evader_strategy

    return register_strategy(
        evader_strategy(name, params, command, uses_motion=uses_motion), replace=replace
    )


def strategies() -> list[str]:
    """Names of the registered strategies, then the installed plug-ins not loaded yet."""
    from .plugins import EVADER_GROUP, entry_points

    return list(_STRATEGIES) + [n for n in entry_points(EVADER_GROUP) if n not in _STRATEGIES]


def strategy_of(obj) -> MotionStrategy | None:
    """The registered strategy whose parameter dataclass ``obj`` is (None for None)."""
    if obj is None:
        return None
    for s in _STRATEGIES.values():
        if type(obj) is s.params:
            return s
    from .plugins import EVADER_GROUP, entry_points

    # parameters of an installed plug-in made in Python before a scenario named it: load
    # the plug-ins not loaded yet, then look again
    unloaded = [n for n in entry_points(EVADER_GROUP) if n not in _STRATEGIES]
    for name in unloaded:
        found = strategy_named(name)
        if type(obj) is found.params:
            return found
    raise ScenarioError(
        f"`strategy` must be one of the registered strategies "
        f"({', '.join(s.params.__name__ for s in _STRATEGIES.values())}), got {obj!r}"
    )


def strategy_named(name: str) -> MotionStrategy:
    """The strategy registered under ``name``, loading an installed plug-in of that name."""
    if name not in _STRATEGIES:
        from .errors import ParameterError
        from .plugins import EVADER_GROUP, entry_points, load_entry_point

        ep = entry_points(EVADER_GROUP).get(name)
        if ep is None:
            raise ScenarioError(
                f"unknown motion strategy {name!r}; registered: {', '.join(map(repr, strategies()))}"
            )
        try:
            found = load_entry_point(EVADER_GROUP, ep)
        except ParameterError as exc:
            raise ScenarioError(str(exc)) from None
        if not isinstance(found, MotionStrategy):
            raise ScenarioError(
                f"plug-in {name!r} (entry point {ep.value!r}) must give a MotionStrategy, "
                f"got {type(found).__name__}"
            )
        register_strategy(found, replace=True)
    return _STRATEGIES[name]


def strategy_id(strategy: MotionStrategy | None) -> int:
    """The small integer the kernels dispatch on (0: the schedule alone)."""
    return 0 if strategy is None or strategy.kernel is None else _IDS[strategy.name]


def _chain_end(kind, par, wp, n_wp, wpi, x, y, X, Y, n_p, ln, base_vx, base_vy):
    return base_vx, base_vy, wpi


def _chain_link(kind, par, wp, n_wp, wpi, x, y, X, Y, n_p, ln, base_vx, base_vy):
    if kind == KIND_ID:  # noqa: F821 - bound by specialise
        return KERNEL(par, wp, n_wp, wpi, x, y, X, Y, n_p, ln, base_vx, base_vy)  # noqa: F821
    return NEXT(kind, par, wp, n_wp, wpi, x, y, X, Y, n_p, ln, base_vx, base_vy)  # noqa: F821


_dispatch = None


def motion_dispatch():
    """The compiled dispatch over the registered strategies, ``(kind, ...) -> (vx, vy,
    wpi)``: a chain of one comparison per strategy, made from the registry (no hand-written
    if/elif)."""
    global _dispatch
    if _dispatch is None:
        link = specialise(_chain_end, "motion_end", inline=True)
        for s in _STRATEGIES.values():
            if s.kernel is None:
                continue
            tag = f"motion_{s.name}_{link.__name__}"
            link = specialise(
                _chain_link, tag[:120], inline=True, KIND_ID=_IDS[s.name], KERNEL=s.kernel,
                NEXT=link,
            )  # fmt: skip
        _dispatch = link
    return _dispatch


def _pack_waypoints(w: Waypoints):
    return (w.speed, w.reach, float(w.loop)), list(w.points)


def _pack_flee(f: Flee):
    return (f.speed, f.range**2, f.gain), []


def _realize_walk(w: RandomWalk, heading: float, duration: float, rng):
    return w.schedule(heading, duration, rng)


register_strategy(MotionStrategy("waypoints", Waypoints, waypoints_command, _pack_waypoints))
register_strategy(MotionStrategy("flee", Flee, flee_command, _pack_flee, uses_motion=True))
register_strategy(
    MotionStrategy("random_walk", RandomWalk, None, lambda w: ((0.0, 0.0, 0.0), []),
                   realize=_realize_walk)
)  # fmt: skip
