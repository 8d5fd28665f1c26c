"""Issue 35 item 6 for paper/deviations.md, the hand-written "Deviations and errata" list that the
generated report (paper/report.md) includes verbatim: every number it quotes is computed here
from the committed file it comes from (config/config.yaml, a table under figures/, the grid's
choice files and the benchmark records under data/ with data/machines.json, paper/appendix.md's
resources table, the environment models of the package, a test's own constant, or one of those
files as committed in a named git revision where the item speaks of an earlier run: a revision is
immutable, so such a quote cannot drift), and every other number is a literal of a named kind
(tests/report/quoting.py): the paper's own equations and values, issue numbers, command
arguments, and ``measured`` for the numbers of a dated diagnosis or benchmark run whose output is
not committed (the test checks the document still names the command).

The items' own numbers ("15. **Deep step budget") are the list's numbering, checked to run
1, 2, 3, ...; a cross-reference to another item ("(item 28)", "(erratum 6)") is a quote computed
from that item's title, so a renumbering is caught. Quotes are grouped by item, in reading order;
the document is compared with its whitespace collapsed, so a quote may span a line break.
"""
from __future__ import annotations

import json
import math
import re
from collections import Counter, deque
from fractions import Fraction
from functools import lru_cache
from pathlib import Path

import pandas as pd
import pytest
import yaml

from obe.workflow.config import PAPER_CONFIG, load_config

from tests.report.quoting import commands_exist, numbers, stale, unsourced
from tests.report.test_quoted_notes import (DEEP_50K, GRID_50K, READINGS_FAST, _bench_at, _git,
                                            _old_bdqn_curve)
from tests.report.test_quoted_readme import _conv_features, _deep_cost_groups
from tests.report.test_quoted_report import _count_bonus_share, _margin_share
from tests.report.test_readme import _resources_row

ROOT = Path(__file__).resolve().parents[2]
FIG = ROOT / "figures"
DATA = ROOT / "data"
RAW = (ROOT / "paper" / "deviations.md").read_text()
DOC = " ".join(RAW.split())
#: The list's own numbering ("15. **Deep step budget") blanked: the numbers the check reads.
ITEM_MARK = re.compile(r"^(\d+)\. (?=\*\*)", re.M)
BODY = " ".join(ITEM_MARK.sub("", RAW).split())

#: The last committed revision of the deep half at its earlier 10,000-step budget (2026-12-15).
TEN_K = "b3d8312"


# --- sources ---------------------------------------------------------------------------------

def _csv(name: str) -> pd.DataFrame:
    return pd.read_csv(FIG / name)


def _k(x: float) -> str:
    return f"{x:,.0f}"


def _item(title: str) -> str:
    """The number of the item of paper/deviations.md whose bold title starts with ``title``."""
    found = re.findall(rf"^(\d+)\. \*\*{re.escape(title)}", RAW, flags=re.M)
    assert len(found) == 1, (title, found)
    return found[0]


def _choice(env: str) -> dict:
    return json.loads((DATA / "grid" / f"{env}_choice.json").read_text())


def _old_choice(env: str) -> dict:
    """The grid's choice after its first 50k extension round (GRID_50K)."""
    return json.loads(_git(GRID_50K, f"data/grid/{env}_choice.json"))


def _cpu(rule: str, stem: str) -> float:
    """A benchmark record's CPU seconds (its last row: the last run of the job)."""
    return float(pd.read_csv(DATA / "benchmarks" / rule / f"{stem}.tsv", sep="\t")
                 .cpu_time.iloc[-1])


def _machine(rule: str, stem: str) -> str:
    return json.loads((DATA / "machines.json").read_text())[
        f"benchmarks/{rule}/{stem}.tsv"]["host_cpu"]


#: Final blocks whose benchmark file does not hold a whole job: the job was resumed from its
#: checkpoint, and Snakemake's record counts only the resumed run (README, *Speed*: "one Taxi
#: ODQN block resumed from its checkpoint counts only its last 15k steps"). Told from the others
#: by test_the_resumed_blocks_are_the_cheap_ones: CPU-s and wall both under half of the median.
RESUMED = {"taxi_odqn_block2": "resumed from its checkpoint; the record holds the resumed part"}


def _taxi_ensemble_blocks() -> dict[str, float]:
    """The Taxi ensemble final blocks (BDQN, ODQN: the conv heads of the grid's choice)."""
    files = sorted((DATA / "benchmarks" / "train_deep").glob("taxi_*dqn_block*.tsv"))
    return {f.stem: _cpu("train_deep", f.stem) for f in files if not f.stem.startswith("taxi_dqn")}


@lru_cache(maxsize=None)
def _model(env: str):
    from obe.environments.tabular import make_model

    return make_model(env, **load_config(PAPER_CONFIG)["tabular"]["envs"][env]["model"])


def _taxi_route() -> int:
    """Steps of the shortest route that delivers all passengers (the intended moves only)."""
    import numpy as np

    m = _model("taxi")
    start = int(np.argmax(m.start))
    seen, queue = {start: 0}, deque([start])
    while queue:
        s = queue.popleft()
        for a in range(m.n_actions):
            k = int(np.argmax(m.prob[s, a]))
            s2, r = int(m.next_state[s, a, k]), m.reward[s, a, k]
            if r == m.max_reward:
                return seen[s] + 1
            if s2 not in seen and not m.terminal[s2]:
                seen[s2] = seen[s] + 1
                queue.append(s2)
    raise AssertionError("no route to the largest reward")


def _slip_into_goal_reward() -> float:
    """The largest reward of a perpendicular slip (probability below the intended move's) that
    enters the goal."""
    m = _model("taxi")
    p = load_config(PAPER_CONFIG)["tabular"]["envs"]["taxi"]["model"]["success_prob"]
    slips = (m.prob > 0) & (m.prob < p) & m.terminal[m.next_state]
    assert slips.any()
    return float(m.reward[slips].max())


def _source(path: str) -> str:
    return (ROOT / path).read_text()


def _constant(path: str, pattern: str) -> str:
    found = set(re.findall(pattern, _source(path)))
    assert len(found) == 1, (path, pattern, found)
    return found.pop()


def _split_test() -> tuple[str, str]:
    """tests/algorithms/test_tabular.py's check of eqs. 9-11 against Definition 1: its number of
    transitions and its tolerance."""
    import inspect

    from tests.algorithms import test_tabular

    src = inspect.getsource(test_tabular.test_split_equals_definition1_on_same_transitions)
    return re.search(r"range\((\d+)\)", src)[1], re.search(r"\.max\(\) < ([0-9e.-]+)", src)[1]


def _ten_k_summary() -> pd.DataFrame:
    import io

    return pd.read_csv(io.BytesIO(_git(TEN_K, "figures/table_deep_summary.csv")))


def _old_summary_all() -> pd.DataFrame:
    import io

    return pd.read_csv(io.BytesIO(_git(DEEP_50K, "figures/table_deep_summary.csv"))) \
        .set_index(["env", "algo"])


def _old_grid() -> pd.DataFrame:
    import io

    return pd.read_csv(io.BytesIO(_git(DEEP_50K, "figures/table_grid_search.csv")))


def _picked_in() -> dict[tuple, int]:
    """figures/table_grid_search.md's "picked in" column:
    {(env, algo, network, hidden, bootstrap): percent}."""
    out = {}
    for line in (FIG / "table_grid_search.md").read_text().splitlines()[2:]:
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) < 9 or not cells[-1].endswith("%") or cells[-1].startswith("<"):
            continue
        out[(cells[0], cells[1].lower(), cells[2], int(cells[3]), cells[4] == "on")] = \
            int(cells[-1].rstrip("%"))
    return out


def _expected_max_normal(n: int) -> float:
    """E[max of n independent N(0, 1)] (numerical integration)."""
    from scipy import integrate, stats

    f = lambda x: x * n * stats.norm.pdf(x) * stats.norm.cdf(x) ** (n - 1)  # noqa: E731
    return integrate.quad(f, -12, 12)[0]


