"""Ensembles of jittered games (mesc.ensemble) and their place in `mesc reproduce`."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from mesc import ParameterError, simulate
from mesc.ensemble import (
    MINIMA,
    EnsembleSpec,
    ensemble_statistics,
    jittered,
    markdown_table,
    minima_statistics,
    run_ensemble,
)
from mesc.experiments import ExperimentSettings, scenario_c
from mesc.metrics import game_metrics


@pytest.fixture(scope="module")
def short_c1():
    """C1 over its first 8 s: the pursuers move, cheap to run."""
    return scenario_c(1, ExperimentSettings(duration_c=8.0))


def test_jitter_has_the_requested_sizes(short_c1):
    spec = EnsembleSpec(runs=4000, position_jitter=2e-3, heading_jitter=5e-4, seed=3)
    games = jittered(short_c1, spec)
    assert len(games) == 4000
    nominal = np.array([p.position for p in short_c1.pursuers])
    dpos = np.array([[p.position for p in g.pursuers] for g in games]) - nominal
    dhead = np.array([[p.heading for p in g.pursuers] for g in games]) - np.array(
        [p.heading for p in short_c1.pursuers]
    )
    # 12,000 draws per coordinate: the sample deviation is within 3 % of the spec's
    assert np.std(dpos, axis=(0, 1)) == pytest.approx([2e-3, 2e-3], rel=0.03)
    assert np.std(dhead) == pytest.approx(5e-4, rel=0.03)
    assert np.abs(np.mean(dpos)) < 1e-4 and np.abs(np.mean(dhead)) < 3e-5
    # shifts of different pursuers and axes are independent
    assert abs(np.corrcoef(dpos[:, 0, 0], dpos[:, 1, 0])[0, 1]) < 0.05
    assert abs(np.corrcoef(dpos[:, 0, 0], dpos[:, 0, 1])[0, 1]) < 0.05


def test_jitter_moves_pursuers_only_and_is_seeded(short_c1):
    spec = EnsembleSpec(runs=3)
    a, b = jittered(short_c1, spec), jittered(short_c1, spec)
    c = jittered(short_c1, dataclasses.replace(spec, seed=1))
    assert a == b
    assert a != c
    for g in a:
        assert g.evaders == short_c1.evaders
        assert g.obstacles == short_c1.obstacles
        assert g.controller == short_c1.controller and g.robot == short_c1.robot
        assert g.pursuers != short_c1.pursuers
        assert [p.speed for p in g.pursuers] == [p.speed for p in short_c1.pursuers]


def test_wilson_interval_of_the_contact_rate():
    st = minima_statistics(
        np.ones((20, 3)), np.where(np.arange(60).reshape(20, 3) < 15, 1.0, np.nan)
    )
    # rows 0-4 have a contact: 5 of 20; Wilson 95 % interval of 0.25 with n = 20
    assert st["contact_rate"] == 0.25
    assert st["contact_rate_ci95"] == pytest.approx([0.1119, 0.4687], abs=1e-4)
    none = minima_statistics(np.ones((10, 3)), np.full((10, 3), np.nan))
    assert none["contact_rate"] == 0.0 and none["contact_rate_ci95"][0] == 0.0


def test_default_spec_is_the_issue_s_one_millimetre_one_milliradian():
    spec = EnsembleSpec()
    assert spec.runs >= 24
    assert spec.position_jitter == 1e-3 and spec.heading_jitter == 1e-3


@pytest.mark.parametrize(
    "change",
    [
        {"runs": 0},
        {"runs": -3},
        {"runs": True},
        {"runs": 2.0},
        {"position_jitter": -1e-3},
        {"position_jitter": math.nan},
        {"heading_jitter": math.inf},
        {"seed": -1},
        {"record_every": 0},
    ],
)
def test_spec_refuses_bad_values(change):
    with pytest.raises(ParameterError):
        EnsembleSpec(**change)


def test_zero_jitter_ensemble_repeats_the_nominal_game(short_c1):
    spec = EnsembleSpec(runs=3, position_jitter=0.0, heading_jitter=0.0)
    res = run_ensemble(short_c1, spec)
    nominal = simulate(short_c1, record_every=0)
    for b in range(3):
        np.testing.assert_array_equal(res.minima[b], nominal.minima[0])
        np.testing.assert_array_equal(res.final_state[b], nominal.final_state[0])


def test_statistics_keys_and_order(short_c1):
    spec = EnsembleSpec(runs=5, position_jitter=0.05, heading_jitter=0.05, seed=2)
    res = run_ensemble(short_c1, spec)
    st = ensemble_statistics(res, spec)
    assert st["runs"] == 5
    assert st["position_jitter_m"] == 0.05 and st["heading_jitter_rad"] == 0.05
    assert 0.0 <= st["contact_rate"] <= 1.0
    for key in (*MINIMA, "final_pursuer_pursuer_m", "final_pursuer_evader_m"):
        q = st[key]
        assert set(q) == {"median", "p10", "p90"}
        assert q["p10"] <= q["median"] <= q["p90"]
    col = MINIMA.index("min_pursuer_evader_m")
    assert st["min_pursuer_evader_m"]["median"] == pytest.approx(np.median(res.minima[:, col]))
    # 5 mm shifts spread the minima: the percentiles are not all equal
    assert st["min_pursuer_pursuer_m"]["p90"] > st["min_pursuer_pursuer_m"]["p10"]
    json.dumps(st, allow_nan=False)
    with pytest.raises(ParameterError):
        ensemble_statistics(res, dataclasses.replace(spec, runs=4))


def test_contact_rate_counts_games_with_any_contact():
    # B's pursuers start 18.97 m or more from everyone; with 9.4 m radii they touch within 8 s
    from mesc.experiments import scenario_b

    sc = scenario_b("modified", ExperimentSettings(duration_b=8.0))
    sc = dataclasses.replace(sc, robot=dataclasses.replace(sc.robot, body_radius=9.4))
    spec = EnsembleSpec(runs=2)
    st = ensemble_statistics(run_ensemble(sc, spec), spec)
    assert st["contact_rate"] == 1.0
    assert st["contact_rate_ci95"][1] == 1.0 and 0.0 < st["contact_rate_ci95"][0] < 1.0
    assert st["contacts"]["pursuer_pursuer"] == 2
    assert st["min_pursuer_obstacle_m"] == {"median": None, "p10": None, "p90": None}


def test_markdown_table_shows_paper_nominal_and_ensemble(short_c1):
    spec = EnsembleSpec(runs=2)
    st = ensemble_statistics(run_ensemble(short_c1, spec), spec)
    nominal = game_metrics(simulate(short_c1, record_every=0))
    lines = markdown_table(nominal, st, {"min_pursuer_pursuer_m": 2.071}, paper_contact="0")
    text = "\n".join(lines)
    assert "| pursuer-pursuer | 2.071 | " in text
    assert f"{st['min_pursuer_evader_m']['median']:.3f}" in text
    assert "| games with any contact | 0 | " in text and "(0 of 2)" in text


def test_band_figure_has_three_panels_and_needs_recordings(short_c1):
    from mesc.ensemble_plots import closest_distances, plot_ensemble_bands

    spec = EnsembleSpec(runs=3)
    ens = run_ensemble(short_c1, spec, record_every=40)
    nominal = simulate(short_c1, record_every=40)
    d = closest_distances(nominal, 0)
    assert d.shape == (len(nominal.t), 3)
    # the recorded closest distances never go below the online minima (every sample)
    assert np.all(d.min(axis=0) >= nominal.minima[0] - 1e-12)
    fig = plot_ensemble_bands(nominal, ens, {"min_pursuer_pursuer_m": 2.0}, title="x")
    assert len([ax for ax in fig.axes if ax.get_visible()]) == 3
    with pytest.raises(ParameterError):
        plot_ensemble_bands(simulate(short_c1, record_every=0), ens)


def test_reproduce_writes_the_ensemble(tmp_path):
    from mesc import cli

    out = tmp_path / "r"
    argv = ["reproduce", "--experiment", "C2", "--out", str(out), "--quiet"]
    argv += ["--ensemble", "3", "--jitter-position", "0.002", "--ensemble-seed", "5"]
    assert cli.main(argv) == 0
    m = json.loads((out / "metrics.json").read_text())
    e = m["C2"]["ensemble"]
    assert e["runs"] == 3 and e["seed"] == 5
    assert e["position_jitter_m"] == 0.002 and e["heading_jitter_rad"] == 0.001
    for key in ("contact_rate", *MINIMA):
        assert key in e
    for key in MINIMA:
        assert set(e[key]) >= {"median", "p10", "p90"}
    sp = m["C2"]["pursuer_speed"]
    assert sp["max_command_m_s"] <= sp["speed_limit_m_s"] * (1 + 1e-12)
    report = (out / "report.md").read_text()
    assert "ensemble median" in report and "fig13e_C2_ensemble.png" in report
    assert (out / "fig13e_C2_ensemble.png").stat().st_size > 0


def test_reproduce_without_ensembles(tmp_path):
    from mesc import cli

    out = tmp_path / "r"
    argv = ["reproduce", "--experiment", "C1", "--out", str(out), "--quiet", "--ensemble", "0"]
    assert cli.main(argv) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert "ensemble" not in m["C1"]
    assert not (out / "fig12e_C1_ensemble.png").exists()


def test_variant_statistics_runs_each_variant_and_counts_blow_ups(short_c1):
    from mesc.ensemble import variant_statistics

    unbounded = dataclasses.replace(
        short_c1,
        robot=dataclasses.replace(short_c1.robot, speed_limit=math.inf, turn_rate_limit=math.inf),
    )
    spec = EnsembleSpec(runs=2)
    ok, blown = variant_statistics([short_c1, unbounded], spec)
    alone = ensemble_statistics(run_ensemble(short_c1, spec), spec)
    nominal = simulate(short_c1, record_every=0)
    assert ok["nominal"] == list(nominal.minima[0])
    assert ok["diverged"] == 0
    for key in MINIMA:
        assert ok["ensemble"][key] == alone[key]
    # without both limits the loop diverges at once (docs/interpretation.md, section 5)
    assert blown["nominal"] is None and blown["diverged"] == 2
    assert blown["ensemble"]["contact_rate"] is None


def test_reproduce_b_writes_equal_gains_and_ensemble(tmp_path):
    from mesc import cli

    out = tmp_path / "r"
    argv = ["reproduce", "--experiment", "B", "--out", str(out), "--quiet", "--ensemble", "2"]
    assert cli.main(argv) == 0
    m = json.loads((out / "metrics.json").read_text())
    eg = m["B"]["equal_gains"]
    assert eg["k_at"] == eg["k_aa"]
    assert eg["analytic_pursuer_pursuer_m"] == pytest.approx(5.0317, abs=5e-5)
    assert eg["analytic_pursuer_evader_m"] == pytest.approx(2.9050, abs=5e-5)
    assert m["B"]["ensemble"]["runs"] == 2
    assert m["B"]["ensemble"]["min_pursuer_obstacle_m"]["median"] is None
    report = (out / "report.md").read_text()
    assert "K_at = K_aa = 0.01" in report and "5.0317" in report


@pytest.mark.parametrize(
    "extra, fragment",
    [
        (["--jitter-position", "-0.001"], "position_jitter"),
        (["--jitter-heading", "nan"], "heading_jitter"),
    ],
)
def test_reproduce_refuses_bad_jitter(tmp_path, capsys, extra, fragment):
    from mesc import cli

    out = tmp_path / "r"
    assert cli.main(["reproduce", "--experiment", "C1", "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_random_scenario_is_realized_before_the_jitter():
    from mesc import shipped

    sc = shipped("PEG_random")
    spec = EnsembleSpec(runs=2, position_jitter=1e-3)
    games = jittered(sc, spec)
    drawn = sc.realize()
    for g in games:
        assert g.random is None
        assert g.obstacles == drawn.obstacles
        for p, q in zip(g.pursuers, drawn.pursuers, strict=True):
            assert math.dist(p.position, q.position) < 0.01
