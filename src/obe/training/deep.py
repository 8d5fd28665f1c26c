"""One block of seeds of one deep (env, algo, hyper) -> the tidy run table.

``train_deep_block("taxi" | "acrobot", "dqn" | "bdqn" | "odqn", hyper, seeds)``
trains the whole block as one population (:mod:`obe.algorithms.deep`) and
returns the table of :mod:`obe.results` (``eval_return`` at step 0 and every
``eval_every`` steps, ``train_return`` per evaluation interval,
``steps_to_max_reward`` and ``max_reward_reached``), identical for a seed
whether it runs alone or in a block (on CPU at a fixed thread count).

Evaluation
----------
* Taxi: exact. The vote policy of every state comes from one forward pass
  over the 264 state images (ties in the vote split uniformly) and its
  expected undiscounted return over the model's horizon (200) from the start
  distribution is computed on the tabular model -- the same definition as the
  tabular learners' ``eval_return``.
* Acrobot: ``eval_episodes`` greedy (vote) episodes per seed, run in parallel
  to termination or the 500-step limit, from reset states drawn from the
  seed's ``eval`` stream; ties in the vote are broken uniformly at random
  (same stream). ``eval_return`` is their mean undiscounted return.

Maximum reward
--------------
``steps_to_max_reward`` counts training environment steps (1-based) until a
one-step reward >= the MDP's maximum reward is first observed: 15 on Taxi (3
passengers delivered); 0 on Acrobot, the reward gymnasium pays only on the
step that reaches the goal height, i.e. the first training episode that
terminates before the time limit. Censored at ``n_steps`` (then
``max_reward_reached`` = 0). The rows of both metrics carry ``step = n_steps``.
"""
from __future__ import annotations

import sys

import numba
import numpy as np
import pandas as pd
import torch

from obe.algorithms.deep import checkpoint as ckpt
from obe.algorithms.deep import (ALGOS, ConvHeads, DeepHyper, MLPEnsemble, OneHotHeads,
                                 UniformStream, finite_horizon_return, make_agent, seed_streams,
                                 taxi_images, vote_actions, vote_policy)
from obe.environments.acrobot import N_ACTIONS, OBS_DIM, BatchedAcrobot
from obe.training.guards import check_finite_agent
from obe.environments.tabular import TabularMDP, taxi
from obe.results import EVAL_RETURN, MAX_REACHED, STEPS_TO_MAX, TRAIN_RETURN, make_table
# the torch-free hyper check, re-exported: its public names stay here (issue 21)
from obe.training.deep_hyper import ENV_KEYS, ENVS, check_options, table_hyper, validate_hyper

__all__ = ["ENVS", "ACROBOT_MAX_REWARD", "ENV_KEYS", "validate_hyper", "check_options",
           "table_hyper", "BatchedTabular",
           "train_deep_block", "run_deep_block", "keep_freed_memory"]

#: Acrobot's maximum one-step reward: 0, paid on the step that reaches the goal.
ACROBOT_MAX_REWARD = 0.0
#: A reward counts as the maximum if within this of it (as the tabular learners).
MAX_REWARD_TOL = 1e-9


def keep_freed_memory() -> bool:
    """Ask glibc to keep freed memory instead of unmapping it (performance only).

    The population's activations are tens of MB; by default glibc serves such
    blocks with ``mmap`` and returns them on ``free``, so every training step
    page-faults them in again (measured here: ~2x on the forward pass). Raising
    ``M_MMAP_THRESHOLD`` and ``M_TRIM_THRESHOLD`` keeps them in the heap.
    Results are unaffected. Returns whether both settings were accepted.
    """
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6")
    except OSError:  # not glibc
        return False
    m_trim_threshold, m_mmap_threshold = -1, -3
    ok_mmap = libc.mallopt(m_mmap_threshold, 1 << 30) == 1
    ok_trim = libc.mallopt(m_trim_threshold, (1 << 31) - 1) == 1
    return ok_mmap and ok_trim