def _sources() -> dict:
    """Everything the quotes read that a test may change."""
    return {"config": load_config(PAPER_CONFIG), "grid": _csv("table_grid_search.csv"),
            "summary": _csv("table_deep_summary.csv").set_index(["env", "algo"]),
            "pairs": _csv("table_deep_pairs.csv"),
            "readings": _csv("table_deep_readings.csv").set_index("reading"),
            "tabular": _csv("table_tabular_summary.csv").set_index(["env", "algo"]),
            "blocks": _taxi_ensemble_blocks()}


# --- the quotes, by item -------------------------------------------------------------------------

def _tabular_items(src) -> dict[str, str]:
    """Items 1-14: the tabular half."""
    c = src["config"]
    tab, hyper = c["tabular"], c["tabular"]["hyper"]
    from obe.environments.tabular import TAXI_GRID, chain

    m = _model("taxi")
    n_split, tol_split = _split_test()
    bp = Fraction(hyper["bootstrap_prob"]).limit_denominator(10)
    gammas = {e["model"]["gamma"] for e in tab["envs"].values()} | {c["deep"]["common"]["gamma"]}
    assert len(gammas) == 1
    steps = {e: tab["envs"][e]["steps"] for e in tab["envs"]}
    assert steps["chain"] == steps["taxi"]
    c50 = chain(tab["envs"]["chain"]["model"]["n_states"])
    return {
        # 1
        "Taxi grid is 6x7,": f"Taxi grid is {len(TAXI_GRID)}x{len(TAXI_GRID[0])},",
        "is the 6x7 grid": f"is the {len(TAXI_GRID)}x{len(TAXI_GRID[0])} grid",
        "with 33 free cells and 3 passengers, 264 states": (
            f"with {len(m.info['cells'])} free cells and {len(m.info['passengers'])} passengers, "
            f"{m.n_states} states"),
        # 2
        "a sideways slip into G pays 0": (
            f"a sideways slip into G pays {_slip_into_goal_reward():g}"),
        "ends the episode with reward 0": (
            f"ends the episode with reward {_slip_into_goal_reward():g}"),
        # 3
        "after 200 steps": f"after {tab['envs']['taxi']['model']['horizon']} steps",
        "(the optimal route takes about 30 steps)": (
            f"(the optimal route takes about {round(_taxi_route(), -1)} steps)"),
        # 4
        "with eta = 10 that is": f"with eta = {hyper['eta']:g} that is",
        # 5
        "tested to 1e-10 on 3000 transitions": f"tested to {tol_split} on {n_split} transitions",
        # 9
        "alpha(s,a) = n(s,a)^-0.3, QL epsilon(s) = n(s)^-0.5, M = 10,": (
            f"alpha(s,a) = n(s,a)^-{hyper['alpha_exponent']:g}, QL epsilon(s) = "
            f"n(s)^-{hyper['epsilon_exponent']:g}, M = {hyper['n_members']},"),
        "has alpha = 1, which sets": f"has alpha = {hyper['alpha_init']:g}, which sets",
        "(eq. 12 with alpha = 1)": f"(eq. 12 with alpha = {hyper['alpha_init']:g})",
        # 10
        "gamma = 0.99 everywhere": f"gamma = {gammas.pop():g} everywhere",
        # 11
        "200k steps (Chain, Taxi), 100k (Frozen Lake)": (
            f"{steps['chain'] // 1000}k steps (Chain, Taxi), {steps['frozenlake'] // 1000}k "
            f"(Frozen Lake)"),
        # 12
        "Read as mean 0, standard deviation 2": (
            f"Read as mean {hyper['init_mean']:g}, standard deviation {hyper['init_std']:g}"),
        # 13
        "with probability 2/3": f"with probability {bp}",
        "p = 2/3)": f"p = {bp})",
        # 14
        "the horizon is N + 9": f"the horizon is N + {c50.horizon - c50.n_states}",
    }


