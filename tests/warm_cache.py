"""Compile the simulation drivers of some controller kinds into the on-disk cache.

Run by ``conftest.py`` before a parallel test session (``pytest -n N``): each driver takes
minutes to compile, and the test workers would otherwise compile the same ones at the same
time.  The drivers are split over ``N`` processes here, so that they compile on every core
once, and the workers load them from the cache.  Not a test module (no ``test_`` prefix).

Usage: ``python tests/warm_cache.py KIND [KIND ...]``.
"""

from __future__ import annotations

import dataclasses
import sys
import time


def warm(kind: str) -> None:
    """Compile the drivers of ``kind``: a game and a batch run through
    :func:`mesc.driver.run` (a block of one game has a driver of its own), and the
    environments' stepping (:class:`mesc.driver.Stepper`, the kind's baseline commands, of
    one game and of two: a Stepper of one game steps with the one-lane loop)."""
    from mesc.driver import Stepper
    from mesc.engine import simulate
    from mesc.experiments import scenario_c
    from mesc.params import SimulationParams
    from mesc.world import Batch

    sc = scenario_c(1).replace(simulation=SimulationParams(duration=0.05))
    sc = sc.replace(controller=dataclasses.replace(sc.controller, kind=kind, options=None))
    simulate(sc)  # a block of one game (mesc.driver.compiled_single)
    simulate([sc, sc], block=2)  # blocks of any number of games
    for games in ([sc], [sc, sc]):
        st = Stepper(Batch.from_scenarios(games))
        st.advance(st.commands(), 1)


def main(kinds: list[str]) -> None:
    for kind in kinds:
        t0 = time.perf_counter()
        warm(kind)
        print(f"warm_cache: {kind} in {time.perf_counter() - t0:.0f} s", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
