"""Extremum seeking control, eq. (21)-(31): gradient, gates, symmetries, formation."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from mesc import esc
from mesc.errors import ParameterError
from mesc.params import EscParams

TABLE_V = EscParams.table_v()
TABLE_IV = EscParams.table_iv()
PARAMS = {
    "table_v": TABLE_V,
    "table_iv": TABLE_IV,
    "standard": EscParams.table_iv("standard"),
    "short_range": EscParams(d_range=4.0, r_obs=9.0),
}

coord = st.floats(-12.0, 12.0)
point = st.tuples(coord, coord)


@st.composite
def configurations(draw, min_p=1, max_p=4, max_o=3):
    n_p = draw(st.integers(min_p, max_p))
    n_o = draw(st.integers(0, max_o))
    pursuers = np.array(draw(st.lists(point, min_size=n_p, max_size=n_p)), dtype=float)
    obstacles = np.array(draw(st.lists(point, min_size=n_o, max_size=n_o)), dtype=float)
    target = np.array(draw(point), dtype=float)
    return pursuers, target, obstacles.reshape(n_o, 2)


def _distances(pursuers, target, obstacles):
    pp = [np.linalg.norm(a - b) for a, b in itertools.combinations(pursuers, 2)]
    po = [np.linalg.norm(p - o) for p in pursuers for o in obstacles]
    pt = [np.linalg.norm(p - target) for p in pursuers]
    return np.array(pp), np.array(po), np.array(pt)


def _away_from_gates(pursuers, target, obstacles, p, margin):
    pp, po, pt = _distances(pursuers, target, obstacles)
    d_range = p.d_range if p.kind == "modified" else math.inf
    ok = np.all(np.abs(pp - d_range) > margin) and np.all(np.abs(po - p.r_obs) > margin)
    # coincident points are legal but make finite differences meaningless
    return bool(ok and np.all(pp > margin) and np.all(po > margin) and np.all(pt > margin))


def _fd_gradient(pursuers, target, obstacles, p, h=1e-5):
    g = np.empty_like(pursuers)
    for i in range(len(pursuers)):
        for c in range(2):
            plus, minus = pursuers.copy(), pursuers.copy()
            plus[i, c] += h
            minus[i, c] -= h
            g[i, c] = (
                esc.performance(plus, target, obstacles, p)
                - esc.performance(minus, target, obstacles, p)
            ) / (2 * h)
    return g


@pytest.mark.parametrize("name", list(PARAMS))
@given(cfg=configurations())
def test_gradient_is_gradient_of_performance(name, cfg):
    """eq. (30)-(31) is grad of eq. (24) + obstacle term, away from the gates (FD, rel 1e-6)."""
    p = PARAMS[name]
    pursuers, target, obstacles = cfg
    assume(_away_from_gates(pursuers, target, obstacles, p, 1e-3))
    g = esc.gradient(pursuers, target, obstacles, p)
    fd = _fd_gradient(pursuers, target, obstacles, p)
    scale = max(float(np.abs(g).max()), 1e-2)
    np.testing.assert_allclose(g, fd, rtol=1e-6, atol=1e-6 * scale)


def test_gradient_closed_form_two_pursuers():
    """One pair plus target, by hand: K_at (x-xt)(d_t - delta_it) + K_aa (x-xj)(d - delta_ij)."""
    p = TABLE_V
    pos = np.array([[0.0, 0.0], [3.0, 4.0]])  # 5 m apart (< d_range = 7.2)
    t = np.array([6.0, 8.0])  # 10 m from pursuer 0
    g = esc.gradient(pos, t, None, p)
    expect0 = p.k_at * (pos[0] - t) * (10.0 - p.delta_it) + p.k_aa * (pos[0] - pos[1]) * (
        5.0 - p.delta_ij
    )
    np.testing.assert_allclose(g[0], expect0, rtol=1e-14, atol=1e-16)
    # d = delta_ij: the pair term vanishes (eq. 25, g = 0 at delta)
    np.testing.assert_allclose(g[0], p.k_at * (pos[0] - t) * 7.0, rtol=1e-14)


def test_attraction_repulsion_sign_eq25_26():
    for delta in (3.0, 5.0, 8.0):
        assert esc.attraction_repulsion(delta * 1.1, delta) > 0
        assert esc.attraction_repulsion(delta, delta) == 0
        assert esc.attraction_repulsion(delta * 0.9, delta) < 0
        d = np.linspace(0, 3 * delta, 301)
        assert d[np.argmin(esc.pair_potential(d, delta))] == pytest.approx(delta)


def _pair_term(p, xi, xj, delta, k):
    d = np.linalg.norm(xi - xj)
    return k * (xi - xj) * (d - delta)


@pytest.mark.parametrize("direction", [0.0, 0.5, 2.0])
def test_pursuer_gate_switches_exactly_at_d_range(direction):
    """K^mod of eq. (30): a pair at d_range (1 - 1e-9) interacts, at d_range and at
    d_range (1 + 1e-9) it does not."""
    p = TABLE_V
    u = np.array([math.cos(direction), math.sin(direction)])
    t = np.array([40.0, -30.0])
    origin = np.array([1.0, 2.0])
    for factor, inside in ((1 - 1e-9, True), (1 + 1e-9, False)):
        pos = np.array([origin, origin + p.d_range * factor * u])
        g = esc.gradient(pos, t, None, p)
        alone = esc.gradient(pos[:1], t, None, p)[0]
        pair = _pair_term(p, pos[0], pos[1], p.delta_ij, p.k_aa)
        if inside:
            np.testing.assert_allclose(g[0] - alone, pair, rtol=1e-9)
            assert np.linalg.norm(pair) > 0.1
        else:
            np.testing.assert_array_equal(g[0], alone)
    # exactly at d_range (on an axis, so the distance is exact): not < d_range, no interaction
    pos = np.array([[0.0, 0.0], [p.d_range, 0.0]])
    np.testing.assert_array_equal(
        esc.gradient(pos, t, None, p)[0], esc.gradient(pos[:1], t, None, p)[0]
    )


@pytest.mark.parametrize("direction", [0.0, 1.0, -2.5])
def test_obstacle_gate_switches_exactly_at_r_obs(direction):
    """K^obs of eq. (31): an obstacle at r_obs (1 - 1e-9) repels, at r_obs (1 + 1e-9) not."""
    p = TABLE_V
    u = np.array([math.cos(direction), math.sin(direction)])
    t = np.array([40.0, -30.0])
    x = np.array([[1.0, 2.0]])
    alone = esc.gradient(x, t, None, p)[0]
    for factor, inside in ((1 - 1e-9, True), (1 + 1e-9, False)):
        obs = x + p.r_obs * factor * u
        g = esc.gradient(x, t, obs, p)[0]
        if inside:
            term = _pair_term(p, x[0], obs[0], p.delta_ik, p.k_ao)
            np.testing.assert_allclose(g - alone, term, rtol=1e-9)
            # r_obs < delta_ik: repulsive, pushes the pursuer away (grad points to the obstacle)
            assert np.dot(g - alone, obs[0] - x[0]) > 0
        else:
            np.testing.assert_array_equal(g, alone)


def test_standard_esc_ignores_d_range():
    """kind='standard': every pair interacts, even 50 m apart (d_range = 7.2 is ignored)."""
    std = EscParams.table_iv("standard")
    mod = EscParams.table_iv("modified")
    assert std.d_range == mod.d_range == 7.2
    pos = np.array([[0.0, 0.0], [30.0, 40.0]])
    t = np.array([-3.0, 4.0])
    target_only = std.k_at * (pos[0] - t) * (5.0 - std.delta_it)
    g_std = esc.gradient(pos, t, None, std)[0]
    g_mod = esc.gradient(pos, t, None, mod)[0]
    np.testing.assert_allclose(g_mod, target_only, rtol=1e-14)
    pair = std.k_aa * (pos[0] - pos[1]) * (50.0 - std.delta_ij)
    np.testing.assert_allclose(g_std, target_only + pair, rtol=1e-13)
    # the performance function agrees: standard counts the pair potential, modified does not
    diff = esc.performance(pos, t, None, std) - esc.performance(pos, t, None, mod)
    assert diff == pytest.approx(std.k_aa * esc.pair_potential(50.0, std.delta_ij), rel=1e-12)


@given(cfg=configurations(min_p=2), data=st.data())
def test_permuting_pursuers_permutes_gradient_rows(cfg, data):
    p = TABLE_V
    pursuers, target, obstacles = cfg
    assume(_away_from_gates(pursuers, target, obstacles, p, 1e-6))
    perm = np.array(data.draw(st.permutations(range(len(pursuers)))))
    g = esc.gradient(pursuers, target, obstacles, p)
    gp = esc.gradient(pursuers[perm], target, obstacles, p)
    np.testing.assert_allclose(gp, g[perm], rtol=1e-12, atol=1e-12 * max(np.abs(g).max(), 1.0))


@given(cfg=configurations(), shift=point, angle=st.floats(-math.pi, math.pi))
def test_gradient_translation_and_rotation_invariance(cfg, shift, angle):
    """Translating everything leaves the gradient unchanged; rotating rotates it with the
    configuration (relative tol 1e-9)."""
    p = TABLE_V
    pursuers, target, obstacles = cfg
    assume(_away_from_gates(pursuers, target, obstacles, p, 1e-6))
    g = esc.gradient(pursuers, target, obstacles, p)
    scale = 1e-9 * max(np.abs(g).max(), 1e-2)
    sh = np.array(shift)
    gt = esc.gradient(pursuers + sh, target + sh, obstacles + sh, p)
    np.testing.assert_allclose(gt, g, rtol=0, atol=scale)
    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    gr = esc.gradient(pursuers @ rot.T, rot @ target, obstacles @ rot.T, p)
    np.testing.assert_allclose(gr, g @ rot.T, rtol=0, atol=scale)


@pytest.mark.parametrize("params", [TABLE_IV, TABLE_V], ids=["table_iv", "table_v"])
def test_formation_equilibrium_closed_form(params):
    """n = 3: K_at (r - 3) + 3 K_aa (sqrt(3) r - 5) = 0 and side = sqrt(3) r."""
    side, r = esc.formation_equilibrium(3, params)
    kat, kaa = params.k_at, params.k_aa
    assert params.delta_it == 3.0 and params.delta_ij == 5.0
    r_closed = (kat * 3.0 + 3 * kaa * 5.0) / (kat + 3 * kaa * math.sqrt(3))
    assert r == pytest.approx(r_closed, rel=1e-12)
    assert abs(kat * (r - 3) + 3 * kaa * (math.sqrt(3) * r - 5)) < 1e-14
    assert side == pytest.approx(math.sqrt(3) * r, rel=1e-14)
    # the compromise: between the two wishes, sides within d_range (all pairs interact)
    assert 5.0 < side < math.sqrt(3) * 3.0 and side < params.d_range
    assert r < 3.0


def _polygon(n, radius, centre, phase):
    k = np.arange(n)
    ang = phase + 2 * math.pi * k / n
    return centre + radius * np.stack([np.cos(ang), np.sin(ang)], axis=1)


@pytest.mark.parametrize("params", [TABLE_IV, TABLE_V], ids=["table_iv", "table_v"])
@pytest.mark.parametrize("phase", [0.0, 0.3, 2.0])
def test_formation_equilibrium_is_fixed_point(params, phase):
    """Three pursuers on the equilateral triangle of that circumradius: grad J ~ 0 (< 1e-10)."""
    side, r = esc.formation_equilibrium(3, params)
    t = np.array([30.0, -12.0])
    pos = _polygon(3, r, t, phase)
    np.testing.assert_allclose(np.linalg.norm(pos[0] - pos[1]), side, rtol=1e-12)
    g = esc.gradient(pos, t, None, params)
    assert np.abs(g).max() < 1e-10
    # and it is not a trivial zero: 1% off the radius the gradient is clearly nonzero
    g_off = esc.gradient(_polygon(3, 1.01 * r, t, phase), t, None, params)
    assert np.abs(g_off).max() > 1e-4


@pytest.mark.parametrize("n", [1, 2, 4, 5])
def test_formation_equilibrium_other_sizes_are_fixed_points(n):
    p = TABLE_IV
    side, r = esc.formation_equilibrium(n, p)
    t = np.array([-5.0, 7.0])
    g = esc.gradient(_polygon(n, r, t, 0.7), t, None, p)
    assert np.abs(g).max() < 1e-10
    if n == 1:
        assert math.isnan(side) and r == pytest.approx(p.delta_it, rel=1e-12)


def test_formation_equilibrium_rejects_bad_count():
    with pytest.raises(ParameterError, match="n_pursuers"):
        esc.formation_equilibrium(0, TABLE_IV)


limits = st.floats(0.1, 5.0)
grads = st.floats(-2.0, 2.0)


@given(gx=grads, gy=grads, vtx=grads, vty=grads, k=st.floats(0.1, 20.0), limit=limits)
def test_esc_command_clips_magnitude_keeps_direction(gx, gy, vtx, vty, k, limit):
    """eq. (29) u = x_t_dot - k grad J, then the limit stage scales it down to speed_limit."""
    ux, uy = esc.clip_speed(*esc.esc_law(gx, gy, vtx, vty, k), limit)
    rx, ry = vtx - k * gx, vty - k * gy
    raw = math.hypot(rx, ry)
    assert math.hypot(ux, uy) <= limit * (1 + 1e-12)
    if raw <= limit:
        assert (ux, uy) == (rx, ry)
    else:
        assert math.hypot(ux, uy) == pytest.approx(limit, rel=1e-12)
        # same direction: parallel (zero cross product) and not reversed
        assert abs(ux * ry - uy * rx) <= 1e-12 * raw * limit
        assert ux * rx + uy * ry > 0
    assert esc.clip_speed(*esc.esc_law(gx, gy, vtx, vty, k), math.inf) == (rx, ry)


def test_esc_params_validation():
    with pytest.raises(ParameterError, match=r"controller\.kind.*'x'"):
        EscParams(kind="x")
    with pytest.raises(ParameterError, match=r"controller\.k_at.*0"):
        EscParams(k_at=0)
    with pytest.raises(ParameterError, match=r"controller\.d_range.*nan"):
        EscParams(d_range=float("nan"))
    with pytest.raises(ParameterError, match=r"controller\.target_velocity"):
        EscParams(target_velocity="guess")
    with pytest.raises(ParameterError, match=r"controller\.k_ao.*-1"):
        EscParams(k_ao=-1.0)
    assert EscParams(d_range=math.inf).d_range == math.inf
