"""Gymnasium's Acrobot-v1, batched over seeds in numpy float64.

The dynamics are transcribed from ``gymnasium/envs/classic_control/acrobot.py``
(gymnasium 1.4.0; Sutton & Barto's "book" equations, RK4 with one step of
``dt = 0.2``, angle wrapping, velocity bounds), with every arithmetic
expression in the same order, so a batched step equals gymnasium's scalar step
to round-off (the test asserts 1e-9 on the state from identical states and
actions). What the paper uses (section III: "For Acrobot ... we used the
implementation provided by OpenAI Gym"):

* reward -1 per step, **0 on the step that terminates** (gymnasium's
  ``reward = -1.0 if not terminated else 0.0``); so the maximum one-step reward
  of the MDP is 0 and it is observed exactly when the goal height is reached;
* termination when ``-cos(theta1) - cos(theta1 + theta2) > 1``;
* truncation after 500 steps (``max_episode_steps`` of the registered v1 spec);
* reset: the 4 state variables ~ U(-0.1, 0.1), drawn with
  ``rng.uniform(-0.1, 0.1, size=4)`` and rounded to float32 exactly as
  gymnasium does (its reset stores a float32 state; the first step promotes it
  to float64);
* observation: ``[cos t1, sin t1, cos t2, sin t2, dt1, dt2]`` as float32.

Each seed owns its ``np.random.Generator`` (only resets draw from it) and
resets on its own when its episode ends (auto-reset).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy import cos, pi, sin

__all__ = ["BatchedAcrobot", "AcrobotStep", "MAX_EPISODE_STEPS", "N_ACTIONS", "OBS_DIM"]

#: Registered time limit of gymnasium's Acrobot-v1.
MAX_EPISODE_STEPS = 500
N_ACTIONS = 3
OBS_DIM = 6

# gymnasium AcrobotEnv class constants (same names)
DT = 0.2
LINK_LENGTH_1 = 1.0
LINK_MASS_1 = 1.0
LINK_MASS_2 = 1.0
LINK_COM_POS_1 = 0.5
LINK_COM_POS_2 = 0.5
LINK_MOI = 1.0
MAX_VEL_1 = 4 * pi
MAX_VEL_2 = 9 * pi
AVAIL_TORQUE = np.array([-1.0, 0.0, +1])
RESET_LOW, RESET_HIGH = -0.1, 0.1


class AcrobotStep(NamedTuple):
    """Result of one batched step; all arrays have a leading ``(seeds,)`` axis."""

    next_obs: np.ndarray    # (P, 6) float32  observation reached by the action (before any reset)
    reward: np.ndarray      # (P,)   float64  -1, or 0 on the terminating step
    terminated: np.ndarray  # (P,)   bool     goal height reached
    truncated: np.ndarray   # (P,)   bool     500-step limit hit without termination
    obs: np.ndarray         # (P, 6) float32  observation to act on next (after auto-reset)


def _dsdt(s_augmented: np.ndarray) -> np.ndarray:
    """Book dynamics, vectorised: ``s_augmented`` (P, 5) -> derivatives (P, 5)."""
    m1 = LINK_MASS_1
    m2 = LINK_MASS_2
    l1 = LINK_LENGTH_1
    lc1 = LINK_COM_POS_1
    lc2 = LINK_COM_POS_2
    I1 = LINK_MOI
    I2 = LINK_MOI
    g = 9.8
    a = s_augmented[:, -1]
    theta1 = s_augmented[:, 0]
    theta2 = s_augmented[:, 1]
    dtheta1 = s_augmented[:, 2]
    dtheta2 = s_augmented[:, 3]
    d1 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * cos(theta2)) + I1 + I2
    d2 = m2 * (lc2**2 + l1 * lc2 * cos(theta2)) + I2
    phi2 = m2 * lc2 * g * cos(theta1 + theta2 - pi / 2.0)
    phi1 = (
        -m2 * l1 * lc2 * dtheta2**2 * sin(theta2)
        - 2 * m2 * l1 * lc2 * dtheta2 * dtheta1 * sin(theta2)
        + (m1 * lc1 + m2 * l1) * g * cos(theta1 - pi / 2)
        + phi2
    )
    ddtheta2 = (
        a + d2 / d1 * phi1 - m2 * l1 * lc2 * dtheta1**2 * sin(theta2) - phi2
    ) / (m2 * lc2**2 + I2 - d2**2 / d1)
    ddtheta1 = -(d2 * ddtheta2 + phi1) / d1
    return np.stack([dtheta1, dtheta2, ddtheta1, ddtheta2, np.zeros_like(a)], axis=1)


def _rk4(y0: np.ndarray) -> np.ndarray:
    """gymnasium's ``rk4(derivs, y0, [0, dt])`` for one step: (P, 5) -> (P, 4)."""
    dt = DT - 0
    dt2 = dt / 2.0
    k1 = _dsdt(y0)
    k2 = _dsdt(y0 + dt2 * k1)
    k3 = _dsdt(y0 + dt2 * k2)
    k4 = _dsdt(y0 + dt * k3)
    return (y0 + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4))[:, :4]


