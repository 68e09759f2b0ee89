"""`mesc reproduce`: files, report, bad input, interrupted runs."""

from __future__ import annotations

import json

import pytest

import mesc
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


# --- issue 13: never lose a user's files -------------------------------------------------


def _short_c1(path, duration=1.0):
    sc = mesc.shipped("C1")
    mesc.dump_scenario(sc.replace(simulation=sc.simulation.replace(duration=duration)), path)
    return path


def test_existing_folder_of_the_user_is_never_replaced(tmp_path, monkeypatch, capsys):
    d = tmp_path / "d"
    d.mkdir()
    (d / "thesis.txt").write_text("x")
    _short_c1(d / "my.toml")
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", "d/my.toml", "--out", "d", "--quiet"]) == 2
    assert "holds the scenario file" in capsys.readouterr().err
    assert cli.main(["run", "d/my.toml", "--out", "d", "--quiet", "--force"]) == 2
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.md").write_text("y")
    assert cli.main(["run", "d/my.toml", "--out", "other", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "not written by mesc" in err and "--force" in err
    assert (other / "notes.md").read_text() == "y"
    assert (d / "thesis.txt").read_text() == "x" and (d / "my.toml").exists()
    assert cli.main(["reproduce", "--experiment", "A", "--out", "other", "--quiet"]) == 2
    assert (other / "notes.md").read_text() == "y"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d", "other"]
    # --force replaces a folder that is not the scenario's
    assert cli.main(["run", "d/my.toml", "--out", "other", "--quiet", "--force"]) == 0
    assert not (other / "notes.md").exists() and (other / ".mesc-output").exists()


def test_a_folder_mesc_wrote_is_replaced_and_an_empty_one_used(tmp_path, capsys):
    scen = _short_c1(tmp_path / "s.toml")
    out = tmp_path / "o"
    out.mkdir()  # empty: nothing to lose
    assert cli.main(["run", str(scen), "--out", str(out), "--quiet"]) == 0
    assert (out / ".mesc-output").exists()
    first = (out / "metrics.json").stat().st_mtime_ns
    assert cli.main(["run", str(scen), "--out", str(out), "--quiet"]) == 0
    assert (out / "metrics.json").stat().st_mtime_ns >= first
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o", "s.toml"]


def test_output_folders_have_normal_permissions(tmp_path):
    import os
    import stat

    old = os.umask(0o022)
    try:
        scen = _short_c1(tmp_path / "s.toml")
        assert cli.main(["run", str(scen), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "o").stat().st_mode) == 0o755
    assert stat.S_IMODE((tmp_path / "o" / "metrics.json").stat().st_mode) == 0o644


def test_out_is_checked_before_the_simulation(tmp_path, monkeypatch, capsys):
    from mesc import runner

    def never(*a, **k):
        raise AssertionError("simulated although --out is refused")

    monkeypatch.setattr(runner, "simulate", never)
    monkeypatch.chdir(tmp_path)
    for out in (".", "..", "", str(tmp_path)):
        assert cli.main(["run", "C1", "--out", out, "--quiet"]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 4


def test_a_stale_temporary_folder_of_a_dead_process_is_removed(tmp_path):
    stale = tmp_path / ".o.tmp-999999999-abcd"  # no such pid
    stale.mkdir()
    (stale / "trajectory.nc").write_bytes(b"x" * 100)
    scen = _short_c1(tmp_path / "s.toml")
    assert cli.main(["run", str(scen), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o", "s.toml"]


def test_file_system_failure_is_one_line_and_leaves_nothing(tmp_path, monkeypatch, capsys):
    import errno

    from mesc import runner

    def full(ds, path, prov=None, **kw):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(runner, "save_dataset", full)
    scen = _short_c1(tmp_path / "s.toml")
    assert cli.main(["run", str(scen), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "No space left on device" in err and "trajectory.nc" in err
    assert len(err.strip().splitlines()) == 1
    assert [p.name for p in tmp_path.iterdir()] == ["s.toml"]


def test_internal_error_is_exit_1_one_line_and_debug_shows_it(tmp_path, monkeypatch, capsys):
    from mesc import runner

    def bug(*a, **k):
        raise TypeError("unsupported operand")

    monkeypatch.setattr(runner, "simulate", bug)
    scen = _short_c1(tmp_path / "s.toml")
    assert cli.main(["run", str(scen), "--out", str(tmp_path / "o"), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("mesc: error: internal error: TypeError: unsupported operand")
    assert len(err.strip().splitlines()) == 1 and "--debug" in err
    with pytest.raises(TypeError):
        cli.main(["run", str(scen), "--out", str(tmp_path / "o"), "--quiet", "--debug"])
    with pytest.raises(TypeError):
        cli.main(["--debug", "run", str(scen), "--out", str(tmp_path / "o"), "--quiet"])
    assert [p.name for p in tmp_path.iterdir()] == ["s.toml"]


def test_bare_mesc_prints_usage(capsys):
    assert cli.main([]) == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: mesc") and "reproduce" in err and "sweep" in err


def test_python_dash_m_mesc_works():
    import subprocess
    import sys

    proc = subprocess.run(
        [sys.executable, "-m", "mesc", "--version"], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0 and proc.stdout.strip() == f"mesc {mesc.__version__}"


def test_set_changes_any_field_and_validate_shows_it(tmp_path, capsys):
    argv = [
        "validate", "C1", "--show", "--set", "simulation.duration=20", "--set", "name=mine",
        "--set", "pursuers[1].position=[2, 3]", "--set", "controller.kind=esc",
        "--set", "obstacles[0].radius=1.5", "--set", "robot.mass=70",
    ]  # fmt: skip
    assert cli.main(argv) == 0
    sc = mesc.loads(capsys.readouterr().out)
    assert sc.simulation.duration == 20.0 and sc.name == "mine"
    assert sc.pursuers[1].position == (2.0, 3.0) and sc.controller.kind == "standard"
    assert sc.obstacles[0].radius == 1.5 and sc.robot.mass == 70.0
    assert cli.main(["validate", "C1", "--set", "simulation.model=reduced"]) == 0
    assert "model reduced" in capsys.readouterr().out
    assert cli.main(["validate", "C1", "--set", "controler.k_at=1"]) == 2
    assert "did you mean `controller`" in capsys.readouterr().err


def test_a_line_for_each_piece_compiled_and_none_when_cached(tmp_path, monkeypatch, capsys):
    """The compile reporter (mesc._jit): one line with the piece and its time when it is
    really compiled, nothing when it is loaded from the cache (another dispatcher of the
    same code, as a second process or checkout would make), nothing under --quiet."""
    from mesc import _jit

    scen = _short_c1(tmp_path / "s.toml")
    monkeypatch.setattr(_jit.REPORTER, "enabled", True)
    assert cli.main(["run", str(scen), "--out", str(tmp_path / "a"), "--quiet"]) == 0
    assert not _jit.REPORTER.enabled
    monkeypatch.setattr(_jit.REPORTER, "enabled", True)
    monkeypatch.setattr(_jit, "CACHE_DIR", tmp_path / "cache")
    capsys.readouterr()

    def piece(x):
        return 2.0 * x + 1.0

    first = _jit.jit(piece)
    assert first(1.0) == 3.0
    err = capsys.readouterr().err
    assert err.count("mesc: compiled piece in ") == 1, err
    assert first(2.0) == 5.0  # compiled already
    again = _jit.jit(piece)  # the same code: its cache entry
    assert again(1.0) == 3.0
    assert "compiled" not in capsys.readouterr().err

    def other(x):
        return 3.0 * x

    _jit.compile_messages(False)
    assert _jit.jit(other)(1.0) == 3.0
    assert capsys.readouterr().err == ""


def test_an_error_while_cleaning_up_after_ctrl_c_is_the_interruption(tmp_path, monkeypatch, capsys):
    from mesc import plotting

    def animate(*a, **k):
        try:
            raise KeyboardInterrupt
        finally:  # as matplotlib's writer does when its frame list is still empty
            [][0]

    monkeypatch.setattr(plotting, "animate_game", animate)
    scen = _short_c1(tmp_path / "s.toml")
    argv = ["run", str(scen), "--out", str(tmp_path / "o"), "--quiet", "--animate"]
    assert cli.main(argv) == 130
    err = capsys.readouterr().err.strip()
    assert err.startswith("mesc: interrupted (SIGINT); nothing was written")
    assert [p.name for p in tmp_path.iterdir()] == ["s.toml"]


def test_a_failed_run_removes_the_parents_it_created(tmp_path, capsys):
    sc = mesc.shipped("C1")
    wild = sc.replace(
        robot=sc.robot.replace(speed_limit=float("inf"), turn_rate_limit=float("inf"))
    )
    mesc.dump_scenario(wild, tmp_path / "wild.toml")
    argv = ["run", str(tmp_path / "wild.toml"), "--out", str(tmp_path / "a" / "b" / "c")]
    assert cli.main([*argv, "--quiet"]) == 2  # a numerical blow-up at t = 0.010 s
    assert "blow-up" in capsys.readouterr().err
    assert [p.name for p in tmp_path.iterdir()] == ["wild.toml"]


def test_a_folder_mesc_wrote_is_not_replaced_once_it_holds_a_users_file(tmp_path, capsys):
    """The marker lists the files mesc wrote; a file added since (the user's notes) keeps
    the folder from being replaced (--force replaces it), and the replay ``mesc replay``
    writes into the folder does not count as the user's."""
    scen = _short_c1(tmp_path / "s.toml")
    out = tmp_path / "o"
    assert cli.main(["run", str(scen), "--out", str(out), "--quiet"]) == 0
    listed = (out / ".mesc-output").read_text().split("files:\n", 1)[1].split()
    assert sorted(listed) == sorted(p.name for p in out.iterdir() if p.name != ".mesc-output")
    assert cli.main(["replay", str(out)]) == 0  # out/replay.html, mesc's own
    assert cli.main(["run", str(scen), "--out", str(out), "--quiet"]) == 0
    (out / "notes.txt").write_text("mine")
    assert cli.main(["run", str(scen), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "holds files mesc did not write (notes.txt)" in err and "--force" in err
    assert (out / "notes.txt").read_text() == "mine"
    (out / "notes.txt").unlink()
    (out / "figs").mkdir()
    (out / "figs" / "mine.png").write_bytes(b"x")
    assert cli.main(["run", str(scen), "--out", str(out), "--quiet"]) == 2
    assert "figs/mine.png" in capsys.readouterr().err
    assert cli.main(["run", str(scen), "--out", str(out), "--quiet", "--force"]) == 0
    assert not (out / "figs").exists()


def test_replay_never_replaces_a_file_it_did_not_write(tmp_path, capsys):
    scen = _short_c1(tmp_path / "s.toml")
    run = tmp_path / "r"
    assert cli.main(["run", str(scen), "--out", str(run), "--quiet"]) == 0
    user = tmp_path / "a.txt"
    user.write_text("precious")
    for target, what in (
        (user, "is not a replay mesc wrote"),
        (scen, "is not a replay mesc wrote"),
        (run / "trajectory.nc", "is the trajectory being replayed"),
        (run, "is a folder"),
    ):
        before = target.read_bytes() if target.is_file() else None
        assert cli.main(["replay", str(run), "--out", str(target)]) == 2
        err = capsys.readouterr().err
        assert what in err and len(err.strip().splitlines()) == 1
        if before is not None:
            assert target.read_bytes() == before
    page = tmp_path / "page.html"
    assert cli.main(["replay", str(run), "--out", str(page)]) == 0
    assert cli.main(["replay", str(run), "--out", str(page)]) == 0  # its own: replaced
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "page.html", "r", "s.toml"]


def test_record_every_0_writes_the_metrics_only_and_refuses_figures_before_running(
    tmp_path, capsys
):
    scen = _short_c1(tmp_path / "s.toml")
    out = tmp_path / "o"
    args = ["run", str(scen), "--out", str(out), "--set", "simulation.record_every=0"]
    assert cli.main([*args, "--html"]) == 2
    assert "record_every` = 0 records no trajectory, which --html draws" in capsys.readouterr().err
    assert not out.exists()
    assert cli.main(args) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        ".mesc-output",
        "metrics.json",
        "scenario.toml",
    ]
    assert json.loads((out / "metrics.json").read_text())["collision"] is False


def test_an_unbounded_range_is_drawn_without_a_circle(tmp_path):
    """``d_range = inf`` and ``r_obs = inf`` (every robot and obstacle seen): the figures
    and the replay page are written (JSON has no infinity)."""
    scen = _short_c1(tmp_path / "s.toml")
    out = tmp_path / "o"
    argv = ["run", str(scen), "--out", str(out), "--quiet", "--html"]
    argv += ["--set", "controller.d_range=inf", "--set", "controller.r_obs=inf"]
    assert cli.main(argv) == 0
    page = (out / "replay.html").read_text()
    assert '"d_range":null' in page and '"r_obs":null' in page
