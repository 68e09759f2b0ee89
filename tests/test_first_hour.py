"""What a new user meets in the first hour (issue: the first hour): what ``--force``
removes, shipped names, names as written, a plain verdict in the report, a full disk."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

import mesc
from mesc import cli


def _short_c1(path, duration=1.0):
    sc = mesc.shipped("C1")
    mesc.dump_scenario(sc.replace(simulation=sc.simulation.replace(duration=duration)), path)
    return path


def test_the_refusal_names_what_force_would_delete_and_force_says_what_it_deleted(tmp_path, capsys):
    scen = _short_c1(tmp_path / "s.toml")
    out = tmp_path / "mine"
    out.mkdir()
    for name in ("notes.txt", "a.txt", "b.txt", "c.txt"):
        (out / name).write_text("precious")
    assert cli.main(["run", str(scen), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "it holds a.txt, b.txt, c.txt and 1 more" in err
    assert "--force to delete everything in it" in err
    assert sorted(p.name for p in out.iterdir()) == ["a.txt", "b.txt", "c.txt", "notes.txt"]
    assert cli.main(["run", str(scen), "--out", str(out), "--quiet", "--force"]) == 0
    err = capsys.readouterr().err  # said even with --quiet
    assert "--force deleted 4 files mesc did not write: a.txt, b.txt, c.txt and 1 more" in err
    assert not (out / "notes.txt").exists()
    # a folder mesc wrote with a user's file in it: the refusal names the file
    (out / "notes.txt").write_text("again")
    assert cli.main(["run", str(scen), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "(notes.txt)" in err and "--force to delete them with the folder" in err
    assert cli.main(["run", str(scen), "--out", str(out), "--force"]) == 0
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert last.startswith(f"wrote {out}/: ") and "--force deleted 1 file" in last
    assert last.endswith("did not write: notes.txt)")


def test_a_rerun_that_drops_a_file_of_the_earlier_run_says_so(tmp_path, capsys):
    scen = _short_c1(tmp_path / "s.toml")
    out = tmp_path / "o"
    assert cli.main(["run", str(scen), "--out", str(out), "--html", "--quiet"]) == 0
    assert (out / "replay.html").exists()
    assert cli.main(["run", str(scen), "--out", str(out)]) == 0
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert last.endswith("(removed replay.html of the earlier run)"), last
    assert cli.main(["run", str(scen), "--out", str(out)]) == 0  # nothing dropped: no note
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert last.endswith("trajectory.nc"), last


def test_the_sweep_refusal_counts_its_files(tmp_path, capsys):
    out = tmp_path / "sw"
    argv = ["sweep", "PEG_random", "--count", "2", "--chunk-size", "1", "--quiet"]
    assert cli.main([*argv, "--set", "simulation.duration=0.5", "--out", str(out)]) == 0
    assert cli.main(["run", str(_short_c1(tmp_path / "s.toml")), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    n = len([p for p in out.rglob("*") if p.is_file() and p.name != ".mesc-output"])
    assert f"sweep.json and its chunks, {n} files" in err


@pytest.mark.parametrize(("typed", "name"), [("c1", "C1"), ("peg_RANDOM", "PEG_random")])
def test_a_shipped_name_in_another_case_is_the_shipped_scenario(typed, name, tmp_path, capsys):
    assert cli.main(["validate", typed]) == 0
    assert capsys.readouterr().out.startswith(f"ok: {name} (game)")
    assert mesc.load_scenario(typed) == mesc.shipped(name)


def test_a_file_in_the_folder_comes_before_a_shipped_name(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    sc = mesc.shipped("C1")
    mesc.dump_scenario(sc.replace(name="mine"), tmp_path / "c1")
    assert cli.main(["validate", "c1"]) == 0
    assert capsys.readouterr().out.startswith("ok: mine (game)")


@pytest.mark.parametrize(("typed", "hint"), [("C3", "; did you mean C2 or C1?"), ("zzz", "")])
def test_an_unknown_name_lists_the_shipped_scenarios(typed, hint, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", typed, "--out", "o"]) == 2
    shipped = ", ".join(mesc.shipped_names())
    assert capsys.readouterr().err.strip() == (
        f"mesc: error: {typed}: no such file, and not a shipped scenario (shipped: {shipped}){hint}"
    )
    assert list(tmp_path.iterdir()) == []


def test_the_controller_is_named_as_the_file_writes_it(tmp_path, capsys):
    assert 'kind = "mesc"' in (mesc.scenario_file.shipped_path("C1")).read_text()
    assert cli.main(["validate", "C1"]) == 0
    assert "; controller mesc (modified), " in capsys.readouterr().out
    assert cli.main(["validate", "C1", "--set", "controller.kind=robust"]) == 0
    assert "; controller robust, " in capsys.readouterr().out
    scen = _short_c1(tmp_path / "s.toml")  # written by mesc: the first alias, "mesc"
    assert cli.main(["run", str(scen), "--out", str(tmp_path / "o")]) == 0
    assert "; controller mesc (modified), " in capsys.readouterr().err


def _c1_metrics(duration=10.0):
    from mesc.experiments import ExperimentSettings, scenario_c
    from mesc.metrics import game_metrics

    return game_metrics(mesc.simulate(scenario_c(1, ExperimentSettings(duration_c=duration))))


def _ensemble(rate, runs=96, ci=(0.1, 0.3), p10=9.0):
    q = {"median": 9.5, "p10": p10, "p90": 10.0}
    return {
        "runs": runs, "position_jitter_m": 0.001, "heading_jitter_rad": 0.001, "seed": 0,
        "contact_rate": rate, "contact_rate_ci95": list(ci),
        "contacts": {"pursuer_pursuer": 3, "pursuer_evader": round(rate * runs) - 3,
                     "pursuer_obstacle": 0},
        "min_pursuer_pursuer_m": q, "min_pursuer_evader_m": q, "min_pursuer_obstacle_m": q,
    }  # fmt: skip


def test_the_report_opens_with_a_verdict_computed_from_the_numbers():
    import re

    import numpy as np

    from mesc.experiments import ExperimentSettings
    from mesc.report import PAPER, anchor, report_markdown

    m = _c1_metrics()
    m["ensemble"] = _ensemble(0.25, ci=(0.174, 0.345))
    metrics = {"C1": m, "paper": PAPER, "settings": {"model": "full"}}
    text = report_markdown(metrics, {}, ExperimentSettings())
    assert text.index("## Summary") < text.index("## C1.")
    (summary,) = re.findall(r"## Summary\n\n.*?\n\n(.*?)\n\n", text, re.S)
    # every link of the summary leads to a heading of the report
    headings = {anchor(h[3:]) for h in text.splitlines() if h.startswith("## ")}
    links = re.findall(r"\]\((#[^)]+)\)", summary)
    assert links and set(links) <= headings
    pc = PAPER["C1"]
    obst = (
        100
        * (m["min_pursuer_obstacle_m"] - pc["min_pursuer_obstacle_m"])
        / pc["min_pursuer_obstacle_m"]
    )
    assert f"{obst:+.0f} % in C1" in summary
    final = max(
        abs(100 * (np.mean(m[f"final_{k}_m"]) - pc[f"final_{k}_m"]) / pc[f"final_{k}_m"])
        for k in ("pursuer_pursuer", "pursuer_evader")
    )
    assert f"at most {final:.1f} % from the paper's" in summary
    # a 10 s game has not formed yet: its final formation is not called reproduced
    assert final > 5 and "the final formation does not reproduce" in summary
    # the paper's minimum below the ensemble's p10: said to be systematic
    assert "systematic" in summary
    assert "24 of the 96 games" in summary and "95 % interval 17.4-34.5 %" in summary
    # other numbers, another verdict: no contacts, the paper's value inside the ensemble,
    # the formation where the paper has it
    m["ensemble"] = _ensemble(0.0, ci=(0.0, 0.038), p10=1.0)
    m["min_pursuer_obstacle_m"] = 1.5 * pc["min_pursuer_obstacle_m"]
    m["final_pursuer_pursuer_m"] = [1.01 * pc["final_pursuer_pursuer_m"]] * 3
    m["final_pursuer_evader_m"] = [0.98 * pc["final_pursuer_evader_m"]] * 3
    text = report_markdown(metrics, {}, ExperimentSettings())
    (summary,) = re.findall(r"## Summary\n\n.*?\n\n(.*?)\n\n", text, re.S)
    assert "+50 % in C1" in summary and "systematic" not in summary
    assert "the final formation reproduces** (mean final distances at most 2.0 %" in summary
    assert "no collision" not in summary


def test_the_ensemble_table_gives_the_contact_interval_its_own_column():
    from mesc.ensemble import markdown_table

    lines = markdown_table({"collision": False}, _ensemble(0.25, ci=(0.174, 0.345)), None)
    tables = [ln for ln in lines if ln.startswith("|")]
    minima = [ln for ln in tables if ln.count("|") == 8]
    assert len(minima) == 2 + 3  # header, rule, three minima: seven columns
    header, _, row = tables[len(minima) :]
    cells = [c.strip() for c in row.strip("|").split("|")]
    names = [c.strip() for c in header.strip("|").split("|")]
    assert len(cells) == len(names) == 6
    assert cells[names.index("95 % interval (Wilson)")] == "0.174-0.345"
    assert cells[names.index("ensemble rate")] == "0.250 (24 of 96)"


# --- a full disk -------------------------------------------------------------------------


@pytest.fixture
def small_disk(tmp_path):
    """A 300 kB tmpfs (the suite runs as root here; skipped where it cannot mount one)."""
    import shutil
    import subprocess

    where = tmp_path / "disk"
    where.mkdir()
    if os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("mounting a small tmpfs needs root")
    proc = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=300k", "tmpfs", str(where)], capture_output=True
    )
    if proc.returncode:
        pytest.skip(f"cannot mount a tmpfs here: {proc.stderr.decode().strip()}")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], capture_output=True)


def _cli(*args, cwd):
    import subprocess
    import sys

    env = dict(os.environ)
    env["PYTHONPATH"] = str(Path(mesc.__file__).parents[1]) + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run(
        [sys.executable, "-m", "mesc", *args], cwd=cwd, env=env, capture_output=True,
        text=True, timeout=600,
    )  # fmt: skip


def test_a_run_on_a_full_disk_says_which_file_and_how_much_it_needs(small_disk, tmp_path):
    proc = _cli("run", "C1", "--set", "simulation.duration=30", "--out", str(small_disk / "o"),
                "--quiet", cwd=tmp_path)  # fmt: skip
    assert proc.returncode == 2, proc.stderr[-2000:]
    (line,) = proc.stderr.strip().splitlines()
    m = re.fullmatch(
        rf"mesc: error: {re.escape(str(small_disk / 'o'))}/(\S+): no space left on the device "
        r"\(([\d.]+) (kB|MB) to write, ([\d.]+) (bytes|kB) free\)",
        line,
    )
    assert m, line
    assert m[1] == "trajectory.nc"
    assert list(small_disk.iterdir()) == []  # no temporary folder left


def test_a_sweep_on_a_full_disk_says_resume_and_resume_completes_it(small_disk, tmp_path):
    import shutil
    import subprocess

    import pandas as pd

    from mesc.sweep import load_results

    args = ["sweep", "PEG_random", "--count", "600", "--chunk-size", "2", "--seed", "4",
            "--set", "simulation.duration=0.2", "--quiet"]  # fmt: skip
    ref = _cli(*args, "--out", str(tmp_path / "ref"), cwd=tmp_path)
    assert ref.returncode == 0, ref.stderr
    out = small_disk / "s"
    proc = _cli(*args, "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr[-2000:]
    (line,) = proc.stderr.strip().splitlines()
    assert re.fullmatch(
        rf"mesc: error: {re.escape(str(out))}/chunks/chunk-\d+\.parquet: no space left on the "
        r"device \(.* to write, .* free\); kept \d+ of 600 games in .* \(make room, then rerun "
        r"the same command with --resume to run the rest\)",
        line,
    ), line
    assert [p for p in out.rglob("*") if ".tmp-" in p.name] == []
    subprocess.run(["mount", "-o", "remount,size=20m", str(small_disk)], check=True)
    assert shutil.disk_usage(small_disk).free > 10**7
    done = _cli(*args, "--out", str(out), "--resume", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    pd.testing.assert_frame_equal(load_results(out), load_results(tmp_path / "ref"))


# --- the quick start ---------------------------------------------------------------------

ROOT = Path(__file__).resolve().parents[1]


def test_the_quick_start_says_how_to_reach_mesc_and_its_next_command_runs(tmp_path):
    """``make reproduce`` installs mesc into .venv, not on the PATH: the quick start says
    how to reach it, and its next command, followed literally, runs."""
    import subprocess

    quick = (ROOT / "README.md").read_text().split("## Quick start", 1)[1].split("\n## ", 1)[0]
    assert "make reproduce" in quick
    assert "`. .venv/bin/activate`" in quick
    (example,) = re.findall(r"`(\.venv/bin/mesc [^`]+)`", quick)
    assert "VENV := .venv" in (ROOT / "Makefile").read_text()
    if not (ROOT / ".venv" / "bin" / "activate").exists():
        pytest.skip("no .venv in the checkout (the suite was not started by `make test`)")
    bare = {"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/tmp")}
    for k in ("MESC_CACHE_DIR", "NUMBA_CACHE_DIR", "TMPDIR"):
        if k in os.environ:
            bare[k] = os.environ[k]
    # a new shell: `mesc` is not found until the environment is activated
    gone = subprocess.run(["sh", "-c", "command -v mesc"], env=bare, capture_output=True)
    assert gone.returncode != 0
    proc = subprocess.run(
        ["sh", "-c", ". .venv/bin/activate && mesc validate C1"],
        cwd=ROOT, env=bare, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0 and proc.stdout.startswith("ok: C1 (game)"), proc.stderr
    # the example, as written, but into a temporary folder
    assert example.endswith(" --out c1"), example
    out = tmp_path / "c1"
    proc = subprocess.run(
        ["sh", "-c", f"{example[: -len('c1')]}{out}"],
        cwd=ROOT, env=bare, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert (out / "metrics.json").exists() and (out / "trajectory.nc").exists()
