"""Parameter sets of the paper as frozen dataclasses (SI units), with validation.

Defaults are the paper's: Table I (robot), Table II (backstepping gains), Table IV / V
(modified ESC).  Values the paper does not give (robot and obstacle sizes, the command speed
limit, the standard-ESC range) are marked as such; their choice is argued in
``docs/interpretation.md``.

The compiled stages read one game's parameters as a column of a ``float64`` array with a
row per parameter.  The rows are derived from the dataclass fields (:data:`ROW`, names as
the fields') plus a few derived quantities (reciprocals, squared ranges); :func:`pack`
builds the column and :func:`unpack` inverts it (round trip tested).  A controller kind's
own parameters (its dataclass, registered with the kind) are packed the same way by
:func:`pack_fields`.
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np

from . import _validate as v

MODELS = ("full", "reduced")
INTEGRATORS = ("rk4", "euler")
TARGET_VELOCITY = ("command", "measured")


class _Params:
    """Mixin: dict round trip and ``replace`` for the frozen parameter dataclasses."""

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)  # type: ignore[call-overload]

    @classmethod
    def from_dict(cls, data: dict[str, Any], where: str = ""):
        from .errors import ParameterError

        names = {f.name for f in fields(cls)}  # type: ignore[arg-type]
        unknown = sorted(set(data) - names)
        if unknown:
            raise ParameterError(
                f"unknown field `{where}{unknown[0]}`; expected one of: {', '.join(sorted(names))}"
            )
        return cls(**data)

    def replace(self, **changes: Any):
        return replace(self, **changes)  # type: ignore[type-var]


@dataclass(frozen=True)
class RobotParams(_Params):
    """Differential-drive robot, Table I, plus sizes and limits the paper leaves out.

    Attributes
    ----------
    mass : float
        Robot mass m (kg). Table I: 62.
    axle_offset : float
        Distance a between the wheel axis and the centre of mass C (m). Table I: 1e-5.
    inertia : float
        Moment of inertia I_c about C (kg m^2). Table I ("total inertia"): 1.24.
    wheel_radius : float
        Wheel radius R_a (m). Table I: 0.1.
    half_width : float
        Half the robot width L (m). Table I: 0.2.
    body_radius : float
        Collision radius of the robot body (m). Not in the paper; 0.3 m encloses 2L = 0.4 m.
    speed_limit : float
        Largest commanded speed |(v_x, v_y)| handed to the autopilot (m/s). Not in the paper;
        needed to keep the sampled autopilot stable (see docs/interpretation.md). ``inf``
        disables it.
    turn_rate_limit : float
        Bound on the autopilot's angular-velocity command ``omega_c`` of eq. (15) (rad/s).
        Not in the paper; bounded steering (see docs/interpretation.md). ``inf`` disables it.
    """

    mass: float = 62.0
    axle_offset: float = 1e-5
    inertia: float = 1.24
    wheel_radius: float = 0.1
    half_width: float = 0.2
    body_radius: float = 0.3
    speed_limit: float = 2.5
    turn_rate_limit: float = 3.0

    def __post_init__(self) -> None:
        v.positive("robot.mass", self.mass)
        v.non_negative("robot.axle_offset", self.axle_offset)
        v.positive("robot.inertia", self.inertia)
        v.positive("robot.wheel_radius", self.wheel_radius)
        v.positive("robot.half_width", self.half_width)
        v.positive("robot.body_radius", self.body_radius)
        v.positive_or_inf("robot.speed_limit", self.speed_limit)
        v.positive_or_inf("robot.turn_rate_limit", self.turn_rate_limit)
        for name, limit, unit in (
            ("mass", 1e6, "kg"),
            ("axle_offset", 100.0, "m"),
            ("inertia", 1e7, "kg m^2"),
            ("wheel_radius", 100.0, "m"),
            ("half_width", 100.0, "m"),
            ("body_radius", 100.0, "m"),
            ("speed_limit", 1e6, "m/s"),
            ("turn_rate_limit", 1e6, "rad/s"),
        ):
            v.at_most(f"robot.{name}", getattr(self, name), limit, unit)


@dataclass(frozen=True)
class AutopilotParams(_Params):
    """Modified backstepping autopilot, Table II and eq. (19)-(20).

    Attributes
    ----------
    k1, k2, k3 : float
        Kinematic gains K = [k1 k2 k3] of eq. (15) (1/s, rad/m^2, 1/m). Table II: 1, 8, 1.
    k4 : float
        Velocity-loop gain of eq. (18) (1/s). Table II: 1.48.
    k_way : float
        Waypoint constant of eq. (19)-(20) (dimensionless). Section II.B: 197 (Section III.A
        says 238; see docs/interpretation.md).
    """

    k1: float = 1.0
    k2: float = 8.0
    k3: float = 1.0
    k4: float = 1.48
    k_way: float = 197.0

    def __post_init__(self) -> None:
        for name in ("k1", "k2", "k3", "k4", "k_way"):
            # (named as in a scenario file: the autopilot's gains are [controller] fields)
            v.positive(f"controller.{name}", getattr(self, name))
            v.at_most(f"controller.{name}", getattr(self, name), 1e6)


@dataclass(frozen=True)
class EscParams(_Params):
    """The pursuers' controller: its kind, and the potentials of eq. (21)-(31).

    Defaults from Table V (the pursuit-evasion game).  The potentials' weights, desired
    distances and ranges are shared by every kind that uses them (they also define the
    desired formation of the encirclement test); a kind's own parameters are its
    ``options`` (a frozen dataclass registered with the kind, see
    :mod:`mesc.controllers`).

    Attributes
    ----------
    kind : str
        A registered controller kind: ``"modified"`` (eq. 30-31, pursuer pairs gated by
        ``d_range``), ``"standard"`` (eq. 29, every pursuer pair interacts); beyond the
        paper ``"robust"``, ``"true_esc"``, ``"pure_pursuit"``, ``"apollonius"`` and any
        plug-in (``mesc.controllers.kinds()`` lists them).
    k_at, k_aa, k_ao : float
        Weights of the target, pursuer-pursuer and obstacle potentials (1/m^2 s-scaled).
    delta_it, delta_ij, delta_ik : float
        Desired pursuer-target, pursuer-pursuer and pursuer-obstacle distances (m).
    k : float
        Input constant k^i of eq. (29) (s^-1 m^-2 scaled).
    d_range : float
        Pursuer sensing range of K_ij^mod, eq. (30) (m). Table IV: 7.2 (Table V gives none).
        The standard ESC ignores it (every pair interacts).
    r_obs : float
        Obstacle detection range of K_ik^obs, eq. (31) (m). Table V: 7.55.
    target_velocity : str
        What ``x_t-dot`` of eq. (29) is: ``"command"`` (the evader's velocity as given by its
        motion, Tables IV/V list it as an ESC parameter) or ``"measured"`` (the evader's
        current earth-frame velocity).
    options : dataclass or None
        The kind's own parameters (an instance of its registered dataclass); ``None`` takes
        that dataclass's defaults.
    """

    kind: str = "modified"
    k_at: float = 0.0009
    k_aa: float = 0.012
    k_ao: float = 0.048
    delta_it: float = 3.0
    delta_ij: float = 5.0
    delta_ik: float = 8.0
    k: float = 10.0
    d_range: float = 7.2
    r_obs: float = 7.55
    target_velocity: str = "command"
    options: Any = None

    def __post_init__(self) -> None:
        from .controllers import get_controller

        spec = get_controller(self.kind, where="controller.kind")
        v.one_of("controller.target_velocity", self.target_velocity, TARGET_VELOCITY)
        for name in ("k_at", "k_aa", "k", "delta_it", "delta_ij", "delta_ik"):
            v.positive(f"controller.{name}", getattr(self, name))
        v.non_negative("controller.k_ao", self.k_ao)
        v.positive_or_inf("controller.d_range", self.d_range)
        v.positive_or_inf("controller.r_obs", self.r_obs)
        # physically absurd but finite values would overflow the step (a blow-up at t = 0)
        for name in ("k_at", "k_aa", "k_ao", "k"):
            v.at_most(f"controller.{name}", getattr(self, name), 1e6)
        for name in ("delta_it", "delta_ij", "delta_ik"):
            v.at_most(f"controller.{name}", getattr(self, name), 1e6, "m")
        if self.options is None:
            object.__setattr__(self, "options", spec.params())
        elif not isinstance(self.options, spec.params):
            from .errors import ParameterError

            raise ParameterError(
                f"`controller.options` of kind {self.kind!r} must be a "
                f"{spec.params.__name__}, got {type(self.options).__name__}"
            )

    def to_dict(self) -> dict[str, Any]:
        """The fields as a flat table: the kind's options inline (as in a ``[controller]``
        table of a scenario file)."""
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "options"}
        out.update(asdict(self.options))
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any], where: str = "") -> EscParams:
        """Inverse of :meth:`to_dict`: the kind's own fields go to its options; a field of
        another kind is refused with the kinds that have it."""
        from .controllers import get_controller, owners_of
        from .errors import ParameterError

        data = dict(data)
        kind = data.get("kind", "modified")
        spec = get_controller(kind, where=f"{where}kind")
        own = {f.name for f in fields(spec.params)}
        common = {f.name for f in fields(cls)} - {"options"}
        for key in data:
            if key not in common and key not in own:
                others = owners_of(key)
                if others:
                    raise ParameterError(
                        f"`{where}{key}` is a parameter of controller kind "
                        f"{', '.join(map(repr, others))}, not of {kind!r}; remove it or set "
                        f"`{where}kind` to that kind"
                    )
                raise ParameterError(
                    f"unknown field `{where}{key}`; expected one of: "
                    f"{', '.join(sorted(common | own))}"
                )
        options = spec.params(**{k: data.pop(k) for k in list(data) if k in own})
        return cls(**data, options=options)

    def replace(self, **changes: Any):
        """A copy with fields changed; a field of the kind's options may be named directly,
        and a change of ``kind`` resets the options to the new kind's defaults."""
        opt_names = {f.name for f in fields(self.options)}
        opt = {k: changes.pop(k) for k in list(changes) if k in opt_names}
        if "kind" in changes and changes["kind"] != self.kind and "options" not in changes:
            changes["options"] = None
        new = replace(self, **changes)
        return replace(new, options=replace(new.options, **opt)) if opt else new

    @classmethod
    def table_iv(cls, kind: str = "modified") -> EscParams:
        """Table IV (experiment B: target tracking and formation, no obstacles)."""
        return cls(kind=kind, k_at=0.0002, k_aa=0.01, k_ao=0.0, d_range=7.2)

    @classmethod
    def table_v(cls) -> EscParams:
        """Table V (experiments C1, C2: the pursuit-evasion game with obstacles)."""
        return cls()


