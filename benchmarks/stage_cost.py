"""Rough cost of each stage of a single game: the driver loop compiled with one stage left out.

Run: ``.venv/bin/python benchmarks/stage_cost.py [STAGE ...]`` (default: every stage
below).  Times the compiled loop ``mesc.driver._drive`` on a block of one game (C1,
100 s, nothing recorded), compiled for one lane as a game alone runs it
(``mesc.driver.compiled_single``), best of 15, first as built and then with each named
stage bound to a kernel that does nothing (``mesc.driver.drive_loop``; the controller:
``mesc.driver.control_address`` of a stage that does nothing).  Every variant of the loop
is a compile of its own (tens of seconds each, cached afterwards).

The difference is only an estimate of a stage's cost: without a stage the game plays
differently (without the controller the pursuers stand still), so the other stages see
other states.  Stages: ``controller`` (the kind's stage), ``observe`` (allocation,
obstacles, sensing, metrics), ``allocation``, ``metrics``.
"""

from __future__ import annotations

import sys
import time

import numpy as np

import mesc
from mesc import driver, stages
from mesc._jit import kernel
from mesc.controllers import get_controller
from mesc.world import Batch


@kernel
def _no_controller(S, W, n_p, n_e, k, t, full, fm):
    pass


@kernel
def _no_observe(S, W, G, n_p, n_e, k):
    pass


@kernel
def _no_observe_part(S, W, n_p, n_e, t):
    pass


STAGES = ("controller", "observe", "allocation", "metrics")


def _loop(stage: str | None, kind: str):
    """The compiled driver loop of ``kind`` with ``stage`` left out (None, "controller": as
    built; the controller is left out by its address, :func:`main`)."""
    if stage in (None, "controller"):
        return driver.compiled_single(kind)
    parts = {
        "allocation": {"allocate": _no_observe_part},
        "metrics": {"update_metrics": _no_observe_part},
    }.get(stage, {})
    bind = {"observe": {"OBSERVE": _no_observe}}
    return driver.drive_loop(
        f"drive1_cost_{stage}", lanes=1, observe_parts=parts, **bind.get(stage, {})
    )


def main(names: list[str]) -> None:
    sc = mesc.shipped("C1")
    sc = sc.replace(simulation=sc.simulation.replace(duration=100.0))
    batch = Batch.from_scenarios([sc])
    G = driver.games_of(batch)
    kind = batch.kinds[0]
    spec = get_controller(kind)
    observe = driver.compiled(kind)[0]
    n_p, n_e = batch.n_pursuers, batch.n_evaders
    n_steps = batch.simulation.n_steps
    rec = stages.Record(
        0, np.zeros((0, 0, 1, 6)), np.zeros((0, 0, 1, 2)), np.zeros((0, 0, 1, 2)),
        np.zeros((0, 0, 1), dtype=np.int64), np.zeros((0, 0, 1, 2)),
    )  # fmt: skip
    zero = np.int64(0)
    no_given, no_gu = np.zeros(0, dtype=np.bool_), np.zeros((0, 2, 0))
    outs = driver.Outputs(**driver._outputs(0, batch.n_robots, n_e, batch.target[:0]))
    no_idx = np.zeros(0, dtype=np.int64)

    def once(drive, without=None) -> float:
        S, W = stages.make_block(G, np.arange(1), n_e, spec.state_size, 1.0, 0.25)
        observe(S, W, G, n_p, n_e, zero)
        stage = _no_controller if without == "controller" else None
        ctrl = driver.control_address(kind, 1, S, W, stage=stage)
        t0 = time.perf_counter()
        drive(S, W, G, rec, n_e, n_steps, n_steps, True, False, bool(batch.measured[0]),
              zero, no_given, no_gu, no_idx, 1, 0, 0, 0, (1.0, 0.25), outs, ctrl)  # fmt: skip
        return time.perf_counter() - t0

    loops = {None: _loop(None, kind)} | {name: _loop(name, kind) for name in names}
    for name, advance in loops.items():
        once(advance, name)  # compile or load
    base = min(once(loops[None]) for _ in range(15))
    print(f"C1 100 s, one game, {n_steps} samples: {base * 1e3:.2f} ms as built")
    for name in names:
        t = min(once(loops[name], name) for _ in range(15))
        print(
            f"  without {name:10s} {t * 1e3:6.2f} ms: about {(base - t) / n_steps * 1e9:.0f} ns a sample"
        )


if __name__ == "__main__":
    main(sys.argv[1:] or list(STAGES))
