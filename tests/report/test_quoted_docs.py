"""Issue 35 item 6 for three hand-written documents: data/README.md (the provenance of the
published data), docs/extending.md (what adding a learner touches) and docs/cluster.md (the SLURM
profile's settings and the measured resources). Every number each one shows is read here from
the file it comes from (the config, a committed spec, benchmark record or choice file under
data/, the profiles, the source files a worked example counts lines of) or is a literal of a
named kind (tests/report/quoting.py); a number in neither fails the test, not the reader."""
from __future__ import annotations

import ast
import csv
import json
import lzma
import math
import re
import sys
import tomllib
from functools import lru_cache
from pathlib import Path

import pandas as pd
import pytest
import yaml

from obe.workflow.config import PAPER_CONFIG, load_config
from obe.workflow.resources import MARGIN, doc_table, measure
from obe.workflow.specs import scaling_eval_every, scaling_steps

from tests.report.quoting import commands_exist, stale, unsourced

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "data"
WORDS = ("zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten")


def _flat(text: str) -> str:
    """Whitespace as one space (a quote may run over a line break of the document)."""
    return " ".join(text.split())


def _doc(name: str) -> str:
    return _flat((ROOT / name).read_text())


# --------------------------------------------------------------------------- the sources
@lru_cache(maxsize=1)
def _paper_config() -> dict:
    return load_config(PAPER_CONFIG)


def _config() -> dict:
    return _paper_config()


def _text(rel: str) -> str:
    """A committed file's text (a profile's comments, a source file of the worked example)."""
    return (ROOT / rel).read_text()


def _json(rel: str):
    return json.loads((DATA / rel).read_text())


def _spec(rel: str) -> dict:
    """The run spec a packed table under data/ stores once (data/README.md's own recipe)."""
    first = lzma.open(DATA / rel, "rt").readline()
    return json.loads(next(csv.reader([first.split("config-field=", 1)[1]]))[-1])


def _bench() -> pd.DataFrame:
    """Every committed benchmark record: its path under data/, wall s, cpu_time and the CPU
    (data/machines.json's ``host_cpu``) it ran on."""
    machines = _json("machines.json")
    rows = []
    for path in sorted((DATA / "benchmarks").rglob("*.tsv")):
        rel = path.relative_to(DATA).as_posix()
        b = pd.read_csv(path, sep="\t").iloc[0]
        rows.append({"rel": rel, "s": b.s, "cpu": b.cpu_time,
                     "host": (machines.get(rel) or {}).get("host_cpu")})
    return pd.DataFrame(rows)


def _cpu(pattern: str) -> pd.DataFrame:
    t = _bench()
    return t[t.rel.str.fullmatch(pattern)]


def _taxi_readings() -> dict[str, dict]:
    """The published deep readings on Taxi: {name: the spec its table stores}."""
    specs = {p.parent.name: _spec(p.relative_to(DATA).as_posix())
             for p in sorted((DATA / "runs/deep_readings").glob("*/block0.csv.xz"))}
    return {name: s for name, s in specs.items() if s["env"] == "taxi"}


def _ten(x: float) -> str:
    """To the nearest 10, with thousands separators (as the documents round CPU seconds)."""
    return f"{round(x, -1):,.0f}"


