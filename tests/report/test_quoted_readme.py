"""Issue 35 item 6 for the whole README except its verdict list ("What you get", guarded by
test_quoted_numbers.py): every number the README quotes is computed here from the committed
file it comes from (a table under figures/, config/config.yaml, pyproject.toml, a benchmark
record or choice file under data/, paper/appendix.md's resources table, a constant of the
package), and every other number is a literal of a named kind (tests/report/quoting.py). A
number in neither fails the test. The cost numbers of the first screen are the resources
table's, read with test_readme.py's own helper.

The quotes and literals are grouped by the README's sections, in reading order. The document is
compared with its whitespace collapsed, so a quote may span a line break."""
from __future__ import annotations

import json
import math
import re
import tomllib
from pathlib import Path

import pandas as pd
import pytest
from packaging.specifiers import SpecifierSet

from obe.workflow.config import PAPER_CONFIG, load_config

from tests.report.quoting import commands_exist, stale, unsourced
from tests.report.test_readme import _resources_row

ROOT = Path(__file__).resolve().parents[2]
FIG = ROOT / "figures"
DATA = ROOT / "data"
README = (ROOT / "README.md").read_text()
#: The verdict list is test_quoted_numbers.py's; it is cut out here (its heading stays).
_VERDICTS = README[README.index("## What you get"):README.index("![Fig. 3]")]
DOC = " ".join(README.replace(_VERDICTS, "## What you get\n").split())


# --- sources ----------------------------------------------------------------------------------

def _csv(name):
    return pd.read_csv(FIG / name)


def _cpu_s(path: Path) -> float:
    """A Snakemake benchmark file's CPU seconds (its last row: the last run of the job)."""
    return float(pd.read_csv(path, sep="\t").cpu_time.iloc[-1])


def _bench(rule: str, pattern: str = "*.tsv") -> list[Path]:
    return sorted((DATA / "benchmarks" / rule).glob(pattern))


def _deep_cost_groups(rule: str) -> int:
    """A rule's CPU-s as `python benchmarks/deep_cost.py` prints them: per group (grid per env,
    finals per env and algorithm), each rounded, summed."""
    groups: dict[str, float] = {}
    for f in _bench(rule):
        parts = f.stem.split("_")
        key = parts[0] if rule == "train_deep_grid" else f"{parts[0]} {parts[1]}"
        groups[key] = groups.get(key, 0.0) + _cpu_s(f)
    return sum(round(v) for v in groups.values())


def _choice(env: str) -> dict:
    """The grid's committed selection (data/grid/<env>_choice.json)."""
    return json.loads((DATA / "grid" / f"{env}_choice.json").read_text())


def _pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def _pin(name: str) -> str:
    for dep in _pyproject()["project"]["dependencies"]:
        if dep.split("==")[0] == name:
            return dep.split("==")[1]
    raise AssertionError(f"no pin of {name} in pyproject.toml")


def _pythons() -> list[str]:
    """The CPython minors that requires-python admits (3.x, x = 0..20)."""
    spec = SpecifierSet(_pyproject()["project"]["requires-python"])
    return [f"3.{m}" for m in range(21) if spec.contains(f"3.{m}.0")]


def _run_info() -> dict:
    return json.loads((DATA / "run_info.json").read_text())


def _deviation(title: str) -> int:
    """The number of the item of paper/deviations.md whose bold title starts with ``title``."""
    text = (ROOT / "paper" / "deviations.md").read_text()
    m = re.search(rf"^(\d+)\. \*\*{re.escape(title)}", text, re.M)
    assert m, f"no deviation titled {title!r}"
    return int(m.group(1))


def _taxi_max_reward() -> float:
    from obe.environments.tabular import taxi

    return taxi().max_reward


def _gmac(config, seeds: int, hidden: int) -> float:
    """The conv Taxi heads' dense matmuls per training step, as the README counts them: three
    (seeds x members*hidden x 97 x batch) products; 97 = the torso's features (channels x the
    3 x 4 map a stride-2 3x3 conv makes of the 6 x 7 grid) + the bias."""
    common = config["deep"]["common"]
    return (3 * seeds * common["n_members"] * hidden * (_conv_features(config) + 1)
            * common["batch_size"] / 1e9)


def _conv_features(config) -> int:
    """The conv Taxi torso's features: channels x the 3 x 4 map that a 3x3 conv (padding 1) at
    the config's stride makes of the 6 x 7 grid (deviation 16)."""
    conv = config["deep"]["envs"]["taxi"]
    return (conv["conv_channels"] * math.ceil(6 / conv["conv_stride"])
            * math.ceil(7 / conv["conv_stride"]))


_WORDS = {1: "one", 2: "twice", 3: "three", 4: "four", 8: "eight"}


def _ci(config) -> str:
    return f"{config['stats']['ci'] * 100:.0f}%"


def _tost(config) -> str:
    """The TOST interval's level: 1 - 2 alpha at the CI's alpha."""
    return f"{(1 - 2 * (1 - config['stats']['ci'])) * 100:.0f}%"