def _budget_and_cost(src) -> dict[str, str]:
    """Item 15: the deep step budget, the deep half's cost and its results."""
    c = src["config"]
    deep = c["deep"]
    steps = deep["grid"]["n_steps"]
    assert deep["final"]["n_steps"] == steps
    old_steps = yaml.safe_load(_git(TEN_K, "config/config.yaml"))["deep"]["grid"]["n_steps"]
    deep_row = _resources_row("Deep claims")
    grid_files = sorted((DATA / "benchmarks" / "train_deep_grid").glob("*.tsv"))
    final_files = sorted((DATA / "benchmarks" / "train_deep").glob("*.tsv"))
    taxi, acro = _choice("taxi"), _choice("acrobot")
    blocks = src["blocks"]
    whole = {k: v for k, v in blocks.items() if k not in RESUMED}
    machines = {_machine("train_deep", k) for k in blocks}
    assert len(machines) == 1
    (resumed,) = RESUMED
    widest = max(h["hidden"] for h in deep["grid"]["extend"]["taxi"])
    wide = [_cpu("train_deep_grid", f"taxi_bdqn_conv_h{widest}_{b}") for b in ("boot", "noboot")]
    acro_odqn = [_cpu("train_deep", f"acrobot_odqn_block{b}") for b in (0, 1)]
    grid, s, pairs = src["grid"], src["summary"], src["pairs"]
    top = f"{_model('taxi').max_reward:.0f}"
    dqn_best = grid[(grid.env == "taxi") & (grid.algo == "dqn")].sort_values("score").iloc[-1]
    tb = grid[(grid.env == "taxi") & (grid.algo == "bdqn")]
    base_max = max(deep["grid"]["hidden"]["taxi"])
    best = lambda d: d.score.max()  # noqa: E731
    rd = src["readings"]

    def fin(env, algo, fmt=".2f"):
        r = s.loc[(env, algo)]
        return f"{r.final_return:{fmt}} [{r.final_ci_low:{fmt}}, {r.final_ci_high:{fmt}}]"

    def auc(env, algo, fmt=".2f"):
        r = s.loc[(env, algo)]
        return f"{r.auc:{fmt}} [{r.auc_ci_low:{fmt}}, {r.auc_ci_high:{fmt}}]"

    def apart(lo, hi):
        """Two AUC intervals: 'CIs apart' when the first lies wholly below the second."""
        return "CIs apart" if s.loc[lo].auc_ci_high < s.loc[hi].auc_ci_low else "CIs overlap"

    pct = lambda env, algo: f"{s.loc[(env, algo)].fraction_reached:.0%}"  # noqa: E731
    ab = pairs[(pairs.env == "acrobot") & (pairs.baseline == "bdqn")
               & (pairs.score == "auc")].iloc[0]
    shown = "is shown" if ab.tost_high < c["deep_width"]["margin"]["acrobot"] else "is not shown"
    ten = _ten_k_summary()
    ten_k_best = ten[ten.env == "taxi_deep"].final_return.max()
    old = _old_summary_all()
    ot, oa = _old_choice("taxi"), _old_choice("acrobot")
    best_old = old.loc["acrobot"].auc.idxmax()
    old_apart = ("CIs apart" if old.loc[("acrobot", "odqn")].auc_ci_low
                 > old.loc[("acrobot", "bdqn")].auc_ci_high else "CIs overlap")
    return {
        "Deep step budget: 50,000 environment steps": (
            f"Deep step budget: {steps:,} environment steps"),
        "ran 10,000 (20%) for cost": f"ran {old_steps:,} ({old_steps / steps:.0%}) for cost",
        "(best final return 0.08,": f"(best final return {ten_k_best:.2f},",
        "At 50k the whole deep half costs 66,670 CPU-s (grid 45 jobs 27,987, finals 21 jobs "
        "38,678;": (
            f"At {steps // 1000}k the whole deep half costs {_k(deep_row['cpu'])} CPU-s (grid "
            f"{len(grid_files)} jobs {_k(_deep_cost_groups('train_deep_grid'))}, finals "
            f"{len(final_files)} jobs {_k(_deep_cost_groups('train_deep'))};"),
        "picks wide heads (item 24)": f"picks wide heads (item {_item('Grid values')})",
        "a 20-seed conv 256 Taxi block costs 2,413-2,746 CPU-s on an AMD EPYC znver3 (the 9 BDQN "
        "and ODQN blocks run whole; ODQN's block 2, resumed from a checkpoint, records only its "
        "resumed part, 924)": (
            f"a {deep['final']['block_size']['taxi']}-seed {taxi['bdqn']['network']} "
            f"{taxi['bdqn']['hidden']} Taxi block costs {_k(min(whole.values()))}-"
            f"{_k(max(whole.values()))} CPU-s on an AMD EPYC {machines.pop()} (the {len(whole)} "
            f"BDQN and ODQN blocks run whole; ODQN's block {resumed[-1]}, resumed from a "
            f"checkpoint, records only its resumed part, {_k(blocks[resumed])})"),
        "a 20-seed conv 512 grid point ~3,430": (
            f"a {deep['grid']['seeds']['count']}-seed conv {widest} grid point "
            f"~{_k(round(sum(wide) / len(wide), -1))}"),
        "a 50-seed Acrobot ODQN block at 512 units 2,940-6,500": (
            f"a {deep['final']['block_size']['acrobot']}-seed Acrobot ODQN block at "
            f"{acro['odqn']['hidden']} units {_k(round(min(acro_odqn), -1))}-"
            f"{_k(round(max(acro_odqn), -1))}"),
        "At 50k the Taxi grid (20 seeds;": (
            f"At {steps // 1000}k the Taxi grid ({deep['grid']['seeds']['count']} seeds;"),
        "the share of seeds that saw the reward 15)": (
            f"the share of seeds that saw the reward {top})"),
        "up to 5.23 on the one-hot network at 256 units; 15 is all three passengers": (
            f"up to {dqn_best.score:.2f} on the {dqn_best.network.replace('onehot', 'one-hot')} "
            f"network at {dqn_best.hidden} units; {top} is all "
            f"{ {3: 'three'}[len(_model('taxi').info['passengers'])] } passengers"),
        "BDQN at most 0.13 at 16-64 units on either network, 0.27 on conv at 128, 1.15 at 256 "
        "(25% of the seeds saw 15)": (
            f"BDQN at most {best(tb[tb.hidden <= base_max]):.2f} at "
            f"{min(deep['grid']['hidden']['taxi'])}-{base_max} units on either network, "
            f"{best(tb[(tb.network == 'conv') & (tb.hidden == 128)]):.2f} on conv at 128, "
            f"{best(tb[(tb.network == 'conv') & (tb.hidden == 256)]):.2f} at 256 "
            f"({rd.loc['bdqn_baseline'].saw_max:.0%} of the seeds saw {top})"),
        "The 100-seed final runs": f"The {deep['final']['seeds']['count']}-seed final runs",
        "on Taxi DQN (one-hot 256) ends at 6.22 [5.06, 7.37] (35% of its seeds saw 15), BDQN (conv "
        "256, no bootstrapping) at 3.57 [2.41, 4.72] (31%), ODQN (BDQN's setting) at 1.17 [0.52, "
        "1.82] (9%)": (
            f"on Taxi DQN (one-hot {taxi['dqn']['hidden']}) ends at {fin('taxi_deep', 'dqn')} "
            f"({pct('taxi_deep', 'dqn')} of its seeds saw {top}), BDQN ({taxi['bdqn']['network']} "
            f"{taxi['bdqn']['hidden']}, {'with' if taxi['bdqn']['bootstrap'] else 'no'} "
            f"bootstrapping) at {fin('taxi_deep', 'bdqn')} ({pct('taxi_deep', 'bdqn')}), ODQN "
            f"(BDQN's setting) at {fin('taxi_deep', 'odqn')} ({pct('taxi_deep', 'odqn')})"),
        "(AUC 0.47 [0.22, 0.72] against 1.53 [1.03, 2.02], CIs apart) (item 28)": (
            f"(AUC {auc('taxi_deep', 'odqn')} against {auc('taxi_deep', 'bdqn')}, "
            f"{apart(('taxi_deep', 'odqn'), ('taxi_deep', 'bdqn'))}) "
            f"(item {_item('Deep Taxi: why')})"),
        "On Acrobot (512 units, no bootstrapping) DQN is the best of the three (AUC -155.8, final "
        "return -106.8)": (
            f"On Acrobot ({acro['bdqn']['hidden']} units, "
            f"{'with' if acro['bdqn']['bootstrap'] else 'no'} bootstrapping) "
            f"{s.loc['acrobot'].auc.idxmax().upper()} is the best of the three (AUC "
            f"{s.loc[('acrobot', 'dqn')].auc:.1f}, final return "
            f"{s.loc[('acrobot', 'dqn')].final_return:.1f})"),
        "(AUC -182.1 [-193.8, -170.4] against -198.2 [-216.6, -179.9], final return -126.8 against "
        "-139.0)": (
            f"(AUC {auc('acrobot', 'odqn', '.1f')} against {auc('acrobot', 'bdqn', '.1f')}, final "
            f"return {s.loc[('acrobot', 'odqn')].final_return:.1f} against "
            f"{s.loc[('acrobot', 'bdqn')].final_return:.1f})"),
        "the difference is +16.2 [-5.0, 37.3] and equivalence within 25 is not shown": (
            f"the difference is {ab.delta:+.1f} [{ab.delta_low:.1f}, {ab.delta_high:.1f}] and "
            f"equivalence within {c['deep_width']['margin']['acrobot']:g} {shown}"),
        "is inconclusive (item 32)": (
            f"is inconclusive (item {_item('The deep claims decided by paired')})"),
        "(Taxi conv 128 with bootstrapping, Acrobot 128)": (
            f"(Taxi {ot['bdqn']['network']} {ot['bdqn']['hidden']} "
            f"{'with' if ot['bdqn']['bootstrap'] else 'without'} bootstrapping, Acrobot "
            f"{oa['bdqn']['hidden']})"),
        "ODQN had been the best on Acrobot (AUC -178.1 against BDQN's -212.9, CIs apart) and on "
        "Taxi BDQN 0.30 and ODQN 0.009": (
            f"{best_old.upper()} had been the best on Acrobot (AUC "
            f"{old.loc[('acrobot', 'odqn')].auc:.1f} against BDQN's "
            f"{old.loc[('acrobot', 'bdqn')].auc:.1f}, {old_apart}) and on Taxi BDQN "
            f"{old.loc[('taxi_deep', 'bdqn')].final_return:.2f} and ODQN "
            f"{old.loc[('taxi_deep', 'odqn')].final_return:.3f}"),
        "which is why it was finished (item 24)": (
            f"which is why it was finished (item {_item('Grid values')})"),
        "*Source: authors' code (50k)": f"*Source: authors' code ({steps // 1000}k)",
    }


