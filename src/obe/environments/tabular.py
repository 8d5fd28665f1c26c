"""Finite MDPs defined once, as arrays.

Every tabular environment of the paper is a :class:`TabularMDP`: a sparse
transition model with at most ``K`` successors per state-action pair. The same
arrays drive the seed-batched learners (``obe.algorithms.tabular``), the exact
policy evaluation, the optimistic value iteration of the theory checks and the
:class:`TabularEnv` gymnasium wrapper, so there is no second copy of the
dynamics to drift.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from itertools import product

import numpy as np

__all__ = [
    "TabularMDP",
    "chain",
    "taxi",
    "frozen_lake",
    "toy_text",
    "TAXI_GRID",
    "make_model",
    "MODEL_BUILDERS",
]


@dataclass(frozen=True)
class TabularMDP:
    """A finite MDP with sparse transitions.

    Arrays (``S`` states, ``A`` actions, ``K`` successor slots):

    * ``next_state``  (S, A, K) int64  successor state of slot k
    * ``prob``        (S, A, K) float64 probability of slot k (rows sum to 1)
    * ``reward``      (S, A, K) float64 reward of the transition (s, a, slot k)
    * ``terminal``    (S,)      bool    entering this state ends the episode
    * ``start``       (S,)      float64 initial-state distribution mu_0

    ``horizon`` is the episode length after which an episode is *truncated*
    (not terminated: learners bootstrap through it). ``max_reward`` is the
    largest one-step reward of the MDP, used by the time-to-max-reward metric.
    """

    name: str
    next_state: np.ndarray
    prob: np.ndarray
    reward: np.ndarray
    terminal: np.ndarray
    start: np.ndarray
    horizon: int
    gamma: float
    max_reward: float
    info: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        S, A, K = self.next_state.shape
        if self.prob.shape != (S, A, K) or self.reward.shape != (S, A, K):
            raise ValueError(f"{self.name}: prob/reward must have shape {(S, A, K)}")
        if self.terminal.shape != (S,) or self.start.shape != (S,):
            raise ValueError(f"{self.name}: terminal/start must have shape {(S,)}")
        if not np.allclose(self.prob.sum(-1), 1.0):
            raise ValueError(f"{self.name}: transition probabilities do not sum to 1")
        if not np.isclose(self.start.sum(), 1.0):
            raise ValueError(f"{self.name}: start distribution does not sum to 1")
        if self.horizon < 1:
            raise ValueError(f"{self.name}: horizon must be >= 1, got {self.horizon}")
        if not 0.0 <= self.gamma < 1.0:
            raise ValueError(f"{self.name}: gamma must be in [0, 1), got {self.gamma}")
        for arr in (self.next_state, self.prob, self.reward, self.terminal, self.start):
            arr.setflags(write=False)

    @property
    def n_states(self) -> int:
        return self.next_state.shape[0]

    @property
    def n_actions(self) -> int:
        return self.next_state.shape[1]

    @property
    def cum_prob(self) -> np.ndarray:
        """(S, A, K) cumulative probabilities; the last slot is exactly 1."""
        c = np.cumsum(self.prob, axis=-1)
        c[..., -1] = 1.0
        return c

    def dense(self) -> tuple[np.ndarray, np.ndarray]:
        """Dense ``P[s, a, s']`` and expected reward ``R[s, a]``."""
        S, A, K = self.next_state.shape
        P = np.zeros((S, A, S))
        R = np.zeros((S, A))
        for k in range(K):
            np.add.at(P, (np.arange(S)[:, None], np.arange(A)[None, :], self.next_state[:, :, k]),
                      self.prob[:, :, k])
        R = (self.prob * self.reward).sum(-1)
        return P, R

    def gym_P(self) -> dict:
        """The model in gymnasium's toy-text format ``P[s][a] = [(p, s', r, terminated)]``."""
        S, A, K = self.next_state.shape
        out = {}
        for s in range(S):
            out[s] = {}
            for a in range(A):
                out[s][a] = [
                    (float(self.prob[s, a, k]), int(self.next_state[s, a, k]),
                     float(self.reward[s, a, k]), bool(self.terminal[self.next_state[s, a, k]]))
                    for k in range(K) if self.prob[s, a, k] > 0
                ]
        return out


def _from_lists(name, transitions, terminal, start, horizon, gamma, max_reward, info=None):
    """Build a TabularMDP from ``transitions[s][a] = [(p, s', r), ...]``."""
    S = len(transitions)
    A = len(transitions[0])
    K = max(len(transitions[s][a]) for s in range(S) for a in range(A))
    ns = np.zeros((S, A, K), dtype=np.int64)
    pr = np.zeros((S, A, K))
    rw = np.zeros((S, A, K))
    for s in range(S):
        for a in range(A):
            entries = transitions[s][a]
            for k, (p, s2, r) in enumerate(entries):
                ns[s, a, k], pr[s, a, k], rw[s, a, k] = s2, p, r
            # pad unused slots with a zero-probability copy of the last entry
            for k in range(len(entries), K):
                ns[s, a, k], rw[s, a, k] = entries[-1][1], entries[-1][2]
    return TabularMDP(name, ns, pr, rw, np.asarray(terminal, bool), np.asarray(start, float),
                      int(horizon), float(gamma), float(max_reward), info or {})


# --------------------------------------------------------------------------- chain
def chain(n_states: int = 50, horizon: int | None = None, gamma: float = 0.99,
          small_reward: float = 1e-3, large_reward: float = 1.0, start_state: int = 2) -> TabularMDP:
    """The N-Chain of Osband et al. (2016) as the paper describes it.

    States s_1..s_N are indices 0..N-1. Action 0 moves left (s_i -> s_{i-1}),
    action 1 moves right, deterministically; the ends stay in place. The agent
    starts in s_2. The reward is received on *arriving* in a state: 1/1000 in
    s_1 and 1 in s_N, 0 elsewhere (staying in s_1 or s_N by pushing against the
    end pays again, as in Osband et al.'s per-step state reward). Nothing is
    absorbing; episodes are truncated after ``horizon = N + 9`` steps.
    """
    if n_states < 3:
        raise ValueError(f"chain: n_states must be >= 3, got {n_states}")
    if not 1 <= start_state <= n_states:
        raise ValueError(f"chain: start_state must be in 1..{n_states}, got {start_state}")
    horizon = n_states + 9 if horizon is None else horizon

    def r_of(s2):
        return small_reward if s2 == 0 else (large_reward if s2 == n_states - 1 else 0.0)

    trans = []
    for s in range(n_states):
        left, right = max(s - 1, 0), min(s + 1, n_states - 1)
        trans.append([[(1.0, left, r_of(left))], [(1.0, right, r_of(right))]])
    start = np.zeros(n_states)
    start[start_state - 1] = 1.0
    return _from_lists(f"chain{n_states}", trans, np.zeros(n_states, bool), start, horizon, gamma,
                       max(small_reward, large_reward),
                       {"actions": ["left", "right"]})


# --------------------------------------------------------------------------- taxi
#: The Dearden et al. (1998) maze as in MushroomRL's taxi grid: S start, G goal,
#: F passenger, # wall. 6 rows x 7 columns (the paper calls it 8x8: erratum).
TAXI_GRID = ("S#F.#.G", ".#..#..", ".......", "##...##", "......F", "F.....#")

#: Action order and moves (row, col), as in MushroomRL's generate_taxi: up, down, left, right.
TAXI_MOVES = ((-1, 0), (1, 0), (0, -1), (0, 1))


def taxi(grid: tuple[str, ...] = TAXI_GRID, success_prob: float = 0.9,
         goal_rewards: tuple[float, ...] = (0.0, 1.0, 3.0, 15.0), horizon: int = 200,
         gamma: float = 0.99) -> TabularMDP:
    """Dearden's Taxi/Maze, transcribed from the semantics of MushroomRL's ``generate_taxi``.

    State index = cell + n_cells * flags, with cells the non-wall cells in
    row-major order and ``flags`` the index of the collected-passenger bit vector
    in lexicographic order (passengers in row-major order), i.e. 33 x 8 = 264.

    * The intended move succeeds w.p. ``success_prob``; otherwise the agent moves
      in one of the two perpendicular directions (``(1 - p) / 2`` each). Moving
      into a wall or off the grid leaves the cell unchanged.
    * Entering an uncollected F cell collects that passenger.
    * G is absorbing. The goal reward ``goal_rewards[#collected]`` is paid only
      when G is entered by the *intended* move; entering G by a sideways slip
      ends the episode with reward 0. This is exactly what the authors' code
      does (its reward table is indexed by the action whose intended move
      enters G); we keep it and test it.
    * States with the agent on an uncollected F are unreachable; they are
      given absorbing self-loops so the arrays stay rectangular.
    """
    n_rows, n_cols = len(grid), len(grid[0])
    if any(len(row) != n_cols for row in grid):
        raise ValueError("taxi: grid must be rectangular")
    cells = [(r, c) for r in range(n_rows) for c in range(n_cols) if grid[r][c] != "#"]
    passengers = [(r, c) for (r, c) in cells if grid[r][c] == "F"]
    if len(goal_rewards) != len(passengers) + 1:
        raise ValueError(f"taxi: need {len(passengers) + 1} goal rewards, got {len(goal_rewards)}")
    cell_idx = {rc: i for i, rc in enumerate(cells)}
    flag_list = list(product((0, 1), repeat=len(passengers)))
    flag_idx = {f: i for i, f in enumerate(flag_list)}
    n_cells = len(cells)
    S = n_cells * len(flag_list)

    def state(rc, flags):
        return cell_idx[rc] + n_cells * flag_idx[flags]

    def move(rc, d, flags):
        r2, c2 = rc[0] + d[0], rc[1] + d[1]
        if not (0 <= r2 < n_rows and 0 <= c2 < n_cols) or grid[r2][c2] == "#":
            return rc, flags
        if (r2, c2) in passengers:
            f = list(flags)
            f[passengers.index((r2, c2))] = 1
            flags = tuple(f)
        return (r2, c2), flags

    terminal = np.zeros(S, bool)
    trans = [None] * S
    for flags in flag_list:
        for rc in cells:
            s = state(rc, flags)
            unreachable = rc in passengers and not flags[passengers.index(rc)]
            if grid[rc[0]][rc[1]] == "G" or unreachable:
                terminal[s] = grid[rc[0]][rc[1]] == "G"
                trans[s] = [[(1.0, s, 0.0)] for _ in TAXI_MOVES]
                continue
            row = []
            for d in TAXI_MOVES:
                perp = (d[1], d[0]), (-d[1], -d[0])
                outcome = {}
                for dd, p in ((d, success_prob), (perp[0], (1 - success_prob) / 2),
                              (perp[1], (1 - success_prob) / 2)):
                    rc2, f2 = move(rc, dd, flags)
                    s2 = state(rc2, f2)
                    intended_into_goal = dd == d and grid[rc2[0]][rc2[1]] == "G"
                    r = goal_rewards[sum(flags)] if intended_into_goal else 0.0
                    key = (s2, r)
                    outcome[key] = outcome.get(key, 0.0) + p
                row.append([(p, s2, r) for (s2, r), p in outcome.items()])
            trans[s] = row
    start = np.zeros(S)
    starts = [state(rc, tuple(0 for _ in passengers)) for rc in cells if grid[rc[0]][rc[1]] == "S"]
    start[starts] = 1.0 / len(starts)
    info = {"grid": grid, "cells": cells, "passengers": passengers, "flags": flag_list,
            "actions": ["up", "down", "left", "right"]}
    return _from_lists("taxi", trans, terminal, start, horizon, gamma, max(goal_rewards), info)


# --------------------------------------------------------------------------- frozen lake
def _gym_table(env_id: str):
    """A gymnasium toy-text env's own tables: (transitions[s][a] = [(p, s', r)], terminal,
    start distribution, registered time limit or None, the unwrapped env). Nothing is retyped:
    successors, probabilities, rewards and termination come from ``env.unwrapped.P``; a state is
    terminal when gymnasium marks the transitions into it terminated."""
    import gymnasium as gym

    env = gym.make(env_id)
    u = env.unwrapped
    if not (hasattr(u, "P") and hasattr(u, "initial_state_distrib")):
        env.close()
        raise ValueError(f"{env_id}: not a toy-text env with a transition table "
                         "(env.unwrapped.P and initial_state_distrib)")
    P = u.P
    S = env.observation_space.n
    terminal = np.zeros(S, bool)
    for s in range(S):
        for a in P[s]:
            for (_, s2, _, term) in P[s][a]:
                terminal[s2] |= term
    trans = [[[(p, s2, r) for (p, s2, r, _) in P[s][a]] for a in sorted(P[s])] for s in range(S)]
    start = np.asarray(u.initial_state_distrib, float)
    horizon = env.spec.max_episode_steps
    env.close()
    return trans, terminal, start, horizon, u


def frozen_lake(env_id: str = "FrozenLake8x8-v1", gamma: float = 0.99) -> TabularMDP:
    """Gymnasium's own FrozenLake (8x8, slippery), read from its transition table (holes and
    the goal terminal); the horizon is the registered time limit (200)."""
    trans, terminal, start, horizon, u = _gym_table(env_id)
    desc = ["".join(c.decode() for c in row) for row in u.desc]
    return _from_lists("frozenlake", trans, terminal, start, horizon, gamma, 1.0,
                       {"desc": desc, "env_id": env_id,
                        "actions": ["left", "down", "right", "up"]})


def toy_text(name: str, gym_id: str, gamma: float = 0.99, horizon: int | None = None
             ) -> TabularMDP:
    """Any gymnasium toy-text environment that exposes its transition table (``P``), by config
    alone (``tabular.envs.<name>.model.gym_id``; issue 36 item 4). The horizon is the config's,
    else the registered time limit (an env without one needs the config's); the maximal
    reward ("saw the max reward") is the largest reward in the table."""
    trans, terminal, start, limit, _ = _gym_table(gym_id)
    if horizon is None and limit is None:
        raise ValueError(f"{gym_id} registers no time limit: set tabular/envs/{name}/model/"
                         "horizon")
    max_reward = max(r for row in trans for entries in row for (_, _, r) in entries)
    return _from_lists(name, trans, terminal, start, horizon or limit, gamma, max_reward,
                       {"env_id": gym_id})


MODEL_BUILDERS = {"chain": chain, "taxi": taxi, "frozenlake": frozen_lake}


def make_model(name: str, **kwargs) -> TabularMDP:
    """Build a tabular model by its config name (``chain``, ``taxi``, ``frozenlake``)."""
    if name not in MODEL_BUILDERS and "gym_id" in kwargs:
        return toy_text(name, **kwargs)
    if name not in MODEL_BUILDERS:
        raise ValueError(f"unknown tabular environment {name!r}; known: {sorted(MODEL_BUILDERS)}"
                         " or any name whose model names a toy-text gym_id")
    return MODEL_BUILDERS[name](**kwargs)
