"""The paper's experiments: A (Section III.A), B (III.B), C1 and C2 (III.C).

Each experiment is a :class:`~mesc.world.Scenario` (or two, for B) and a function that
runs it and returns the numbers reported in ``metrics.json``.  ``PAPER`` holds every number
the paper reports, keyed like ours.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .engine import Result, simulate
from .esc import formation_equilibrium
from .metrics import game_metrics, step_response_metrics
from .params import AutopilotParams, EscParams, RobotParams, SimulationParams
from .world import Evader, Obstacle, Pursuer, Scenario, Schedule

#: Table III: (start time s, v_x m/s, v_y m/s).
TABLE_III = (
    (0.0, 1.8, 0.0), (20.0, 1.273, -1.273), (40.0, 1.8, 0.0), (60.0, 1.273, 1.273),
    (80.0, 0.0, 1.5), (100.0, -1.061, 1.061), (120.0, -1.8, 0.0), (140.0, -1.273, -1.273),
    (160.0, 0.0, -1.5), (180.0, -1.273, -1.273), (190.0, -1.8, 0.0),
)  # fmt: skip

#: Tables VI and VII: pursuer starts and obstacle centres (m).
TABLE_VI_PURSUERS = ((0.0, 0.0), (18.0, 12.0), (-15.0, 13.0))
TABLE_VI_OBSTACLES = (
    (44.4202, 30.7941), (37.6363, 45.9828), (28.7868, 28.7868), (29.8094, 41.2628),
    (52.1977, 84.9309), (47.4591, 23.1198), (50.8481, 76.9867), (46.3653, 78.7713),
    (37.8518, 80.6826), (25.1971, 46.8667),
)  # fmt: skip
TABLE_VII_PURSUERS = ((0.0, 0.0), (13.0, 1.0), (-10.0, 4.0))
TABLE_VII_OBSTACLES = (
    (38.2126, 52.2486), (21.4683, 40.7295), (47.6768, 13.0730), (19.7141, 63.1059),
    (15.1253, 65.0916), (58.4433, 55.3583), (26.1928, 77.0040), (70.2350, 79.7749),
    (23.3324, 54.2237), (40.3142, 52.4869),
)  # fmt: skip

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
    """Choices the paper leaves open (defaults argued in docs/interpretation.md)."""

    model: str = "full"
    duration_a: float = 200.0
    duration_b: float = 2500.0
    duration_c: float = 200.0
    robot: RobotParams = RobotParams()
    autopilot: AutopilotParams = AutopilotParams()
    #: Experiment A tests the paper's autopilot as published: no turn-rate bound.
    robot_a: RobotParams = RobotParams(turn_rate_limit=math.inf)
    #: Recording period of B (samples); its 2500 s would be 500,000 samples.
    record_every_b: int = 20


def scenario_a(settings: ExperimentSettings = ExperimentSettings()) -> Scenario:
    """Experiment A: one robot follows the Table III velocity schedule (no ESC)."""
    schedule = Schedule(tuple(r[0] for r in TABLE_III), tuple((r[1], r[2]) for r in TABLE_III))
    return Scenario(
        pursuers=(),
        evaders=(Evader((0.0, 0.0), schedule, heading=0.0),),
        robot=settings.robot_a,
        autopilot=settings.autopilot,
        simulation=SimulationParams(duration=settings.duration_a, model=settings.model),
        name="A",
    )


#: Experiment B starts (not in the paper): pursuers behind and beside the evader,
#: pairwise farther apart than d_range = 7.2 m so the gate matters at the start.
B_PURSUERS = ((-20.0, 12.0), (-24.0, -8.0), (-6.0, -18.0))
B_EVADER = (0.0, 0.0)


def scenario_b(kind: str, settings: ExperimentSettings = ExperimentSettings()) -> Scenario:
    """Experiment B (Table IV): standard or modified ESC, evader straight at (1.5, 0) m/s."""
    return Scenario(
        pursuers=tuple(Pursuer(p) for p in B_PURSUERS),
        evaders=(Evader(B_EVADER, Schedule.constant((1.5, 0.0))),),
        robot=settings.robot,
        autopilot=settings.autopilot,
        controller=EscParams.table_iv(kind),
        simulation=SimulationParams(duration=settings.duration_b, model=settings.model),
        name=f"B-{kind}",
    )


def scenario_c(number: int, settings: ExperimentSettings = ExperimentSettings()) -> Scenario:
    """Experiment C1 or C2 (Tables V-VII): 3 pursuers, 1 evader, 10 static obstacles."""
    pursuers, obstacles = {
        1: (TABLE_VI_PURSUERS, TABLE_VI_OBSTACLES),
        2: (TABLE_VII_PURSUERS, TABLE_VII_OBSTACLES),
    }[number]
    return Scenario(
        pursuers=tuple(Pursuer(p) for p in pursuers),
        evaders=(Evader((30.0, 30.0), Schedule.constant((0.8485, 0.8485))),),
        obstacles=tuple(Obstacle(o) for o in obstacles),
        robot=settings.robot,
        autopilot=settings.autopilot,
        controller=EscParams.table_v(),
        simulation=SimulationParams(duration=settings.duration_c, model=settings.model),
        name=f"C{number}",
    )


def metrics_a(result: Result) -> dict:
    """Experiment-A metrics: settling time and steady-state MSE per earth axis."""
    st = result.states()
    t = result.t
    starts = np.array([r[0] for r in TABLE_III])
    out = {}
    for axis, key in ((0, "x"), (1, "y")):
        m = step_response_metrics(t, st["v" + key][0, :, 0], result.command[0, :, 0, axis], starts)
        out[f"settling_time_{key}_s"] = m["settling_time_s"]
        out[f"mse_{key}"] = m["mse"]
        out[f"settling_times_{key}_s"] = m["settling_times_s"]
    sc = result.batch
    out["k_way"] = float(sc.params[0][11])
    out["model"] = result.model
    pos = result.state[0, :, 0, :2]
    wp = result.waypoints()[0, :, 0]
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
        res = simulate(sc, record_every=settings.record_every_b)
        m = game_metrics(res)
        side, radius = formation_equilibrium(len(sc.pursuers), sc.controller)
        m["analytic_pursuer_pursuer_m"] = side
        m["analytic_pursuer_evader_m"] = radius
        out[kind] = m
        results[kind] = res
    return out, results


def run_c(number: int, settings: ExperimentSettings = ExperimentSettings()) -> tuple[dict, Result]:
    """Run experiment C1 or C2."""
    sc = scenario_c(number, settings)
    res = simulate(sc)
    m = game_metrics(res)
    side, radius = formation_equilibrium(len(sc.pursuers), sc.controller)
    m["analytic_pursuer_pursuer_m"] = side
    m["analytic_pursuer_evader_m"] = radius
    return m, res
