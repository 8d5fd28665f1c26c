"""The report's generated tables: claims -> commands -> resources, hyper-parameters, verdicts."""
from pathlib import Path

import pandas as pd
import pytest

from obe.report import _verdict, hyper_table, job_machines, resources_table

ROOT = Path(__file__).resolve().parents[2]


def _bench(path: Path, seconds: float, rss: float) -> Path:
    """A Snakemake benchmark file whose job ran at half a core: wall = 2 x CPU."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("s\th:m:s\tmax_rss\tmax_vms\tmax_uss\tmax_pss\tio_in\tio_out\tmean_load"
                    "\tcpu_time\n"
                    f"{2 * seconds}\t0:00:01\t{rss}\t100.0\t1\t1\t0\t0\t50\t{seconds}\n")
    return path


def test_resources_table_groups_jobs_by_claim(tmp_path):
    b = tmp_path / "benchmarks"
    files = [_bench(b / "train_tabular" / "chain_ql_block0.tsv", 10.0, 200.0),
             _bench(b / "train_tabular" / "taxi_ql_block0.tsv", 30.0, 220.0),
             _bench(b / "table_tabular_summary.tsv", 4.0, 240.0),  # top-level file: rule = stem
             _bench(b / "train_deep" / "acrobot_dqn_block0.tsv", 100.0, 900.0),
             _bench(b / "train_deep" / "acrobot_bdqn_block0.tsv", 50.0, 800.0)]
    md = resources_table(files, cores=2)
    cells = [[c.strip() for c in line.strip("|").split("|")] for line in md.splitlines()]
    rows = {c[0]: c for c in cells}
    tab = rows["Tabular claims (Fig. 3 tabular panels, summary table)"]
    # jobs 3, CPU 44, longest 30, wall >= max(44 / 2, 30) = 30, measured wall 88, peak 240
    assert tab[2:8] == ["3", "44", "30", "30", "88", "240"]
    deep = rows["Deep claims (grid search, Fig. 3 deep panels, deep summary)"]
    assert deep[2:8] == ["2", "150", "100", "100", "300", "900"]
    everything = rows["**everything**"]
    assert everything[2:5] == ["5", "194", "100"] and everything[5] == "100"
    assert "Theory claims" not in md  # no benchmark files, no row


def test_resources_table_names_each_jobs_machine(tmp_path):
    """Published mode: a training job's machine is data/machines.json's record for its
    benchmark file (None there: not recorded); a job missing there (a local rule) ran here."""
    b = tmp_path / "results" / "benchmarks"
    files = [_bench(b / "train_deep" / "taxi_bdqn_block0.tsv", 100.0, 900.0),
             _bench(b / "train_deep" / "taxi_dqn_block0.tsv", 40.0, 900.0),
             _bench(b / "train_deep" / "acrobot_dqn_block0.tsv", 30.0, 900.0),
             _bench(b / "table_tabular_summary.tsv", 4.0, 240.0)]
    amd = {"cpu": "AMD EPYC", "host_cpu": "znver4", "numba_target": "skylake-avx512"}
    here = {"cpu": "Laptop", "numba_target": "host"}  # an older record: no host_cpu
    published = {"benchmarks/train_deep/taxi_bdqn_block0.tsv": amd,
                 "benchmarks/train_deep/taxi_dqn_block0.tsv": None}
    labels = job_machines(files, published, here)
    # sorted files: table_tabular_summary, acrobot_dqn, taxi_bdqn, taxi_dqn
    assert labels == ["Laptop, numba host", "Laptop, numba host",
                      "AMD EPYC (znver4), numba skylake-avx512", "not recorded"]
    md = resources_table(files, cores=2, machines=labels)
    assert "- AMD EPYC (znver4), numba skylake-avx512: 1 jobs, 100 CPU s" in md
    assert "- Laptop, numba host: 2 jobs, 34 CPU s" in md
    assert "- not recorded: 1 jobs, 40 CPU s" in md
    assert "| train_deep | taxi_bdqn_block0 | 100.0 | 200.0 | 900 | AMD EPYC (znver4), " in md
    assert "machine |" not in resources_table(files, cores=2)  # no record given: no column
    one = resources_table(files, cores=2, machines=["Laptop, numba host"] * len(files))
    assert "- Laptop, numba host: 4 jobs, 174 CPU s" in one
    assert "machine |" not in one  # one machine for all: the summary line, no column


def test_a_train_mode_job_takes_the_published_machine_only_with_the_published_bytes(tmp_path):
    """Train mode: data/machines.json names the machine of a benchmark file that is its
    published copy byte for byte (restored, or published from this tree); a job retrained
    here (other timings, other bytes) or never published ran here."""
    data, b = tmp_path / "data", tmp_path / "results" / "benchmarks"
    same = _bench(b / "train_deep" / "taxi_bdqn_block0.tsv", 100.0, 900.0)
    _bench(data / "benchmarks" / "train_deep" / "taxi_bdqn_block0.tsv", 100.0, 900.0)
    retrained = _bench(b / "train_deep" / "taxi_dqn_block0.tsv", 41.0, 900.0)
    _bench(data / "benchmarks" / "train_deep" / "taxi_dqn_block0.tsv", 40.0, 900.0)
    local = _bench(b / "table_tabular_summary.tsv", 4.0, 240.0)
    amd = {"cpu": "AMD EPYC", "host_cpu": "znver3", "numba_target": "host:znver3"}
    published = {"benchmarks/train_deep/taxi_bdqn_block0.tsv": amd,
                 "benchmarks/train_deep/taxi_dqn_block0.tsv": amd}
    here = {"cpu": "Laptop", "numba_target": "host"}
    labels = job_machines([same, retrained, local], published, here, published_root=data)
    # sorted files: table_tabular_summary, taxi_bdqn, taxi_dqn
    assert labels == ["Laptop, numba host", "AMD EPYC (znver3), numba host:znver3",
                      "Laptop, numba host"]
    # with no published copies to compare with (no published_root), the record goes by name
    assert job_machines([same, retrained, local], published, here)[1:] == [
        "AMD EPYC (znver3), numba host:znver3"] * 2


def test_resources_table_without_files():
    assert "no benchmark files" in resources_table([])


def test_hyper_table_keeps_source_comments(tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("a:\n  b: 3   # [paper] eq. 1\n  c:\n    d: x  # [ours] why\n")
    md = hyper_table(cfg)
    assert "| `a/b` | `3` | [paper] eq. 1 |" in md
    assert "| `a/c/d` | `x` | [ours] why |" in md


def test_hyper_table_labels_keys_with_dots_by_their_own_name(tmp_path):
    """Issue 35: `alpha_const_0.1`'s values were labelled `alpha_below_one` (the key above it)."""
    cfg = tmp_path / "c.yaml"
    cfg.write_text("r:\n  alpha_below_one:\n    source: ours\n  alpha_const_0.1:  # [ours] c\n"
                   "    source: ours2\n  odqn_chi-x:\n    chi: 0.5\n")
    md = hyper_table(cfg)
    assert "| `r/alpha_const_0.1/source` | `ours2` |" in md
    assert "| `r/odqn_chi-x/chi` | `0.5` |" in md
    assert md.count("alpha_below_one/source") == 1


