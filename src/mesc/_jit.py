"""The one place that decides how kernels are compiled."""

from __future__ import annotations

from numba import njit

#: Decorator for scalar kernels: compiled once, cached on disk, no fast-math (bit-stable).
kernel = njit(cache=True, nogil=True)
