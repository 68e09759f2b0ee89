"""The polynomial sincos of the kernels against NumPy."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from mesc._trig import sincos


def test_sincos_matches_numpy_on_a_dense_grid():
    x = np.linspace(-200.0, 200.0, 400_001)
    s = np.array([sincos(v)[0] for v in x[::97]])
    c = np.array([sincos(v)[1] for v in x[::97]])
    assert np.max(np.abs(s - np.sin(x[::97]))) <= 4.5e-16
    assert np.max(np.abs(c - np.cos(x[::97]))) <= 4.5e-16


@given(st.floats(min_value=-1e5, max_value=1e5, allow_nan=False))
def test_sincos_property(x):
    s, c = sincos(x)
    assert abs(s - np.sin(x)) <= 1e-15 * max(1.0, abs(x) / 100.0)
    assert abs(c - np.cos(x)) <= 1e-15 * max(1.0, abs(x) / 100.0)
    assert abs(s * s + c * c - 1.0) <= 4.5e-16