@pytest.mark.parametrize("flags, verdict", [([True, True], "reproduced"),
                                            ([True, False], "partly"),
                                            ([False, False], "not reproduced")])
def test_verdicts(flags, verdict):
    assert _verdict(flags) == verdict


def _deep_summary(taxi_final, dqn_final=None):
    import pandas as pd

    rows = []
    for env, base in (("taxi_deep", 0.0), ("acrobot", -300.0)):
        for algo, shift in (("dqn", 0.0), ("bdqn", 1.0), ("odqn", 2.0)):
            auc = base + shift
            final = taxi_final if dqn_final is None or algo != "dqn" else dqn_final
            rows.append(dict(env=env, algo=algo, auc=auc, auc_ci_low=auc - 0.1,
                             auc_ci_high=auc + 0.1, final_return=final if env == "taxi_deep"
                             else auc, p_improve=0.9, p_improve_ci_low=0.8,
                             p_improve_ci_high=1.0, p_improve_auc=0.7, p_improve_auc_ci_low=0.6,
                             p_improve_auc_ci_high=0.8, fraction_reached=shift / 4))
    return pd.DataFrame(rows)


def test_deep_taxi_claim_is_inconclusive_when_nothing_learned():
    from obe.report import deep_claims

    taxi = deep_claims(_deep_summary(taxi_final=0.2))[0]
    assert taxi["verdict"] == "reproduced (inconclusive: budget)"
    assert "none learned Taxi" in taxi["measured"]
    assert "saw the maximum reward 15: BDQN 25%, DQN 0%, ODQN 50%" in taxi["measured"]
    taxi = deep_claims(_deep_summary(taxi_final=5.0))[0]
    assert taxi["verdict"] == "reproduced" and "none learned" not in taxi["measured"]
    acrobot = deep_claims(_deep_summary(taxi_final=5.0))[1]
    assert acrobot["verdict"] == "not reproduced"  # AUC CIs 1 apart: no overlap
    assert "do not overlap: ODQN learns faster than BDQN" in acrobot["measured"]
    flipped = _deep_summary(taxi_final=5.0)
    flipped.loc[flipped.algo == "bdqn", ["auc", "auc_ci_low", "auc_ci_high"]] += 3.0
    assert "BDQN learns faster than ODQN" in deep_claims(flipped)[1]["measured"]
    close = _deep_summary(taxi_final=5.0)
    close["auc_ci_low"] -= 2.0
    close["auc_ci_high"] += 2.0
    acrobot = deep_claims(close)[1]
    assert acrobot["verdict"] == "reproduced" and "overlap" not in acrobot["measured"]


