"""Where a cold compile's time goes: numba's compile events, per compiled function.

    MESC_CACHE_DIR=$(mktemp -d) PYTHONPATH=<tree>/src python benchmarks/compile_profile.py [SCENARIO]

Runs a 5 ms game of the shipped ``SCENARIO`` (default C1) once, from the cache given (an
empty one for a cold compile), and prints the time of the first ``simulate``, the time
spent in LLVM (numba's ``numba:llvm_lock`` event), the peak memory, and the 30 functions
that took longest, each with its own time (``self``: without the functions compiled
inside it) and with them (``total``).  Works on any tree of mesc (compare before/after
a change: docs/architecture.md#compile-time-and-the-cache).
"""

from __future__ import annotations

import collections
import json
import resource
import sys
import time

from numba.core import event as ev

stack: list = []
self_t: collections.Counter = collections.Counter()
total_t: collections.Counter = collections.Counter()
count: collections.Counter = collections.Counter()
llvm = [0.0]


class _Compiles(ev.Listener):
    def on_start(self, event):
        d = event.data["dispatcher"]
        stack.append([d.py_func.__qualname__, time.perf_counter(), 0.0])

    def on_end(self, event):
        name, t0, child = stack.pop()
        dt = time.perf_counter() - t0
        self_t[name] += dt - child
        total_t[name] += dt
        count[name] += 1
        if stack:
            stack[-1][2] += dt


class _Llvm(ev.Listener):
    def on_start(self, event):
        self.t0 = time.perf_counter()

    def on_end(self, event):
        llvm[0] += time.perf_counter() - self.t0


def main() -> None:
    ev.register("numba:compile", _Compiles())
    ev.register("numba:llvm_lock", _Llvm())
    import mesc
    from mesc.engine import simulate

    sc = mesc.shipped(sys.argv[1] if len(sys.argv) > 1 else "C1")
    sc = sc.replace(simulation=sc.simulation.replace(duration=0.05))
    t1 = time.perf_counter()
    simulate(sc)
    first = time.perf_counter() - t1
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss // 1024
    print(json.dumps({"first_s": round(first, 1), "llvm_lock_s": round(llvm[0], 1),
                      "n_compiles": sum(count.values()), "maxrss_MB": peak}))  # fmt: skip
    for n, t in self_t.most_common(30):
        print(f"{t:8.2f} self {total_t[n]:8.2f} total x{count[n]} {n}")


if __name__ == "__main__":
    main()