@dataclass(frozen=True)
class SimulationParams(_Params):
    """Sampled-data simulation settings.

    Attributes
    ----------
    dt : float
        Sampling time T (s): the control is computed every ``dt`` and held over the step;
        also the T of eq. (19)-(20). Paper: 0.005.
    duration : float
        Simulated time (s).
    model : str
        Plant: ``"full"`` (constrained model, eq. 1-2) or ``"reduced"`` (eq. 3-5).
    integrator : str
        ``"rk4"`` (default) or ``"euler"`` (explicit Euler, for comparisons only).
    divergence_speed : float
        A robot whose speed exceeds this (m/s), or whose state is non-finite, is a numerical
        blow-up (:class:`~mesc.errors.SimulationDivergedError`).
    divergence_turn_rate : float
        Likewise for the turn rate (rad/s).
    record_every : int
        Record the trajectory every this many samples (0: record nothing; metrics are
        computed online either way).
    """

    dt: float = 0.005
    duration: float = 200.0
    model: str = "full"
    integrator: str = "rk4"
    divergence_speed: float = 100.0
    divergence_turn_rate: float = 100.0
    record_every: int = 1

    def __post_init__(self) -> None:
        from .errors import ParameterError

        v.positive("simulation.dt", self.dt)
        v.positive("simulation.duration", self.duration)
        if self.dt >= self.duration:
            raise ParameterError(
                f"`simulation.dt` must be smaller than `simulation.duration` "
                f"({self.duration!r} s), got {self.dt!r}"
            )
        v.at_most("simulation.dt", self.dt, 1e3, "s")
        if self.duration / self.dt > 1e9:
            raise ParameterError(
                f"`simulation.duration` must be at most 1e9 steps of `simulation.dt` "
                f"({1e9 * self.dt:g} s), got {self.duration!r}"
            )
        v.one_of("simulation.model", self.model, MODELS)
        v.one_of("simulation.integrator", self.integrator, INTEGRATORS)
        v.positive("simulation.divergence_speed", self.divergence_speed)
        v.positive("simulation.divergence_turn_rate", self.divergence_turn_rate)
        v.at_most("simulation.divergence_speed", self.divergence_speed, 1e9, "m/s")
        v.at_most("simulation.divergence_turn_rate", self.divergence_turn_rate, 1e9, "rad/s")
        if (
            isinstance(self.record_every, bool)
            or not isinstance(self.record_every, int)
            or self.record_every < 0
        ):
            raise ParameterError(
                f"`simulation.record_every` must be a non-negative integer, got {self.record_every!r}"
            )

    @property
    def n_steps(self) -> int:
        """Number of control periods in ``duration`` (rounded to the nearest integer)."""
        return int(round(self.duration / self.dt))


