"""Sweeps: chunking/worker independence, resume after a kill, Dask identity, summaries."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import mesc
from mesc import cli
from mesc.summary import summarize_table, wilson_interval
from mesc.sweep import SweepSpec, game_seed, load_results, run_chunk, run_sweep


def _spec(count=12, chunk=5, duration=4.0, **kw):
    sc = mesc.shipped("PEG_random")
    sc = sc.replace(simulation=sc.simulation.replace(duration=duration))
    return SweepSpec(sc, count=count, seed=42, chunk_size=chunk, **kw)


def _table(out):
    return load_results(out).drop(columns=[]).reset_index(drop=True)


@pytest.fixture(scope="module")
def reference_table(tmp_path_factory):
    out = tmp_path_factory.mktemp("sw") / "ref"
    run_sweep(_spec(chunk=12), out)
    return _table(out)


def test_rows_match_single_runs_of_their_seed(reference_table):
    df = reference_table
    assert list(df["row"]) == list(range(12))
    for r in (0, 7):
        seed = int(df.loc[r, "seed"])
        assert seed == game_seed(42, r)
        sc = mesc.shipped("PEG_random")
        game = sc.replace(simulation=sc.simulation.replace(duration=4.0)).realize(seed)
        m = mesc.game_metrics(mesc.simulate(game, record_every=0))
        assert df.loc[r, "min_pursuer_pursuer_m"] == m["min_pursuer_pursuer_m"]
        assert df.loc[r, "pursuer1_x0"] == game.pursuers[1].position[0]
        assert df.loc[r, "final_pe_2_m"] == pytest.approx(m["final_pursuer_evader_m"][2], abs=0)


def test_chunk_size_and_workers_do_not_change_results(reference_table, tmp_path):
    run_sweep(_spec(chunk=5), tmp_path / "c5")
    pd.testing.assert_frame_equal(_table(tmp_path / "c5"), reference_table)
    run_sweep(_spec(chunk=4), tmp_path / "w2", workers=2)
    pd.testing.assert_frame_equal(_table(tmp_path / "w2"), reference_table)


def test_resume_after_kill_completes_without_loss_or_duplicates(reference_table, tmp_path):
    spec = _spec(chunk=2, duration=4.0)
    out = tmp_path / "killed"
    manifest = json.dumps(spec.to_manifest())
    # The child kills itself with SIGKILL (kill -9) once two chunks are on disk.
    code = (
        "import json, os, signal; from mesc.sweep import SweepSpec, run_sweep\n"
        f"spec = SweepSpec.from_manifest(json.loads({manifest!r}))\n"
        "def progress(done, total, elapsed):\n"
        "    if done >= 4:\n"
        "        os.kill(os.getpid(), signal.SIGKILL)\n"
        f"run_sweep(spec, {str(out)!r}, progress=progress)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], timeout=300)
    assert proc.returncode == -signal.SIGKILL
    chunks = out / "chunks"
    assert len(list(chunks.glob("chunk-*.parquet"))) == 2
    # what a kill in the middle of a write leaves: a temporary file and a truncated chunk
    (chunks / ".chunk-000002.parquet.tmp-999").write_bytes(b"partial")
    (chunks / "chunk-000003.parquet").write_bytes(b"PAR1 truncated")
    with pytest.raises(mesc.MescError):
        run_sweep(spec, out)  # exists, no resume
    run_sweep(spec, out, resume=True)
    df = _table(out)
    assert df["row"].is_unique and len(df) == 12
    pd.testing.assert_frame_equal(df, reference_table)
    assert not list(chunks.glob(".chunk-*"))


def test_resume_refuses_another_sweep_and_names_the_fields(tmp_path):
    run_sweep(_spec(count=2, chunk=2), tmp_path / "a")
    with pytest.raises(mesc.MescError, match="another sweep") as exc:
        run_sweep(_spec(count=3, chunk=2, duration=5.0), tmp_path / "a", resume=True)
    msg = str(exc.value)
    assert "count (2 there, 3 here)" in msg
    assert "simulation.duration (4.0 there, 5.0 here)" in msg
    assert "chunk_size" not in msg and "seed" not in msg


def test_resume_of_a_missing_folder_is_an_error(tmp_path):
    with pytest.raises(mesc.MescError, match="nothing to resume"):
        run_sweep(_spec(count=2, chunk=2), tmp_path / "nope", resume=True)
    assert list(tmp_path.iterdir()) == []


def test_argument_errors_are_found_before_sweep_json_is_written(tmp_path, capsys):
    out = tmp_path / "s"
    base = ["sweep", "PEG_random", "--count", "2", "--out", str(out), "--quiet"]
    base += ["--set", "simulation.duration=2"]
    for extra in (
        ["--tol-pe", "-1"],
        ["--tol-pp", "nan"],
        ["--scheduler", "nota://host"],
        ["--set", "controller.k_at=-1"],
        ["--workers", "0"],
    ):
        try:
            code = cli.main(base + extra)
        except SystemExit as exc:
            code = exc.code
        assert code == 2
        assert not out.exists(), extra
    with pytest.raises(mesc.MescError, match="encircle_tolerance"):
        run_sweep(_spec(count=2, chunk=2, encircle_tolerance=(-1.0, 0.25)), out)
    assert not out.exists()
    capsys.readouterr()
    assert cli.main(base) == 0  # the corrected command needs no --resume


def test_first_stderr_line_is_not_a_progress_bar(tmp_path, capsys):
    out = tmp_path / "s"
    argv = ["sweep", "PEG_random", "--count", "2", "--out", str(out)]
    assert cli.main(argv + ["--set", "simulation.duration=2"]) == 0
    first = capsys.readouterr().err.splitlines()[0]
    assert first == f"mesc: sweep of 2 games into {out} (0 already done)"


def test_progress_per_block_of_games(tmp_path):
    seen = []
    run_sweep(
        _spec(count=8, chunk=8, duration=2.0),
        tmp_path / "b",
        block_size=3,
        progress=lambda done, total, t: seen.append((done, total)),
    )
    assert seen == [(0, 8), (3, 8), (6, 8), (8, 8)]
    assert len(list((tmp_path / "b" / "chunks").glob("*.parquet"))) == 1
    ref = tmp_path / "ref"
    run_sweep(_spec(count=8, chunk=8, duration=2.0), ref)
    pd.testing.assert_frame_equal(_table(tmp_path / "b"), _table(ref))


def test_a_scenario_without_randomness_is_refused_unless_allowed(tmp_path, capsys):
    argv = ["sweep", "C1", "--count", "2", "--out", str(tmp_path / "s"), "--quiet"]
    argv += ["--set", "simulation.duration=1"]
    assert cli.main(argv) == 2
    assert "identical" in capsys.readouterr().err and not (tmp_path / "s").exists()
    assert cli.main(argv + ["--allow-identical"]) == 0
    df = load_results(tmp_path / "s")
    assert df.loc[0, "min_pursuer_evader_m"] == df.loc[1, "min_pursuer_evader_m"]


def test_ctrl_c_says_what_was_kept(tmp_path, monkeypatch, capsys):
    import mesc.sweep as sw

    calls = []
    real = sw.run_rows

    def interrupt_second(manifest, lo, hi):
        calls.append(lo)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(manifest, lo, hi)

    monkeypatch.setattr(sw, "run_rows", interrupt_second)
    out = tmp_path / "s"
    argv = ["sweep", "PEG_random", "--count", "4", "--chunk-size", "2", "--out", str(out)]
    argv += ["--set", "simulation.duration=2", "--quiet"]
    assert cli.main(argv) == 130
    err = capsys.readouterr().err.strip()
    assert err == (
        f"mesc: interrupted (SIGINT); kept 2 of 4 games in {out} "
        "(rerun the same command with --resume to run the rest)"
    )
    assert cli.main(["summarize", str(out)]) == 0
    text = capsys.readouterr().out
    assert "incomplete: 2 of 4 games" in text
    summary = json.loads((out / "summary" / "summary.json").read_text())
    assert summary[0]["incomplete"] == {"games": 2, "total": 4}
    assert "incomplete: 2 of 4 games" in (out / "summary" / "summary.md").read_text()
    monkeypatch.setattr(sw, "run_rows", real)
    assert cli.main(argv + ["--resume"]) == 0
    assert cli.main(["summarize", str(out)]) == 0
    assert "incomplete" not in capsys.readouterr().out


def test_set_on_sweep_changes_the_template(tmp_path):
    out = tmp_path / "s"
    argv = ["sweep", "PEG_random", "--count", "2", "--out", str(out), "--quiet"]
    assert cli.main(argv + ["--set", "simulation.duration=1.5", "--set", "random.obstacles=3"]) == 0
    spec = SweepSpec.from_manifest(json.loads((out / "sweep.json").read_text()))
    assert spec.scenario.simulation.duration == 1.5 and spec.scenario.random.obstacles == 3
    assert "obstacle2_x" in load_results(out) and "obstacle3_x" not in load_results(out)


def test_dask_local_cluster_gives_identical_table(reference_table, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, host="127.0.0.1", processes=True, dashboard_address=None
    ) as cluster:
        run_sweep(_spec(chunk=3), tmp_path / "dask", scheduler=cluster.scheduler_address)
    pd.testing.assert_frame_equal(_table(tmp_path / "dask"), reference_table)


def test_grid_sweep_records_values_and_uses_common_games(tmp_path):
    spec = _spec(
        count=3, chunk=4, grid={"controller.k_at": [0.0005, 0.0009], "robot.speed_limit": [2.5]}
    )
    run_sweep(spec, tmp_path / "g")
    df = _table(tmp_path / "g")
    assert len(df) == 6
    assert sorted(set(df["controller_k_at"])) == [0.0005, 0.0009]
    assert set(df["robot_speed_limit"]) == {2.5}
    a, b = df[df["grid_point"] == 0], df[df["grid_point"] == 1]
    assert list(a["seed"]) == list(b["seed"])  # same draws at every grid point
    assert list(a["pursuer1_x0"]) == list(b["pursuer1_x0"])
    assert not np.allclose(a["min_pursuer_evader_m"], b["min_pursuer_evader_m"])
    # a row re-runs alone with `mesc run --seed --set`
    row = df.iloc[4]
    out = tmp_path / "one"
    assert (
        cli.main(
            [
                "run",
                "PEG_random",
                "--seed",
                str(int(row["seed"])),
                "--set",
                f"controller.k_at={row['controller_k_at']}",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    full = json.loads((out / "metrics.json").read_text())
    spec_full = _spec(
        count=3, chunk=4, duration=200.0, grid={"controller.k_at": [row["controller_k_at"]]}
    )
    assert spec_full.game(int(row["game"]))[0] == mesc.load_scenario(out / "scenario.toml")
    assert full["duration_s"] == 200.0


def test_ranges_are_drawn_per_game_within_bounds(tmp_path):
    spec = _spec(count=6, chunk=6, ranges={"controller.d_range": [6.0, 8.0]})
    run_sweep(spec, tmp_path / "r")
    df = _table(tmp_path / "r")
    assert df["controller_d_range"].between(6.0, 8.0).all()
    assert df["controller_d_range"].nunique() == 6


def test_sweep_file_section_and_bad_keys(tmp_path):
    text = (
        mesc.dumps(mesc.shipped("PEG_random"))
        + '\n[sweep]\ngrid = { "controller.k_at" = [0.0005, 0.0009] }\n'
    )
    path = tmp_path / "s.toml"
    path.write_text(text)
    from mesc.sweep import load_sweep_file

    spec = load_sweep_file(path, count=2)
    assert spec.grid == {"controller.k_at": [0.0005, 0.0009]} and spec.total == 4
    path.write_text(text.replace("controller.k_at", "controller.k_atx"))
    with pytest.raises(mesc.MescError, match="k_atx"):
        load_sweep_file(path, count=2)


def test_cli_sweep_and_summarize(tmp_path, capsys):
    sc = mesc.shipped("PEG_random")
    path = tmp_path / "short.toml"
    mesc.dump_scenario(sc.replace(simulation=sc.simulation.replace(duration=3.0)), path)
    out = tmp_path / "cli"
    assert (
        cli.main(
            ["sweep", str(path), "--count", "4", "--out", str(out), "--chunk-size", "2", "--quiet"]
        )
        == 0
    )
    assert len(list((out / "chunks").glob("chunk-*.parquet"))) == 2
    assert cli.main(["summarize", str(out)]) == 0
    text = capsys.readouterr().out
    assert "collision_free" in text and "min_pursuer_evader_m" in text
    assert (out / "summary" / "summary.json").exists()
    assert (out / "summary" / "min_pursuer_pursuer_m.png").exists()


def test_bad_count_is_exit_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["sweep", "PEG_random", "--count", "0", "--out", str(tmp_path / "x")])
    assert exc.value.code == 2
    assert "--count" in capsys.readouterr().err


def test_run_chunk_is_parquet_of_its_rows():
    import io

    import pyarrow.parquet as pq

    spec = _spec(count=5, chunk=2)
    table = pq.read_table(io.BytesIO(run_chunk(spec.to_manifest(), 2)))
    assert table.column("row").to_pylist() == [4]


def test_wilson_interval_hand_checked():
    lo, hi = wilson_interval(8, 10)
    assert lo == pytest.approx(0.4901625, abs=1e-6) and hi == pytest.approx(0.9433178, abs=1e-6)
    assert wilson_interval(0, 10)[0] == 0.0
    assert wilson_interval(10, 10)[1] == pytest.approx(1.0, abs=1e-12)
    assert wilson_interval(10, 10)[0] == pytest.approx(0.7224672, abs=1e-6)


def test_summary_statistics_on_a_hand_checkable_table():
    df = pd.DataFrame(
        {
            "collision_free": [True, True, False, True, False, True],
            "encircled": [True, False, True, True, True, True],
            "success": [True, False, False, True, False, True],
            "diverged": [False] * 6,
            "min_pursuer_pursuer_m": [1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
            "min_pursuer_evader_m": [0.5, 0.5, 0.5, 0.5, 0.5, 0.5],
            "time_to_encircle_s": [10.0, np.nan, 30.0, 40.0, 50.0, 60.0],
            "controller.k_at": [1, 1, 1, 2, 2, 2],
        }
    )
    (s,) = summarize_table(df)
    assert s["games"] == 6
    assert s["collision_free"]["rate"] == pytest.approx(4 / 6)
    assert s["success"]["count"] == 3
    assert s["min_pursuer_pursuer_m"]["q50"] == pytest.approx(3.5)
    assert s["min_pursuer_pursuer_m"]["q00"] == 1.0 and s["min_pursuer_pursuer_m"]["q100"] == 6.0
    assert s["time_to_encircle_s"]["n"] == 5 and s["time_to_encircle_s"]["q50"] == 40.0
    g1, g2 = summarize_table(df, ["controller.k_at"])
    assert g1["group"] == {"controller.k_at": 1} and g1["collision_free"]["rate"] == pytest.approx(
        2 / 3
    )
    assert g2["encircled"]["rate"] == 1.0


def test_summarize_into_a_closed_pipe_is_quiet(tmp_path):
    out = tmp_path / "s"
    argv = ["sweep", "PEG_random", "--count", "2", "--out", str(out), "--quiet"]
    assert cli.main(argv + ["--set", "simulation.duration=1"]) == 0
    env = dict(os.environ, PYTHONPATH=str(Path(mesc.__file__).parents[1]))
    proc = subprocess.Popen(
        [sys.executable, "-m", "mesc", "summarize", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
    )
    proc.stdout.close()  # the reader is gone before anything is written (`| head -0`)
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141
    assert err == ""


def _file(tmp_path, sweep_table="", duration=2.0, name="s.toml"):
    sc = mesc.shipped("PEG_random")
    path = tmp_path / name
    text = mesc.dumps(sc.replace(simulation=sc.simulation.replace(duration=duration)))
    path.write_text(text + sweep_table)
    return path


def _strict_json(path):
    def refuse(token):
        raise ValueError(f"{path}: {token} is not JSON")

    return json.loads(path.read_text(), parse_constant=refuse)


def test_sweep_refusals_come_before_anything_is_written(tmp_path, capsys):
    """An autopilot test, a range over a field of discrete values, a --set on a field the
    grid varies: exit 2, one line naming the file, and no folder (validate says the same)."""
    ranged = _file(tmp_path, '\n[sweep]\nranges = { "sensing.delay" = [0.0, 0.1] }\n')
    grid = _file(
        tmp_path, '\n[sweep]\ngrid = { "sensing.position_noise" = [0.0, 0.2] }\n', name="g.toml"
    )
    cases = [
        (["A"], "is an autopilot test"),
        ([str(ranged)], f"{ranged}: `sweep.ranges.sensing.delay` draws values in [0, 0.1]"),
        (
            [str(grid), "--set", "sensing.position_noise=0.5"],
            f"{grid}: `--set sensing.position_noise`",
        ),
    ]
    for argv, what in cases:
        out = tmp_path / "out"
        assert cli.main(["sweep", *argv, "--count", "2", "--out", str(out), "--quiet"]) == 2
        err = capsys.readouterr().err
        assert what in err and len(err.strip().splitlines()) == 1, err
        assert not out.exists()
        if argv[0] != "A":
            assert cli.main(["validate", *argv]) == 2
            assert what in capsys.readouterr().err
    assert cli.main(["validate", "A"]) == 0  # an autopilot test itself is fine


def test_a_sweep_that_fails_before_its_first_chunk_leaves_no_folder(tmp_path, capsys):
    """A random placement that fails for some seed: the error names the game and its seed,
    and the folder made for the sweep is gone (an empty folder of the user's stays)."""
    path = _file(tmp_path, duration=0.5)
    argv = ["sweep", str(path), "--count", "200", "--quiet"]
    argv += ["--set", "random.max_tries=1", "--set", "random.obstacles=11"]
    out = tmp_path / "new"
    assert cli.main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "could not place" in err and "seed " in err and "of grid point 0" in err
    assert not out.exists()
    empty = tmp_path / "empty"
    empty.mkdir()
    assert cli.main([*argv, "--out", str(empty)]) == 2
    assert empty.is_dir() and not any(empty.iterdir())


def test_infinite_grid_values_are_standard_json_and_resume(tmp_path, capsys):
    """A grid of ``torque_limit = [inf, 3.0]`` (off, then on): sweep.json, summary.json and
    robustness.json are standard JSON ("inf" for the infinity), and --resume reads it back."""
    path = _file(tmp_path, '\n[sweep]\ngrid = { "actuation.torque_limit" = [inf, 3.0] }\n')
    out = tmp_path / "sw"
    argv = ["sweep", str(path), "--count", "2", "--out", str(out), "--quiet"]
    assert cli.main(argv) == 0
    assert _strict_json(out / "sweep.json")["grid"] == {"actuation.torque_limit": ["inf", 3.0]}
    assert cli.main([*argv, "--resume"]) == 0  # the same sweep: nothing left to run
    assert cli.main(["summarize", str(out)]) == 0
    for name in ("summary.json", "robustness.json"):
        _strict_json(out / "summary" / name)
    assert load_results(out)["actuation_torque_limit"].tolist()[:2] == [np.inf, np.inf]


def test_summarize_replaces_a_summary_folder_of_the_user_only_with_force(tmp_path, capsys):
    path = _file(tmp_path)
    out = tmp_path / "sw"
    assert cli.main(["sweep", str(path), "--count", "2", "--out", str(out), "--quiet"]) == 0
    (out / "summary").mkdir()
    (out / "summary" / "mine.txt").write_text("x")
    assert cli.main(["summarize", str(out)]) == 2
    assert "--force" in capsys.readouterr().err
    assert cli.main(["summarize", str(out), "--force"]) == 0
    assert not (out / "summary" / "mine.txt").exists()


def test_a_damaged_chunk_is_a_clean_error_for_summarize(tmp_path, capsys):
    path = _file(tmp_path)
    out = tmp_path / "sw"
    assert cli.main(["sweep", str(path), "--count", "2", "--out", str(out), "--quiet"]) == 0
    chunk = next((out / "chunks").glob("chunk-*.parquet"))
    chunk.write_bytes(chunk.read_bytes()[:500])
    assert cli.main(["summarize", str(out)]) == 2
    err = capsys.readouterr().err
    assert "cannot read this chunk" in err and "--resume" in err
    assert (
        cli.main(["sweep", str(path), "--count", "2", "--out", str(out), "--quiet", "--resume"])
        == 0
    )
    assert len(load_results(out)) == 2  # the damaged chunk was run again
