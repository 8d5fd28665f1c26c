"""obe.analysis.deep_pairs: the deep finals' paired differences and their verdicts (issue 35)."""
import numpy as np
import pandas as pd
import pytest

from obe.analysis.deep_pairs import COLUMNS, pairs_markdown, pairs_table
from obe.analysis.statistics import BETTER, NOT_SHOWN, WORSE


def _scores(shift: dict, noise: float = 1.0, n: int = 40, env: str = "acrobot",
            seeds=None) -> pd.DataFrame:
    """Per-seed scores: a seed's common level plus each algo's shift plus independent noise."""
    rng = np.random.default_rng(3)
    level = rng.normal(0, 50, n)  # seed-to-seed spread that the pairing removes
    rows = []
    for algo, d in shift.items():
        e = rng.normal(0, noise, n)
        for i, s in enumerate(seeds or range(n)):
            rows.append(dict(env=env, algo=algo, seed=s, auc=level[i] + d + e[i],
                             final_return=level[i] + d + e[i] + 1.0))
    return pd.DataFrame(rows)


def test_verdicts_follow_the_paired_difference_not_the_spread_of_levels():
    t = pairs_table(_scores({"odqn": 0.0, "bdqn": 0.0, "dqn": 5.0}), {"acrobot": 2.0}, 0.95)
    assert list(t.columns) == COLUMNS
    auc = t[t.score == "auc"].set_index("baseline")
    # same mean: equivalent within 2 although each algo's own interval is +-15 wide
    assert auc.loc["bdqn", "verdict"].startswith("equivalent")
    assert auc.loc["dqn", "verdict"] == WORSE and auc.loc["dqn", "delta"] == pytest.approx(-5, abs=1)
    flipped = pairs_table(_scores({"odqn": 5.0, "bdqn": 0.0}), {"acrobot": 2.0}, 0.95)
    assert set(flipped.verdict) == {BETTER}
    # a margin smaller than the data can show: neither different nor equivalent
    tight = pairs_table(_scores({"odqn": 0.0, "bdqn": 0.0}, noise=3.0), {"acrobot": 0.1}, 0.95)
    assert set(tight.verdict) == {NOT_SHOWN}
    assert (tight.min_margin > 0.1).all()


def test_a_pair_needs_the_same_seeds_and_a_margin():
    a = _scores({"odqn": 0.0})
    b = _scores({"bdqn": 0.0}, seeds=list(range(100, 140)))
    with pytest.raises(ValueError, match="same seeds"):
        pairs_table(pd.concat([a, b]), {"acrobot": 1.0}, 0.95)
    with pytest.raises(ValueError, match="no equivalence margin for 'acrobot'"):
        pairs_table(_scores({"odqn": 0.0, "bdqn": 0.0}), {"taxi_deep": 1.0}, 0.95)
    with pytest.raises(ValueError, match="no odqn scores"):
        pairs_table(_scores({"dqn": 0.0, "bdqn": 0.0}), {"acrobot": 1.0}, 0.95)


def test_markdown_has_a_row_per_comparison_and_states_the_margin_rule():
    t = pairs_table(_scores({"odqn": 0.0, "bdqn": 0.0, "dqn": 5.0}), {"acrobot": 2.0}, 0.95)
    md = pairs_markdown(t, 0.95)
    rows = [line for line in md.splitlines() if line.startswith("| acrobot")]
    assert len(rows) == len(t) == 4
    assert "ODQN - DQN" in md and "[90% CI]" in md and "Holm's adjustment over the table's 4 rows" in md


def test_p_values_and_holm_over_the_table():
    """Issue 35 item 3: each row's paired t-test p (the test its CI inverts) and Holm's
    adjustment over the table's rows, one family; the caption says whether every "different"
    verdict survives it."""
    from scipy import stats

    t = pairs_table(_scores({"odqn": 0.0, "bdqn": 0.0, "dqn": 5.0}), {"acrobot": 2.0}, 0.95)
    s = _scores({"odqn": 0.0, "bdqn": 0.0, "dqn": 5.0})
    o, d = (s[s.algo == a].set_index("seed").auc for a in ("odqn", "dqn"))
    row = t[(t.score == "auc") & (t.baseline == "dqn")].iloc[0]
    assert row.p == pytest.approx(stats.ttest_1samp((o - d).to_numpy(), 0).pvalue)
    m = len(t)
    assert (t.p_holm >= t.p).all() and (t.p_holm <= np.minimum(1, m * t.p) + 1e-12).all()
    assert t.p_holm.min() == pytest.approx(min(1, m * t.p.min()))
    # the CI excludes 0 exactly where p < 0.05 (same t statistic)
    assert ((t.delta_low > 0) | (t.delta_high < 0)).tolist() == (t.p < 0.05).tolist()
    md = pairs_markdown(t, 0.95)
    assert "p (Holm)" in md and 'every "different" verdict also holds after it' in md