@dataclass(frozen=True)
class SensingParams(_Params):
    """What the pursuers' controller sees of others: the ``[sensing]`` table.

    Every robot's and obstacle's position (and the target velocity of eq. (29)) reaches the
    controllers through a shared measurement, ``x(k - d) + b + sigma n(k)``, with dropouts
    holding the last measurement received (:mod:`mesc.imperfections`; docs/robustness.md).
    The plant, the autopilot and the online metrics keep the true state.  All zero: the
    paper's perfect, instantaneous knowledge (bit for bit).

    Attributes
    ----------
    position_noise : float
        Standard deviation of the white noise on each measured position, per axis, per
        sample (m).
    velocity_noise : float
        Standard deviation of the white noise on the measured target velocity (the
        feed-forward ``x_t-dot`` of eq. (29)), per axis, per sample (m/s).
    bias : float
        Standard deviation of each robot's constant position offset, per axis, drawn once
        per game (m).
    delay : float
        Age of every measurement (s), a multiple of ``simulation.dt``; before ``t = delay``
        the controllers see the positions at ``t = 0``.
    dropout : float
        Probability that a robot's or obstacle's measurement is missing at a sample (the
        last one received is held), in ``[0, 1]``.
    """

    position_noise: float = 0.0
    velocity_noise: float = 0.0
    bias: float = 0.0
    delay: float = 0.0
    dropout: float = 0.0

    def __post_init__(self) -> None:
        from .errors import ParameterError

        for name, unit in (
            ("position_noise", "m"),
            ("velocity_noise", "m/s"),
            ("bias", "m"),
            ("delay", "s"),
        ):
            v.non_negative(f"sensing.{name}", getattr(self, name))
            v.at_most(f"sensing.{name}", getattr(self, name), 1e6, unit)
        v.non_negative("sensing.dropout", self.dropout)
        if self.dropout > 1.0:
            raise ParameterError(
                f"`sensing.dropout` must be a probability in [0, 1], got {self.dropout!r}"
            )


