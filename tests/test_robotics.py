"""MCAP export (mesc.robotics): read back with the mcap reader and ROS 2 decoder, as
Foxglove and ``ros2 bag play`` read it, never with mesc's own code."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mesc import cli, simulate
from mesc.robotics import write_mcap
from mesc.trajectory import load_trajectory, to_dataset

mcap_reader = pytest.importorskip("mcap.reader")
ros2_decoder = pytest.importorskip("mcap_ros2.decoder")


def _read(path):
    """Every message of the file: ``{topic: [(log_time_ns, decoded), ...]}`` and the
    schema names of the topics."""
    out: dict = {}
    schemas: dict = {}
    last = -1
    with open(path, "rb") as fh:
        reader = mcap_reader.make_reader(fh, decoder_factories=[ros2_decoder.DecoderFactory()])
        for schema, channel, msg, dec in reader.iter_decoded_messages(log_time_order=False):
            assert msg.log_time >= last, "messages are written in time order"
            last = msg.log_time
            out.setdefault(channel.topic, []).append((msg.log_time, dec))
            schemas[channel.topic] = schema.name
    return out, schemas


@pytest.fixture(scope="module")
def game(c1_short, tmp_path_factory):
    sc = c1_short(1.0)
    result = simulate(sc)
    ds = to_dataset(result, 0, sc)
    path = tmp_path_factory.mktemp("mcap") / "game.mcap"
    write_mcap(ds, path, block=64)  # several blocks
    return sc, ds, _read(path)


def test_poses_twists_commands_and_torques_read_back_as_recorded(game):
    sc, ds, (msgs, schemas) = game
    n_t = ds.sizes["time"]
    t_ns = np.round(ds["time"].values * 1e9).astype(np.int64)
    for i, name in enumerate(ds["robot"].values):
        f = str(name).replace(" ", "_")
        assert schemas[f"/{f}/pose"] == "geometry_msgs/msg/PoseStamped"
        pose = msgs[f"/{f}/pose"]
        assert [m[0] for m in pose] == t_ns.tolist()
        x = np.array([m[1].pose.position.x for m in pose])
        y = np.array([m[1].pose.position.y for m in pose])
        q = np.array([[m[1].pose.orientation.z, m[1].pose.orientation.w] for m in pose])
        assert {m[1].header.frame_id for m in pose} == {"map"}
        stamp = np.array([m[1].header.stamp.sec * 10**9 + m[1].header.stamp.nanosec for m in pose])
        np.testing.assert_array_equal(stamp, t_ns)
        np.testing.assert_allclose(x, ds["x"].values[:, i], rtol=0, atol=1e-6)
        np.testing.assert_allclose(y, ds["y"].values[:, i], rtol=0, atol=1e-6)
        yaw = 2 * np.arctan2(q[:, 0], q[:, 1])
        err = np.angle(np.exp(1j * (yaw - ds["theta"].values[:, i])))
        assert np.abs(err).max() < 1e-6
        tw = msgs[f"/{f}/twist"]
        assert {m[1].header.frame_id for m in tw} == {f}
        v = np.array([m[1].twist.linear.x for m in tw])
        w = np.array([m[1].twist.angular.z for m in tw])
        np.testing.assert_allclose(v, ds["v"].values[:, i], rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(w, ds["omega"].values[:, i], rtol=1e-6, atol=1e-9)
        # cmd_vel is the commanded velocity in the robot's frame: rotated back to the map
        cmd = msgs[f"/{f}/cmd_vel"]
        assert schemas[f"/{f}/cmd_vel"] == "geometry_msgs/msg/Twist"
        lx = np.array([m[1].linear.x for m in cmd])
        ly = np.array([m[1].linear.y for m in cmd])
        th = ds["theta"].values[:, i]
        np.testing.assert_allclose(
            lx * np.cos(th) - ly * np.sin(th), ds["command_vx"].values[:, i], atol=1e-9
        )
        np.testing.assert_allclose(
            lx * np.sin(th) + ly * np.cos(th), ds["command_vy"].values[:, i], atol=1e-9
        )
        js = msgs[f"/{f}/wheel_torque"]
        assert {tuple(m[1].name) for m in js} == {("wheel_right", "wheel_left")}
        eff = np.array([m[1].effort for m in js])
        np.testing.assert_allclose(eff[:, 0], ds["tau_r"].values[:, i], rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(eff[:, 1], ds["tau_l"].values[:, i], rtol=1e-6, atol=1e-9)
        assert len(js) == len(cmd) == len(tw) == n_t


def test_tf_tree_obstacles_ranges_and_metrics(game):
    sc, ds, (msgs, schemas) = game
    names = [str(n).replace(" ", "_") for n in ds["robot"].values]
    tf = msgs["/tf"]
    assert schemas["/tf"] == "tf2_msgs/msg/TFMessage"
    k = len(tf) // 2
    tr = tf[k][1].transforms
    assert [t.child_frame_id for t in tr] == names
    assert {t.header.frame_id for t in tr} == {"map"}
    np.testing.assert_allclose(
        [t.transform.translation.x for t in tr], ds["x"].values[k], atol=1e-9
    )
    # the obstacles: static in C1, once a second (t = 0 and 1 s of a 1 s game)
    obs = msgs["/obstacles"]
    assert [m[0] for m in obs] == [0, 10**9]
    marks = obs[0][1].markers
    assert len(marks) == ds.sizes["obstacle"]
    np.testing.assert_allclose([m.pose.position.x for m in marks], ds["obstacle_x"].values[0])
    np.testing.assert_allclose(
        [m.scale.x / 2 for m in marks], ds["obstacle_radius"].values, rtol=1e-12
    )
    assert {m.type for m in marks} == {3}  # CYLINDER
    ranges = msgs["/sensing_ranges"][0][1].markers
    want = {("d_range", sc.controller.d_range), ("r_obs", sc.controller.r_obs)}
    assert {(m.ns, m.scale.x / 2) for m in ranges} == want
    assert {m.header.frame_id for m in ranges} == {"pursuer_0", "pursuer_1", "pursuer_2"}
    assert all(m.frame_locked for m in ranges)
    # the metrics, against the trajectory
    d = np.array([m[1].data for m in msgs["/metrics/pursuer_0/distance_to_target_m"]])
    e = names.index("evader_0")
    want_d = np.hypot(
        ds["x"].values[:, e] - ds["x"].values[:, 0], ds["y"].values[:, e] - ds["y"].values[:, 0]
    )
    np.testing.assert_allclose(d, want_d, rtol=1e-12)
    pp = np.array([m[1].data for m in msgs["/metrics/min_pursuer_pursuer_m"]])
    x, y = ds["x"].values[:, :3], ds["y"].values[:, :3]
    pairs = [np.hypot(x[:, a] - x[:, b], y[:, a] - y[:, b]) for a, b in ((0, 1), (0, 2), (1, 2))]
    np.testing.assert_allclose(pp, np.min(pairs, axis=0), rtol=1e-12)
    clear = np.array([m[1].data for m in msgs["/metrics/min_obstacle_clearance_m"]])
    ox, oy, r = ds["obstacle_x"].values, ds["obstacle_y"].values, ds["obstacle_radius"].values
    gaps = np.hypot(x[:, :, None] - ox[:, None, :], y[:, :, None] - oy[:, None, :]) - r
    np.testing.assert_allclose(clear, gaps.min(axis=(1, 2)), rtol=1e-12, atol=1e-12)


def test_a_failed_game_is_written_to_its_last_finite_sample(game, tmp_path):
    _, ds, _ = game
    bad = ds.copy(deep=True)
    bad["x"].values[-7:, 1] = np.nan
    path = write_mcap(bad, tmp_path / "bad.mcap")
    msgs, _ = _read(path)
    assert len(msgs["/pursuer_0/pose"]) == ds.sizes["time"] - 7
    assert all(math.isfinite(m[1].pose.position.x) for m in msgs["/pursuer_1/pose"])


def test_mesc_run_mcap_and_export(c1_short, tmp_path, capsys):
    out = tmp_path / "c1"
    args = ["--set", "simulation.duration=0.5", "--quiet"]
    assert cli.main(["run", "C1", "--out", str(out), "--mcap", *args]) == 0
    msgs, _ = _read(out / "trajectory.mcap")
    ds = load_trajectory(out / "trajectory.nc")
    assert len(msgs["/evader_0/pose"]) == ds.sizes["time"]
    # mesc export of the same folder gives the same messages; a rerun into the folder
    # that holds it is not refused (the file is mesc's)
    other = tmp_path / "again.mcap"
    assert cli.main(["export", str(out), "--out", str(other)]) == 0
    again, _ = _read(other)
    assert again.keys() == msgs.keys()
    assert [m[1].pose.position.x for m in again["/pursuer_2/pose"]] == [
        m[1].pose.position.x for m in msgs["/pursuer_2/pose"]
    ]
    (out / "trajectory.mcap").unlink()
    assert cli.main(["export", str(out)]) == 0
    assert cli.main(["run", "C1", "--out", str(out), *args]) == 0
    assert not (out / "trajectory.mcap").exists()


def test_export_never_replaces_a_users_file_and_names_what_is_missing(tmp_path, capsys):
    mine = tmp_path / "mine.mcap"
    mine.write_text("precious")
    (tmp_path / "run").mkdir()
    assert cli.main(["export", str(tmp_path / "run"), "--out", str(mine)]) == 2
    err = capsys.readouterr().err
    assert "no trajectory file" in err and len(err.strip().splitlines()) == 1
    assert mine.read_text() == "precious"
    out = tmp_path / "c1"
    assert (
        cli.main(["run", "C1", "--out", str(out), "--quiet", "--set", "simulation.duration=0.1"])
        == 0
    )
    capsys.readouterr()
    assert cli.main(["export", str(out), "--out", str(mine)]) == 2
    err = capsys.readouterr().err
    assert "mine.mcap" in err and "mesc did not write it" in err
    assert mine.read_text() == "precious"
    assert not list(tmp_path.glob(".mine.mcap.tmp-*"))


def test_run_mcap_needs_a_recorded_trajectory(tmp_path, capsys):
    out = tmp_path / "c1"
    code = cli.main(
        ["run", "C1", "--out", str(out), "--mcap", "--set", "simulation.record_every=0"]
    )
    assert code == 2
    assert "--mcap writes" in capsys.readouterr().err
    assert not out.exists()


def test_the_foxglove_layout_names_topics_the_export_writes(game):
    import json
    import re
    from pathlib import Path

    _, _, (msgs, _) = game
    layout = json.loads((Path(__file__).parents[1] / "docs" / "foxglove_layout.json").read_text())
    named = set()
    for panel in layout["configById"].values():
        named |= set(panel.get("topics", {}))
        named |= {re.match(r"(/[^.]+)", p["value"]).group(1) for p in panel.get("paths", [])}
    assert named and named <= set(msgs)
