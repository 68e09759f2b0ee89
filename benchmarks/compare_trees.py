"""Compare the engine of two source trees in one run, alternating (before/after a change).

    python benchmarks/compare_trees.py OLD_SRC NEW_SRC [--rounds 2]

``OLD_SRC`` and ``NEW_SRC`` are ``src`` folders of two checkouts (e.g. a ``git worktree``
of the commit before the change).  Each measurement runs in a fresh process of this Python
with that tree first on ``sys.path``, compile caches warm (a first call is made and not
timed), the two trees taking turns so that both see the same machine load:

* the batch rate: 1,024 PEG games x 2,000 steps in ``simulate`` (blocks of 64 games);
* the single-game rate: the same games one at a time (``block=1``, or the old per-game
  kernel ``lanes=False``);
* a recorded 100 s paper game (C1, every sample recorded), wall time of ``simulate``;
* with ``--envs``, the batched environment's env-steps/s at B = 1 and B = 1,024
  (``mesc.bench.env_rate``, one 5 ms sample per step).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

CHILD = r"""
import json, time
import mesc
from mesc.bench import _games
from mesc.engine import simulate
import inspect
params = inspect.signature(simulate).parameters
single = {"block": 1} if "block" in params else {"lanes": False}
batch = _games(1024, 2000)
simulate(batch, check=False)
simulate(batch, check=False, **single)
def best(f, n=3):
    b = float("inf")
    for _ in range(n):
        t0 = time.perf_counter(); f(); b = min(b, time.perf_counter() - t0)
    return b
lane = 1024 * 2000 / best(lambda: simulate(batch, check=False))
one = 1024 * 2000 / best(lambda: simulate(batch, check=False, **single), 2)
c1 = mesc.shipped("C1")
c1 = c1.replace(simulation=c1.simulation.replace(duration=100.0, record_every=1))
simulate(c1)
rec = best(lambda: simulate(c1))
out = {"lane": lane, "single": one, "recorded_c1_100s": rec}
if ENVS:
    from mesc.bench import env_rate
    for b in (1, 1024):
        env_rate(b, 1, 0.5)
        out[f"env_b{b}"] = max(env_rate(b, 1, 1.0)["env_steps_per_s"] for _ in range(2))
print(json.dumps(out))
"""


def measure(src: str, envs: bool = False) -> dict:
    env = dict(os.environ, PYTHONPATH=src)
    out = subprocess.run(
        [sys.executable, "-c", f"ENVS = {envs}\n" + CHILD], env=env, capture_output=True,
        text=True, check=True,
    )  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--envs", action="store_true", help="the batched environments too")
    args = ap.parse_args()
    rows = []
    for r in range(args.rounds):
        for name, src in (("old", args.old), ("new", args.new)):
            m = measure(src, args.envs)
            rows.append((r, name, m))
            print(
                f"round {r} {name}: batch {m['lane'] / 1e6:.2f} M, single game "
                f"{m['single'] / 1e6:.2f} M scenario-steps/s, recorded C1 100 s "
                f"{m['recorded_c1_100s']:.3f} s"
                + "".join(f", {k} {m[k]:,.0f} env-steps/s" for k in m if k.startswith("env_")),
                flush=True,
            )
    for key in rows[0][2]:
        old = [m[key] for _, n, m in rows if n == "old"]
        new = [m[key] for _, n, m in rows if n == "new"]
        print(f"{key}: new/old = {sum(new) / sum(old):.3f} (mean of {args.rounds} rounds)")


if __name__ == "__main__":
    main()