@dataclass(frozen=True)
class ActuationParams(_Params):
    """The motors: the ``[actuation]`` table (:mod:`mesc.imperfections`).

    Attributes
    ----------
    torque_limit : float
        Saturation of each wheel's torque (N m); ``inf``: none.
    wheel_speed_limit : float
        Each wheel's largest angular speed (rad/s): the robot's true speed limit (its top
        speed ``wheel_radius * wheel_speed_limit`` m/s), unlike ``robot.speed_limit``, which
        caps the command; ``inf``: none.
    torque_noise : float
        Standard deviation of the white noise on each wheel's torque, per sample (N m).
    """

    torque_limit: float = math.inf
    wheel_speed_limit: float = math.inf
    torque_noise: float = 0.0

    def __post_init__(self) -> None:
        v.positive_or_inf("actuation.torque_limit", self.torque_limit)
        v.positive_or_inf("actuation.wheel_speed_limit", self.wheel_speed_limit)
        v.non_negative("actuation.torque_noise", self.torque_noise)
        v.at_most("actuation.torque_limit", self.torque_limit, 1e9, "N m")
        v.at_most("actuation.wheel_speed_limit", self.wheel_speed_limit, 1e9, "rad/s")
        v.at_most("actuation.torque_noise", self.torque_noise, 1e9, "N m")