def _networks(src) -> dict[str, str]:
    """Items 16-19: the deep networks and the deep evaluation."""
    from obe.algorithms.deep.networks import taxi_images
    from obe.training.deep import ACROBOT_MAX_REWARD

    c = src["config"]
    conv, m = c["deep"]["envs"]["taxi"], _model("taxi")
    img = taxi_images(m).shape[1:]
    kernel = _constant("src/obe/algorithms/deep/networks.py", r"kernel_size=(\d+)")
    pad = _constant("src/obe/algorithms/deep/networks.py", r"kernel_size=\d+, padding=(\d+)")
    feats = _conv_features(c)
    taxi, grid = _choice("taxi"), src["grid"]
    oh = grid[(grid.env == "taxi") & (grid.algo == "bdqn") & (grid.network == "onehot")]
    acro = c["deep"]["envs"]["acrobot"]
    return {
        # 16
        "shown as a 4 x 6 x 7 image": f"shown as a {' x '.join(map(str, img))} image",
        "the torso is one 3x3 convolution (8 filters, stride 2, zero padding 1, ReLU) giving 96 "
        "features, each head is Linear(96, hidden) + ReLU + Linear(hidden, 4)": (
            f"the torso is one {kernel}x{kernel} convolution ({conv['conv_channels']} filters, "
            f"stride {conv['conv_stride']}, zero padding {pad}, ReLU) giving {feats} features, "
            f"each head is Linear({feats}, hidden) + ReLU + Linear(hidden, {m.n_actions})"),
        "each head is Linear(264, hidden) + ReLU + Linear(hidden, 4) on the one-hot": (
            f"each head is Linear({m.n_states}, hidden) + ReLU + Linear(hidden, {m.n_actions}) "
            f"on the one-hot"),
        "the reason is item 28*": f"the reason is item {_item('Deep Taxi: why')}*",
        "The grid picks one-hot (256 units) for DQN and conv (256 units, no bootstrapping) for "
        "BDQN": (
            f"The grid picks {taxi['dqn']['network'].replace('onehot', 'one-hot')} "
            f"({taxi['dqn']['hidden']} units) for DQN and {taxi['bdqn']['network']} "
            f"({taxi['bdqn']['hidden']} units, {'with' if taxi['bdqn']['bootstrap'] else 'no'} "
            f"bootstrapping) for BDQN"),
        "the ensembles score at most 0.03 on one-hot at 16-64 units": (
            f"the ensembles score at most {oh.score.max():.2f} on one-hot at "
            f"{oh.hidden.min()}-{oh.hidden.max()} units"),
        "the ensembles lack (item 28).": f"the ensembles lack (item {_item('Deep Taxi: why')}).",
        # 17, 18
        "(RK4, bounds, 500-step limit)": f"(RK4, bounds, {acro['max_episode_steps']}-step limit)",
        "the mean undiscounted return of 10 vote-greedy episodes per seed, run to termination or "
        "the 500-step limit, every 1000 steps": (
            f"the mean undiscounted return of {acro['eval_episodes']} vote-greedy episodes per "
            f"seed, run to termination or the {acro['max_episode_steps']}-step limit, every "
            f"{c['deep']['common']['eval_every']} steps"),
        # 19
        "on Acrobot** is 0,": f"on Acrobot** is {ACROBOT_MAX_REWARD:g},",
        "On Taxi it is 15 (three passengers delivered)": (
            f"On Taxi it is {m.max_reward:g} ({ {3: 'three'}[len(m.info['passengers'])] } "
            f"passengers delivered)"),
    }


def _odqn_settings(src) -> dict[str, str]:
    """Items 20-25: ODQN as implemented, DQN, the grid and the other deep settings."""
    c = src["config"]
    common, deep = c["deep"]["common"], c["deep"]
    grid, ext = src["grid"], deep["grid"]["extend"]
    hidden = deep["grid"]["hidden"]
    assert hidden["taxi"] == hidden["acrobot"]
    widest = max(h["hidden"] for h in ext["taxi"] + ext["acrobot"])
    # the extension rounds per (env, algo, network): one entry of deep.grid.extend each
    rounds = Counter((env, e["algo"], e["network"]) for env in ext for e in ext[env])
    n_rounds = set(rounds.values())
    assert len(n_rounds) == 1
    words = {2: "two", 3: "three", 4: "four"}
    gs, fs = deep["grid"]["seeds"], deep["final"]["seeds"]
    wide = [_cpu("train_deep_grid", f"taxi_bdqn_conv_h{widest}_{b}") for b in ("boot", "noboot")]
    bp = Fraction(common["mask_prob"]).limit_denominator(10)

    def rows(env, algo, network):
        t = grid[(grid.env == env) & (grid.algo == algo) & (grid.network == network)]
        return t.loc[t.groupby("hidden").score.idxmax()].set_index("hidden")

    def ci(r, fmt):
        return f"{r.score:{fmt}} [{r.ci_low:{fmt}}, {r.ci_high:{fmt}}]"

    bc, dq = rows("taxi", "bdqn", "conv"), rows("taxi", "dqn", "onehot")
    ba, da = rows("acrobot", "bdqn", "mlp"), rows("acrobot", "dqn", "mlp")
    boot = lambda r: "with bootstrapping" if r.bootstrap else "without"  # noqa: E731
    assert not bc.loc[64].bootstrap and not bc.loc[128].bootstrap and not bc.loc[256].bootstrap
    assert ba.loc[64].bootstrap == ba.loc[128].bootstrap == ba.loc[256].bootstrap
    taxi, acro = _choice("taxi"), _choice("acrobot")
    interior = lambda ch, env: all(ch[a]["hidden"] < max(  # noqa: E731
        h["hidden"] for h in ext[env] if h["algo"] == a) for a in ("bdqn", "dqn"))
    assert interior(taxi, "taxi") and not interior(acro, "acrobot")
    assert taxi["bdqn"]["hidden"] == taxi["dqn"]["hidden"]
    assert acro["bdqn"]["hidden"] == acro["dqn"]["hidden"] == widest
    pk = _picked_in()
    wide_on = ("taxi", "bdqn", "conv", widest, True)
    old = _old_grid()
    oc = old[(old.env == "taxi") & (old.algo == "bdqn") & (old.network == "conv")
             & (old.hidden == 128)]
    nc = grid[(grid.env == "taxi") & (grid.algo == "bdqn") & (grid.network == "conv")
              & (grid.hidden == 128)]
    sc = lambda t, b: t[t.bootstrap == b].score.iloc[0]  # noqa: E731
    # the grid's pick with the fast engine's gradient (item 25): every conv job runs on it
    old_bench = _bench_at(DEEP_50K, "data/benchmarks/train_deep_grid/taxi_bdqn_conv_h128_boot.tsv")
    fast = _bench_at(READINGS_FAST,
                     "data/benchmarks/train_deep_reading/bdqn_baseline_common_block0.tsv")
    return {
        # 20
        "(erratum 6)": f"(erratum {_item('Eq. 13 divides by M')})",
        "(erratum 5)": f"(erratum {_item('Eq. 11')})",
        # 21
        "eta starts at 1 (the paper": f"eta starts at {common['eta_init']:g} (the paper",
        "clipped to [1e-6, 1e6]": (
            f"clipped to [{common['eta_min']:.0e}, {common['eta_max']:.0e}]"
            .replace("e-06", "e-6").replace("e+06", "e6")),
        # 22
        "Q_E's output layer is 0.01 times its Glorot draw, bias 0": (
            f"Q_E's output layer is {common['qe_init_scale']:g} times its Glorot draw, bias 0"),
        # 23
        "(epsilon 1 -> 0.05 linearly over the first 10% of the budget": (
            f"(epsilon {common['eps_start']:g} -> {common['eps_end']:g} linearly over the first "
            f"{common['eps_decay_fraction']:.0%} of the budget"),
        # 24
        "Hidden units {16, 32, 64}": f"Hidden units {{{', '.join(map(str, hidden['taxi']))}}}",
        "on Taxi, item 16), 20 seeds (1000..1019, disjoint from the final seeds 0..99)": (
            f"on Taxi, item {_item('Taxi network and observation')}), {gs['count']} seeds "
            f"({gs['first']}..{gs['first'] + gs['count'] - 1}, disjoint from the final seeds "
            f"{fs['first']}..{fs['first'] + fs['count'] - 1})"),
        "the width reaches 512 (8x the base grid's widest; a 20-seed conv 512 Taxi point costs "
        "~3,430 CPU-s). At 50k it ran three rounds on all four (algo, network)s": (
            f"the width reaches {widest} ({widest // max(hidden['taxi'])}x the base grid's "
            f"widest; a {gs['count']}-seed conv {widest} Taxi point costs "
            f"~{_k(round(sum(wide) / len(wide), -1))} CPU-s). At "
            f"{deep['grid']['n_steps'] // 1000}k it ran {words[n_rounds.pop()]} rounds on all "
            f"{words[len(rounds)]} (algo, network)s"),
        "(best no-boot score 0.134 at 64, 0.269 at 128, 1.153 [0.014, 2.291] at 256, 1.087 with "
        "bootstrapping at 512)": (
            f"(best no-boot score {bc.loc[64].score:.3f} at 64, {bc.loc[128].score:.3f} at 128, "
            f"{ci(bc.loc[256], '.3f')} at 256, {bc.loc[512].score:.3f} {boot(bc.loc[512])} at "
            f"512)"),
        "DQN on one-hot Taxi (2.862, 3.808, 5.231 [3.068, 7.394], 3.742)": (
            f"DQN on one-hot Taxi ({dq.loc[64].score:.3f}, {dq.loc[128].score:.3f}, "
            f"{ci(dq.loc[256], '.3f')}, {dq.loc[512].score:.3f})"),
        "BDQN on Acrobot (-213.8, -211.1, -207.6 with bootstrapping, then -185.1 [-212.8, -157.4] "
        "without at 512)": (
            f"BDQN on Acrobot ({ba.loc[64].score:.1f}, {ba.loc[128].score:.1f}, "
            f"{ba.loc[256].score:.1f} {boot(ba.loc[256])}, then {ci(ba.loc[512], '.1f')} "
            f"{boot(ba.loc[512])} at 512)"),
        "DQN on Acrobot (-242.5, -211.6, -163.3, -158.0 [-170.3, -145.8])": (
            f"DQN on Acrobot ({da.loc[64].score:.1f}, {da.loc[128].score:.1f}, "
            f"{da.loc[256].score:.1f}, {ci(da.loc[512], '.1f')})"),
        "On Taxi both picks are interior, at 256 units; on Acrobot both are at 512": (
            f"On Taxi both picks are interior, at {taxi['bdqn']['hidden']} units; on Acrobot "
            f"both are at {acro['bdqn']['hidden']}"),
        "(the rule on 2,000 bootstrap resamples": (
            f"(the rule on {deep['grid']['stability']['reps']:,} bootstrap resamples"),
        "Taxi BDQN's conv 256 without bootstrapping in 44%, the two conv 512 points in 55% "
        "together": (
            f"Taxi BDQN's conv {taxi['bdqn']['hidden']} "
            f"{'with' if taxi['bdqn']['bootstrap'] else 'without'} bootstrapping in "
            f"{pk[('taxi', 'bdqn', 'conv', taxi['bdqn']['hidden'], taxi['bdqn']['bootstrap'])]}%"
            f", the two conv "
            f"{widest} points in {pk[('taxi', 'bdqn', 'conv', widest, False)] + pk[wide_on]}% "
            f"together"),
        "Taxi DQN's one-hot 256 in 79%; on Acrobot BDQN's 512 without bootstrapping in 53% (512 "
        "with it 21%), DQN's 512 in 75%": (
            f"Taxi DQN's one-hot {taxi['dqn']['hidden']} in "
            f"{pk[('taxi', 'dqn', 'onehot', taxi['dqn']['hidden'], False)]}%; on Acrobot BDQN's "
            f"{widest} without bootstrapping in {pk[('acrobot', 'bdqn', 'mlp', widest, False)]}% "
            f"({widest} with it {pk[('acrobot', 'bdqn', 'mlp', widest, True)]}%), DQN's {widest} "
            f"in {pk[('acrobot', 'dqn', 'mlp', widest, False)]}%"),
        "(item 25); its conv scores moved (128 with bootstrapping 0.343 -> 0.204, without 0.291 -> "
        "0.269)": (
            f"(item {_item('Other deep settings')}); its conv scores moved (128 with "
            f"bootstrapping {sc(oc, True):.3f} -> {sc(nc, True):.3f}, without "
            f"{sc(oc, False):.3f} -> {sc(nc, False):.3f})"),
        # 25
        "(10 members, replay 100..5000 filled with uniform-random actions, batch 100, target "
        "update every C = 100 gradient steps, Adam lr 1e-4,": (
            f"({common['n_members']} members, replay {common['initial_replay']}.."
            f"{common['replay_capacity']} filled with uniform-random actions, batch "
            f"{common['batch_size']}, target update every C = {common['target_update']} gradient "
            f"steps, Adam lr {common['lr']:.0e},".replace("e-04", "e-4")),
        "gamma 0.99, bootstrap mask p = 2/3)": (
            f"gamma {common['gamma']:g}, bootstrap mask p = {bp})"),
        "make a conv job ~2x cheaper over a whole 50k block": (
            f"make a conv job ~{old_bench['cpu_time'] / fast['cpu_time']:.0f}x cheaper over a "
            f"whole {deep['grid']['n_steps'] // 1000}k block"),
    }


