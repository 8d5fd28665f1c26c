"""Why OQL fails on Taxi: the mechanism table and the report section, from the per-seed trace
table of :mod:`obe.training.taxi_trace` (tables in, tables and text out)."""
from __future__ import annotations

import numpy as np
import pandas as pd

from obe.catalog import TRACE_PHASES as PHASES
from obe.catalog import TRACE_SNAPSHOT as SNAPSHOT

#: Where a seed that never saw 15 stopped, in the order the route to 15 needs them.
FAILURES = ("never held all three", "held three, never next to the goal with three",
            "next to the goal with three, never tried the goal move", "tried it, never paid 15")


def failure_of(row) -> str | None:
    if row.first_max > 0:
        return None
    if row.first_hold3 < 0:
        return FAILURES[0]
    if row.first_adj3 < 0:
        return FAILURES[1]
    if row.first_try3 < 0:
        return FAILURES[2]
    return FAILURES[3]


def mechanism_table(seeds_df: pd.DataFrame, early_step: int = SNAPSHOT) -> pd.DataFrame:
    """Rows: the quantities of issue 23, item 1; one column per traced run (seed means unless
    the row says otherwise)."""
    labels = list(dict.fromkeys(seeds_df.traced))
    rows = []

    def add(group, quantity, fn):
        rows.append({"group": group, "quantity": quantity,
                     **{lab: fn(seeds_df[seeds_df.traced == lab]) for lab in labels}})

    add("outcome", "seeds that saw 15", lambda g: int((g.first_max > 0).sum()))
    add("outcome", "median step of the first 15 (seeds that saw it)",
        lambda g: float(np.median(g.first_max[g.first_max > 0])) if (g.first_max > 0).any()
        else np.nan)
    add("outcome", "final greedy return", lambda g: float(g.final_return.mean()))
    add("collecting", "seeds that ever held all three passengers",
        lambda g: int((g.first_hold3 > 0).sum()))
    add("collecting", "median first step holding all three (seeds that did)",
        lambda g: float(np.median(g.first_hold3[g.first_hold3 > 0]))
        if (g.first_hold3 > 0).any() else np.nan)
    for k in range(4):
        add("next to the goal", f"visits with {k} aboard", lambda g, k=k: float(g[f"visits_{k}"].mean()))
    for k in range(4):
        add("next to the goal", f"goal move tried with {k} aboard",
            lambda g, k=k: float(g[f"tries_{k}"].mean()))
    for k in range(4):
        add("next to the goal", f"share of visits with {k} aboard that tried the goal move",
            lambda g, k=k: float(g[f"tries_{k}"].sum() / max(g[f"visits_{k}"].sum(), 1)))
    add("next to the goal", "seeds next to the goal with three that never tried the goal move",
        lambda g: int(((g.first_adj3 > 0) & (g.first_try3 < 0)).sum()))
    add("next to the goal", "seeds with three aboard next to the goal, goal move never tried "
        "at the end (of 2 cells x 1 passenger set)",
        lambda g: int((g.end_goal_tried_3 == 0).sum()))
    for lo, hi in PHASES:
        for k in range(4):
            add("goal entries per 1,000 steps",
                f"{k} aboard, steps {lo // 1000}k-{hi // 1000}k",
                lambda g, k=k, lo=lo, hi=hi: float(g[f"entries_{k}_{lo // 1000}k_{hi // 1000}k"]
                                                   .mean()))
    for when, title in (("early", f"values at {early_step:,}"), ("end", "values at the end")):
        add(title, "share of live pairs never tried",
            lambda g, w=when: float(g[f"{w}_untried_fraction"].mean()))
        for name in ("tried", "untried"):
            add(title, f"Q~ (members' mean), {name} pairs",
                lambda g, n=name, w=when: float(g[f"{w}_qt_{n}"].mean()))
            add(title, f"Q_E, {name} pairs",
                lambda g, n=name, w=when: float(g[f"{w}_qe_{n}"].mean()))
    add("values at the end", "three aboard, next to the goal: Q~ of the goal move",
        lambda g: float(g.end_goal_qt_3.mean()))
    add("values at the end", "three aboard, next to the goal: best Q~ of the other moves",
        lambda g: float(g.end_other_qt_max_3.mean()))
    add("values at the end", "three aboard, next to the goal: Q_E of the goal move",
        lambda g: float(g.end_goal_qe_3.mean()))
    add("values at the end", "three aboard, next to the goal: mean Q_E of the other moves",
        lambda g: float(g.end_other_qe_mean_3.mean()))
    add("values", "Q_E goal move - other moves, next to the goal, early",
        lambda g: float(g.early_qe_goal_minus_other.mean()))
    add("values", "Q_E goal move - other moves, next to the goal, at the end",
        lambda g: float(g.end_qe_goal_minus_other.mean()))
    fails = seeds_df.apply(failure_of, axis=1)
    for f in FAILURES:
        add("seeds that never saw 15: where they stopped", f,
            lambda g, f=f: int((fails[g.index] == f).sum()))
    add("seeds that never saw 15: where they stopped",
        "of those that held three: last goal entry before holding three",
        lambda g: int(((g.first_max < 0) & (g.first_hold3 > 0) & (g.last_entry < g.first_hold3))
                      .sum()))
    add("seeds that never saw 15: where they stopped", "of all: median step of the last goal entry",
        lambda g: float(np.median(np.where(g.last_entry > 0, g.last_entry, 0)[g.first_max < 0]))
        if (g.first_max < 0).any() else np.nan)
    return pd.DataFrame(rows)


