"""The permutation tests of obe.analysis.homogeneity (issue 34 item 2) on groups whose answer is
known: one distribution gives large p values, a shifted group a small one."""
import numpy as np
import pandas as pd
import pytest
from scipy import stats

from obe.analysis.homogeneity import _chi2, fisher_2x2, homogeneity


def _scores(groups):
    rows = []
    for name, (saw, curve) in groups.items():
        rows += [{"group": name, "algo": "odqn", "seed": i, "curve": c, "saw_max": bool(s)}
                 for i, (s, c) in enumerate(zip(saw, curve))]
    return pd.DataFrame(rows)


def test_the_chi_square_is_pearsons():
    a, b = np.array([1, 1, 0, 0, 0.]), np.array([1, 0, 0, 0, 0, 0.])
    table = [[2, 3], [1, 5]]
    assert _chi2(a, b) == pytest.approx(stats.chi2_contingency(table, correction=False)[0])


def test_exchangeable_groups_are_not_rejected_and_a_shifted_one_is():
    rng = np.random.default_rng(0)
    same = {f"g{k}": (rng.random(20) < 0.3, rng.normal(0, 1, 20)) for k in range(5)}
    h = homogeneity(_scores(same), 2000, 0)
    assert h.p_saw_max > 0.05 and h.p_curve > 0.05
    assert list(h.groups.n) == [20] * 5
    shifted = dict(same, g5=(np.ones(20, bool), rng.normal(3, 1, 20)))
    h = homogeneity(_scores(shifted), 2000, 0)
    assert h.p_saw_max < 0.01 and h.p_curve < 0.01


def test_the_tests_are_seeded():
    rng = np.random.default_rng(1)
    groups = {f"g{k}": (rng.random(20) < 0.2, rng.normal(0, 1, 20)) for k in range(3)}
    a, b = (homogeneity(_scores(groups), 500, 7) for _ in range(2))
    assert (a.p_saw_max, a.p_curve) == (b.p_saw_max, b.p_curve)


def test_one_group_is_refused():
    with pytest.raises(ValueError, match="two groups"):
        homogeneity(_scores({"g": ([True, False], [0.0, 1.0])}), 100, 0)


def test_fisher_of_the_issue():
    """Issue 34: 7 of 20 against 9 of 100 is Fisher p ~ 0.006."""
    assert fisher_2x2(7, 20, 9, 100) == pytest.approx(0.0056, abs=5e-4)
