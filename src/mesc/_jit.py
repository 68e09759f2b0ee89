"""The one place that decides how kernels are compiled."""

from __future__ import annotations

from numba import njit

#: Decorator for scalar kernels: compiled once, cached on disk, no fast-math (bit-stable).
#: ``error_model="numpy"``: a float division by zero gives inf/nan (caught by the engine's
#: divergence check) instead of a Python exception, which keeps branches out of the loops.
kernel = njit(cache=True, nogil=True, error_model="numpy", inline="always")
