"""Issue 24's discount check of the chain scaling: OIQL's frontier bound d*, the check's specs
(the scaling job with another gamma), its config checks, its table and generated sentence, and
the section's budget sentence; the smoke pipeline end to end."""
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from obe.analysis.scaling import scaling_table
from obe.analysis.scaling_section import _budget_check
from obe.analysis.scaling_gamma import (frontier_reach, gamma_markdown, gamma_sentence,
                                        gamma_table)
from obe.errors import ConfigError
from obe.workflow.config import PAPER_CONFIG, load_config, load_smoke, validate
from obe.workflow.specs import (gamma_check_algos, gamma_check_gamma, gamma_check_lengths,
                                gamma_check_spec, scaling_spec, tabular_blocks)


# --------------------------------------------------------------------------- the bound
def test_frontier_reach_is_where_the_discounted_optimism_meets_the_near_reward():
    d = frontier_reach(0.99, 1.0, 1e-3)
    assert d == pytest.approx(229.1, abs=0.1)  # the config comment's 229
    assert 1.0 * 0.99 ** d == pytest.approx(1e-3 / (1 - 0.99))
    # the config's gamma = 1 - 1/N: past the chain at N = 300, short of it at N = 400
    assert frontier_reach(1 - 1 / 300, 1.0, 1e-3) > 299
    assert frontier_reach(1 - 1 / 400, 1.0, 1e-3) < 399
    # no discount reaches 1000 / e (the bound's maximum over gamma, to first order in 1 - gamma)
    grid = 1 - np.geomspace(1e-5, 0.5, 4001)
    best = max(frontier_reach(g, 1.0, 1e-3) for g in grid)
    assert 366.5 < best < 1000 / math.e < 399
    # staying worth more than the optimism itself: no frontier at all (1 - 1/(10 N), N = 300)
    assert frontier_reach(1 - 1 / 3000, 1.0, 1e-3) == -math.inf
    with pytest.raises(ValueError):
        frontier_reach(1.0, 1.0, 1e-3)


# --------------------------------------------------------------------------- specs, config
def test_gamma_check_spec_is_the_scaling_spec_with_another_gamma():
    cfg = load_config(PAPER_CONFIG)
    lengths = gamma_check_lengths(cfg)
    assert lengths and all(n in cfg["scaling"]["lengths"] for n in lengths)
    for n in lengths:
        assert gamma_check_gamma(cfg, n) == 1 - cfg["scaling"]["gamma_check"]["discount_c"] / n
        for algo in gamma_check_algos(cfg, n):
            for block in tabular_blocks(cfg):
                check, base = gamma_check_spec(cfg, n, algo, block), scaling_spec(cfg, n, algo,
                                                                                   block)
                assert check["model"].pop("gamma") != base["model"].pop("gamma")
                assert check == base
    with pytest.raises(ConfigError, match="gamma_check/lengths"):
        gamma_check_spec(cfg, 200, "ql", 0)


def test_gamma_check_config_refusals_name_the_key():
    cfg = load_config(PAPER_CONFIG)
    cfg["scaling"]["gamma_check"]["lengths"] = [300, 350]
    with pytest.raises(ConfigError, match="scaling/gamma_check/lengths/1: 350 is not in"):
        validate(cfg)
    cfg = load_config(PAPER_CONFIG)
    cfg["scaling"]["gamma_check"]["discount_c"] = 300
    with pytest.raises(ConfigError, match="scaling/gamma_check/discount_c"):
        validate(cfg)
    cfg = load_config(PAPER_CONFIG)
    cfg["scaling"]["gamma_check"] = {"lengths": [100], "discount_c": 1.0,
                                     "algorithms": ["oiql"]}  # 1 - 1/100 is the chain's 0.99
    with pytest.raises(ConfigError, match="chain's own gamma"):
        validate(cfg)
    cfg = load_config(PAPER_CONFIG)
    del cfg["scaling"]["gamma_check"]
    assert gamma_check_lengths(validate(cfg)) == []


# --------------------------------------------------------------------------- table, sentence
def _scores(n, algo, gamma, reached_at, budget=1000, seeds=8, init=1.0):
    """``reached_at[i]``: seed i's time to the far reward, or None (censored)."""
    return [dict(env="chain", algo=algo, seed=s, n_states=n, gamma=gamma, init_value=init,
                 budget=budget, steps_to_max=float(budget if t is None else t),
                 reached=t is not None, final_return=1.0 if t is not None else 0.0, auc=0.0)
            for s, t in zip(range(seeds), reached_at)]


