"""The HTML replay (mesc.replay): a self-contained page, opened in headless Chromium.

The browser test needs Chromium (``apt-get install -y chromium``) and Playwright (the dev
extras); it is skipped, saying which is missing, where they are not installed.
"""

from __future__ import annotations

import os
import re
import shutil

import numpy as np
import pytest

import mesc
from mesc import cli
from mesc.replay import replay_data, write_replay


def _chromium() -> str | None:
    for name in (os.environ.get("MESC_CHROMIUM"), "chromium", "chromium-browser", "google-chrome"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    sc = mesc.shipped("C1")
    path = tmp_path_factory.mktemp("replay") / "c1.toml"
    mesc.dump_scenario(
        sc.replace(simulation=sc.simulation.replace(duration=30.0, record_every=4)), path
    )
    out = path.parent / "out"
    assert cli.main(["run", str(path), "--out", str(out), "--html", "--quiet"]) == 0
    return out


def test_page_is_one_offline_file(run_dir):
    html = (run_dir / "replay.html").read_text()
    assert "<script src" not in html and "<link" not in html
    assert not re.search(r"(src|href)=[\"']?(https?:)?//", html)
    assert "window.mescReplay" in html


def test_replay_subcommand_writes_the_same_page(run_dir, tmp_path, capsys):
    out = tmp_path / "again.html"
    assert cli.main(["replay", str(run_dir), "--out", str(out)]) == 0
    assert out.read_text() == (run_dir / "replay.html").read_text()
    assert cli.main(["replay", str(tmp_path)]) == 2  # no trajectory there
    assert "trajectory" in capsys.readouterr().err


def test_embedded_positions_are_those_of_the_trajectory_file(run_dir):
    ds = mesc.load_trajectory(run_dir / "trajectory.nc")
    data = replay_data(ds, max_frames=500)
    idx = np.array(data["index"])
    assert len(idx) <= 501 and idx[0] == 0 and idx[-1] == ds.sizes["time"] - 1
    assert np.allclose(np.array(data["x"]), ds["x"].values[idx], atol=1e-4)
    assert np.allclose(np.array(data["y"]), ds["y"].values[idx], atol=1e-4)
    assert set(data["curves"]) == {"pursuer_pursuer", "pursuer_evader", "nearest_obstacle"}
    assert data["params"]["d_range"] == 7.2 and data["params"]["r_obs"] == 7.55
    # the team window holds every robot at every frame
    win = np.array(data["win"])
    pos = np.stack([data["x"], data["y"]], axis=-1)
    assert np.all(np.abs(pos - win[:, None, :2]) <= win[:, None, 2:] + 1e-3)


def test_browser_plays_the_game_as_recorded(run_dir):
    exe = _chromium()
    if exe is None:
        pytest.skip("no Chromium found: install it with `sudo apt-get install -y chromium`")
    sync_api = pytest.importorskip(
        "playwright.sync_api", reason="Playwright missing: pip install -e '.[dev]'"
    )
    ds = mesc.load_trajectory(run_dir / "trajectory.nc")
    x, y = ds["x"].values, ds["y"].values
    errors = []
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=exe, args=["--no-sandbox"])
        try:
            page = browser.new_page(viewport={"width": 1200, "height": 900})
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto((run_dir / "replay.html").as_uri())
            page.wait_for_function("window.mescReplay !== undefined")
            n = page.evaluate("mescReplay.n")
            index = page.evaluate("mescReplay.index")
            assert n == len(index) > 10
            box = page.locator("#world").bounding_box()
            for k in (0, n // 3, n - 1):
                page.evaluate(f"mescReplay.seek({k})")
                drawn = page.evaluate("mescReplay.drawn()")
                assert drawn["k"] == k
                world = np.array(drawn["world"])
                want = np.stack([x[index[k]], y[index[k]]], axis=-1)
                assert np.allclose(world, want, atol=1e-3)
                # each robot is painted in its colour at the pixel where it is said to be
                for r, (u, v) in enumerate(drawn["pixels"]):
                    rgb = page.evaluate(
                        f"Array.from(document.getElementById('world').getContext('2d')"
                        f".getImageData({int(u)}, {int(v)}, 1, 1).data)"
                    )
                    assert rgb[:3] != [255, 255, 255], (k, r)
                    assert 0 <= u <= box["width"] and 0 <= v <= box["height"]
            # the cursor of the charts and the scrub bar follow the time
            assert page.evaluate("+document.getElementById('scrub').value") == n - 1
            # hovering a robot names it and gives distances
            page.evaluate("mescReplay.seek(0)")
            u, v = page.evaluate("mescReplay.drawn()")["pixels"][0]
            page.mouse.move(box["x"] + u, box["y"] + v)
            tip = page.locator("#tip").inner_text()
            assert "pursuer 0 (index 0" in tip and "to evader 0" in tip and " m" in tip
            # toggles and playback
            page.click("#sensing")
            page.click("#safety")
            page.select_option("#view", "world")
            page.click("#play")
            page.wait_for_function("mescReplay.frame() > 3")
            page.click("#play")
            assert not page.evaluate("mescReplay.playing()")
            page.locator("#chart-pursuer_evader").click(position={"x": 300, "y": 60})
            assert page.evaluate("mescReplay.frame()") > 0
        finally:
            browser.close()
    assert errors == []


def test_write_replay_needs_a_trajectory(tmp_path):
    with pytest.raises(mesc.MescError, match="trajectory"):
        write_replay(tmp_path)


def test_the_robot_of_experiment_a_is_no_evader():
    from mesc.trajectory import to_dataset

    sc = mesc.shipped("A")
    res = mesc.simulate(sc.replace(simulation=sc.simulation.replace(duration=5.0)))
    data = replay_data(to_dataset(res, 0, res.batch.scenarios[0]))
    assert data["names"] == ["robot"] and data["n_p"] == 0
