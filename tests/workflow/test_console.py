"""The console plugin's line rule (src/snakemake_logger_plugin_obe, issue 21 item 3)."""
import pytest

from snakemake_logger_plugin_obe import LIMIT, shorten, shorten_text

FILES = ", ".join(f"results/runs/tabular/chain/ql/block{i}.csv.gz" for i in range(40))


def test_a_long_job_field_is_cut_at_an_item_boundary_and_says_how_much():
    line = f"    input: {FILES}"
    short = shorten(line)
    assert len(short) <= LIMIT and short.startswith("    input: results/runs/")
    head, note = short.split(" ... ")
    assert FILES.startswith(head[len("    input: "):])  # whole items, in order
    assert head.endswith(".csv.gz")  # cut after a separator, not inside a path
    left = line[len(head):]
    assert note == f"(+{left.count(', ')} items, {len(left)} chars more)"


def test_short_lines_errors_and_asked_for_commands_stay_whole():
    assert shorten("    input: a, b") == "    input: a, b"
    error = "error: " + "results/x.csv.gz holds a run of another spec " * 20 + "; delete it and rerun"
    assert shorten(error) == error  # an error's one line is never cut
    shell = "    shell: python -m obe train --spec '" + "x" * 2000 + "'"
    assert len(shorten(shell)) <= LIMIT
    assert shorten(shell, keep_shell=True) == shell  # snakemake -p asked for it


def test_a_bare_list_is_wrapped_with_nothing_left_out():
    rules = "        " + ", ".join(f"rule_name_{i}" for i in range(60))
    wrapped = shorten(rules).split("\n")
    assert len(wrapped) > 1 and all(len(w) <= LIMIT and w.startswith("        ") for w in wrapped)
    assert " ".join(w.strip() for w in wrapped) == rules.strip()


@pytest.mark.parametrize("full", ["1", None])
def test_obe_console_full_turns_it_off(monkeypatch, full):
    text = f"rule x:\n    input: {FILES}"
    if full:
        monkeypatch.setenv("OBE_CONSOLE_FULL", full)
    else:
        monkeypatch.delenv("OBE_CONSOLE_FULL", raising=False)
    assert (shorten_text(text) == text) == bool(full)


def test_the_banners_command_line_is_wrapped_whole():
    line = "  Command: snakemake --cores 2 figures --config " + " ".join(
        f"key{i}=/tmp/pytest-of-root/pytest-1/smoke0/x{i}" for i in range(12))
    wrapped = shorten(line).split("\n")
    assert len(wrapped) > 1 and all(len(w) <= LIMIT for w in wrapped)
    assert wrapped[0].startswith("  Command: ") and wrapped[1].startswith("      ")
    assert " ".join(w.strip() for w in wrapped) == line.strip()
