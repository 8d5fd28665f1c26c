"""Chain scaling (issue 12): Kaplan-Meier medians under censoring, the growth fit, the specs (the
N = 50 jobs are the main chain jobs) and the scaling pipeline end to end on a tiny config."""
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from obe.workflow.config import PAPER_CONFIG, load_config, load_smoke
from obe.errors import ConfigError
from obe.workflow.specs import (scaling_algos, scaling_eval_every, scaling_lengths,
                                scaling_reuses_main, scaling_spec, scaling_steps, tabular_blocks,
                                tabular_spec)
from obe.analysis.scaling import fit_growth, scaling_markdown, scaling_table
from obe.analysis.scaling_section import section_markdown
from obe.analysis.statistics import format_steps, km_median

ROOT = Path(__file__).resolve().parents[2]


# --------------------------------------------------------------------------- Kaplan-Meier
def test_km_median_of_a_hand_built_censored_sample():
    # events at 1, 3, 4, 6; censored at 2 and 5. At risk 6, 4 (after the censoring at 2), 3, 1:
    # S(1) = 5/6, S(3) = 5/6 * 3/4 = 5/8, S(4) = 5/8 * 2/3 = 5/12 <= 1/2 -> median 4.
    km = km_median([1, 2, 3, 4, 5, 6], [1, 0, 1, 1, 0, 1])
    assert km.median == 4.0
    assert km.fraction_censored == pytest.approx(1 / 3)
    assert km.ci_low <= km.median <= km.ci_high
    # neither dropping the censored seeds (median 3.5) nor counting them as times (3.5) gives it
    assert np.median([1, 3, 4, 6]) != km.median and np.median([1, 2, 3, 4, 5, 6]) != km.median


def test_km_median_exactly_half_reached_is_the_last_event_not_the_budget():
    # 32 of 64 seeds reach at t = 1..32, the rest are censored at the budget 100: S(32) = 1/2
    # (up to the rounding of the KM product), so the median is 32
    t = np.r_[np.arange(1, 33), np.full(32, 100)]
    km = km_median(t, t < 100)
    assert km.median == 32.0
    assert math.isnan(km.ci_high)  # the upper band stays above 1/2 within the budget


def test_km_ci_is_the_inversion_of_scipys_band():
    from scipy import stats

    rng = np.random.default_rng(0)
    t = rng.exponential(100.0, 64)
    r = t < 150
    t = np.minimum(t, 150)
    km = km_median(t, r, 0.95)
    sf = stats.ecdf(stats.CensoredData(uncensored=t[r], right=t[~r])).sf
    band = sf.confidence_interval(0.95, method="log-log")
    q = sf.quantiles
    for end, curve in ((km.ci_low, band.low), (km.ci_high, band.high), (km.median, sf)):
        vals = curve.evaluate(q)
        i = int(np.searchsorted(q, end))
        assert q[i] == end and vals[i] <= 0.5 < vals[:i].min()
    assert km.ci_low < km.median < km.ci_high
    # the true median of Exp(100), 69.3, inside the interval
    assert km.ci_low < 100 * math.log(2) < km.ci_high


def test_km_median_not_reached_when_more_than_half_censored():
    km = km_median([10, 20, 500, 500, 500], [1, 1, 0, 0, 0])
    assert math.isnan(km.median) and math.isnan(km.ci_high)
    assert km.fraction_censored == pytest.approx(0.6)
    assert format_steps(km.median) == "not reached"
    all_censored = km_median([500] * 4, [0] * 4)
    assert all(math.isnan(x) for x in (all_censored.median, all_censored.ci_low,
                                       all_censored.ci_high))


def test_km_median_rejects_bad_input():
    with pytest.raises(ValueError, match="one length"):
        km_median([1, 2], [1])
    with pytest.raises(ValueError, match="empty"):
        km_median([], [])


