"""`mesc reproduce`: files, report, bad input, interrupted runs."""

from __future__ import annotations

import json

import pytest

from mesc import cli, report


def test_reproduce_experiment_a_writes_metrics_report_and_figures(tmp_path, capsys):
    out = tmp_path / "res"
    assert (
        cli.main(["reproduce", "--experiment", "A", "--model", "reduced", "--out", str(out)]) == 0
    )
    data = json.loads((out / "metrics.json").read_text())
    a = data["A"]
    for key in ("settling_time_x_s", "settling_time_y_s", "mse_x", "mse_y", "k_way", "model"):
        assert key in a
    assert a["model"] == "reduced"
    assert set(data["paper"]["A"]) >= {"settling_time_x_s", "settling_time_y_s", "mse_x", "mse_y"}
    text = (out / "report.md").read_text()
    assert "2.0696" in text and "fig05_path_vs_waypoint.png" in text
    for fig in ("fig05_path_vs_waypoint.png", "fig06_velocity_x.png", "fig07_velocity_y.png"):
        assert (out / fig).stat().st_size > 1000
    assert "experiment A" in capsys.readouterr().err  # progress indication
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_reproduce_all_has_every_game_key(tmp_path):
    out = tmp_path / "all"
    assert cli.main(["reproduce", "--out", str(out), "--quiet"]) == 0
    data = json.loads((out / "metrics.json").read_text())
    assert set(data) >= {"A", "B", "C1", "C2", "paper"}
    assert set(data["B"]) == {"standard", "modified", "ensemble", "equal_gains"}
    keys = {
        "min_pursuer_pursuer_m", "min_pursuer_pursuer_t_s", "min_pursuer_evader_m",
        "min_pursuer_evader_t_s", "min_pursuer_obstacle_m", "min_pursuer_obstacle_t_s",
        "final_pursuer_pursuer_m", "final_pursuer_evader_m", "duration_s",
    }  # fmt: skip
    for game in (data["B"]["standard"], data["B"]["modified"], data["C1"], data["C2"]):
        assert keys <= set(game)
    assert data["B"]["modified"]["min_pursuer_obstacle_m"] is None
    assert "analytic_pursuer_pursuer_m" in data["B"]["modified"]
    assert len(data["C1"]["final_pursuer_pursuer_m"]) == 3
    text = (out / "report.md").read_text()
    for number in ("2.071", "1.954", "2.425", "3.346", "5.032", "2.905", "30.77", "87.36", "42.4"):
        assert number in text
    for fig in ("fig08", "fig09", "fig10", "fig11", "fig12a", "fig12d", "fig13a", "fig13d"):
        assert fig in text
    # The output is replaced as a whole: a second run leaves one folder, no leftovers.
    assert cli.main(["reproduce", "--experiment", "A", "--out", str(out), "--quiet"]) == 0
    assert set(json.loads((out / "metrics.json").read_text())) >= {"A", "paper"}
    assert "C1" not in json.loads((out / "metrics.json").read_text())
    assert [p.name for p in tmp_path.iterdir()] == ["all"]


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["reproduce", "--experiment", "Z", "--out", "x"], "invalid choice: 'Z'"),
        (["reproduce", "--model", "exact", "--out", "x"], "invalid choice: 'exact'"),
        (["reproduce"], "--out"),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(argv, fragment, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert fragment in err
    assert len(err.strip().splitlines()) == 1
    assert "Traceback" not in err


def test_out_pointing_at_a_file_is_a_clean_error(tmp_path, capsys):
    f = tmp_path / "file.txt"
    f.write_text("x")
    assert cli.main(["reproduce", "--experiment", "A", "--out", str(f)]) == 2
    err = capsys.readouterr().err
    assert "must be a folder" in err and len(err.strip().splitlines()) == 1


def test_interrupted_run_leaves_nothing_behind(tmp_path, monkeypatch, capsys):
    def boom(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(report, "run_c", boom)
    out = tmp_path / "res"
    assert cli.main(["reproduce", "--experiment", "C1", "--out", str(out)]) == 130
    assert list(tmp_path.iterdir()) == []
    assert "interrupted" in capsys.readouterr().err


def test_failed_run_keeps_the_previous_output(tmp_path, monkeypatch):
    out = tmp_path / "res"
    assert cli.main(["reproduce", "--experiment", "A", "--out", str(out), "--quiet"]) == 0
    before = (out / "metrics.json").read_text()
    from mesc.errors import SimulationDivergedError

    def diverge(*args, **kwargs):
        raise SimulationDivergedError(0, "pursuer 1", 0.02)

    monkeypatch.setattr(report, "run_c", diverge)
    assert cli.main(["reproduce", "--experiment", "C1", "--out", str(out), "--quiet"]) == 2
    assert (out / "metrics.json").read_text() == before
    assert [p.name for p in tmp_path.iterdir()] == ["res"]