# --------------------------------------------------------------------------- data/README.md
def _data_readme_quotes() -> dict[str, str]:
    c = _config()
    deep, sc = c["deep"], c["scaling"]
    grid = deep["grid"]
    # the grid's first round (part 1): every (algo, network, hidden, bootstrap) of the base
    # lists; DQN has no bootstrap
    first_round = sum(len(grid["network"]["taxi"]) * len(grid["hidden"]["taxi"])
                      * (len(grid["bootstrap"]) if algo == "bdqn" else 1)
                      for algo in grid["algorithms"])
    ext = deep["grid"]["extend"]["taxi"][0]
    steps = deep["final"]["n_steps"]
    earlier = re.search(r"earlier (\d+k) budget", _text("config/config.yaml")).group(1)
    lengths = sorted(sc["lengths"])
    # the lengths trained before issue 24: their evaluation period is still scaling.eval_every
    unchanged = max(n for n in lengths if scaling_eval_every(c, n) == sc["eval_every"])
    later = [n for n in lengths if unchanged < n < lengths[-1]]  # this section's lengths
    oql = {n: _cpu(rf"benchmarks/train_scaling/chain{n}_oql_block0\.tsv").cpu.iloc[0]
           for n in (later[0], later[1])}
    step = {n: _spec(f"runs/scaling/chain{n}/oql/block0.csv.xz")["steps"] for n in oql}
    bql_late = lengths[-2]
    assert (DATA / f"runs/scaling/chain{bql_late}/bql/block0.csv.xz").exists()
    gamma = sc["gamma_check"]
    choice = _json("grid/taxi_choice.json")["bdqn"]
    nets = {(r["network"], r["hyper"]["hidden"], r["hyper"]["bootstrap"]) for r in
            _taxi_readings().values()}
    assert nets == {(choice["network"], choice["hidden"], choice["bootstrap"])}, nets
    net, hidden, boot = nets.pop()
    tune = c["count_bonus"]["tune"]["seeds"]
    return {
        # Provenance of the deep tables
        "deep tables (50,000 steps": f"deep tables ({steps:,} steps",
        "overlay of the 10k config": f"overlay of the {earlier} config",
        "The 18 conv and one-hot Taxi grid points": (f"The {first_round} conv and one-hot Taxi "
                                                     "grid points"),
        "the BDQN conv 128 grid points": (f"the {ext['algo'].upper()} {ext['network']} "
                                          f"{ext['hidden']} grid points"),
        "unchanged by the 50k regeneration": f"unchanged by the {steps // 1000}k regeneration",
        # The chain-scaling tables at N = 150, 200, 300
        "tables at N = 150, 200, 300": f"tables at N = {', '.join(map(str, later))}",
        "`runs/scaling/chain{150,200,300}/`": (f"`runs/scaling/chain{{"
                                               f"{','.join(map(str, later))}}}/`"),
        "its N = 300 table is in the next section": (f"its N = {bql_late} table is in the next "
                                                     "section"),
        "The tables at N <= 100 are unchanged": f"The tables at N <= {unchanged} are unchanged",
        "OQL at N = 200: 53 CPU-s, 3.7x its N = 150 time for 1.8x the steps": (
            f"OQL at N = {later[1]}: {oql[later[1]]:.0f} CPU-s, "
            f"{oql[later[1]] / oql[later[0]]:.1f}x its N = {later[0]} time for "
            f"{step[later[1]] / step[later[0]]:.1f}x the steps"),
        # The chain-scaling tables at N = 400, BQL at N = 300, and the discount check
        "tables at N = 400, BQL at N = 300": (f"tables at N = {lengths[-1]}, BQL at "
                                             f"N = {bql_late}"),
        "with `400` added to `scaling.lengths`": f"with `{lengths[-1]}` added to `scaling.lengths`",
        "`runs/scaling_gamma/chain{300,400}/": (f"`runs/scaling_gamma/chain{{"
                                                f"{','.join(map(str, gamma['lengths']))}}}/"),
        "at gamma = 1 - 1/N": f"at gamma = 1 - {gamma['discount_c']:g}/N",
        # The deep readings on Taxi
        "(`grid/taxi/bdqn_conv_h256_noboot`)": (
            f"(`grid/taxi/bdqn_{choice['network']}_h{choice['hidden']}_"
            f"{'boot' if choice['bootstrap'] else 'noboot'}`)"),
        "the grid choice conv/256/no-boot merged": (
            f"the grid choice {net}/{hidden}/{'boot' if boot else 'no-boot'} merged"),
        "--checkpoint-every 5000": f"--checkpoint-every {deep['checkpoint_every']}",
        # The count-bonus comparison
        "20 tuning seeds 1000-1019": (f"{tune['count']} tuning seeds {tune['first']}-"
                                      f"{tune['first'] + tune['count'] - 1}"),
    }


