"""Uniform-time check of recorded data (property-based)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from piezocantilever.estimation.base import uniform_time


@settings(max_examples=60, deadline=None)
@given(t0=st.floats(-1.0, 1.0), dt=st.floats(1e-9, 1e-2), n=st.integers(2, 500))
def test_uniform_grids_are_accepted(t0, dt, n):
    t, d = uniform_time(t0 + dt * np.arange(n))
    assert d == pytest.approx(dt, rel=1e-6)


@settings(max_examples=60, deadline=None)
@given(dt=st.floats(1e-8, 1e-3), n=st.integers(5, 300), k=st.integers(1, 3),
       jitter=st.floats(0.01, 0.4))
def test_a_displaced_sample_is_refused(dt, n, k, jitter):
    t = dt * np.arange(n)
    t[k] += jitter * dt
    with pytest.raises(ValueError, match="not uniformly sampled"):
        uniform_time(t)