# --- the quotes, by section -------------------------------------------------------------------

def _intro(config) -> dict[str, str]:
    return {"(64 seeds tabular, 100 deep)": (
        f"({config['tabular']['seeds']['count']} seeds tabular, "
        f"{config['deep']['final']['seeds']['count']} deep)")}


def _three_ways(config) -> dict[str, str]:
    everything, deep = _resources_row("**everything**"), _resources_row("Deep claims")
    return {
        "`snakemake --cores 2 figures` | >= 14.3 h": (
            f"`snakemake --cores 2 figures` | >= {everything['wall'] / 3600:.1f} h"),
        "~103,100 CPU-s, 66,670 of them the deep half": (
            f"~{round(everything['cpu'], -2):,.0f} CPU-s, {deep['cpu']:,.0f} of them the deep "
            f"half"),
    }


def _install(config) -> dict[str, str]:
    pins = (ROOT / ".ci" / "check_pins.py").read_text()
    min_pip = re.search(r'MIN_PIP = Version\("([^"]+)"\)', pins).group(1)
    py = _pythons()
    return {
        "Python 3.11 (3.12 and 3.13 work too": f"Python {py[0]} ({' and '.join(py[1:])} work too",
        "need pip >= 25.0, older than a fresh venv's on 3.11": (
            f"need pip >= {min_pip}, older than a fresh venv's on {py[0]}"),
        "2,000 calls per interval": (
            f"{config['stats']['bootstrap_resamples']:,} calls per interval"),
    }


def _python_versions(config) -> dict[str, str]:
    py, info = _pythons(), _run_info()
    below = f"3.{int(py[0].split('.')[1]) - 1}"
    above = f"3.{int(py[-1].split('.')[1]) + 1}"
    torch = _pin("torch")
    return {
        "CPython **3.11.7**": f"CPython **{info['python']}**",
        "torch `2.13.0+cpu`, the CPU build of the pinned 2.13.0": (
            f"torch `{info['packages']['torch']}`, the CPU build of the pinned {torch}"),
        "admits **3.11, 3.12 and 3.13**": f"admits **{', '.join(py[:-1])} and {py[-1]}**",
        "rliable 1.2.0 only as a pure-Python sdist": (
            f"rliable {_pin('rliable')} only as a pure-Python sdist"),
        "3.10 lacks wheels": f"{below} lacks wheels",
        "3.14 one of arch 7.2.0": f"{above} one of arch {_pin('arch')}",
        "On 3.12 and 3.13 (and on 3.11 without a local CPU build)": (
            f"On {' and '.join(py[1:])} (and on {py[0]} without a local CPU build)"),
        "PyPI's torch 2.13.0 wheel": f"PyPI's torch {torch} wheel",
        "Only 3.11.7 has produced the committed numbers": (
            f"Only {info['python']} has produced the committed numbers"),
    }


def _reproduced_table(config) -> dict[str, str]:
    tab, deep, sc = config["tabular"], config["deep"], config["scaling"]
    grid_n = deep["grid"]["seeds"]["count"]
    sens = _csv("table_sensitivity.csv")
    chi = [r["hyper"]["chi"] for r in config["deep_readings"]["readings"].values()
           if "chi" in r["hyper"]]
    n_envs = len(tab["envs"]) + len(config["deep_width"]["envs"])
    gc = sc["gamma_check"]
    return {
        "Fig. 3 returns, 50-Chain": (
            f"Fig. 3 returns, {tab['envs']['chain']['model']['n_states']}-Chain"),
        "(20 seeds, 45 points)": f"({grid_n} seeds, {len(_csv('table_grid_search.csv'))} points)",
        "deep Taxi / Acrobot (100 seeds)": (
            f"deep Taxi / Acrobot ({deep['final']['seeds']['count']} seeds)"),
        "95% bands": f"{_ci(config)} bands",
        "The whole Fig. 3 (2 x 5 panels)": f"The whole Fig. 3 (2 x {n_envs} panels)",
        "(19 readings of the open choices x 3 envs)": (
            f"({sens.reading.nunique() - 1} readings of the open choices x "
            f"{sens.env.nunique()} envs)"),
        "chi 0.5 and 1; 20 grid seeds x 50k steps": (
            f"chi {chi[0]:g} and {chi[1]:g}; {grid_n} grid seeds x "
            f"{deep['grid']['n_steps'] // 1000}k steps"),
        "retraced, 64 seeds x 200k steps": (
            f"retraced, {tab['seeds']['count']} seeds x "
            f"{tab['envs']['taxi']['steps'] // 1000}k steps"),
        "tuned on 20 seeds disjoint from the final ones; the paper's three envs at 64 seeds": (
            f"tuned on {config['count_bonus']['tune']['seeds']['count']} seeds disjoint from the "
            f"final ones; the paper's three envs at {tab['seeds']['count']} seeds"),
        "greedy return >= 0.9 x the optimal one": (
            f"greedy return >= {config['claims']['escape_share']:g} x the optimal one"),
        "chain length N = 10-400": f"chain length N = {min(sc['lengths'])}-{max(sc['lengths'])}",
        "the discount check at N = 300, 400 with gamma = 1 - 1/N": (
            f"the discount check at N = {', '.join(map(str, gc['lengths']))} with gamma = "
            f"1 - {gc['discount_c']:g}/N"),
    }


