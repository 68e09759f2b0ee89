"""Parameter sets of the paper as frozen dataclasses (SI units), with validation.

Defaults are the paper's: Table I (robot), Table II (backstepping gains), Table IV / V
(modified ESC).  Values the paper does not give (robot and obstacle sizes, the command speed
limit, the standard-ESC range) are marked as such; their choice is argued in
``docs/interpretation.md``.

The numeric kernels take parameters as one flat ``float64`` vector per game, laid out by
:func:`pack`; the ``P_*`` names below are that layout (indices, not tuning constants).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np

from . import _validate as v

# Layout of the packed parameter vector read by the compiled kernels.
P_MASS, P_A, P_INERTIA, P_WHEEL_R, P_HALF_W, P_BODY_R, P_VMAX = range(7)
P_K1, P_K2, P_K3, P_K4, P_KWAY = range(7, 12)
P_ESC_MOD, P_KAT, P_KAA, P_KAO, P_DIT, P_DIJ, P_DIK, P_KESC, P_DRANGE, P_ROBS = range(12, 22)
P_DT, P_DIV_SPEED, P_MODEL_FULL, P_TV_MEASURED, P_WMAX, P_EULER, P_DIV_TURN = range(22, 29)
P_GATE_W, P_ATT_LIM, P_BAR_K, P_BAR_R, P_SWIRL, P_ROBUST = range(29, 35)
P_ALLOC_RULE, P_ALLOC_PERIOD = range(35, 37)
P_TRUE_ESC, P_TE_AMP, P_TE_FREQ, P_TE_SPREAD, P_TE_HP, P_TE_LP = range(37, 43)
P_CENTER, P_BAR_SOFT, P_TIE = range(43, 46)
N_PARAMS = 46

MODELS = ("full", "reduced")
INTEGRATORS = ("rk4", "euler")
ESC_KINDS = ("standard", "modified", "robust", "true_esc")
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
            v.positive(f"autopilot.{name}", getattr(self, name))
            v.at_most(f"autopilot.{name}", getattr(self, name), 1e6)


@dataclass(frozen=True)
class EscParams(_Params):
    """(Modified) ESC of eq. (21)-(31); defaults from Table V (the pursuit-evasion game).

    Attributes
    ----------
    kind : str
        ``"modified"`` (eq. 30-31, pursuer pairs gated by ``d_range``) or ``"standard"``
        (eq. 29, every pursuer pair interacts); beyond the paper ``"robust"``
        (:mod:`mesc.robust`) and ``"true_esc"`` (:mod:`mesc.true_esc`).
    k_at, k_aa, k_ao : float
        Weights of the target, pursuer-pursuer and obstacle potentials (1/m^2 s-scaled).
    delta_it, delta_ij, delta_ik : float
        Desired pursuer-target, pursuer-pursuer and pursuer-obstacle distances (m).
    k : float
        Input constant k^i of eq. (29) (s^-1 m^-2 scaled).
    d_range : float
        Pursuer sensing range of K_ij^mod, eq. (30) (m). Table IV: 7.2 (Table V gives none).
    r_obs : float
        Obstacle detection range of K_ik^obs, eq. (31) (m). Table V: 7.55.
    target_velocity : str
        What ``x_t-dot`` of eq. (29) is: ``"command"`` (the evader's velocity as given by its
        motion, Tables IV/V list it as an ESC parameter) or ``"measured"`` (the evader's
        current earth-frame velocity).
    gate_width, attraction_limit, barrier_gain, barrier_range, swirl : float
        Used by ``kind = "robust"`` only (:mod:`mesc.robust`, not in the paper): width of the
        smooth gates (m), limit of the target attraction (m/s), barrier gain (m^2/s) and
        range (m), tangential share of the obstacle push.
    centering_gain, barrier_softening, tie_speed : float
        Also ``kind = "robust"`` only: stiffness of the linear spring ``centering_gain
        (d - delta_it)`` added to the target term (1/s), the offset (m) added to the gap in
        the barrier ``1/(gap + barrier_softening)``, which bounds the push and its slope,
        and the tangential command speed (m/s) over which the swirl's side blends.
    dither_amplitude, dither_frequency, frequency_spread, highpass, lowpass
        Used by ``kind = "true_esc"`` only (:mod:`mesc.true_esc`, not in the paper): dither
        radius (m), base frequency (rad/s), per-pursuer frequency increment (fraction),
        high- and low-pass cut-offs (rad/s).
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
    gate_width: float = 2.0
    attraction_limit: float = 2.5
    barrier_gain: float = 1.0
    barrier_range: float = 2.0
    swirl: float = 0.6
    centering_gain: float = 0.5
    barrier_softening: float = 0.25
    tie_speed: float = 0.2
    dither_amplitude: float = 0.5
    dither_frequency: float = 1.0
    frequency_spread: float = 0.15
    highpass: float = 0.5
    lowpass: float = 0.1

    def __post_init__(self) -> None:
        v.one_of("controller.kind", self.kind, ESC_KINDS)
        for name in ("gate_width", "attraction_limit", "barrier_range"):
            v.positive(f"controller.{name}", getattr(self, name))
        v.non_negative("controller.barrier_gain", self.barrier_gain)
        v.non_negative("controller.swirl", self.swirl)
        v.non_negative("controller.centering_gain", self.centering_gain)
        v.positive("controller.barrier_softening", self.barrier_softening)
        v.positive("controller.tie_speed", self.tie_speed)
        for name in ("dither_amplitude", "dither_frequency", "highpass", "lowpass"):
            v.positive(f"controller.{name}", getattr(self, name))
        v.non_negative("controller.frequency_spread", self.frequency_spread)
        v.one_of("controller.target_velocity", self.target_velocity, TARGET_VELOCITY)
        for name in ("k_at", "k_aa", "k", "delta_it", "delta_ij", "delta_ik"):
            v.positive(f"controller.{name}", getattr(self, name))
        v.non_negative("controller.k_ao", self.k_ao)
        v.positive_or_inf("controller.d_range", self.d_range)
        v.positive_or_inf("controller.r_obs", self.r_obs)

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


