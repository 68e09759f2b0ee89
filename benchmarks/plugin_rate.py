"""Lane-major rate of plug-in controllers against the built-in MESC, in one run.

    python benchmarks/plugin_rate.py [--games 2000] [--steps 4000]

Kinds measured: ``mesc_pairwise`` (eq. 29-31 written as a plug-in: as costly as MESC) and,
when the example package is importable (``pip install -e examples/plugin``), ``khatib``.
Each kind's runs alternate with the built-in MESC's on the same games
(:func:`mesc.bench.run_bench` with ``controller``); the issue's target is a ratio of at
least 0.9.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import _mesc_pairwise  # noqa: E402,F401 - registers mesc_pairwise

from mesc.bench import format_bench, run_bench  # noqa: E402
from mesc.controllers import kinds, register_controller  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--games", type=int, default=2000)
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--kinds", nargs="+", default=["mesc_pairwise", "khatib"])
    args = ap.parse_args()
    if "khatib" not in kinds():
        try:  # the example's sources on the path, not installed: register it here
            import mesc_khatib
        except ImportError:
            pass
        else:
            register_controller(mesc_khatib.KHATIB)
    for kind in args.kinds:
        if kind not in kinds():
            print(f"{kind}: not installed, skipped")
            continue
        r = run_bench(
            args.games, args.steps, reference_steps=200, repeats=args.repeats, controller=kind
        )
        print(format_bench(r))
        print(f"{kind} / MESC lane-major rate: {r['controller_vs_mesc']:.3f}\n", flush=True)


if __name__ == "__main__":
    main()
