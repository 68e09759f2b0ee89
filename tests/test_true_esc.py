"""True (perturbation-based) extremum seeking: estimator, measured potential, engine kind."""

import numpy as np
import pytest
from numba import njit

from mesc.driver import _block_at, esc_gradient_now
from mesc.engine import simulate
from mesc.params import EscParams
from mesc.scenario_file import dumps, loads, shipped
from mesc.true_esc import TrueEscParams, measured_potential, seek_static

CENTRE = np.array([3.0, -2.0])


def _params(**esc):
    return EscParams(kind="true_esc", **esc)


@njit
def _potential(S, W, i):
    return measured_potential(S, W, i, 0)


def _measured(esc, pos, n_p, group, obs):
    """``J_0`` measured by pursuer 0 with the robots at ``pos`` (a block of one game)."""
    _, S, W, _ = _block_at(pos, n_p, obs, None, group, esc, None, None)
    return _potential(S, W, 0)


def _quadratic(x):
    return float(np.sum((x - CENTRE) ** 2))


def test_gradient_estimate_converges_on_static_quadratic():
    """Held still (gain 0), the estimate settles on grad J = 2 (x - c) within 1 %."""
    centres, est = seek_static(_quadratic, [0.0, 0.0], TrueEscParams(), duration=200.0, gain=0.0)
    true = 2.0 * (centres[-1] - CENTRE)
    mean = est[-int(50.0 / 0.005) :].mean(axis=0)  # the last 50 s
    assert np.linalg.norm(mean - true) < 0.01 * np.linalg.norm(true)


@pytest.mark.parametrize("index", [0, 2])
def test_seeking_converges_to_the_minimum_of_a_static_quadratic(index):
    """With a small descent gain the dither centre reaches the minimiser within 1 cm."""
    centres, est = seek_static(
        _quadratic, [0.0, 0.0], TrueEscParams(), duration=200.0, gain=0.05, index=index
    )
    assert np.linalg.norm(centres[-1] - CENTRE) < 0.01
    assert np.linalg.norm(est[-1]) < 0.02  # and the gradient estimate vanishes there


def test_measured_potential_has_the_gradient_of_eq_30_31_inside_the_ranges():
    """Finite differences of J_i equal the closed-form gradient where every term is in range;
    beyond the ranges the frozen terms contribute nothing."""
    p = _params(k_ao=0.05)
    # pursuer 3 chases the second evader: it enters pursuer 0's potential as an obstacle
    pos = np.array([[0.0, 0.0], [4.0, 1.0], [-1.0, 3.5], [9.0, 7.0], [30.0, 0.0], [60.0, 60.0]])
    group = np.array([0, 0, 0, 1])
    obs = np.array([[2.0, -3.0], [40.0, 40.0]])

    def j_at(x):
        q = pos.copy()
        q[0] = x
        return _measured(p, q, 4, group, obs)

    h = 1e-5
    num = np.array(
        [
            (j_at(pos[0] + h * e) - j_at(pos[0] - h * e)) / (2 * h)
            for e in (np.array([1.0, 0.0]), np.array([0.0, 1.0]))
        ]
    )
    ana = esc_gradient_now(pos[:4], pos[4:], obs, p, group=group)[0]
    np.testing.assert_allclose(num, ana, rtol=1e-6, atol=1e-9)


def test_measured_potential_is_continuous_at_the_range():
    """J_i has no jump where a neighbour crosses d_range (the frozen potential)."""
    p = _params()
    d_range = EscParams().d_range
    group = np.zeros(2, dtype=np.int64)
    vals = []
    for d in (d_range - 1e-9, d_range + 1e-9):
        pos = np.array([[0.0, 0.0], [d, 0.0], [0.0, 20.0]])
        vals.append(_measured(p, pos, 2, group, None))
    assert abs(vals[1] - vals[0]) < 1e-6


def test_true_esc_kind_runs_from_a_file_deterministically():
    """`controller.kind = "true_esc"` round-trips through a file and gives the same numbers."""
    sc = shipped("B_modified")
    sc = sc.replace(
        controller=sc.controller.replace(kind="true_esc"),
        simulation=sc.simulation.replace(duration=20.0, record_every=0),
    )
    again = loads(dumps(sc))
    assert again.controller.kind == "true_esc"
    a = simulate(sc, record_every=0)
    b = simulate(again, record_every=0)
    np.testing.assert_array_equal(a.final_state, b.final_state)
    # the dither moves the pursuers: the commands differ from the gradient law's
    m = simulate(sc.replace(controller=sc.controller.replace(kind="modified")), record_every=0)
    assert not np.allclose(a.final_state[0, :3], m.final_state[0, :3])
