"""The stale-number machinery itself (tests/report/quoting.py) can fail: a number without a
source, a moved source, a vanished quote and a context-free literal are each named."""
import pytest

from tests.report.quoting import numbers, stale, unsourced

DOC = "OQL grows as N^2.03 over N = 10-400 (7/20 seeds); run `snakemake --cores 2`; see eq. 12."


def test_numbers_reads_ranges_fractions_and_exponents_but_not_identifiers():
    assert numbers(DOC) == ["2.03", "10", "400", "7", "20", "2", "12"]
    assert numbers("results/width/odqn_conv_h512_boot.csv fig3.png block_0 v2") == []
    assert numbers("-0.034 [-0.062, -0.005] and 91,600 CPU-s") == ["-0.034", "-0.062", "-0.005",
                                                                    "91,600"]


def test_every_number_covered_passes_and_one_left_is_named():
    quotes = {"N^2.03": "N^2.03", "N = 10-400": "N = 10-400", "7/20 seeds": "7/20 seeds"}
    literals = {"command": ["--cores 2"], "paper": ["eq. 12"]}
    assert unsourced(DOC, quotes, literals) == []
    assert unsourced(DOC, {k: v for k, v in quotes.items() if k != "7/20 seeds"},
                     literals) == ["7", "20"]


def test_a_moved_source_and_a_vanished_quote_are_stale():
    assert stale(DOC, {"N^2.03": "N^2.03"}) == []
    assert stale(DOC, {"N^2.03": "N^2.05"}) == ["quotes 'N^2.03'; its source now gives 'N^2.05'"]
    assert "no longer in the document" in stale(DOC, {"N^3.10": "N^3.10"})[0]


def test_literals_need_context_a_known_kind_and_to_be_there():
    with pytest.raises(ValueError, match="no context"):
        unsourced(DOC, {}, {"command": ["2"]})
    with pytest.raises(ValueError, match="kind"):
        unsourced(DOC, {}, {"misc": ["eq. 12"]})
    with pytest.raises(AssertionError, match="no longer in the document"):
        unsourced(DOC, {}, {"paper": ["eq. 13"]})
