"""Robot names and roles in trajectory.nc, the figures and the replay: an autopilot test's
robot is no evader (issue #14), a game keeps its pursuers and evaders."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pytest

import mesc
from mesc import cli
from mesc.replay import replay_data
from mesc.runner import describe
from mesc.trajectory import to_dataset


@pytest.fixture(scope="module")
def a_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("a") / "out"
    argv = ["run", "A", "--out", str(out), "--set", "simulation.duration=25", "--quiet"]
    assert cli.main(argv + ["--html"]) == 0
    return out


def test_mesc_run_a_names_its_robot_robot_everywhere(a_run):
    ds = mesc.load_trajectory(a_run / "trajectory.nc")
    assert list(ds["robot"].values) == ["robot"]
    assert list(ds["role"].values) == ["robot"]
    assert ds.attrs["kind"] == "autopilot"
    # nobody chases anybody in an autopilot test: no `target` variable of -1s
    assert "target" not in ds
    assert "evader" not in json.dumps(ds.attrs["metrics_json"])
    assert "evader" not in (a_run / "metrics.json").read_text()
    # the figures' legends and captions
    a = mesc.simulate(mesc.load_scenario(a_run / "scenario.toml"))
    from mesc import plotting as pl

    for name, fig in pl.game_figures(a).items():
        texts = [t.get_text() for t in fig.texts]
        for ax in fig.axes:
            if ax.get_legend() is not None:
                texts += [t.get_text() for t in ax.get_legend().get_texts()]
        assert texts and not any("evader" in t for t in texts), name
        assert any("robot" in t for t in texts), name
        plt.close(fig)
    # the replay embedded in replay.html
    page = (a_run / "replay.html").read_text()
    assert '"names":["robot"]' in page and "evader 0" not in page


def test_describe_says_robot_for_an_autopilot_test():
    line = describe(mesc.shipped("A"))
    assert "1 robot(s) following velocity schedules" in line and "evader" not in line
    assert "pursuer" not in line and "controller" not in line


def test_several_robots_of_an_autopilot_test_are_numbered():
    sc = mesc.shipped("A")
    two = sc.replace(
        evaders=(sc.evaders[0], mesc.Evader((5.0, 5.0), mesc.Schedule.constant((0.0, 1.0))))
    )
    assert two.robot_names == ["robot 0", "robot 1"]
    res = mesc.simulate(two.replace(simulation=two.simulation.replace(duration=1.0)))
    ds = to_dataset(res, 0, two)
    assert list(ds["robot"].values) == ["robot 0", "robot 1"]
    assert list(ds["role"].values) == ["robot", "robot"]


def test_a_game_keeps_pursuers_evaders_and_their_targets():
    sc = mesc.load_scenario(Path(__file__).parents[1] / "examples" / "two_evaders.toml")
    res = mesc.simulate(sc.replace(simulation=sc.simulation.replace(duration=1.0)))
    ds = to_dataset(res, 0, res.scenario(0))
    n_p = len(sc.pursuers)
    assert list(ds["robot"].values) == [f"pursuer {i}" for i in range(n_p)] + [
        "evader 0",
        "evader 1",
    ]
    assert list(ds["role"].values) == ["pursuer"] * n_p + ["evader"] * 2
    assert ds.attrs["kind"] == "game"
    assert (ds["target"].values[:, :n_p] == res.group[0]).all()
    assert (ds["target"].values[:, n_p:] == -1).all()
    data = replay_data(ds)
    assert data["n_p"] == n_p and data["names"][-1] == "evader 1"