def _reproduced_text(config) -> dict[str, str]:
    """The prose under the table: the deep half's picks and verdicts (figures/table_deep_*.csv,
    the grid's choice files), the readings, the deviations it names."""
    s = _csv("table_deep_summary.csv").set_index(["env", "algo"])
    pairs = _csv("table_deep_pairs.csv")
    rd = _csv("table_deep_readings.csv").set_index("reading")
    taxi, acro = _choice("taxi"), _choice("acrobot")
    steps = config["deep"]["grid"]["n_steps"]
    sens = _csv("table_sensitivity.csv").reading.nunique() - 1

    def pair(env, base):
        r = pairs[(pairs.env == env) & (pairs.baseline == base) & (pairs.score == "auc")].iloc[0]
        return r

    def auc(env, algo, fmt):
        r = s.loc[(env, algo)]
        return f"{r.auc:{fmt}} [{r.auc_ci_low:{fmt}}, {r.auc_ci_high:{fmt}}]"

    def pct(algo):
        return f"{s.loc[('taxi_deep', algo)].fraction_reached:.0%}"

    def final(algo):
        return f"{s.loc[('taxi_deep', algo)].final_return:.2f}"

    ab, ad, td = pair("acrobot", "bdqn"), pair("acrobot", "dqn"), pair("taxi_deep", "dqn")
    seeds = config["deep"]["final"]["seeds"]["count"]
    bh, oh = rd.loc["bdqn_head_per_step"], rd.loc["odqn_head_per_step"]
    return {
        "authors' 50,000 steps": f"authors' {steps:,} steps",
        "(the wide heads the finished grid picks: conv 256 for the Taxi ensembles, 512 units on "
        "Acrobot;": (
            f"(the wide heads the finished grid picks: {taxi['bdqn']['network']} "
            f"{taxi['bdqn']['hidden']} for the Taxi ensembles, {acro['bdqn']['hidden']} units on "
            f"Acrobot;"),
        "every one of 19 readings": f"every one of {sens} readings",
        "(three width rounds: conv 256 without bootstrapping for the Taxi ensembles, one-hot 256 "
        "for DQN, 512 units on Acrobot)": (
            f"(three width rounds: {taxi['odqn']['network']} {taxi['odqn']['hidden']} "
            f"{'with' if taxi['odqn']['bootstrap'] else 'without'} bootstrapping for the Taxi "
            f"ensembles, one-hot {taxi['dqn']['hidden']} for DQN, {acro['odqn']['hidden']} units "
            f"on Acrobot)"),
        "(AUC ODQN 0.47 [0.22, 0.72] vs BDQN 1.53 [1.03, 2.02], CIs apart;": (
            f"(AUC ODQN {auc('taxi_deep', 'odqn', '.2f')} vs BDQN {auc('taxi_deep', 'bdqn', '.2f')}"
            f", CIs apart;"),
        "final return BDQN 3.57, ODQN 1.17, DQN 6.22, of 15; 31%, 9% and 35% of 100 seeds": (
            f"final return BDQN {final('bdqn')}, ODQN {final('odqn')}, DQN {final('dqn')}, of "
            f"{_taxi_max_reward():.0f}; {pct('bdqn')}, {pct('odqn')} and {pct('dqn')} of "
            f"{seeds} seeds"),
        "indistinguishable at 100 seeds (AUC -182 [-194, -170] vs -198 [-217, -180]": (
            f"indistinguishable at {seeds} seeds (AUC {auc('acrobot', 'odqn', '.0f')} vs "
            f"{auc('acrobot', 'bdqn', '.0f')}"),
        "ODQN - BDQN is +16.2 [-5.0, 37.3] on the curve mean": (
            f"ODQN - BDQN is {ab.delta:+.1f} [{ab.delta_low:.1f}, {ab.delta_high:.1f}] on the "
            f"curve mean"),
        "90% TOST interval [-1.5, 33.9] reaches past the margin of 25": (
            f"{_tost(config)} TOST interval [{ab.tost_low:.1f}, {ab.tost_high:.1f}] reaches past "
            f"the margin of {config['deep_width']['margin']['acrobot']:g}"),
        "is inconclusive here (deviation 32)": (
            f"is inconclusive here (deviation {_deviation('The deep claims decided by paired')})"),
        "(-26.2 [-39.4, -13.0] on Acrobot, -3.92 [-4.81, -3.03] on Taxi)": (
            f"({ad.delta:.1f} [{ad.delta_low:.1f}, {ad.delta_high:.1f}] on Acrobot, "
            f"{td.delta:.2f} [{td.delta_low:.2f}, {td.delta_high:.2f}] on Taxi)"),
        "neither ensemble had learned (deviation 15)": (
            f"neither ensemble had learned (deviation {_deviation('Deep step budget')})"),
        "The diagnosis (deviation 28,": (
            f"The diagnosis (deviation {_deviation('Deep Taxi: why the ensembles do not learn')},"),
        "(`figures/table_deep_readings.md`, 20 grid seeds)": (
            f"(`figures/table_deep_readings.md`, {config['deep']['grid']['seeds']['count']} "
            f"grid seeds)"),
        "(BDQN final return 8.48 [5.02, 11.93], 55% of seeds saw 15; ODQN 7.81 [4.37, 11.25], "
        "50%;": (
            f"(BDQN final return {bh.final:.2f} [{bh.final_low:.2f}, {bh.final_high:.2f}], "
            f"{bh.saw_max:.0%} of seeds saw {_taxi_max_reward():.0f}; ODQN {oh.final:.2f} "
            f"[{oh.final_low:.2f}, {oh.final_high:.2f}], {oh.saw_max:.0%};"),
        "against 2.61 / 25% for the grid's BDQN run and 3.01 / 35% for ODQN": (
            f"against {rd.loc['bdqn_baseline'].final:.2f} / {rd.loc['bdqn_baseline'].saw_max:.0%} "
            f"for the grid's BDQN run and {rd.loc['odqn_baseline'].final:.2f} / "
            f"{rd.loc['odqn_baseline'].saw_max:.0%} for ODQN"),
        "(curve-mean difference -0.14 [-2.59, 2.31])": (
            f"(curve-mean difference {oh.delta_same:.2f} [{oh.delta_same_low:.2f}, "
            f"{oh.delta_same_high:.2f}])"),
        "and chi = 0.5 each change nothing": (
            f"and chi = {config['deep_readings']['readings']['odqn_chi_0.5']['hyper']['chi']:g} "
            f"each change nothing"),
        "with chi = 1 (every episode optimistic) no seed sees 15": (
            f"with chi = {config['deep_readings']['readings']['odqn_chi_1']['hyper']['chi']:g} "
            f"(every episode optimistic) "
            f"{'no seed sees' if rd.loc['odqn_chi_1'].saw_max == 0 else 'some seed saw'} "
            f"{_taxi_max_reward():.0f}"),
    }


