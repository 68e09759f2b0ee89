"""`mesc run`: outputs, identity with `mesc reproduce`, trajectory file, interrupted runs."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

import mesc
from mesc import cli, runner
from mesc.experiments import run_c


@pytest.fixture(scope="module")
def c1_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "c1"
    assert cli.main(["run", "C1", "--out", str(out), "--quiet"]) == 0
    return out


def test_run_writes_metrics_trajectory_scenario_and_figures(c1_run):
    names = {p.name for p in c1_run.iterdir()}
    assert {
        "metrics.json",
        "trajectory.nc",
        "scenario.toml",
        "trajectories.png",
        "pursuer_evader.png",
        "pursuer_pursuer.png",
        "nearest_obstacle.png",
    } <= names


def test_run_and_reproduce_give_identical_numbers(c1_run):
    ours = json.loads((c1_run / "metrics.json").read_text())
    reproduced, _ = run_c(1)
    assert json.loads(json.dumps(reproduced)) == ours


def test_trajectory_opens_with_xarray_in_two_lines(c1_run, monkeypatch):
    monkeypatch.chdir(c1_run.parent)
    import xarray as xr

    df = xr.open_dataset("c1/trajectory.nc")[["x", "y", "vx", "vy"]].to_dataframe()
    assert len(df) == 40001 * 4
    # CF's layout (mesc.trajectory): time from the start of the game as dates from
    # 1970-01-01, the robot's index, its name beside
    first = df.loc[(np.datetime64("1970-01-01T00:00:00"), 1)]
    assert first["x"] == 18.0 and first["robot_name"] == "pursuer 1"
    ds = mesc.load_trajectory(c1_run / "trajectory.nc")
    assert ds["x"].attrs["units"] == "m" and ds["tau_r"].attrs["units"] == "N m"
    assert list(ds["robot"].values) == ["pursuer 0", "pursuer 1", "pursuer 2", "evader 0"]
    assert mesc.loads(ds.attrs["scenario_toml"]) == mesc.shipped("C1")
    metrics = json.loads(ds.attrs["metrics_json"])
    assert metrics["min_pursuer_pursuer_m"] == pytest.approx(
        json.loads((c1_run / "metrics.json").read_text())["min_pursuer_pursuer_m"]
    )
    # waypoint of eq. (19): robot position + k_way T command
    wp = ds["x"] + 197.0 * 0.005 * ds["command_vx"]
    assert np.allclose(wp, ds["waypoint_x"], atol=1e-12)


def test_run_scenario_toml_repeats_the_game_exactly(tmp_path):
    sc = mesc.shipped("PEG_random")
    sc = sc.replace(simulation=sc.simulation.replace(duration=3.0))
    path = tmp_path / "g.toml"
    mesc.dump_scenario(sc, path)
    assert (
        cli.main(["run", str(path), "--out", str(tmp_path / "a"), "--seed", "11", "--quiet"]) == 0
    )
    again = tmp_path / "a" / "scenario.toml"
    assert cli.main(["run", str(again), "--out", str(tmp_path / "b"), "--quiet"]) == 0
    ta = mesc.load_trajectory(tmp_path / "a" / "trajectory.nc")
    tb = mesc.load_trajectory(tmp_path / "b" / "trajectory.nc")
    assert np.array_equal(ta["x"].values, tb["x"].values)
    assert mesc.load_scenario(again) == sc.realize(11)


def test_library_api_mirrors_the_cli():
    sc = mesc.shipped("C2")
    res = mesc.simulate(sc.replace(simulation=sc.simulation.replace(duration=2.0)))
    m = mesc.game_metrics(res)
    assert set(m) >= {"min_pursuer_pursuer_m", "final_pursuer_evader_m", "collision"}
    from mesc.plotting import game_figures
    from mesc.trajectory import to_pandas

    df = to_pandas(res)
    assert list(df.index.names) == ["time", "robot"] and "tau_l" in df
    figs = game_figures(res)
    assert set(figs) == {"trajectories", "pursuer_pursuer", "pursuer_evader", "nearest_obstacle"}
    import matplotlib.pyplot as plt

    for f in figs.values():
        plt.close(f)


def test_animation_gif(tmp_path):
    from mesc.plotting import animate_game

    sc = mesc.shipped("C1")
    res = mesc.simulate(sc.replace(simulation=sc.simulation.replace(duration=6.0, record_every=20)))
    path = animate_game(res, tmp_path / "a.gif", seconds_per_frame=1.0)
    from PIL import Image

    im = Image.open(path)
    assert im.n_frames == 7


def test_animate_flag(tmp_path):
    sc = mesc.shipped("C1")
    path = tmp_path / "s.toml"
    mesc.dump_scenario(sc.replace(simulation=sc.simulation.replace(duration=3.0)), path)
    assert cli.main(["run", str(path), "--out", str(tmp_path / "o"), "--animate", "--quiet"]) == 0
    movie = "animation.mp4" if shutil.which("ffmpeg") else "animation.gif"
    assert (tmp_path / "o" / movie).stat().st_size > 1000


def test_interrupted_run_leaves_no_folder(tmp_path, monkeypatch, capsys):
    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(runner, "save_dataset", boom)
    assert cli.main(["run", "C1", "--out", str(tmp_path / "x"), "--quiet"]) == 130
    assert list(tmp_path.iterdir()) == []


def test_blow_up_is_an_error_naming_robot_and_time(tmp_path, capsys):
    sc = mesc.shipped("C1")
    path = tmp_path / "wild.toml"
    mesc.dump_scenario(
        sc.replace(robot=sc.robot.replace(speed_limit=float("inf"), turn_rate_limit=float("inf"))),
        path,
    )
    assert cli.main(["run", str(path), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "pursuer 2" in err and "t = 0.010 s" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()
