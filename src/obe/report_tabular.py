"""The tabular half's claims (Sec. III-A and the conclusion), checked on the summary table:
the verdict words, each claim's check and number, and the per-baseline breakdown. Used by the
report (:mod:`obe.report`) and the sensitivity table (:mod:`obe.analysis.sensitivity`)."""
from __future__ import annotations

import numpy as np
import pandas as pd

from obe import catalog

#: A claim is "reproduced" when it holds in every environment it is made for, "partly" when
#: it holds in some, "not reproduced" when in none.
VERDICTS = ("reproduced", "partly", "not reproduced")


def _verdict(flags) -> str:
    flags = list(flags)
    if all(flags):
        return VERDICTS[0]
    return VERDICTS[1] if any(flags) else VERDICTS[2]


def _row(df, env, algo):
    r = df[(df.env == env) & (df.algo == algo)]
    if r.empty:
        raise KeyError(f"summary table has no row for {env}/{algo}")
    return r.iloc[0]


#: The tabular claims of Sec. III-A: id -> (claim, envs it is made for; None = every env).
TABULAR_CLAIMS = {
    "auc_best": ("OQL learns faster than the other tabular algorithms (highest area under the "
                 "learning curve)", None),
    "time_to_max": ("On Chain and Taxi, OQL finds the highest reward faster than BQL or QL",
                    ("chain", "taxi")),
    "oiql_fast": ("OIQL also finds high rewards fast (box plots)", None),
    "near_optimal": ("OQL converges to a near-optimal solution (final return >= {near:.0%} of "
                     "the best algorithm's)", None),
    "fast_all": ("Conclusion: OQL finds high values fast in all the problems (median steps to "
                 "max below QL's and BQL's in every env, Frozen Lake included)", None),
}
#: What each check's number is (the sensitivity table's column header).
CLAIM_NUMBER = {
    "auc_best": "OQL's AUC rank (1 = best)",
    "time_to_max": "OQL median steps to max / faster of QL, BQL (< 1 holds)",
    "oiql_fast": "OIQL median steps to max / fastest other (<= 1 holds)",
    "near_optimal": "OQL final return / best final return (>= {near:g} holds)",
    "fast_all": "OQL median steps to max / faster of QL, BQL (< 1 holds)",
}
#: The texts above hold the near-optimal threshold as ``{near}`` (config ``claims.near_optimal``).


def claim_text(cid: str, near_optimal: float) -> str:
    """A claim's text with the config's near-optimal threshold."""
    return TABULAR_CLAIMS[cid][0].format(near=near_optimal)


def claim_number(cid: str, near_optimal: float) -> str:
    """What a check's number is, with the config's near-optimal threshold."""
    return CLAIM_NUMBER[cid].format(near=near_optimal)


def _ratio(a: float, b: float) -> float:
    return float(a / b) if b != 0 else float("nan")


def _median_text(r) -> str:
    """A row's median steps to the max reward, or, when more than half of its seeds never saw
    it (the median is then the budget, a censored time), that it was not reached: a censored
    median is never printed as a number of steps (issue 35 item 4)."""
    if r.fraction_reached < 0.5:
        return f"not reached ({r.fraction_reached:.0%} of seeds saw it)"
    return f"{r.median_steps_to_max:,.0f}"