def _scaling(src) -> dict[str, str]:
    """Item 26: the chain scaling and its discount check."""
    c = src["config"]
    sc, gc = c["scaling"], c["scaling"]["gamma_check"]
    chain_n = c["tabular"]["envs"]["chain"]["model"]["n_states"]
    assert math.isqrt(sc["budget"]["floor"] // sc["budget"]["per_n2"]) == chain_n

    def budget(n):
        steps = max(sc["budget"]["floor"], sc["budget"]["per_n2"] * n * n)
        return -(-steps // sc["eval_every"]) * sc["eval_every"]

    def period(n):
        p = sc["eval_every"]
        while budget(n) / p > sc["max_evals"]:
            p += sc["eval_every"]
        return p

    lengths = sc["lengths"]
    plain = [n for n in lengths if period(n) == sc["eval_every"]]
    past = [n for n in lengths if period(n) > sc["eval_every"]]
    t = _csv("table_chain_scaling.csv")
    gamma = c["tabular"]["envs"]["chain"]["model"]["gamma"]
    none = t[t.n_states.isin(gc["lengths"])].km_median.isna().all()
    bql = t[t.algo == "bql"].set_index("n_states").km_median
    bql_from = min(n for n in lengths if bql[[m for m in lengths if m >= n]].isna().all())
    g = _csv("table_chain_scaling_gamma.csv")
    oiql = g[g.algo == "oiql"].set_index(["n_states", "gamma"])
    from obe.environments.tabular import chain

    near = chain(chain_n).reward[0].max()  # s_1's reward, paid on staying there
    reach = {n: oiql.loc[n] for n in gc["lengths"]}
    d_at = {n: r[r.index != gamma].oiql_reach.iloc[0] for n, r in reach.items()}
    predicted = {n: bool(r[r.index != gamma].oiql_predicted.iloc[0]) for n, r in reach.items()}
    reached = {n: r[r.index != gamma].fraction_reached.iloc[0] == 1 for n, r in reach.items()}
    n300, n400 = gc["lengths"]
    assert predicted == {n300: True, n400: False}
    names = {"ql": "QL", "oiql": "OIQL", "oql": "OQL", "bql": "BQL"}
    algos = [names[a] for a in gc["algorithms"]]
    return {
        "for N = 10 ... 400 (`scaling:` in the config; N = 150, 200, 300, 400 added by issue 24;": (
            f"for N = {min(lengths)} ... {max(lengths)} (`scaling:` in the config; N = "
            f"{', '.join(str(n) for n in lengths if n > 100)} added by issue 24;"),
        "horizon N + 9), budget max(200k, 80 N^2) steps so that N = 50 is the main run": (
            f"horizon N + {chain(chain_n).horizon - chain_n}), budget "
            f"max({sc['budget']['floor'] // 1000}k, {sc['budget']['per_n2']} N^2) steps so that "
            f"N = {chain_n} is the main run"),
        "Past N = 100 a run is evaluated at most `scaling.max_evals` = 200 times (every 12k-64k "
        "steps instead of 4k:": (
            f"Past N = {max(plain)} a run is evaluated at most `scaling.max_evals` = "
            f"{sc['max_evals']} times (every {min(map(period, past)) // 1000}k-"
            f"{max(map(period, past)) // 1000}k steps instead of {sc['eval_every'] // 1000}k:"),
        "at N = 300 and 400 no median is reached with the chain's gamma = 0.99": (
            f"at N = {n300} and {n400} {'no median is' if none else 'a median is'} reached with "
            f"the chain's gamma = {gamma:g}"),
        "rerun with gamma = 1 - 1/N (QL, OIQL and OQL;": (
            f"rerun with gamma = 1 - {gc['discount_c']:g}/N ({', '.join(algos[:-1])} and "
            f"{algos[-1]};"),
        "BQL's median is not reached from N = 50 on": (
            f"BQL's median is not reached from N = {bql_from} on"),
        "(an untried action worth 1, seen d states away, against staying at s_1 for 0.001 a step: "
        "d* = ln(1000 (1 - gamma)) / -ln(gamma) = 229 states at 0.99, 361 at 1 - 1/300, 366 at "
        "1 - 1/400, below 368 at any gamma)": (
            f"(an untried action worth {c['tabular']['envs']['chain']['oiql_init']:g}, seen d "
            f"states away, against staying at s_1 for {near:g} a step: d* = "
            f"ln({1 / near:.0f} (1 - gamma)) / -ln(gamma) = "
            f"{oiql.loc[(n300, gamma)].oiql_reach:.0f} states at {gamma:g}, {d_at[n300]:.0f} at "
            f"1 - 1/{n300}, {d_at[n400]:.0f} at 1 - 1/{n400}, below "
            f"{math.ceil(1 / near / math.e)} at any gamma)"),
        "predicts OIQL reaching s_N at N = 300 and not at 400; it reaches it at both": (
            f"predicts OIQL reaching s_N at N = {n300} and not at {n400}; it reaches it at "
            f"{'both' if all(reached.values()) else 'one'}"),
        "its fits keep gamma = 0.99": f"its fits keep gamma = {gamma:g}",
    }


def _sensitivity(src) -> dict[str, str]:
    """Item 27: the open tabular choices."""
    hyper, r = src["config"]["tabular"]["hyper"], src["config"]["sensitivity"]["readings"]
    h = lambda name, key: r[name]["hyper"][key]  # noqa: E731
    return {
        "Besides items 9, 12 and 13,": (
            f"Besides items {_item('Learning rate, exploration')}, {_item('N(0, 2)')} and "
            f"{_item('BQL.')},"),
        "alpha_offset 0, alpha_counter visit,": (
            f"alpha_offset {hyper['alpha_offset']:g}, alpha_counter {hyper['alpha_counter']},"),
        "constant alpha 0.1, eta 1 / 100, M 5 / 20, initial variance 2 / sd 5,": (
            f"constant alpha {h('alpha_const_0.1', 'alpha_init'):g}, eta {h('eta_1', 'eta'):g} / "
            f"{h('eta_100', 'eta'):g}, M {h('members_5', 'n_members')} / "
            f"{h('members_20', 'n_members')}, initial variance "
            f"{h('init_variance_2', 'init_std') ** 2:.0f} / sd {h('init_std_5', 'init_std'):g},"),
        "keeps the per-visit rate n^-0.3": (
            f"keeps the per-visit rate n^-{hyper['alpha_exponent']:g}"),
        "(the counter, sd 5, BQL's per-step head) / paper (variance 2,": (
            f"(the counter, sd {h('init_std_5', 'init_std'):g}, BQL's per-step head) / paper "
            f"(variance {h('init_variance_2', 'init_std') ** 2:.0f},"),
    }


def _diagnosis(src) -> dict[str, str]:
    """Item 28: why the deep ensembles do not learn Taxi."""
    c = src["config"]
    conv, deep = c["deep"]["envs"]["taxi"], c["deep"]
    steps = deep["grid"]["n_steps"]
    taxi, old = _choice("taxi"), _old_choice("taxi")
    s, grid, rd, tab = src["summary"], src["grid"], src["readings"], src["tabular"]
    top = f"{_model('taxi').max_reward:.0f}"
    oh = grid[(grid.env == "taxi") & (grid.algo == "bdqn") & (grid.network == "onehot")]
    conv_b = grid[(grid.env == "taxi") & (grid.algo == "bdqn") & (grid.network == "conv")]
    w = conv_b.groupby("hidden").score.max()
    apart = ("CIs apart" if s.loc[("taxi_deep", "odqn")].auc_ci_high
             < s.loc[("taxi_deep", "bdqn")].auc_ci_low else "CIs overlap")
    curve = _old_bdqn_curve()
    seeds = curve.index.get_level_values("seed")
    ql = tab.loc[("taxi", "ql")]
    return {
        "as read here (8 filters, stride 2)": (
            f"as read here ({conv['conv_channels']} filters, stride {conv['conv_stride']})"),
        "at 128 units (the 50k grid's first-round pick for the ensembles; its last is 256)": (
            f"at {old['bdqn']['hidden']} units (the {steps // 1000}k grid's first-round pick for "
            f"the ensembles; its last is {taxi['bdqn']['hidden']})"),
        "at the learners' 1e-4)": (
            f"at the learners' {deep['common']['lr']:.0e})".replace("e-04", "e-4")),
        "The 50k runs (item 15)": f"The {steps // 1000}k runs (item {_item('Deep step budget')})",
        "(final 6.22 on one-hot 256)": (
            f"(final {s.loc[('taxi_deep', 'dqn')].final_return:.2f} on one-hot "
            f"{taxi['dqn']['hidden']})"),
        "(BDQN 3.57 on conv 256; at most 0.03 over the curve on one-hot at any width)": (
            f"(BDQN {s.loc[('taxi_deep', 'bdqn')].final_return:.2f} on {taxi['bdqn']['network']} "
            f"{taxi['bdqn']['hidden']}; at most {oh.score.max():.2f} over the curve on one-hot at "
            f"any width)"),
        "ends at 1.17, below BDQN on 100 seeds (AUC 0.47 against 1.53, CIs apart)": (
            f"ends at {s.loc[('taxi_deep', 'odqn')].final_return:.2f}, below BDQN on "
            f"{deep['final']['seeds']['count']} seeds (AUC {s.loc[('taxi_deep', 'odqn')].auc:.2f} "
            f"against {s.loc[('taxi_deep', 'bdqn')].auc:.2f}, {apart})"),
        "not in the 50k runs)": f"not in the {steps // 1000}k runs)",
        "see the reward 15 in only 3% and 38% of 64 seeds within 200k steps (QL in 97%, median "
        "22.6k steps;": (
            f"see the reward {top} in only {tab.loc[('taxi', 'bql')].fraction_reached:.0%} and "
            f"{tab.loc[('taxi', 'oql')].fraction_reached:.0%} of {c['tabular']['seeds']['count']} "
            f"seeds within {c['tabular']['envs']['taxi']['steps'] // 1000}k steps (QL in "
            f"{ql.fraction_reached:.0%}, median {ql.median_steps_to_max / 1000:.1f}k steps;"),
        "Width: BDQN on conv scores 0.13 over the curve at 64 units, 0.27 at 128, 1.15 at 256 and "
        "1.09 at 512 (20 grid seeds, item 24), so the grid's pick at 256": (
            f"Width: BDQN on conv scores {w[64]:.2f} over the curve at 64 units, {w[128]:.2f} at "
            f"128, {w[256]:.2f} at 256 and {w[512]:.2f} at 512 ({deep['grid']['seeds']['count']} "
            f"grid seeds, item {_item('Grid values')}), so the grid's pick at "
            f"{taxi['bdqn']['hidden']}"),
        "Steps, on the earlier 128-unit setting with bootstrapping": (
            f"Steps, on the earlier {old['bdqn']['hidden']}-unit setting "
            f"{'with' if old['bdqn']['bootstrap'] else 'without'} bootstrapping"),
        "takes the mean return from 0.32 at 50k": (
            f"takes the mean return from "
            f"{curve[seeds < 6].groupby(level='step').mean()[steps]:.2f} at {steps // 1000}k"),
        "BDQN at the grid's point goes from a curve mean of 0.77 to 5.32 and 55% of its seeds see "
        "15 (item 30,": (
            f"BDQN at the grid's point goes from a curve mean of "
            f"{rd.loc['bdqn_baseline_common'].curve:.2f} to "
            f"{rd.loc['bdqn_head_per_step'].curve:.2f}"
            f" and {rd.loc['bdqn_head_per_step'].saw_max:.0%} of its seeds see {top} (item "
            f"{_item('Deep readings on Taxi')},"),
    }


def _readings(src) -> dict[str, str]:
    """Items 29-30: OQL's exploration value at the goal; the deep readings."""
    c = src["config"]
    hyper, r = c["tabular"]["hyper"], c["sensitivity"]["readings"]
    n_actions = _model("taxi").n_actions
    untried = r["qe_init_untried"]["hyper"]["qe_init"]
    assert untried == pytest.approx(hyper["init_std"] * _expected_max_normal(n_actions), rel=1e-6)
    kernel = _constant("src/obe/algorithms/deep/networks.py", r"kernel_size=(\d+)")
    return {
        # 29
        "\"Q_E of OQL is initialized to 0\" (`qe_init: 0`)": (
            f"\"Q_E of OQL is initialized to 0\" (`qe_init: {hyper['qe_init']:g}`)"),
        "(2.06 = sd 2 x E[max of 4 N(0, 1)]": (
            f"({untried:.2f} = sd {hyper['init_std']:g} x E[max of {n_actions} N(0, 1)]"),
        # 30
        "one job of the grid's 20 seeds at the grid's 50,000 steps": (
            f"one job of the grid's {c['deep']['grid']['seeds']['count']} seeds at the grid's "
            f"{c['deep']['grid']['n_steps']:,} steps"),
        "with a Student-t 95% CI": f"with a Student-t {c['stats']['ci']:.0%} CI",
        "(Q_E on a 3x3 conv layer": f"(Q_E on a {kernel}x{kernel} conv layer",
        "the diagnosis of item 28 found": f"the diagnosis of item {_item('Deep Taxi: why')} found",
    }


def _verdicts(src) -> dict[str, str]:
    """Items 31-33: ODQN at every grid point, the paired deep claims, the count bonus."""
    c = src["config"]
    ci, tost = c["stats"]["ci"], 1 - 2 * (1 - c["stats"]["ci"])
    margin = c["deep_width"]["margin"]
    limit = c["deep"]["envs"]["acrobot"]["max_episode_steps"]
    bdqn_cpu = sum(_cpu("train_deep_grid", f.stem)
                   for f in (DATA / "benchmarks" / "train_deep_grid").glob("*_bdqn_*.tsv"))
    cb = c["count_bonus"]
    envs = ("chain", "taxi", "frozenlake")
    gamma = {_model(e).gamma for e in envs}
    assert len(gamma) == 1 and cb["ucb_horizon"] == pytest.approx(1 / (1 - gamma.pop()))
    from obe.algorithms.tabular.evaluation import optimal_return

    v_max = [_model(e).max_reward / (1 - _model(e).gamma) for e in envs]
    inits = ", ".join(format(cb["init_value"][e], "g") for e in envs)
    return {
        # 31
        "(Acrobot's turned when the pick moved from 128 to 512 units)": (
            f"(Acrobot's turned when the pick moved from {_old_choice('acrobot')['bdqn']['hidden']}"
            f" to {_choice('acrobot')['bdqn']['hidden']} units)"),
        "on the same 20 grid seeds": (
            f"on the same {c['deep']['grid']['seeds']['count']} grid seeds"),
        "when the 90% CI lies inside": f"when the {tost:.0%} CI lies inside",
        "\"different: better/worse\" when the 95% CI excludes 0": (
            f"\"different: better/worse\" when the {ci:.0%} CI excludes 0"),
        "The margin m is 5% of the env's range of episode returns (Taxi 0.75 of 0..15, Acrobot 25 "
        "of -500..0)": (
            f"The margin m is {_margin_share(c)} of the env's range of episode returns (Taxi "
            f"{margin['taxi']:g} of 0..{_model('taxi').max_reward:.0f}, Acrobot "
            f"{margin['acrobot']:g} of -{limit}..0)"),
        "(about as much as BDQN's grid points, 24,400 CPU-s)": (
            f"(about as much as BDQN's grid points, {_k(round(bdqn_cpu, -2))} CPU-s)"),
        # 32
        "(curve mean and final return, against BDQN and DQN, 95% CI and the TOST interval): "
        "Taxi's claim holds when the difference's 95% CI excludes 0;": (
            f"(curve mean and final return, against BDQN and DQN, {ci:.0%} CI and the TOST "
            f"interval): Taxi's claim holds when the difference's {ci:.0%} CI excludes 0;"),
        "the width table's, 25 on Acrobot), fails when the 95% CI excludes 0,": (
            f"the width table's, {margin['acrobot']:g} on Acrobot), fails when the {ci:.0%} CI "
            f"excludes 0,"),
        # 33
        "common rate n^-0.3 is ours": (
            f"common rate n^-{c['tabular']['hyper']['alpha_exponent']:g} is ours"),
        "H = 1 / (1 - gamma) = 100": f"H = 1 / (1 - gamma) = {cb['ucb_horizon']:g}",
        "delta = 0.1,": f"delta = {cb['ucb_delta']:g},",
        "OIQL constant of each env (1, 15, 1)": (
            f"OIQL constant of each env ({inits})"),
        "V_max = r_max / (1 - gamma) (100, 1500, 100)": (
            f"V_max = r_max / (1 - gamma) ({', '.join(format(v, '.0f') for v in v_max)})"),
        "of Taxi's 15": f"of Taxi's {_model('taxi').max_reward:.0f}",
        "of Frozen Lake's 0.86,": f"of Frozen Lake's {optimal_return(_model('frozenlake')):.2f},",
        "on 20 seeds disjoint from the final seeds": (
            f"on {cb['tune']['seeds']['count']} seeds disjoint from the final seeds"),
        "the paper's eta = 10 and at its tuned eta": (
            f"the paper's eta = {c['tabular']['hyper']['eta']:g} and at its tuned eta"),
        "The TOST margins (5% of the optimal policy's return)": (
            f"The TOST margins ({_count_bonus_share(Path(PAPER_CONFIG).read_text())} of the "
            f"optimal policy's return)"),
    }


ITEMS = (_tabular_items, _budget_and_cost, _networks, _odqn_settings, _scaling, _sensitivity,
         _diagnosis, _readings, _verdicts)


def _quotes(src: dict | None = None) -> dict[str, str]:
    """{quoted text: its source's value, formatted as paper/deviations.md quotes it}."""
    src = src or _sources()
    q: dict[str, str] = {}
    for part in ITEMS:
        q.update(part(src))
    return q


# --- the literals, by item -------------------------------------------------------------------

#: Dated runs whose output is not committed, under the command the document names for them.
MEASURED = {
    # item 16 and 28: docs/deep_taxi_diagnosis.md's supervised fits and traces
    "benchmarks/deep_taxi_diagnosis.py": (
        "in only 1 of 6 tries, the one-hot reading in 6 of 6",
        "in only 1 of 6 tries at 16-64 units", "(2 of 2 at lr 1e-3",
        "Q_E grows to ~6x the unbiased heads",
        "supplies 84-90% of the shared torso's gradient after 7.5k steps",
        "Q_E supplying 84-90% of it",
    ),
    # item 28: the BDQN curve at twice the budget (the diagnosis note's finding 7)
    "python benchmarks/deep_curve.py taxi bdqn --network conv --seeds N --steps S --hidden H": (
        "to 2.49 at 100k, 2 of the 6 seeds saw 15 (at 69.6k and 71.3k steps; none by 50k)",
    ),
    # item 33: the count-bonus learners started at V_max on the tuning seeds
    "python benchmarks/count_bonus_init.py": (
        "the best mean final return 0.000", "and 0.054", "against 14.99 and 0.86 with the OIQL "
        "constant",
    ),
}

LITERALS = {
    "paper": (
        # 1: the paper's "8x8"
        "not 8x8**", "\"a 8x8 grid-world\"",
        # 4-7: the paper's equations and definitions as typeset, and their corrections
        "**Definition 1 drops eta", "`(1/eta) log M^-1 sum_j exp(gamma max Q_j)`",
        "entropic map of eq. 4", "`(1/eta) log M^-1 sum_j exp(eta gamma max_a' Q_j(s', a'))`",
        "which is eq. 4 applied", "*Source: paper, eq. 4.*", "**Eq. 11's brackets**",
        "of Definition 1 forces", "**Eq. 13 divides by M although the sum has M-1 terms.**",
        "over the M-1 unbiased heads", "consistency with eqs. 9-11.*",
        "**Eq. 8's leading coefficient.**", "`U = eta gamma M_2 + O(eta^2)`",
        "of `(1/eta) log mean exp(eta gamma V')`", "gives `eta gamma^2 M_2 / 2`",
        # 9, 12-14: the paper's algorithm, its N(0, 2) and its ref. [25]
        "**N(0, 2).**", "(the paper writes sigma = 2)", "the paper's Algorithm 1 do",
        "*Source: paper's ref. [25].*",
        # 15, 16: the paper's network ("as described in [25]"); Taxi's passengers
        "as described in [25]\"",
        # 18: the authors' lab code's evaluation
        "(the authors' code ran 1000 greedy steps per evaluation)",
        # 20-21: eqs. 7, 13-15 and the paper's eta rule (x2 or / 10.5)
        "**Eq. 13 as implemented.** Both sums of eq. 13", "over the M - 1 unbiased members",
        "as eqs. 9-11 imply", "the eq.-7 bonus", "(no bootstrap mask: eq. 13 has none)",
        "eq. 15 doubles it or divides it by 10.5", "rho of eq. 14",
        # 26, 27: ref. [25]; Definition 1 and eq. 12
        "the paper's ref. [25])", "Definition 1's Q = Q~ + Q_E identity and eq. 12's exact",
        # 28: the diagnosis' equations
        "the eq.-13 targets, eq.-14 violation counts and eq.-15 eta updates",
        # 29, 30: the paper's eq. 11, eq. 13, eq. 14, Algorithm 1 and chi
        "The paper's eq. 11 has no future", "is eq. 11 at the next episode's",
        "moving Algorithm 1's per-episode draws of i ~ U{2..M}", "is eq. 13 evaluated",
        "count in eq. 14", "(the paper: chi = 0.25)",
        # 31, 33: the sources cited and their formulas
        "(TOST, Schuirmann 1987)", "Strehl and Littman (2008)'s",
        "Dong, Wang, Chen and Wang (2019)'s", "Jin et al. (2018)'s", "rate (H + 1)/(H + k)",
        "iota(k) = ln(S A (k + 1)(k + 2) / delta)", "their c2 / (1 - gamma)",
    ),
    "date": ("(carloderamo/thompson, 2018)",),
    "issue": (
        "(issue 22).*", "issues 13 and 23).*", "added by issue 24;", "(issue 24, `scaling",
        "initial value (issue 23).**", "on Taxi (issue 23).**", "(issue 34; issue 35 item 1).**",
        "paired differences (issue 35).**", "count bonus (issue 36).**",
    ),
    "command": (
        # item 28: the diagnosis' and the deep_curve run's arguments
        "(`benchmarks/deep_taxi_diagnosis.py`, 4 seeds, 15k steps)",
        "(Q_E was traced at 15k steps only", "twice the budget (seeds 0-5, 100k steps)",
    ),
    "prose": (
        # the maths of the statements (a bonus that vanishes when the members agree)
        "it is 0 when the members agree and Q_E = 0", "A terminal successor has target 0",
        "the budget grows as N^2", "the exact evaluation costs ~N^2 a call",
        "become 0); both change", "Q_E's target is 0 (`tabular",
        "alpha below 1 from the first visit",  # the reading's definition: alpha < 1
        # item 33's definitions: MBIE-QL without its bonus, a return near 0
        "MBIE-QL at beta = 0 is OIQL", "left a return near 0",
    ),
    "measured": tuple(t for texts in MEASURED.values() for t in texts),
}


# --- the tests --------------------------------------------------------------------------------

def test_every_quoted_number_is_its_sources():
    assert not stale(DOC, _quotes())


def test_no_number_without_a_source():
    stray = unsourced(BODY, _quotes(), LITERALS)
    assert not stray, (f"numbers in paper/deviations.md without a declared source in "
                       f"{Path(__file__).name}: {stray}")


def test_measured_numbers_name_their_command():
    assert not commands_exist(DOC, MEASURED, ROOT)


def test_the_items_are_numbered_in_order():
    """The list's own numbers (blanked for the check) run 1, 2, 3, ... without a gap."""
    marks = [int(m) for m in ITEM_MARK.findall(RAW)]
    assert marks == list(range(1, len(marks) + 1))


def test_the_resumed_blocks_are_the_cheap_ones():
    """Item 15's range leaves out the blocks in RESUMED: their records are under half the median
    of the others' CPU-s *and* wall time (a resumed part, not a faster whole job); no other block
    is."""
    files = {f.stem: pd.read_csv(f, sep="\t").iloc[-1]
             for f in sorted((DATA / "benchmarks" / "train_deep").glob("taxi_*dqn_block*.tsv"))
             if not f.stem.startswith("taxi_dqn")}
    cpu = pd.Series({k: r.cpu_time for k, r in files.items()})
    wall = pd.Series({k: r.s for k, r in files.items()})
    cheap = {k for k in files if cpu[k] < cpu.median() / 2 and wall[k] < wall.median() / 2}
    assert cheap == set(RESUMED)


def test_the_range_leaves_out_only_the_resumed_blocks():
    """The quoted range is the whole blocks'; the resumed block lies below it."""
    blocks = _taxi_ensemble_blocks()
    whole = [v for k, v in blocks.items() if k not in RESUMED]
    assert len(whole) == len(blocks) - len(RESUMED)
    assert all(blocks[k] < min(whole) for k in RESUMED)


@pytest.mark.parametrize("quoted, change", [
    ("a 20-seed conv 256 Taxi block costs 2,413-2,746 CPU-s on an AMD EPYC znver3 (the 9 BDQN "
     "and ODQN blocks run whole; ODQN's block 2, resumed from a checkpoint, records only its "
     "resumed part, 924)", lambda s: s["blocks"].update(taxi_bdqn_block3=2450.0)),
    ("(AUC 0.47 [0.22, 0.72] against 1.53 [1.03, 2.02], CIs apart) (item 28)",
     lambda s: s.update(summary=s["summary"].assign(auc_ci_high=s["summary"].auc_ci_high + 1))),
    ("after 200 steps",
     lambda s: s["config"]["tabular"]["envs"]["taxi"]["model"].update(horizon=150)),
    ("Hidden units {16, 32, 64}",
     lambda s: s["config"]["deep"]["grid"]["hidden"].update(taxi=[16, 64], acrobot=[16, 64])),
])
def test_a_changed_source_is_caught(quoted, change):
    """The check can fail: a source that moves (a benchmark record, a table, the config) makes
    its quote stale, and the document check names it."""
    src = _sources()
    assert _quotes(src)[quoted] == quoted
    change(src)
    moved = _quotes(src)
    assert moved[quoted] != quoted
    assert any(repr(quoted) in line for line in stale(DOC, moved))


def test_a_number_typed_into_the_list_is_named():
    """A number added to the list without a quote or a literal fails the test."""
    planted = BODY + " ODQN beats BDQN in 11 of 12 blocks"
    assert unsourced(planted, _quotes(), LITERALS) == ["11", "12"]
    assert numbers("ODQN block 2 at 924 CPU-s") == ["2", "924"]
