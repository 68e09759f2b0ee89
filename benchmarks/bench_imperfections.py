"""Cost of each imperfection alone (docs/robustness.md, section Cost).

Run: ``.venv/bin/python benchmarks/bench_imperfections.py``.  256 PEG games x 1,000 steps
per setting, two interleaved rounds, scenario-steps/s; ratios measured in one run only
(the machines are shared and noisy).
"""

import time

from mesc.bench import every_imperfection
from mesc.engine import simulate
from mesc.params import ActuationParams, DisturbanceParams, SensingParams
from mesc.scenario_file import shipped
from mesc.world import Batch


def main(games: int = 256, steps: int = 1000, rounds: int = 2) -> None:
    base = shipped("PEG_random")
    dt = base.simulation.dt
    base = base.replace(simulation=base.simulation.replace(duration=steps * dt, record_every=0))
    settings = {
        "none": {},
        "position_noise": {"sensing": SensingParams(position_noise=0.05)},
        "delay": {"sensing": SensingParams(delay=2 * dt)},
        "dropout": {"sensing": SensingParams(dropout=0.05)},
        "velocity_noise": {"sensing": SensingParams(velocity_noise=0.05)},
        "torque_limit + torque_noise": {
            "actuation": ActuationParams(torque_limit=10.0, torque_noise=0.5)
        },
        "wheel_speed_limit": {"actuation": ActuationParams(wheel_speed_limit=30.0)},
        "force_noise": {"disturbance": DisturbanceParams(5.0, 0.5)},
        "all": every_imperfection(dt),
    }
    batches = {
        name: Batch.from_scenarios([base.replace(**tables).realize(i) for i in range(games)])
        for name, tables in settings.items()
    }
    for batch in batches.values():
        simulate(batch, check=False)  # compile or load, warm up
    for r in range(rounds):
        for name, batch in batches.items():
            t0 = time.perf_counter()
            simulate(batch, check=False)
            rate = games * steps / (time.perf_counter() - t0)
            print(f"round {r}: {name:28s} {rate / 1e6:.2f} M scenario-steps/s")


if __name__ == "__main__":
    main()