def tabular_claim_checks(summary: pd.DataFrame, near_optimal: float) -> list[dict]:
    """Each tabular claim checked on each env it is made for: one dict per (claim, env) with
    ``holds``, the number behind it (:data:`CLAIM_NUMBER`) and a note. The report's verdicts
    and the sensitivity table both come from here. ``near_optimal``: config
    ``claims.near_optimal``."""
    if not 0 < near_optimal <= 1:
        raise ValueError(f"near_optimal must be in (0, 1], got {near_optimal}")
    envs = list(dict.fromkeys(summary.env))
    checks = []

    def add(claim, env, holds, value, note):
        checks.append({"claim": claim, "env": env, "holds": bool(holds), "value": float(value),
                       "note": note})

    for env in envs:
        g = summary[summary.env == env]
        best, o = g.loc[g.auc.idxmax()], _row(summary, env, "oql")
        rank = int((g.auc > o.auc).sum()) + 1
        add("auc_best", env, best.algo == "oql", rank,
            f"{env}: best AUC {best.algo.upper()} {best.auc:.3f}; OQL {o.auc:.3f}")
    # the same comparison for Sec. III-A's claim (Chain and Taxi) and the conclusion's (every env)
    for cid in ("time_to_max", "fast_all"):
        for env in [e for e in envs if TABULAR_CLAIMS[cid][1] is None
                    or e in TABULAR_CLAIMS[cid][1]]:
            o = _row(summary, env, "oql")
            others = [_row(summary, env, a) for a in ("ql", "bql")]
            add(cid, env, all(o.median_steps_to_max < x.median_steps_to_max for x in others),
                _ratio(o.median_steps_to_max, min(x.median_steps_to_max for x in others)),
                f"{env}: median steps to max OQL {_median_text(o)}"
                + (f" ({o.fraction_reached:.0%} reached)" if o.fraction_reached >= 0.5 else "")
                + f", QL {_median_text(others[0])}, BQL {_median_text(others[1])}")
    for env in envs:
        g = summary[summary.env == env]
        oi, rest = _row(summary, env, "oiql"), g[g.algo != "oiql"]
        fastest = rest.loc[rest.median_steps_to_max.idxmin()]
        add("oiql_fast", env, oi.median_steps_to_max <= g.median_steps_to_max.min(),
            _ratio(oi.median_steps_to_max, fastest.median_steps_to_max),
            f"{env}: OIQL median {_median_text(oi)} vs fastest other {_median_text(fastest)}")
    for env in envs:
        g = summary[summary.env == env]
        o, best = _row(summary, env, "oql"), g.final_return.max()
        add("near_optimal", env, o.final_return >= near_optimal * best,
            _ratio(o.final_return, best),
            f"{env}: OQL final {o.final_return:.3f} vs best {best:.3f}")
    return checks


#: The claims about OQL against the others, and the statistic each compares baseline by baseline
#: (issue 35 item 2: a claim against "the other algorithms" fails if one baseline beats OQL, so
#: its row also says, per baseline, in how many envs OQL is ahead of it).
_PER_BASELINE = {
    "auc_best": ("AUC above", "auc", 1),
    "time_to_max": ("median steps to max below", "median_steps_to_max", -1),
    "fast_all": ("median steps to max below", "median_steps_to_max", -1),
}


def per_baseline(summary: pd.DataFrame, cid: str) -> str:
    """For a claim of OQL against the others: per baseline, the envs (of the claim's) where OQL
    is ahead on the claim's statistic, e.g. "OQL's AUC above QL's in 1 of 3 envs (frozenlake)"."""
    what, col, sign = _PER_BASELINE[cid]
    envs = [e for e in dict.fromkeys(summary.env)
            if TABULAR_CLAIMS[cid][1] is None or e in TABULAR_CLAIMS[cid][1]]
    method = catalog.method(catalog.TABULAR)
    parts = []
    for algo in [a for a in dict.fromkeys(summary.algo) if a != method]:
        ahead = [e for e in envs if sign * (_row(summary, e, method)[col]
                                            - _row(summary, e, algo)[col]) > 0]
        name = catalog.label(algo)
        where = f" ({', '.join(ahead)})" if ahead else ""
        parts.append(f"{name}'s in {len(ahead)} of {len(envs)} envs{where}")
    tie = " (two censored medians, both the budget, are a tie)" if col != "auc" else ""
    return f"per baseline, OQL's {what} " + ", ".join(parts) + tie


def tabular_claims(summary: pd.DataFrame, near_optimal: float) -> list[dict]:
    """Claims of Sec. III-A about the tabular algorithms, checked on the summary table."""
    checks = tabular_claim_checks(summary, near_optimal)
    claims = []
    for cid in TABULAR_CLAIMS:
        text = claim_text(cid, near_optimal)
        mine = [c for c in checks if c["claim"] == cid]
        measured = "; ".join(c["note"] for c in mine)
        if cid in _PER_BASELINE:
            measured += "; " + per_baseline(summary, cid)
        claims.append({"claim": text, "measured": measured,
                       "verdict": _verdict(c["holds"] for c in mine)})
    return claims


