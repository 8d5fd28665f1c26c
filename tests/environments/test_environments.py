"""Dynamics of the three tabular MDPs, their gymnasium views and the registry."""
import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import obe.environments  # noqa: F401  (registers obe/Chain-v0 and obe/Taxi-v0)
from obe.environments import TAXI_GRID, chain, frozen_lake, make_model, taxi


@pytest.mark.parametrize("env_id", ["obe/Chain-v0", "obe/Taxi-v0", "FrozenLake8x8-v1"])
def test_check_env_and_toy_text_P(env_id):
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    P = env.unwrapped.P
    for s in P:
        for a in P[s]:
            assert np.isclose(sum(p for p, *_ in P[s][a]), 1.0)


def test_chain_start_rewards_horizon():
    m = chain(50)
    assert m.n_states == 50 and m.n_actions == 2 and m.horizon == 59
    assert m.start[1] == 1.0  # s_2
    # deterministic moves, ends stay
    assert m.next_state[1, 0, 0] == 0 and m.next_state[1, 1, 0] == 2
    assert m.next_state[0, 0, 0] == 0 and m.next_state[49, 1, 0] == 49
    # reward on arrival: 1/1000 in s_1, 1 in s_N, 0 elsewhere
    assert m.reward[1, 0, 0] == pytest.approx(1e-3) and m.reward[0, 0, 0] == pytest.approx(1e-3)
    assert m.reward[48, 1, 0] == 1.0 and m.reward[49, 1, 0] == 1.0
    assert m.reward[10, 1, 0] == 0.0
    assert not m.terminal.any()
    env = gym.make("obe/Chain-v0")
    env.reset(seed=0)
    for t in range(58):
        *_, term, trunc, _ = env.step(1)
        assert not term and not trunc
    *_, term, trunc, _ = env.step(1)
    assert trunc and not term


def test_taxi_counts_and_layout():
    m = taxi()
    assert len(TAXI_GRID) == 6 and all(len(r) == 7 for r in TAXI_GRID)  # 6x7, not 8x8
    cells = m.info["cells"]
    assert len(cells) == 33 and m.n_states == 264 and m.n_actions == 4
    assert len(m.info["passengers"]) == 3
    # 8 goal states (one per passenger flag vector), all absorbing
    assert m.terminal.sum() == 8
    assert m.start[cells.index((0, 0))] == 1.0


def _s(m, rc, flags=(0, 0, 0)):
    cells = m.info["cells"]
    return cells.index(rc) + len(cells) * m.info["flags"].index(tuple(flags))


def _outcomes(m, s, a):
    return {(int(m.next_state[s, a, k]), float(m.reward[s, a, k])): float(m.prob[s, a, k])
            for k in range(m.next_state.shape[-1]) if m.prob[s, a, k] > 0}


def test_taxi_slips_walls_and_pickup():
    m = taxi()
    UP, DOWN, LEFT, RIGHT = range(4)
    # from S=(0,0) moving right hits the wall (0,1): stay w.p. 0.9; slips up (edge: stay) / down
    out = _outcomes(m, _s(m, (0, 0)), RIGHT)
    assert out[(_s(m, (0, 0)), 0.0)] == pytest.approx(0.95)
    assert out[(_s(m, (1, 0)), 0.0)] == pytest.approx(0.05)
    # stepping on F=(0,2) from (1,2) collects passenger 0 (flags (1,0,0))
    out = _outcomes(m, _s(m, (1, 2)), UP)
    assert out[(_s(m, (0, 2), (1, 0, 0)), 0.0)] == pytest.approx(0.9)


def test_taxi_goal_rewards_and_sideways_slip():
    """G=(0,6). Entering G by the intended move pays 0/1/3/15 for 0..3 passengers; a sideways
    slip into G ends the episode with reward 0 (the authors' generate_taxi semantics)."""
    m = taxi()
    UP, DOWN, LEFT, RIGHT = range(4)
    g_all = _s(m, (0, 6), (1, 1, 1))
    # intended: from (1,6) moving UP enters G
    for flags, rew in (((0, 0, 0), 0.0), ((1, 0, 0), 1.0), ((1, 1, 0), 3.0), ((1, 1, 1), 15.0)):
        out = _outcomes(m, _s(m, (1, 6), flags), UP)
        assert out[(_s(m, (0, 6), flags), rew)] == pytest.approx(0.9)
    # sideways slip: from (0,5) moving DOWN slips right into G w.p. 0.05, reward 0
    out = _outcomes(m, _s(m, (0, 5), (1, 1, 1)), DOWN)
    assert out[(g_all, 0.0)] == pytest.approx(0.05)
    assert all(r == 0.0 for (_, r) in out)
    # and the intended RIGHT from (0,5) pays 15
    assert _outcomes(m, _s(m, (0, 5), (1, 1, 1)), RIGHT)[(g_all, 15.0)] == pytest.approx(0.9)
    assert m.terminal[g_all] and m.max_reward == 15.0


def test_frozen_lake_arrays_match_gymnasium():
    m = frozen_lake()
    env = gym.make("FrozenLake8x8-v1")
    P = env.unwrapped.P
    assert m.horizon == 200 and m.n_states == 64
    for s in range(64):
        for a in range(4):
            want = {}
            for p, s2, r, _ in P[s][a]:
                want[(s2, r)] = want.get((s2, r), 0.0) + p
            got = {}
            for k in range(m.next_state.shape[-1]):
                key = (int(m.next_state[s, a, k]), float(m.reward[s, a, k]))
                got[key] = got.get(key, 0.0) + float(m.prob[s, a, k])
            got = {k: v for k, v in got.items() if v > 0}
            assert got.keys() == want.keys()
            for k in want:
                assert got[k] == pytest.approx(want[k])


def test_frozen_lake_sampling_matches_gymnasium():
    """Empirical next-state frequencies from the arrays match gymnasium's own env."""
    m = frozen_lake()
    env = gym.make("FrozenLake8x8-v1").unwrapped
    rng = np.random.default_rng(0)
    s, a, n = 9, 2, 20000
    cum = m.cum_prob[s, a]
    ks = np.minimum(np.searchsorted(cum, rng.random(n), side="right"), len(cum) - 1)
    ours = np.bincount(m.next_state[s, a, ks], minlength=64) / n
    env.reset(seed=1)
    theirs = np.zeros(64)
    for _ in range(n):
        env.s = s
        s2, *_ = env.step(a)
        theirs[s2] += 1 / n
    assert np.abs(ours - theirs).max() < 0.02


def test_make_model_rejects_unknown():
    with pytest.raises(ValueError, match="unknown tabular environment 'chian'"):
        make_model("chian")
