"""Why OQL fails on Taxi: a trace of the tabular mechanism (issue 23, item 1).

The traced runs *are* the main runs: the same config specs (``obe.config.tabular_spec`` /
``reading_spec``: hyper-parameters, 64 seeds, 200k steps), the same streams and the same kernel
pieces (``_act``, ``_learning_rates``, ``_update_ql``, ``_update_oql`` of
``obe.algorithms.tabular``); :func:`_traced_chunk` is ``_run_chunk``'s loop with counters
added, and :func:`check_against_runs` checks every seed's steps to the reward 15 and final
greedy return against the committed run tables, bit for bit (``tests/test_taxi_mechanism.py``
checks the final tables against ``run_chunk``).

Recorded per seed: visits to the two cells next to the goal by passengers aboard, how often the
goal-entering action (the intended move into G) was tried there, goal entries per window by
passengers aboard, the first step holding all three passengers, next to the goal with three,
trying the goal move with three, the last goal entry; snapshots of Q~ (members' mean) and Q_E
of tried against never-tried actions. Run (the Snakemake rule ``taxi_mechanism``)::

    python -m obe.taxi_mechanism --config config/config.yaml --runs <run tables> \\
        --csv figures/table_taxi_mechanism.csv --md figures/table_taxi_mechanism.md \\
        --section results/report/section_taxi_mechanism.md
"""
from __future__ import annotations

import argparse
import json
import sys

import numba
import numpy as np
import pandas as pd

from .algorithms.tabular import (BQL, OIQL, QL, U_HEAD, U_START, U_TRANS, TabularHyper, _act,
                                 _learning_rates,
                                 _update_bql, _update_ql, _update_oql, draw_uniforms,
                                 evaluate_block, init_block, qe_restart_state)
from .environments.tabular import TAXI_MOVES, TabularMDP, make_model

#: The traced runs: (label, reading, algo). ``baseline`` is the main run; the others are
#: ``sensitivity:`` readings (their own runs). QL is the control.
TRACED = (("QL", "baseline", "ql"), ("OQL", "baseline", "oql"),
          ("OQL qe_continuing", "qe_continuing", "oql"),
          ("OQL qe_init 2.06", "qe_init_untried", "oql"), ("OQL qe_init 15", "qe_init_15", "oql"))
#: Steps per goal-entry window and between Q snapshots.
WINDOW, SNAPSHOT = 1000, 20000
#: Goal-entry rates are reported over these step ranges.
PHASES = ((0, 10_000), (10_000, 50_000), (50_000, 200_000))