def _layout(config) -> dict[str, str]:
    sc = config["scaling"]["lengths"]
    return {"(chain length N = 10..400,": f"(chain length N = {min(sc)}..{max(sc)},"}


def _design(config) -> dict[str, str]:
    return {"\"pick on 20 seeds, run on 100\"": (
        f"\"pick on {config['deep']['grid']['seeds']['count']} seeds, run on "
        f"{config['deep']['final']['seeds']['count']}\"")}


def _speed(config) -> dict[str, str]:
    common, tab = config["deep"]["common"], config["tabular"]["hyper"]
    everything, deep = _resources_row("**everything**"), _resources_row("Deep claims")
    acro_odqn = {f.stem: _cpu_s(f) for f in _bench("train_deep", "acrobot_odqn_block*.tsv")}
    taxi_odqn2 = _cpu_s(DATA / "benchmarks" / "train_deep" / "taxi_odqn_block2.tsv")
    grid = _csv("table_grid_search.csv")
    taxi, acro = _choice("taxi"), _choice("acrobot")
    gmac64 = _gmac(config, config["deep"]["final"]["seeds"]["count"], 64)
    gmac_pick = _gmac(config, config["deep"]["final"]["seeds"]["count"], taxi["bdqn"]["hidden"])
    return {
        "OQL (M = 10)": f"OQL (M = {tab['n_members']})",
        "BDQN (M = 10)": f"BDQN (M = {common['n_members']})",
        "ODQN (M = 10)": f"ODQN (M = {common['n_members']})",
        "batch 100, train_freq 1, target update 100, replay 5000, lr 1e-4": (
            f"batch {common['batch_size']}, train_freq 1, target update {common['target_update']}"
            f", replay {common['replay_capacity']}, lr {common['lr']:.0e}".replace("e-04", "e-4")),
        "(seeds x members*hidden x 97 x batch) matmuls per step, 1.9 GMAC at hidden 64": (
            f"(seeds x members*hidden x {_conv_features(config) + 1} x batch) matmuls per step, "
            f"{gmac64:.1f} GMAC at hidden 64"),
        "At the finished grid's Acrobot width (512 units)": (
            f"At the finished grid's Acrobot width ({acro['bdqn']['hidden']} units)"),
        "the same work at [512]": f"the same work at [{acro['odqn']['hidden']}]",
        "50k": f"{config['deep']['grid']['n_steps'] // 1000}k",
        "66,670 CPU-s against": f"{deep['cpu']:,.0f} CPU-s against",
        "grid 27,987, finals 38,678": (
            f"grid {_deep_cost_groups('train_deep_grid'):,}, "
            f"finals {_deep_cost_groups('train_deep'):,}"),
        "(conv 256 for the Taxi ensembles, 512 units on Acrobot, where": (
            f"({taxi['bdqn']['network']} {taxi['bdqn']['hidden']} for the Taxi ensembles, "
            f"{acro['bdqn']['hidden']} units on Acrobot, where"),
        "it holds 45 points instead of 33": (
            f"it holds {len(grid)} points instead of {int((grid.hidden <= 128).sum())}"),
        "Acrobot ODQN block cost 6,502 CPU-s on a znver1 and 2,937 on a znver3": (
            f"Acrobot ODQN block cost {acro_odqn['acrobot_odqn_block0']:,.0f} CPU-s on a znver1 "
            f"and {acro_odqn['acrobot_odqn_block1']:,.0f} on a znver3"),
        "(924 CPU-s)": f"({taxi_odqn2:,.0f} CPU-s)",
        "(>= 14.3 h on 2 cores, the deep half 66,670 CPU-s (>= 9.3 h of its ~103,100;": (
            f"(>= {everything['wall'] / 3600:.1f} h on 2 cores, the deep half {deep['cpu']:,.0f} "
            f"CPU-s (>= {deep['wall'] / 3600:.1f} h of its ~{round(everything['cpu'], -2):,.0f};"),
        "(conv 256 on Taxi: ~7.4 GMAC of dense matmuls per step for 100 seeds": (
            f"({taxi['bdqn']['network']} {taxi['bdqn']['hidden']} on Taxi: ~{gmac_pick:.1f} GMAC "
            f"of dense matmuls per step for {config['deep']['final']['seeds']['count']} seeds"),
        "four times hidden 64's; 512 units on Acrobot)": (
            f"{_WORDS[taxi['bdqn']['hidden'] // 64]} times hidden 64's; {acro['bdqn']['hidden']} "
            f"units on Acrobot)"),
        "~1.9 GMAC per ensemble training step at hidden 64, 100 seeds": (
            f"~{gmac64:.1f} GMAC per ensemble training step at hidden 64, "
            f"{config['deep']['final']['seeds']['count']} seeds"),
        "on the 20 grid seeds, 50,000 steps": (
            f"on the {config['deep']['grid']['seeds']['count']} grid seeds, "
            f"{config['deep']['grid']['n_steps']:,} steps"),
        "5 and 4 of 20 saw the reward 15": _saw_grid_and_common(config),
    }


