"""Figures (mesc.plotting) and frames (mesc.envs.render) checked as what a reader sees:
limits that contain the robots, legend entries, reference lines, bands for many robots."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pytest

import mesc
from mesc import plotting as pl
from mesc.envs.render import auto_window, render_frame, robot_colors


def _short(name: str, duration: float, record_every: int = 4):
    sc = mesc.shipped(name)
    sim = sc.simulation.replace(duration=duration, record_every=record_every)
    return mesc.simulate(sc.replace(simulation=sim))


@pytest.fixture(scope="module")
def c1():
    return _short("C1", 40.0)


def _labels(fig) -> list[str]:
    out = []
    for leg in fig.legends:
        out += [t.get_text() for t in leg.get_texts()]
    for ax in fig.axes:
        if ax.get_legend() is not None:
            out += [t.get_text() for t in ax.get_legend().get_texts()]
    return out


def _contains(ax, pts) -> bool:
    x0, x1 = sorted(ax.get_xlim())
    y0, y1 = sorted(ax.get_ylim())
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    return bool(
        np.all((pts[:, 0] >= x0) & (pts[:, 0] <= x1) & (pts[:, 1] >= y0) & (pts[:, 1] <= y1))
    )


def test_trajectories_frame_every_robot_and_carry_a_complete_legend(c1):
    fig = pl.plot_trajectories(c1, title="C1")
    main = fig.axes[0]
    assert _contains(main, c1.state[0, :, :, :2].reshape(-1, 2))
    # framed on the robots: no more than 25 % margin beyond their extent on either axis
    pos = c1.state[0, :, :, :2].reshape(-1, 2)
    for lim, k in ((main.get_xlim(), 0), (main.get_ylim(), 1)):
        assert (lim[1] - lim[0]) < 1.25 * max(np.ptp(pos[:, k]), 4.0) * 1.2
    labels = _labels(fig)
    for want in ("pursuer 0", "pursuer 1", "pursuer 2", "evader 0", "start", "end (pursuer)"):
        assert want in labels
    assert "obstacle (radius 1 m)" in labels
    assert "safe distance δ_ik = 8 m" in labels and "detection r_obs = 7.55 m" in labels
    # C1's pursuers meet obstacles: a second, enlarged panel
    assert len(fig.axes) == 2 and "enlarged" in fig.axes[1].get_title()
    assert any("centre" in t.get_text() for t in fig.texts)  # the caption
    plt.close(fig)


def test_distance_figures_draw_desired_analytic_and_contact_lines(c1):
    fig = pl.plot_distances(c1, "pursuer_evader")
    labels = _labels(fig)
    assert "desired δ_it = 3 m" in labels
    assert any(lab.startswith("analytic equilibrium") for lab in labels)
    assert "contact 2 r_body = 0.6 m" in labels
    m, mt = c1.minima[0, 1], c1.minima_t[0, 1]
    assert f"closest: {m:.3f} m at {mt:.2f} s" in labels  # the engine's minimum, marked
    ax = fig.axes[0]
    top = max(np.nanmax(line.get_ydata()) for line in ax.get_lines())
    assert ax.get_ylim()[1] >= top
    assert any("centre to centre" in t.get_text() for t in fig.texts)
    plt.close(fig)


def test_nearest_obstacle_figure_keeps_every_curve_in_its_whole_run_panel(c1):
    fig = pl.plot_distances(c1, "nearest_obstacle")
    whole, enlarged = fig.axes[:2]
    curves = [ln.get_ydata() for ln in whole.get_lines() if len(ln.get_ydata()) > 2]
    assert curves and whole.get_ylim()[1] >= max(np.nanmax(c) for c in curves)
    assert enlarged.get_ylim()[1] < whole.get_ylim()[1]
    assert "contact: obstacle radius + r_body = 1.3 m" in _labels(fig)
    plt.close(fig)


def test_long_runs_get_a_transient_panel():
    res = _short("B_modified", 500.0, record_every=100)
    fig = pl.plot_distances(res, "pursuer_pursuer")
    assert fig.axes[0].get_xlim() == (0.0, 100.0)
    assert fig.axes[1].get_xlim()[1] == pytest.approx(res.t[-1])
    plt.close(fig)


def test_game_figures_of_a_game_and_of_the_autopilot_test(c1):
    figs = pl.game_figures(c1)
    assert set(figs) == {"trajectories", "pursuer_pursuer", "pursuer_evader", "nearest_obstacle"}
    for f in figs.values():
        plt.close(f)
    a = _short("A", 45.0, record_every=2)
    figs = pl.game_figures(a)
    assert set(figs) == {"path_vs_waypoint", "velocity_x", "velocity_y"}
    labels = _labels(figs["velocity_x"]) + _labels(figs["path_vs_waypoint"])
    assert not any("evader" in lab for lab in labels)
    assert "robot v_x" in labels and "0.985 x command (cruise)" in labels
    assert any("0.985" in t.get_text() for t in figs["velocity_x"].texts)
    # Fig. 5's legend sits outside the axes: inside, it covered part of the closed path
    path = figs["path_vs_waypoint"]
    assert path.axes[0].get_legend() is None and len(path.legends) == 1
    for f in figs.values():
        plt.close(f)


def _crowd(n_p: int, duration: float):
    side = int(np.ceil(np.sqrt(n_p)))
    ps = tuple(mesc.Pursuer((6.0 * (i % side), 6.0 * (i // side))) for i in range(n_p))
    sc = mesc.Scenario(
        pursuers=ps,
        evaders=(mesc.Evader((3.0 * side, -15.0), mesc.Schedule.constant((0.5, 0.0))),),
    )
    return sc.replace(simulation=sc.simulation.replace(duration=duration, record_every=10))


def test_many_pursuers_give_bands_not_one_line_per_pair():
    res = mesc.simulate(_crowd(20, 2.0))
    fig = pl.plot_distances(res, "pursuer_pursuer")
    labels = _labels(fig)
    assert {"median", "minimum", "min-max", "10-90 %"} <= set(labels)
    assert len(fig.axes[0].get_lines()) < 10  # not 190 pair lines
    # the minimum drawn is the minimum over all pairs
    d = pl.distance_curves(res, "pursuer_pursuer")
    pos = res.state[0, :: max(1, len(res.t) // len(d["t"])), :20, :2][: len(d["t"])]
    pair_min = np.min(
        np.linalg.norm(pos[:, :, None] - pos[:, None], axis=-1) + np.eye(20)[None] * 1e9,
        axis=(1, 2),
    )
    assert np.allclose(d["stats"]["min"], pair_min)
    plt.close(fig)
    fig = pl.plot_trajectories(res)
    assert len(fig.legends[0].get_texts()) < 10
    plt.close(fig)


def test_two_evaders_are_distinguishable():
    sc = mesc.load_scenario("examples/two_evaders.toml")
    res = mesc.simulate(sc.replace(simulation=sc.simulation.replace(duration=5.0)))
    fig = pl.plot_trajectories(res)
    ev = {
        ln.get_label(): ln for ln in fig.axes[0].get_lines() if ln.get_label().startswith("evader")
    }
    assert set(ev) == {"evader 0", "evader 1"}
    a, b = ev.values()
    assert a.get_color() != b.get_color() and a.get_linestyle() != b.get_linestyle()
    plt.close(fig)
    # each pursuer's distance is to the evader it chases; the engine's minimum to any evader
    fig = pl.plot_distances(res, "pursuer_evader")
    captions = [" ".join(t.get_text().split()) for t in fig.texts]  # wrapped lines joined
    assert any("the evader it chases, centre to centre" in c for c in captions)
    m, mt = res.minima[0, 1], res.minima_t[0, 1]
    assert f"closest: {m:.3f} m at {mt:.2f} s (any pair)" in _labels(fig)
    plt.close(fig)


def _own_peak_kb() -> str:
    """Code for a child process printing its own peak resident memory (kB).

    ``VmHWM`` of /proc/self/status, the high-water mark of this process's address space,
    which ``exec`` starts afresh; not ``getrusage().ru_maxrss``: Linux carries that over
    ``exec`` from the process that spawned the child, so a child of a pytest process that
    once held 2 GB reports 2 GB whatever it does itself.
    """
    return (
        "next(int(line.split()[1]) for line in open('/proc/self/status') "
        "if line.startswith('VmHWM:'))"
    )


def test_child_peak_memory_is_its_own_not_the_parents():
    # the measurement itself: a parent that touched 300 MB must not raise the child's peak
    if not Path("/proc/self/status").exists():
        pytest.skip("peak memory is read from /proc/self/status (Linux)")
    big = np.ones(300 * 2**20 // 8)
    code = f"print({_own_peak_kb()})"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    del big
    assert int(run.stdout) < 100 * 1024


def test_200_pursuer_game_with_figures_stays_under_1_gb(tmp_path):
    # issue #14: a 200-pursuer, 5 s game recorded at every sample, as `mesc run` writes it
    # (metrics, trajectory.nc, figures), in under 1 GB.  The peak of the run, not of
    # compiling the driver: compile it here first (the child loads it from the disk cache).
    if not Path("/proc/self/status").exists():
        pytest.skip("peak memory is read from /proc/self/status (Linux)")
    mesc.simulate(_crowd(200, 0.05))
    code = textwrap.dedent(
        f"""
        import json, sys
        sys.path.insert(0, "tests")
        import matplotlib; matplotlib.use("Agg")
        from mesc.runner import run_to_folder
        from test_plotting import _crowd
        sc = _crowd(200, 5.0)
        sc = sc.replace(simulation=sc.simulation.replace(record_every=1))
        metrics = run_to_folder(sc, sys.argv[1])
        print(json.dumps({{"peak_kb": {_own_peak_kb()}, "n_pursuers": len(sc.pursuers)}}))
        """
    )
    out = tmp_path / "crowd"
    run = subprocess.run(
        [sys.executable, "-c", code, str(out)], capture_output=True, text=True, check=True
    )
    info = json.loads(run.stdout.strip().splitlines()[-1])
    assert info["n_pursuers"] == 200
    ds = mesc.load_trajectory(out / "trajectory.nc")
    assert ds.sizes == {"time": 1001, "robot": 201}  # every sample of every robot kept
    assert {p.name for p in out.glob("*.png")} == {
        "trajectories.png",
        "pursuer_pursuer.png",
        "pursuer_evader.png",
    }
    assert info["peak_kb"] < 1024 * 1024, info


def test_distance_curves_memory_grows_linearly_with_the_pursuers():
    # each pursuer's nearest fellow, not a (T, P, P) matrix: 4x the pursuers take about 4-6x
    # the memory (measured 0.23 -> 1.3 MB), a pairwise matrix 16x (32 MB for 200 here)
    import tracemalloc

    peaks = {}
    for n in (50, 200):
        res = mesc.simulate(_crowd(n, 5.0))
        pl.distance_curves(res, "pursuer_pursuer")  # imports (scipy) outside the trace
        tracemalloc.start()
        for which in ("pursuer_pursuer", "pursuer_evader"):
            pl.distance_curves(res, which)
        peaks[n] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert peaks[200] < 8 * peaks[50], peaks
    assert peaks[200] < 20 * 101 * 201 * 8, peaks  # a few (T, R) arrays


# ---------------------------------------------------------------- frames and animation


def test_render_frame_draws_each_robot_where_it_is():
    pos = np.array([[0.0, 0.0], [5.0, 5.0], [-6.0, 2.0]])
    img = render_frame(pos, np.zeros(3), 2, window=(0.0, 0.0, 10.0), size=(400, 400), legend=False)
    assert img.shape == (400, 400, 3) and img.dtype == np.uint8
    cols = robot_colors(2, 1)
    for r, (x, y) in enumerate(pos):
        u, v = int(200 + x * 20), int(200 - y * 20)
        want = np.array([int(cols[r][i : i + 2], 16) for i in (1, 3, 5)])
        assert np.abs(img[v, u].astype(int) - want).max() <= 8, (r, img[v, u], want)


def test_animation_window_contains_every_robot_at_every_frame(c1):
    pos = c1.state[0, :, :, :2]
    frames = np.arange(0, len(c1.t), 25)
    win = pl._windows(pos, frames, 10, 10.0, 4.0)
    for (cx, cy, hw), k in zip(win, frames, strict=True):
        assert np.all(np.abs(pos[k] - [cx, cy]) <= hw)
    x0, y0, hw0 = auto_window(pos[0])
    assert np.all(np.abs(pos[0] - [x0, y0]) <= hw0)


def test_animate_game_writes_a_gif_with_one_frame_per_second(tmp_path):
    res = _short("C1", 6.0, record_every=20)
    path = pl.animate_game(res, tmp_path / "a.gif", seconds_per_frame=1.0, size=(200, 200))
    from PIL import Image

    assert Image.open(path).n_frames == 7
    frames = pl.animate_game(res, None, seconds_per_frame=2.0, size=(120, 100))
    assert len(frames) == 4 and frames[0].shape == (100, 120, 3)


def test_animate_game_writes_mp4_where_ffmpeg_is_installed(tmp_path):
    if pl.ffmpeg_path() is None:
        pytest.skip("no ffmpeg on the PATH: MP4 is optional, GIF is the default")
    res = _short("C1", 4.0, record_every=20)
    path = pl.animate_game(res, tmp_path / "a.mp4", seconds_per_frame=0.5, size=(201, 160))
    head = path.read_bytes()[:12]
    assert path.stat().st_size > 1000 and head[4:8] == b"ftyp"


def test_obstacle_labels_sit_under_their_disc_and_moving_ones_say_when(c1):
    fig = pl.plot_trajectories(c1, title="C1")
    zoom = fig.axes[1]
    tags = [a for a in zoom.texts if a.get_text().startswith("#")]
    assert tags
    for a in tags:  # centred under the disc, not beside it on a neighbour or a marker
        k = int(a.get_text()[1:])
        x, y = a.xy
        assert a.get_ha() == "center" and a.get_va() == "top"
        assert (x, y) == pytest.approx(
            (c1.batch.obs_pos[0, k, 0], c1.batch.obs_pos[0, k, 1] - c1.batch.obs_radius[0, k])
        )
    plt.close(fig)
    sc = mesc.load_scenario("examples/moving_obstacles.toml")
    res = mesc.simulate(sc.replace(simulation=sc.simulation.replace(duration=45.0)))
    fig = pl.plot_trajectories(res)
    labels = _labels(fig)
    assert any(lab.startswith("obstacle at t = 0 (radius") for lab in labels)
    assert "obstacle path" in labels
    ghosts = [a.get_text() for a in fig.axes[1].texts if a.get_text().endswith("closest approach")]
    assert ghosts and all(g.startswith("#") for g in ghosts)
    plt.close(fig)


def test_the_enlarged_panel_numbers_the_obstacles_its_title_counts(c1):
    import re

    fig = pl.plot_trajectories(c1, title="C1")
    zoom = fig.axes[1]
    m = re.fullmatch(
        r"enlarged: the (\d+) obstacles? a pursuer came within r_obs of \(([#\d, ]+)\)",
        zoom.get_title(),
    )
    assert m, zoom.get_title()
    tags = [a.get_text() for a in zoom.texts if re.fullmatch(r"#\d+", a.get_text())]
    assert int(m[1]) == len(tags) == len(m[2].split(", ")) and m[2].split(", ") == tags
    near, _ = pl._interacting_obstacles(c1, 0, slice(None))
    assert tags == [f"#{k}" for k in near]
    plt.close(fig)


def test_static_obstacles_of_a_failed_game_are_not_called_moving():
    """A game that blew up has no states after its failure; its static obstacles still
    stand where they were (they were taken for moving ones when recorded as NaN)."""
    sc = mesc.shipped("C1")
    sc = sc.replace(
        robot=sc.robot.replace(speed_limit=math.inf, turn_rate_limit=math.inf),
        simulation=sc.simulation.replace(duration=5.0),
    )
    res = mesc.simulate(sc, check=False)
    assert res.status[0] == 1
    fig = pl.plot_trajectories(res)
    labels = _labels(fig)
    assert any(lab.startswith("obstacle (radius") for lab in labels), labels
    assert not any(lab.startswith("obstacle at t = 0") for lab in labels)
    plt.close(fig)


def test_ensemble_band_figure_has_a_caption_and_labels_the_paper_minimum():
    from mesc.ensemble import EnsembleSpec, run_ensemble
    from mesc.ensemble_plots import plot_ensemble_bands
    from mesc.experiments import ExperimentSettings, scenario_c

    sc = scenario_c(1, ExperimentSettings(duration_c=8.0))
    ens = run_ensemble(sc, EnsembleSpec(runs=2), record_every=40)
    nominal = mesc.simulate(sc, record_every=40)
    paper = {"min_pursuer_pursuer_m": 2.071, "min_pursuer_pursuer_t_s": 30.77}
    fig = plot_ensemble_bands(nominal, ens, paper, title="x")
    captions = [" ".join(t.get_text().split()) for t in fig.texts]
    assert any("centre to centre" in c and "2 games" in c for c in captions)
    assert "paper's minimum: 2.071 m at 30.77 s" in _labels(fig)
    assert fig.axes[-1].get_xlabel() == "time (s)"
    plt.close(fig)