# =============================================================================== taxi env
class BatchedTabular:
    """P independent episodes of a TabularMDP, sampled from its arrays, with auto-reset.

    Each step uses 2 per-seed uniforms from ``noise``: [transition, reset].
    The successor slot is ``searchsorted(cum_prob[s, a], u, side='right')``,
    as :class:`obe.environments.gym_env.TabularEnv` samples it.
    """

    def __init__(self, model: TabularMDP, noise: UniformStream):
        if noise.width != 2:
            raise ValueError("BatchedTabular needs 2 uniforms per step")
        self.model, self.noise = model, noise
        self.cum = model.cum_prob  # (S, A, K)
        self.start_cum = np.cumsum(model.start)
        self.start_cum[-1] = 1.0
        P = len(noise.rngs)
        self._u = noise.next()
        self.state = np.searchsorted(self.start_cum, self._u[:, 1], side="right")  # (P,)
        self.elapsed = np.zeros(P, dtype=np.int64)

    @property
    def obs(self) -> np.ndarray:
        return self.state.copy()

    def step(self, action: np.ndarray):
        m, s, a = self.model, self.state, np.asarray(action)
        u = self.noise.next()  # (P, 2)
        k = (self.cum[s, a] <= u[:, :1]).sum(-1)  # (P,) side='right' searchsorted
        k = np.minimum(k, self.cum.shape[-1] - 1)
        s2 = m.next_state[s, a, k]
        r = m.reward[s, a, k]
        self.elapsed += 1
        terminated = m.terminal[s2]
        truncated = ~terminated & (self.elapsed >= m.horizon)
        done = terminated | truncated
        reset = np.searchsorted(self.start_cum, u[:, 1], side="right")
        self.state = np.where(done, reset, s2)
        self.elapsed[done] = 0
        return s2, r, terminated, truncated, self.state.copy()


# =============================================================================== evaluation
@torch.no_grad()
def _eval_taxi(agent, model: TabularMDP) -> np.ndarray:
    q = agent.net.forward_all(agent.params)[:, agent.eval_members]  # (P, M_eval, S, A)
    return finite_horizon_return(model, vote_policy(q).cpu().numpy())


@torch.no_grad()
def _eval_acrobot(agent, eval_rngs: list[np.random.Generator], n_episodes: int,
                  max_steps: int) -> np.ndarray:
    """Mean return of ``n_episodes`` vote-greedy episodes per seed, run in parallel."""
    P, E = len(eval_rngs), n_episodes
    ep_rngs = [g for rng in eval_rngs for g in rng.spawn(E)]
    ties = np.stack([rng.random((max_steps, E)) for rng in eval_rngs])  # (P, T, E)
    env = BatchedAcrobot(ep_rngs, max_steps)
    obs = env.obs  # (P*E, 6)
    ret = np.zeros(P * E)
    alive = np.ones(P * E, dtype=bool)
    for t in range(max_steps):
        q = agent.eval_q(torch.as_tensor(obs.reshape(P, E, OBS_DIM), device=agent.device))
        a = vote_actions(q, torch.as_tensor(ties[:, t], device=agent.device))  # (P, E)
        out = env.step(a.reshape(-1).cpu().numpy())
        ret += np.where(alive, out.reward, 0.0)
        alive &= ~(out.terminated | out.truncated)
        if not alive.any():
            break
        obs = out.obs
    return ret.reshape(P, E).mean(axis=1)


# =============================================================================== training
def train_deep_block(env_name: str, algo: str, hyper: dict, seeds: list[int],
                     progress: bool = False, *, threads: int = 1,
                     device: str = "cpu", model: dict | None = None,
                     kernels: bool = True, checkpoint=None,
                     checkpoint_every: int = 0) -> pd.DataFrame:
    """Train ``algo`` on ``env_name`` for every seed of ``seeds`` at once; return the tidy table.

    ``threads`` is passed to ``torch.set_num_threads`` and ``numba.set_num_threads``
    (the fused CPU kernels' ``prange`` over seeds; results are reproducible
    at a fixed thread count); ``device`` is ``"cpu"`` or a CUDA device. ``model``: Taxi's
    keyword arguments of :func:`obe.environments.tabular.taxi` (the config's
    ``tabular.envs.taxi.model``; ``None``: its defaults); Acrobot takes none. ``kernels``:
    the fused CPU kernels where the network has them (``False``: its torch path, the
    benchmarks' baseline; the two agree to float32 rounding, not bit for bit).
    ``checkpoint``: a path (:mod:`obe.algorithms.deep.checkpoint`): the job's complete state
    is saved there every ``checkpoint_every`` steps (0: never), and a checkpoint of this same
    job found there is resumed from (the result is byte-identical to an uninterrupted run);
    one of another job stops it. The caller removes it once the table is written.
    """
    return run_deep_block(env_name, algo, hyper, seeds, progress, threads=threads,
                          device=device, model=model, kernels=kernels, checkpoint=checkpoint,
                          checkpoint_every=checkpoint_every)[0]