def _saw_grid_and_common(config) -> str:
    """BDQN's grid point and its retrained reading: how many of the grid seeds saw 15
    (figures/table_deep_readings.csv)."""
    rd = _csv("table_deep_readings.csv").set_index("reading")
    a, b = rd.loc["bdqn_baseline"], rd.loc["bdqn_baseline_common"]
    return (f"{round(a.saw_max * a.n)} and {round(b.saw_max * b.n)} of {a.n} saw the reward "
            f"{_taxi_max_reward():.0f}")


def _deep_readings(config) -> dict[str, str]:
    readings = config["deep_readings"]["readings"]
    trained = [n for n in readings if n != "bdqn_baseline"]
    row = _resources_row("Deep readings on Taxi")
    taxi = _choice("taxi")
    return {
        "on the grid's 20 seeds and 50,000 steps": (
            f"on the grid's {config['deep']['grid']['seeds']['count']} seeds and "
            f"{config['deep']['grid']['n_steps']:,} steps"),
        "(one job each, 8 jobs, ~20,300 CPU-s at conv 256;": (
            f"(one job each, {len(trained)} jobs, ~{round(row['cpu'], -2):,.0f} CPU-s at "
            f"{taxi['bdqn']['network']} {taxi['bdqn']['hidden']};"),
    }


def _deep_width(config) -> dict[str, str]:
    grid = _csv("table_grid_search.csv")
    b = grid[grid.algo == "bdqn"]
    n = lambda env, net: int(((b.env == env) & (b.network == net)).sum())  # noqa: E731
    bdqn_cpu = sum(_cpu_s(f) for f in _bench("train_deep_grid", "*_bdqn_*.tsv"))
    return {
        "30 jobs of the 20 grid seeds at 50,000 steps (Taxi: 12 conv and 6 one-hot points; "
        "Acrobot: 12 MLP points)": (
            f"{len(b)} jobs of the {config['deep']['grid']['seeds']['count']} grid seeds at "
            f"{config['deep']['grid']['n_steps']:,} steps (Taxi: {n('taxi', 'conv')} conv and "
            f"{n('taxi', 'onehot')} one-hot points; Acrobot: {n('acrobot', 'mlp')} MLP points)"),
        "BDQN's grid points (24,400 CPU-s)": (
            f"BDQN's grid points ({round(bdqn_cpu, -2):,.0f} CPU-s)"),
        "paired by seed with its 95% CI, the TOST interval (90%)": (
            f"paired by seed with its {_ci(config)} CI, the TOST interval ({_tost(config)})"),
        "deviation 31)": f"deviation {_deviation('ODQN at every grid point')})",
        **_acrobot_width(),
    }