#: Numbers of data/README.md that are not results or settings of the committed config.
DATA_README_LITERALS = {
    "example": ("skiprows=1", 'split("config-field=", 1)[1]]))[-1])'),  # the pandas recipe
    "command": ("snakemake --cores 2 publish", "--algos dqn bdqn odqn --seeds 3 --steps 400",
                "snakemake --cores 1 results/runs/scaling/chain<N>/<algo>/block0.csv.gz",
                "snakemake --cores 1 results/runs/<...>/block0.csv.gz", "--threads 1",
                "a 3-seed BDQN and ODQN fused + FTZ digest",
                "snakemake --cores 2 results/count_bonus/section.md"),
    "prose": ("(1 if it was seen within the budget, else 0)", "the 2-core development VM",
              "of part 1 ran at", "with the 2 cores shared"),
    "date": ("made by parts, 2026-12-15", "next session (2026-12-16, 21:41-23:30)"),
    "issue": ("(issue 24, 2026-12-16)", "(issue 23, 2026-12-16)",  # the issue, and the day
              "(issue 36 item 5, 2026-12-25)", "(issue 34, 2026-12-25)"),
    # commit hashes (those that start with a digit), and a setting of the config at the commits
    # the section names (scaling.max_n, since removed: `git show a163dff:config/config.yaml`
    # has `max_n: {bql: 200}`; 497263c dropped it)
    "version": ("07e91cf", "15d5ed6", "2bcdf29", "497263c", "11c681f", "9f1e453", "26abda2",
                "84d2fb8",
                "BQL ran up to N = 200 only then"),
    # the load of the shared machine while the jobs ran (uptime), not recorded in any file
    "measured": ("(load 15-33 on 2 cores)", "by 4-10 processes (load 4-10)",
                 "with 2-6 other processes", "loaded 3-7"),
}
DATA_README_COMMANDS = ("snakemake --cores 1 results/runs/scaling/chain<N>/<algo>/block0.csv.gz",
                        "snakemake --cores 1 results/runs/<...>/block0.csv.gz",
                        "python -m obe train --spec")


# --------------------------------------------------------------------------- docs/extending.md
KERNEL = "src/obe/algorithms/tabular/kernel.py"
REFERENCE = "src/obe/algorithms/tabular/reference.py"


def _tree(rel: str) -> ast.Module:
    return ast.parse(_text(rel))


def _entry_lines(name: str) -> int:
    """Lines of ``name``'s ``Algorithm(...)`` entry in src/obe/catalog.py."""
    for node in ast.walk(_tree("src/obe/catalog.py")):
        if (isinstance(node, ast.Call) and getattr(node.func, "id", None) == "Algorithm"
                and node.args and getattr(node.args[0], "value", None) == name):
            return node.end_lineno - node.lineno + 1
    raise AssertionError(f"no Algorithm({name!r}, ...) in src/obe/catalog.py")


def _body_lines(rel: str, function: str) -> int:
    """Lines of a function's body (its docstring and statements, the ``def`` line aside)."""
    for node in ast.walk(_tree(rel)):
        if isinstance(node, ast.FunctionDef) and node.name == function:
            return node.end_lineno - node.body[0].lineno + 1
    raise AssertionError(f"no {function} in {rel}")


def _branch(rel: str, test: str) -> ast.If:
    for node in ast.walk(_tree(rel)):
        if isinstance(node, ast.If) and ast.unparse(node.test) == test:
            return node
    raise AssertionError(f"no branch `if {test}` in {rel}")


def _branch_lines(rel: str, test: str) -> int:
    """Lines of the branch ``elif <test>:``, its own line included."""
    node = _branch(rel, test)
    return node.body[-1].end_lineno - node.lineno + 1


def _kernel_slots(test: str) -> list[str]:
    """The packed slots (``P_*``) the kernel's branch ``elif <test>:`` reads, in order."""
    node = _branch(KERNEL, test)
    return list(dict.fromkeys(n.id for stmt in node.body for n in ast.walk(stmt)
                              if isinstance(n, ast.Name) and n.id.startswith("P_")))


def _files_naming(*names: str) -> list[str]:
    """The .py files under src/ that name every one of ``names`` (the learners' wiring; a
    section's own analysis names one learner at most)."""
    return sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "src").rglob("*.py")
                  if all(n in p.read_text().lower() for n in names))


