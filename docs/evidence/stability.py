"""Evidence for docs/interpretation.md: what the ESC experiments do with and without limits.

Run: ``.venv/bin/python docs/evidence/stability.py`` (about a minute after compilation).
Prints, for C1 and C2, the minimum distances under a grid of speed and turn-rate limits,
and the divergence of the unbounded loop.
"""

import math

from mesc import RobotParams, SimulationDivergedError, simulate
from mesc.experiments import ExperimentSettings, run_a, scenario_c
from mesc.metrics import game_metrics


def main() -> None:
    for n in (1, 2):
        sc = scenario_c(
            n, ExperimentSettings(robot=RobotParams(speed_limit=math.inf, turn_rate_limit=math.inf))
        )
        try:
            simulate(sc)
        except SimulationDivergedError as exc:
            print(f"C{n} without limits: {exc}")
    print("\nmin distances (m) pursuer-pursuer / pursuer-evader / pursuer-obstacle; * = contact")
    print("turn limit | speed limit | C1 | C2 | A settling x, y (s)")
    for w in (2.0, 3.0, 5.0, 12.0, math.inf):
        a, _ = run_a(ExperimentSettings(robot_a=RobotParams(turn_rate_limit=w)))
        for vmax in (2.0, 2.5, 3.0):
            cells = []
            for n in (1, 2):
                s = ExperimentSettings(robot=RobotParams(speed_limit=vmax, turn_rate_limit=w))
                m = game_metrics(simulate(scenario_c(n, s)))
                flag = "*" if m["collision"] else ""
                cells.append(
                    f"{m['min_pursuer_pursuer_m']:.2f} / {m['min_pursuer_evader_m']:.2f} / "
                    f"{m['min_pursuer_obstacle_m']:.2f}{flag}"
                )
            print(
                f"| {w:g} | {vmax:g} | {cells[0]} | {cells[1]} | {a['settling_time_x_s']:.2f}, {a['settling_time_y_s']:.2f} |"
            )


if __name__ == "__main__":
    main()