def test_summary_table_km_columns_beside_the_old_median():
    from obe.analysis.aggregate import summary_markdown, summary_table

    rng = np.random.default_rng(4)
    rows = []
    for algo, p in (("ql", 0.9), ("oql", 0.3)):
        for seed in range(16):
            hit = rng.random() < p
            rows.append(dict(env="chain", algo=algo, seed=seed, final_return=rng.normal(), auc=0.0,
                             steps_to_max=float(rng.integers(1, 900)) if hit else 1000.0,
                             reached=hit, budget=1000))
    scores = pd.DataFrame(rows)
    df = summary_table(scores, "tabular", 0.95, 50, 0)
    cols = list(df.columns)
    assert cols[cols.index("median_steps_to_max") + 1:][:3] == ["km_median_steps_to_max",
                                                                "km_ci_low", "km_ci_high"]
    for r in df.itertuples():
        g = scores[scores.algo == r.algo]
        km = km_median(g.steps_to_max, g.reached)
        assert (r.km_median_steps_to_max, r.km_ci_low) == pytest.approx(
            (km.median, km.ci_low), nan_ok=True)
    oql = df[df.algo == "oql"].iloc[0]
    assert math.isnan(oql.km_median_steps_to_max) and oql.median_steps_to_max == 1000
    md = summary_markdown(df, "tabular", 0.95, 50)
    assert "KM median steps to max" in md and "| not reached [" in md
    # issue 35: OQL's censored median (the budget, 1000) is not printed as a number of steps
    oql_line = next(ln for ln in md.splitlines() if ln.startswith("| chain | OQL |"))
    assert "| not reached | not reached [" in oql_line and "1,000" not in oql_line


# --------------------------------------------------------------------------- growth fit
def test_fit_recovers_a_known_power_law():
    n = np.array([10, 20, 30, 40, 50, 60, 80, 100])
    noise = np.random.default_rng(1).normal(0, 0.05, n.size)
    fit = fit_growth(n, 3.0 * n ** 2.5 * np.exp(noise))
    assert fit["exponent_ci_low"] < 2.5 < fit["exponent_ci_high"]
    assert abs(fit["exponent"] - 2.5) < 0.1 and fit["growth"] == "power law"
    exp_fit = fit_growth(n, 5.0 * 2.0 ** (n / 10))
    assert exp_fit["growth"] == "exponential"
    assert exp_fit["exp_rate"] == pytest.approx(math.log(2) / 10)
    # not-reached medians are left out; fewer than 3 points: no fit
    assert fit_growth([10, 20, 30], [1.0, 2.0, np.nan])["growth"] == "too few lengths"


def test_scaling_table_on_censored_synthetic_times_recovers_the_exponent():
    """Times ~ Exp(scale 0.5 N^2) per seed, censored at a budget below some seeds' times: the
    KM medians (not the censored sample's medians) follow N^2."""
    rng = np.random.default_rng(2)
    rows = []
    for n in (10, 20, 40, 80):
        budget = int(1.0 * n ** 2)
        t = rng.exponential(0.5 * n ** 2, 200)
        for seed, x in enumerate(t):
            rows.append(dict(env="chain", algo="oql", seed=seed, n_states=n, budget=budget,
                             steps_to_max=min(x, budget), reached=x < budget, final_return=1.0,
                             auc=0.0))
    # an algorithm that never reaches past N = 10
    for n in (10, 20, 40, 80):
        for seed in range(200):
            hit = n == 10
            rows.append(dict(env="chain", algo="bql", seed=seed, n_states=n, budget=100,
                             steps_to_max=50.0 if hit else 100.0, reached=hit, final_return=0.0,
                             auc=0.0))
    df = scaling_table(pd.DataFrame(rows), 0.95, 3)
    oql = df[df.algo == "oql"].iloc[0]
    assert oql.exponent_ci_low < 2.0 < oql.exponent_ci_high and oql.growth == "power law"
    bql = df[df.algo == "bql"]
    assert bql.km_median.isna().sum() == 3 and bql.iloc[0].not_reached == "20 40 80"
    md = scaling_markdown(df, 0.95)
    assert "| 80 | 100 | BQL | 200 | 0% | not reached [not reached, not reached] |" in md
    text = section_markdown(df, table_md=md, figure_rel="../figures/chain_scaling.png",
                            floor=100, per_n2=1.0, ci=0.95)
    assert "**OQL**: median reached at every length" in text and "polynomial in N" in text
    assert "**BQL**: median not reached" in text and "N = 20, 40, 80" in text