def escape_claim(table: pd.DataFrame, share: float, ci: float = 0.95) -> dict:
    """The paper's "OIQL requires more training epochs to escape the high initial optimistic
    values" on the escape table (:mod:`obe.analysis.escape`; figures/table_tabular_escape.csv):
    per env OIQL's and OQL's Kaplan-Meier median steps to a near-optimal greedy policy and the
    log-rank test (Holm over the envs); holds where OIQL's curve is significantly the later."""
    def format_steps(x: float) -> str:  # as obe.analysis.statistics's (a layer above this one)
        return f"{x:,.0f}" if np.isfinite(x) else "not reached"

    cells, flags = [], []
    for env in dict.fromkeys(table.env):
        g = table[table.env == env].set_index("algo")
        if "oiql" not in g.index or "oql" not in g.index:
            continue
        oi, o = g.loc["oiql"], g.loc["oql"]
        significant = oi.p_holm < 1 - ci
        how = ("OIQL later" if bool(oi.holds) else "OIQL earlier" if significant
               else "no difference shown")
        cells.append(f"{env}: OIQL {format_steps(oi.km_median)} ({oi.fraction_reached:.0%} "
                     f"reached) vs OQL {format_steps(o.km_median)} ({o.fraction_reached:.0%}); "
                     f"log-rank p {oi.p:.2g} (Holm {oi.p_holm:.2g}): {how}")
        flags.append(bool(oi.holds))
    return {"claim": "OIQL requires more training epochs to escape the high initial optimistic "
                     f"values (than OQL; tested here as the steps until the greedy policy first "
                     f"returns >= {share:g} x the optimal return, censored at the budget, "
                     "log-rank OIQL vs OQL, Holm over the envs)",
            "measured": "; ".join(cells) + " (table_tabular_escape)",
            "verdict": _verdict(flags)}


#: The source of the tabular BQL (the paper's ref. [25]) and what of it this artifact could read:
#: the stored copy holds its title, abstract and the opening of Sec. 1 only (issue 35 item 7).
BQL_SOURCE = ("Osband, Blundell, Pritzel, Van Roy (2016), \"Deep Exploration via Bootstrapped "
              "DQN\", NeurIPS 2016, the paper's ref. [25]")
NOT_READ = "not in the stored text"


def _pct_reached(x: float) -> str:
    return f"{x:.0%}"


def _km(r) -> str:
    """A Kaplan-Meier median with its CI, "not reached" where it is not (never the budget)."""
    if not np.isfinite(r.km_median):
        return "not reached"
    hi = "not reached" if not np.isfinite(r.km_ci_high) else f"{r.km_ci_high:,.0f}"
    return f"{r.km_median:,.0f} [{r.km_ci_low:,.0f}, {hi}]"


