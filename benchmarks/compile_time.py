"""Time to first result: what a user waits for, from an empty compile cache, in one run.

    python benchmarks/compile_time.py [--src SRC]

Each line is a fresh process (``SRC`` first on ``sys.path``, default this checkout's
``src``), all of them sharing one new, empty ``MESC_CACHE_DIR``, in this order:

1. ``mesc run C1`` (5 s game) with the cache empty, then again (cached);
2. the same from a copy of the package whose ``cli.py`` was edited (no compiled code:
   nothing should compile);
3. ``mesc run C1`` with ``controller.kind = robust`` (a further built-in kind: the
   shared stages are cached), then again;
4. a pairwise plug-in registered in Python (docs/plugins.md, section 4) playing the same
   game, then again, then with one constant of its law edited.

Printed: wall time and peak memory of each process, and the compile lines mesc printed.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PLUGIN = """
import math
from dataclasses import dataclass
from mesc.plugins import rows

@dataclass(frozen=True)
class LawParams:
    gain: float = 1.0

K = rows(LawParams)

def target(x, y, vx, vy, tx, ty, tvx, tvy, d, t, p):
    return tvx - p[K.gain] * GAIN * (x - tx) * (d - 3.0), tvy - p[K.gain] * GAIN * (y - ty) * (d - 3.0)

def neighbour(x, y, xj, yj, d, p):
    return 0.1 * (x - xj) * (2.0 - d) if d < 2.0 else 0.0, 0.1 * (y - yj) * (2.0 - d) if d < 2.0 else 0.0

def obstacle(x, y, ox, oy, d, radius, p):
    return 0.0, 0.0
"""

GAME = r"""
import sys, mesc
sys.path.insert(0, sys.argv[1])
import law
mesc.register_controller("law", law.LawParams, law.target, law.neighbour, law.obstacle)
sc = mesc.shipped("C1")
sc = sc.replace(simulation=sc.simulation.replace(duration=5.0))
import dataclasses
sc = sc.replace(controller=dataclasses.replace(sc.controller, kind="law", options=None))
r = mesc.simulate(sc)
print(float(r.minima[0, 0]))
"""


def _timed(cmd: list[str], env: dict, label: str) -> dict:
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    t0 = time.perf_counter()
    out = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    if out.returncode != 0:
        raise SystemExit(f"{label} failed:\n{out.stderr[-3000:]}")
    lines = [ln for ln in out.stderr.splitlines() if ln.startswith("mesc: compiled")]
    print(
        f"| {label} | {wall:.1f} s | {peak / 1024:.0f} MB{' (max so far)' if peak == before else ''} "
        f"| {len(lines)} |",
        flush=True,
    )
    for ln in lines:
        print(f"|   | | | {ln.removeprefix('mesc: ')} |", flush=True)
    return {"wall": wall}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--src", default=str(Path(__file__).resolve().parents[1] / "src"))
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="mesc-first-") as work:
        work_p = Path(work)
        env = dict(os.environ, MESC_CACHE_DIR=str(work_p / "cache"), PYTHONPATH=args.src)
        c1 = work_p / "c1.toml"
        subprocess.run(
            [sys.executable, "-c",
             "import mesc, sys; sc = mesc.shipped('C1'); "
             "mesc.dump_scenario(sc.replace(simulation=sc.simulation.replace(duration=5.0)), sys.argv[1])",
             str(c1)], env=env, check=True,
        )  # fmt: skip
        run = [sys.executable, "-m", "mesc", "run", str(c1), "--force", "--out"]
        print("| step | wall | peak memory | pieces compiled |\n|---|---|---|---|")
        _timed([*run, str(work_p / "a")], env, "mesc run C1, empty cache")
        _timed([*run, str(work_p / "a")], env, "mesc run C1, cached")
        copy = work_p / "copy"
        shutil.copytree(Path(args.src) / "mesc", copy / "mesc",
                        ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
        cli = copy / "mesc" / "cli.py"
        cli.write_text(
            cli.read_text().replace("import argparse\n", "import argparse  # edited\n", 1)
        )
        _timed([*run, str(work_p / "a")], dict(env, PYTHONPATH=str(copy)),
               "mesc run C1, cli.py edited (a copy elsewhere)")  # fmt: skip
        robust = [*run, str(work_p / "b"), "--set", "controller.kind=robust"]
        _timed(robust, env, "mesc run C1 --set controller.kind=robust (a further kind)")
        _timed(robust, env, "the same, cached")
        law = work_p / "law.py"
        law.write_text(PLUGIN.replace("GAIN", "1.0"))
        game = [sys.executable, "-c", GAME, str(work_p)]
        _timed(game, env, "plug-in kind (Python), first game")
        _timed(game, env, "plug-in kind, again")
        law.write_text(PLUGIN.replace("GAIN", "1.05"))
        _timed(game, env, "plug-in kind, one constant of its law edited")


if __name__ == "__main__":
    main()
