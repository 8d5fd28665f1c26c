"""Issue 35 item 6: every number the README's verdict list ("What you get") quotes is read here
from the generated table or the config it comes from, and a number in that list without a
declared source fails the test (not the reader). Each source is a function of the committed
tables; the quoted text must appear verbatim in the section."""
import re
from pathlib import Path

import pandas as pd
import pytest

from obe.workflow.config import PAPER_CONFIG, load_config

from tests.report.quoting import stale, unsourced

ROOT = Path(__file__).resolve().parents[2]
FIG = ROOT / "figures"
README = (ROOT / "README.md").read_text()
SECTION = " ".join(README[README.index("## What you get"):README.index("![Fig. 3]")].split())


def _csv(name):
    return pd.read_csv(FIG / name)


def _deep_final(algo):
    t = _csv("table_deep_summary.csv")
    return t[(t.env == "taxi_deep") & (t.algo == algo)].final_return.iloc[0]


def _acrobot_pair():
    t = _csv("table_deep_pairs.csv")
    r = t[(t.env == "acrobot") & (t.baseline == "bdqn") & (t.score == "auc")].iloc[0]
    return f"{r.delta:+.1f} [{r.delta_low:.1f}, {r.delta_high:.1f}]"


def _scaling(algo, col):
    t = _csv("table_chain_scaling.csv")
    return t[t.algo == algo][col].iloc[0]


def _count_bonus_behind() -> str:
    """OQL (both etas) behind the count-bonus learners on the curve mean, in how many of the
    paired comparisons (figures/table_count_bonus_pairs.csv)."""
    t = _csv("table_count_bonus_pairs.csv")
    auc = t[t.score == "auc"]
    return f"beat OQL on AUC in {int((auc.outcome == 'worse').sum())} of {len(auc)} pairs"


def _quotes(config) -> dict[str, str]:
    """{quoted text: its source's value, formatted as the README quotes it}."""
    sc = config["scaling"]
    readings = _csv("table_sensitivity.csv").reading.nunique() - 1  # the baseline is not one
    q = {
        "each of 19 readings": f"each of {readings} readings",
        "final return 1.17 vs 3.57, DQN 6.22, of 15": (
            f"final return {_deep_final('odqn'):.2f} vs {_deep_final('bdqn'):.2f}, DQN "
            f"{_deep_final('dqn'):.2f}, of 15"),
        "ODQN - BDQN +16.2 [-5.0, 37.3]": f"ODQN - BDQN {_acrobot_pair()}",
        "chain N = 10-400": f"chain N = {min(sc['lengths'])}-{max(sc['lengths'])}",
        "N^2.03 (QL N^2.68)": (f"N^{_scaling('oql', 'exponent'):.2f} "
                               f"(QL N^{_scaling('ql', 'exponent'):.2f})"),
        "overtaking QL at N = 176": f"overtaking QL at N = {_scaling('ql', 'crossover_n'):.0f}",
        "beat OQL on AUC in 12 of 12 pairs": _count_bonus_behind(),
    }
    return q


#: Numbers in the section that are not results (quoting.py's kinds).
LITERALS = {"paper": ("eq. 12's", "eq. 8's", "gamma^2/2")}


def test_every_quoted_number_is_its_sources():
    assert not stale(SECTION, _quotes(load_config(PAPER_CONFIG)))


def test_no_number_in_the_verdict_list_without_a_source():
    rest = re.sub(r"\[`paper/report.md`\]\(paper/report.md\)", " ", SECTION)
    stray = unsourced(rest, _quotes(load_config(PAPER_CONFIG)), LITERALS)
    assert not stray, (f"numbers in README's 'What you get' without a declared source in "
                       f"{Path(__file__).name}: {stray}")


@pytest.mark.parametrize("quoted", ["each of 19 readings"])
def test_a_changed_source_is_caught(quoted, monkeypatch):
    """The check can fail: a stale quote (one reading more in the table) is named."""
    config = load_config(PAPER_CONFIG)
    real = _csv

    def one_more(name):
        t = real(name)
        if name == "table_sensitivity.csv":
            t = pd.concat([t, t.iloc[:1].assign(reading="extra")], ignore_index=True)
        return t

    monkeypatch.setattr(__import__(__name__), "_csv", one_more)
    assert _quotes(config)[quoted] != quoted
