"""The paper's experiments reproduce its figures within the issue's tolerances."""

from __future__ import annotations

import numpy as np
import pytest

from mesc.engine import simulate
from mesc.experiments import PAPER, ExperimentSettings, run_a, run_b, run_c, scenario_a, scenario_c


@pytest.fixture(scope="module")
def exp_a():
    return run_a()


@pytest.fixture(scope="module")
def exp_b():
    return run_b()[0]


@pytest.fixture(scope="module", params=[1, 2], ids=["C1", "C2"])
def exp_c(request):
    return request.param, run_c(request.param)[0]


def test_a_settling_time_within_25_percent_of_paper(exp_a):
    m, _ = exp_a
    for axis in ("x", "y"):
        paper = PAPER["A"][f"settling_time_{axis}_s"]
        assert abs(m[f"settling_time_{axis}_s"] - paper) <= 0.25 * paper


def test_a_mse_within_factor_5_of_paper(exp_a):
    m, _ = exp_a
    for axis in ("x", "y"):
        ratio = m[f"mse_{axis}"] / PAPER["A"][f"mse_{axis}"]
        assert 1 / 5 <= ratio <= 5


def test_a_robot_cruises_at_k1_kway_T_of_the_command(exp_a):
    # Section II.B interpretation: speed = k1 k_way T |v_cmd| = 0.985 |v_cmd| in steady state.
    _, res = exp_a
    st = res.states()
    k = int(round(19.9 / 0.005))
    assert st["vx"][0, k, 0] == pytest.approx(0.985 * 1.8, abs=1e-3)
    assert abs(st["vy"][0, k, 0]) < 1e-3


def test_a_full_and_reduced_models_agree_over_200_s(exp_a):
    _, full = exp_a
    reduced = simulate(scenario_a(ExperimentSettings(model="reduced")))
    gap = np.linalg.norm(full.state[0, :, 0, :2] - reduced.state[0, :, 0, :2], axis=1)
    assert gap.max() < 1e-3


def test_a_k_way_238_contradicts_the_reported_errors():
    from mesc import AutopilotParams

    m, _ = run_a(ExperimentSettings(autopilot=AutopilotParams(k_way=238.0)))
    assert m["mse_x"] > 5 * PAPER["A"]["mse_x"]


def test_b_modified_settles_to_analytic_equilibrium_within_2_percent(exp_b):
    mod = exp_b["modified"]
    side, radius = mod["analytic_pursuer_pursuer_m"], mod["analytic_pursuer_evader_m"]
    assert side == pytest.approx(np.sqrt(3) * radius, rel=1e-12)
    for d in mod["final_pursuer_pursuer_m"]:
        assert abs(d - side) <= 0.02 * side
    for d in mod["final_pursuer_evader_m"]:
        assert abs(d - radius) <= 0.02 * radius


def test_b_paper_equilibrium_is_near_the_analytic_one(exp_b):
    mod = exp_b["modified"]
    paper = PAPER["B"]["modified"]
    assert mod["analytic_pursuer_pursuer_m"] == pytest.approx(
        paper["final_pursuer_pursuer_m"], rel=0.01
    )
    assert mod["analytic_pursuer_evader_m"] == pytest.approx(
        paper["final_pursuer_evader_m"], rel=0.01
    )


def test_b_standard_esc_pulls_far_pursuers_together_early(exp_b):
    # Fig. 8 vs 9: every pursuer pair interacts in the standard ESC, so pursuers that start
    # 20+ m apart draw close long before they reach the evader; the gate prevents that.
    assert exp_b["standard"]["min_pursuer_pursuer_t_s"] < 30.0
    assert exp_b["modified"]["min_pursuer_pursuer_m"] > exp_b["standard"]["min_pursuer_pursuer_m"]


def test_c_final_formation(exp_c):
    _, m = exp_c
    assert len(m["final_pursuer_pursuer_m"]) == 3
    for d in m["final_pursuer_pursuer_m"]:
        assert d == pytest.approx(5.0, abs=0.2)
    assert np.mean(m["final_pursuer_evader_m"]) == pytest.approx(3.0, abs=0.5)


def test_c_no_collision_and_minima_well_above_sizes(exp_c):
    n, m = exp_c
    sc = scenario_c(n)
    body = sc.robot.body_radius
    contact = 2 * body
    assert not m["collision"]
    assert m["min_pursuer_pursuer_m"] > 2 * contact
    assert m["min_pursuer_evader_m"] > 2 * contact
    assert all(o.radius == 1.0 for o in sc.obstacles)
    assert m["min_pursuer_obstacle_m"] > 2 * (body + 1.0)


def test_c_covers_the_paper_event_times(exp_c):
    n, m = exp_c
    events = [v for k, v in PAPER[f"C{n}"].items() if k.endswith("_t_s")]
    assert m["duration_s"] >= max(events)
    assert m["duration_s"] >= 100.0


