"""The paper's experiments: A (Section III.A), B (III.B), C1 and C2 (III.C).

Each experiment is a :class:`~mesc.world.Scenario` (or two, for B) and a function that
runs it and returns the numbers reported in ``metrics.json``.  ``PAPER`` holds every number
the paper reports, keyed like ours.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .engine import Result, simulate
from .ensemble import EnsembleSpec, ensemble_statistics, run_ensemble
from .errors import ParameterError
from .esc import formation_equilibrium
from .metrics import distance_series, game_metrics, step_response_metrics
from .params import ROW, AutopilotParams, RobotParams
from .scenario_file import shipped
from .world import Scenario, Schedule

#: Every number of Section III, keyed like ``metrics.json``.
PAPER: dict = {
    "A": {
        "settling_time_x_s": 2.0696,
        "settling_time_y_s": 2.1823,
        "mse_x": 3.1375e-4,
        "mse_y": 6.4739e-4,
        "k_way": 238.0,
        "model": "full",
    },
    "B": {"modified": {"final_pursuer_pursuer_m": 5.032, "final_pursuer_evader_m": 2.905}},
    "C1": {
        "min_pursuer_pursuer_m": 2.071, "min_pursuer_pursuer_t_s": 30.77,
        "min_pursuer_evader_m": 2.678, "min_pursuer_evader_t_s": 87.36,
        "min_pursuer_obstacle_m": 2.425, "min_pursuer_obstacle_t_s": 25.49,
        "final_pursuer_pursuer_m": 5.0, "final_pursuer_evader_m": 3.0,
    },
    "C2": {
        "min_pursuer_pursuer_m": 3.346, "min_pursuer_pursuer_t_s": 74.64,
        "min_pursuer_evader_m": 1.954, "min_pursuer_evader_t_s": 75.16,
        "min_pursuer_obstacle_m": 3.481, "min_pursuer_obstacle_t_s": 42.4,
        "final_pursuer_pursuer_m": 5.0, "final_pursuer_evader_m": 3.0,
    },
    "abstract": {
        "min_pursuer_pursuer_m": 2.071, "min_pursuer_evader_m": 1.954,
        "min_pursuer_obstacle_m": 2.425,
    },
}  # fmt: skip


@dataclass(frozen=True)
class ExperimentSettings:
    """Overrides of the shipped experiment files (``None`` keeps the file's value).

    The files in ``mesc/scenarios`` are the one source of truth for the experiments; these
    overrides serve ``--model`` and the evidence scripts of docs/interpretation.md.
    """

    model: str | None = None
    #: Robot of the ESC experiments (B, C1, C2).
    robot: RobotParams | None = None
    #: Robot of experiment A (the file has the paper's robot without turn-rate bound).
    robot_a: RobotParams | None = None
    autopilot: AutopilotParams | None = None
    duration_a: float | None = None
    duration_b: float | None = None
    duration_c: float | None = None
    #: Ensemble run beside the nominal B, C1 and C2 (``None``: none).
    ensemble: EnsembleSpec | None = None


def _apply(
    sc: Scenario, settings: ExperimentSettings, robot: RobotParams | None, duration: float | None
) -> Scenario:
    sim = sc.simulation
    if settings.model is not None:
        sim = sim.replace(model=settings.model)
    if duration is not None:
        sim = sim.replace(duration=duration)
    return sc.replace(
        simulation=sim,
        robot=robot or sc.robot,
        autopilot=settings.autopilot or sc.autopilot,
    )


def scenario_a(settings: ExperimentSettings = ExperimentSettings()) -> Scenario:
    """Experiment A: one robot follows the Table III velocity schedule (shipped ``A.toml``)."""
    return _apply(shipped("A"), settings, settings.robot_a, settings.duration_a)


def scenario_b(kind: str, settings: ExperimentSettings = ExperimentSettings()) -> Scenario:
    """Experiment B (Table IV), ``kind`` "standard" or "modified" (``B_<kind>.toml``)."""
    return _apply(shipped(f"B_{kind}"), settings, settings.robot, settings.duration_b)


def scenario_c(number: int, settings: ExperimentSettings = ExperimentSettings()) -> Scenario:
    """Experiment C1 or C2 (Tables V-VII; ``C1.toml``, ``C2.toml``)."""
    return _apply(shipped(f"C{number}"), settings, settings.robot, settings.duration_c)


def table_iii(sc: Scenario | None = None) -> Schedule:
    """The Table III velocity schedule, as shipped in ``A.toml``."""
    return (sc or shipped("A")).evaders[0].motion


def metrics_a(result: Result, b: int = 0) -> dict:
    """Experiment-A metrics of robot 0's tracking of its schedule (``kind = "autopilot"``).

    Settling time and steady-state MSE per earth axis (:func:`step_response_metrics`);
    None (``null`` in ``metrics.json``) where the game holds no segment to measure them on
    (a game shorter than the schedule's first step on that axis).
    """
    st = result.states()
    t = result.t
    starts = result.batch.sched_t[b, 0, : result.batch.sched_n[b, 0]]
    out = {}
    for axis, key in ((0, "x"), (1, "y")):
        m = step_response_metrics(t, st["v" + key][b, :, 0], result.command[b, :, 0, axis], starts)
        out[f"settling_time_{key}_s"] = m["settling_time_s"] if m["settling_times_s"] else None
        out[f"mse_{key}"] = m["mse"] if math.isfinite(m["mse"]) else None
        out[f"settling_times_{key}_s"] = m["settling_times_s"]
    out["k_way"] = float(result.batch.params[b, ROW.k_way])
    out["model"] = result.model
    pos = result.state[b, :, 0, :2]
    wp = result.waypoints()[b, :, 0]
    out["max_waypoint_lag_m"] = float(np.max(np.linalg.norm(wp - pos, axis=1)))
    return out


def run_a(settings: ExperimentSettings = ExperimentSettings()) -> tuple[dict, Result]:
    """Run experiment A; returns (metrics, result)."""
    res = simulate(scenario_a(settings))
    return metrics_a(res), res


def run_b(settings: ExperimentSettings = ExperimentSettings()) -> tuple[dict, dict[str, Result]]:
    """Run experiment B, standard and modified ESC from the same start."""
    out, results = {}, {}
    for kind in ("standard", "modified"):
        sc = scenario_b(kind, settings)
        res = simulate(sc)
        out[kind] = game_metrics(res)
        results[kind] = res
    return out, results


def run_c(number: int, settings: ExperimentSettings = ExperimentSettings()) -> tuple[dict, Result]:
    """Run experiment C1 or C2."""
    sc = scenario_c(number, settings)
    res = simulate(sc)
    return game_metrics(res), res


def scenario_of(name: str, settings: ExperimentSettings = ExperimentSettings()) -> Scenario:
    """The nominal game of experiment ``name``: "B" (the modified ESC), "C1" or "C2"."""
    if name == "B":
        return scenario_b("modified", settings)
    if name in ("C1", "C2"):
        return scenario_c(int(name[1]), settings)
    raise ParameterError(f"`experiment` must be one of B, C1, C2 for an ensemble, got {name!r}")


def run_ensemble_experiment(
    name: str, settings: ExperimentSettings, record_every: int = 0
) -> tuple[dict, Result]:
    """Run the ensemble of experiment ``name`` (B: its modified ESC) under ``settings.ensemble``.

    Returns
    -------
    (dict, Result)
        :func:`mesc.ensemble.ensemble_statistics` (the ``"ensemble"`` entry of
        ``metrics.json``) and the ensemble's batch.
    """
    spec = settings.ensemble or EnsembleSpec()
    res = run_ensemble(scenario_of(name, settings), spec, record_every=record_every)
    return ensemble_statistics(res, spec), res


def _settling_time(result: Result, side: float, radius: float, tolerance: float) -> float | None:
    """First recorded time from which every pursuer-pursuer and pursuer-evader distance of
    game 0 stays within ``tolerance`` (relative) of ``side`` and ``radius``."""
    d = distance_series(result, 0)
    ok = np.all(np.abs(d["pursuer_pursuer"] - side) <= tolerance * side, axis=1) & np.all(
        np.abs(d["pursuer_evader"][:, :, 0] - radius) <= tolerance * radius, axis=1
    )
    if not ok[-1]:
        return None
    bad = np.flatnonzero(~ok)
    return float(result.t[bad[-1] + 1]) if bad.size else float(result.t[0])


def run_b_equal_gains(
    settings: ExperimentSettings = ExperimentSettings(), tolerance: float = 0.01
) -> dict:
    """Experiment B (modified ESC) with ``K_at = K_aa`` (Table IV's ``K_aa``, 0.01).

    With equal gains the three-pursuer equilibrium (:func:`mesc.esc.formation_equilibrium`)
    is ``r = (delta_it + 3 delta_ij) / (1 + 3 sqrt(3))`` = 2.9050 m, side 5.0317 m, whatever
    the common value; the paper's B numbers (2.905, 5.032) are these to every printed digit.

    Returns
    -------
    dict
        ``k_at``, ``k_aa`` (equal), ``table_iv_k_at`` (the file's); ``analytic_pursuer_pursuer_m`` / ``analytic_pursuer_evader_m``;
        the simulated ``final_pursuer_pursuer_m`` / ``final_pursuer_evader_m`` (each pair and
        pursuer) and their means; ``settling_time_s``: the first recorded time from which
        every distance stays within ``tolerance`` (relative, ``settling_tolerance``) of the
        analytic values (``None`` if it never does); ``duration_s``.
    """
    sc = scenario_b("modified", settings)
    esc = dataclasses.replace(sc.controller, k_at=sc.controller.k_aa)
    res = simulate(sc.replace(controller=esc))
    m = game_metrics(res)
    side, radius = formation_equilibrium(len(sc.pursuers), esc)
    return {
        "k_at": esc.k_at,
        "k_aa": esc.k_aa,
        "table_iv_k_at": sc.controller.k_at,
        "analytic_pursuer_pursuer_m": side,
        "analytic_pursuer_evader_m": radius,
        "final_pursuer_pursuer_m": m["final_pursuer_pursuer_m"],
        "final_pursuer_evader_m": m["final_pursuer_evader_m"],
        "mean_final_pursuer_pursuer_m": float(np.mean(m["final_pursuer_pursuer_m"])),
        "mean_final_pursuer_evader_m": float(np.mean(m["final_pursuer_evader_m"])),
        "settling_time_s": _settling_time(res, side, radius, tolerance),
        "settling_tolerance": tolerance,
        "duration_s": m["duration_s"],
    }


def pursuer_speeds(result: Result, b: int = 0) -> dict:
    """Commanded and reached pursuer speeds of recorded game ``b``.

    The speed limit (``RobotParams.speed_limit``) caps the ESC command handed to the
    autopilot; the robot cruises at ``k1 k_way T`` = 0.985 of its command and may overshoot
    in turns.  The robot's true speed limit is its wheels' (``actuation.wheel_speed_limit``,
    rad/s; top speed ``wheel_radius`` times it), ``inf`` in the paper's model.  Returns
    ``speed_limit_m_s`` (the command limit), ``wheel_speed_limit_rad_s`` and
    ``top_speed_m_s`` (the true limit; None where there is none), ``limits_used``
    ("command", "wheel speed", "command and wheel speed" or "none": the limits of the
    game, from its parameters), ``max_command_m_s`` (largest commanded speed),
    ``time_at_limit_s`` (recorded time with a pursuer's command at the limit, summed over
    pursuers; sample spacing times count), ``max_speed_m_s`` (largest speed a pursuer
    reached) and ``max_speed_t_s`` (when), ``time_above_limit_s`` (recorded time with a
    pursuer faster than the limit, summed over pursuers), ``median_speed_m_s`` (median over
    pursuers and samples); likewise ``turn_rate_limit_rad_s`` (the bound on the autopilot's
    ``omega_c``) and ``max_turn_rate_rad_s`` (the largest turn rate a pursuer reached).
    """
    n_p = result.batch.n_pursuers
    st = result.states()
    speed = np.hypot(st["vx"][b, :, :n_p], st["vy"][b, :, :n_p])
    cmd = np.linalg.norm(result.command[b, :, :n_p], axis=-1)
    limit = float(result.batch.params[b, ROW.speed_limit])
    wheel = float(result.batch.params[b, ROW.wheel_speed_limit])
    radius = float(result.batch.params[b, ROW.wheel_radius])
    true_limit = bool(np.isfinite(wheel))
    used = [
        name for name, on in (("command", np.isfinite(limit)), ("wheel speed", true_limit)) if on
    ]
    dt = float(result.t[1] - result.t[0]) if len(result.t) > 1 else 0.0
    at_limit = cmd >= limit * (1.0 - 1e-9) if np.isfinite(limit) else np.zeros_like(cmd, bool)
    return {
        "speed_limit_m_s": limit,
        "wheel_speed_limit_rad_s": wheel if true_limit else None,
        "top_speed_m_s": radius * wheel if true_limit else None,
        "limits_used": " and ".join(used) or "none",
        "max_command_m_s": float(cmd.max()),
        "time_at_limit_s": float(at_limit.sum() * dt),
        "max_speed_m_s": float(speed.max()),
        "max_speed_t_s": float(result.t[np.unravel_index(np.argmax(speed), speed.shape)[0]]),
        "time_above_limit_s": float((speed > limit).sum() * dt),
        "median_speed_m_s": float(np.median(speed)),
        "turn_rate_limit_rad_s": float(result.batch.params[b, ROW.turn_rate_limit]),
        "max_turn_rate_rad_s": float(np.abs(st["omega"][b, :, :n_p]).max()),
    }
