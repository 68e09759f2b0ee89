"""NumPy's default generator, seeded and drawn in compiled code: the doubles of
``numpy.random.default_rng(seed)`` for many seeds at once.

``default_rng(seed)`` is ``Generator(PCG64(SeedSequence(seed)))``; building one costs
several microseconds of Python, which dominated restarting a thousand environments.  This
module transcribes NumPy's two algorithms (``numpy/random/bit_generator.pyx``:
``SeedSequence`` with its ``hashmix``/``mix`` and ``generate_state``; ``_pcg64.pyx`` and
``pcg64.h``: PCG64's XSL-RR output on the 128-bit LCG, seeded by ``pcg64_set_seed``) and
``Generator.random``'s ``(next64 >> 11) * 2**-53``.  A generator is its four 64-bit state
words ``(state high, state low, increment high, increment low)``: :func:`seed_states` seeds
them (NumPy's own seeding for seeds at or above 2**63), :func:`next_double` draws from them
in a kernel.  The tests compare it with NumPy bit for bit.
"""

from __future__ import annotations

import numpy as np

from ._jit import jit, kernel

_M32 = np.uint64(0xFFFFFFFF)


@kernel
def _mul32(a, b):
    return (a * b) & _M32


@kernel
def _hashmix(value, hash_const):
    """SeedSequence's ``hashmix``: the mixed value and the next hash constant (32-bit)."""
    value = value ^ hash_const
    hash_const = _mul32(hash_const, np.uint64(0x931E8875))
    value = _mul32(value, hash_const)
    return value ^ (value >> np.uint64(16)), hash_const


@kernel
def _mix(x, y):
    """SeedSequence's ``mix`` of two 32-bit words."""
    r = (_mul32(np.uint64(0xCA01F9DD), x) - _mul32(np.uint64(0x4973F715), y)) & _M32
    return r ^ (r >> np.uint64(16))


@kernel
def _mulhi64(a, b):
    """The high 64 bits of the 128-bit product of two 64-bit words."""
    a_lo, a_hi = a & _M32, a >> np.uint64(32)
    b_lo, b_hi = b & _M32, b >> np.uint64(32)
    hi_lo = a_hi * b_lo
    cross = ((a_lo * b_lo) >> np.uint64(32)) + (hi_lo & _M32) + a_lo * b_hi
    return (hi_lo >> np.uint64(32)) + (cross >> np.uint64(32)) + a_hi * b_hi


@kernel
def _add128(ah, al, bh, bl):
    lo = al + bl
    return ah + bh + (np.uint64(1) if lo < al else np.uint64(0)), lo


@kernel
def _lcg_step(sh, sl, ih, il):
    """PCG64's state step ``state * MULT + inc`` modulo 2**128, words (high, low)."""
    mh = np.uint64(2549297995355413924)
    ml = np.uint64(4865540595714422341)
    hi = _mulhi64(sl, ml) + sh * ml + sl * mh
    return _add128(hi, sl * ml, ih, il)