def run_deep_block(env_name: str, algo: str, hyper: dict, seeds: list[int],
                   progress: bool = False, **kwargs):
    """:func:`train_deep_block`, also returning the trained agent (for tests and benchmarks).

    ``flush_denormals: true`` in ``hyper`` (issue 22) sets flush-to-zero and
    denormals-are-zero on this thread (``torch.set_flush_denormal``; the numba kernels run on
    it too) for the whole job, and clears them after: results change wherever a value would
    have been subnormal, so it is a run-spec setting (config/config.yaml).
    """
    ftz = bool(hyper.get("flush_denormals", False))  # validated (a bool) inside the job
    if ftz and not torch.set_flush_denormal(True):
        raise RuntimeError("flush_denormals: this CPU does not support flush-to-zero")
    try:
        return _run_deep_block(env_name, algo, hyper, seeds, progress, **kwargs)
    finally:
        if ftz:
            torch.set_flush_denormal(False)


def _check_block(env_name: str, algo: str, hyper: dict, seeds: list[int],
                 model: dict | None):
    """The block's arguments, validated: ``(hp, extra)`` of :func:`validate_hyper`."""
    if algo not in ALGOS:
        raise ValueError(f"unknown deep algorithm {algo!r}; known: {list(ALGOS)}")
    if not seeds:
        raise ValueError("train_deep_block: no seeds")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"train_deep_block: duplicate seeds in {seeds}")
    hp, extra = validate_hyper(env_name, hyper)
    if (algo == "dqn") != (hp.n_members == 1):
        raise ValueError(f"{algo} with n_members={hp.n_members}: dqn needs exactly 1 member, "
                         "bdqn/odqn more (set n_members per algorithm in the config)")
    check_options(algo, hp)
    if env_name == "acrobot" and model:
        raise ValueError(f"acrobot takes no model parameters, got {sorted(model)}")
    return hp, extra


def _build_taxi(algo: str, hp: DeepHyper, extra: dict, streams: list, model: dict | None,
                kernels: bool, dev: torch.device):
    """Taxi's network, environment, agent and evaluation: ``(agent, env, max_reward,
    evaluate, eval_rngs)`` (no evaluation stream: Taxi's evaluation is exact).

    ``evaluate(agent, eval_rngs)`` takes the agent and streams as arguments, not from this
    scope: a resumed job replaces both with the checkpoint's."""
    model = taxi(**(model or {}))
    if extra["network"] == "onehot":
        net = OneHotHeads(model.n_states, model.n_actions, hp.n_members, hp.hidden,
                          use_kernels=kernels)
    else:
        net = ConvHeads(taxi_images(model), model.n_actions, hp.n_members, hp.hidden,
                        extra["conv_channels"], extra["conv_stride"], dev,
                        engine=extra.get("conv_engine", "autograd"), qe_torso=hp.qe_torso)
    env = BatchedTabular(model, UniformStream([s["env"] for s in streams], 2))
    restart = None
    if hp.qe_terminal == "continuing":  # as the tabular reading (qe_restart_state)
        starts = np.flatnonzero(model.start > 0)
        if len(starts) != 1:
            raise ValueError(f"qe_terminal continuing needs one start state; taxi has "
                             f"{len(starts)}")
        restart = int(starts[0])
    agent = make_agent(algo, net, hp, streams, (), torch.int64, dev, restart_state=restart)
    def evaluate(agent, _eval_rngs):
        return _eval_taxi(agent, model)

    return agent, env, model.max_reward, evaluate, None


def _build_acrobot(algo: str, hp: DeepHyper, extra: dict, streams: list, kernels: bool,
                   dev: torch.device):
    """Acrobot's, as :func:`_build_taxi` (evaluation episodes from each seed's ``eval``
    stream, part of the job's state)."""
    net = MLPEnsemble(OBS_DIM, N_ACTIONS, hp.n_members, hp.hidden, use_kernels=kernels)
    env = BatchedAcrobot([s["env"] for s in streams], extra["max_episode_steps"])
    agent = make_agent(algo, net, hp, streams, (OBS_DIM,), torch.float32, dev)
    eval_rngs = [s["eval"] for s in streams]

    def evaluate(agent, eval_rngs):
        return _eval_acrobot(agent, eval_rngs, extra["eval_episodes"],
                             extra["max_episode_steps"])

    return agent, env, ACROBOT_MAX_REWARD, evaluate, eval_rngs


