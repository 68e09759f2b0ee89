"""Where a cold compile's LLVM time goes: numba's code libraries, per phase and function.

    MESC_CACHE_DIR=$(mktemp -d) PYTHONPATH=<tree>/src python benchmarks/compile_llvm.py

Times, during a 10 ms C1 game from the cache given (an empty one: a cold compile), each
code library's function-level optimisation (``O-functions``), its module optimisation after
its callees are linked in (``O3-module``), its machine code (``codegen``) and its cache
serialisation, and prints the totals and the 25 largest.  The rest of the first
``simulate`` is numba's own typing and lowering
(docs/architecture.md#compile-time-and-the-cache).
"""

from __future__ import annotations

import collections
import time

from numba.core import codegen as cg

spent: collections.Counter = collections.Counter()


def _timed(cls, name: str, phase: str) -> None:
    orig = getattr(cls, name)

    def timed(self, *args, **kwargs):
        t0 = time.perf_counter()
        try:
            return orig(self, *args, **kwargs)
        finally:
            spent[phase, self.name.split(".")[-1][:40]] += time.perf_counter() - t0

    setattr(cls, name, timed)


def main() -> None:
    _timed(cg.CPUCodeLibrary, "_optimize_functions", "O-functions")
    _timed(cg.CPUCodeLibrary, "_optimize_final_module", "O3-module")
    _timed(cg.JITCodeLibrary, "_finalize_specific", "codegen")
    _timed(cg.CPUCodeLibrary, "serialize_using_object_code", "serialize")
    import mesc

    sc = mesc.shipped("C1")
    sc = sc.replace(simulation=sc.simulation.replace(duration=0.01))
    t0 = time.perf_counter()
    mesc.simulate(sc)
    total = time.perf_counter() - t0
    phases: collections.Counter = collections.Counter()
    for (phase, _), sec in spent.items():
        phases[phase] += sec
    print(f"first simulate {total:.1f} s;", ", ".join(f"{k} {v:.1f} s" for k, v in phases.items()))
    for (phase, name), sec in spent.most_common(25):
        print(f"{sec:7.2f} s  {phase:12s} {name}")


if __name__ == "__main__":
    main()
