"""A hostile corpus: bad files, arguments and output paths.

Every case must exit with code 2 and one line on stderr naming the field or the path, with
no traceback, no temporary or partial folder left and no existing file touched.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import pytest

import mesc
from mesc import cli

SHORT = "--set=simulation.duration=1"


def _good(tmp: Path) -> str:
    sc = mesc.shipped("C1")
    text = mesc.dumps(sc.replace(simulation=sc.simulation.replace(duration=1.0)))
    return text


def _sub(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


# Scenario files: name -> (bytes of the file, fragment expected in the message)
FILES = {
    "latin1_comment": (lambda g: ("# café\n" + g).encode("latin-1"), "not a UTF-8 text file"),
    "binary": (lambda g: bytes(range(256)) * 4, "not a UTF-8 text file"),
    "png": (lambda g: b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR" + b"\x00" * 40, "not a UTF-8"),
    "utf16": (lambda g: g.encode("utf-16"), "not a UTF-8 text file"),
    "nul_bytes": (lambda g: b'name = "a\x00b"\n', "not valid TOML"),
    "not_toml": (lambda g: b"this is [not toml\n", "not valid TOML"),
    "empty": (lambda g: b"", "`evaders`"),
    "mass_1e308": (lambda g: _sub(g, "mass = 62.0", "mass = 1e308").encode(), "robot.mass"),
    "mass_nan": (lambda g: _sub(g, "mass = 62.0", "mass = nan").encode(), "robot.mass"),
    "mass_string": (lambda g: _sub(g, "mass = 62.0", 'mass = "heavy"').encode(), "robot.mass"),
    "inertia_1e7": (
        lambda g: _sub(g, "inertia = 1.24", "inertia = 1e8").encode(),
        "robot.inertia",
    ),
    "heading_1e308": (
        lambda g: _sub(g, "heading = 0.0", "heading = 1e308").encode(),
        "pursuers[0].heading",
    ),
    "duration_1e9": (
        lambda g: _sub(g, "duration = 1.0", "duration = 1e9").encode(),
        "simulation.duration",
    ),
    "duration_1e308": (
        lambda g: _sub(g, "duration = 1.0", "duration = 1e308").encode(),
        "simulation.duration",
    ),
    "duration_1e6_memory": (
        lambda g: _sub(g, "duration = 1.0", "duration = 1e6").encode(),
        "simulation.duration",
    ),
    "dt_tiny": (lambda g: _sub(g, "dt = 0.005", "dt = 1e-300").encode(), "simulation.duration"),
    "dt_zero": (lambda g: _sub(g, "dt = 0.005", "dt = 0").encode(), "simulation.dt"),
    "record_every_negative": (
        lambda g: _sub(g, "record_every = 1", "record_every = -1").encode(),
        "record_every",
    ),
    "k_at_1e308": (lambda g: _sub(g, "k_at = 0.0009", "k_at = 1e308").encode(), "k_at"),
    "k_way_huge": (lambda g: _sub(g, "k_way = 197.0", "k_way = 1e8").encode(), "k_way"),
    "k1_inf": (lambda g: _sub(g, "k1 = 1.0", "k1 = inf").encode(), "k1"),
    "position_1e300": (
        lambda g: _sub(g, "position = [0.0, 0.0]", "position = [1e300, 0.0]").encode(),
        "pursuers[0].position[0]",
    ),
    "radius_1e308": (lambda g: _sub(g, "radius = 1.0", "radius = 1e308").encode(), "radius"),
    "unknown_key": (lambda g: _sub(g, "mass = 62.0", "mas = 62.0").encode(), "did you mean"),
    "unknown_section": (lambda g: g.encode() + b"\n[robott]\nmass = 1.0\n", "robott"),
    "speed_limit_huge": (
        lambda g: _sub(g, "speed_limit = 2.5", "speed_limit = 1e7").encode(),
        "robot.speed_limit",
    ),
    "kind_unknown": (lambda g: _sub(g, 'kind = "mesc"', 'kind = "pid"').encode(), "kind"),
    "random_obstacles_1e9": (
        lambda g: g.encode() + b"\n[random]\npursuers = [1]\nobstacles = 1000000000\n",
        "random.obstacles",
    ),
    "sweep_grid_unknown": (
        lambda g: g.encode() + b'\n[sweep]\ngrid = { "controller.k_atx" = [1.0] }\n',
        "k_atx",
    ),
}

COMMANDS = {
    "run": lambda f, t: ["run", f, "--out", str(t / "out"), "--quiet"],
    "validate": lambda f, t: ["validate", f],
    "sweep": lambda f, t: ["sweep", f, "--count", "2", "--out", str(t / "out"), "--quiet"],
}

FILE_CASES = (
    [(name, cmd) for name in FILES for cmd in ("run", "validate") if name != "sweep_grid_unknown"]
    + [("sweep_grid_unknown", "validate")]
    + [
        (name, "sweep")
        for name in (
            "latin1_comment",
            "binary",
            "png",
            "mass_1e308",
            "k_at_1e308",
            "duration_1e308",
            "sweep_grid_unknown",
        )
    ]
)

# Arguments: name -> (argv with {t} for the case folder and {g} for a good scenario, fragment)
ARGS = {
    "seed_negative": (["run", "{g}", "--out", "{t}/o", "--seed", "-1"], "--seed"),
    "seed_text": (["run", "{g}", "--out", "{t}/o", "--seed", "x"], "--seed"),
    "set_no_equals": (["run", "{g}", "--out", "{t}/o", "--set", "robot.mass"], "KEY=VALUE"),
    "set_unknown_section": (["run", "{g}", "--out", "{t}/o", "--set", "robt.mass=1"], "robt"),
    "set_unknown_field": (
        ["run", "{g}", "--out", "{t}/o", "--set", "simulation.durration=3"],
        "did you mean `duration`",
    ),
    "set_negative_duration": (
        ["run", "{g}", "--out", "{t}/o", "--set", "simulation.duration=-1"],
        "simulation.duration",
    ),
    "set_kind": (["run", "{g}", "--out", "{t}/o", "--set", "controller.kind=pid"], "kind"),
    "set_index": (
        ["run", "{g}", "--out", "{t}/o", "--set", "pursuers[9].position=[1, 2]"],
        "pursuers[9]",
    ),
    "set_bad_index": (["run", "{g}", "--out", "{t}/o", "--set", "pursuers[x].speed=1"], "INDEX"),
    "set_nan_gain": (["run", "{g}", "--out", "{t}/o", "--set", "controller.k_at=nan"], "k_at"),
    "set_mass_1e308": (["run", "{g}", "--out", "{t}/o", "--set", "robot.mass=1e308"], "mass"),
    "set_k_at_1e308": (
        ["run", "{g}", "--out", "{t}/o", "--set", "controller.k_at=1e308"],
        "controller.k_at",
    ),
    "set_heading": (
        ["run", "{g}", "--out", "{t}/o", "--set", "pursuers[1].heading=1e308"],
        "pursuers[1].heading",
    ),
    "set_duration_1e9": (
        ["run", "{g}", "--out", "{t}/o", "--set", "simulation.duration=1e9"],
        "simulation.duration",
    ),
    "set_sweep_table": (["run", "{g}", "--out", "{t}/o", "--set", "sweep.grid=1"], "sweep"),
    "out_empty": (["run", "{g}", "--out", ""], "empty"),
    "out_dot": (["run", "{g}", "--out", "."], "current folder"),
    "out_dotdot": (["run", "{g}", "--out", ".."], "current folder"),
    "out_cwd_absolute": (["run", "{g}", "--out", "{t}/work"], "current folder"),
    "out_existing_folder": (["run", "{g}", "--out", "{t}/mine"], "not written by mesc"),
    "out_sweep_folder": (["run", "{g}", "--out", "{t}/broken"], "holds a sweep"),
    "out_scenario_folder_forced": (
        ["run", "{t}/mine/my.toml", "--out", "{t}/mine", "--force"],
        "holds the scenario",
    ),
    "out_is_file": (["run", "{g}", "--out", "{t}/mine/thesis.txt"], "must be a folder"),
    "out_under_file": (["run", "{g}", "--out", "{t}/mine/thesis.txt/sub"], "thesis.txt"),
    "out_proc": (["run", "{g}", "--out", "/proc/mesc-test"], "/proc"),
    "out_proc_self": (["run", "{g}", "--out", "/proc/self"], "/proc/self"),
    "out_nul": (["run", "{g}", "--out", "{t}/a\x00b"], "NUL"),
    "out_symlink": (["run", "{g}", "--out", "{t}/link"], "symbolic link"),
    "scenario_missing": (["run", "{t}/nope.toml", "--out", "{t}/o"], "nope.toml"),
    "scenario_folder": (["run", "{t}/mine", "--out", "{t}/o"], "mine"),
    "scenario_empty_name": (["validate", ""], "empty"),
    "scenario_nul": (["validate", "a\x00b.toml"], "NUL"),
    "shipped_unknown": (["run", "C9", "--out", "{t}/o"], "C9"),
    "validate_set_unknown": (["validate", "{g}", "--show", "--set", "robot.mas=1"], "robot.mas"),
    "reproduce_out_dot": (["reproduce", "--out", "."], "current folder"),
    "reproduce_out_existing": (["reproduce", "--out", "{t}/mine"], "not written by mesc"),
    "sweep_tol_pe_negative": (
        ["sweep", "PEG_random", "--count", "2", "--out", "{t}/s", "--tol-pe", "-1"],
        "--tol-pe",
    ),
    "sweep_tol_pp_nan": (
        ["sweep", "PEG_random", "--count", "2", "--out", "{t}/s", "--tol-pp", "nan"],
        "--tol-pp",
    ),
    "sweep_tol_pe_inf": (
        ["sweep", "PEG_random", "--count", "2", "--out", "{t}/s", "--tol-pe", "inf"],
        "--tol-pe",
    ),
    "sweep_count_zero": (["sweep", "PEG_random", "--count", "0", "--out", "{t}/s"], "--count"),
    "sweep_count_text": (["sweep", "PEG_random", "--count", "many", "--out", "{t}/s"], "--count"),
    "sweep_workers_zero": (
        ["sweep", "PEG_random", "--count", "2", "--out", "{t}/s", "--workers", "0"],
        "--workers",
    ),
    "sweep_chunk_negative": (
        ["sweep", "PEG_random", "--count", "2", "--out", "{t}/s", "--chunk-size", "-3"],
        "--chunk-size",
    ),
    "sweep_resume_missing": (
        ["sweep", "PEG_random", "--count", "2", "--out", "{t}/s", "--resume"],
        "nothing to resume",
    ),
    "sweep_identical": (["sweep", "{g}", "--count", "2", "--out", "{t}/s"], "identical"),
    "sweep_set_unknown": (
        ["sweep", "PEG_random", "--count", "2", "--out", "{t}/s", "--set", "random.obstacle=3"],
        "did you mean",
    ),
    "sweep_set_grid_section": (
        ["sweep", "PEG_random", "--count", "2", "--out", "{t}/s", "--set", "world.x=3"],
        "world",
    ),
    "sweep_out_existing": (
        ["sweep", "PEG_random", "--count", "2", "--out", "{t}/mine"],
        "not a sweep folder",
    ),
    "sweep_out_file": (
        ["sweep", "PEG_random", "--count", "2", "--out", "{t}/mine/thesis.txt"],
        "must be a folder",
    ),
    "sweep_out_dot": (["sweep", "PEG_random", "--count", "2", "--out", "."], "current folder"),
    "sweep_out_cwd_parent": (["sweep", "PEG_random", "--count", "2", "--out", "{t}"], "sweep"),
    "sweep_out_proc": (["sweep", "PEG_random", "--count", "2", "--out", "/proc/mesc-s"], "/proc"),
    "sweep_scheduler_bad": (
        ["sweep", "PEG_random", "--count", "2", "--out", "{t}/s", "--scheduler", "nota://x"],
        "--scheduler",
    ),
    "summarize_missing": (["summarize", "{t}/nothing"], "nothing"),
    "summarize_not_sweep": (["summarize", "{t}/mine"], "not a sweep folder"),
    "summarize_corrupt": (["summarize", "{t}/broken"], "sweep.json"),
    "unknown_command": (["frobnicate"], "invalid choice"),
    "bench_games_zero": (["bench", "--games", "0"], "--games"),
}


def _snapshot(root: Path) -> dict[str, tuple]:
    snap = {}
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            st = p.lstat()
            digest = (
                hashlib.sha256(p.read_bytes()).hexdigest()
                if p.is_file() and not p.is_symlink()
                else ""
            )
            snap[str(p.relative_to(root))] = (st.st_mode, st.st_size, st.st_mtime_ns, digest)
    return snap


@pytest.fixture
def case(tmp_path, monkeypatch):
    """A case folder: ``work/`` (the current folder), ``mine/`` (a user's folder with a
    thesis and a scenario), ``g.toml`` (a good 1 s scenario), ``broken/sweep.json``."""
    (tmp_path / "work").mkdir()
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.txt").write_text("three years of work\n")
    good = _good(tmp_path)
    (mine / "my.toml").write_text(good)
    (tmp_path / "g.toml").write_text(good)
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "sweep.json").write_text("{not json")
    (tmp_path / "link").symlink_to(mine)
    monkeypatch.chdir(tmp_path / "work")
    return tmp_path


def _check(argv: list[str], root: Path, fragment: str, capsys) -> None:
    before = _snapshot(root)
    try:
        code = cli.main(argv)
    except SystemExit as exc:  # argparse
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert fragment in lines[0], lines[0]
    assert _snapshot(root) == before  # nothing created, removed or touched


@pytest.mark.parametrize("name, command", FILE_CASES)
def test_hostile_scenario_file(name, command, case, capsys):
    make, fragment = FILES[name]
    path = case / f"{name}.toml"
    path.write_bytes(make(_good(case)))
    _check(COMMANDS[command](str(path), case), case, fragment, capsys)


@pytest.mark.parametrize("name", sorted(ARGS))
def test_hostile_arguments(name, case, capsys):
    argv, fragment = ARGS[name]
    argv = [a.replace("{t}", str(case)).replace("{g}", str(case / "g.toml")) for a in argv]
    fragment = fragment.replace("{t}", str(case))
    _check(argv, case, fragment, capsys)


def test_corpus_is_large_enough():
    assert len(FILE_CASES) + len(ARGS) >= 60


@pytest.mark.parametrize("out", ["/tmp", "/usr", "/", "/proc", "~"])
def test_force_never_replaces_system_or_home_folders(out, monkeypatch, capsys):
    from mesc import runner

    def never(*a, **k):  # a regression stops here, before anything could be renamed
        raise AssertionError("the run went on although --out is refused")

    monkeypatch.setattr(runner, "simulate", never)
    code = cli.main(["run", "C1", "--out", os.path.expanduser(out), "--force", "--quiet"])
    assert code == 2
    assert "choose a new folder" in capsys.readouterr().err
