"""The paper's experiments: A (Section III.A), B (III.B), C1 and C2 (III.C).

Each experiment is a :class:`~mesc.world.Scenario` (or two, for B) and a function that
runs it and returns the numbers reported in ``metrics.json``.  ``PAPER`` holds every number
the paper reports, keyed like ours.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .engine import Result, simulate
from .metrics import game_metrics, step_response_metrics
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

    Settling time and steady-state MSE per earth axis (:func:`step_response_metrics`).
    """
    st = result.states()
    t = result.t
    starts = result.batch.sched_t[b, 0, : result.batch.sched_n[b, 0]]
    out = {}
    for axis, key in ((0, "x"), (1, "y")):
        m = step_response_metrics(t, st["v" + key][b, :, 0], result.command[b, :, 0, axis], starts)
        out[f"settling_time_{key}_s"] = m["settling_time_s"]
        out[f"mse_{key}"] = m["mse"]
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


def result_metrics(result, b: int = 0) -> dict:
    """Metrics of game ``b``: game metrics, or tracking metrics for an autopilot test
    (:func:`mesc.experiments.metrics_a`)."""
    sc = result.scenario(b)
    if sc is not None and sc.kind == "autopilot":
        return metrics_a(result, b)
    return game_metrics(result, b)