@kernel
def _seed(seed, pool, words):
    """PCG64's state words after ``SeedSequence(seed)`` seeding, ``seed`` (uint64) below
    2**63; ``pool`` (4,) and ``words`` (8,) uint64 are scratch (every entry written)."""
    # the seed's 32-bit words, least significant first (one word for a seed below 2**32)
    e0, e1 = seed & _M32, seed >> np.uint64(32)
    n_words = 2 if e1 != 0 else 1
    hc = np.uint64(0x43B0D7E5)
    for i in range(4):  # SeedSequence.mix_entropy, pool size 4
        v = e0 if i == 0 else (e1 if i < n_words else np.uint64(0))
        pool[i], hc = _hashmix(v, hc)
    for i_src in range(4):
        for i_dst in range(4):
            if i_src != i_dst:
                h, hc = _hashmix(pool[i_src], hc)
                pool[i_dst] = _mix(pool[i_dst], h)
    hb = np.uint64(0x8B51F9DD)
    for i in range(8):  # generate_state(4, uint64): eight 32-bit words
        v = pool[i % 4] ^ hb
        hb = _mul32(hb, np.uint64(0x58F38DED))
        v = _mul32(v, hb)
        words[i] = v ^ (v >> np.uint64(16))
    w0 = words[0] | (words[1] << np.uint64(32))
    w1 = words[2] | (words[3] << np.uint64(32))
    w2 = words[4] | (words[5] << np.uint64(32))
    w3 = words[6] | (words[7] << np.uint64(32))
    # pcg64_set_seed(state = (w0, w1), inc = (w2, w3)): inc <<= 1 | 1, step, add, step
    ih = (w2 << np.uint64(1)) | (w3 >> np.uint64(63))
    il = (w3 << np.uint64(1)) | np.uint64(1)
    sh, sl = _lcg_step(np.uint64(0), np.uint64(0), ih, il)
    sh, sl = _add128(sh, sl, w0, w1)
    sh, sl = _lcg_step(sh, sl, ih, il)
    return sh, sl, ih, il


@kernel
def next_double(sh, sl, ih, il):
    """The next double in [0, 1) of the generator ``(sh, sl, ih, il)`` (``Generator.random``):
    ``(state high, state low, double)``, the increment unchanged."""
    sh, sl = _lcg_step(sh, sl, ih, il)
    x = sh ^ sl
    rot = sh >> np.uint64(58)
    r = (x >> rot) | (x << ((np.uint64(64) - rot) & np.uint64(63)))
    return sh, sl, np.float64(r >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@jit
def _seed_all(seeds, out):
    pool = np.empty(4, dtype=np.uint64)
    words = np.empty(8, dtype=np.uint64)
    for b in range(seeds.shape[0]):
        sh, sl, ih, il = _seed(np.uint64(seeds[b]), pool, words)
        out[b, 0] = sh
        out[b, 1] = sl
        out[b, 2] = ih
        out[b, 3] = il


def seed_states(seeds) -> np.ndarray:
    """The state words ``(n, 4)`` uint64 of ``numpy.random.default_rng(seed)`` for each seed
    of ``seeds`` (non-negative integers): seeded in compiled code below 2**63, by NumPy's
    ``PCG64(seed)`` above."""
    arr = np.asarray(seeds).reshape(-1)
    out = np.empty((arr.shape[0], 4), dtype=np.uint64)
    if arr.dtype.kind == "i" and (arr >= 0).all():  # the usual case, without a Python loop
        _seed_all(arr.astype(np.int64), out)
        return out
    seeds = np.asarray(seeds, dtype=object).reshape(-1)
    n = seeds.shape[0]
    small = np.fromiter((0 <= s < 2**63 for s in seeds), dtype=bool, count=n)
    if small.any():
        part = np.empty((int(small.sum()), 4), dtype=np.uint64)
        _seed_all(seeds[small].astype(np.int64), part)
        out[small] = part
    mask = 2**64 - 1
    for i in np.flatnonzero(~small):
        st = np.random.PCG64(int(seeds[i])).state["state"]
        s, inc = int(st["state"]), int(st["inc"])
        out[i] = (s >> 64, s & mask, inc >> 64, inc & mask)
    return out


@jit
def _doubles(states, out):
    for b in range(out.shape[0]):
        sh, sl, ih, il = states[b, 0], states[b, 1], states[b, 2], states[b, 3]
        for k in range(out.shape[1]):
            sh, sl, out[b, k] = next_double(sh, sl, ih, il)


def default_doubles(seeds, width: int) -> np.ndarray:
    """The first ``width`` doubles of ``numpy.random.default_rng(seed)`` for each seed of
    ``seeds``, ``(n, width)`` (what :func:`next_double` draws from :func:`seed_states`)."""
    states = seed_states(seeds)
    out = np.empty((states.shape[0], int(width)))
    _doubles(states, out)
    return out
