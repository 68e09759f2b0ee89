"""NumPy's default generator, seeded and drawn in compiled code: the first doubles of
``numpy.random.default_rng(seed)`` for many seeds at once.

``default_rng(seed)`` is ``Generator(PCG64(SeedSequence(seed)))``; building one costs
several microseconds of Python, which dominated restarting a thousand environments.  This
module transcribes NumPy's two algorithms (``numpy/random/bit_generator.pyx``:
``SeedSequence`` with its ``hashmix``/``mix`` and ``generate_state``; ``_pcg64.pyx`` and
``pcg64.h``: PCG64's XSL-RR output on the 128-bit LCG, seeded by ``pcg64_set_seed``) and
``Generator.random``'s ``(next64 >> 11) * 2**-53``.  The tests compare it with NumPy bit for
bit; seeds at or above 2**63 are left to NumPy (:func:`default_doubles`).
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


@jit
def pcg64_doubles(seeds, out):
    """``out[b] = numpy.random.default_rng(seeds[b]).random(out.shape[1])`` for every ``b``.

    ``seeds`` (n,) int64, each in [0, 2**63); ``out`` (n, M) float64, written."""
    pool = np.zeros(4, dtype=np.uint64)
    words = np.zeros(8, dtype=np.uint64)
    for b in range(out.shape[0]):
        s = np.uint64(seeds[b])
        # the seed's 32-bit words, least significant first (one word for a seed below 2**32)
        e0, e1 = s & _M32, s >> np.uint64(32)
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
        for k in range(out.shape[1]):
            sh, sl = _lcg_step(sh, sl, ih, il)
            x = sh ^ sl
            rot = sh >> np.uint64(58)
            r = (x >> rot) | (x << ((np.uint64(64) - rot) & np.uint64(63)))
            out[b, k] = np.float64(r >> np.uint64(11)) * (1.0 / 9007199254740992.0)


def default_doubles(seeds, width: int) -> np.ndarray:
    """The first ``width`` doubles of ``numpy.random.default_rng(seed)`` for each seed of
    ``seeds``, ``(n, width)``: compiled (:func:`pcg64_doubles`) for seeds below 2**63,
    NumPy for larger ones."""
    seeds = [int(s) for s in seeds]
    out = np.empty((len(seeds), int(width)))
    small = [i for i, s in enumerate(seeds) if 0 <= s < 2**63]
    if small:
        part = np.empty((len(small), int(width)))
        pcg64_doubles(np.array([seeds[i] for i in small], dtype=np.int64), part)
        out[small] = part
    for i, s in enumerate(seeds):
        if not 0 <= s < 2**63:
            out[i] = np.random.default_rng(s).random(int(width))
    return out
