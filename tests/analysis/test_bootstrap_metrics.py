"""obe.analysis.aggregate's IQM and P(improvement) are rliable's, bit for bit (issue 37: the
bootstrap calls them 2,000 times per interval, so they replace rliable's scipy-based ones; the
committed summary tables must not change by a bit)."""
import numpy as np
import pytest
import rliable.metrics as rm
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from obe.analysis.aggregate import interquartile_mean as iqm, probability_of_improvement


def _bits(x) -> bytes:
    return np.float64(x).tobytes()


# few distinct values (many ties, the case where a rank sum and a direct count could part) and
# ordinary floats; one or two tasks; runs of different lengths
_values = st.one_of(st.integers(-3, 3).map(float),
                    st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False))
_shape = st.tuples(st.integers(1, 30), st.integers(1, 2))


@settings(max_examples=300, deadline=None)
@given(arrays(float, _shape, elements=_values))
def test_iqm_is_rliables(x):
    assert _bits(iqm(x)) == _bits(rm.aggregate_iqm(x))


@settings(max_examples=300, deadline=None)
@given(st.data())
def test_probability_of_improvement_is_rliables(data):
    n, k = data.draw(_shape)
    m = data.draw(st.integers(1, 30))
    x = data.draw(arrays(float, (n, k), elements=_values))
    y = x.copy() if data.draw(st.booleans()) and m == n else \
        data.draw(arrays(float, (m, k), elements=_values))
    assert _bits(probability_of_improvement(x, y)) == _bits(rm.probability_of_improvement(x, y))


def test_the_direct_count_is_the_definition():
    """Not only equal to rliable: P(X > Y) + P(X = Y) / 2, counted by hand."""
    x, y = np.array([[3.0], [1.0], [2.0]]), np.array([[2.0], [0.0]])
    # pairs: 3>2, 3>0, 1<2, 1>0, 2=2, 2>0 -> 4 wins and one tie out of 6
    assert probability_of_improvement(x, y) == pytest.approx(4.5 / 6)
    assert probability_of_improvement(x, x) == 0.5
    assert iqm(np.arange(8.0)) == np.mean([2, 3, 4, 5])


def test_nan_goes_to_rliable():
    x = np.array([[1.0], [np.nan]])
    assert np.isnan(probability_of_improvement(x, np.array([[0.0]]))) == \
        np.isnan(rm.probability_of_improvement(x, np.array([[0.0]])))
    assert np.isnan(iqm(x)) == np.isnan(rm.aggregate_iqm(x))
