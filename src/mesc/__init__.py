"""mesc: multi-robot pursuit-evasion games steered by a modified extremum seeking controller.

The pursuers' ESC (:mod:`mesc.esc`, eq. 21-31) issues desired velocities that a modified
backstepping autopilot (:mod:`mesc.autopilot`, eq. 12-20) executes on nonholonomic robots
(:mod:`mesc.robot`, eq. 1-11).  :func:`simulate` runs batches of games in compiled code.
"""

from .controllers import ControllerKind, get_controller, register_controller
from .engine import Result, simulate
from .errors import (
    MescError,
    OutputError,
    ParameterError,
    ScenarioError,
    SimulationDivergedError,
)
from .esc import formation_equilibrium
from .evaders import MotionStrategy, register_evader, register_strategy
from .metrics import game_metrics
from .params import AutopilotParams, EscParams, RobotParams, SimulationParams
from .runner import run_scenario, run_to_folder
from .scenario_file import dump_scenario, dumps, load_scenario, loads, shipped, shipped_names
from .trajectory import load_trajectory
from .world import Batch, Evader, Obstacle, Pursuer, RandomSpec, Scenario, Schedule

#: The version of mesc: the only place it is written (pyproject.toml reads it).
__version__ = "0.1.0"

__all__ = [
    "AutopilotParams",
    "Batch",
    "ControllerKind",
    "MotionStrategy",
    "EscParams",
    "Evader",
    "MescError",
    "Obstacle",
    "OutputError",
    "ParameterError",
    "Pursuer",
    "RandomSpec",
    "Result",
    "RobotParams",
    "Scenario",
    "ScenarioError",
    "Schedule",
    "SimulationDivergedError",
    "SimulationParams",
    "dump_scenario",
    "dumps",
    "formation_equilibrium",
    "game_metrics",
    "get_controller",
    "load_scenario",
    "load_trajectory",
    "loads",
    "register_controller",
    "register_evader",
    "register_strategy",
    "run_scenario",
    "run_to_folder",
    "shipped",
    "shipped_names",
    "simulate",
]
