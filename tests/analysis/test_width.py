"""The equivalence test (obe.analysis.statistics.equivalence: TOST on paired differences) and
the deep width table (obe.analysis.width, issue 34) on hand-made run tables whose answers are
known."""
import json

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from obe import results
from obe.analysis import width
from obe.analysis.statistics import BETTER, NOT_SHOWN, WORSE, equivalence, t_interval

SEEDS = list(range(1000, 1012))


# ----------------------------------------------------------------------------- equivalence
def test_verdicts_follow_the_intervals():
    rng = np.random.default_rng(1)
    noise = rng.normal(0, 1, 30)
    assert equivalence(5 + noise, margin=1).verdict == BETTER
    assert equivalence(-5 + noise, margin=1).verdict == WORSE
    near = 0.05 * noise - np.mean(0.05 * noise)  # mean exactly 0, small spread
    assert equivalence(near, margin=1).verdict == "equivalent within +-1"
    assert equivalence(3 * noise - np.mean(3 * noise), margin=0.1).verdict == NOT_SHOWN


def test_the_smallest_margin_is_where_equivalence_starts():
    rng = np.random.default_rng(2)
    d = rng.normal(0.1, 1, 20)
    e = equivalence(d, margin=10)
    assert e.min_margin == pytest.approx(max(abs(e.tost_low), abs(e.tost_high)))
    assert equivalence(d, e.min_margin * 1.001).verdict.startswith("equivalent")
    assert equivalence(d, e.min_margin * 0.999).verdict == NOT_SHOWN


@pytest.mark.parametrize("seed", range(20))
def test_tost_p_is_dual_to_the_tost_interval(seed):
    """TOST rejects at alpha = 1 - ci exactly when the (2 ci - 1) interval lies inside the margin
    (Schuirmann 1987); p is the larger one-sided p value."""
    rng = np.random.default_rng(seed)
    d = rng.normal(rng.normal(0, 0.5), rng.uniform(0.2, 2), int(rng.integers(5, 40)))
    m = float(rng.uniform(0.1, 2))
    e = equivalence(d, m, ci=0.95)
    inside = -m < e.tost_low and e.tost_high < m
    assert (e.p_tost < 0.05) == inside
    se = d.std(ddof=1) / np.sqrt(d.size)
    lower = stats.ttest_1samp(d, -m, alternative="greater").pvalue
    upper = stats.ttest_1samp(d, m, alternative="less").pvalue
    assert e.p_tost == pytest.approx(max(lower, upper), rel=1e-9)
    assert (e.low, e.high) == pytest.approx(t_interval(d, 0.95)[1:])
    assert e.tost_high - e.tost_low < e.high - e.low and se > 0


def test_margin_must_be_positive():
    with pytest.raises(ValueError, match="margin"):
        equivalence(np.ones(4), 0)


# ----------------------------------------------------------------------------- width table
def _run(env, algo, network, hidden, boot, curve, reached, seeds=SEEDS, steps=(0, 100, 200)):
    cfg = json.dumps({"network": network, "hyper": {"hidden": hidden, "bootstrap": boot}})
    rows = []
    for s in seeds:
        for t in steps:
            rows.append((s, t, results.EVAL_RETURN, curve(s, t)))
        rows.append((s, steps[-1], results.STEPS_TO_MAX, steps[-1]))
        rows.append((s, steps[-1], results.MAX_REACHED, float(reached(s))))
    df = pd.DataFrame(rows, columns=["seed", "step", "metric", "value"])
    return df.assign(env=env, algo=algo, config=cfg)


def _pairs():
    rng = np.random.default_rng(0)
    noise = {s: rng.normal(0, 3.0) for s in SEEDS}
    base = lambda s, t: noise[s] + t / 100  # noqa: E731
    return [
        # ODQN far above BDQN at h16 (every seed +2, a little jitter)
        ("taxi", _run("taxi", "odqn", "conv", 16, True, lambda s, t: base(s, t) + 2 + 0.01 * (s % 3),
                      lambda s: True),
         _run("taxi", "bdqn", "conv", 16, True, base, lambda s: s % 2 == 0)),
        # the same curves up to +-0.01: equivalent within 0.75
        ("taxi", _run("taxi", "odqn", "conv", 32, False,
                      lambda s, t: base(s, t) + (0.01 if s % 2 else -0.01), lambda s: False),
         _run("taxi", "bdqn", "conv", 32, False, base, lambda s: False)),
        # ODQN below by 40 on Acrobot
        ("acrobot", _run("acrobot", "odqn", "mlp", 64, False,
                         lambda s, t: -200 - 40 + noise[s], lambda s: False),
         _run("acrobot", "bdqn", "mlp", 64, False, lambda s, t: -200 + noise[s],
              lambda s: False)),
    ]


def test_width_table_pairs_by_seed_and_judges_each_point():
    picks = {"taxi": {"network": "conv", "hidden": 32, "bootstrap": False}}
    t = width.width_table(_pairs(), {"taxi": 0.75, "acrobot": 25.0}, 0.95, picks)
    assert list(t.columns) == width.COLUMNS
    assert list(t.verdict) == [BETTER, "equivalent within +-0.75", WORSE]
    assert list(t.picked) == [False, True, False]
    assert t.delta.iloc[0] == pytest.approx(2 + np.mean([0.01 * (s % 3) for s in SEEDS]))
    # paired: the seeds' noise (sd 3) cancels, so the interval is tight
    assert t.delta_high.iloc[0] - t.delta_low.iloc[0] < 0.05
    assert t.odqn_saw_max.iloc[0] == 1.0 and t.bdqn_saw_max.iloc[0] == 0.5
    assert t.delta_saw_max.iloc[0] == pytest.approx(0.5)
    counts = width.verdict_counts(t)
    assert counts.loc[("taxi", "conv")].to_dict() == {"beats": 1, "equivalent": 1,
                                                      "not shown": 0, "worse": 0}
    md = width.table_markdown(t, 0.95, 200)
    assert "32 (BDQN's pick)" in md and md.count("\n| ") == 3  # one row per point
    sec = width.section_markdown(t, 0.95, "../figures/fig_deep_width.png")
    assert "**Taxi** (2 points: 2 conv): ODQN beats BDQN at 1" in sec
    assert "is worse at 1" in sec and "fig_deep_width.png" in sec


def test_width_table_refuses_unpaired_or_mismatched_runs():
    env, odqn, bdqn = _pairs()[0]
    fewer = bdqn[bdqn.seed != SEEDS[0]]
    with pytest.raises(ValueError, match="pairs the same seeds"):
        width.width_table([(env, odqn, fewer)], {"taxi": 1.0}, 0.95, {})
    _, other, _ = _pairs()[1]  # ODQN at h32 against BDQN at h16
    with pytest.raises(ValueError, match="another point"):
        width.width_table([(env, other, bdqn)], {"taxi": 1.0}, 0.95, {})
