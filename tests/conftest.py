"""Shared fixtures and the hypothesis profile of the numeric test suite."""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import fields
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

from mesc.experiments import scenario_c
from mesc.params import RobotParams, SimulationParams
from mesc.world import Scenario

# Few examples and no deadline: the kernels are numba-compiled (the first call compiles).
settings.register_profile(
    "mesc",
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("mesc")


#: Test files that compile drivers of their own (plug-in kinds, an edited source tree), minutes
#: each: collected first, so that in a parallel session (``--no-loadscope-reorder``, as
#: ``make test`` runs it) they start at once and the other workers run the rest meanwhile.
FIRST = ("test_plugins.py", "test_no_stale_code.py")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Move the files of :data:`FIRST` to the front (each file's own order kept)."""
    items.sort(key=lambda item: FIRST.index(item.path.name) if item.path.name in FIRST else 99)


def pytest_sessionstart(session: pytest.Session) -> None:
    """Before a parallel session's workers start (``pytest -n N``, as ``make test`` runs it),
    compile the drivers of the built-in controller kinds into the on-disk cache, split over
    ``N`` processes (``tests/warm_cache.py``): each takes minutes, and the workers would
    otherwise compile the same ones at once.  ``MESC_TEST_WARM=0`` skips it."""
    config = session.config
    workers = getattr(config.option, "numprocesses", None)
    if hasattr(config, "workerinput") or not isinstance(workers, int) or workers < 2:
        return
    if os.environ.get("MESC_TEST_WARM", "1") == "0":
        return
    from mesc.controllers import get_controller, kinds

    stages: dict = {}
    for kind in kinds():  # one driver per stage (kinds may share one)
        stage = get_controller(kind).stage
        if stage.__module__.startswith("mesc."):  # not a user's plug-in
            stages.setdefault(stage, kind)
    names = list(stages.values())
    script = Path(__file__).with_name("warm_cache.py")
    # the first kind alone: it compiles the stages every kind shares (cached once, then
    # loaded by the others), then the other kinds' own pieces on every core
    try:
        subprocess.run([sys.executable, str(script), names[0]], timeout=1800)
    except subprocess.TimeoutExpired:
        pass
    names = names[1:]
    procs = [
        subprocess.Popen([sys.executable, str(script), *names[i::workers]])
        for i in range(min(workers, len(names)))
    ]
    # a failure to compile is left to the tests to report (with their own names), and a
    # warm-up that hangs is stopped: the tests then compile what they need themselves
    for proc in procs:
        try:
            proc.wait(timeout=1800)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.fixture(scope="session")
def rp() -> RobotParams:
    """Table I robot."""
    return RobotParams()


@pytest.fixture(scope="session")
def phys(rp: RobotParams) -> tuple[float, float, float, float, float]:
    """``(m, a, I_c, R_a, L)`` in the order the kernels take them."""
    return rp.mass, rp.axle_offset, rp.inertia, rp.wheel_radius, rp.half_width


@pytest.fixture(scope="session")
def c1_short():
    """Factory: scenario C1 (Tables V, VI) cut to ``duration`` seconds on ``model``."""

    def make(duration: float = 5.0, model: str = "full"):
        return scenario_c(1).replace(simulation=SimulationParams(duration=duration, model=model))

    return make


@pytest.fixture(scope="session")
def robots_only():
    """Factory: a scenario of evader robots only (no ESC), as experiment A is built.

    Scenarios without pursuers are declared ``kind="autopilot"`` where the API has the field.
    """
    has_kind = "kind" in {f.name for f in fields(Scenario)}

    def make(**kw):
        if has_kind:
            kw.setdefault("kind", "autopilot")
        return Scenario(pursuers=(), **kw)

    return make
