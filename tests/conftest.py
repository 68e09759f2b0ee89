"""Shared fixtures and the hypothesis profile of the numeric test suite."""

from __future__ import annotations

from dataclasses import fields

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
