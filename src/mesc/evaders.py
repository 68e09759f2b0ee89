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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._jit import kernel
from .errors import ScenarioError
from .esc import clip_speed

KIND_SCHEDULE, KIND_WAYPOINTS, KIND_FLEE = 0, 1, 2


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
        from .world import Schedule

        n = max(1, int(math.ceil(duration / self.period)))
        turns = rng.uniform(-self.turn, self.turn, size=n)
        turns[0] = 0.0
        heads = heading + np.cumsum(turns)
        times = tuple(float(k * self.period) for k in range(n))
        vels = tuple((self.speed * math.cos(h), self.speed * math.sin(h)) for h in heads)
        return Schedule(times, vels)


@kernel
def evader_command(kind, par, wp, n_wp, wp_idx, e_row, st, n_p, base_vx, base_vy):
    """Velocity command (m/s) of the evader in row ``e_row`` of ``st`` (before the speed limit).

    ``par`` holds the strategy parameters (waypoints: speed, reach, loop; flee: speed,
    range^2, gain); ``wp_idx`` is a one-element array with the current waypoint index,
    advanced here.  ``base_v*`` is the schedule's velocity at this instant.
    """
    if kind == KIND_WAYPOINTS:
        x = st[e_row, 0]
        y = st[e_row, 1]
        i = wp_idx[0]
        if i >= n_wp:
            return 0.0, 0.0
        dx = wp[i, 0] - x
        dy = wp[i, 1] - y
        d2 = dx * dx + dy * dy
        if d2 < par[1] * par[1]:
            i += 1
            if i >= n_wp:
                if par[2] > 0.5:
                    i = 0
                else:
                    wp_idx[0] = i
                    return 0.0, 0.0
            wp_idx[0] = i
            dx = wp[i, 0] - x
            dy = wp[i, 1] - y
            d2 = dx * dx + dy * dy
        if d2 == 0.0:
            return 0.0, 0.0
        s = par[0] / math.sqrt(d2)
        return dx * s, dy * s
    if kind == KIND_FLEE:
        rx = 0.0
        ry = 0.0
        for p in range(n_p):
            dx = st[e_row, 0] - st[p, 0]
            dy = st[e_row, 1] - st[p, 1]
            d2 = dx * dx + dy * dy
            if 0.0 < d2 < par[1]:
                rx += dx / d2
                ry += dy / d2
        return clip_speed(base_vx + par[2] * rx, base_vy + par[2] * ry, par[0])
    return base_vx, base_vy