# --------------------------------------------------------------------------- specs and the DAG
def test_n50_spec_is_the_main_chain_spec():
    cfg = load_config(PAPER_CONFIG)
    assert 50 in scaling_lengths(cfg)
    for algo in cfg["tabular"]["algorithms"]:
        for block in tabular_blocks(cfg):
            main = tabular_spec(cfg, "chain", algo, block)
            assert scaling_spec(cfg, 50, algo, block) == main
            assert scaling_reuses_main(cfg, 50, algo, block)
            other = scaling_spec(cfg, 100, algo, block)
            assert not scaling_reuses_main(cfg, 100, algo, block)
            # only the length and the budget differ: same seeds, hyper, kind, env, gamma
            assert {k for k in main if main[k] != other[k]} == {"model", "steps"}
            assert other["model"] == dict(main["model"], n_states=100)


def test_budget_rule_and_a_changed_main_budget_breaks_reuse():
    cfg = load_config(PAPER_CONFIG)
    base, max_evals = cfg["scaling"]["eval_every"], cfg["scaling"]["max_evals"]
    for n in scaling_lengths(cfg):
        steps, every = scaling_steps(cfg, n), scaling_eval_every(cfg, n)
        assert scaling_spec(cfg, n, "oql", 0)["eval_every"] == every
        # the period: the smallest multiple of the base with at most max_evals evaluations
        assert every % base == 0 and steps // every <= max_evals
        assert every == base or steps // (every - base) > max_evals
        assert steps % every == 0
        assert steps >= max(cfg["scaling"]["budget"]["floor"],
                            cfg["scaling"]["budget"]["per_n2"] * n * n)
        assert steps - every < max(cfg["scaling"]["budget"]["floor"],
                                   cfg["scaling"]["budget"]["per_n2"] * n * n)
    cfg["tabular"]["envs"]["chain"]["steps"] = 100000
    assert not scaling_reuses_main(cfg, 50, "oql", 0)
    with pytest.raises(ConfigError, match="scaling/lengths"):
        scaling_spec(cfg, 55, "oql", 0)


def test_max_n_drops_an_algorithm_past_its_length():
    cfg = load_config(PAPER_CONFIG)
    algos = cfg["tabular"]["algorithms"]
    cfg["scaling"]["max_n"] = {"bql": 60}
    assert scaling_algos(cfg, 60) == algos
    assert scaling_algos(cfg, 80) == [a for a in algos if a != "bql"]
    with pytest.raises(ConfigError, match="scaling/max_n"):
        scaling_spec(cfg, 80, "bql", 0)
    cfg["scaling"]["max_n"] = {"dqn": 60}
    with pytest.raises(ConfigError, match="not in scaling/algorithms"):
        scaling_algos(cfg, 10)


def test_the_scaling_runs_take_their_own_algorithms_not_the_tabular_ones():
    """Issue 36 item 3: an algorithm added to tabular/algorithms (the tabular figures) does not
    spread into the chain-scaling runs; one the section lists must be a tabular one."""
    cfg = load_config(PAPER_CONFIG)
    before = {n: scaling_algos(cfg, n) for n in scaling_lengths(cfg)}
    cfg["tabular"]["algorithms"] = [a for a in cfg["tabular"]["algorithms"] if a != "oiql"]
    cfg["scaling"]["algorithms"] = ["ql", "oql"]
    assert {scaling_algos(cfg, n)[0] for n in scaling_lengths(cfg)} == {"ql"}
    assert scaling_algos(cfg, 10) == ["ql", "oql"] != before[10]
    cfg["scaling"]["algorithms"] = ["ql", "oiql"]
    with pytest.raises(ConfigError, match="scaling/algorithms: \\['oiql'\\] not in tabular"):
        scaling_algos(cfg, 10)
    del cfg["scaling"]["algorithms"]
    with pytest.raises(ConfigError, match="scaling/algorithms: missing"):
        scaling_algos(cfg, 10)


