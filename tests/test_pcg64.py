"""The compiled default generator against NumPy's, bit for bit."""

from __future__ import annotations

import numpy as np

from mesc._pcg64 import default_doubles, pcg64_doubles


def test_compiled_default_rng_doubles_equal_numpy_for_every_kind_of_seed():
    rng = np.random.default_rng(20261217)
    seeds = [0, 1, 2, 7, 255, 2**31 - 1, 2**32 - 1, 2**32, 2**32 + 1, 2**40 + 3, 2**62 + 5]
    seeds += [2**63 - 1]
    seeds += rng.integers(0, 2**31 - 1, 300).tolist() + rng.integers(0, 2**63 - 1, 300).tolist()
    out = np.empty((len(seeds), 70))
    pcg64_doubles(np.array(seeds, dtype=np.int64), out)
    want = np.stack([np.random.default_rng(s).random(70) for s in seeds])
    assert np.array_equal(out, want)


def test_seeds_beyond_int64_are_drawn_by_numpy_in_order():
    seeds = [5, 2**64 + 9, 3, 2**63, 2**100]
    got = default_doubles(seeds, 9)
    want = np.stack([np.random.default_rng(s).random(9) for s in seeds])
    assert np.array_equal(got, want)