def test_b_equal_gains_analytic_equilibrium_is_the_paper_s():
    # With K_at = K_aa the three-pursuer equilibrium does not depend on the common value:
    # r = (delta_it + 3 delta_ij) / (1 + 3 sqrt(3)) = 2.9050 m, side sqrt(3) r = 5.0317 m,
    # the paper's B numbers (5.032, 2.905) to every printed digit.
    from dataclasses import replace

    from mesc import EscParams, formation_equilibrium

    for gain in (0.0002, 0.01, 0.3):
        esc = replace(EscParams.table_iv(), k_at=gain, k_aa=gain)
        side, radius = formation_equilibrium(3, esc)
        assert side == pytest.approx(5.0317, abs=5e-5)
        assert radius == pytest.approx(2.9050, abs=5e-5)
        assert round(side, 3) == PAPER["B"]["modified"]["final_pursuer_pursuer_m"]
        assert round(radius, 3) == PAPER["B"]["modified"]["final_pursuer_evader_m"]
    # Table IV's own gains do not round to the paper's numbers
    side, radius = formation_equilibrium(3, EscParams.table_iv())
    assert round(side, 3) != PAPER["B"]["modified"]["final_pursuer_pursuer_m"]


def test_b_equal_gains_simulation_settles_at_the_analytic_values():
    from mesc.experiments import run_b_equal_gains

    eg = run_b_equal_gains()
    assert eg["k_at"] == eg["k_aa"] == 0.01
    assert eg["table_iv_k_at"] == 0.0002
    assert eg["analytic_pursuer_pursuer_m"] == pytest.approx(5.0317, abs=5e-5)
    assert eg["analytic_pursuer_evader_m"] == pytest.approx(2.9050, abs=5e-5)
    for d in eg["final_pursuer_pursuer_m"]:
        assert d == pytest.approx(eg["analytic_pursuer_pursuer_m"], abs=1e-3)
    for d in eg["final_pursuer_evader_m"]:
        assert d == pytest.approx(eg["analytic_pursuer_evader_m"], abs=1e-3)
    assert eg["settling_time_s"] is not None and eg["settling_time_s"] < 200.0


def test_pursuer_speeds_command_capped_robot_may_exceed(exp_c):
    from mesc.experiments import pursuer_speeds

    n, _ = exp_c
    res = simulate(scenario_c(n))
    sp = pursuer_speeds(res)
    assert sp["speed_limit_m_s"] == 2.5
    assert sp["max_command_m_s"] == pytest.approx(2.5, rel=1e-9)
    assert sp["max_command_m_s"] <= 2.5 * (1 + 1e-12)
    assert sp["median_speed_m_s"] < 2.5


@pytest.mark.parametrize("wheel", [np.inf, 20.0], ids=["command_limit_only", "true_limit"])
def test_report_gives_the_true_speed_limit_beside_the_command_limit(wheel):
    """The C1 lines of report.md name the limits of the game actually run (from its
    parameters): the command limit, the true limit (wheel speed and top speed
    ``wheel_radius * wheel_speed_limit``, or none) and the highest speed reached."""
    from mesc.experiments import pursuer_speeds
    from mesc.metrics import game_metrics
    from mesc.params import ActuationParams
    from mesc.report import _fmt, _jsonable, report_markdown

    sc = scenario_c(1, ExperimentSettings(duration_c=10.0))
    sc = sc.replace(actuation=ActuationParams(wheel_speed_limit=wheel))
    res = simulate(sc)
    m = game_metrics(res)
    m["pursuer_speed"] = sp = pursuer_speeds(res)
    assert sp["speed_limit_m_s"] == sc.robot.speed_limit == 2.5
    _jsonable(m)  # metrics.json takes it (no inf)
    text = report_markdown(
        {"C1": m, "paper": PAPER, "settings": {"model": "full"}}, {}, ExperimentSettings()
    )
    (line,) = [s for s in text.splitlines() if s.startswith("Speeds (nominal game")]
    assert "caps the ESC command at 2.5 m/s" in line
    assert f"the pursuers reach up to {_fmt(sp['max_speed_m_s'])} m/s" in line
    if np.isinf(wheel):
        assert sp["wheel_speed_limit_rad_s"] is None and sp["top_speed_m_s"] is None
        assert sp["limits_used"] == "command"
        assert "limits used: command)" in line and "no true speed limit" in line
    else:
        top = sc.robot.wheel_radius * wheel
        assert sp["wheel_speed_limit_rad_s"] == wheel and sp["top_speed_m_s"] == top == 2.0
        assert sp["limits_used"] == "command and wheel speed"
        assert "limits used: command and wheel speed" in line
        assert "actuation.wheel_speed_limit) is 20 rad/s per wheel, a top speed of 2 m/s" in line
        assert sp["max_speed_m_s"] <= top * (1 + 1e-9)  # no robot faster than its top speed
