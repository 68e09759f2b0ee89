"""No stale code, and no needless compiling: the cache is keyed by the code a function reaches
(mesc._jit.code_key).  Editing the one function of eq. (25)-(26) changes the numbers of
`mesc run` and of `mesc sweep` on the next run, equally, with no cache cleaning; an edit
elsewhere recompiles only what reaches it (docs/architecture.md)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd

import mesc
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


KEYS = r"""
import json
from mesc import _jit, driver
out = {}
for kind in ("modified", "robust", "true_esc", "pure_pursuit", "apollonius"):
    pieces = (*driver.compiled(kind), driver.compiled_single(kind),
              driver.control_stage(kind, 0), driver.control_stage(kind, 1))
    for fn in pieces:
        out[fn.py_func.__qualname__] = _jit.code_key(fn)
print(json.dumps(out))
"""


def _keys(pkg: Path) -> dict:
    """The cache keys of every driver function of the built-in kinds (no compiling)."""
    env = dict(os.environ, PYTHONPATH=str(pkg))
    out = subprocess.run(
        [sys.executable, "-c", KEYS], env=env, capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def _edited(tmp_path: Path, name: str, file: str, old: str, new: str) -> Path:
    pkg = tmp_path / name
    shutil.copytree(SRC, pkg / "mesc", ignore=shutil.ignore_patterns("__pycache__"))
    path = pkg / "mesc" / file
    text = path.read_text()
    assert old in text, (file, old)
    path.write_text(text.replace(old, new, 1))
    return pkg


def test_the_cache_key_is_the_code_a_function_reaches(tmp_path):
    """The rules of mesc._jit.code_key, on the drivers of every built-in kind: a copy of
    the package elsewhere has the same keys (a second checkout shares the cache); an edit
    of a module without compiled code (the CLI) changes none; an edit of one kind's law
    changes that kind's controller only; an edit of a shared stage (the integrator)
    changes the shared loops; a docstring edit changes none."""
    here = _keys(SRC.parent)
    # 5 kinds x (the controller for blocks of any size and of one game), and what every
    # kind shares: the observation, the baseline commands, the loops (blocks, one game)
    assert len(here) == 5 * 2 + 4 and len(set(here.values())) == len(here)
    assert _keys(_edited(tmp_path, "same", "cli.py", "", "")) == here
    cli = _edited(tmp_path, "cli", "cli.py", "import argparse\n", "import argparse  # x\nX = 1\n")
    assert _keys(cli) == here
    doc = _edited(tmp_path, "doc", "autopilot.py", '"""', '"""Edited. ')
    assert _keys(doc) == here
    robust = _keys(
        _edited(
            tmp_path, "robust", "robust.py", "import math\n", "import math\nimport math as _m\n"
        )
    )
    assert robust == here  # a module-level line the law does not read
    with_law = _edited(tmp_path, "law", "robust.py", "math.sqrt(", "1.0000001 * math.sqrt(")
    changed = {k for k, v in _keys(with_law).items() if v != here[k]}
    assert changed and all("robust" in k for k in changed), changed
    shared = _edited(tmp_path, "shared", "integrate.py", "0.5 * ", "0.5000001 * ")
    changed = {k for k, v in _keys(shared).items() if v != here[k]}
    # the plant is stepped in the loops, not in the observation, the commands or the
    # controllers
    assert changed == {"drive", "drive1"}, sorted(changed)


def test_an_edit_of_a_module_without_compiled_code_recompiles_nothing(tmp_path):
    """`mesc run` from a copy of the package whose CLI is edited: no compile message (every
    piece is loaded from the cache the original filled)."""
    sc = mesc.shipped("C1")
    scen = tmp_path / "c1.toml"
    mesc.dump_scenario(sc.replace(simulation=sc.simulation.replace(duration=0.5)), scen)
    env = dict(os.environ)
    first = subprocess.run(
        [sys.executable, "-m", "mesc", "run", str(scen), "--out", str(tmp_path / "a")],
        env=dict(env, PYTHONPATH=str(SRC.parent)), capture_output=True, text=True,
    )  # fmt: skip
    assert first.returncode == 0, first.stderr[-2000:]
    pkg = _edited(tmp_path, "cli", "cli.py", "import argparse\n", "import argparse  # x\nX = 1\n")
    again = subprocess.run(
        [sys.executable, "-m", "mesc", "run", str(scen), "--out", str(tmp_path / "b")],
        env=dict(env, PYTHONPATH=str(pkg)), capture_output=True, text=True,
    )  # fmt: skip
    assert again.returncode == 0, again.stderr[-2000:]
    assert "mesc: compiled" not in again.stderr, again.stderr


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


def test_a_plug_in_helper_module_is_part_of_the_key(tmp_path):
    """A law that calls a compiled helper through its module (``h.f``) has a key that
    changes when the helper is edited (the module's attributes the law names are hashed:
    any module but the libraries numba implements itself)."""
    code = (
        "import sys; sys.path.insert(0, sys.argv[1])\n"
        "import law\n"
        "from mesc import _jit\n"
        "print(_jit.code_key(_jit.kernel(law.term)))\n"
    )
    (tmp_path / "law.py").write_text(
        "import helper as h\n\ndef term(x):\n    return h.f(x) + 1.0\n"
    )

    def key(body: str) -> str:
        (tmp_path / "helper.py").write_text(
            f"from numba import njit\n\n@njit\ndef f(x):\n    return {body}\n"
        )
        out = subprocess.run(
            [sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True,
            check=True, env=dict(os.environ, PYTHONDONTWRITEBYTECODE="1"),
        )  # fmt: skip
        return out.stdout.strip().splitlines()[-1]

    assert key("2.0 * x") == key("2.0 * x")
    assert key("2.0 * x") != key("2.5 * x")


def test_a_kernel_handed_a_dispatcher_recompiles_in_another_process(tmp_path):
    """A kernel with a dispatcher among its argument types (as the stages are handed the
    motion dispatch) has cache entries another process cannot match nor pickle again:
    the second process, whose caller's code differs, compiles it and saves it anyway
    (it failed with ``ReferenceError: underlying object has vanished``)."""
    (tmp_path / "mod.py").write_text(
        "from mesc._jit import jit, kernel, specialise\n\n"
        "def _g(x):\n    return x + ONE\n\n"
        "g = specialise(_g, 'g_made', inline=True, ONE=1.0)  # made, as the motion dispatch\n\n"
        "@kernel\ndef apply(F, x):\n    return F(x)\n\n"
        "@jit\ndef top(x):\n    return apply(g, x) * SCALE\n\n"
        "SCALE = float(open(__file__.replace('mod.py', 'scale.txt')).read())\n"
    )
    code = "import sys; sys.path.insert(0, sys.argv[1]); import mod; print(mod.top(1.0))"
    # numba keeps the last 128 dispatchers it unpickles alive: none here, so that the
    # first process's entry loses its dispatcher at once, as it does in a large cache
    env = dict(os.environ, MESC_CACHE_DIR=str(tmp_path / "cache"), NUMBA_FUNCTION_CACHE_SIZE="0")
    for scale, want in (("2.0", 4.0), ("3.0", 6.0)):
        (tmp_path / "scale.txt").write_text(scale)
        out = subprocess.run(
            [sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True,
            env=env,
        )  # fmt: skip
        assert out.returncode == 0, out.stderr[-1500:]
        assert float(out.stdout.strip().splitlines()[-1]) == want
