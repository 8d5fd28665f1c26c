"""Why OQL fails on Taxi: the traced tabular runs (issue 23, item 1).

The traced runs *are* the main runs: the same config specs (``obe.workflow.specs.tabular_spec``
/ ``reading_spec``: hyper-parameters, 64 seeds, 200k steps), the same streams and the same
kernel pieces (``_act``, ``_learning_rates``, ``_update_ql``, ``_update_oql`` of
``obe.algorithms.tabular.kernel``); :func:`_traced_chunk` is ``_run_chunk``'s loop with counters
added, and :func:`check_against_runs` checks every seed's steps to the reward 15 and final
greedy return against the committed run tables, bit for bit (``tests/training/
test_taxi_trace.py`` checks the final tables against ``run_chunk``).

Recorded per seed: visits to the two cells next to the goal by passengers aboard, how often the
goal-entering action (the intended move into G) was tried there, goal entries per window by
passengers aboard, the first step holding all three passengers, next to the goal with three,
trying the goal move with three, the last goal entry; snapshots of Q~ (members' mean) and Q_E
of tried against never-tried actions. The table and the report section are
:mod:`obe.analysis.taxi_mechanism`; the command is ``python -m obe taxi-trace`` (the Snakemake
rule ``taxi_mechanism``).
"""
from __future__ import annotations

import sys

import numba
import numpy as np
import pandas as pd

from obe.algorithms.tabular import TabularHyper, draw_uniforms, evaluate_block, init_block
from obe.algorithms.tabular.kernel import (I_HEAD_STEP, I_HORIZON, P_MAX_REWARD, _act,
                                           _begin_step, _end_step, _transition_update,
                                           kernel_params)
from obe.catalog import TRACE_PHASES as PHASES
from obe.catalog import TRACE_SNAPSHOT as SNAPSHOT
from obe.catalog import TRACE_WINDOW as WINDOW
from obe.environments.tabular import TAXI_MOVES, TabularMDP, make_model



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
def _traced_chunk(q, q_e, n_sa, n_upd, n_s, s_cur, head, t_ep, ep_ret, need_reset,
                  first_max, step0, uniforms, next_state, cum_prob, reward, terminal, start_cum,
                  real, ints, ret_sum, ret_count, n_pass, pair_of, goal_action, visits, tries,
                  entries, first_hold3, first_adj3, first_try3, last_entry, window):
    """``_run_chunk``'s loop (one seed after the other) with the mechanism's counters."""
    B, T, _ = uniforms.shape
    M, A = q.shape[1], q.shape[3]
    for b in range(B):
        scratch = np.empty(max(2 * M, A))
        rates = np.empty(M + 1)
        for t in range(T):
            u = uniforms[b, t]
            _begin_step(b, u, need_reset, s_cur, head, t_ep, ep_ret, start_cum, M,
                        ints[I_HEAD_STEP])
            s = s_cur[b]
            a = _act(q[b], q_e[b], n_s[b], s, head[b], u, real, ints, scratch)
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
            s2, r, done = _transition_update(q[b], q_e[b], n_sa[b], n_upd[b], s, a, u,
                                             next_state, cum_prob, reward, terminal, real, ints,
                                             scratch, rates)
            if done:
                entries[b, min((now - 1) // window, entries.shape[1] - 1), n_pass[s]] += 1
                last_entry[b] = now
            if n_pass[s2] == 3 and first_hold3[b] < 0:
                first_hold3[b] = now
            _end_step(b, r, done, now, ep_ret, t_ep, first_max, real[P_MAX_REWARD],
                      ints[I_HORIZON], ret_sum,
                      ret_count, need_reset)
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
    real, ints = kernel_params(hyper, model)
    snaps = []
    for _ in range(n_steps // snapshot_every):
        u = draw_uniforms(rngs, snapshot_every, hyper.n_slots)
        _traced_chunk(state.q, state.q_e, state.n_sa, state.n_upd, state.n_s, state.s,
                      state.head, state.t_ep, state.ep_return, state.need_reset,
                      state.first_max, state.step, u, model.next_state, model.cum_prob,
                      model.reward, model.terminal, start_cum, real, ints, ret_sum, ret_count,
                      n_pass, pair_of, actions, visits, tries, entries, firsts["hold3"],
                      firsts["adj3"], firsts["try3"], firsts["last_entry"], WINDOW)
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


def snapshot_every(n_steps: int) -> int:
    """Steps between Q snapshots: :data:`SNAPSHOT`, or the whole run if it does not divide."""
    return SNAPSHOT if n_steps % SNAPSHOT == 0 else n_steps


def run_jobs(jobs, runs=None) -> pd.DataFrame:
    """Trace every job (label, spec); with ``runs`` (one table per job) check each against its
    committed run. Returns the per-seed table."""
    from obe.results.contract import read_run_tables

    frames = []
    for i, (label, spec) in enumerate(jobs):
        steps = int(spec["steps"])
        every = snapshot_every(steps)
        model = make_model(spec["env"], **spec["model"])
        hyper = TabularHyper.from_relevant(spec["algo"], **spec["hyper"])
        tr = traced_run(hyper, model, spec["seeds"], steps, every)
        if runs:
            check_against_runs(tr, read_run_tables([runs[i]], [spec]), spec["seeds"], steps)
        frames.append(per_seed(label, tr, spec["seeds"], steps))
        print(f"traced {label} seeds {spec['seeds'][0]}-{spec['seeds'][-1]}: "
              f"{int((tr['first_max'] > 0).sum())} of {len(spec['seeds'])} saw 15"
              + (" (checked against its run table)" if runs else ""), file=sys.stderr)
    return pd.concat(frames, ignore_index=True)
