"""Are 20-seed groups of one algorithm's runs samples of one distribution? (issue 34 item 2: the
Taxi grid-seed/final-seed gap of ODQN).

Each group is one job's seeds (a final block, a grid point's run, a reading's control) at one
spec; the groups differ by seed range and by the machine that trained them. Two permutation
tests over the seeds, each with group labels shuffled across all seeds of the algorithm
(``scipy.stats.permutation_test``, independent samples, seeded): the chi-square statistic of the
groups x {saw the maximum reward, did not} table (a Monte Carlo Freeman-Halton test: exact in
distribution, not in the p value's last digits) and the Kruskal-Wallis H of the per-seed curve
means (as its rank-sum form, which orders the permutations as H does). A small p says the groups
are not exchangeable: the seed range, the machine or a defect moves the distribution, not chance
alone.

:func:`seed_groups` finds the groups among run tables by their specs: every table whose spec,
seeds aside, is an algorithm's final spec is a group; a table of seeds that a group already
holds is a rerun of that job (compared bit for bit per seed), not another sample.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy import stats

from obe.analysis.aggregate import per_seed_scores


@dataclass(frozen=True)
class Homogeneity:
    """Per group: seeds, seeds that saw the maximum reward, curve mean; the two tests' p."""

    groups: pd.DataFrame
    p_saw_max: float
    p_curve: float
    n_resamples: int