def pack(
    robot: RobotParams, autopilot: AutopilotParams, esc: EscParams, sim: SimulationParams
) -> np.ndarray:
    """Flatten one game's parameters into the kernel vector, shape ``(N_PARAMS,)``."""
    p = np.empty(N_PARAMS)
    p[P_MASS] = robot.mass
    p[P_A] = robot.axle_offset
    p[P_INERTIA] = robot.inertia
    p[P_WHEEL_R] = robot.wheel_radius
    p[P_HALF_W] = robot.half_width
    p[P_BODY_R] = robot.body_radius
    p[P_VMAX] = robot.speed_limit
    p[P_WMAX] = robot.turn_rate_limit
    p[P_K1] = autopilot.k1
    p[P_K2] = autopilot.k2
    p[P_K3] = autopilot.k3
    p[P_K4] = autopilot.k4
    p[P_KWAY] = autopilot.k_way
    p[P_ESC_MOD] = 0.0 if esc.kind == "standard" else 1.0
    p[P_ROBUST] = 1.0 if esc.kind == "robust" else 0.0
    p[P_GATE_W] = esc.gate_width
    p[P_ATT_LIM] = esc.attraction_limit
    p[P_BAR_K] = esc.barrier_gain
    p[P_BAR_R] = esc.barrier_range
    p[P_SWIRL] = esc.swirl
    p[P_CENTER] = esc.centering_gain
    p[P_BAR_SOFT] = esc.barrier_softening
    p[P_TIE] = esc.tie_speed
    p[P_TRUE_ESC] = 1.0 if esc.kind == "true_esc" else 0.0
    p[P_TE_AMP] = esc.dither_amplitude
    p[P_TE_FREQ] = esc.dither_frequency
    p[P_TE_SPREAD] = esc.frequency_spread
    p[P_TE_HP] = esc.highpass
    p[P_TE_LP] = esc.lowpass
    p[P_KAT] = esc.k_at
    p[P_KAA] = esc.k_aa
    p[P_KAO] = esc.k_ao
    p[P_DIT] = esc.delta_it
    p[P_DIJ] = esc.delta_ij
    p[P_DIK] = esc.delta_ik
    p[P_KESC] = esc.k
    # Squared ranges: the kernels compare squared distances (no square root per pair).
    p[P_DRANGE] = esc.d_range**2 if esc.kind != "standard" else math.inf
    p[P_ROBS] = esc.r_obs**2
    p[P_DT] = sim.dt
    p[P_DIV_SPEED] = sim.divergence_speed
    p[P_MODEL_FULL] = 1.0 if sim.model == "full" else 0.0
    p[P_TV_MEASURED] = 1.0 if esc.target_velocity == "measured" else 0.0
    p[P_EULER] = 1.0 if sim.integrator == "euler" else 0.0
    p[P_DIV_TURN] = sim.divergence_turn_rate
    # allocation is a property of the scenario (mesc.allocation); Batch sets it
    p[P_ALLOC_RULE] = 0.0
    p[P_ALLOC_PERIOD] = math.inf
    return p


def unpack_esc(p: np.ndarray) -> EscParams:
    """The :class:`EscParams` of a packed parameter vector (inverse of :func:`pack`)."""
    modified = p[P_ESC_MOD] > 0.5
    return EscParams(
        kind=(
            ("robust" if p[P_ROBUST] > 0.5 else "true_esc" if p[P_TRUE_ESC] > 0.5 else "modified")
            if modified
            else "standard"
        ),
        k_at=float(p[P_KAT]),
        k_aa=float(p[P_KAA]),
        k_ao=float(p[P_KAO]),
        delta_it=float(p[P_DIT]),
        delta_ij=float(p[P_DIJ]),
        delta_ik=float(p[P_DIK]),
        k=float(p[P_KESC]),
        d_range=float(math.sqrt(p[P_DRANGE])) if modified else 7.2,
        r_obs=float(math.sqrt(p[P_ROBS])),
        target_velocity="measured" if p[P_TV_MEASURED] > 0.5 else "command",
        gate_width=float(p[P_GATE_W]),
        attraction_limit=float(p[P_ATT_LIM]),
        barrier_gain=float(p[P_BAR_K]),
        barrier_range=float(p[P_BAR_R]),
        swirl=float(p[P_SWIRL]),
        centering_gain=float(p[P_CENTER]),
        barrier_softening=float(p[P_BAR_SOFT]),
        tie_speed=float(p[P_TIE]),
        dither_amplitude=float(p[P_TE_AMP]),
        dither_frequency=float(p[P_TE_FREQ]),
        frequency_spread=float(p[P_TE_SPREAD]),
        highpass=float(p[P_TE_HP]),
        lowpass=float(p[P_TE_LP]),
    )