def _cell(v) -> str:
    if isinstance(v, (int, np.integer)):
        return f"{v:,}"
    if v != v:
        return "—"
    return f"{v:,.0f}" if abs(v) >= 1000 else f"{v:.3g}"


def table_markdown(table: pd.DataFrame, n_seeds: int, n_steps: int) -> str:
    labels = [c for c in table.columns if c not in ("group", "quantity")]
    lines = ["| group | quantity | " + " | ".join(labels) + " |",
             "|---|---|" + "---|" * len(labels)]
    for _, r in table.iterrows():
        lines.append(f"| {r['group']} | {r['quantity']} | "
                     + " | ".join(_cell(r[lab]) for lab in labels) + " |")
    return "\n".join(lines) + (
        f"\n\n*Taxi, {n_seeds} seeds, {n_steps:,} steps each, the main runs' specs (QL and OQL: "
        "the main runs; the OQL readings: their sensitivity runs), traced by "
        "`python -m obe.taxi_mechanism`. Seed means unless a row counts seeds. 'Next to the "
        "goal': the two cells from which one move enters G; 'goal move': that move (it enters G "
        "w.p. 0.9 and pays 0/1/3/15 by passengers aboard). Q~: the members' mean; tried: the "
        "pair was updated at least once (its members then agree: alpha_1 = 1).*\n")


QT_TRIED, QT_UNTRIED = "Q~ (members' mean), tried pairs", "Q~ (members' mean), untried pairs"


class _Cells:
    """Reads the mechanism table: ``v(quantity, label[, group])`` one cell as a float, ``n``
    rounded to a count, ``gap`` Q~ + Q_E of tried minus untried pairs."""

    def __init__(self, table: pd.DataFrame):
        self.table = table

    def v(self, q, lab, group=None):
        t = self.table
        rows = t[(t.quantity == q) & ((t.group == group) if group else True)]
        return float(rows[lab].iloc[0])

    def n(self, q, lab):
        return int(round(self.v(q, lab)))

    def gap(self, lab, group):  # tried minus untried, of Q~ + Q_E
        v = self.v
        return (v(QT_TRIED, lab, group) + v("Q_E, tried pairs", lab, group)
                - v(QT_UNTRIED, lab, group)
                - v("Q_E, untried pairs", lab, group))


def _oql_against_ql(c: _Cells, n_steps: int, early_step: int, n_seeds: int) -> list[str]:
    """The three mechanism bullets, OQL against the QL control."""
    v, n, early = c.v, c.n, f"values at {early_step:,}"
    return [
        "- **Which actions the optimistic policy ever tries.** After "
        f"{early_step:,} steps OQL has never tried {v('share of live pairs never tried', 'OQL', early):.0%} "
        f"of the live state-action pairs (QL {v('share of live pairs never tried', 'QL', early):.0%}), "
        f"after {n_steps:,} still {v('share of live pairs never tried', 'OQL', 'values at the end'):.0%} "
        f"(QL {v('share of live pairs never tried', 'QL', 'values at the end'):.0%}). A tried pair's Q~ "
        "bootstraps from a max over the members' random initial values (mean_m max_a' "
        "Q~_m(s')), so it sits above an untried one's (few rewards are seen by then): at "
        f"{early_step:,}, Q~ {v(QT_TRIED, 'OQL', early):.2f} "
        f"against {v(QT_UNTRIED, 'OQL', early):.2f}, while Q_E, "
        f"the optimism, is {v('Q_E, tried pairs', 'OQL', early):.2f} on tried pairs and "
        f"{v('Q_E, untried pairs', 'OQL', early):.2f} on untried ones: greedy on Q~_head + Q_E, "
        f"an untried action is {c.gap('OQL', early):.2f} less attractive on average, and the "
        "policy keeps to the pairs it has tried.",
        "- **Collecting the passengers.** Median first step holding all three: OQL "
        f"{_cell(v('median first step holding all three (seeds that did)', 'OQL'))} "
        f"({n('seeds that ever held all three passengers', 'OQL')} of {n_seeds} seeds), QL "
        f"{_cell(v('median first step holding all three (seeds that did)', 'QL'))} "
        f"({n('seeds that ever held all three passengers', 'QL')}).",
        "- **The absorbing goal.** Next to the goal with no passenger OQL tried the goal move "
        f"on {v('share of visits with 0 aboard that tried the goal move', 'OQL'):.2%} of its "
        f"visits (QL {v('share of visits with 0 aboard that tried the goal move', 'QL'):.2%}); "
        "once tried, its Q~ is r = 0 with no future, below the bootstrapped values of the other "
        "moves. Q_E of the goal move minus the other moves' there: "
        f"{v('Q_E goal move - other moves, next to the goal, early', 'OQL'):.3f} at "
        f"{early_step:,}, {v('Q_E goal move - other moves, next to the goal, at the end', 'OQL'):.3f} at the end: "
        "Q_E is lower on the goal move, as in the deep diagnosis, but by far less than the "
        "Q~ gap above. With three aboard OQL tried the goal move on "
        f"{v('share of visits with 3 aboard that tried the goal move', 'OQL'):.0%} of its visits "
        f"next to the goal (QL {v('share of visits with 3 aboard that tried the goal move', 'QL'):.0%}).",
    ]