def test_the_evaluation_period_does_not_change_training():
    """A longer chain's runs evaluate less often (scaling.max_evals); the learner must be the same:
    equal evaluations at the common steps, equal steps to the far reward."""
    from obe import results
    from obe.training.tabular import train_tabular

    cfg = load_config(PAPER_CONFIG)
    for algo in ("ql", "oql"):
        spec = dict(scaling_spec(cfg, 20, algo, 0), seeds=list(range(6)), steps=24000)
        a, b = (train_tabular(dict(spec, eval_every=e)) for e in (4000, 12000))
        ev = [t[t.metric == results.EVAL_RETURN][["seed", "step", "value"]] for t in (a, b)]
        both = ev[0].merge(ev[1], on=["seed", "step"])
        assert len(both) == 6 * 3 and (both.value_x == both.value_y).all()
        hit = [t[t.metric == results.STEPS_TO_MAX].sort_values("seed").value.to_numpy()
               for t in (a, b)]
        assert np.array_equal(*hit) and len(hit[0]) == 6


def test_dag_reads_the_main_runs_at_n50():
    snakemake = shutil.which("snakemake") or str(Path(sys.executable).with_name("snakemake"))
    out = subprocess.run([snakemake, "figures/table_chain_scaling.md", "-n", "-F", "--quiet",
                          "rules"], cwd=ROOT, capture_output=True, text=True, timeout=300,
                         check=True).stdout
    counts = {line.split()[0]: int(line.split()[-1]) for line in out.splitlines()
              if len(line.split()) == 2 and line.split()[-1].isdigit()}
    cfg = load_config(PAPER_CONFIG)
    n_algo_blocks = len(cfg["tabular"]["algorithms"]) * len(tabular_blocks(cfg))
    assert counts["train_scaling"] == len(tabular_blocks(cfg)) * sum(
        len(scaling_algos(cfg, n)) for n in scaling_lengths(cfg) if n != 50)
    assert counts["train_tabular"] == n_algo_blocks  # the chain runs, shared with the main DAG


# --------------------------------------------------------------------------- pipeline
def test_smoke_scaling_pipeline_runs_and_is_deterministic(tmp_path):
    from obe.cli import main
    from obe.results import canonical_json

    cfg = load_smoke()
    algos = ["oiql", "oql"]
    runs = []
    for n in scaling_lengths(cfg):
        for algo in algos:
            for block in tabular_blocks(cfg):
                out = tmp_path / f"runs/chain{n}_{algo}_{block}.csv.gz"
                main(["train", "--spec", canonical_json(scaling_spec(cfg, n, algo, block)),
                      "--out", str(out), "--threads", "1"])
                runs.append(str(out))
    main(["scaling-scores", "--runs", *runs, "--out", str(tmp_path / "scores.csv.gz")])
    for name in ("a", "b"):
        main(["scaling-table", "--scores", str(tmp_path / "scores.csv.gz"), "--ci", "0.95",
              "--min-fit", "3", "--resamples", "200", "--seed", "0",
              "--csv", str(tmp_path / f"{name}.csv"),
              "--md", str(tmp_path / f"{name}.md")])
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()
    table = pd.read_csv(tmp_path / "a.csv")
    assert set(table.n_states) == set(scaling_lengths(cfg)) and set(table.algo) == set(algos)
    assert (table.n == cfg["tabular"]["seeds"]["count"]).all()
    main(["scaling-plot", "--table", str(tmp_path / "a.csv"), "--ci", "0.95",
          "--out", str(tmp_path / "fig.png")])
    main(["scaling-section", "--table", str(tmp_path / "a.csv"), "--table-md",
          str(tmp_path / "a.md"), "--figure", str(tmp_path / "fig.png"), "--report-dir",
          str(tmp_path / "paper"), "--floor", "2000", "--per-n2", "0.5", "--ci", "0.95",
          "--out", str(tmp_path / "section.md")])
    assert (tmp_path / "fig.png").stat().st_size > 0
    section = (tmp_path / "section.md").read_text()
    assert "](../fig.png)" in section and "**Conclusion**" in section
    # a censored median is never shown as the budget: every not-reached row says so
    md = (tmp_path / "a.md").read_text()
    for r in table[table.km_median.isna()].itertuples():
        assert f"| {r.n_states} | {r.budget:,} | {r.algo.upper()} | {r.n} | " \
               f"{r.fraction_reached:.0%} | not reached [" in md
