"""Task allocation of pursuers to evaders: the balanced rule, Hungarian, engine groups."""

from __future__ import annotations

import itertools
import math
import re

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from mesc.allocation import Allocation, allocate, hungarian, workspace
from mesc.engine import simulate
from mesc.errors import ParameterError, ScenarioError
from mesc.esc import formation_equilibrium
from mesc.params import EscParams, SimulationParams
from mesc.scenario_file import loads
from mesc.world import Evader, Pursuer, Scenario, Schedule


def _total(p, e, assign) -> float:
    """Total pursuer-evader distance of an assignment."""
    return float(sum(math.dist(p[i], e[j]) for i, j in enumerate(assign)))


def _brute_force(p, e) -> float:
    """Least total distance over every balanced assignment (sizes N//M or N//M + 1)."""
    n, m = len(p), len(e)
    best = math.inf
    for assign in itertools.product(range(m), repeat=n):
        sizes = np.bincount(assign, minlength=m)
        if sizes.max() - sizes.min() <= 1 and sizes.min() == n // m:
            best = min(best, _total(p, e, assign))
    return best


# ---------------------------------------------------------------- allocate


def test_allocate_hand_layout():
    """Evaders at (-10,0), (10,0); pursuers (-11,0), (-9,1), (9,0), (12,1) -> [0, 0, 1, 1]."""
    out = allocate([(-11, 0), (-9, 1), (9, 0), (12, 1)], [(-10, 0), (10, 0)])
    assert out.dtype == np.int64
    assert list(out) == [0, 0, 1, 1]


def test_allocate_balances_when_greedy_would_not():
    """All four pursuers nearest evader 0: the two with the least extra distance go to evader 1.

    Extra distance d_1 - d_0 with evader 1 at (20, 0): (-1,0): 20; (1,0): 18;
    (0,1): sqrt(401) - 1 = 19.02; (0,-2): sqrt(404) - 2 = 18.10 -> pursuers 1 and 3.
    """
    p = [(-1.0, 0.0), (1.0, 0.0), (0.0, 1.0), (0.0, -2.0)]
    e = [(0.0, 0.0), (20.0, 0.0)]
    greedy = [int(np.argmin([math.dist(q, f) for f in e])) for q in p]
    assert greedy == [0, 0, 0, 0]
    out = allocate(p, e)
    assert list(out) == [0, 1, 0, 1]
    assert _total(p, e, out) == pytest.approx(_brute_force(p, e), abs=1e-9)


