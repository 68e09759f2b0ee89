"""The world of a game: robots, evader motions, obstacles; and batches of games.

A :class:`Scenario` is one game described with Python objects.  A :class:`Batch` is ``B``
games packed as arrays with a leading batch axis, the form the engine consumes:

======================  ====================  ==========================================
array                   shape                 meaning
======================  ====================  ==========================================
``pose``                ``(B, R, 5)``         ``(x, y, theta, v, omega)`` at t = 0;
                                              rows ``0..P-1`` pursuers, then evaders
``target``              ``(B, P)`` int        evader index each pursuer chases at t = 0
                                              (``allocation`` may change it, see
                                              :mod:`mesc.allocation`)
``params``              ``(B, N_ROWS)``       packed parameters (:data:`mesc.params.ROW`)
``kparams``             ``(B, NK)``           the controller kind's own parameters
``kinds``               ``B`` str             controller kind of each game
``mkind``               ``(B, M)`` int        motion strategy of each mover (evaders, then
                                              obstacles; 0 schedule, :mod:`mesc.evaders`)
``mpar``                ``(B, M, 3)``         strategy parameters
``mwps``                ``(B, M, W, 2)``      waypoints (m); ``mwps_n`` in use
``sched_t``             ``(B, M, S)``         schedule segment start times (s), ascending
``sched_v``             ``(B, M, S, 2)``      segment velocities (m/s)
``sched_n``             ``(B, M)`` int        segments in use
``obs_pos``             ``(B, K, 2)``         obstacle centres at t = 0 (m)
``obs_radius``          ``(B, K)``            obstacle radii (m)
======================  ====================  ==========================================
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .allocation import Allocation
from .errors import ScenarioError
from .evaders import MotionStrategy, Schedule, _real, _vec2, strategy_of
from .params import (
    ActuationParams,
    AutopilotParams,
    DisturbanceParams,
    EscParams,
    RobotParams,
    SensingParams,
    SimulationParams,
    pack,
    pack_fields,
)


def _physical(heading: float | None, speed: float) -> None:
    """Initial conditions a robot can have: headings within 1e6 rad (where the engine's
    ``sincos`` keeps full accuracy), speeds within 1e6 m/s."""
    from ._validate import at_most

    if heading is not None:
        at_most("heading", heading, 1e6, "rad")
    at_most("speed", speed, 1e6, "m/s")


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
        _physical(self.heading, self.speed)


@dataclass(frozen=True)
class Evader:
    """An evader robot: initial condition, its motion (a velocity schedule) and strategy.

    The evader is a robot of the same kind as the pursuers, driven by the same autopilot.
    Without a ``strategy`` its motion gives the velocity command at each instant (the
    paper's straight line, or a schedule like Table III); with one
    (:class:`~mesc.evaders.Waypoints`, :class:`~mesc.evaders.Flee`,
    :class:`~mesc.evaders.RandomWalk`) see :mod:`mesc.evaders` (``Flee`` cruises on the
    motion; a random walk replaces the motion when the game is realized).
    """

    position: tuple[float, float]
    motion: Schedule = field(default_factory=lambda: Schedule.constant((0.0, 0.0)))
    heading: float | None = None
    speed: float = 0.0
    strategy: object | None = None

    def __post_init__(self) -> None:
        from .evaders import Waypoints

        object.__setattr__(self, "position", _vec2("position", self.position))
        strategy = strategy_of(self.strategy)
        if (
            strategy is not None
            and not strategy.uses_motion
            and self.motion != Schedule.constant((0.0, 0.0))
        ):
            raise ScenarioError(
                f"`motion` is not used by a {strategy.name} evader (its strategy sets the "
                f"velocity); leave it out, got {self.motion!r}"
            )
        if self.heading is None:
            vx, vy = self.motion.velocities[0]
            if isinstance(self.strategy, Waypoints):
                vx = self.strategy.points[0][0] - self.position[0]
                vy = self.strategy.points[0][1] - self.position[1]
            object.__setattr__(self, "heading", math.atan2(vy, vx) if (vx or vy) else 0.0)
        object.__setattr__(self, "heading", _real("heading", self.heading))
        object.__setattr__(self, "speed", _real("speed", self.speed))
        _physical(self.heading, self.speed)


@dataclass(frozen=True)
class Obstacle:
    """A disc obstacle: centre at t = 0 (m), radius (m), and how it moves.

    It moves like an evader (the same registry, :mod:`mesc.evaders`), without dynamics: a
    ``motion`` schedule (``velocity`` is the constant one, zero = static), or a
    ``strategy`` (waypoints, flee, random walk...) whose velocity it follows exactly.
    """

    position: tuple[float, float]
    radius: float = 1.0
    velocity: tuple[float, float] = (0.0, 0.0)
    motion: Schedule | None = None
    strategy: object | None = None

    def __post_init__(self) -> None:

        object.__setattr__(self, "position", _vec2("position", self.position))
        object.__setattr__(self, "velocity", _vec2("velocity", self.velocity))
        r = _real("radius", self.radius)
        if r <= 0:
            raise ScenarioError(f"`radius` must be positive, got {self.radius!r}")
        object.__setattr__(self, "radius", r)
        if self.motion is None:
            object.__setattr__(self, "motion", Schedule.constant(self.velocity))
        elif self.velocity != (0.0, 0.0) and self.motion != Schedule.constant(self.velocity):
            raise ScenarioError(
                f"an obstacle takes `velocity` or `motion`, not both, got {self.velocity!r} "
                f"and {self.motion!r}"
            )
        elif len(self.motion.times) == 1:  # a constant motion is its velocity
            object.__setattr__(self, "velocity", self.motion.velocities[0])
        strategy = strategy_of(self.strategy)
        if (
            strategy is not None
            and not strategy.uses_motion
            and self.motion != Schedule.constant((0.0, 0.0))
        ):
            raise ScenarioError(
                f"`motion` is not used by a {strategy.name} obstacle (its strategy sets the "
                f"velocity); leave it out, got {self.motion!r}"
            )


def _strategy(params: object) -> MotionStrategy:
    """The registered strategy of a mover's ``strategy`` parameters (not None)."""
    st = strategy_of(params)
    assert st is not None  # strategy_of gives None only for None
    return st


def _drawn(mover: Evader | Obstacle) -> bool:
    """Whether realising a game draws the mover's motion (a strategy with ``realize``: a
    random walk)."""
    st = strategy_of(mover.strategy)
    return st is not None and st.realize is not None


def _motion(mover: Evader | Obstacle) -> Schedule:
    """A mover's schedule (an obstacle's ``__post_init__`` always fills it in)."""
    assert mover.motion is not None
    return mover.motion


def _box(name: str, value) -> tuple[tuple[float, float], tuple[float, float]]:
    arr = np.asarray(value, dtype=float) if value is not None else None
    if (
        arr is None
        or arr.shape != (2, 2)
        or not np.all(np.isfinite(arr))
        or np.any(arr[:, 1] <= arr[:, 0])
        or not np.all(np.isfinite(arr[:, 1] - arr[:, 0]))
    ):
        raise ScenarioError(
            f"`{name}` must be [[x_min, x_max], [y_min, y_max]] with finite bounds and widths, "
            f"min < max, got {value!r}"
        )
    return (float(arr[0, 0]), float(arr[0, 1])), (float(arr[1, 0]), float(arr[1, 1]))


@dataclass(frozen=True)
class RandomSpec:
    """What to draw instead of fixing it, the paper's way (Section III.C).

    Positions are drawn uniformly in axis-aligned boxes, by rejection, so that every drawn
    object keeps ``min_separation`` (m) of clearance (surface to surface) from every robot and
    obstacle placed before it.

    Attributes
    ----------
    pursuers : tuple of int
        Indices of the pursuers whose positions are drawn (the paper: all but the first).
    pursuer_box : ((x_min, x_max), (y_min, y_max)) or None
        Box for the drawn pursuers (m).
    obstacles : int
        Number of obstacles drawn and added to the listed ones.
    obstacle_box : ((x_min, x_max), (y_min, y_max)) or None
        Box for the drawn obstacle centres (m).
    obstacle_radius : float
        Radius of the drawn obstacles (m).
    min_separation : float
        Clearance kept between drawn objects and everything else (m).
    max_tries : int
        Rejection-sampling attempts per object before giving up.
    """

    pursuers: tuple[int, ...] = ()
    pursuer_box: tuple[tuple[float, float], tuple[float, float]] | None = None
    obstacles: int = 0
    obstacle_box: tuple[tuple[float, float], tuple[float, float]] | None = None
    obstacle_radius: float = 1.0
    min_separation: float = 1.0
    max_tries: int = 10_000

    def __post_init__(self) -> None:
        idx = tuple(self.pursuers)
        if any(isinstance(i, bool) or not isinstance(i, int) or i < 0 for i in idx) or len(
            set(idx)
        ) != len(idx):
            raise ScenarioError(
                f"`random.pursuers` must be distinct non-negative pursuer indices, got {list(idx)}"
            )
        object.__setattr__(self, "pursuers", idx)
        if idx:
            object.__setattr__(self, "pursuer_box", _box("random.pursuer_box", self.pursuer_box))
        if (
            isinstance(self.obstacles, bool)
            or not isinstance(self.obstacles, int)
            or self.obstacles < 0
        ):
            raise ScenarioError(
                f"`random.obstacles` must be a non-negative integer, got {self.obstacles!r}"
            )
        if self.obstacles:
            object.__setattr__(self, "obstacle_box", _box("random.obstacle_box", self.obstacle_box))
        if _real("random.obstacle_radius", self.obstacle_radius) <= 0:
            raise ScenarioError(
                f"`random.obstacle_radius` must be positive, got {self.obstacle_radius!r}"
            )
        if _real("random.min_separation", self.min_separation) < 0:
            raise ScenarioError(
                f"`random.min_separation` must be non-negative, got {self.min_separation!r}"
            )
        if (
            isinstance(self.max_tries, bool)
            or not isinstance(self.max_tries, int)
            or self.max_tries < 1
        ):
            raise ScenarioError(
                f"`random.max_tries` must be a positive integer, got {self.max_tries!r}"
            )


GAME_KINDS = ("game", "autopilot")


@dataclass(frozen=True)
class Scenario:
    """One game: robots, obstacles and every parameter, passed explicitly.

    ``kind = "game"`` needs at least one pursuer and one evader; ``kind = "autopilot"`` is an
    autopilot test (experiment A): robots following velocity schedules, no pursuer needed.
    With a :class:`RandomSpec` the scenario is a *template*: :meth:`realize` draws the random
    positions from ``seed`` (``simulate`` does this for you).
    """

    pursuers: tuple[Pursuer, ...]
    evaders: tuple[Evader, ...]
    obstacles: tuple[Obstacle, ...] = ()
    robot: RobotParams = field(default_factory=RobotParams)
    autopilot: AutopilotParams = field(default_factory=AutopilotParams)
    controller: EscParams = field(default_factory=EscParams)
    simulation: SimulationParams = field(default_factory=SimulationParams)
    name: str = "game"
    kind: str = "game"
    seed: int = 0
    random: RandomSpec | None = None
    description: str = ""
    allocation: Allocation = field(default_factory=Allocation)
    sensing: SensingParams = field(default_factory=SensingParams)
    actuation: ActuationParams = field(default_factory=ActuationParams)
    disturbance: DisturbanceParams = field(default_factory=DisturbanceParams)

    def __post_init__(self) -> None:

        object.__setattr__(self, "pursuers", tuple(self.pursuers))
        object.__setattr__(self, "evaders", tuple(self.evaders))
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        if self.kind not in GAME_KINDS:
            raise ScenarioError(
                f"`kind` must be one of {', '.join(map(repr, GAME_KINDS))}, got {self.kind!r}"
            )
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ScenarioError(
                f"`simulation.seed` must be a non-negative integer, got {self.seed!r}"
            )
        if not self.evaders:
            raise ScenarioError("`evaders` must hold at least one evader, got none")
        if not isinstance(self.allocation, Allocation):
            raise ScenarioError(f"`allocation` must be an Allocation, got {self.allocation!r}")
        for name, cls in (
            ("sensing", SensingParams),
            ("actuation", ActuationParams),
            ("disturbance", DisturbanceParams),
        ):
            if not isinstance(getattr(self, name), cls):
                raise ScenarioError(
                    f"`{name}` must be a {cls.__name__}, got {getattr(self, name)!r}"
                )
        dt = self.simulation.dt
        steps = round(self.sensing.delay / dt)
        if abs(steps * dt - self.sensing.delay) > 1e-9 * max(dt, self.sensing.delay):
            raise ScenarioError(
                f"`sensing.delay` must be a multiple of simulation.dt ({dt:g} s), got "
                f"{self.sensing.delay!r} (nearest: {steps * dt:g})"
            )
        if self.sensing.delay > self.simulation.duration:
            # (its buffers keep delay / dt samples of every position: refused, not allocated)
            raise ScenarioError(
                f"`sensing.delay` must be at most simulation.duration ({self.simulation.duration:g}"
                f" s; a longer delay measures only the start), got {self.sensing.delay!r}"
            )
        if self.kind == "game" and not self.pursuers:
            raise ScenarioError("`pursuers` must hold at least one pursuer in a game, got none")
        for i, p in enumerate(self.pursuers):
            if not 0 <= p.target < len(self.evaders):
                raise ScenarioError(
                    f"`pursuers[{i}].target` must be an evader index in 0..{len(self.evaders) - 1},"
                    f" got {p.target!r}"
                )
        if self.random is not None:
            bad = [i for i in self.random.pursuers if i >= len(self.pursuers)]
            if bad:
                raise ScenarioError(
                    f"`random.pursuers` must index the {len(self.pursuers)} listed pursuers, got {bad[0]}"
                )
        elif not any(
            e.strategy is not None and _strategy(e.strategy).realize is not None
            for e in self.evaders
        ):
            self._check_overlaps()  # a random walk is drawn when realized; checked then

    def _check_overlaps(self) -> None:
        """Reject robots starting inside an obstacle or on another robot."""
        body = self.robot.body_radius
        robots = [(f"pursuers[{i}]", p.position) for i, p in enumerate(self.pursuers)] + [
            (f"evaders[{j}]", e.position) for j, e in enumerate(self.evaders)
        ]
        for a in range(len(robots)):
            for b in range(a + 1, len(robots)):
                d = math.dist(robots[a][1], robots[b][1])
                if d < 2 * body:
                    raise ScenarioError(
                        f"`{robots[b][0]}.position` {list(robots[b][1])} is on {robots[a][0]} "
                        f"({d:.3g} m apart); robots must start at least 2 * robot.body_radius = "
                        f"{2 * body:g} m apart"
                    )
        for name, pos in robots:
            for k, o in enumerate(self.obstacles):
                d = math.dist(pos, o.position)
                if d < o.radius + body:
                    raise ScenarioError(
                        f"`{name}.position` {list(pos)} is inside obstacles[{k}] ({d:.3g} m from "
                        f"its centre); a robot must start at least radius + robot.body_radius = "
                        f"{o.radius + body:g} m from an obstacle centre"
                    )

    @property
    def robot_names(self) -> list[str]:
        """Names of the robots in engine order (pursuers, then evaders).

        An autopilot test without pursuers (experiment A) has no game, so its robots are
        not evaders: ``"robot"`` (one) or ``"robot 0"``, ... (several).  These names are
        used everywhere a robot is named (trajectory, figures, replay, errors).
        """
        if self.kind == "autopilot" and not self.pursuers:
            n = len(self.evaders)
            return ["robot"] if n == 1 else [f"robot {i}" for i in range(n)]
        return [f"pursuer {i}" for i in range(len(self.pursuers))] + [
            f"evader {i}" for i in range(len(self.evaders))
        ]

    def replace(self, **changes) -> Scenario:
        """A copy with some fields changed."""
        from dataclasses import replace

        return replace(self, **changes)

    @property
    def draws_motions(self) -> bool:
        """Whether :meth:`realize` draws some evader's or obstacle's motion (a random walk),
        beyond the positions of :meth:`placements`."""
        return any(_drawn(e) for e in self.evaders) or any(_drawn(o) for o in self.obstacles)

    def placements(self, seed: int) -> tuple[list[tuple[float, float]], list[tuple[float, float]]]:
        """The random placement of :meth:`realize` from ``seed``: the positions (m) of the
        pursuers listed in :attr:`random` (in that order) and of its random obstacles.
        Empty lists when nothing is random.  :meth:`placements_of` for many seeds."""
        pts_p, pts_o = self.placements_of([seed])
        return [tuple(p) for p in pts_p[0].tolist()], [tuple(p) for p in pts_o[0].tolist()]

    def placements_of(self, seeds) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`placements` of every seed of ``seeds`` (n,): the drawn pursuers' positions
        ``(n, len(random.pursuers), 2)`` and the random obstacles' ``(n, random.obstacles,
        2)`` (m), in one compiled pass (:func:`mesc.placing.place`).

        Rejection sampling, one point at a time, from ``numpy.random.default_rng(seed)``: a
        point is uniform in its box (x, then y) and kept when it is ``min_separation`` clear
        of everything placed before it (the fixed robots and obstacles, then the points
        kept), at most ``max_tries`` tries.  The environments' restarts use it directly
        (:meth:`mesc.envs.batched.GameBatch.reset_lanes`).
        """
        from .placing import PLACED, draw

        spec = self.random
        n = len(seeds)
        if spec is None:
            return np.zeros((n, 0, 2)), np.zeros((n, 0, 2))
        body = self.robot.body_radius
        fixed = [p.position for i, p in enumerate(self.pursuers) if i not in spec.pursuers]
        fixed += [e.position for e in self.evaders]
        fixed_r = [body] * len(fixed) + [o.radius for o in self.obstacles]
        fixed += [o.position for o in self.obstacles]
        n_p = len(spec.pursuers)
        boxes = [sum(spec.pursuer_box or (), ())] * n_p
        boxes += [sum(spec.obstacle_box or (), ())] * spec.obstacles
        radii = [body] * n_p + [spec.obstacle_radius] * spec.obstacles
        pts, status = draw(seeds, fixed, fixed_r, boxes, radii, spec.min_separation, spec.max_tries)
        failed = np.flatnonzero(status != PLACED)
        if failed.size:
            i = int(status[failed[0]])
            what, box = (
                (f"pursuers[{spec.pursuers[i]}]", spec.pursuer_box)
                if i < n_p
                else (f"random obstacle {i - n_p}", spec.obstacle_box)
            )
            raise ScenarioError(
                f"could not place {what} in {list(map(list, box or ()))} with min_separation "
                f"{spec.min_separation:g} m after {spec.max_tries} tries; enlarge the box or "
                "lower `random.min_separation`"
            )
        return pts[:, :n_p], pts[:, n_p:]

    def realize(self, seed: int | None = None) -> Scenario:
        """The concrete game: draw what :attr:`random` asks for, from ``seed``.

        ``seed`` defaults to :attr:`seed`. Evaders on a random walk get their schedule drawn
        too. A scenario with nothing to draw is returned with only its seed set (the seed
        also keys the noise of the imperfections, :mod:`mesc.imperfections`). The same seed
        always gives the same game.
        """
        walkers = [j for j, e in enumerate(self.evaders) if _drawn(e)]
        walking = [k for k, o in enumerate(self.obstacles) if _drawn(o)]
        seed = self.seed if seed is None else seed
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ScenarioError(f"`seed` must be a non-negative integer, got {seed!r}")
        if self.random is None and not walkers and not walking:
            # nothing to draw; the seed still keys the imperfections' noise
            return self if int(seed) == self.seed else self.replace(seed=int(seed))
        evaders = list(self.evaders)
        listed = list(self.obstacles)
        if walkers or walking:
            walk_rng = np.random.default_rng([int(seed), 2])  # a stream apart from the positions
            dur = self.simulation.duration
            for j in walkers:
                e = evaders[j]
                motion = _strategy(e.strategy).realize(e.strategy, e.heading, dur, walk_rng)
                evaders[j] = Evader(e.position, motion, e.heading, e.speed, None)
            for k in walking:
                o = listed[k]
                motion = _strategy(o.strategy).realize(o.strategy, 0.0, dur, walk_rng)
                listed[k] = Obstacle(o.position, o.radius, motion=motion)
        if self.random is None:
            return self.replace(evaders=tuple(evaders), obstacles=tuple(listed), seed=int(seed))
        spec = self.random
        drawn_p, drawn_o = self.placements(int(seed))
        pursuers = list(self.pursuers)
        for i, pt in zip(spec.pursuers, drawn_p, strict=True):
            p = pursuers[i]
            pursuers[i] = Pursuer(pt, p.heading, p.speed, p.target)
        obstacles = listed + [Obstacle(pt, spec.obstacle_radius) for pt in drawn_o]
        return self.replace(
            pursuers=tuple(pursuers),
            evaders=tuple(evaders),
            obstacles=tuple(obstacles),
            random=None,
            seed=int(seed),
        )


@dataclass
class Batch:
    """``B`` games as arrays (see the module docstring for shapes and units)."""

    pose: np.ndarray
    target: np.ndarray
    params: np.ndarray
    kparams: np.ndarray
    kinds: list[str]
    measured: np.ndarray
    mkind: np.ndarray
    mpar: np.ndarray
    mwps: np.ndarray
    mwps_n: np.ndarray
    sched_t: np.ndarray
    sched_v: np.ndarray
    sched_n: np.ndarray
    obs_pos: np.ndarray
    obs_radius: np.ndarray
    n_pursuers: int
    n_evaders: int
    simulation: SimulationParams
    robot: RobotParams
    names: list[str]
    #: The (realized) scenarios the batch was packed from, when known.
    scenarios: list[Scenario] | None = None

    @property
    def size(self) -> int:
        """Number of games ``B``."""
        return self.pose.shape[0]

    @property
    def n_robots(self) -> int:
        """Robots per game ``R`` (pursuers and evaders)."""
        return self.pose.shape[1]

    @property
    def n_obstacles(self) -> int:
        """Obstacles per game ``K``."""
        return self.obs_pos.shape[1]

    @property
    def evader_kind(self) -> np.ndarray:
        """Motion strategy id of each evader, ``(B, E)``."""
        return self.mkind[:, : self.n_evaders]

    @property
    def evader_par(self) -> np.ndarray:
        """Strategy parameters of each evader, ``(B, E, 3)``."""
        return self.mpar[:, : self.n_evaders]

    @classmethod
    def from_scenarios(cls, scenarios: Sequence[Scenario]) -> Batch:
        """Pack games with equal robot and obstacle counts and equal simulation settings."""
        from .controllers import get_controller
        from .evaders import strategy_id

        if not scenarios:
            raise ScenarioError("a batch needs at least one scenario, got none")
        for b, sc in enumerate(scenarios):
            if not isinstance(sc, Scenario):
                raise ScenarioError(
                    f"scenario {b} of a batch must be a mesc.Scenario, got {type(sc).__name__} "
                    f"{sc!r}"
                )
        scenarios = [sc.realize() for sc in scenarios]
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
        movers = [list(sc.evaders) + list(sc.obstacles) for sc in scenarios]
        n_m = n_e + n_o
        n_seg = max([len(_motion(m).times) for ms in movers for m in ms] or [1])
        packed = [
            [_strategy(m.strategy).pack(m.strategy) if m.strategy is not None else None
             for m in ms]
            for ms in movers
        ]  # fmt: skip
        n_wp = max([len(pk[1]) for row in packed for pk in row if pk is not None] or [1])
        n_wp = max(n_wp, 1)
        specs = [get_controller(sc.controller.kind) for sc in scenarios]
        n_k = max(s.rows for s in specs)
        pose = np.zeros((bsz, n_p + n_e, 5))
        target = np.zeros((bsz, n_p), dtype=np.int64)
        mkind = np.zeros((bsz, n_m), dtype=np.int64)
        mpar = np.zeros((bsz, n_m, 3))
        mwps = np.zeros((bsz, n_m, n_wp, 2))
        mwps_n = np.zeros((bsz, n_m), dtype=np.int64)
        sched_t = np.full((bsz, n_m, n_seg), np.inf)
        sched_v = np.zeros((bsz, n_m, n_seg, 2))
        sched_n = np.zeros((bsz, n_m), dtype=np.int64)
        obs_pos = np.zeros((bsz, n_o, 2))
        obs_r = np.zeros((bsz, n_o))
        params = np.zeros(
            (bsz, pack(first.robot, first.autopilot, first.controller, first.simulation).shape[0])
        )
        kparams = np.zeros((bsz, n_k))
        measured = np.zeros(bsz, dtype=bool)
        for b, sc in enumerate(scenarios):
            for i, p in enumerate(sc.pursuers):
                pose[b, i] = (*p.position, p.heading, p.speed, 0.0)
                target[b, i] = p.target
            for j, e in enumerate(sc.evaders):
                pose[b, n_p + j] = (*e.position, e.heading, e.speed, 0.0)
            for m, mover in enumerate(movers[b]):
                motion = _motion(mover)
                s = len(motion.times)
                sched_t[b, m, :s] = motion.times
                sched_v[b, m, :s] = motion.velocities
                sched_n[b, m] = s
                pk = packed[b][m]
                if pk is not None:
                    par, pts = pk
                    mkind[b, m] = strategy_id(strategy_of(mover.strategy))
                    mpar[b, m] = par
                    if pts:
                        mwps[b, m, : len(pts)] = pts
                    mwps_n[b, m] = len(pts)
            for k, o in enumerate(sc.obstacles):
                obs_pos[b, k] = o.position
                obs_r[b, k] = o.radius
            params[b] = pack(
                sc.robot, sc.autopilot, sc.controller, sc.simulation,
                ignores_range=specs[b].ignores_range,
                balanced=sc.allocation.rule == "balanced", alloc_period=sc.allocation.period,
                sensing=sc.sensing, actuation=sc.actuation, disturbance=sc.disturbance,
                seed=sc.seed,
            )  # fmt: skip
            kp = pack_fields(sc.controller.options)
            kparams[b, : kp.shape[0]] = kp
            measured[b] = sc.controller.target_velocity == "measured"
        return cls(
            pose, target, params, kparams, [s.name for s in specs], measured, mkind, mpar, mwps,
            mwps_n, sched_t, sched_v, sched_n, obs_pos, obs_r, n_p, n_e, first.simulation,
            first.robot, first.robot_names, list(scenarios),
        )  # fmt: skip
