"""Chain scaling, part 2 (issue 24): the bootstrap over seeds (its median is Kaplan-Meier's, its
draws are seeded per stratum), the exponent's interval and the crossover of two algorithms."""
import math

import numpy as np
import pandas as pd
import pytest

from obe.analysis import scaling_bootstrap as sb
from obe.analysis.scaling import scaling_markdown, scaling_table
from obe.analysis.scaling_section import section_markdown
from obe.analysis.statistics import km_median


def _scores(spec, seeds=64, seed=0):
    """Synthetic per-seed scores: ``spec`` = {algo: (scale, exponent)}, times ~ Exp(scale N^k)
    censored at the budget 4 scale N^k of the slowest algorithm (a few censored seeds)."""
    rng = np.random.default_rng(seed)
    rows = []
    lengths = spec.pop("_lengths")
    for n in lengths:
        budget = int(4 * max(c * n ** k for c, k in spec.values()))
        for algo, (c, k) in spec.items():
            t = rng.exponential(c * n ** k / math.log(2), seeds)  # median c N^k
            for s, x in enumerate(t):
                rows.append(dict(env="chain", algo=algo, seed=s, n_states=n, budget=budget,
                                 steps_to_max=min(float(np.ceil(x)), budget), reached=x < budget,
                                 final_return=0.0, auc=0.0))
    return pd.DataFrame(rows)


def test_fast_median_is_the_kaplan_meier_median():
    rng = np.random.default_rng(3)
    for n in (5, 6, 63, 64):
        for p_censor in (0.0, 0.3, 0.5, 0.7, 1.0):
            t = np.ceil(rng.exponential(100, n))
            r = rng.random(n) >= p_censor
            t = np.where(r, np.minimum(t, 499), 500.0)  # censored at the budget, 500
            fast = float(sb.km_median_censored_at_budget(t, r))
            assert fast == pytest.approx(km_median(t, r).median, nan_ok=True)
    # exactly half reached: the last observed time (not the budget, not not-reached)
    t = np.r_[np.arange(1, 33), np.full(32, 100)]
    assert sb.km_median_censored_at_budget(t, t < 100) == 32
    # ... and it would be wrong with censoring before an observed time: refused
    with pytest.raises(ValueError, match="censored before"):
        sb._check_censoring(np.array([5.0, 3.0]), np.array([True, False]), "x")


def test_bootstrap_is_seeded_per_stratum():
    scores = _scores({"_lengths": (10, 20, 40), "oql": (1.0, 2.0), "ql": (0.1, 3.0)})
    a = sb.resample_medians(scores, 200, seed=5)
    b = sb.resample_medians(scores, 200, seed=5)
    c = sb.resample_medians(scores, 200, seed=6)
    assert np.array_equal(a["oql"][2], b["oql"][2])
    assert not np.array_equal(a["oql"][2], c["oql"][2])
    # another algorithm's or length's presence does not change a stratum's draws
    alone = sb.resample_medians(scores[(scores.algo == "oql") & (scores.n_states != 20)], 200, 5)
    assert np.array_equal(alone["oql"][2], a["oql"][2][:, [0, 2]])


def test_bootstrap_exponent_interval_covers_the_truth_and_shrinks_with_seeds():
    spec = {"_lengths": (10, 20, 40, 80, 160), "oql": (2.0, 2.0)}
    covered, widths = 0, {}
    for seeds in (32, 128):
        for data_seed in range(20):
            r = scaling_table(_scores(dict(spec), seeds=seeds, seed=data_seed), 0.95, 3, 400,
                              0).iloc[0]
            assert r.exponent_boot_low <= r.exponent <= r.exponent_boot_high
            covered += seeds == 128 and r.exponent_boot_low < 2.0 < r.exponent_boot_high
            widths.setdefault(seeds, []).append(r.exponent_boot_high - r.exponent_boot_low)
    # a 95% interval: 19 of 20 expected; <= 15 has probability 0.016
    assert covered >= 16
    assert np.mean(widths[128]) < 0.6 * np.mean(widths[32])  # ~ 1 / sqrt(seeds): 0.5