def test_deep_taxi_claim_names_the_ensembles_failure_when_only_dqn_learns():
    from obe.report import deep_claims

    taxi = deep_claims(_deep_summary(taxi_final=0.05, dqn_final=4.3))[0]
    assert taxi["verdict"] == "reproduced (the ensembles do not learn Taxi)"
    assert "final return DQN 4.30 >= 1" in taxi["measured"]
    assert "BDQN 0.050 and ODQN 0.050 < 1" in taxi["measured"]
    assert "none learned" not in taxi["measured"]
    # an ensemble that learns: the plain verdict
    assert deep_claims(_deep_summary(taxi_final=2.0, dqn_final=4.3))[0]["verdict"] == "reproduced"


def _pairs(acrobot_verdict, taxi_verdict=None):
    """A deep pairs table (figures/table_deep_pairs.csv's columns that the claims read)."""
    import pandas as pd

    from obe.analysis.statistics import NOT_SHOWN
    from obe.analysis.width import verdict_class

    rows = []
    for env, margin, verdict in (("taxi_deep", 0.75, taxi_verdict or NOT_SHOWN),
                                 ("acrobot", 25.0, acrobot_verdict)):
        for base in ("bdqn", "dqn"):
            for score in ("auc", "final_return"):
                rows.append(dict(env=env, method="odqn", baseline=base, score=score, n=100,
                                 delta=1.0, delta_low=-2.0, delta_high=4.0, tost_low=-1.5,
                                 tost_high=3.5, p_tost=0.01, min_margin=3.5, margin=margin,
                                 verdict=verdict, outcome=verdict_class(verdict)))
    return pd.DataFrame(rows)


