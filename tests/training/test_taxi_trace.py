"""The Taxi mechanism trace (issue 23): the traced loop is the training loop, its counters
agree with each other and with the model, and the committed-run check bites."""
import dataclasses

import numpy as np
import pandas as pd
import pytest

from obe.algorithms.tabular import TabularHyper, evaluate_block, init_block, run_chunk
from obe.environments import taxi
from obe.analysis.taxi_mechanism import (FAILURES, failure_of, mechanism_table,
                                         section_markdown)
from obe.training.taxi_trace import check_against_runs, goal_pairs, per_seed, traced_run

BASE = dict(n_members=10, eta=10.0, init_mean=0.0, init_std=2.0, init_value=15.0,
            alpha_init=1.0, alpha_exponent=0.3, epsilon_init=1.0, epsilon_exponent=0.5,
            bootstrap_prob=1.0)


def hyper(algo, **kw):
    d = dict(BASE, **kw)
    if algo in ("ql", "oiql"):
        d["n_members"] = 1
    return TabularHyper(algo=algo, **d)


def test_goal_pairs_are_the_moves_into_the_goal():
    model = taxi()
    states, actions, cells, n_pass = goal_pairs(model)
    assert len(states) == 16 and set(cells) == {(0, 5), (1, 6)}
    assert {(c, a) for c, a in zip(cells, actions)} == {((0, 5), 3), ((1, 6), 0)}  # right, up
    goal_reward = {0: 0.0, 1: 1.0, 2: 3.0, 3: 15.0}
    for s, a in zip(states, actions):
        k = int(np.argmax(model.prob[s, a]))
        assert model.prob[s, a, k] == pytest.approx(0.9) and model.terminal[model.next_state[s, a, k]]
        assert model.reward[s, a, k] == goal_reward[int(n_pass[s])]
    assert np.bincount(n_pass[states]).tolist() == [2, 6, 6, 2]  # 1, 3, 3, 1 passenger sets x 2


@pytest.mark.parametrize("algo, kw", [("ql", {}), ("oql", {}),
                                      ("oql", dict(qe_terminal="continuing", head_draw="step")),
                                      ("oql", dict(qe_init=2.0))])
def test_traced_run_is_the_training_run(algo, kw):
    """Same final tables, counts and first-max steps as run_chunk, bit for bit."""
    model, seeds, steps = taxi(), [0, 1, 2, 9], 8000
    h = hyper(algo, **kw)
    tr = traced_run(h, model, seeds, steps, snapshot_every=4000)
    state, rngs = init_block(h, model, seeds)
    for _ in range(2):
        run_chunk(h, model, state, rngs, 4000, np.zeros(4), np.zeros(4, np.int64))
    got = tr["state"]
    for f in ("q", "q_e", "n_sa", "first_max", "s"):
        assert np.array_equal(getattr(got, f), getattr(state, f)), f
    assert np.array_equal(tr["final_return"], evaluate_block(state, model, h.eval_policy))
    assert [s for s, _ in tr["snapshots"]] == [4000, 8000]


def test_counters_are_consistent():
    model, seeds, steps = taxi(), list(range(8)), 40000
    tr = traced_run(hyper("ql"), model, seeds, steps)
    assert (tr["tries"] <= tr["visits"]).all()
    states, actions, _, n_pass = goal_pairs(model)
    three = n_pass[states] == 3
    assert ((tr["tries"][:, three].sum(1) > 0) == (tr["try3"] > 0)).all()
    assert ((tr["visits"][:, three].sum(1) > 0) == (tr["adj3"] > 0)).all()
    reached = tr["first_max"] > 0
    assert reached.any()
    # 15 is paid only by the goal move with three aboard, next to the goal, holding three
    for b in np.flatnonzero(reached):
        assert 0 < tr["hold3"][b] < tr["adj3"][b] <= tr["try3"][b] <= tr["first_max"][b]
        assert tr["entries"][b, :, 3].sum() >= 1
    assert tr["entries"].sum() > 0 and (tr["last_entry"] <= steps).all()


def _run_table(tr, seeds, steps, bump=None):
    rows = []
    for i, s in enumerate(seeds):
        stm = tr["first_max"][i] if tr["first_max"][i] > 0 else steps
        fin = tr["final_return"][i] + (1e-9 if bump == s else 0.0)  # 1e-9 >> the 1e-12 tolerance
        rows += [dict(seed=s, metric="steps_to_max_reward", step=steps, value=float(stm)),
                 dict(seed=s, metric="eval_return", step=steps, value=float(fin))]
    return pd.DataFrame(rows)


def test_check_against_runs_names_the_first_difference():
    model, seeds, steps = taxi(), [3, 4], 4000
    tr = traced_run(hyper("oql"), model, seeds, steps, snapshot_every=4000)
    check_against_runs(tr, _run_table(tr, seeds, steps), seeds, steps)
    with pytest.raises(ValueError, match="seed 4: .* not the committed run"):
        check_against_runs(tr, _run_table(tr, seeds, steps, bump=4), seeds, steps)


def test_failure_order_and_generated_section():
    row = lambda **kw: pd.Series(dict(dict(first_max=-1, first_hold3=-1, first_adj3=-1,  # noqa: E731
                                           first_try3=-1), **kw))
    assert failure_of(row(first_max=50)) is None
    assert failure_of(row()) == FAILURES[0]
    assert failure_of(row(first_hold3=5)) == FAILURES[1]
    assert failure_of(row(first_hold3=5, first_adj3=9)) == FAILURES[2]
    assert failure_of(row(first_hold3=5, first_adj3=9, first_try3=12)) == FAILURES[3]
    model, seeds, steps = taxi(), [0, 1, 2], 20000
    frames = [per_seed(lab, traced_run(hyper(a), model, seeds, steps), seeds, steps)
              for lab, a in (("QL", "ql"), ("OQL", "oql"))]
    table = mechanism_table(pd.concat(frames, ignore_index=True))
    counts = table[table.group.str.startswith("seeds that never saw 15")]
    for lab in ("QL", "OQL"):
        saw = float(table[table.quantity == "seeds that saw 15"][lab].iloc[0])
        assert saw + counts[counts.quantity.isin(FAILURES)][lab].sum() == len(seeds)
    text = section_markdown(table, steps)
    assert "Which actions the optimistic policy ever tries" in text and "- OQL:" in text
