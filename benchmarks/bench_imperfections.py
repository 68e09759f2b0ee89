"""Cost of each imperfection alone (docs/robustness.md, section Cost).

Run: ``.venv/bin/python benchmarks/bench_imperfections.py [--games N] [--steps N]
[--rounds N]``.  256 PEG games x 1,000 steps per setting, three interleaved rounds; for
each setting the best round's scenario-steps/s, its slowdown against no imperfection and
what it adds per scenario-step (ns on one core: the wall time times the threads).  Ratios
measured in one run only (the machines are shared and noisy).

"bias 1e-9 m" isolates what every sensing imperfection on positions shares: the true
positions saved and restored around the controller, the held measurements, and the
sensing stage run a second time, on the measurements (a bias that small is a pass of two
additions and changes nothing else).
"""

import argparse
import time

import numba

from mesc.bench import every_imperfection
from mesc.engine import simulate
from mesc.params import ActuationParams, DisturbanceParams, SensingParams
from mesc.scenario_file import shipped
from mesc.world import Batch


def settings(dt: float) -> dict:
    """Name -> the scenario tables of one setting (``dt`` the sample time)."""
    return {
        "none": {},
        "bias 1e-9 m (shared sensing part)": {"sensing": SensingParams(bias=1e-9)},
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


def main(games: int = 256, steps: int = 1000, rounds: int = 3) -> None:
    base = shipped("PEG_random")
    dt = base.simulation.dt
    base = base.replace(simulation=base.simulation.replace(duration=steps * dt, record_every=0))
    batches = {
        name: Batch.from_scenarios([base.replace(**tables).realize(i) for i in range(games)])
        for name, tables in settings(dt).items()
    }
    for batch in batches.values():
        simulate(batch, check=False)  # compile or load, warm up
    rates: dict = {name: [] for name in batches}
    for _ in range(rounds):
        for name, batch in batches.items():
            t0 = time.perf_counter()
            simulate(batch, check=False)
            rates[name].append(games * steps / (time.perf_counter() - t0))
    threads = numba.get_num_threads()  # the threads the driver ran on
    best = {name: max(r) for name, r in rates.items()}
    print(f"| on | M scenario-steps/s (best of {rounds}) | slowdown | adds (ns, one core) |")
    print("|---|---|---|---|")
    for name, rate in best.items():
        adds = (1.0 / rate - 1.0 / best["none"]) * threads * 1e9
        print(f"| {name} | {rate / 1e6:.2f} | {best['none'] / rate:.2f}x | {adds:.0f} |")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--games", type=int, default=256)
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    main(a.games, a.steps, a.rounds)