@dataclass(frozen=True)
class DisturbanceParams(_Params):
    """A random force on every robot: the ``[disturbance]`` table (:mod:`mesc.imperfections`).

    Attributes
    ----------
    force_noise : float
        Standard deviation of the force, per axis of the earth frame (N).
    force_correlation : float
        Time constant ``tau`` of its first-order (Ornstein-Uhlenbeck) filter (s): the
        force's autocorrelation is ``exp(-|lag| / tau)``; 0: white (a new force every sample).
    """

    force_noise: float = 0.0
    force_correlation: float = 0.0

    def __post_init__(self) -> None:
        v.non_negative("disturbance.force_noise", self.force_noise)
        v.non_negative("disturbance.force_correlation", self.force_correlation)
        v.at_most("disturbance.force_noise", self.force_noise, 1e9, "N")
        v.at_most("disturbance.force_correlation", self.force_correlation, 1e9, "s")


# ---------------------------------------------------------------- packed rows


def _float_fields(cls) -> tuple[str, ...]:
    return tuple(f.name for f in fields(cls) if f.type in ("float", float))


#: Rows derived from the fields (the kernels read them by these names): the robot, the
#: autopilot, the controller's potentials and the simulation settings, then derived rows.
_DERIVED = (
    "inv_mass",  # 1 / m
    "inv_inertia",  # 1 / (I_c + m a^2), the angular inertia of eq. (4)
    "inv_wheel_radius",  # 1 / R_a
    "inv_half_width",  # 1 / L
    "d_range2",  # squared range of K_ij^mod (inf for kinds that ignore it)
    "r_obs2",  # squared range of K_ik^obs
    "contact2",  # squared contact distance of two robots, (2 body_radius)^2
    "alloc_balanced",  # 1 for the balanced allocation rule (mesc.allocation), else 0
    "alloc_period",  # its re-allocation period (s)
    "delay_samples",  # sensing.delay / dt, rounded (samples)
    "force_decay",  # exp(-dt / force_correlation), the OU filter's pole (0: white)
    "force_gain",  # force_noise sqrt(1 - force_decay^2)
    "noise_seed",  # the game's seed (mesc.imperfections: the counter-based generator)
)
ROW_NAMES = (
    *_float_fields(RobotParams),
    *_float_fields(AutopilotParams),
    *(n for n in _float_fields(EscParams)),
    *_float_fields(SimulationParams),
    *_float_fields(SensingParams),
    *_float_fields(ActuationParams),
    *_float_fields(DisturbanceParams),
    *_DERIVED,
)
#: Row index of every packed parameter, by name (compile-time constants in the kernels).
#: Built from the field names at import time, so its fields are typed ``Any`` for mypy.
ROW: Any = namedtuple("Rows", ROW_NAMES)(*range(len(ROW_NAMES)))
N_ROWS = len(ROW_NAMES)