def _extending_quotes() -> dict[str, str]:
    hyper = _text("src/obe/algorithms/tabular/hyper.py")
    ensemble = re.search(r"n_members \(M\) must be >= (\d+)", hyper).group(1)
    single = re.search(r"not ensemble and self\.n_members != (\d+)", hyper).group(1)
    files = _files_naming("mbieql", "ucbq")
    assert files == sorted(["src/obe/catalog.py", KERNEL, REFERENCE]), files  # the 3 steps
    slots = _kernel_slots("code == UCBQ")
    cliff = next(ast.literal_eval(n.value)
                 for n in _tree("tests/environments/test_toy_text.py").body
                 if isinstance(n, ast.Assign) and getattr(n.targets[0], "id", None) == "CLIFF")
    model = cliff["model"]
    return {
        # The registry
        "(`n_members` >= 2, else exactly 1)": (f"(`n_members` >= {ensemble}, else exactly "
                                               f"{single})"),
        # A tabular algorithm
        "Files under `src/`: three": f"Files under `src/`: {WORDS[len(files)]}",
        "(3 and 5 lines)": f"({_entry_lines('mbieql')} and {_entry_lines('ucbq')} lines)",
        "`_update_mbieql` (5 lines)": (f"`_update_mbieql` "
                                       f"({_body_lines(KERNEL, '_update_mbieql')} lines)"),
        "`_update_ucbq` (12 lines)": (f"`_update_ucbq` "
                                      f"({_body_lines(KERNEL, '_update_ucbq')} lines)"),
        "a branch and three slots (`P_BONUS`, `P_UCB_H`, `P_UCB_LOG_SA`)": (
            f"a branch and {WORDS[len(slots)]} slots ({', '.join(f'`{s}`' for s in slots)})"),
        "MBIE-QL 4 lines, UCB-Q 8": (
            f"MBIE-QL {_branch_lines(REFERENCE, 'hyper.algo == ' + repr('mbieql'))} lines, "
            f"UCB-Q {_branch_lines(REFERENCE, 'hyper.algo == ' + repr('ucbq'))}"),
        # A tabular environment (the test module's CliffWalking block)
        "gym_id: CliffWalking-v1, gamma: 0.99, horizon: 200": (
            f"gym_id: {model['gym_id']}, gamma: {model['gamma']}, horizon: {model['horizon']}"),
        "oiql_init: 0.0": f"oiql_init: {cliff['oiql_init']}",
        "written for the paper's three environments": (
            f"written for the paper's {WORDS[len(_config()['tabular']['envs'])]} environments"),
    }


EXTENDING_LITERALS = {
    "issue": ("(MBIE-QL and UCB-Q, issue 36)",),
    # the steps' numbering
    "prose": ("1. `src/obe/catalog.py`: its", "2. `src/obe/algorithms/tabular/kernel.py`",
              "3. `src/obe/algorithms/tabular/reference.py`",
              "2. `src/obe/algorithms/deep/agents.py`", "3. `src/obe/algorithms/deep/hyper.py`",
              "4. If it trains on the fused engine",
              # properties of the updates the tests check (formulas)
              "at beta = 0 the run is OIQL's", "(H + 1)/(H + k)"),
    "command": ("snakemake --cores 2 figures/fig3_returns_chain.png",
                "snakemake --cores 2 figures/table_count_bonus.md",
                "snakemake --cores 2 results/smoke/figures/fig3_returns_cliffwalking.png"),
    # the example block's budget (a paper-scale one; the test module's is a short run)
    "example": ("steps: 200000", "eval_every: 4000"),
}


# --------------------------------------------------------------------------- docs/cluster.md
def _profile(name: str) -> dict:
    return yaml.safe_load(_text(f"profiles/{name}/config.yaml"))


def _cluster_table() -> dict[str, str]:
    """Each row of the generated resources table (obe.workflow.resources, from
    data/benchmarks/): {the document's row that starts with the same cell: the generated row}."""
    made = [_flat(line) for line in doc_table(measure(DATA / "benchmarks"))
            if line.startswith("|") and not line.startswith("|---")]
    rows = [_flat(line) for line in _text("docs/cluster.md").splitlines() if line.startswith("|")]
    quotes = {}
    for row in made:
        first = row[:row.index(" |", 2) + 2]
        quotes[next((r for r in rows if r.startswith(first)), row)] = row
    return quotes


def _sweep() -> dict:
    """The document's own example overlay (the ``yaml`` block of *Seed blocks*)."""
    text = _text("docs/cluster.md")
    block = text[text.index("```yaml", text.index("sweep.yaml")) + len("```yaml"):]
    return yaml.safe_load(block[:block.index("```")])["tabular"]