def _acrobot_width() -> dict[str, str]:
    """The sentence on Acrobot's width verdicts: figures/table_deep_width.csv's outcomes (the
    sentence holds while every point beats BDQN or shows no difference, the pick among them)."""
    t = _csv("table_deep_width.csv")
    a = t[t.env == "acrobot"]
    beats, not_shown = int((a.outcome == "beats").sum()), int((a.outcome == "not shown").sum())
    others = "" if beats + not_shown == len(a) else " (other outcomes too)"
    pick = a[a.picked].iloc[0].outcome
    return {
        "ODQN beats BDQN at 4 of its 12 points, and at the other 8": (
            f"ODQN beats BDQN at {beats} of its {len(a)} points, and at the other "
            f"{not_shown}{others}"),
        "(BDQN's pick among them)": (
            "(BDQN's pick among them)" if pick == "not shown" else f"(BDQN's pick: {pick})"),
    }


def _taxi_gap(config) -> dict[str, str]:
    """The paragraph test_readme.py also checks: figures/table_deep_homogeneity.csv."""
    t = _csv("table_deep_homogeneity.csv")
    odqn = t[(t.env == "taxi") & (t.algo == "odqn")]
    groups = odqn[odqn.kind == "group"]
    finals = groups[groups.name.str.startswith("runs/deep/")]
    grid = groups[~groups.name.str.startswith("runs/deep/")]
    tests = {r.name.split(" ")[0]: r for r in odqn[odqn.kind == "test"].itertuples()}
    block2 = finals[finals.name.str.endswith("block2")].iloc[0]
    block1 = finals[finals.name.str.endswith("block1")].iloc[0]
    rerun = odqn[(odqn.kind == "rerun") & (odqn["of"] == block1["name"])].iloc[0]
    top = f"{_taxi_max_reward():.0f}"
    return {
        "ODQN saw the reward 15 in 7 of its 20 grid seeds": (
            f"ODQN saw the reward {top} in {int(grid.saw_max.iloc[0])} of its "
            f"{int(grid.n.iloc[0])} grid seeds"),
        "in 9 of its 100 final seeds (blocks of 20: 3, 0, 4, 1, 1)": (
            f"in {int(finals.saw_max.sum())} of its {int(finals.n.sum())} final seeds (blocks of "
            f"{config['deep']['final']['block_size']['taxi']}: "
            f"{', '.join(str(int(c)) for c in finals.saw_max)})"),
        "(raw p 0.013)": f"(raw p {tests['seeds'].p:.3f})",
        "(Holm 0.115 over 9 tests)": (
            f"(Holm {tests['seeds'].p_holm:.3f} over {int((t.kind == 'test').sum())} tests)"),
        "(p 0.76)": f"(p {tests['curve'].p:.2f})",
        "(block 2, resumed from a checkpoint, saw 15 in 4 of 20)": (
            f"(block 2, resumed from a checkpoint, saw {top} in {int(block2.saw_max)} of "
            f"{int(block2.n)})"),
        "0-of-20 block (seeds 20-39), rerun": (
            f"{int(block1.saw_max)}-of-{int(block1.n)} block (seeds {block1.seeds}), rerun"),
        "gave its published bits on 20 of 20 seeds (the table's rerun row)": (
            f"gave its published bits on {int(rerun.identical)} of {int(rerun.n)} seeds (the "
            "table's rerun row)" if rerun.identical == rerun.n else "(the rerun's bits differ)"),
    }


def _by_parts(config) -> dict[str, str]:
    deep = _resources_row("Deep claims")
    return {"costs 66,670 CPU-s (>= 9.3 h on 2 cores;": (
        f"costs {deep['cpu']:,.0f} CPU-s (>= {deep['wall'] / 3600:.1f} h on 2 cores;")}


def _interrupted(config) -> dict[str, str]:
    from snakemake_logger_plugin_obe import LIMIT

    return {"cut at 300 characters": f"cut at {LIMIT} characters"}


def _cluster(config) -> dict[str, str]:
    from obe.workflow.resources import MARGIN

    retries = re.search(r"^retries: (\d+)", (ROOT / "profiles" / "slurm" / "config.yaml")
                        .read_text(), re.M).group(1)
    return {"(the training rules' entries: 1.5x the largest job": (
                f"(the training rules' entries: {MARGIN:g}x the largest job"),
            "(`retries: 1`)": f"(`retries: {retries}`)"}