def group_scores(tables: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """One row per (group, seed): ``curve`` (the mean evaluation return over the curve) and
    ``saw_max`` (the seed received the maximum reward in training), for run tables of one
    algorithm each."""
    frames = []
    for name, df in tables.items():
        algos = sorted(set(df.algo))
        if len(algos) != 1:
            raise ValueError(f"group {name}: one algorithm per group, got {algos}")
        s = per_seed_scores(df)
        frames.append(pd.DataFrame({"group": name, "algo": algos[0], "seed": s.seed,
                                    "curve": s.auc, "saw_max": s.reached.astype(bool)}))
    out = pd.concat(frames, ignore_index=True)
    if len(set(out.algo)) != 1:
        raise ValueError(f"the groups mix algorithms: {sorted(set(out.algo))}")
    return out


def _chi2(*samples, axis=-1):
    """Pearson's chi-square of the groups x {saw, not} table (0 where a margin is empty);
    vectorized over the last axis, as permutation_test calls it."""
    samples = [np.moveaxis(s, axis, -1) for s in samples]
    saw = np.stack([s.sum(axis=-1) for s in samples], axis=-1).astype(float)
    n = np.array([s.shape[-1] for s in samples], float)
    total = saw.sum(axis=-1, keepdims=True)
    p = total / n.sum()
    exp_saw, exp_not = n * p, n * (1 - p)
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = (np.where(exp_saw > 0, (saw - exp_saw) ** 2 / exp_saw, 0.0)
                 + np.where(exp_not > 0, ((n - saw) - exp_not) ** 2 / exp_not, 0.0))
    return terms.sum(axis=-1)


def _rank_sum(*samples, axis=-1):
    """sum_i R_i^2 / n_i of the groups' rank sums R_i: on the pooled ranks (a permutation of the
    seeds permutes their ranks), Kruskal-Wallis' H is an increasing affine function of it, its
    tie correction the same for every permutation; vectorized over the last axis."""
    samples = [np.moveaxis(s, axis, -1) for s in samples]
    return sum(s.sum(axis=-1) ** 2 / s.shape[-1] for s in samples)


def kruskal_from_rank_sum(stat: float, ranks: np.ndarray) -> float:
    """Kruskal-Wallis' H (tie-corrected, as scipy.stats.kruskal) from :func:`_rank_sum` of the
    pooled ``ranks``."""
    n = len(ranks)
    h = 12.0 / (n * (n + 1)) * stat - 3.0 * (n + 1)
    _, counts = np.unique(ranks, return_counts=True)
    return h / (1.0 - (counts ** 3 - counts).sum() / (n ** 3 - n))


def homogeneity(scores: pd.DataFrame, n_resamples: int, seed: int) -> Homogeneity:
    """The two permutation tests on :func:`group_scores`' rows (at least two groups)."""
    names = list(dict.fromkeys(scores.group))
    if len(names) < 2:
        raise ValueError("a homogeneity test needs at least two groups")
    saw = [scores.saw_max[scores.group == g].to_numpy(float) for g in names]
    curve = [scores.curve[scores.group == g].to_numpy(float) for g in names]
    rng = np.random.default_rng(seed)
    p_saw = stats.permutation_test(saw, _chi2, permutation_type="independent", vectorized=True,
                                   n_resamples=n_resamples, alternative="greater",
                                   random_state=rng).pvalue
    ranks = stats.rankdata(np.concatenate(curve))
    ranked = np.split(ranks, np.cumsum([len(c) for c in curve])[:-1])
    p_curve = stats.permutation_test(ranked, _rank_sum, permutation_type="independent",
                                     vectorized=True, n_resamples=n_resamples,
                                     alternative="greater", random_state=rng).pvalue
    groups = (scores.groupby("group", sort=False)
              .agg(n=("seed", "size"), first_seed=("seed", "min"), last_seed=("seed", "max"),
                   saw_max=("saw_max", "sum"), curve=("curve", "mean"))
              .reset_index())
    return Homogeneity(groups, float(p_saw), float(p_curve), int(n_resamples))


def fisher_2x2(a_saw: int, a_n: int, b_saw: int, b_n: int) -> float:
    """Two-sided Fisher exact p of one group's saw-max count against another's."""
    return float(stats.fisher_exact([[a_saw, a_n - a_saw], [b_saw, b_n - b_saw]]).pvalue)


def spec_key(table: pd.DataFrame) -> str:
    """A run table's job spec without its seeds, as canonical JSON (one spec per table)."""
    configs = set(table.config)
    if len(configs) != 1:
        raise ValueError(f"a run table of {len(configs)} configs; one job's table has one")
    spec = dict(json.loads(configs.pop()).get("spec") or {})
    if "seeds" not in spec:
        raise ValueError("a run table whose config holds no job spec with seeds")
    spec.pop("seeds")
    return json.dumps(spec, sort_keys=True, separators=(",", ":"))


@dataclass
class SeedGroups:
    """One algorithm's groups at its final spec (name -> run table, finals first) and the
    reruns found among the other tables: (name, the group it reruns, seeds bit-identical, seeds
    compared, its per-seed scores)."""

    algo: str
    groups: dict = field(default_factory=dict)
    reruns: list = field(default_factory=list)


def _same_bits(a: pd.DataFrame, b: pd.DataFrame, seed: int) -> bool:
    key = ["step", "metric"]
    x = a[a.seed == seed].sort_values(key)[key + ["value"]].to_numpy()
    y = b[b.seed == seed].sort_values(key)[key + ["value"]].to_numpy()
    return x.shape == y.shape and bool((x == y).all())


def seed_groups(finals: dict, others: dict) -> dict:
    """``finals``: name -> a final block's run table (every algorithm's blocks at one spec per
    algorithm, seeds aside); ``others``: name -> any other run table (grid points, readings,
    width points). Per algorithm, in the finals' order: its groups (the finals, then every other
    table at its final spec on seeds no group holds yet) and its reruns (such a table on seeds
    that one group holds). A table whose seeds overlap a group's without being a subset of them
    is refused (neither a new sample nor a rerun)."""
    ref, out = {}, {}
    for name, df in finals.items():
        algos = sorted(set(df.algo))
        if len(algos) != 1:
            raise ValueError(f"{name}: one algorithm per run table, got {algos}")
        algo, key = algos[0], spec_key(df)
        if ref.setdefault(algo, key) != key:
            raise ValueError(f"{name}: {algo}'s final blocks differ in their spec (seeds aside)")
        out.setdefault(algo, SeedGroups(algo)).groups[name] = df
    for name, df in list(finals.items()) + list(others.items()):
        algos = sorted(set(df.algo))
        if len(algos) != 1 or algos[0] not in ref or spec_key(df) != ref[algos[0]]:
            continue
        sg, seeds = out[algos[0]], set(df.seed)
        if name in sg.groups and name in finals:
            holders = [g for g, t in sg.groups.items() if g != name and seeds & set(t.seed)]
            if holders:
                raise ValueError(f"{name}: seeds shared with {holders[0]}")
            continue
        holder = next((g for g, t in sg.groups.items() if seeds & set(t.seed)), None)
        if holder is None:
            sg.groups[name] = df
            continue
        if not seeds <= set(sg.groups[holder].seed):
            raise ValueError(f"{name}: seeds overlap {holder}'s without being a subset of them")
        first = sg.groups[holder]
        same = sum(_same_bits(first, df, s) for s in sorted(seeds))
        sg.reruns.append((name, holder, int(same), len(seeds), per_seed_scores(df)))
    return out


#: The table's columns. ``kind``: ``group`` (a sample of the homogeneity test), ``rerun`` (the
#: same job's seeds trained again: ``of`` names the group, ``identical`` the seeds whose rows
#: are bit-identical) or ``test`` (``name`` the score tested over the ``n`` groups; ``p`` and
#: ``p_holm``, Holm-adjusted over the table's tests, one family per table).
COLUMNS = ["env", "algo", "kind", "name", "seeds", "n", "saw_max", "curve_mean", "of",
           "identical", "p", "p_holm", "n_resamples"]
TESTS = {"saw_max": "seeds that saw the maximum reward (chi-square)",
         "curve": "curve means (Kruskal-Wallis)"}


def _seeds(s: pd.Series) -> str:
    return f"{int(s.min())}-{int(s.max())}"


def homogeneity_table(env_groups: dict, n_resamples: int, seed: int) -> pd.DataFrame:
    """``env_groups``: env -> :func:`seed_groups`' result. One row per group and rerun, then
    per (env, algo) with two groups or more, the two tests (Holm over every test row); a test
    whose score is the same for every seed (Acrobot: every seed reaches the goal) is left out."""
    from obe.analysis.statistics import holm

    rows = []
    for env in sorted(env_groups):
        for algo, sg in env_groups[env].items():
            scores = group_scores(sg.groups)
            for name, g in scores.groupby("group", sort=False):
                rows.append([env, algo, "group", name, _seeds(g.seed), len(g), int(g.saw_max.sum()),
                             float(g.curve.mean()), "", np.nan, np.nan, np.nan, np.nan])
            for name, of, same, n, s in sg.reruns:
                rows.append([env, algo, "rerun", name, _seeds(s.seed), n, int(s.reached.sum()),
                             float(s.auc.mean()), of, same, np.nan, np.nan, np.nan])
            if len(sg.groups) < 2:
                continue
            h = homogeneity(scores, n_resamples, seed)
            for test, p in (("saw_max", h.p_saw_max), ("curve", h.p_curve)):
                if scores[test].nunique() < 2:
                    continue  # every seed alike (e.g. all saw the maximum): nothing to test
                rows.append([env, algo, "test", TESTS[test], "", len(sg.groups), np.nan, np.nan,
                             "", np.nan, p, np.nan, n_resamples])
    table = pd.DataFrame(rows, columns=COLUMNS)
    tests = table.kind == "test"
    if tests.any():
        table.loc[tests, "p_holm"] = holm(table.loc[tests, "p"].to_numpy())
    return table


def homogeneity_markdown(table: pd.DataFrame, alpha: float) -> str:
    """The groups, reruns and tests as one markdown table with its caption."""
    lines = ["| env | algo | run | seeds | n | saw max | curve mean | test: p (Holm) |",
             "|---|---|---|---|---|---|---|---|"]
    for r in table.itertuples():
        if r.kind == "test":
            word = "rejected" if r.p_holm <= alpha else "not rejected"
            lines.append(f"| {r.env} | {r.algo.upper()} | **homogeneity of {r.name}** | | "
                         f"{r.n} groups | | | {r.p:.4f} ({r.p_holm:.4f}): {word} |")
            continue
        run = r.name if r.kind == "group" else (
            f"{r.name}: rerun of {r.of}, {int(r.identical)} of {r.n} seeds bit-identical")
        lines.append(f"| {r.env} | {r.algo.upper()} | {run} | {r.seeds} | {r.n} | {int(r.saw_max)} "
                     f"| {r.curve_mean:.3f} | |")
    n_tests = int((table.kind == "test").sum())
    reps = table.n_resamples.dropna()
    caption = (
        "\n*Every group of seeds (one job's) of each deep algorithm's runs at its final spec, "
        "seeds aside: the final blocks, and the grid points, readings and width points at that spec on "
        "the grid seeds. Per algorithm, two permutation tests that the groups are samples of one "
        "distribution (group labels shuffled over the seeds"
        + (f", {int(reps.iloc[0]):,} resamples" if len(reps) else "")
        + "): the groups x {saw the maximum reward, not} table's chi-square and the curve means' "
        "Kruskal-Wallis H. One family of "
        f"{n_tests} tests, Holm-adjusted; \"rejected\" at adjusted p <= {alpha}. A run on seeds "
        "that a group already holds is a rerun of that job, compared bit for bit per seed, not "
        "another sample.*\n")
    return "\n".join(lines) + "\n" + caption


def homogeneity_section(table: pd.DataFrame, alpha: float) -> str:
    """The report's section: how many tests reject, the table, then one sentence per algorithm
    and per rerun."""
    tests = table[table.kind == "test"]
    rejected = tests[tests.p_holm <= alpha]
    lead = (f"{len(rejected)} of {len(tests)} homogeneity tests reject at Holm-adjusted "
            f"p <= {alpha}" + (": " + "; ".join(f"{r.env} {r.algo.upper()}, {r.name}"
                                                for r in rejected.itertuples())
                               if len(rejected) else
                               ": no algorithm's seed groups at its final spec are shown to "
                               "differ beyond chance") + ".\n")
    out = [lead, homogeneity_markdown(table, alpha)]
    for (env, algo), g in table.groupby(["env", "algo"], sort=False):
        tests = g[g.kind == "test"]
        groups = g[g.kind == "group"]
        counts = ", ".join(f"{int(r.saw_max)}/{int(r.n)}" for r in groups.itertuples())
        if tests.empty:
            why = ("one group" if len(groups) < 2 else
                   f"{len(groups)} groups whose seeds all score alike")
            out.append(f"- {env} {algo.upper()}: {why} ({counts} saw the maximum reward), "
                       "nothing to test.")
            continue
        words = [f"{r.name}: p {r.p:.4f}, Holm {r.p_holm:.4f} "
                 f"({'rejected' if r.p_holm <= alpha else 'not rejected'})"
                 for r in tests.itertuples()]
        out.append(f"- {env} {algo.upper()} over {len(groups)} groups (saw the maximum reward: "
                   f"{counts}): " + "; ".join(words) + ".")
    for r in table[table.kind == "rerun"].itertuples():
        out.append(f"- {r.env} {r.algo.upper()}: {r.name} reruns {r.of} on seeds {r.seeds}: "
                   f"{int(r.identical)} of {r.n} seeds bit-identical.")
    return "\n".join(out) + "\n"