# --------------------------------------------------------------------------- geometry
def goal_pairs(model: TabularMDP):
    """The (state, goal-entering action) pairs of Taxi: each cell next to G with the action
    whose intended move enters G, for every passenger set. Returns (states, actions, cells,
    n_pass_of_state) with ``n_pass_of_state`` (S,) the passengers aboard in each state."""
    info = model.info
    grid, cells, flags = info["grid"], info["cells"], info["flags"]
    n_cells = len(cells)
    goal = next(rc for rc in cells if grid[rc[0]][rc[1]] == "G")
    n_pass = np.array([sum(flags[s // n_cells]) for s in range(model.n_states)], np.int64)
    states, actions, where = [], [], []
    for f in range(len(flags)):
        for ci, rc in enumerate(cells):
            for a, d in enumerate(TAXI_MOVES):
                if (rc[0] + d[0], rc[1] + d[1]) == goal:
                    states.append(ci + n_cells * f)
                    actions.append(a)
                    where.append(rc)
    return np.array(states), np.array(actions), where, n_pass


def live_pairs(model: TabularMDP) -> np.ndarray:
    """(S, A) bool: pairs of reachable non-terminal states (not G, not an absorbing
    placeholder of an uncollected passenger's cell)."""
    s = np.arange(model.n_states)
    self_loop = (model.next_state[:, :, 0] == s[:, None]).all(1) & (model.prob[:, :, 0] == 1).all(1)
    return np.repeat((~model.terminal & ~self_loop)[:, None], model.n_actions, axis=1)


# --------------------------------------------------------------------------- traced kernel
@numba.njit(cache=True)
def _traced_chunk(code, q, q_e, n_sa, n_upd, n_s, s_cur, head, t_ep, ep_ret, need_reset,
                  first_max, step0, uniforms, next_state, cum_prob, reward, terminal, start_cum,
                  horizon, gamma, eta, alpha_init, alpha_exp, alpha_offset, per_member, head_step,
                  oql_mean, eps_init, eps_exp, boot_p, max_reward, ret_sum, ret_count, qe_restart,
                  n_pass, pair_of, goal_action, visits, tries, entries, first_hold3, first_adj3,
                  first_try3, last_entry, window):
    """``_run_chunk``'s loop (one seed after the other) with the mechanism's counters."""
    B, T, _ = uniforms.shape
    M, S, A = q.shape[1], q.shape[2], q.shape[3]
    K = next_state.shape[2]
    for b in range(B):
        scratch = np.empty(max(2 * M, A))
        rates = np.empty(M + 1)
        for t in range(T):
            u = uniforms[b, t]
            if need_reset[b]:
                s0 = 0
                while s0 < S - 1 and start_cum[s0] <= u[U_START]:
                    s0 += 1
                s_cur[b] = s0
                head[b] = min(int(u[U_HEAD] * M), M - 1)
                t_ep[b] = 0
                ep_ret[b] = 0.0
                need_reset[b] = False
            elif head_step:
                head[b] = min(int(u[U_HEAD] * M), M - 1)
            s = s_cur[b]
            a = _act(code, q[b], q_e[b], n_s[b], s, head[b], u, eps_init, eps_exp, oql_mean,
                     scratch)
            now = step0 + t + 1
            j = pair_of[s]
            if j >= 0:
                visits[b, j] += 1
                if n_pass[s] == 3 and first_adj3[b] < 0:
                    first_adj3[b] = now
                if a == goal_action[j]:
                    tries[b, j] += 1
                    if n_pass[s] == 3 and first_try3[b] < 0:
                        first_try3[b] = now
            k = 0
            while k < K - 1 and cum_prob[s, a, k] <= u[U_TRANS]:
                k += 1
            s2 = next_state[s, a, k]
            r = reward[s, a, k]
            done = terminal[s2]
            _learning_rates(code, n_sa[b], n_upd[b], s, a, u, boot_p, alpha_init, alpha_exp,
                            alpha_offset, per_member, rates)
            if code == QL or code == OIQL:
                _update_ql(q[b], s, a, r, s2, done, rates[0], gamma)
            elif code == BQL:
                _update_bql(q[b], s, a, r, s2, done, rates, gamma, u, boot_p)
            else:
                _update_oql(q[b], q_e[b], s, a, r, s2, done, rates, gamma, eta, scratch,
                            qe_restart)
            if done:
                entries[b, min((now - 1) // window, entries.shape[1] - 1), n_pass[s]] += 1
                last_entry[b] = now
            if n_pass[s2] == 3 and first_hold3[b] < 0:
                first_hold3[b] = now
            ep_ret[b] += r
            t_ep[b] += 1
            if first_max[b] < 0 and r >= max_reward:
                first_max[b] = now
            if done or t_ep[b] >= horizon:
                ret_sum[b] += ep_ret[b]
                ret_count[b] += 1
                need_reset[b] = True
            s_cur[b] = s2


def traced_run(hyper: TabularHyper, model: TabularMDP, seeds, n_steps: int,
               snapshot_every: int = SNAPSHOT) -> dict:
    """Train ``hyper`` on ``model`` for ``seeds`` exactly as ``run_chunk`` does, tracing.

    Returns a dict of arrays (per seed) and ``snapshots``: a list of (step, per-seed dict)."""
    if n_steps % snapshot_every:
        raise ValueError(f"n_steps {n_steps} must be a multiple of snapshot_every")
    state, rngs = init_block(hyper, model, seeds)
    B = len(seeds)
    states, actions, _, n_pass = goal_pairs(model)
    pair_of = np.full(model.n_states, -1, np.int64)
    pair_of[states] = np.arange(len(states))
    J = len(states)
    visits, tries = np.zeros((B, J), np.int64), np.zeros((B, J), np.int64)
    entries = np.zeros((B, -(-n_steps // WINDOW), 4), np.int64)
    firsts = {k: np.full(B, -1, np.int64) for k in ("hold3", "adj3", "try3", "last_entry")}
    ret_sum, ret_count = np.zeros(B), np.zeros(B, np.int64)
    start_cum = np.cumsum(model.start)
    start_cum[-1] = 1.0
    live = live_pairs(model)
    snaps = []
    for _ in range(n_steps // snapshot_every):
        u = draw_uniforms(rngs, snapshot_every, hyper.n_slots)
        _traced_chunk(hyper.code, state.q, state.q_e, state.n_sa, state.n_upd, state.n_s,
                      state.s, state.head, state.t_ep, state.ep_return, state.need_reset,
                      state.first_max, state.step, u, model.next_state, model.cum_prob,
                      model.reward, model.terminal, start_cum, model.horizon, model.gamma,
                      hyper.eta, hyper.alpha_init, hyper.alpha_exponent,
                      float(hyper.alpha_offset), hyper.alpha_counter == "member_update",
                      hyper.head_draw == "step", hyper.oql_policy == "mean",
                      hyper.epsilon_init, hyper.epsilon_exponent, hyper.bootstrap_prob,
                      model.max_reward - 1e-9, ret_sum, ret_count,
                      qe_restart_state(hyper, model), n_pass, pair_of, actions, visits, tries,
                      entries, firsts["hold3"], firsts["adj3"], firsts["try3"],
                      firsts["last_entry"], WINDOW)
        state.step += snapshot_every
        snaps.append((state.step, snapshot(state, states, actions, live)))
    return {"state": state, "visits": visits, "tries": tries, "entries": entries,
            "pair_states": states, "pair_actions": actions, "n_pass": n_pass,
            "first_max": state.first_max.copy(), "snapshots": snaps,
            "final_return": evaluate_block(state, model, hyper.eval_policy), **firsts}


def snapshot(state, pair_states, pair_actions, live) -> dict:
    """Per seed: Q~ (members' mean) and Q_E of tried against never-tried live pairs, and at
    the cells next to the goal, of the goal-entering action against the others."""
    qt = state.q.mean(axis=1)                      # (B, S, A) members' mean Q~
    qe = state.q_e
    tried = (state.n_sa > 0) & live[None]
    untried = (state.n_sa == 0) & live[None]
    out = {}
    for name, mask in (("tried", tried), ("untried", untried)):
        n = mask.sum((1, 2))
        out[f"{name}_fraction"] = n / live.sum()
        with np.errstate(invalid="ignore"):
            out[f"qt_{name}"] = np.where(mask, qt, 0).sum((1, 2)) / n
            out[f"qe_{name}"] = np.where(mask, qe, 0).sum((1, 2)) / n
    # the goal-entering action against the cell's other actions (all 16 goal-side states)
    g_qt = qt[:, pair_states, pair_actions]         # (B, J)
    g_qe = qe[:, pair_states, pair_actions]
    other = np.ones(qt.shape[2], bool)
    o_qt, o_qe = [], []
    for s, a in zip(pair_states, pair_actions):
        m = other.copy()
        m[a] = False
        o_qt.append(qt[:, s, m].max(1))
        o_qe.append(qe[:, s, m].mean(1))
    out["goal_qt"], out["goal_qe"] = g_qt, g_qe
    out["other_qt_max"], out["other_qe_mean"] = np.stack(o_qt, 1), np.stack(o_qe, 1)
    out["goal_tried"] = state.n_sa[:, pair_states, pair_actions] > 0
    return out


#: The final return is compared to the run table's to this relative tolerance: pandas' default
#: CSV float parser can differ from the written value in the last bit or two (measured: 4e-16).
FINAL_RTOL = 1e-12


def check_against_runs(trace: dict, run_table: pd.DataFrame, seeds, n_steps: int) -> None:
    """The traced run is the committed run: per seed, the steps to 15 equal the run table's
    exactly and the final greedy return to :data:`FINAL_RTOL` (the CSV round trip; raises
    ValueError naming the first difference)."""
    stm = run_table[run_table.metric == "steps_to_max_reward"].set_index("seed").value
    fin = run_table[(run_table.metric == "eval_return") & (run_table.step == n_steps)]
    fin = fin.set_index("seed").value
    mine_stm = np.where(trace["first_max"] > 0, trace["first_max"], n_steps)
    for i, seed in enumerate(seeds):
        if stm.loc[seed] != mine_stm[i] or not np.isclose(fin.loc[seed], trace["final_return"][i],
                                                          rtol=FINAL_RTOL, atol=0):
            raise ValueError(f"seed {seed}: traced steps to max {mine_stm[i]}, final "
                             f"{trace['final_return'][i]!r}; run table {stm.loc[seed]}, "
                             f"{fin.loc[seed]!r}: the trace is not the committed run")


# --------------------------------------------------------------------------- summary
def per_seed(label: str, trace: dict, seeds, n_steps: int) -> pd.DataFrame:
    """One row per seed: the counts and first steps the table summarises."""
    npass = trace["n_pass"][trace["pair_states"]]  # (J,) passengers aboard in each pair
    rows = {"traced": label, "seed": np.asarray(seeds)}
    for k in range(4):
        sel = npass == k
        rows[f"visits_{k}"] = trace["visits"][:, sel].sum(1)
        rows[f"tries_{k}"] = trace["tries"][:, sel].sum(1)
    for lo, hi in PHASES:
        win = trace["entries"][:, lo // WINDOW:hi // WINDOW]
        for k in range(4):
            rows[f"entries_{k}_{lo // 1000}k_{hi // 1000}k"] = win[:, :, k].sum(1) / (
                (hi - lo) / 1000)
    for k in ("hold3", "adj3", "try3", "last_entry"):
        rows[f"first_{k}" if k != "last_entry" else k] = trace[k]
    rows["first_max"] = trace["first_max"]
    rows["final_return"] = trace["final_return"]
    step, snap = trace["snapshots"][-1]
    step1, snap1 = trace["snapshots"][0]
    for key in ("qt_tried", "qe_tried", "qt_untried", "qe_untried", "untried_fraction"):
        rows[f"end_{key}"] = snap[key]
        rows[f"early_{key}"] = snap1[key]
    three = npass == 3
    for key in ("goal_qt", "goal_qe", "other_qt_max", "other_qe_mean"):
        rows[f"end_{key}_3"] = snap[key][:, three].mean(1)
    rows["end_goal_tried_3"] = snap["goal_tried"][:, three].sum(1)
    rows["early_qe_goal_minus_other"] = (snap1["goal_qe"] - snap1["other_qe_mean"]).mean(1)
    rows["end_qe_goal_minus_other"] = (snap["goal_qe"] - snap["other_qe_mean"]).mean(1)
    return pd.DataFrame(rows)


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


def section_markdown(table: pd.DataFrame, n_steps: int, early_step: int = SNAPSHOT) -> str:
    """The report section, every number read from the table (QL = the control)."""
    labels = [c for c in table.columns if c not in ("group", "quantity")]
    early = f"values at {early_step:,}"

    def v(q, lab, group=None):
        rows = table[(table.quantity == q) & ((table.group == group) if group else True)]
        return float(rows[lab].iloc[0])

    def n(q, lab):
        return int(round(v(q, lab)))

    def gap(lab, group):  # tried minus untried, of Q~ + Q_E
        return (v(QT_TRIED, lab, group) + v("Q_E, tried pairs", lab, group)
                - v(QT_UNTRIED, lab, group)
                - v("Q_E, untried pairs", lab, group))

    n_seeds = sum(n(f, labels[0]) for f in FAILURES) + n("seeds that saw 15", labels[0])
    lines = ["The traced runs are the main runs and the sensitivity runs themselves (same specs, "
             "streams and kernel pieces; every seed's steps to 15 (exactly) and final greedy "
             "return (to 1e-12, the CSV round trip) are checked against its run table). "
             "Numbers: `figures/table_taxi_mechanism.md` (`python -m obe.taxi_mechanism`); QL "
             "is the control.", ""]
    if {"QL", "OQL"} <= set(labels):
        lines += [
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
            f"an untried action is {gap('OQL', early):.2f} less attractive on average, and the "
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
    lines.append("")
    for lab in labels:
        n_fail = sum(n(f, lab) for f in FAILURES)
        if n_fail == 0:
            lines.append(f"- {lab}: every seed saw 15.")
            continue
        top = max(v(f, lab) for f in FAILURES)
        first = " and ".join(f for f in FAILURES if v(f, lab) == top)
        parts = "; ".join(f"{f}: {n(f, lab)}" for f in FAILURES)
        lines.append(
            f"- {lab}: {n('seeds that saw 15', lab)} of {n_seeds} seeds saw 15; pairs never tried "
            f"at the end {v('share of live pairs never tried', lab, 'values at the end'):.0%}; "
            "Q_E of the goal move minus the other moves next to the goal at the end "
            f"{v('Q_E goal move - other moves, next to the goal, at the end', lab):.2f}, goal "
            "move tried on "
            f"{v('share of visits with 3 aboard that tried the goal move', lab):.1%} of the visits "
            "next to it with three aboard; "
            f"the {n_fail} that never saw 15 stopped at: {parts}. Most often: **{first}**.")
    if {"QL", "OQL"} <= set(labels):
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
    return "\n".join(lines) + "\n"


def snapshot_every(n_steps: int) -> int:
    """Steps between Q snapshots: :data:`SNAPSHOT`, or the whole run if it does not divide."""
    return SNAPSHOT if n_steps % SNAPSHOT == 0 else n_steps


def trace_jobs(config: dict) -> list[tuple[str, dict, str]]:
    """(label, run spec, run table path) of every traced (run, seed block) of ``config``: the
    :data:`TRACED` runs whose reading is selected, each block's spec as the DAG gives it and
    the path of the table that holds that run (the main run's where the reading's spec is the
    main spec)."""
    from .config import reading_spec, sensitivity_readings, tabular_blocks, tabular_spec

    root, selected = config["output_root"], sensitivity_readings(config)
    jobs = []
    for label, reading, algo in TRACED:
        if reading not in selected:
            continue
        for b in tabular_blocks(config):
            spec = reading_spec(config, reading, "taxi", algo, b)
            own = spec != tabular_spec(config, "taxi", algo, b)
            path = (f"{root}/runs/sensitivity/{reading}/taxi/{algo}/block{b}.csv.gz" if own
                    else f"{root}/runs/tabular/taxi/{algo}/block{b}.csv.gz")
            jobs.append((label, spec, path))
    return jobs


def run_jobs(jobs, runs=None) -> pd.DataFrame:
    """Trace every job (label, spec); with ``runs`` (one table per job) check each against its
    committed run. Returns the per-seed table."""
    from . import results

    frames = []
    for i, (label, spec) in enumerate(jobs):
        steps = int(spec["steps"])
        every = snapshot_every(steps)
        model = make_model(spec["env"], **spec["model"])
        hyper = TabularHyper.from_relevant(spec["algo"], **spec["hyper"])
        tr = traced_run(hyper, model, spec["seeds"], steps, every)
        if runs:
            check_against_runs(tr, results.read_tables([runs[i]], [spec]), spec["seeds"], steps)
        frames.append(per_seed(label, tr, spec["seeds"], steps))
        print(f"traced {label} seeds {spec['seeds'][0]}-{spec['seeds'][-1]}: "
              f"{int((tr['first_max'] > 0).sum())} of {len(spec['seeds'])} saw 15"
              + (" (checked against its run table)" if runs else ""), file=sys.stderr)
    return pd.concat(frames, ignore_index=True)


def main(argv=None) -> None:
    from . import results
    from .config import load_config

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--config", nargs="+", help="config file(s), overlays last: trace the "
                     "runs this config gives (see trace_jobs)")
    src.add_argument("--jobs", help="JSON list of [label, run spec] (the Snakemake rule)")
    p.add_argument("--runs", nargs="*", default=[],
                   help="the run table of each job, same order (checked bit for bit)")
    p.add_argument("--seeds-csv", help="also write the per-seed trace table (csv or csv.gz)")
    p.add_argument("--csv", required=True)
    p.add_argument("--md", required=True)
    p.add_argument("--section", required=True)
    args = p.parse_args(argv)
    if args.config:
        jobs = [(label, spec) for label, spec, _ in trace_jobs(load_config(*args.config))]
    else:
        jobs = [tuple(j) for j in json.loads(args.jobs)]
    if args.runs and len(args.runs) != len(jobs):
        raise SystemExit(f"error: --runs: {len(args.runs)} tables for {len(jobs)} traced jobs")
    seeds_df = run_jobs(jobs, args.runs)
    if args.seeds_csv:
        results.write_table(seeds_df, args.seeds_csv)
    n_steps = int(jobs[0][1]["steps"])
    early = snapshot_every(n_steps)
    table = mechanism_table(seeds_df, early)
    results.atomic_write_text(args.csv, table.to_csv(index=False, float_format="%.6g",
                                                     lineterminator="\n"))
    results.atomic_write_text(args.md, table_markdown(table, seeds_df.seed.nunique(), n_steps))
    results.atomic_write_text(args.section, section_markdown(table, n_steps, early))


if __name__ == "__main__":
    main()