def _avx_reruns(config) -> dict[str, str]:
    """*Speed*'s AVX2-against-AVX-512 sentence: the homogeneity table's rerun rows and the
    machines data/machines.json records for the two sides of each."""
    t = _csv("table_deep_homogeneity.csv")
    machines = json.loads((DATA / "machines.json").read_text())

    def side(name):  # a run's host as machines.json records it
        return machines[f"{name}.csv.xz"]["host_cpu"]

    def row(env, of):
        r = t[(t.env == env) & (t.kind == "rerun") & (t["of"] == of)].iloc[0]
        return r, side(of), side(r["name"])

    block1, b_of, b_new = row("taxi", "runs/deep/taxi/odqn/block1")
    pick, p_of, p_new = row("acrobot", "width/acrobot/odqn_mlp_h512_noboot")
    return {
        "final Taxi block 1, znver3 and znver5, 20 of 20 seeds bit-identical": (
            f"final Taxi block 1, {b_of} and {b_new}, {int(block1.identical)} of {int(block1.n)} "
            "seeds bit-identical"),
        "the width run on a znver3 and the `odqn_baseline` reading on a znver5, 20 of 20)": (
            f"the width run on a {p_of} and the `odqn_baseline` reading on a {p_new}, "
            f"{int(pick.identical)} of {int(pick.n)})"),
    }


def _citing(config) -> dict[str, str]:
    cff = (ROOT / "CITATION.cff").read_text()
    date = re.search(r'^date-released: "([^"]+)"', cff, re.M).group(1)
    return {"version = {0.2.0}, date = {2026-12-16}": (
        f"version = {{{_pyproject()['project']['version']}}}, date = {{{date}}}")}


SECTIONS = (_intro, _three_ways, _install, _python_versions, _reproduced_table, _reproduced_text,
            _layout, _design, _speed, _avx_reruns, _deep_readings, _deep_width, _taxi_gap, _by_parts,
            _interrupted, _cluster, _citing)


def _quotes(config=None) -> dict[str, str]:
    """{quoted text: its source's value, formatted as the README quotes it}."""
    config = config or load_config(PAPER_CONFIG)
    q: dict[str, str] = {}
    for section in SECTIONS:
        q.update(section(config))
    return q


# --- the literals, by section -----------------------------------------------------------------

#: Dated measurements whose output is not committed, under the command the README gives for them
#: (the reader can rerun it, not compare the number).
MEASURED = {
    "snakemake --cores 2 figures/fig3_returns_acrobot.pdf --config source=published": (
        "~1 min", "(22 jobs) in 37 s", "and 105 s with the 2 cores shared by ~30 processes"),
    "snakemake --cores 2 figures --configfile config/smoke.yaml": (
        "~5 min", "the smoke run's 116 jobs hold 197 CPU-s in their 89 benchmark files",
        "(its test fixture took 514 s on a shared machine)"),
    "snakemake --report report.html": ("page, ~6 MB)",),
    "CI=1 bash .ci/run": (
        "**1,187 s**: pip 2, install 55, check_pins 40",
        "1,411 s on c8bb02e, 1,232 s on eaa8222", "2026-12-24: 1,926 s",
        "| 180 s (the install and test commands above verbatim on another fresh clone: install "
        "93 s, tests 204 s, 968 passed, 1 skipped:",
        "| 672 s with published", "the smoke DAG itself 375 s, its published round trip 144 s)",
        "from `data/` 340 s, two retrained deep seeds 85 s)", "| 235 s |",
        "157 -> 12 us and 837 -> 37 us per call", "a sensitivity summary 23 -> 5.6 CPU-s",
        "(2026-12-24, 1,625 s until it failed", "the full-scale table regeneration 952 -> 340 s",
        "the smoke DAG 683 -> 375 s, the slow tiers 1,210 -> 672 s"),
    "python benchmarks/tabular_throughput.py": (
        "(64 seeds, one core): QL 5.0-7.5 M seed-steps/s", "3.6-5.0 M, against 26-92 k"),
    "python benchmarks/deep_throughput.py": (
        "100 seeds, the whole training loop",
        "706 steps/s in the first run and 792 in the second (SB3's defaults: 659)",
        "| before: tile over samples | 5,891 | 9,058 | 8.3x / 12.8x |",
        "| before | 5,122 | 8,289 | 7.3x / 11.7x |",
        "| now: sample-major | 8,080 | 11,626 | 10.2x / 14.7x |",
        "| now | 6,447 | 9,482 | 8.1x / 12.0x |",
        "BDQN (M = 10) | | 3,747 | 4,219 |", "ODQN (M = 10) | | 3,466 | 3,927 |",
        "one-hot BDQN 577, ODQN 565 seed-steps/s; conv BDQN 1,089, ODQN 1,007",
        "run 6.5x and 6.1x", "bit-identical, +25%", "(a job that runs alone; 14.7x, 12.0x)",
        "not on one (10.2x, 8.1x)", "the ratio is 1.8x / 1.7x",
        "(~2 GFLOP/s), so 12x would need ~270 GFLOP/s",
        "its 17 M parameters", "18 ms per step", "measured 2.6x slower on one thread",
        "DQN on Acrobot 31,462 seed-steps/s (51x SB3's defaults)",
        "315 seed-steps/s for BDQN on Acrobot"),
    "python benchmarks/denormals.py": (
        "the Adam pass over 6.5 M parameters (a 50-seed conv Taxi block at 128 units) takes 7.8 ms "
        "CPU with normal moments and 134 ms when 30% of them are subnormal",
        "v for ~16,000 steps", "7.3 ms. In the", "from ~10 to ~8 steps/s",
        "(26% of its steps done)", "~30 ms per step where normal moments would take ~8"),
    "python benchmarks/deep_late_throughput.py": (
        "steps 45k-47k restored from one checkpoint, 10 seeds",
        "the autograd path takes 25.3 CPU-s per 1000 steps, autograd + FTZ 19.5, fused 17.7, "
        "fused + FTZ 8.4 (3.0x)",
        # the whole-block comparison of that session (docs/deep_speed.md): the benchmark files it
        # read were superseded when every conv job was regenerated on the fast path
        "BDQN conv 128 on the 20 grid seeds costs 2,293 CPU-s on the committed path and 1,078 on "
        "the fast one (2.13x)"),
    "python benchmarks/deep_cost.py": ("~43,100 on the earlier grid",),
    "python benchmarks/taxi_gap.py": (
        "leave the committed Intel rows at step 14,000", "20 of 20 seeds bit-identical",
        "1 of 20 seeds bit-identical"),
}

