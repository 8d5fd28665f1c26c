"""The OBE operator: limits, stability, beliefs, KL, bonus, moments."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from obe.operators import bonus, beliefs, central_moment, check_eta, kl_to_uniform, log_mean_exp

ens = arrays(np.float64, st.integers(2, 12), elements=st.floats(-50, 50))


def test_eta_limits():
    x = np.array([1.0, 2.0, 4.0])
    assert log_mean_exp(x, 0.0) == pytest.approx(x.mean())
    assert log_mean_exp(x, 1e-9) == pytest.approx(x.mean(), abs=1e-6)
    assert log_mean_exp(x, 1e4) == pytest.approx(x.max(), abs=1e-3)  # max - log(M)/eta


def test_no_overflow_large_eta_q():
    x = np.array([1e3, 999.0, -1e3])
    v = log_mean_exp(x, 1e3)
    assert np.isfinite(v) and v == pytest.approx(1e3 - np.log(3) / 1e3)
    assert np.isfinite(beliefs(x, 1e3)).all()


@given(ens, st.floats(0.01, 100))
@settings(max_examples=100, deadline=None)
def test_bonus_nonnegative_and_bounded(x, eta):
    u = bonus(x, eta)
    assert u >= 0
    assert u <= x.max() - x.mean() + 1e-9


def test_bonus_zero_for_identical_members():
    assert bonus(np.full(7, 3.3), 10.0) == pytest.approx(0.0, abs=1e-12)


def test_beliefs_and_kl():
    x = np.array([0.0, 1.0, 2.0])
    b = beliefs(x, 2.0)
    assert b.sum() == pytest.approx(1.0)
    assert b == pytest.approx(np.exp(2 * x) / np.exp(2 * x).sum())
    assert kl_to_uniform(np.full(4, 0.25)) == pytest.approx(0.0)
    assert kl_to_uniform(np.array([1.0, 0, 0, 0])) == pytest.approx(np.log(4))


def test_central_moment():
    x = np.array([1.0, 2.0, 6.0])
    assert central_moment(x, 2) == pytest.approx(x.var())
    assert central_moment(x, 3) == pytest.approx(((x - 3) ** 3).mean())


@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf")])
def test_bad_eta(bad):
    with pytest.raises(ValueError, match="eta must be a finite number >= 0"):
        check_eta(bad)