def test_gamma_table_and_sentence_report_what_the_other_discount_changed():
    never, half = [None] * 8, [100, 200, 300, 400, 500, None, None, None]
    rows = (_scores(300, "oiql", 0.99, never) + _scores(300, "oiql", 1 - 1 / 300, half)
            + _scores(300, "ql", 0.99, never) + _scores(300, "ql", 1 - 1 / 300, never)
            + _scores(400, "oiql", 0.99, never) + _scores(400, "oiql", 1 - 1 / 400, never))
    df = gamma_table(pd.DataFrame(rows), 0.95)
    oiql = df[(df.algo == "oiql") & (df.n_states == 300)].set_index("gamma")
    assert oiql.loc[1 - 1 / 300].fraction_reached == pytest.approx(5 / 8)
    # KM: S(400) = 4/8 <= 1/2, so the median is 400 (not the 5 reached seeds' median 300)
    assert oiql.loc[1 - 1 / 300].km_median == 400 and math.isnan(oiql.loc[0.99].km_median)
    assert oiql.loc[1 - 1 / 300].oiql_predicted == 1 and oiql.loc[0.99].oiql_predicted == 0
    assert df[df.algo == "ql"].oiql_reach.isna().all()
    text = gamma_sentence(df, 0.99)
    assert "goes at N = 300: QL 0% -> 0%, OIQL 0% -> 62%; at N = 400: OIQL 0% -> 0%." in text
    assert ("OIQL at N = 300 (median 400, 40% of the budget; final return 0.625, against 0.000 "
            "at 0.99)") in text
    assert "Still not reached: QL at N = 300, OIQL at N = 400" in text
    assert "N = 300: d* = 361, predicted to reach s_N, 62% of the seeds did (as predicted)" in text
    assert "N = 400: d* = 366, predicted not to reach s_N, 0% of the seeds did (as predicted)" \
        in text
    md = gamma_markdown(df, 0.95, 0.99)
    assert "| 300 | 1,000 | OIQL | 0.996667 | 8 | 62% | 400 [" in md
    assert "| 300 | 1,000 | QL | 0.99 | 8 | 0% | not reached [not reached, not reached] |" in md
    # the other discount missing, or other seeds: refused
    with pytest.raises(ValueError, match="two discounts"):
        gamma_table(pd.DataFrame(_scores(300, "ql", 0.99, never)), 0.95)
    with pytest.raises(ValueError, match="seeds or budgets"):
        gamma_table(pd.DataFrame(_scores(300, "ql", 0.99, never)
                                 + _scores(300, "ql", 0.9, never, seeds=7)), 0.95)


def test_budget_sentence_names_the_largest_share_and_the_lengths_without_a_median():
    rows = []
    for n, budget, t in ((10, 1000, 50), (20, 1000, 150), (30, 1000, None)):
        for algo, scale in (("oiql", 1), ("ql", 3)):
            for seed in range(8):
                hit = (algo == "oiql" or seed < 2) if t is not None else (algo == "ql" and seed < 2)
                time = (t * scale if t is not None else 900) if hit else budget
                rows.append(dict(env="chain", algo=algo, seed=seed, n_states=n, budget=budget,
                                 steps_to_max=float(time), reached=hit,
                                 final_return=0.0, auc=0.0))
    text = _budget_check(scaling_table(pd.DataFrame(rows), 0.95, 3))
    assert text.startswith("The fastest median stays well inside each budget where one is "
                           "reached: at most 15% of it (N = 20: OIQL's 150 of 1,000 steps)")
    assert "no algorithm's median is reached at N = 30 (QL's 25% of the seeds at most)" in text


# --------------------------------------------------------------------------- pipeline
def test_smoke_gamma_check_pipeline(tmp_path):
    from obe.cli import main
    from obe.results import canonical_json

    cfg = load_smoke()
    runs = []
    for n in gamma_check_lengths(cfg):
        for algo in ("oiql", "ql"):
            for block in tabular_blocks(cfg):
                for tag, spec in (("base", scaling_spec(cfg, n, algo, block)),
                                  ("check", gamma_check_spec(cfg, n, algo, block))):
                    out = tmp_path / f"{tag}_{n}_{algo}_{block}.csv.gz"
                    main(["train", "--spec", canonical_json(spec), "--out", str(out),
                          "--threads", "1"])
                    runs.append(str(out))
    for name in ("a", "b"):
        main(["scaling-gamma-table", "--runs", *runs, "--ci", "0.95", "--main-gamma", "0.99",
              "--csv", str(tmp_path / f"{name}.csv"), "--md", str(tmp_path / f"{name}.md")])
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()
    assert (tmp_path / "a.md").read_bytes() == (tmp_path / "b.md").read_bytes()
    table = pd.read_csv(tmp_path / "a.csv")
    assert sorted(set(table.gamma)) == sorted({0.99, *(gamma_check_gamma(cfg, n) for n in
                                                       gamma_check_lengths(cfg))})
    assert (table.n == cfg["tabular"]["seeds"]["count"]).all()
    assert Path(tmp_path / "a.md").read_text().startswith("| N | budget | algo | gamma |")