LITERALS = {
    "paper": (
        "IJCNN 2019", "Fig. 1", "Fig. 3", "Eq. 12", "eq. 12", "Eq. 8", "eq. 8", "gamma^2/2",
        "Sec. II", "eqs. 9-11", "Algorithm 1",
        "booktitle = {2019 International", "year = {2019}",
    ),
    "command": (
        "--cores 2", "--cores 1", "`-n 2`", "nice-19", "--hidden 64 --steps 1000 --threads 1 2",
        "(H 64)", "<algo> --hidden 64", "OBE_FULL_CHECKS=1", "OBE_CONSOLE_FULL=1", "CI=1",
        "exit 2)", "one hidden layer of 64", "| 1 thread | 2 threads |", "(1 / 2 threads)",
    ),
    "issue": (
        "(issue 21)", "issue 23", "issue 13", "(issue 22", "issue 22 is not met", "(issue 34",
        "issue 34 item 2", "(issue 23)", "(issue 34 item 3)",
    ),
    "date": ("`CI=1 bash .ci/run`, 2026-12-25", "(AMD EPYC znver5, 2026-12-25)",
             "(2026-12-15, 10:17-10:23, on idle cores", "denormals.py`, 2026-12-15"),
    "version": ("commit 59d3307", "a CUDA 13 build"),
    "prose": (
        "time, 2 cores", "2-core development VM", "the 2-core development machine",
        "(noisy, so read them as +-30%)", "the wall time on 2 cores", "AVX-512",
        # a target set by an issue, not a result
        "the goal of 90 min", "The 90-minute goal", "the 21,600 target",
        "Taxi ensembles >= 3x the torch path", "Acrobot ensembles >= 12x SB3",
        "no one-core code can reach 12x there",
        # settings of earlier runs, named as history
        "(hidden 32, 10k-step era)", "a 2-thread run was not checked",
        "earlier 128-unit picks",
        # the size of PyPI's torch wheel (PyPI's, not ours)
        "(~530 MB,",
        "the 3-4-action maxima", "the 1-2 heads the policy reads",
        # the part of a resumed job its benchmark file counts (checkpoint at 35k of 50k)
        "its last 15k steps",
        "up to ~20,000 characters)",
        "1. **Rerun the same command.**", "2. **If Snakemake itself was killed**",
    ),
    "measured": tuple(t for texts in MEASURED.values() for t in texts),
}


# --- the tests --------------------------------------------------------------------------------

def test_every_quoted_number_is_its_sources():
    assert not stale(DOC, _quotes())


def test_no_number_without_a_source():
    stray = unsourced(DOC, _quotes(), LITERALS)
    assert not stray, (f"numbers in README.md without a declared source in "
                       f"{Path(__file__).name}: {stray}")


def test_measured_numbers_name_their_command():
    assert not commands_exist(DOC, MEASURED, ROOT)


@pytest.mark.parametrize("quoted, table, how", [
    ("(curve-mean difference -0.14 [-2.59, 2.31])", "table_deep_readings.csv", "scaled"),
    ("it holds 45 points instead of 33", "table_grid_search.csv", "a row more"),
])
def test_a_changed_source_is_caught(quoted, table, how, monkeypatch):
    """The check can fail: a table that moves (its numbers scaled, or a row more) makes its
    quote stale, and the document check names it."""
    real = _csv

    def moved(name):
        t = real(name)
        if name != table:
            return t
        if how == "a row more":
            return pd.concat([t, t.iloc[:1]], ignore_index=True)
        num = t.select_dtypes("number").columns
        return t.assign(**{c: t[c] * 1.1 for c in num})

    monkeypatch.setattr(__import__(__name__, fromlist=["_csv"]), "_csv", moved)
    assert _quotes()[quoted] != quoted
    assert any(repr(quoted) in line for line in stale(DOC, _quotes()))
