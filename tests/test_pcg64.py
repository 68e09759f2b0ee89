"""The compiled default generator against NumPy's, bit for bit."""

from __future__ import annotations

import numpy as np

from mesc._pcg64 import default_doubles, seed_states


def test_compiled_default_rng_doubles_equal_numpy_for_every_kind_of_seed():
    rng = np.random.default_rng(20261217)
    seeds = [0, 1, 2, 7, 255, 2**31 - 1, 2**32 - 1, 2**32, 2**32 + 1, 2**40 + 3, 2**62 + 5]
    seeds += [2**63 - 1]
    seeds += rng.integers(0, 2**31 - 1, 300).tolist() + rng.integers(0, 2**63 - 1, 300).tolist()
    got = default_doubles(seeds, 70)
    want = np.stack([np.random.default_rng(s).random(70) for s in seeds])
    assert np.array_equal(got, want)


def test_seed_states_are_numpys_pcg64_state_also_beyond_int64_in_order():
    seeds = [5, 2**64 + 9, 3, 2**63, 2**100, 0, 2**63 - 1]
    words = seed_states(seeds)
    for s, w in zip(seeds, words, strict=True):
        st = np.random.PCG64(s).state["state"]
        assert (int(w[0]) << 64 | int(w[1])) == st["state"]
        assert (int(w[2]) << 64 | int(w[3])) == st["inc"]
    got = default_doubles(seeds, 9)
    want = np.stack([np.random.default_rng(s).random(9) for s in seeds])
    assert np.array_equal(got, want)
