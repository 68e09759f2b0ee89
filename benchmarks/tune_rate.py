"""What a trial of ``mesc tune`` costs beside a ``mesc sweep`` of the same games.

    python benchmarks/tune_rate.py [--games 500] [--rounds 3]

Alternating in one process (caches warm): a sweep of ``--games`` games of PEG_random
(``mesc.sweep.run_sweep``, one worker, into a temporary folder) and a study of one trial of
the same games (``mesc.tune.run_study``, SQLite storage), best of ``--rounds``; prints both
times and their ratio (issue #32's target: at most 1.2).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from mesc import shipped
from mesc.sweep import SweepSpec, run_sweep
from mesc.tune import Parameter, TuneSpec, run_study


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--games", type=int, default=500)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    sc = shipped("PEG_random")
    spec = TuneSpec((Parameter("controller.k_at", 1e-4, 1e-2, log=True),),
                    (("success", "maximize"),), games=args.games, trials=1)  # fmt: skip
    sweep_t, trial_t = [], []
    with tempfile.TemporaryDirectory() as tmp:
        run_study(sc, spec, f"sqlite:///{tmp}/warm.db")  # compile or load, warm up
        for r in range(args.rounds):
            t0 = time.perf_counter()
            run_sweep(SweepSpec(sc, args.games, 0, chunk_size=args.games), Path(tmp) / f"s{r}")
            sweep_t.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            run_study(sc, spec, f"sqlite:///{tmp}/t{r}.db")
            trial_t.append(time.perf_counter() - t0)
    s, t = min(sweep_t), min(trial_t)
    print(f"sweep of {args.games} games: {s:.2f} s; a trial of the same games: {t:.2f} s; "
          f"trial / sweep = {t / s:.3f}")  # fmt: skip


if __name__ == "__main__":
    main()
