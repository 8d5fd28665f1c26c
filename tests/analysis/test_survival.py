"""The Kaplan-Meier survival curves of the time to the max reward (issue 35 item 4)."""
import numpy as np
import pandas as pd
import pytest

from obe.analysis.statistics import km_median, km_survival
from obe.analysis.survival import figure_time_to_max_km


def test_without_censoring_it_is_one_minus_the_ecdf():
    times = np.array([5.0, 1.0, 3.0, 3.0, 9.0])
    t, s, lo, hi = km_survival(times, np.ones(5, bool))
    assert t.tolist() == [1.0, 3.0, 5.0, 9.0]
    assert s.tolist() == pytest.approx([0.8, 0.4, 0.2, 0.0])
    assert np.all(lo <= s) and np.all(s <= hi)


def test_censored_seeds_keep_the_curve_up_and_the_median_is_its_half_crossing():
    # 4 of 10 seeds never see it (censored at the budget 100): S ends at 0.4
    times = np.array([10, 20, 30, 40, 50, 60, 100, 100, 100, 100], float)
    reached = times < 100
    t, s, _, _ = km_survival(times, reached)
    assert np.all(np.diff(s) <= 0) and s[-1] == pytest.approx(0.4)
    assert km_median(times, reached).median == 50.0  # first t with S <= 1/2
    never = km_survival(np.full(4, 100.0), np.zeros(4, bool))[1]
    assert np.all(never == 1.0)  # nobody saw it: the curve never leaves 1


def test_the_figure_draws_every_env_and_algorithm(tmp_path):
    rng = np.random.default_rng(0)
    rows = []
    for env in ("chain", "acrobot"):
        for algo in ("ql", "oql", "newalgo"):  # an unregistered name is drawn, not dropped
            for seed in range(8):
                st = float(rng.integers(1, 120))
                rows.append({"env": env, "algo": algo, "seed": seed, "steps_to_max": min(st, 100),
                             "reached": st < 100, "budget": 100})
    df = pd.DataFrame(rows)
    out = tmp_path / "km.png"
    figure_time_to_max_km({e: df[df.env == e] for e in ("chain", "acrobot")},
                          ["chain", "acrobot"], out)
    assert out.stat().st_size > 10_000