class _Rows:
    """The run table's columns so far (lists, part of a checkpoint's state); ``record`` adds
    one metric's row per seed at one step."""

    def __init__(self, seeds: list[int], cols: tuple | None = None):
        self.seeds = list(seeds)
        self.cols = cols if cols is not None else ([], [], [], [])  # seed, step, metric, value

    def record(self, metric: str, step: int, values: np.ndarray) -> None:
        seed_col, step_col, metric_col, value_col = self.cols
        seed_col.extend(self.seeds)
        step_col.extend([step] * len(self.seeds))
        metric_col.extend([metric] * len(self.seeds))
        value_col.extend(np.asarray(values, np.float64).tolist())

    def as_dict(self) -> dict:
        return dict(zip(("seed", "step", "metric", "value"), self.cols))


def _run_deep_block(env_name: str, algo: str, hyper: dict, seeds: list[int],
                    progress: bool = False, *, threads: int = 1, device: str = "cpu",
                    model: dict | None = None, kernels: bool = True, checkpoint=None,
                    checkpoint_every: int = 0):
    hp, extra = _check_block(env_name, algo, hyper, seeds, model)
    torch.set_num_threads(int(threads))
    numba.set_num_threads(min(int(threads), numba.config.NUMBA_NUM_THREADS))
    keep_freed_memory()
    dev = torch.device(device)
    streams = [seed_streams(s) for s in seeds]
    P = len(seeds)
    if env_name == "taxi":
        agent, env, max_reward, evaluate, eval_rngs = _build_taxi(algo, hp, extra, streams,
                                                                  model, kernels, dev)
    else:
        agent, env, max_reward, evaluate, eval_rngs = _build_acrobot(algo, hp, extra, streams,
                                                                     kernels, dev)

    rows = _Rows(seeds)
    # ---- issue 22: checkpoints (obe.algorithms.deep.checkpoint) of the whole mutable state
    key = ckpt.job_key({"env": env_name, "algo": algo, "hyper": hyper, "seeds": list(seeds),
                        "model": model, "device": str(device), "threads": int(threads),
                        "kernels": bool(kernels)}) if checkpoint else None
    restored = ckpt.load(checkpoint, key) if checkpoint else None
    start = 0
    if restored is not None:
        start, (agent, env, eval_rngs, obs, ep_return, ret_sum, ret_n, first_max,
                *cols) = restored
        rows = _Rows(seeds, tuple(cols))
        print(f"resumed from {checkpoint} at step {start}", file=sys.stderr)
    # ---- end issue 22

    if restored is None:
        values = evaluate(agent, eval_rngs)
        rows.record(EVAL_RETURN, 0, values)
        check_finite_agent(agent, 0, seeds, values)
        ep_return = np.zeros(P)  # (P,) return of the running training episode
        ret_sum, ret_n = np.zeros(P), np.zeros(P)  # finished episodes this eval interval
        first_max = np.full(P, -1, dtype=np.int64)  # step at which max_reward was first seen
        obs = env.obs
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=hp.n_steps, desc=f"{env_name}/{algo} x{P}", file=sys.stderr,
                   mininterval=2.0, initial=start)
    for t in range(start, hp.n_steps):
        action = agent.act(obs)
        next_obs, reward, terminated, truncated, obs_after = env.step(action)
        done = terminated | truncated
        agent.observe(obs, action, reward, next_obs, terminated, done)
        ep_return += reward
        hit = (first_max < 0) & (reward >= max_reward - MAX_REWARD_TOL)
        first_max[hit] = t + 1
        ret_sum += np.where(done, ep_return, 0.0)
        ret_n += done
        ep_return[done] = 0.0
        obs = obs_after
        if (t + 1) % hp.eval_every == 0:
            with np.errstate(invalid="ignore", divide="ignore"):
                rows.record(TRAIN_RETURN, t + 1, np.where(ret_n > 0, ret_sum / ret_n, np.nan))
            ret_sum[:], ret_n[:] = 0.0, 0.0
            values = evaluate(agent, eval_rngs)
            rows.record(EVAL_RETURN, t + 1, values)
            check_finite_agent(agent, t + 1, seeds, values)  # after each evaluation period
        if checkpoint and checkpoint_every and (t + 1) % checkpoint_every == 0 \
                and t + 1 < hp.n_steps:  # issue 22: the state after step t + 1
            ckpt.save(checkpoint, key, t + 1, (agent, env, eval_rngs, obs, ep_return, ret_sum,
                                               ret_n, first_max, *rows.cols))
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()

    reached = first_max > 0
    rows.record(STEPS_TO_MAX, hp.n_steps, np.where(reached, first_max, hp.n_steps))
    rows.record(MAX_REACHED, hp.n_steps, reached.astype(np.float64))
    config = {"env": env_name, "algo": algo, "hyper": table_hyper(hp), **extra}
    return make_table(env_name, algo, config, rows.as_dict()), agent