def test_deep_claims_are_decided_by_the_paired_differences():
    """Issue 35: with the pairs table, Acrobot's "nearly identical" needs equivalence (no
    difference detected is "inconclusive", whatever the intervals' overlap), and Taxi's
    "outperforms" a paired difference whose CI excludes 0."""
    from obe.analysis.statistics import BETTER, EQUIVALENT, NOT_SHOWN, WORSE
    from obe.report import INCONCLUSIVE, deep_claims

    close = _deep_summary(taxi_final=5.0)
    close["auc_ci_low"] -= 2.0
    close["auc_ci_high"] += 2.0  # the intervals overlap: "reproduced" by the paper's reading
    assert deep_claims(close)[1]["verdict"] == "reproduced"
    taxi, acrobot, _ = deep_claims(close, pairs=_pairs(NOT_SHOWN))
    assert acrobot["verdict"] == INCONCLUSIVE
    assert "ODQN - BDQN +1.0 [-2.0, 4.0], TOST interval [-1.5, 3.5]" in acrobot["measured"]
    assert "margin +-25" in acrobot["measured"] and "equivalence" in acrobot["claim"]
    assert taxi["verdict"] == "not reproduced"  # Taxi: no difference shown, no outperforming
    equivalent = EQUIVALENT.format(margin=25.0)
    assert deep_claims(close, pairs=_pairs(equivalent))[1]["verdict"] == "reproduced"
    assert deep_claims(close, pairs=_pairs(WORSE))[1]["verdict"] == "not reproduced"
    assert deep_claims(close, pairs=_pairs(NOT_SHOWN, BETTER))[0]["verdict"] == "reproduced"


def test_the_conclusions_outperforms_claim_has_a_verdict_per_baseline():
    """Issue 35 item 2: ODQN against each comparison method the paper names, DQN included;
    beating some of them is "partly", and each baseline's verdict is in the measured cell."""
    from obe.analysis.statistics import BETTER, NOT_SHOWN, WORSE
    from obe.report import deep_claims

    summary = _deep_summary(taxi_final=5.0)
    claim = deep_claims(summary, pairs=_pairs(NOT_SHOWN, BETTER))[-1]
    assert claim["claim"].startswith("Conclusion: ODQN outperforms the comparison methods")
    assert claim["verdict"] == "partly"
    assert "taxi_deep: vs DQN +1.000 [-2.000, 4.000]" in claim["measured"]
    assert "acrobot: vs BDQN +1.0 [-2.0, 4.0]" in claim["measured"]
    assert deep_claims(summary, pairs=_pairs(BETTER, BETTER))[-1]["verdict"] == "reproduced"
    assert deep_claims(summary, pairs=_pairs(WORSE, WORSE))[-1]["verdict"] == "not reproduced"
    assert len(deep_claims(summary)) == 2  # without the pairs table: no such row


def _readings(over=None):
    """A deep readings table (figures/table_deep_readings.csv's columns that the note reads)."""
    nan = float("nan")
    rows = [dict(reading="bdqn_baseline", algo="bdqn", n=20, verdict="baseline",
                 verdict_control=nan, bdqn_same=nan),
            dict(reading="bdqn_step", algo="bdqn", n=20, verdict="above", verdict_control="above",
                 bdqn_same=nan, delta_control=5.0, delta_control_low=4.0, delta_control_high=6.0),
            dict(reading="odqn_step", algo="odqn", n=20, verdict="above", verdict_control="above",
                 bdqn_same="bdqn_step", verdict_same="no difference", delta_same=-1.0,
                 delta_same_low=-3.0, delta_same_high=1.0, delta_control=4.0,
                 delta_control_low=3.0, delta_control_high=5.0),
            dict(reading="odqn_chi", algo="odqn", n=20, verdict="no difference",
                 verdict_control="no difference", bdqn_same=nan)]
    df = pd.DataFrame(rows)
    for (reading, col), v in (over or {}).items():
        df.loc[df.reading == reading, col] = v
    return df


