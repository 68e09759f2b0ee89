"""Figure, animation and frame benchmark (issue 14's numbers), all in one run.

Run: ``.venv/bin/python benchmarks/bench_figures.py [--pursuers 200 500]``.

* ``mesc run C1`` end to end, without and with ``--animate`` (fresh processes, alternated);
* ms per frame of :func:`mesc.envs.render.render_frame` at 400 x 400 (the environments'
  ``rgb_array``), on a state of the paper's game;
* a crowd of N pursuers, 5 s game recorded at every sample: time to draw the figures of
  ``mesc run`` and the child's own peak resident memory (``VmHWM``).
"""

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CROWD = """
import json, resource, sys, tempfile, time
import matplotlib; matplotlib.use("Agg")
import matplotlib.pyplot as plt
import mesc
from mesc import plotting as pl
n = int(sys.argv[1]); side = int(n ** 0.5 + 0.999)
ps = tuple(mesc.Pursuer((6.0 * (i % side), 6.0 * (i // side))) for i in range(n))
sc = mesc.Scenario(pursuers=ps, evaders=(mesc.Evader((3.0 * side, -15.0),
                   mesc.Schedule.constant((0.5, 0.0))),))
sc = sc.replace(simulation=sc.simulation.replace(duration=5.0, record_every=1))
t0 = time.perf_counter(); res = mesc.simulate(sc); t1 = time.perf_counter()
out = tempfile.mkdtemp()
for name, fig in pl.game_figures(res).items():
    fig.savefig(f"{out}/{name}.png", dpi=110); plt.close(fig)
t2 = time.perf_counter()
try:  # this process's own peak: ru_maxrss carries over exec the parent's peak (Linux)
    peak = next(int(ln.split()[1]) for ln in open("/proc/self/status") if ln.startswith("VmHWM:"))
except OSError:
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"pursuers": n, "simulate_s": round(t1 - t0, 2), "figures_s": round(t2 - t1, 2),
                  "peak_MB": round(peak / 1024)}))
"""


def _timed(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--pursuers", type=int, nargs="*", default=[200, 500])
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    import numpy as np

    import mesc
    from mesc.envs.render import render_frame

    mesc_cmd = [sys.executable, "-m", "mesc.cli", "run", "C1", "--quiet", "--out"]
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run(mesc_cmd + [f"{tmp}/warm"], check=True)  # compile / load the cache
        plain, anim = [], []
        for i in range(args.repeat):
            plain.append(_timed(mesc_cmd + [f"{tmp}/p{i}"]))
            anim.append(_timed(mesc_cmd + [f"{tmp}/a{i}", "--animate"]))
        movie = next(Path(f"{tmp}/a0").glob("animation.*")).name
    print(
        f"mesc run C1: {min(plain):.2f} s; with --animate ({movie}): {min(anim):.2f} s "
        f"(ratio {min(anim) / min(plain):.2f})"
    )
    sc = mesc.shipped("C1")
    res = mesc.simulate(sc.replace(simulation=sc.simulation.replace(duration=20.0)))
    b = res.batch
    kw = dict(
        obstacles=b.obs_pos[0],
        obstacle_radius=b.obs_radius[0],
        size=(400, 400),
        sensing_range=7.2,
        obstacle_ranges=((8.0, "δ_ik 8 m"), (7.55, "r_obs 7.55 m")),
        time=20.0,
    )
    pos, th = res.final_state[0, :, :2], res.final_state[0, :, 2]
    render_frame(pos, th, 3, **kw)
    ts = []
    for _ in range(200):
        t0 = time.perf_counter()
        render_frame(pos, th, 3, **kw)
        ts.append(time.perf_counter() - t0)
    print(f"render_frame 400x400: median {1e3 * np.median(ts):.2f} ms/frame")
    for n in args.pursuers:
        out = subprocess.run(
            [sys.executable, "-c", CROWD, str(n)], capture_output=True, text=True, check=True
        )
        print(json.loads(out.stdout.strip().splitlines()[-1]))


if __name__ == "__main__":
    main()