def test_crossing_by_hand():
    # d = log(m_A / m_B) = 1, 0.5, -0.5 at N = 10, 20, 40: zero halfway between log 20 and
    # log 40, at sqrt(20 * 40)
    assert sb.crossing([10, 20, 40], [1.0, 0.5, -0.5])[0] == pytest.approx(math.sqrt(800))
    assert sb.crossing([10, 20, 40], [1.0, np.nan, -1.0])[0] == pytest.approx(20)
    assert sb.crossing([10, 20, 40], [1.0, 0.5, 0.1])[0] == math.inf  # never
    assert sb.crossing([10, 20, 40], [-1.0, 0.5, 0.1])[0] == -math.inf  # faster from the start
    # the first crossing counts; the count of sign changes tells it was not clean
    d = np.array([1.0, -0.5, 0.5, -1.0])
    assert sb.crossing([10, 20, 40, 80], d)[0] == pytest.approx(10 * 2 ** (1 / 1.5))
    assert sb._sign_changes(d) == 3


@pytest.mark.parametrize("lengths,kind", [((25, 50, 80, 160, 320), "measured"),
                                          ((10, 20, 40, 60), "extrapolated")])
def test_crossover_of_two_power_laws(lengths, kind, tmp_path):
    """Medians 100 N^2 (A, OQL) and N^3 (B, QL) meet at N = 100: measured where the lengths
    bracket it, extrapolated from the fits where they do not; the CI covers 100 either way."""
    scores = _scores({"_lengths": lengths, "oql": (100.0, 2.0), "ql": (1.0, 3.0),
                      "oiql": (10.0, 1.5)}, seeds=256, seed=1)
    df = scaling_table(scores, 0.95, 3, 1000, 0)
    r = df[df.algo == "ql"].iloc[0]
    assert r.crossover_kind == kind
    assert r.crossover_ci_low < 100 < r.crossover_ci_high and 70 < r.crossover_n < 140
    # OIQL's exponent is below OQL's: the fits diverge, no crossover at all
    o = df[df.algo == "oiql"].iloc[0]
    assert o.crossover_kind in ("none", "always faster") and math.isnan(o.crossover_n)
    md = scaling_markdown(df, 0.95)
    text = section_markdown(df, table_md=md, figure_rel="f.png", floor=1, per_n2=1.0, ci=0.95)
    cross = text.split("**Crossover**")[1]
    if kind == "measured":
        assert "OQL overtakes QL" in cross and "between N = 80 and N = 160" in cross
    else:
        assert f"No crossover of OQL with QL within N <= {max(lengths)}" in cross
        assert "beyond the measured lengths (an extrapolation)" in cross
    assert "| OQL vs QL |" in md and "| OQL vs OIQL |" in md
    # the table's CSV (as the figure and section rules read it) gives the same section, and the
    # figure draws with the crossover line
    from obe.results import write_table
    from obe.analysis.scaling import figure_chain_scaling
    from obe.cli.scaling import _read_table

    write_table(df, tmp_path / "t.csv")
    back = _read_table(tmp_path / "t.csv")
    assert section_markdown(back, table_md=md, figure_rel="f.png", floor=1, per_n2=1.0,
                            ci=0.95) == text
    figure_chain_scaling(back, tmp_path / "f.png")
    assert (tmp_path / "f.png").stat().st_size > 0


def test_no_bootstrap_without_resamples():
    scores = _scores({"_lengths": (10, 20, 40), "oql": (1.0, 2.0), "ql": (0.1, 3.0)})
    df = scaling_table(scores, 0.95, 3)
    assert "exponent_boot_low" not in df.columns and "crossover_kind" not in df.columns
    assert "**Crossover**" not in section_markdown(df, table_md="", figure_rel="f.png", floor=1,
                                                   per_n2=1.0, ci=0.95)
