"""Compile the simulation drivers of some controller kinds into the on-disk cache.

Run by ``conftest.py`` before a parallel test session (``pytest -n N``): the test workers
would otherwise compile the same drivers at the same time.  Not a test module (no ``test_``
prefix).

Usage: ``python tests/warm_cache.py KIND [KIND ...]``.
"""

from __future__ import annotations

import sys
import time

from mesc.bench import compile_kind


def warm(kind: str) -> None:
    """Compile the drivers of ``kind`` (:func:`mesc.bench.compile_kind`: a game, a batch, the
    environments' stepping)."""
    compile_kind(kind)


def main(kinds: list[str]) -> None:
    for kind in kinds:
        t0 = time.perf_counter()
        warm(kind)
        print(f"warm_cache: {kind} in {time.perf_counter() - t0:.0f} s", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