def _label_line(c: _Cells, lab: str, n_seeds: int) -> str:
    """One learner's line: how many seeds saw 15, and where the others stopped."""
    v, n = c.v, c.n
    n_fail = sum(n(f, lab) for f in FAILURES)
    if n_fail == 0:
        return f"- {lab}: every seed saw 15."
    top = max(v(f, lab) for f in FAILURES)
    first = " and ".join(f for f in FAILURES if v(f, lab) == top)
    parts = "; ".join(f"{f}: {n(f, lab)}" for f in FAILURES)
    return (
        f"- {lab}: {n('seeds that saw 15', lab)} of {n_seeds} seeds saw 15; pairs never tried "
        f"at the end {v('share of live pairs never tried', lab, 'values at the end'):.0%}; "
        "Q_E of the goal move minus the other moves next to the goal at the end "
        f"{v('Q_E goal move - other moves, next to the goal, at the end', lab):.2f}, goal "
        "move tried on "
        f"{v('share of visits with 3 aboard that tried the goal move', lab):.1%} of the visits "
        "next to it with three aboard; "
        f"the {n_fail} that never saw 15 stopped at: {parts}. Most often: **{first}**.")


def _reading(c: _Cells, labels: list[str]) -> list[str]:
    """The conclusions the rows support (each written only when its condition holds)."""
    v, lines = c.v, []
    end = "values at the end"
    oql_first = max(FAILURES, key=lambda f: v(f, "OQL"))
    if (oql_first == FAILURES[1] and v("share of live pairs never tried", "OQL", end)
            > v("share of live pairs never tried", "QL", end)):
        lines += ["", "Reading (from the rows above): in OQL's seeds that never see 15 the "
                  "first failure is breadth, not the goal: they collect all three "
                  "passengers, late, and then most never reach a cell next to the goal with "
                  "them; the greedy optimistic policy keeps to the pairs it has tried, whose "
                  "bootstrapped Q~ exceeds an untried pair's, and Q_E is too small to change "
                  "that."]
    deficit = "Q_E goal move - other moves, next to the goal, at the end"
    share3 = "share of visits with 3 aboard that tried the goal move"
    big = [lab for lab in labels if lab.startswith("OQL ") and v(deficit, lab) < -1
           and v(share3, lab) < v(share3, "OQL")]
    if big:
        lines.append(
            f"Where Q_E is large ({', '.join(big)}), the absorbing goal's forfeit of future "
            "bonus appears, as in the deep runs: Q_E is lowest on the goal move (by "
            + ", ".join(f"{-v(deficit, lab):.2f}" for lab in big) + " at the end) and the "
            "goal move is tried on fewer visits with three aboard ("
            + ", ".join(f"{v(share3, lab):.1%}" for lab in big)
            + f" against OQL's {v(share3, 'OQL'):.1%}).")
    return lines


def section_markdown(table: pd.DataFrame, n_steps: int, early_step: int = SNAPSHOT) -> str:
    """The report section, every number read from the table (QL = the control)."""
    labels = [c for c in table.columns if c not in ("group", "quantity")]
    c = _Cells(table)
    n_seeds = sum(c.n(f, labels[0]) for f in FAILURES) + c.n("seeds that saw 15", labels[0])
    lines = ["The traced runs are the main runs and the sensitivity runs themselves (same specs, "
             "streams and kernel pieces; every seed's steps to 15 (exactly) and final greedy "
             "return (to 1e-12, the CSV round trip) are checked against its run table). "
             "Numbers: `figures/table_taxi_mechanism.md` (`python -m obe.taxi_mechanism`); QL "
             "is the control.", ""]
    both = {"QL", "OQL"} <= set(labels)
    if both:
        lines += _oql_against_ql(c, n_steps, early_step, n_seeds)
    lines.append("")
    lines += [_label_line(c, lab, n_seeds) for lab in labels]
    if both:
        lines += _reading(c, labels)
    return "\n".join(lines) + "\n"
