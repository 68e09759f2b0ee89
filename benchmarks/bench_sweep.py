"""End-to-end sweep benchmark: wall time and peak memory of `mesc sweep` in a fresh process.

Run: ``.venv/bin/python benchmarks/bench_sweep.py [--games 10000] [--duration 100]``.
Start-up and compilation (cached after the first run) are included, as a user sees them.
Peak memory is the child's maximum resident set size.
"""

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--games", type=int, default=10_000)
    ap.add_argument("--duration", type=float, default=100.0)
    ap.add_argument("--chunk-size", type=int, default=2000)
    args = ap.parse_args()
    import mesc

    with tempfile.TemporaryDirectory() as tmp:
        sc = mesc.shipped("PEG_random")
        path = Path(tmp) / "peg.toml"
        mesc.dump_scenario(
            sc.replace(simulation=sc.simulation.replace(duration=args.duration)), path
        )
        cmd = [sys.executable, "-m", "mesc.cli", "sweep", str(path), "--count", str(args.games),
               "--out", str(Path(tmp) / "out"), "--chunk-size", str(args.chunk_size), "--quiet"]  # fmt: skip
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True)
        wall = time.perf_counter() - t0
        peak_mib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    steps = args.games * round(args.duration / 0.005)
    print(f"{args.games} games x {args.duration:g} s: {wall:.1f} s end to end, "
          f"{steps / wall / 1e6:.2f} M scenario-steps/s overall, peak RSS {peak_mib:.0f} MiB")  # fmt: skip


if __name__ == "__main__":
    main()
