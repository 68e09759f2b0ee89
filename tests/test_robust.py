"""Robust MESC (beyond the paper): continuity at the gates, bounded barriers, and the claim
of docs/extensions.md on random games."""

import numpy as np
import pytest

from mesc.driver import controller_command, esc_gradient_now
from mesc.engine import simulate
from mesc.params import EscParams
from mesc.robust import barrier, smooth_gate
from mesc.scenario_file import shipped
from mesc.sweep import game_seed

ESC = EscParams(kind="robust")
OPT = ESC.options
EPS = 1e-7


def _command(pos, obs=None, obs_r=None, group=None, n_p=None):
    pos = np.asarray(pos, dtype=float)
    n_p = len(pos) - 1 if n_p is None else n_p
    obs = np.zeros((0, 2)) if obs is None else np.asarray(obs, dtype=float)
    obs_r = np.ones(len(obs)) if obs_r is None else np.asarray(obs_r, dtype=float)
    group = np.zeros(n_p, dtype=np.int64) if group is None else np.asarray(group)
    cmd = controller_command(ESC, pos, n_p, obs, obstacle_radius=obs_r, group=group)
    return cmd[0]


def test_smooth_gate_is_c1_with_the_right_ends():
    """w = 1 inside R - width, 0 beyond R, and value and slope continuous at both ends."""
    reach, width = 7.2, 2.0
    assert smooth_gate(reach - width - 0.1, reach, width) == 1.0
    assert smooth_gate(reach + 0.1, reach, width) == 0.0
    for edge in (reach - width, reach):
        lo, at, hi = (smooth_gate(edge + s, reach, width) for s in (-EPS, 0.0, EPS))
        assert abs(hi - lo) < 1e-6
        slope_lo = (at - lo) / EPS
        slope_hi = (hi - at) / EPS
        assert abs(slope_lo) < 1e-5 and abs(slope_hi) < 1e-5  # flat on both sides


@pytest.mark.parametrize("kind", ["pair", "obstacle", "other_group"])
def test_robust_command_is_continuous_where_the_faithful_one_jumps(kind):
    """Crossing d_range (a fellow pursuer), r_obs (an obstacle or another group's pursuer):
    the robust command changes by O(eps); the faithful gradient law jumps there."""
    target = [40.0, 0.0]
    reach = ESC.d_range if kind == "pair" else ESC.r_obs
    out = []
    faithful = []
    for d in (reach - EPS, reach + EPS):
        if kind == "obstacle":
            pos = np.array([[0.0, 0.0], target])
            obs = np.array([[d * np.cos(0.3), d * np.sin(0.3)]])
            out.append(_command(pos, obs))
            faithful.append(esc_gradient_now(pos[:1], pos[1], obs, ESC)[0])
        else:
            # a second evader far away: the other group's target
            pos = np.array([[0.0, 0.0], [0.0, d], target, [-200.0, 0.0]])
            group = np.array([0, 0 if kind == "pair" else 1])
            out.append(_command(pos, group=group, n_p=2))
            faithful.append(esc_gradient_now(pos[:2], pos[2:], None, ESC, group=group)[0])
    assert np.linalg.norm(out[1] - out[0]) < 1e-5
    jump = ESC.k * np.linalg.norm(np.subtract(faithful[1], faithful[0]))
    assert jump > 1e-2  # the step of K^mod / K^obs in eq. (30)-(31)


def test_robust_command_is_continuous_along_a_path_through_an_obstacle_field():
    """Sampled along a line through obstacles and neighbours, no jump above the Lipschitz
    bound of the smooth terms (the faithful law's gates would jump)."""
    obs = np.array([[10.0, 1.0], [14.0, -2.5], [20.0, 0.5]])
    pts = np.linspace(0.0, 30.0, 30001)
    cmds = np.array(
        [_command([[x, 0.0], [x - 4.0, 5.0], [60.0, 0.0]], obs, np.ones(3)) for x in pts]
    )
    steps = np.linalg.norm(np.diff(cmds, axis=0), axis=1)
    assert steps.max() < 0.05  # 1 mm steps: at most 50 (m/s)/m locally


def test_barrier_is_bounded_at_contact_and_c1_at_its_range():
    """gain/soft at contact (and inside), 0 and flat at the range."""
    gain, reach, soft = OPT.barrier_gain, OPT.barrier_range, OPT.barrier_softening
    at_contact = barrier(0.0, reach, gain, soft)
    assert at_contact == pytest.approx(gain * (1 / soft - 1 / (reach + soft)))
    assert barrier(-0.5, reach, gain, soft) == at_contact  # overlap: the same bounded push
    assert barrier(reach, reach, gain, soft) == 0.0
    below = barrier(reach - EPS, reach, gain, soft)
    assert 0.0 < below < 1e-12  # value and slope vanish at the range
    xs = np.linspace(0.0, reach, 2001)
    vals = np.array([barrier(x, reach, gain, soft) for x in xs])
    assert np.all(np.diff(vals) <= 0.0)  # pushes harder the closer


def test_robust_beats_faithful_on_random_games():
    """Same 40 random PEG games (seeds of `mesc sweep --seed 0`): the robust law has at least
    as many collision-free and encircled games, and a larger median minimum distance."""
    base = shipped("PEG_random")
    games = {}
    for kind in ("modified", "robust"):
        tpl = base.replace(controller=base.controller.replace(kind=kind))
        games[kind] = simulate(
            [tpl.realize(game_seed(0, i)) for i in range(40)], record_every=0, check=False
        )
    f, r = games["modified"], games["robust"]
    assert np.all(r.status == 0)
    free = {k: int((~np.isfinite(v.contact_t).any(axis=1)).sum()) for k, v in games.items()}
    enc = {k: int(np.isfinite(v.encircle_t).sum()) for k, v in games.items()}
    assert free["robust"] > free["modified"]
    assert enc["robust"] >= enc["modified"]
    assert np.all(np.median(r.minima, axis=0) > np.median(f.minima, axis=0))
