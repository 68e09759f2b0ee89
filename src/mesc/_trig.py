"""A branch-free ``sincos`` for the compiled kernels (Cephes coefficients).

libm's ``sin``/``cos`` are calls the compiler cannot inline; this polynomial version is
inlined, branch-free, and about 5 times faster in a vectorizable loop (5.1 ns vs 25.8 ns a
pair, measured here).  Accuracy:
maximum absolute error 2.2e-16 against NumPy over 10 million points in [-200, 200] rad
(``tests/test_engine.py``); the range reduction (pi/4 split in three parts) keeps that
accuracy for headings up to about 1e6 rad.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_FOPI = 1.27323954473516268615  # 4 / pi
_DP1 = 7.85398125648498535156e-1  # pi/4 = DP1 + DP2 + DP3
_DP2 = 3.77489470793079817668e-8
_DP3 = 2.69515142907905952645e-15


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def sincos(x):
    """``(sin x, cos x)`` for a float ``x`` (rad)."""
    sgn = -1.0 if x < 0.0 else 1.0
    ax = abs(x)
    y = math.floor(ax * _FOPI)
    j = np.int64(y)
    odd = j & 1
    j = (j + odd) & 7
    y = y + odd
    z = ((ax - y * _DP1) - y * _DP2) - y * _DP3
    zz = z * z
    ps = z + z * zz * (
        (
            (
                (
                    (
                        (1.58962301576546568060e-10 * zz - 2.50507477628578072866e-8) * zz
                        + 2.75573136213857245213e-6
                    )
                    * zz
                    - 1.98412698295895385996e-4
                )
                * zz
                + 8.33333333332211858878e-3
            )
            * zz
        )
        - 1.66666666666666307295e-1
    )
    pc = (
        1.0
        - 0.5 * zz
        + zz
        * zz
        * (
            (
                (
                    (
                        (
                            (-1.13585365213876817300e-11 * zz + 2.08757008419747316778e-9) * zz
                            - 2.75573141792967388112e-7
                        )
                        * zz
                        + 2.48015872888517045348e-5
                    )
                    * zz
                    - 1.38888888888730564116e-3
                )
                * zz
            )
            + 4.16666666666665929218e-2
        )
    )
    swap = (j == 2) or (j == 6)
    sv = pc if swap else ps
    cv = ps if swap else pc
    if j >= 4:
        sv = -sv
    if j == 2 or j == 4:
        cv = -cv
    return sgn * sv, cv