def test_deep_taxi_claim_cites_the_readings():
    from obe.report import deep_claims, readings_note

    taxi = deep_claims(_deep_summary(taxi_final=0.05, dqn_final=4.3), _readings())[0]
    assert "the deep readings on the 20 grid seeds" in taxi["measured"]
    assert "ODQN beats BDQN under none of its 2 readings" in taxi["measured"]
    assert "bdqn_step +5.00 [4.00, 6.00], odqn_step +4.00 [3.00, 5.00]" in taxi["measured"]
    assert "odqn_step against bdqn_step -1.00 [-3.00, 1.00] (no difference)" in taxi["measured"]
    assert taxi["verdict"] == "reproduced (the ensembles do not learn Taxi)"  # not its input
    # an ODQN reading above BDQN with the same change is named
    assert "under odqn_step of its 2" in readings_note(
        _readings({("odqn_step", "verdict_same"): "above"}))
    # one with no BDQN counterpart counts by its difference to the baseline alone
    assert "under odqn_chi of its 2" in readings_note(
        _readings({("odqn_chi", "verdict"): "above"}))
    quiet = _readings({("bdqn_step", "verdict_control"): "no difference",
                         ("odqn_step", "verdict_control"): "no difference"})
    assert "no change raises the curve mean" in readings_note(quiet)
    assert "deep readings" not in deep_claims(_deep_summary(taxi_final=0.05))[0]["measured"]


def test_resources_table_row_for_the_long_chains(tmp_path):
    """Issue 24: the training at N > 100 gets its own row beside the whole scaling group."""
    b = tmp_path / "benchmarks" / "train_scaling"
    files = [_bench(b / "chain100_oql_block0.tsv", 5.0, 300.0),
             _bench(b / "chain150_oql_block0.tsv", 20.0, 310.0),
             _bench(b / "chain400_bql_block0.tsv", 200.0, 320.0)]
    cells = [[c.strip() for c in line.strip("|").split("|")]
             for line in resources_table(files, cores=2).splitlines()]
    rows = {c[0]: c for c in cells}
    long = rows["of which the training at N > 100 (issue 24)"]
    assert long[2:5] == ["2", "220", "200"]
    whole = [c for k, c in rows.items() if k.startswith("Beyond the paper: time to the far")][0]
    assert whole[2:4] == ["3", "225"]


def test_the_verdict_table_links_every_claim_to_the_section_that_decides_it():
    """Issue 35 item 5: one table up front, each row's link the heading's id in the HTML."""
    import markdown

    from obe.report import anchor, verdicts_markdown

    halves = [("Claims, tabular half", [{"claim": "a | b", "verdict": "reproduced"}]),
              ("Claims, theory (Sec. II)", [{"claim": "c", "verdict": "not reproduced"}])]
    table = verdicts_markdown(halves)
    assert table.splitlines()[2] == ("| a / b | **reproduced** "
                                     "| [Claims, tabular half](#claims-tabular-half) |")
    assert "(#claims-theory-sec-ii)" in table
    for title, _ in halves:
        html = markdown.markdown(f"## {title}", extensions=["toc"])
        assert f'id="{anchor(title)}"' in html


def test_a_censored_median_is_not_printed_as_the_budget():
    """Issue 35 item 4: with more than half of a row's seeds censored its median is the budget;
    the claims' notes say it was not reached instead of printing 200,000 steps."""
    from obe.report import tabular_claim_checks

    rows = []
    for env in ("chain", "taxi"):
        for algo, med, frac in (("ql", 5000.0, 1.0), ("oiql", 900.0, 1.0), ("bql", 200000.0, 0.03),
                                ("oql", 90000.0, 0.92)):
            rows.append({"env": env, "algo": algo, "auc": 1.0, "final_return": 1.0,
                         "median_steps_to_max": med, "fraction_reached": frac})
    notes = " ".join(c["note"] for c in tabular_claim_checks(pd.DataFrame(rows), 0.9))
    assert "200,000" not in notes
    assert "BQL not reached (3% of seeds saw it)" in notes and "OQL 90,000 (92% reached)" in notes


