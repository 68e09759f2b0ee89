"""Shared fixtures and the hypothesis profile of the numeric test suite."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, settings

from mesc.experiments import scenario_c
from mesc.params import RobotParams, SimulationParams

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
        return scenario_c(1).replace(
            simulation=SimulationParams(duration=duration, model=model)
        )

    return make
