"""No stale code: editing the one function of eq. (25)-(26) changes the numbers of `mesc run`
and of `mesc sweep` on the next run, equally, with no cache cleaning (docs/architecture.md)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd

import mesc
from mesc import _jit
from mesc.sweep import game_seed

SRC = Path(mesc.__file__).resolve().parent


def _mesc(pkg: Path, *args: str) -> None:
    env = dict(os.environ, PYTHONPATH=str(pkg))
    out = subprocess.run(
        [sys.executable, "-m", "mesc", *args], env=env, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr[-2000:]


def _numbers(pkg: Path, work: Path) -> tuple[float, float]:
    """Minimum pursuer-pursuer distance of game 0 of the sweep, by `mesc run` and by
    `mesc sweep` (the same game: the run takes the sweep's seed of game 0)."""
    work.mkdir(parents=True, exist_ok=True)
    scen = work / "g.toml"
    sc = mesc.shipped("PEG_random")
    mesc.dump_scenario(sc.replace(simulation=sc.simulation.replace(duration=3.0)), scen)
    _mesc(pkg, "run", str(scen), "--out", str(work / "run"), "--seed", str(game_seed(0, 0)),
          "--quiet")  # fmt: skip
    _mesc(pkg, "sweep", str(scen), "--count", "1", "--seed", "0", "--out", str(work / "sweep"))
    run = json.loads((work / "run" / "metrics.json").read_text())["min_pursuer_pursuer_m"]
    rows = pd.concat(pd.read_parquet(p) for p in sorted((work / "sweep").rglob("*.parquet")))
    return run, float(rows["min_pursuer_pursuer_m"].iloc[0])


def test_the_cache_directory_follows_every_source_file(tmp_path):
    pkg = tmp_path / "pkg" / "mesc"
    shutil.copytree(SRC, pkg, ignore=shutil.ignore_patterns("__pycache__"))
    before = _jit._source_hash(pkg.rglob("*.py"))
    assert before != _jit._source_hash(list(pkg.rglob("*.py"))[:-1])
    esc = pkg / "esc.py"
    text = esc.read_text().replace("    return d - delta\n", "    return 1.01 * (d - delta)\n")
    esc.write_text(text)
    assert _jit._source_hash(pkg.rglob("*.py")) != before


def test_editing_eq_25_26_changes_run_and_sweep_alike(tmp_path):
    """A copy of the package with ``attraction_repulsion`` (eq. 25-26) scaled by 1.01: its
    `mesc run` and `mesc sweep` agree with each other and differ from the original's; the
    copy's cache is its own (no cache was cleaned: the original's stays in use)."""
    original = _numbers(SRC.parent, tmp_path / "a")
    assert original[0] == original[1]
    pkg = tmp_path / "pkg"
    shutil.copytree(SRC, pkg / "mesc", ignore=shutil.ignore_patterns("__pycache__"))
    esc = pkg / "mesc" / "esc.py"
    text = esc.read_text()
    assert "    return d - delta\n" in text
    esc.write_text(text.replace("    return d - delta\n", "    return 1.01 * (d - delta)\n"))
    edited = _numbers(pkg, tmp_path / "b")
    assert edited[0] == edited[1]
    assert edited[0] != original[0]