def pack(
    robot: RobotParams,
    autopilot: AutopilotParams,
    esc: EscParams,
    sim: SimulationParams,
    *,
    ignores_range: bool = False,
    balanced: bool = False,
    alloc_period: float = math.inf,
    sensing: SensingParams | None = None,
    actuation: ActuationParams | None = None,
    disturbance: DisturbanceParams | None = None,
    seed: int = 0,
) -> np.ndarray:
    """One game's parameter column, shape ``(N_ROWS,)`` (see :data:`ROW`).

    ``ignores_range``: the kind ignores ``d_range`` (the standard ESC), stored as an
    infinite squared range.  ``balanced``, ``alloc_period``: the allocation rule.
    ``sensing``, ``actuation``, ``disturbance``: the imperfections (None: all off);
    ``seed``: the game's seed, which keys their random numbers.
    """
    sensing = SensingParams() if sensing is None else sensing
    actuation = ActuationParams() if actuation is None else actuation
    disturbance = DisturbanceParams() if disturbance is None else disturbance
    p = np.empty(N_ROWS)
    for obj in (robot, autopilot, esc, sim, sensing, actuation, disturbance):
        for name in _float_fields(type(obj)):
            p[getattr(ROW, name)] = getattr(obj, name)
    m, a = robot.mass, robot.axle_offset
    p[ROW.inv_mass] = 1.0 / m
    p[ROW.inv_inertia] = 1.0 / (robot.inertia + m * a * a)
    p[ROW.inv_wheel_radius] = 1.0 / robot.wheel_radius
    p[ROW.inv_half_width] = 1.0 / robot.half_width
    # squared ranges: the stages compare squared distances (no square root per pair)
    p[ROW.d_range2] = math.inf if ignores_range else esc.d_range**2
    p[ROW.r_obs2] = esc.r_obs**2
    p[ROW.contact2] = 4.0 * robot.body_radius**2
    p[ROW.alloc_balanced] = 1.0 if balanced else 0.0
    p[ROW.alloc_period] = alloc_period
    p[ROW.delay_samples] = float(round(sensing.delay / sim.dt))
    tau = disturbance.force_correlation
    decay = math.exp(-sim.dt / tau) if tau > 0.0 else 0.0
    p[ROW.force_decay] = decay
    p[ROW.force_gain] = disturbance.force_noise * math.sqrt(1.0 - decay * decay)
    p[ROW.noise_seed] = float(seed)
    return p


def unpack(p: np.ndarray, kind: str = "modified", options: Any = None) -> dict[str, Any]:
    """The dataclasses a column was packed from (inverse of :func:`pack`; the string
    settings, which are not packed, take their defaults)."""
    out: dict[str, Any] = {}
    for key, cls in (
        ("robot", RobotParams),
        ("autopilot", AutopilotParams),
        ("simulation", SimulationParams),
        ("sensing", SensingParams),
        ("actuation", ActuationParams),
        ("disturbance", DisturbanceParams),
    ):
        values: dict[str, Any] = {n: float(p[getattr(ROW, n)]) for n in _float_fields(cls)}
        out[key] = cls(**values)
    esc_values: dict[str, Any] = {n: float(p[getattr(ROW, n)]) for n in _float_fields(EscParams)}
    out["controller"] = EscParams(kind=kind, options=options, **esc_values)
    return out


def field_rows(cls) -> Any:
    """Row indices of a parameter dataclass's float fields, as a named tuple (a controller
    kind's own parameters are read by these names)."""
    names = _float_fields(cls)
    return namedtuple(f"{cls.__name__}Rows", names or ("_none",))(*range(max(len(names), 1)))


def pack_fields(obj) -> np.ndarray:
    """The float fields of a parameter dataclass as a column (see :func:`field_rows`)."""
    names = _float_fields(type(obj))
    return np.array([float(getattr(obj, n)) for n in names] or [0.0])