def _wrap(x: np.ndarray, m: float, M: float) -> np.ndarray:
    """gymnasium's ``wrap`` (repeated +-(M - m) until inside), elementwise."""
    x = x.copy()
    diff = M - m
    while (over := x > M).any():
        x[over] = x[over] - diff
    while (under := x < m).any():
        x[under] = x[under] + diff
    return x


def step_state(state: np.ndarray, action: np.ndarray) -> np.ndarray:
    """One Acrobot-v1 transition of the (P, 4) float64 state under (P,) int actions."""
    torque = AVAIL_TORQUE[action]  # (P,)
    ns = _rk4(np.concatenate([state, torque[:, None]], axis=1))
    ns[:, 0] = _wrap(ns[:, 0], -pi, pi)
    ns[:, 1] = _wrap(ns[:, 1], -pi, pi)
    ns[:, 2] = np.minimum(np.maximum(ns[:, 2], -MAX_VEL_1), MAX_VEL_1)
    ns[:, 3] = np.minimum(np.maximum(ns[:, 3], -MAX_VEL_2), MAX_VEL_2)
    return ns


def terminal(state: np.ndarray) -> np.ndarray:
    """(P,) bool: the free end is above the bar (gymnasium's ``_terminal``)."""
    return -cos(state[:, 0]) - cos(state[:, 1] + state[:, 0]) > 1.0


def observe(state: np.ndarray) -> np.ndarray:
    """(P, 4) state -> (P, 6) float32 observation (gymnasium's ``_get_ob``)."""
    s = state
    return np.stack([cos(s[:, 0]), sin(s[:, 0]), cos(s[:, 1]), sin(s[:, 1]), s[:, 2], s[:, 3]],
                    axis=1).astype(np.float32)


class BatchedAcrobot:
    """``len(rngs)`` independent Acrobot-v1 episodes stepped in lockstep, each with auto-reset.

    ``rngs[k]`` is seed k's generator; it is used only to draw seed k's reset
    states, so a seed's trajectory does not depend on which block it runs in.
    ``max_episode_steps`` is the truncation horizon (gymnasium: 500).
    """

    def __init__(self, rngs: list[np.random.Generator], max_episode_steps: int = MAX_EPISODE_STEPS):
        if max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be >= 1, got {max_episode_steps}")
        self.rngs = list(rngs)
        self.n = len(self.rngs)
        self.max_episode_steps = int(max_episode_steps)
        self.state = np.zeros((self.n, 4))  # (P, 4) float64
        self.elapsed = np.zeros(self.n, dtype=np.int64)  # (P,) steps in the current episode
        # gymnasium keeps a fresh reset state in float32 (its obs is float32 maths)
        self._fresh = np.zeros(self.n, dtype=bool)
        for k in range(self.n):
            self._reset_one(k)

    def _reset_one(self, k: int) -> None:
        # gymnasium: self.np_random.uniform(low, high, size=(4,)).astype(np.float32)
        self.state[k] = self.rngs[k].uniform(RESET_LOW, RESET_HIGH, size=(4,)).astype(np.float32)
        self.elapsed[k] = 0
        self._fresh[k] = True

    @property
    def obs(self) -> np.ndarray:
        """(P, 6) float32 current observations."""
        obs = observe(self.state)
        if self._fresh.any():
            obs[self._fresh] = observe(self.state[self._fresh].astype(np.float32))
        return obs

    def step(self, action: np.ndarray) -> AcrobotStep:
        """Advance every seed by one step; seeds whose episode ended are reset."""
        action = np.asarray(action)
        if action.shape != (self.n,) or action.min() < 0 or action.max() >= N_ACTIONS:
            raise ValueError(f"actions must be {self.n} integers in [0, {N_ACTIONS})")
        self.state = step_state(self.state, action)
        self._fresh[:] = False
        self.elapsed += 1
        terminated = terminal(self.state)
        reward = np.where(terminated, 0.0, -1.0)
        truncated = ~terminated & (self.elapsed >= self.max_episode_steps)
        next_obs = observe(self.state)
        for k in np.flatnonzero(terminated | truncated):
            self._reset_one(int(k))
        return AcrobotStep(next_obs, reward, terminated, truncated, self.obs)