def test_allocate_is_the_optimal_balanced_assignment_brute_force():
    """Random N in 1..7, M in 1..3: total = brute-force minimum, N % M groups of N//M + 1."""
    rng = np.random.default_rng(12)
    for n in range(1, 8):
        for m in range(1, 4):
            for _ in range(3):
                p = rng.uniform(-20, 20, size=(n, 2))
                e = rng.uniform(-20, 20, size=(m, 2))
                out = allocate(p, e)
                assert out.shape == (n,) and out.min() >= 0 and out.max() < m
                sizes = np.bincount(out, minlength=m)
                if n >= m:
                    assert set(sizes) <= {n // m, n // m + 1}
                    assert int(np.sum(sizes == n // m + 1)) == n % m
                else:  # fewer pursuers than evaders: each chases a distinct one
                    assert len(set(out)) == n
                assert _total(p, e, out) == pytest.approx(_brute_force(p, e), abs=1e-9), (n, m)


def test_allocate_fewer_pursuers_than_evaders():
    """Two pursuers, three evaders: distinct evaders, the optimal pair (hand-checkable)."""
    # pursuer 0 sits on evader 2's side, pursuer 1 between evaders 0 and 1 but nearer 1
    out = allocate([(9.0, 0.0), (1.0, 5.0)], [(0.0, 0.0), (0.0, 6.0), (10.0, 0.0)])
    assert list(out) == [2, 1]
    # both nearest to evader 0: the farther one takes its second choice
    out = allocate([(1.0, 0.0), (3.0, 0.0)], [(0.0, 0.0), (5.0, 0.0), (-50.0, 0.0)])
    # [0, 1] costs 1 + 2 = 3, [1, 0] costs 4 + 3 = 7
    assert list(out) == [0, 1]


def test_allocate_validation():
    """allocate rejects empty or mis-shaped inputs, naming the argument."""
    with pytest.raises(ScenarioError, match="`pursuers`"):
        allocate(np.zeros((0, 2)), [(0.0, 0.0)])
    with pytest.raises(ScenarioError, match="`evaders`"):
        allocate([(0.0, 0.0)], np.zeros((0, 2)))
    with pytest.raises(ScenarioError, match="`pursuers`"):
        allocate([(0.0, 0.0, 1.0)], [(0.0, 0.0)])


# ---------------------------------------------------------------- hungarian


def test_hungarian_matches_scipy_on_rectangular_matrices():
    """Random (n, m), n <= m: same total cost as scipy's linear_sum_assignment, distinct columns."""
    rng = np.random.default_rng(7)
    for n in range(1, 7):
        for m in range(n, 9):
            for kind in ("uniform", "integer", "offset"):
                if kind == "uniform":
                    cost = rng.uniform(-5, 5, size=(n, m))
                elif kind == "integer":  # many ties
                    cost = rng.integers(0, 4, size=(n, m)).astype(float)
                else:  # large offsets like the mandatory slots of allocate_balanced
                    cost = rng.uniform(0, 50, size=(n, m)) - 1e7 * (rng.uniform(size=m) < 0.5)
                cost = np.ascontiguousarray(cost)
                out = np.full(n, -1, dtype=np.int64)
                hungarian(cost, out, workspace(n, m))
                assert len(set(out.tolist())) == n and out.min() >= 0 and out.max() < m
                rows, cols = linear_sum_assignment(cost)
                ref = cost[rows, cols].sum()
                got = cost[np.arange(n), out].sum()
                assert got == pytest.approx(ref, abs=1e-9 * max(1.0, abs(ref))), (n, m, kind)


# ---------------------------------------------------------------- engine


BALANCED_FILE = """
name = "alloc"
[simulation]
duration = 5.0
[allocation]
rule = "balanced"
[[pursuers]]
position = [-11.0, 0.0]
[[pursuers]]
position = [-9.0, 1.0]
[[pursuers]]
position = [9.0, 0.0]
[[pursuers]]
position = [12.0, 1.0]
[[evaders]]
position = [-10.0, 0.0]
velocity = [0.0, 0.5]
[[evaders]]
position = [10.0, 0.0]
velocity = [0.0, -0.5]
"""


def test_engine_balanced_allocation_overrides_file_targets():
    """Pursuers' file targets are all 0; rule balanced gives group [0, 0, 1, 1] for the game."""
    sc = loads(BALANCED_FILE, "alloc.toml")
    assert [p.target for p in sc.pursuers] == [0, 0, 0, 0]
    assert sc.allocation == Allocation("balanced", math.inf)
    res = simulate(sc)
    expected = allocate([p.position for p in sc.pursuers], [e.position for e in sc.evaders])
    assert list(expected) == [0, 0, 1, 1]
    np.testing.assert_array_equal(res.group_final[0], expected)
    assert res.group.shape == (1, len(res.t), 4)
    assert np.all(res.group[0] == expected)  # period inf: never re-allocated
    # the fixed rule keeps the file's targets: everybody chases evader 0
    fixed = simulate(sc.replace(allocation=Allocation()))
    assert np.all(fixed.group[0] == 0) and list(fixed.group_final[0]) == [0, 0, 0, 0]
    # pursuer 2 chases evader 1 (below it) under balanced, evader 0 (far left) under fixed
    assert res.final_state[0, 2, 0] > 5.0 and fixed.final_state[0, 2, 0] < 5.0


def test_engine_periodic_reallocation_when_evaders_swap_sides():
    """Period 1 s, evaders driving past each other: the group changes only at multiples of the
    period, and equals allocate() on the recorded positions at every re-allocation sample."""
    sc = Scenario(
        (Pursuer((-3.0, 1.0)), Pursuer((-3.0, -1.0)), Pursuer((3.0, 1.0)), Pursuer((3.0, -1.0))),
        (
            Evader((-6.0, 0.0), Schedule.constant((2.0, 0.0)), speed=2.0),
            Evader((6.0, 0.5), Schedule.constant((-2.0, 0.0)), speed=2.0),
        ),
        allocation=Allocation("balanced", period=1.0),
        simulation=SimulationParams(duration=6.0),
    )
    res = simulate(sc)
    grp = res.group[0]
    t = res.t
    changes = np.flatnonzero(np.any(grp[1:] != grp[:-1], axis=1)) + 1
    assert len(changes) >= 1  # the assignment did change mid-game
    assert list(grp[0]) == [0, 0, 1, 1]
    for k in changes:
        assert t[k] == pytest.approx(round(t[k]), abs=1e-9)  # a multiple of the period
    for sec in range(7):
        k = int(round(sec / sc.simulation.dt))
        ref = allocate(res.state[0, k, :4, :2], res.state[0, k, 4:, :2])
        np.testing.assert_array_equal(grp[k], ref, err_msg=f"t = {sec}")
        # held until the next re-allocation
        assert np.all(grp[k : k + 200] == ref)
    assert not np.array_equal(res.group_final[0], grp[0])


def _hand_gradient(i, pos, group, targets, esc):
    """Eq. (30)-(31) written out: target term, same-group pair term gated by d_range, other
    groups' pursuers as obstacles gated by r_obs."""
    x = np.asarray(pos[i], float)
    d_t = x - targets[group[i]]
    g = esc.k_at * d_t * (np.linalg.norm(d_t) - esc.delta_it)
    for j in range(len(pos)):
        if j == i:
            continue
        r = x - pos[j]
        d = float(np.linalg.norm(r))
        if group[j] == group[i]:
            if d < esc.d_range:
                g = g + esc.k_aa * r * (d - esc.delta_ij)
        elif d < esc.r_obs:
            g = g + esc.k_ao * r * (d - esc.delta_ik)
    return g


@pytest.mark.parametrize("rule", ["fixed", "balanced"])
def test_other_groups_enter_the_obstacle_term_not_the_pair_term(rule):
    """t = 0 commands against eq. (30)-(31) by hand; pursuer 0 checked against written numbers."""
    esc = EscParams(k=1.0)
    pos = np.array([(4.0, 0.0), (4.0, 6.0), (7.0, 3.0), (12.0, -2.0)])
    tg = [0, 0, 1, 1] if rule == "fixed" else [0, 0, 0, 0]  # balanced finds [0, 0, 1, 1]
    evaders = np.array([(0.0, 0.0), (30.0, 0.0)])
    sc = Scenario(
        tuple(Pursuer(tuple(q), target=g) for q, g in zip(pos, tg, strict=True)),
        tuple(Evader(tuple(e)) for e in evaders),
        controller=esc,
        allocation=Allocation(rule),
        simulation=SimulationParams(duration=0.05),
    )
    res = simulate(sc)
    group = [0, 0, 1, 1]
    np.testing.assert_array_equal(res.group[0, 0], group)
    cmd = res.command[0, 0, :4]
    for i in range(4):
        u = -esc.k * _hand_gradient(i, pos, group, evaders, esc)  # standing evaders
        assert np.linalg.norm(u) < sc.robot.speed_limit  # not clipped: the law itself
        np.testing.assert_allclose(cmd[i], u, rtol=0, atol=1e-12, err_msg=f"pursuer {i}")
    # pursuer 0 by hand: target (4,0)*(4-3); mate (0,-6)*(6-5); pursuer 2 (other group) as an
    # obstacle: (-3,-3)*(sqrt(18)-8); pursuer 3 is 8.25 m away, beyond r_obs = 7.55
    g0 = (
        0.0009 * np.array([4.0, 0.0]) * 1.0
        + 0.012 * np.array([0.0, -6.0]) * 1.0
        + 0.048 * np.array([-3.0, -3.0]) * (math.sqrt(18.0) - 8.0)
    )
    np.testing.assert_allclose(cmd[0], -g0, rtol=0, atol=1e-12)
    # had pursuer 2 been in the pair term, the command would be another one
    wrong = g0 - 0.048 * np.array([-3.0, -3.0]) * (math.sqrt(18.0) - 8.0)
    wrong = wrong + 0.012 * np.array([-3.0, -3.0]) * (math.sqrt(18.0) - 5.0)
    assert np.abs(cmd[0] + wrong).max() > 0.1


# ---------------------------------------------------------------- validation


def test_allocation_validation_names_the_field():
    """Bad rule / period raise errors naming allocation.rule / allocation.period."""
    with pytest.raises(ScenarioError, match=re.escape("`allocation.rule`")):
        Allocation("nope")
    for bad in (0, 0.0, -1.0, math.nan, True, "1"):
        with pytest.raises(ParameterError, match=re.escape("`allocation.period`")):
            Allocation("balanced", bad)
    assert Allocation("balanced", math.inf).period == math.inf
    assert Allocation("balanced", 2).period == 2.0
    with pytest.raises(ScenarioError, match="`allocation`"):
        Scenario((Pursuer((0.0, 0.0)),), (Evader((5.0, 0.0)),), allocation="balanced")


@pytest.mark.parametrize(
    ("table", "pattern"),
    [
        ('rule = "x"', "`allocation.rule`"),
        ("rule = 3", "`allocation.rule`"),
        ('rule = "balanced"\nperiod = 0.0', "`allocation.period`"),
        ('rule = "balanced"\nperiod = -2.0', "`allocation.period`"),
        ('rule = "balanced"\nperiod = "often"', "`allocation.period`"),
        ("perod = 1.0", "`allocation.perod`.*`period`"),
    ],
)
def test_scenario_file_allocation_errors(table, pattern):
    """Bad [allocation] tables in a file: the error names the file and the field."""
    text = BALANCED_FILE.replace('rule = "balanced"', table)
    with pytest.raises(ScenarioError, match=r"^alloc\.toml: .*" + pattern):
        loads(text, "alloc.toml")


def test_scenario_file_allocation_period_inf():
    """`period = inf` in a file is accepted and means allocate once."""
    sc = loads(BALANCED_FILE.replace('rule = "balanced"', 'rule = "balanced"\nperiod = inf'))
    assert sc.allocation == Allocation("balanced", math.inf)
    sc = loads(BALANCED_FILE.replace('rule = "balanced"', 'rule = "balanced"\nperiod = 20.0'))
    assert sc.allocation == Allocation("balanced", 20.0)


# ---------------------------------------------------------------- per-evader encirclement


def _ring(n, radius, centre, offset=0.3, target=0):
    return [
        Pursuer(
            (
                centre[0] + radius * math.cos(offset + 2 * math.pi * k / n),
                centre[1] + radius * math.sin(offset + 2 * math.pi * k / n),
            ),
            target=target,
        )
        for k in range(n)
    ]


def test_encircle_time_per_evader():
    """(B, E) times: an evader nobody chases is NaN; chased ones are encircled in the run."""
    esc = EscParams()
    _, r3 = formation_equilibrium(3, esc)
    _, r2 = formation_equilibrium(2, esc)
    sim = SimulationParams(duration=5.0)
    evaders = (Evader((0.0, 0.0)), Evader((40.0, 0.0)))
    # game 0: three pursuers 0.5 m outside the equilibrium ring of evader 0, nobody on evader 1
    g0 = Scenario(tuple(_ring(3, r3 + 0.5, (0.0, 0.0))), evaders, simulation=sim)
    # game 1: two pursuers outside evader 0's ring, one 3.5 m from evader 1 (within tolerance)
    g1 = Scenario(
        tuple(_ring(2, r2 + 0.5, (0.0, 0.0)) + [Pursuer((43.5, 0.0), target=1)]),
        evaders,
        simulation=sim,
    )
    res = simulate([g0, g1])
    te = res.encircle_t_evader
    assert te.shape == (2, 2)
    assert 0.0 < te[0, 0] < 5.0 and math.isnan(te[0, 1])
    assert 0.0 < te[1, 0] < 5.0 and te[1, 1] == 0.0
    # the game's time ignores the unchased evader, and is the latest of the chased ones
    assert res.encircle_t[0] == te[0, 0]
    assert res.encircle_t[1] == max(te[1, 0], te[1, 1])
    # game 0 at its encirclement time: every pursuer within tolerance of delta_it, nearest
    # fellow within tolerance of delta_ij; one sample earlier not
    k = int(round(te[0, 0] / sim.dt))
    xy = res.state[0, :, :3, :2]
    tol_pe, tol_pp = res.encircle_tolerance

    def inside(kk):
        d_pe = np.hypot(*xy[kk].T)
        d_pp = np.hypot(*(xy[kk][:, None] - xy[kk][None]).transpose(2, 0, 1))
        d_pp[np.diag_indices(3)] = np.inf
        near = d_pp.min(axis=1)
        return bool(
            np.all(np.abs(d_pe - esc.delta_it) <= tol_pe)
            and np.all(np.abs(near - esc.delta_ij) <= tol_pp)
        )

    assert inside(k) and not inside(k - 1)
    assert all(inside(kk) for kk in range(k, len(res.t)))


def test_two_evader_example_sweep_and_metrics_per_evader(tmp_path):
    """The shipped example: both evaders end encircled, metrics.json names each group, and a
    sweep of a random variant writes per-evader columns equal to single runs."""
    from mesc.scenario_file import load_scenario
    from mesc.sweep import SweepSpec, game_seed, load_results, run_sweep
    from mesc.world import RandomSpec

    root = __import__("pathlib").Path(__file__).resolve().parents[1]
    sc = load_scenario(root / "examples" / "two_evaders.toml")
    from mesc.metrics import game_metrics

    m = game_metrics(simulate(sc, record_every=0))
    assert m["encircled"] and [e["encircled"] for e in m["evaders"]] == [True, True]
    groups = [set(e["pursuers"]) for e in m["evaders"]]
    assert len(groups[0]) == len(groups[1]) == 3 and not groups[0] & groups[1]
    # a random variant, short: drawn pursuers 1-5
    short = sc.replace(
        simulation=sc.simulation.replace(duration=3.0),
        random=RandomSpec(pursuers=(1, 2, 3, 4, 5), pursuer_box=((-20.0, 20.0), (-15.0, 10.0))),
    )
    run_sweep(SweepSpec(short, count=4, seed=3, chunk_size=2), tmp_path / "sw")
    df = load_results(tmp_path / "sw")
    for r in (0, 3):
        res = simulate(short.realize(game_seed(3, r)), record_every=0)
        for e in (0, 1):
            want = res.encircle_t_evader[0, e]
            got = df.loc[r, f"time_to_encircle_e{e}_s"]
            assert (np.isnan(want) and np.isnan(got)) or got == want
            assert bool(df.loc[r, f"encircled_e{e}"]) == bool(np.isfinite(want))
        for i in range(6):  # final distance to the evader of the final group
            ev = 6 + res.group_final[0, i]
            d = np.linalg.norm(res.final_state[0, i, :2] - res.final_state[0, ev, :2])
            assert df.loc[r, f"final_pe_{i}_m"] == pytest.approx(d, abs=1e-12)


def test_allocate_refuses_non_finite_or_overflowing_positions():
    """A clear error instead of an endless assignment loop."""
    with pytest.raises(ScenarioError, match="`pursuers` must hold finite positions"):
        allocate([[float("inf"), 0.0]], [[1.0, 1.0]])
    with pytest.raises(ScenarioError, match="overflow"):
        allocate([[1e300, 0.0], [0.0, 0.0]], [[1.0, 1.0]])


def test_period_with_the_fixed_rule_is_an_error():
    """`period` would do nothing with fixed targets: refused, naming the field."""
    with pytest.raises(ScenarioError, match="`allocation.period` applies to rule 'balanced'"):
        Allocation("fixed", 5.0)
