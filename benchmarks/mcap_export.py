"""The MCAP export of a long recorded game: time and memory (issue #34's target).

    python benchmarks/mcap_export.py [--duration 200]

Runs C1 for ``--duration`` seconds recorded at every sample (C1's own: 200 s, 40,001
samples, 4 robots, 10 obstacles), writes its ``trajectory.nc`` into a temporary folder,
then times ``mesc.robotics.write_mcap`` of that folder (best of 3) and reports the peak
memory the export adds (the process's peak RSS before and after, on a fresh process the
trajectory loaded first).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

CHILD = r"""
import json, resource, sys, time
from mesc.robotics import write_mcap
from mesc.trajectory import load_trajectory
folder = sys.argv[1]
ds = load_trajectory(folder + "/trajectory.nc")
ds.load()
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
best = float("inf")
for i in range(3):
    t0 = time.perf_counter()
    path = write_mcap(ds, folder + f"/game{i}.mcap")
    best = min(best, time.perf_counter() - t0)
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps({"export_s": round(best, 2), "rss_before_MB": round(before),
                  "rss_peak_MB": round(after), "added_MB": round(after - before),
                  "file_MB": round(path.stat().st_size / 2**20, 1)}))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=200.0)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "c1"
        subprocess.run(
            [sys.executable, "-m", "mesc", "run", "C1", "--out", str(out), "--quiet",
             "--set", f"simulation.duration={args.duration}", "--set", "simulation.record_every=1"],
            check=True,
        )  # fmt: skip
        res = subprocess.run([sys.executable, "-c", CHILD, str(out)], check=True,
                             capture_output=True, text=True)  # fmt: skip
        print(res.stdout.strip())


if __name__ == "__main__":
    main()
