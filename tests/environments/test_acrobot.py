"""The batched Acrobot against gymnasium's own Acrobot-v1, step for step."""
import gymnasium as gym
import numpy as np
import pytest

from obe.environments.acrobot import (MAX_EPISODE_STEPS, BatchedAcrobot, observe, step_state,
                                      terminal)

STATE_TOL = 1e-9


def _gym_envs(n):
    return [gym.make("Acrobot-v1").unwrapped for _ in range(n)]


def test_one_step_from_arbitrary_states_matches_gymnasium():
    """Identical states and actions -> identical next state, reward, termination, obs.

    States cover the whole space (wrapping, velocities beyond the bounds, near the goal)."""
    rng = np.random.default_rng(0)
    n = 400
    states = np.column_stack([rng.uniform(-np.pi, np.pi, n), rng.uniform(-np.pi, np.pi, n),
                              rng.uniform(-15, 15, n), rng.uniform(-32, 32, n)])
    actions = rng.integers(0, 3, n)
    ours = step_state(states, actions)
    env = _gym_envs(1)[0]
    env.reset(seed=0)
    for k in range(n):
        env.state = states[k].copy()
        obs, r, term, trunc, _ = env.step(int(actions[k]))
        np.testing.assert_allclose(ours[k], env.state, rtol=0, atol=STATE_TOL)
        assert bool(terminal(ours[k:k + 1])[0]) == term
        assert r == (0.0 if term else -1.0)
        np.testing.assert_array_equal(observe(ours[k:k + 1])[0], obs)


def test_batched_episodes_match_gymnasium_with_resets():
    """Seeded resets, random actions, 1200 steps (several resets per seed) step for step.

    Before each step gymnasium's state is set to ours (so chaos cannot amplify
    round-off); resets draw from the same seeded stream and must agree exactly.
    """
    seeds = [3, 17, 42]
    envs = _gym_envs(len(seeds))
    first = [env.reset(seed=s)[0] for env, s in zip(envs, seeds)]
    batch = BatchedAcrobot([np.random.default_rng(s) for s in seeds])
    np.testing.assert_array_equal(batch.obs, np.stack(first))
    act_rng = np.random.default_rng(1)
    elapsed = np.zeros(len(seeds), int)
    n_resets = 0
    for t in range(1200):
        a = act_rng.integers(0, 3, len(seeds))
        for k, env in enumerate(envs):
            env.state = batch.state[k].copy()
        out = batch.step(a)
        for k, env in enumerate(envs):
            obs, r, term, _, _ = env.step(int(a[k]))
            elapsed[k] += 1
            trunc = not term and elapsed[k] >= MAX_EPISODE_STEPS
            np.testing.assert_allclose(out.next_obs[k], obs, rtol=0, atol=1e-6)
            assert out.reward[k] == r and out.terminated[k] == term and out.truncated[k] == trunc
            if term or trunc:
                reset_obs, _ = env.reset()
                np.testing.assert_array_equal(out.obs[k], reset_obs)
                np.testing.assert_array_equal(batch.state[k], env.state.astype(np.float64))
                elapsed[k] = 0
                n_resets += 1
            else:
                np.testing.assert_allclose(batch.state[k], env.state, rtol=0, atol=STATE_TOL)
    assert n_resets >= len(seeds)  # random play truncates at 500 at least once per seed


def test_truncation_and_termination_flags():
    batch = BatchedAcrobot([np.random.default_rng(i) for i in range(4)], max_episode_steps=5)
    for t in range(5):
        out = batch.step(np.ones(4, int))
    assert out.truncated.all() and not out.terminated.any()
    assert (batch.elapsed == 0).all()
    # a state just below the goal height, swung upwards, terminates with reward 0
    batch.state[:] = [np.pi - 0.3, 0.0, 2.0, 0.0]
    out = batch.step(np.full(4, 2))
    assert out.terminated.all() and (out.reward == 0.0).all() and not out.truncated.any()


def test_each_seed_resets_from_its_own_stream():
    """Seed k's trajectory does not depend on the other seeds of the block."""
    def run(seeds, steps=700):
        b = BatchedAcrobot([np.random.default_rng(s) for s in seeds])
        acts = {s: np.random.default_rng(100 + s) for s in seeds}
        traj = []
        for _ in range(steps):
            out = b.step(np.array([acts[s].integers(0, 3) for s in seeds]))
            traj.append(out.obs.copy())
        return np.stack(traj)  # (T, P, 6)

    alone = run([5])
    block = run([1, 5, 9])
    np.testing.assert_array_equal(alone[:, 0], block[:, 1])


def test_invalid_actions_rejected():
    b = BatchedAcrobot([np.random.default_rng(0)])
    with pytest.raises(ValueError):
        b.step(np.array([3]))
