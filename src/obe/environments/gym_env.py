"""A gymnasium.Env view of a :class:`~obe.environments.tabular.TabularMDP`."""
from __future__ import annotations

import gymnasium as gym
import numpy as np

from .tabular import TabularMDP, chain, taxi


class TabularEnv(gym.Env):
    """Samples the arrays of a TabularMDP; ``P`` is the model in toy-text format.

    Episodes terminate on entering a terminal state and are truncated after
    ``model.horizon`` steps.
    """

    metadata = {"render_modes": []}

    def __init__(self, model: TabularMDP):
        self.model = model
        self.observation_space = gym.spaces.Discrete(model.n_states)
        self.action_space = gym.spaces.Discrete(model.n_actions)
        self.P = model.gym_P()
        self._cum = model.cum_prob
        self._s = None
        self._t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._s = int(self.np_random.choice(self.model.n_states, p=self.model.start))
        self._t = 0
        return self._s, {}

    def step(self, action):
        if self._s is None:
            raise RuntimeError("call reset() before step()")
        if not self.action_space.contains(action):
            raise ValueError(f"invalid action {action!r} for {self.model.name}")
        k = int(np.searchsorted(self._cum[self._s, action], self.np_random.random(), side="right"))
        k = min(k, self._cum.shape[-1] - 1)
        s2 = int(self.model.next_state[self._s, action, k])
        r = float(self.model.reward[self._s, action, k])
        self._s = s2
        self._t += 1
        terminated = bool(self.model.terminal[s2])
        truncated = not terminated and self._t >= self.model.horizon
        return s2, r, terminated, truncated, {}


class ChainEnv(TabularEnv):
    """``obe/Chain-v0``: the N-Chain (default N = 50, horizon N + 9)."""

    def __init__(self, n_states: int = 50, **kwargs):
        super().__init__(chain(n_states, **kwargs))


class TaxiEnv(TabularEnv):
    """``obe/Taxi-v0``: Dearden's maze with three passengers (264 states)."""

    def __init__(self, **kwargs):
        super().__init__(taxi(**kwargs))
