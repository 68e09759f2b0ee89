"""Engine benchmark: compiled batch vs plain-Python loop on the paper's game.

Run: ``.venv/bin/python benchmarks/bench_engine.py`` (same as ``mesc bench``).  Speed is
reported, never asserted: the machines are shared and noisy, so quote ratios measured in
one run.
"""

from mesc.bench import format_bench, run_bench

if __name__ == "__main__":
    print(format_bench(run_bench()))
