"""Figure commands draw with numpy's AVX2 paths on every host (obe.numpy_target): the committed
figures then regenerate byte for byte on AVX-512 hosts too; other commands keep the host's."""
import argparse
import re
import subprocess
import sys
from pathlib import Path

from obe.cli import parser
from obe.numpy_target import DISABLED, VAR

ROOT = Path(__file__).resolve().parents[2]

_PROBE = """
import os, sys
import obe.cli as cli
def run(args):
    import numpy._core._multiarray_umath as m
    print(os.environ.get("{var}"), m.__cpu_features__["X86_V4"], m.__cpu_features__["AVX512_ICL"],
          sep="|")
cli.run = run
cli.main(sys.argv[1:])
"""


def _probe(*argv, env=None):
    import os

    env = {k: v for k, v in os.environ.items() if k != VAR} | (env or {})
    out = subprocess.run([sys.executable, "-c", _PROBE.format(var=VAR), *argv], env=env,
                         capture_output=True, text=True, timeout=120, check=True)
    return out.stdout.strip().split("|")


def test_a_figure_command_runs_without_numpys_avx512_paths():
    assert _probe("plot", "entropic_map", "--out", "x.png") == [DISABLED, "False", "False"]
    assert _probe("scaling-plot", "--table", "t.csv", "--ci", "0.95", "--out", "x.png")[0] == \
        DISABLED


def test_other_commands_keep_the_hosts_paths():
    assert _probe("restore", "--packed", "a.csv.xz", "--out", "a.csv.gz")[0] == "None"


def test_a_users_setting_wins():
    assert _probe("plot", "entropic_map", "--out", "x.png", env={VAR: "AVX512_SPR"})[0] == \
        "AVX512_SPR"


def test_too_late_once_numpy_is_loaded(monkeypatch):
    import numpy  # noqa: F401  (loaded by this test process already)

    from obe.numpy_target import pin

    monkeypatch.delenv(VAR, raising=False)
    assert pin() is None


def _figure_rules():
    """(rule, argv of its `python -m obe` command) for every rule of workflow/ that writes a
    .png/.pdf (an output with {ext} or .png)."""
    text = "\n".join(p.read_text() for p in sorted((ROOT / "workflow" / "rules").glob("*.smk")))
    for block in re.split(r"\n(?=rule \w+:)", text):
        m = re.match(r"rule (\w+):", block)
        if not m or "shell:" not in block:
            continue
        outputs = block.split("output:", 1)[-1].split("log:", 1)[0]
        if "{ext}" not in outputs and ".png" not in outputs:
            continue
        shell = "".join(re.findall(r'"([^"]*)"', block.split("shell:", 1)[1]))
        cmd = re.search(r"python -m obe ((?:[a-z][\w-]* ?)+)", shell)
        yield m.group(1), (cmd.group(1).split() if cmd else None)


def _defaults(p: argparse.ArgumentParser, words: list[str]) -> dict:
    """The defaults of the (sub)command that ``words`` name (their leading subcommand names)."""
    defaults = dict(p._defaults)
    for word in words:
        subs = [a for a in p._actions if isinstance(a, argparse._SubParsersAction)]
        if not subs or word not in subs[0].choices:
            break
        p = subs[0].choices[word]
        defaults |= p._defaults
    return defaults


def test_every_figure_rule_runs_a_figure_command():
    rules = list(_figure_rules())
    assert len(rules) >= 10, rules  # the figure rules of the DAG were found
    p = parser()
    for rule, argv in rules:
        assert argv, f"{rule}: no python -m obe command"
        assert _defaults(p, argv).get("draws_figure"), f"{rule}: {argv} does not pin numpy"
    assert not _defaults(p, ["restore"]).get("draws_figure")