def _cluster_quotes() -> dict[str, str]:
    c = _config()
    slurm, local = _profile("slurm"), _profile("local")
    comments = _flat(_text("profiles/slurm/config.yaml"))
    poll = re.search(r">= (\d+) x slurm-init-seconds-before-status-checks, and >= (\d+) s",
                     comments)
    job = re.search(r"job time ~ (\d+) s \+", comments).group(1)
    aim = re.search(r"Aim for jobs of >= (\d+-\d+) minutes", comments).group(1)
    plugin = next(p for p in tomllib.loads(_text("pyproject.toml"))["project"][
        "optional-dependencies"]["slurm"] if p.startswith("snakemake-executor-plugin-slurm"))
    tab = c["tabular"]
    block = tab["block_size"]
    budget = max(e["steps"] for e in tab["envs"].values())  # the envs of the largest budget
    per_seed = max(_cpu(rf"benchmarks/train_tabular/{env}_\w+_block0\.tsv").cpu.max()
                   for env, e in tab["envs"].items() if e["steps"] == budget) / block
    sweep = _sweep()  # its seeds and block size are examples (literals below)
    jobs_per = math.ceil(sweep["seeds"]["count"] / sweep["block_size"])
    deep = c["deep"]
    final, grid = deep["final"], deep["grid"]
    sizes = final["block_size"]
    n_final = final["seeds"]["count"]
    taxi, acro = _json("grid/taxi_choice.json"), _json("grid/acrobot_choice.json")
    assert taxi["bdqn"] == taxi["odqn"] and taxi["bdqn"]["network"] == "conv"
    assert len(list((DATA / "runs/deep/taxi/odqn").glob("block*.csv.xz"))) == math.ceil(
        n_final / sizes["taxi"])
    # the 20-seed conv 256 Taxi ensemble jobs: the final blocks and the Taxi readings (the grid's
    # choice, checked on their specs by _data_readme_quotes)
    readings = "|".join(re.escape(name) for name in _taxi_readings())
    ens = _cpu(r"benchmarks/train_deep/taxi_(bdqn|odqn)_block\d+\.tsv|"
               rf"benchmarks/train_deep_reading/({readings})_block0\.tsv")
    assert len(ens) == 2 * math.ceil(n_final / sizes["taxi"]) + len(_taxi_readings())
    widest = max(e["hidden"] for e in grid["extend"]["taxi"] if e["network"] == "conv")
    grid512 = _cpu(rf"benchmarks/train_deep_grid/taxi_bdqn_conv_h{widest}_\w+\.tsv").cpu.max()
    acrobot = _cpu(r"benchmarks/train_deep/acrobot_odqn_block\d+\.tsv").cpu
    q = {
        # (top)
        "(2 cores; or plain": f"({local['cores']} cores; or plain",
        "adds snakemake-executor-plugin-slurm==2.8.0": f"adds {plugin}",
        # What to edit
        "of at least 3 x `slurm-init-seconds-before-status-checks`, and better at least 180 s": (
            f"of at least {poll.group(1)} x `slurm-init-seconds-before-status-checks`, and "
            f"better at least {poll.group(2)} s"),
        "at 1.5x the largest measurement": f"at {MARGIN}x the largest measurement",
        "exceeds its rule's limit / 1.5": f"exceeds its rule's limit / {MARGIN}",
        # Seed blocks
        "job time ~ 1 s + block_size": f"job time ~ {job} s + block_size",
        "aim for jobs of at least 5-10 minutes": f"aim for jobs of at least {aim} minutes",
        "needs about 0.1 s per seed at 200k steps": (f"needs about {per_seed:.1f} s per seed at "
                                                     f"{budget // 1000}k steps"),
        "3 envs x 4 algorithms x 4 blocks = 48 jobs": (
            f"{len(tab['envs'])} envs x {len(tab['algorithms'])} algorithms x {jobs_per} blocks = "
            f"{len(tab['envs']) * len(tab['algorithms']) * jobs_per} jobs"),
        "`{taxi: 20, acrobot: 50}`": "`{" + ", ".join(f"{k}: {v}" for k, v in sizes.items()) + "}`",
        "its 100 final seeds are 5 jobs of 20 per algorithm on Taxi": (
            f"its {n_final} final seeds are {math.ceil(n_final / sizes['taxi'])} jobs of "
            f"{sizes['taxi']} per algorithm on Taxi"),
        "and 2 jobs of 50 on Acrobot": (f"and {math.ceil(n_final / sizes['acrobot'])} jobs of "
                                        f"{sizes['acrobot']} on Acrobot"),
        "one job of all 20 grid seeds": f"one job of all {grid['seeds']['count']} grid seeds",
        "At the committed 50,000 steps": f"At the committed {final['n_steps']:,} steps",
        "a 20-seed conv 256 Taxi ensemble block": (f"a {sizes['taxi']}-seed conv "
                                                   f"{taxi['bdqn']['hidden']} Taxi ensemble block"),
        "up to 2,750 CPU-s on an AMD EPYC znver3, ~4,840 on a znver1": (
            f"up to {_ten(ens[ens.host == 'znver3'].cpu.max())} CPU-s on an AMD EPYC znver3, "
            f"~{_ten(ens[ens.host == 'znver1'].cpu.max())} on a znver1"),
        "a 20-seed conv 512 Taxi grid point (~3,430)": (
            f"a {grid['seeds']['count']}-seed conv {widest} Taxi grid point (~{_ten(grid512)})"),
        "a 50-seed Acrobot ODQN block at 512 units (2,940-6,500)": (
            f"a {sizes['acrobot']}-seed Acrobot ODQN block at {acro['odqn']['hidden']} units "
            f"({_ten(acrobot.min())}-{_ten(acrobot.max())})"),
        # Resuming after a node failure
        "`retries: 1`": f"`retries: {slurm['retries']}`",
    }
    q.update(_cluster_table())
    return q