def test_the_conclusions_finds_high_values_fast_is_checked_on_every_env():
    """Issue 35 item 2: "OQL finds high values fast in all the problems" (conclusion) is checked
    on Frozen Lake too, where Sec. III-A's time_to_max claim is not made."""
    from obe.report import tabular_claim_checks, tabular_claims

    rows = []
    for env, oql in (("chain", 90000.0), ("taxi", 200000.0), ("frozenlake", 5000.0)):
        for algo, med in (("ql", 50000.0), ("oiql", 900.0), ("bql", 200000.0), ("oql", oql)):
            rows.append({"env": env, "algo": algo, "auc": 1.0, "final_return": 1.0,
                         "median_steps_to_max": min(med, 6000.0) if env == "frozenlake"
                         and algo != "oql" else med, "fraction_reached": 1.0})
    checks = [c for c in tabular_claim_checks(pd.DataFrame(rows), 0.9) if c["claim"] == "fast_all"]
    assert {c["env"]: c["holds"] for c in checks} == {"chain": False, "taxi": False,
                                                       "frozenlake": True}
    claim = next(c for c in tabular_claims(pd.DataFrame(rows), 0.9) if "all the problems" in c["claim"])
    assert claim["verdict"] == "partly" and "frozenlake: median steps to max OQL 5,000" in \
        claim["measured"]


def test_the_claims_against_the_others_say_it_baseline_by_baseline():
    """Issue 35 item 2: 'OQL learns faster than the other algorithms' fails if one baseline
    beats it; the row also says, per baseline, in which envs OQL is ahead."""
    from obe.report import per_baseline

    rows = [{"env": e, "algo": a, "auc": auc, "median_steps_to_max": m}
            for e, vals in {"chain": {"ql": (5, 10), "bql": (1, 90), "oql": (3, 50)},
                            "taxi": {"ql": (9, 20), "bql": (2, 200), "oql": (4, 200)}}.items()
            for a, (auc, m) in vals.items()]
    df = pd.DataFrame(rows)
    assert per_baseline(df, "auc_best") == (
        "per baseline, OQL's AUC above QL's in 0 of 2 envs, BQL's in 2 of 2 envs (chain, taxi)")
    text = per_baseline(df, "time_to_max")
    # chain: OQL 50 below BQL's 90, above QL's 10; taxi: 200 against 200 is a tie
    assert "QL's in 0 of 2 envs, BQL's in 1 of 2 envs (chain)" in text and "tie" in text


def test_every_figure_is_numbered_captioned_and_indexed():
    from obe.report import figure_index, number_figures

    md = ("intro\n![a](../figures/fig3_returns_taxi.png)\ntext\n"
          "![b](../figures/something_new.png)\n")
    body, captions = number_figures(md)
    assert captions == ["Fig. 3, taxi: average greedy return with its 95% CI over the seeds",
                        "something new"]
    assert '<a id="figure-2"></a>![Figure 2]' in body and "*Figure 2. something new.*" in body
    assert "![Figure 1](../figures/fig3_returns_taxi.png)" in body
    index = figure_index(captions)
    assert "[Figure 1](#figure-1)" in index and "[Figure 2](#figure-2)" in index


def test_the_bql_source_section_reads_its_numbers_from_the_tables_and_the_config():
    """Issue 35 item 7: the section on BQL against Osband et al. (2016) states this BQL's
    settings from the config, its numbers from the summary and chain-scaling tables (a median
    that is not reached says so, never the budget), and marks the source's column as not read."""
    import yaml

    from obe.report_tabular import NOT_READ, bql_source_markdown

    config = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    summary = pd.read_csv(ROOT / "figures" / "table_tabular_summary.csv")
    scaling = pd.read_csv(ROOT / "figures" / "table_chain_scaling.csv")
    text = bql_source_markdown(summary, scaling, config)
    bql = summary[(summary.env == "chain") & (summary.algo == "bql")].iloc[0]
    assert f"{bql.fraction_reached:.0%} of {bql.n} seeds" in text
    assert f"M = {config['tabular']['hyper']['n_members']}" in text
    assert text.count(f"| {NOT_READ} |") == 10 and "blocked" in text
    assert f"{bql.budget:,}" not in text.split("Measured")[1]  # censored: "not reached"
    # another config and another table give other text
    config["tabular"]["hyper"]["n_members"] = 7
    more = summary.copy()
    more.loc[(more.env == "chain") & (more.algo == "bql"), "fraction_reached"] = 0.5
    other = bql_source_markdown(more, None, config)
    assert "M = 7" in other and "50% of 64 seeds" in other and "chain's length" not in other