def bql_source_markdown(summary: pd.DataFrame, scaling: pd.DataFrame | None, config: dict) -> str:
    """The section "BQL against its source" (issue 35 item 7): this artifact's tabular BQL on the
    N-Chain, setting by setting (from ``config``, the paper config, and the chain model's own
    defaults), beside what its source says, and what BQL measures here (the summary and the
    chain-scaling tables). The source's column is blocked: see :data:`NOT_READ`."""
    import inspect

    from obe.environments.tabular import chain

    h, env = config["tabular"]["hyper"], config["tabular"]["envs"]["chain"]
    n = int(env["model"]["n_states"])
    d = {k: v.default for k, v in inspect.signature(chain).parameters.items()}
    rows = [
        ("rewards", f"{d['small_reward']:g} on arriving in s_1, {d['large_reward']:g} in s_N, "
                    "paid again while staying (`environments/tabular.py`, `chain`)"),
        ("horizon, start", f"N + 9 = {chain(n).horizon} steps, then truncated; nothing absorbs; "
                           f"start s_{d['start_state']}; deterministic moves; gamma "
                           f"{env['model']['gamma']:g}"),
        ("heads", f"M = {h['n_members']} (`n_members`)"),
        ("mask", f"a new Bernoulli({h['bootstrap_prob']:.3g}) per head and transition; a "
                 "masked head skips that update (`bootstrap_prob`)"),
        ("shared torso", f"none: {h['n_members']} independent {n} x {chain(n).n_actions} "
                         "tables"),
        ("initial values, priors", f"Q ~ N({h['init_mean']:g}, {h['init_std']:g}) per head, "
                                   "state and action (the sd); no prior term afterwards"),
        ("learning rate", f"alpha = {h['alpha_init']:g} x n(s,a)^-{h['alpha_exponent']:g}, n "
                          "counting every visit, masked or not"),
        ("behaviour policy", f"one head per {h['head_draw']}, greedy on it, ties at random, "
                             "no epsilon (`head_draw`)"),
        ("evaluation", f"the exact expected return of the {h['eval_policy']} greedy policy "
                       f"every {env['eval_every']:,} steps"),
        ("budget, seeds", f"{env['steps']:,} steps per seed, "
                          f"{config['tabular']['seeds']['count']} seeds"),
    ]
    out = [f"The tabular BQL is this artifact's reading of bootstrapped DQN ({BQL_SOURCE}) on a "
           "table. **The comparison with the source's chain experiment is blocked**: the "
           "source's stored copy that this artifact can read holds its title, abstract and the "
           "opening of Sec. 1 only, so none of the chain experiment's settings or results "
           f"could be checked; each such cell says \"{NOT_READ}\". The paper's own N-Chain "
           "description (Sec. III) gives the two rewards and the start state, citing [25]; "
           "the rest of this column is what a reader of the source would fill in.", "",
           "| setting | this BQL (config) | the source |", "|---|---|---|"]
    out += [f"| {k} | {v} | {NOT_READ} |" for k, v in rows]
    b, q = _row(summary, "chain", "bql"), _row(summary, "chain", "ql")
    out += ["", f"Measured at N = {n} (`figures/table_tabular_summary.md`): BQL's final return "
            f"{b.final_return:.3f} [{b.final_ci_low:.3f}, {b.final_ci_high:.3f}], AUC "
            f"{b.auc:.3f} [{b.auc_ci_low:.3f}, {b.auc_ci_high:.3f}]; "
            f"{_pct_reached(b.fraction_reached)} of {int(b.n)} seeds ever reached the reward "
            f"{d['large_reward']:g} (QL {_pct_reached(q.fraction_reached)}, Kaplan-Meier median "
            f"steps {_km(_km_row(q))}; BQL {_km(_km_row(b))})."]
    if scaling is not None and len(scaling[scaling.algo == "bql"]):
        s = scaling[scaling.algo == "bql"].sort_values("n_states")
        ql = scaling[scaling.algo == "ql"].set_index("n_states")
        out.append("Against the chain's length (`figures/table_chain_scaling.md`), the share "
                   "of BQL's seeds that reach it and its median steps: " + "; ".join(
                       f"N = {r.n_states}: {_pct_reached(r.fraction_reached)}, {_km(r)}"
                       + (f" (QL {_km(ql.loc[r.n_states])})" if r.n_states in ql.index else "")
                       for r in s.itertuples()) + ".")
    a1, mu, sd = h["alpha_init"], h["init_mean"], h["init_std"]
    target = env["model"]["gamma"] * (mu + sd / np.sqrt(np.pi))  # E max of two draws, r = 0
    out += ["", "Why this BQL explores so little, as read from its code (not tested "
            f"separately): (1) on a cell's first visit alpha = {a1:g}, so every unmasked head "
            + ("replaces its draw there with" if a1 == 1 else "moves its draw there towards")
            + f" r + gamma max Q(s', .), which with r = 0 and the N({mu:g}, {sd:g}) draws of an "
            f"unvisited s' averages gamma (mu + sd / sqrt(pi)) = {target:.2f} (the larger of "
            f"two draws), {'above' if target > mu else 'not above'} an untried action's own "
            f"draw (mean {mu:g}): a greedy head repeats what it tried; (2) on a deterministic "
            "chain every "
            "head that updates a cell sees the same (r, s'), so the heads agree wherever data "
            "arrived and differ only where none did, with no network to carry one head's "
            "optimism to other states; (3) no epsilon to fall back on. A test of these, not "
            "run here: BQL with the masks off (p = 1) or with a constant prior per head."]
    return "\n".join(out) + "\n"


def _km_row(r):
    """A summary row's Kaplan-Meier columns under the scaling table's names."""
    return pd.Series({"km_median": r.km_median_steps_to_max, "km_ci_low": r.km_ci_low,
                      "km_ci_high": r.km_ci_high})