CLUSTER_LITERALS = {
    "command": ("`snakemake --cores 2 figures`", "OBE_SLURM_TEST=1 python -m pytest",
                "(under `CI=1` it fails instead)"),
    "example": ("`--default-resources mem_mb=4000`", "so even 1000 seeds fit in one block",
                "seeds: {first: 0, count: 1000}", "block_size: 250"),
    "prose": ("on the 2-core development machine",),
}


# --------------------------------------------------------------------------- the tests
DOCS = {
    # document: (its quotes, its literals, the commands its `measured` numbers come from)
    "data/README.md": (_data_readme_quotes, DATA_README_LITERALS, DATA_README_COMMANDS),
    "docs/extending.md": (_extending_quotes, EXTENDING_LITERALS, ()),
    "docs/cluster.md": (_cluster_quotes, CLUSTER_LITERALS, ()),
}


@pytest.mark.parametrize("name", DOCS)
def test_every_quoted_number_is_its_sources(name):
    doc = _doc(name)
    assert not stale(doc, DOCS[name][0]())


@pytest.mark.parametrize("name", DOCS)
def test_no_number_without_a_source(name):
    doc = _doc(name)
    quotes, literals, _ = DOCS[name]
    stray = unsourced(doc, quotes(), literals)
    assert not stray, (f"numbers in {name} without a declared source in "
                       f"{Path(__file__).name}: {stray}")


@pytest.mark.parametrize("name", [n for n, (_, lit, _) in DOCS.items() if "measured" in lit])
def test_measured_numbers_name_their_command(name):
    assert not commands_exist(_doc(name), DOCS[name][2], ROOT)


def _with(monkeypatch, name: str, change):
    module = sys.modules[__name__]
    real = getattr(module, name)
    monkeypatch.setattr(module, name, lambda *a: change(real(*a), *a))


@pytest.mark.parametrize("name, patch, quoted", [
    # a grid of one more width in its first round: part 1 would have had 24 points
    ("data/README.md", ("_config", lambda c: {**c, "deep": {**c["deep"], "grid": {
        **c["deep"]["grid"], "hidden": {**c["deep"]["grid"]["hidden"], "taxi": [8, 16, 32, 64]}}}}),
     "The 18 conv and one-hot Taxi grid points"),
    # one more line in UCB-Q's registry entry
    ("docs/extending.md", ("_text", lambda t, rel: t.replace(
        'Algorithm("ucbq", "UCB-Q",', 'Algorithm(\n"ucbq", "UCB-Q",')
        if rel == "src/obe/catalog.py" else t), "(3 and 5 lines)"),
    # a profile that resubmits twice
    ("docs/cluster.md", ("_profile", lambda p, n: {**p, "retries": 2}), "`retries: 1`"),
])
def test_a_changed_source_is_caught(name, patch, quoted, monkeypatch):
    """The check can fail: a source that moves makes its quote stale, and it is named."""
    doc = _doc(name)
    assert DOCS[name][0]()[quoted] == quoted
    _with(monkeypatch, *patch)
    assert any(repr(quoted) in line for line in stale(doc, DOCS[name][0]()))
