"""Deep Taxi diagnosis (issue 13, item 1): why ODQN's unbiased heads learn nothing on Taxi.

Prints one JSON object per line, ``"kind"`` says which:

* ``trace`` (``--parts trace``): per variant, seed and trace point (every ``--trace-every``
  steps) of a traced training run: the exact evaluation return of the vote policy (as
  ``train_deep_block`` evaluates deep Taxi), eta and the violation fraction rho of eqs. 14-15
  (mean, min and max over the target periods since the last trace point), |Q_E| and the
  unbiased heads' |Q~| (means over the reachable non-terminal states and all actions), Q_E's
  spread over actions, the heads' spread (std over the unbiased heads), how often adding
  Q_E changes a head's greedy action, Q_E on the goal-entering actions against the others,
  the share of optimistic episodes and of optimistic steps (chi), goal entries per 1000
  training steps in optimistic and in unbiased episodes, the largest reward seen so far and
  the share of rewarded transitions in the replay memory, the probability that the vote
  policy reaches the goal, how many actions it uses, and the torso's features (dead units,
  distinct feature vectors over the states);
* ``targets_check``: at the ``--record-at`` steps, a batch drawn from the replay memory (with
  a generator of its own, so the run is not perturbed): the agent's regression targets
  (its ``targets`` method on its target-network values) against a plain-numpy float64
  recomputation of eq. 13 (BDQN's L_B targets and Q_E's target), the eq.-14 violation count,
  and the target network's values against per-seed ``nn.Conv2d`` references
  (:class:`obe.algorithms.deep.ReferenceConvHeads`); also how far the online heads are from
  their targets on the batch;
* ``torso_share``: on the same batch, by autograd, the gradient of the shared conv torso from
  each member's loss term: Q_E's (member 0; for BDQN member 0 as the control) against the
  unbiased heads' sum, and against one unbiased head;
* ``periods``: per variant and seed, eta and rho at every target update (eq. 15 checked by
  hand: ``eta_check_max_rel_err``);
* ``summary``: per variant, the final and curve-mean evaluation returns over seeds;
* ``fit`` (``--parts fit``): the representation check. Each network (the Taxi conv torso +
  heads at every ``--widths``, a wider torso, and a one-hot input MLP per head as in the
  authors' lab code) is fitted by full-batch Adam regression to the tabular Q* (value
  iteration on the same Taxi model), over every reachable non-terminal state and action;
  reported: the fit error (and the worst state-action pair), the exact return of the fitted
  net's vote policy against the optimal return, and the first step at which it reached 90% /
  99% of it.

Variants of the traced runs (``--variants``): ``bdqn``, ``odqn`` (the artifact's code as is),
``odqn_qe_detached`` (Q_E's loss does not reach the shared torso: Q_E reads the torso's
features but its gradient stops there; the torso is trained by the unbiased heads only) and
``odqn_chi0`` (chi = 0: never the optimistic policy, so Q_E shares the torso but does not
act); opt-in: ``bdqn_onehot`` and ``odqn_onehot``, the learners on a one-hot state input
(:class:`OneHotHeads`: one hidden layer per head, no shared torso; a prototype of the lab
code's reading, not wired into the pipeline). Settings: ``config/config.yaml`` (deep
common + taxi), ``--hidden``, bootstrap on (the grid's choice) unless ``--no-bootstrap``.

Example (the numbers of docs/deep_taxi_diagnosis.md, ~15 min on one core):
``python benchmarks/deep_taxi_diagnosis.py --seeds 4 --steps 15000 --hidden 64 > diag.jsonl``
then ``python benchmarks/deep_taxi_diagnosis.py --summarize diag.jsonl`` (markdown tables).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import torch

from obe.algorithms.deep import (BDQN, ODQN, ConvHeads, MLPEnsemble, ReferenceConvHeads,
                                 UniformStream, finite_horizon_return, seed_streams,
                                 taxi_images, vote_policy)
from obe.algorithms.deep.targets import chosen_q, member_losses
from obe.workflow.specs import deep_hyper, deep_model
from obe.workflow.config import load_config
from obe.catalog import with_network
from obe.environments.tabular import TabularMDP, taxi
from obe.theory.operator import value_iteration
from obe.training.deep import BatchedTabular, validate_hyper

CONFIG = Path(__file__).resolve().parents[1] / "config" / "config.yaml"
CPU = torch.device("cpu")
VARIANTS = ("bdqn", "odqn", "odqn_qe_detached", "odqn_chi0")
#: Opt-in variants: the same learners on a one-hot state input (no shared torso).
ONEHOT_VARIANTS = ("bdqn_onehot", "odqn_onehot")


def emit(obj: dict) -> None:
    print(json.dumps(obj), flush=True)


def _r(x, nd=6):
    """Round floats (and lists of floats) for printing."""
    if isinstance(x, (list, tuple, np.ndarray)):
        return [_r(v, nd) for v in np.asarray(x).tolist()]
    x = float(x)
    return x if not math.isfinite(x) else round(x, nd)


# =============================================================================== the model
def reachable_states(model: TabularMDP) -> np.ndarray:
    """Bool (S,): reachable from the start distribution under some policy."""
    seen = model.start > 0
    frontier = np.flatnonzero(seen)
    while len(frontier):
        nxt = model.next_state[frontier][model.prob[frontier] > 0]
        new = np.unique(nxt[~seen[nxt]])
        seen[new] = True
        frontier = new
    return seen


def goal_pairs(model: TabularMDP) -> np.ndarray:
    """Bool (S, A): the intended move enters the goal (P(terminal s') >= 0.5)."""
    p_term = (model.prob * model.terminal[model.next_state]).sum(-1)
    return p_term >= 0.5


def reach_goal_probability(model: TabularMDP, policy: np.ndarray) -> np.ndarray:
    """P(the episode terminates within the horizon) under ``policy`` (P, S, A): (P,)."""
    pi = np.asarray(policy, np.float64)
    ns, pr = model.next_state, model.prob
    term = model.terminal.astype(np.float64)[ns]  # (S, A, K)
    v = np.zeros((pi.shape[0], model.n_states))
    for _ in range(model.horizon):
        q = (pr[None] * (term[None] + (1.0 - term[None]) * v[:, ns])).sum(-1)
        v = (pi * q).sum(-1)
    return v @ model.start


def greedy_from_q(q: np.ndarray) -> np.ndarray:
    """(S, A) -> uniform over the maximising actions (ties within 1e-9)."""
    best = q >= q.max(-1, keepdims=True) - 1e-9
    return best / best.sum(-1, keepdims=True)


# =============================================================================== one-hot network
class OneHotHeads:
    """Taxi on a one-hot state input (a prototype of the authors' lab-code reading): M heads,
    each Linear(S, H) + ReLU + Linear(H, A) on the one-hot state, no shared layer.

    The one-hot product is a column lookup: ``h = relu(W1[:, s] + b1)``. Same parameter
    layout as :class:`obe.algorithms.deep.MLPEnsemble` with D = S inputs (Glorot weights,
    zero biases, Q_E's output layer scaled), so the maths is MLPEnsemble's on one-hot rows.
    """

    def __init__(self, n_states: int, n_actions: int, n_members: int, hidden: int):
        self.S, self.A, self.M, self.H = n_states, n_actions, n_members, hidden
        self._mlp = MLPEnsemble(n_states, n_actions, n_members, hidden)

    def init_params(self, rngs, qe_scale, device):
        return self._mlp.init_params(rngs, qe_scale, device)

    def forward(self, params, states: torch.Tensor) -> torch.Tensor:
        """``states`` (P, N) int64 -> Q (P, M, N, A)."""
        P, N = states.shape
        l1 = params["l1"]  # (P, M, H, S+1)
        idx = states.view(P, 1, 1, N).expand(P, self.M, self.H, N)
        h = (torch.gather(l1, 3, idx) + l1[..., -1:]).relu()  # (P, M, H, N)
        q = torch.matmul(params["w2"], h) + params["b2"].unsqueeze(-1)  # (P, M, A, N)
        return q.transpose(2, 3)

    def forward_all(self, params) -> torch.Tensor:
        P = params["l1"].shape[0]
        return self.forward(params, torch.arange(self.S).expand(P, self.S).contiguous())


def reference_q(agent, params, states: torch.Tensor, images) -> np.ndarray:
    """Q (P, M, N, A) of ``params`` computed independently of the agent's network code:
    per-seed ``nn.Conv2d`` references (conv) or numpy on the one-hot rows (one-hot)."""
    out = []
    for k in range(agent.P):
        if isinstance(agent.net, OneHotHeads):
            l1, w2, b2 = (params[n][k].numpy().astype(np.float64) for n in ("l1", "w2", "b2"))
            x = np.eye(agent.net.S)[states[k].numpy()]  # (N, S)
            h = np.maximum(np.einsum("mhs,ns->mhn", l1[..., :-1], x) + l1[..., -1:], 0.0)
            out.append(np.einsum("mah,mhn->mna", w2, h) + b2[:, None, :])
        else:
            ref = ReferenceConvHeads(images, agent.net.A, agent.M, agent.net.H, agent.net.C,
                                     agent.net.stride).load_population(params, k)
            with torch.no_grad():
                out.append(ref(states[k]).numpy())
    return np.stack(out)


# =============================================================================== traced agents
class _Traced:
    """Records, per target period, eta and rho (ODQN), and per episode start the psi draw."""

    def _init_trace(self):
        self.period_log = []  # (rho (P,), eta_before (P,), eta_after (P,), n_constraints)
        self.ep_started = np.zeros(self.P)
        self.ep_optimistic = np.zeros(self.P)

    def start_episodes(self, u_member, u_psi):
        new = self.new_episode.copy()
        super().start_episodes(u_member, u_psi)
        if self.t >= self.hp.initial_replay:  # episodes that act with the networks
            self.ep_started += new
            self.ep_optimistic += new * self.psi.numpy()

    def end_period(self):
        if not self.has_qe:
            return super().end_period()
        rho = (self.violations / self.n_constraints).numpy().copy()
        eta_before, n = self.eta.numpy().copy(), self.n_constraints
        super().end_period()
        self.period_log.append((rho, eta_before, self.eta.numpy().copy(), n))


class TracedBDQN(_Traced, BDQN):
    def __init__(self, *a, **k):
        super().__init__(*a, **k)
        self._init_trace()


class TracedODQN(_Traced, ODQN):
    def __init__(self, *a, **k):
        super().__init__(*a, **k)
        self._init_trace()


class QEDetachedODQN(TracedODQN):
    """ODQN whose Q_E loss does not reach the shared torso (a diagnostic reading, not the paper's).

    Same targets, masks, behaviour and Adam; the only change: Q_E is computed from the torso
    with its conv weights detached, so the torso's gradient is the unbiased heads' only.
    """

    def train_step(self):
        batch = self.replay.sample(self.replay_noise.next())
        with torch.no_grad():
            y = self.targets(batch, self._target_q_next(batch))  # (P, M, B)
        q = self.q_values(self.params, batch.obs)  # (P, M, B, A)
        detached = dict(self.params, conv=self.params["conv"].detach())
        q_e = self.q_values(detached, batch.obs)[:, :1]
        q = torch.cat([q_e, q[:, 1:]], dim=1)
        loss = member_losses(chosen_q(q, batch.action), y, batch.mask).sum()
        self.opt.zero_grad()
        loss.backward()
        self.opt.step()
        self.n_updates += 1
        if self.n_updates % self.hp.target_update == 0:
            self.end_period()


def variant_setup(variant: str, hyper: dict) -> tuple[type, dict]:
    if variant == "bdqn_onehot":
        return TracedBDQN, hyper
    if variant == "odqn_onehot":
        return TracedODQN, hyper
    if variant == "bdqn":
        return TracedBDQN, hyper
    if variant == "odqn":
        return TracedODQN, hyper
    if variant == "odqn_qe_detached":
        return QEDetachedODQN, hyper
    if variant == "odqn_chi0":
        return TracedODQN, dict(hyper, chi=0.0)
    raise ValueError(f"unknown variant {variant!r}; known: {list(VARIANTS + ONEHOT_VARIANTS)}")


# =============================================================================== measurements
@torch.no_grad()
def torso_features(agent, states: np.ndarray) -> np.ndarray:
    """relu(conv(img(s))) of the online torso for ``states``: (P, N, F)."""
    net = agent.net
    P = agent.P
    L, K, Fd, J = net.L, net.K, net.F, net.J
    u = torch.bmm(net.basis_patches.expand(P, J * L, K + 1),
                  agent.params["conv"].transpose(1, 2)).view(P, J, Fd)
    coef = net.phi[torch.from_numpy(states)].expand(P, -1, -1)
    return torch.bmm(coef, u).relu_().numpy()


@torch.no_grad()
def trace_point(agent, model, reach, goal_sa):
    """Per-seed statistics of the online network (dict of (P,) arrays)."""
    q = agent.net.forward_all(agent.params).numpy()  # (P, M, S, A)
    q_eval = agent.net.forward_all(agent.params)[:, agent.eval_members]
    pi = vote_policy(q_eval).numpy()  # (P, S, A)
    out = {"eval_return": finite_horizon_return(model, pi),
           "p_reach_goal": reach_goal_probability(model, pi)}
    live = reach & ~model.terminal
    qr = q[:, :, live]  # (P, M, N, A)
    unb = qr[:, 1:] if agent.has_qe else qr
    out["q_tilde_abs_mean"] = np.abs(unb).mean(axis=(1, 2, 3))
    out["heads_spread"] = unb.std(axis=1).mean(axis=(1, 2))  # std over heads, mean over (s, a)
    mean_q = unb.mean(axis=1)  # (P, N, A)
    top2 = np.sort(mean_q, axis=-1)[..., -2:]
    out["q_tilde_action_gap"] = (top2[..., 1] - top2[..., 0]).mean(axis=1)
    acts = pi[:, live].argmax(-1)  # (P, N) (first top action)
    out["policy_n_actions_used"] = np.array([len(np.unique(a)) for a in acts], float)
    out["policy_max_action_share"] = np.array(
        [np.bincount(a, minlength=model.n_actions).max() / len(a) for a in acts])
    if agent.has_qe:
        qe = qr[:, 0]  # (P, N, A)
        out["qe_abs_mean"] = np.abs(qe).mean(axis=(1, 2))
        out["qe_max"] = qe.max(axis=(1, 2))
        out["qe_min"] = qe.min(axis=(1, 2))
        out["qe_action_range"] = (qe.max(-1) - qe.min(-1)).mean(axis=1)
        gs = goal_sa[live]  # (N, A)
        out["qe_goal_actions"] = qe[:, gs].mean(axis=1)
        out["qe_other_actions"] = qe[:, ~gs].mean(axis=1)
        greedy_i = unb.argmax(-1)  # (P, M-1, N)
        greedy_o = (unb + qe[:, None]).argmax(-1)
        out["qe_flips_greedy_action"] = (greedy_i != greedy_o).mean(axis=(1, 2))
    if not isinstance(agent.net, ConvHeads):
        return out
    feat = torso_features(agent, np.flatnonzero(live))  # (P, N, F)
    out["torso_dead_units"] = (feat.max(axis=1) <= 0).sum(axis=1).astype(float)
    out["torso_units"] = np.full(agent.P, feat.shape[2], float)
    out["torso_distinct_states"] = np.array(
        [len(np.unique(np.round(f, 5), axis=0)) for f in feat], float)
    out["torso_feature_norm"] = np.linalg.norm(feat, axis=2).mean(axis=1)
    return out


def _stable_lme(x: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """(1/eta) log mean_k exp(eta x_k) over axis 1 of (P, K, B), eta (P,), float64."""
    e = eta[:, None, None]
    m = x.max(axis=1, keepdims=True)
    return (m + np.log(np.exp(e * (x - m)).mean(axis=1, keepdims=True)) / e)[:, 0]


def hand_targets(q_next: np.ndarray, reward: np.ndarray, term: np.ndarray, gamma: float,
                 eta: np.ndarray | None, iota_max: float):
    """Eq. 13 in plain float64 numpy from the target networks' values ``q_next`` (P, M, B, A).

    Returns (y (P, M, B), violations (P,) or None): y[:, k] = r + gamma (1 - term) max_a q_k
    (L_B); with ``eta`` (ODQN) y[:, 0] = live * [(1/eta) log mean_{k>=1} exp(eta gamma max_a
    (q_k + q_0)) - gamma mean_{k>=1} max_a q_k], and the number of samples whose beliefs
    b_k ∝ exp(eta gamma max_a (q_k + q_0)) have KL(b || uniform) > iota_max (eq. 14).
    """
    q = q_next.astype(np.float64)
    live = 1.0 - term.astype(np.float64)  # (P, B)
    y = reward[:, None] + gamma * live[:, None] * q.max(-1)
    if eta is None:
        return y, None
    x_opt = gamma * (q[:, 1:] + q[:, :1]).max(-1)  # (P, K, B)
    x_unb = gamma * q[:, 1:].max(-1)
    y[:, 0] = live * (_stable_lme(x_opt, eta) - x_unb.mean(axis=1))
    z = eta[:, None, None] * (x_opt - x_opt.max(axis=1, keepdims=True))
    b = np.exp(z) / np.exp(z).sum(axis=1, keepdims=True)
    K = x_opt.shape[1]
    with np.errstate(divide="ignore", invalid="ignore"):
        kl = np.where(b > 0, b * (np.log(b) + np.log(K)), 0.0).sum(axis=1)  # (P, B)
    kl = live * kl
    return y, (kl > iota_max).sum(axis=1)


def check_targets(agent, images, rng) -> tuple[dict, object, torch.Tensor]:
    """The agent's targets on a fresh replay batch against :func:`hand_targets`."""
    hp = agent.hp
    batch = agent.replay.sample(rng.random((agent.P, hp.batch_size)))
    with torch.no_grad():
        q_next = agent._target_q_next(batch)  # (P, M, B, A): the agent's table lookup
        if agent.has_qe:
            v0, n0 = agent.violations.clone(), agent.n_constraints
        y = agent.targets(batch, q_next)
        if agent.has_qe:
            dv = (agent.violations - v0).numpy()
            agent.violations.copy_(v0)
            agent.n_constraints = n0
    # the target networks, evaluated independently (nn.Conv2d on the images / numpy, per seed)
    ref_q = reference_q(agent, agent.target, batch.next_obs, images)  # (P, M, B, A)
    eta = agent.eta.numpy().astype(np.float32).astype(np.float64) if agent.has_qe else None
    y_hand, viol = hand_targets(ref_q, batch.reward.numpy(), batch.terminated.numpy(),
                                hp.gamma, eta, hp.iota_max)
    y = y.numpy()
    scale = np.abs(y_hand).max(axis=(1, 2)) + 1e-12
    out = {"q_next_vs_reference_max_abs": np.abs(q_next.numpy() - ref_q).max(axis=(1, 2, 3)),
           "y_max_abs_err": np.abs(y - y_hand).max(axis=(1, 2)),
           "y_max_rel_err": np.abs(y - y_hand).max(axis=(1, 2)) / scale,
           "batch_terminal_share": batch.terminated.numpy().mean(axis=1),
           "batch_reward_share": (batch.reward.numpy() > 0).mean(axis=1)}
    with torch.no_grad():
        q_on = agent.q_values(agent.params, batch.obs)
        idx = batch.action.unsqueeze(1).unsqueeze(-1).expand(-1, agent.M, -1, 1)
        q_sa = torch.gather(q_on, 3, idx).squeeze(-1).numpy()  # (P, M, B)
    first_unb = 1 if agent.has_qe else 0
    out["unbiased_residual_abs"] = np.abs(y_hand - q_sa)[:, first_unb:].mean(axis=(1, 2))
    out["unbiased_target_abs"] = np.abs(y_hand)[:, first_unb:].mean(axis=(1, 2))
    if agent.has_qe:
        live = ~batch.terminated.numpy()
        out["qe_target_mean"] = y_hand[:, 0].mean(axis=1)
        out["qe_target_live_min"] = np.where(live, y_hand[:, 0], np.inf).min(axis=1)
        out["qe_target_live_max"] = np.where(live, y_hand[:, 0], -np.inf).max(axis=1)
        out["qe_target_terminal_mean"] = np.array(
            [y_hand[k, 0][~live[k]].mean() if (~live[k]).any() else np.nan
             for k in range(agent.P)])
        out["qe_residual_abs"] = np.abs(y_hand[:, 0] - q_sa[:, 0]).mean(axis=1)
        out["violations_agent"] = dv
        out["violations_hand"] = viol.astype(float)
    return out, batch, torch.from_numpy(y)


def torso_share(agent, batch, y: torch.Tensor) -> dict:
    """Autograd: the conv torso's gradient from each member's term of the training loss."""
    params = {k: v.detach().clone().requires_grad_(True) for k, v in agent.params.items()}
    q = agent.net.forward(params, batch.obs)  # the bmm/autograd path
    per_member = member_losses(chosen_q(q, batch.action), y, batch.mask)  # (P, M)
    grads = []
    for m in range(agent.M):
        (g,) = torch.autograd.grad(per_member[:, m].sum(), params["conv"], retain_graph=True)
        grads.append(g.reshape(agent.P, -1).numpy().astype(np.float64))
    g = np.stack(grads, axis=1)  # (P, M, n_conv)
    g0, g_rest = g[:, 0], g[:, 1:].sum(axis=1)
    total = g0 + g_rest
    n0, nr, nt = (np.linalg.norm(v, axis=-1) for v in (g0, g_rest, total))
    head_norms = np.linalg.norm(g[:, 1:], axis=-1)  # (P, M-1)
    cos = (g0 * g_rest).sum(-1) / (n0 * nr + 1e-30)
    # how much of the total step direction is member 0's: projection share
    proj0 = (g0 * total).sum(-1) / (nt ** 2 + 1e-30)
    return {"member0": "Q_E" if agent.has_qe else "head 0 (control)",
            "loss_member0": per_member[:, 0].detach().numpy(),
            "loss_others_mean": per_member[:, 1:].mean(1).detach().numpy(),
            "grad_norm_member0": n0, "grad_norm_others_sum": nr,
            "grad_norm_one_other_mean": head_norms.mean(axis=1),
            "ratio_member0_to_one_other": n0 / head_norms.mean(axis=1),
            "share_norm_member0": n0 / (n0 + nr), "projection_share_member0": proj0,
            "cos_member0_others": cos}


# =============================================================================== traced run
def traced_run(variant: str, hyper: dict, seeds: list[int], model_kw: dict,
               trace_every: int, record_at: list[int], out=emit, record_seed: int = 12345):
    """Train like :func:`obe.training.deep.run_deep_block` (same loop, same streams) with tracing.

    Returns (evaluation returns (n_evals, P) at step 0 and every eval_every, the agent)."""
    cls, hyper = variant_setup(variant, hyper)
    hyper = with_network(hyper, "onehot" if variant.endswith("_onehot") else "conv")
    hp, extra = validate_hyper("taxi", hyper)
    torch.set_num_threads(1)
    streams = [seed_streams(s) for s in seeds]
    P = len(seeds)
    model = taxi(**model_kw)
    images = taxi_images(model)
    if variant.endswith("_onehot"):
        net = OneHotHeads(model.n_states, model.n_actions, hp.n_members, hp.hidden)
    else:
        net = ConvHeads(images, model.n_actions, hp.n_members, hp.hidden,
                        extra["conv_channels"], extra["conv_stride"], CPU)
    env = BatchedTabular(model, UniformStream([s["env"] for s in streams], 2))
    agent = cls(net, hp, streams, (), torch.int64, CPU)
    reach, goal_sa = reachable_states(model), goal_pairs(model)
    rec_rng = np.random.default_rng(record_seed)

    def evaluate():
        with torch.no_grad():
            q = agent.net.forward_all(agent.params)[:, agent.eval_members]
        return finite_horizon_return(model, vote_policy(q).numpy())

    evals = [evaluate()]
    obs = env.obs
    steps_opt, steps_acted = np.zeros(P), 0
    last_period, last_ep, last_opt = 0, np.zeros(P), np.zeros(P)
    # since the last trace point: steps and goal entries in optimistic / unbiased episodes
    win = {k: np.zeros(P) for k in ("steps_opt", "steps_unb", "goal_opt", "goal_unb")}
    max_reward = np.zeros(P)
    t0 = time.perf_counter()
    for t in range(hp.n_steps):
        action = agent.act(obs)
        acting = agent.t >= hp.initial_replay
        psi = agent.psi.numpy().astype(np.float64)
        if acting:
            steps_opt += psi
            steps_acted += 1
        next_obs, reward, terminated, truncated, obs_after = env.step(action)
        done = terminated | truncated
        max_reward = np.maximum(max_reward, reward)
        if acting:
            win["steps_opt"] += psi
            win["steps_unb"] += 1.0 - psi
            win["goal_opt"] += terminated * psi
            win["goal_unb"] += terminated * (1.0 - psi)
        agent.observe(obs, action, reward, next_obs, terminated, done)
        obs = obs_after
        step = t + 1
        if step % hp.eval_every == 0:
            evals.append(evaluate())
        if step % trace_every == 0:
            stats = trace_point(agent, model, reach, goal_sa)
            new_periods = agent.period_log[last_period:]
            last_period = len(agent.period_log)
            ep = agent.ep_started - last_ep
            opt = agent.ep_optimistic - last_opt
            last_ep, last_opt = agent.ep_started.copy(), agent.ep_optimistic.copy()
            for k, seed in enumerate(seeds):
                line = {"kind": "trace", "variant": variant, "seed": seed, "step": step}
                line.update({name: _r(v[k]) for name, v in stats.items()})
                if agent.has_qe:
                    line["eta"] = _r(agent.eta[k].item())
                    if new_periods:
                        rho = np.array([p[0][k] for p in new_periods])
                        line.update(rho_mean=_r(rho.mean()), rho_min=_r(rho.min()),
                                    rho_max=_r(rho.max()))
                line["episodes_started"] = int(ep[k])
                for mode in ("opt", "unb"):  # goal entries per 1000 steps of each kind
                    n = win[f"steps_{mode}"][k]
                    line[f"goal_entries_per_1k_{mode}"] = (
                        _r(1000.0 * win[f"goal_{mode}"][k] / n, 3) if n else None)
                line["max_reward_seen"] = float(max_reward[k])
                size, D = agent.replay.size, agent.replay.D
                line["replay_rewarded_share"] = _r(
                    (agent.replay.data[k, :size, 2 * D + 1] > 0).float().mean().item())
                line["optimistic_episode_share"] = _r(opt[k] / ep[k]) if ep[k] else None
                line["optimistic_step_share"] = _r(steps_opt[k] / max(steps_acted, 1))
                out(line)
            for v in win.values():
                v[:] = 0.0
        if step in record_at:
            chk, batch, y = check_targets(agent, images, rec_rng)
            share = torso_share(agent, batch, y) if isinstance(net, ConvHeads) else None
            for k, seed in enumerate(seeds):
                out({"kind": "targets_check", "variant": variant, "seed": seed, "step": step,
                     **{n: _r(v[k], 9) for n, v in chk.items()}})
                if share is not None:
                    out({"kind": "torso_share", "variant": variant, "seed": seed, "step": step,
                         **{n: (v if isinstance(v, str) else _r(v[k]))
                            for n, v in share.items()}})
    if agent.has_qe and agent.period_log:
        rho = np.stack([p[0] for p in agent.period_log])  # (T, P)
        eb = np.stack([p[1] for p in agent.period_log])
        ea = np.stack([p[2] for p in agent.period_log])
        n_c = np.array([p[3] for p in agent.period_log])
        want = np.clip(eb / (0.5 + 10.0 * rho), hp.eta_min, hp.eta_max)
        rel = np.abs(ea - want) / want
        for k, seed in enumerate(seeds):
            out({"kind": "periods", "variant": variant, "seed": seed,
                 "n_periods": len(n_c), "constraints_per_period": sorted(set(n_c.tolist())),
                 "expected_constraints": hp.target_update * hp.batch_size,
                 "eta_check_max_rel_err": _r(rel[:, k].max(), 12),
                 "eta": _r(ea[:, k], 4), "rho": _r(rho[:, k], 4)})
    evals = np.stack(evals)
    out({"kind": "summary", "variant": variant, "seeds": seeds, "steps": hp.n_steps,
         "hidden": hp.hidden, "bootstrap": hp.bootstrap, "chi": hp.chi,
         "final_eval_mean": _r(evals[-1].mean()), "final_eval_per_seed": _r(evals[-1]),
         "curve_mean_eval": _r(evals.mean()),
         "best_eval_per_seed": _r(evals.max(axis=0)),
         "seeds_final_below_0.01": int((evals[-1] < 0.01).sum()),
         "wall_s": round(time.perf_counter() - t0, 1)})
    return evals, agent


# =============================================================================== representation
def fit_q_star(kind: str, model: TabularMDP, q_star: np.ndarray, M: int, H: int, channels: int,
               stride: int, n_fit_seeds: int, steps: int, lr: float, report_at: list[int],
               eval_every: int = 500, out=emit):
    """Full-batch Adam regression of every head to Q* on the reachable non-terminal states.

    ``kind``: ``conv`` (:class:`ConvHeads` on the state images, the artifact's Taxi network)
    or ``onehot`` (one hidden layer per head on the one-hot state, :class:`MLPEnsemble`).
    Every ``eval_every`` steps the exact return of the vote policy is computed; lines are
    printed at the ``report_at`` steps (with the first step whose return reached 90% and 99%
    of the optimal return)."""
    torch.manual_seed(0)
    reach = reachable_states(model) & ~model.terminal
    states = np.flatnonzero(reach)
    images = taxi_images(model)
    rngs = [np.random.default_rng(1000 + k) for k in range(n_fit_seeds)]
    P = n_fit_seeds
    if kind == "onehot":
        net = MLPEnsemble(model.n_states, model.n_actions, M, H)
        eye = torch.eye(model.n_states)
        x_fit, x_all = eye[states].expand(P, -1, -1), eye.expand(P, -1, -1)
        fwd = net.forward_bmm
    else:
        net = ConvHeads(images, model.n_actions, M, H, channels, stride, CPU)
        x_fit = torch.from_numpy(states).expand(P, -1).contiguous()
        x_all = torch.arange(model.n_states).expand(P, -1).contiguous()
        fwd = net.forward
    params = net.init_params(rngs, None, CPU)
    for p in params.values():
        p.requires_grad_(True)
    n_params = sum(p[0].numel() for p in params.values())
    target = torch.from_numpy(q_star[states].astype(np.float32))  # (N, A)
    opt = torch.optim.Adam(list(params.values()), lr=lr)
    opt_return = float(finite_horizon_return(model, greedy_from_q(q_star)[None])[0])
    opt_sets = q_star[states] >= q_star[states].max(-1, keepdims=True) - 1e-6  # (N, A)
    first = {0.9: np.full(P, -1), 0.99: np.full(P, -1)}
    t0 = time.perf_counter()
    for it in range(1, steps + 1):
        q = fwd(params, x_fit)  # (P, M, N, A)
        loss = ((q - target) ** 2).mean(dim=(2, 3)).sum()
        opt.zero_grad()
        loss.backward()
        opt.step()
        if it % eval_every and it not in report_at:
            continue
        with torch.no_grad():
            q_all = fwd(params, x_all)  # (P, M, S, A)
            pi = vote_policy(q_all).numpy()
            ret = finite_horizon_return(model, pi)
        for frac, f in first.items():
            f[(f < 0) & (ret >= frac * opt_return)] = it
        if it not in report_at:
            continue
        err = (q_all[:, :, states] - target).numpy()  # (P, M, N, A)
        agree = (opt_sets | (pi[:, states] == 0)).all(-1).mean(axis=1)  # (P,)
        worst = []
        for k in range(P):
            e = np.abs(err[k]).max(axis=0)  # (N, A) worst head
            i, a = np.unravel_index(e.argmax(), e.shape)
            s = states[i]
            n_cells = len(model.info["cells"])
            worst.append({"cell": list(model.info["cells"][s % n_cells]),
                          "collected": list(model.info["flags"][s // n_cells]),
                          "action": model.info["actions"][a], "q_star": _r(q_star[s, a], 3),
                          "fit": _r(q_all[k, :, s, a].mean().item(), 3)})
        out({"kind": "fit", "net": kind, "hidden": H, "members": M,
             "channels": channels if kind != "onehot" else None,
             "stride": stride if kind != "onehot" else None, "params_per_seed": n_params,
             "lr": lr, "step": it, "fit_states": len(states),
             "rmse": _r(np.sqrt((err ** 2).mean(axis=(1, 2, 3)))),
             "max_abs_err": _r(np.abs(err).max(axis=(1, 2, 3))),
             "vote_return": _r(ret), "optimal_return": _r(opt_return),
             "vote_optimal_action_share": _r(agree),
             "p_reach_goal": _r(reach_goal_probability(model, pi)), "worst_pair": worst,
             "first_step_return_ge_90pct": [int(v) for v in first[0.9]],
             "first_step_return_ge_99pct": [int(v) for v in first[0.99]],
             "eval_every": eval_every, "wall_s": round(time.perf_counter() - t0, 1)})


# =============================================================================== summary
def _fmt(v, nd=3):
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.{nd}f}" if abs(v) >= 10 ** -nd or v == 0 else f"{v:.1e}"
    return str(v)


def _mean(rows, key):
    vals = [r[key] for r in rows if r.get(key) is not None]
    return float(np.mean(vals)) if vals else None


def _span(rows, key, nd=3):
    vals = [r[key] for r in rows if r.get(key) is not None]
    if not vals:
        return "-"
    return f"{_fmt(float(np.mean(vals)), nd)} [{_fmt(min(vals), nd)}, {_fmt(max(vals), nd)}]"


def summarize(path: str) -> None:
    """Markdown tables (means over seeds, [min, max] where shown) of a JSON-lines output."""
    rows = [json.loads(line) for line in open(path) if line.strip()]
    kind = lambda k: [r for r in rows if r["kind"] == k]  # noqa: E731
    summ = kind("summary")
    if summ:
        print("| variant | final eval (mean) | per seed | best per seed | curve mean | "
              "seeds final < 0.01 |\n|---|---|---|---|---|---|")
        for s in summ:
            print(f"| {s['variant']} | {_fmt(s['final_eval_mean'])} | "
                  f"{', '.join(_fmt(v) for v in s['final_eval_per_seed'])} | "
                  f"{', '.join(_fmt(v) for v in s['best_eval_per_seed'])} | "
                  f"{_fmt(s['curve_mean_eval'])} | {s['seeds_final_below_0.01']}/"
                  f"{len(s['seeds'])} |")
        print()
    trace = kind("trace")
    cols = ["eval_return", "eta", "rho_mean", "qe_abs_mean", "q_tilde_abs_mean", "heads_spread",
            "q_tilde_action_gap", "qe_goal_actions", "qe_other_actions",
            "qe_flips_greedy_action", "optimistic_step_share", "goal_entries_per_1k_opt",
            "goal_entries_per_1k_unb", "replay_rewarded_share", "max_reward_seen",
            "torso_dead_units"]
    for variant in dict.fromkeys(r["variant"] for r in trace):
        tv = [r for r in trace if r["variant"] == variant]
        present = [c for c in cols if any(r.get(c) is not None for r in tv)]
        print(f"**{variant}** (mean over seeds)\n")
        print("| step | " + " | ".join(present) + " |\n" + "|---" * (len(present) + 1) + "|")
        steps = sorted({r["step"] for r in tv})
        every = max(steps[-1] // 5, 1)  # the first trace point and five more
        steps = [s for s in steps if s == steps[0] or s % every == 0]
        for step in steps:
            at = [r for r in tv if r["step"] == step]
            print(f"| {step} | " + " | ".join(_fmt(_mean(at, c)) for c in present) + " |")
        print()
    share = kind("torso_share")
    if share:
        print("| variant | step | member 0 | share of torso-gradient norm | "
              "ratio to one unbiased head | cos(member 0, others) |\n|---|---|---|---|---|---|")
        for variant in dict.fromkeys(r["variant"] for r in share):
            for step in sorted({r["step"] for r in share if r["variant"] == variant}):
                at = [r for r in share if r["variant"] == variant and r["step"] == step]
                print(f"| {variant} | {step} | {at[0]['member0']} | "
                      f"{_span(at, 'share_norm_member0')} | "
                      f"{_span(at, 'ratio_member0_to_one_other', 2)} | "
                      f"{_span(at, 'cos_member0_others', 2)} |")
        print()
    chk = kind("targets_check")
    if chk:
        bad_v = sum(1 for c in chk if c.get("violations_agent") != c.get("violations_hand"))
        per = kind("periods")
        print(f"targets checked on {len(chk)} (variant, seed, step) batches: max relative error "
              f"of the agent's targets vs numpy {max(c['y_max_rel_err'] for c in chk):.2e}, "
              f"max |target-table - nn.Conv2d/numpy reference| "
              f"{max(c['q_next_vs_reference_max_abs'] for c in chk):.2e}, violation counts "
              f"differing: {bad_v}; Q_E residual |y_E - Q_E(s,a)| mean "
              f"{_fmt(_mean(chk, 'qe_residual_abs'))} vs |y_E| {_fmt(_mean(chk, 'qe_target_mean'))}"
              f"; rewarded samples in the batches: "
              f"{_fmt(_mean(chk, 'batch_reward_share'), 4)}.")
        if per:
            n_c = sorted({c for r in per for c in r["constraints_per_period"]})
            print(f"eta (eq. 15) at {sum(r['n_periods'] for r in per)} target updates: max "
                  f"relative error {max(r['eta_check_max_rel_err'] for r in per):.1e}; "
                  f"constraints per period {n_c} (expected {per[0]['expected_constraints']}).")
        print()
    fits = kind("fit")
    if fits:
        print("| net | hidden | conv (channels, stride) | lr | steps | rmse | max abs err | "
              "vote return (optimal " + _fmt(fits[0]["optimal_return"], 1) + ") | first step >= "
              "90% | worst pair (first initialisation) |\n" + "|---" * 10 + "|")
        last = {}
        for f in fits:
            last[(f["net"], f["hidden"], f["channels"], f["stride"], f["lr"])] = f
        for (net, hid, ch, st, lr), f in last.items():
            w = f["worst_pair"][0]
            first = ", ".join(str(v) if v > 0 else "never" for v in f["first_step_return_ge_90pct"])
            print(f"| {net} | {hid} | {'-' if ch is None else f'{ch}, {st}'} | {lr:g} | "
                  f"{f['step']} | {', '.join(_fmt(v) for v in f['rmse'])} | "
                  f"{', '.join(_fmt(v, 2) for v in f['max_abs_err'])} | "
                  f"{', '.join(_fmt(v, 2) for v in f['vote_return'])} | {first}"
                  f" | {w['action']} at {tuple(w['cell'])}, collected {tuple(w['collected'])}: "
                  f"Q* {w['q_star']}, fit {w['fit']} |")


# =============================================================================== main
def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--parts", nargs="+", default=["trace", "fit"], choices=["trace", "fit"])
    p.add_argument("--variants", nargs="+", default=list(VARIANTS),
                   choices=VARIANTS + ONEHOT_VARIANTS)
    p.add_argument("--seeds", type=int, default=4, help="seeds 0..N-1 of the traced runs")
    p.add_argument("--steps", type=int, default=15000)
    p.add_argument("--hidden", type=int, default=64, help="head hidden units of the traced runs")
    p.add_argument("--no-bootstrap", action="store_true")
    p.add_argument("--trace-every", type=int, default=1000)
    p.add_argument("--eval-every", type=int, default=None, help="default: the config's")
    p.add_argument("--record-at", type=int, nargs="+", default=None,
                   help="steps at which a batch is checked (default: 2000, steps/2, steps)")
    p.add_argument("--widths", type=int, nargs="+", default=None,
                   help="fit: head hidden units (default: the grid's deep.grid.hidden.taxi)")
    p.add_argument("--fit-seeds", type=int, default=2)
    p.add_argument("--fit-steps", type=int, default=20000)
    p.add_argument("--fit-lrs", type=float, nargs="+", default=[1e-3, 1e-4],
                   help="Adam learning rates of the fits: every network at the first; the widest\n"
                        "conv and one-hot networks at the others (1e-4: the deep learners')")
    p.add_argument("--fit-members", type=int, default=1,
                   help="heads fitted (each to Q*; the policy is their vote)")
    p.add_argument("--wide-channels", type=int, default=16)
    p.add_argument("--wide-stride", type=int, default=1)
    p.add_argument("--summarize", metavar="JSONL", default=None,
                   help="print markdown tables of a saved output instead of running")
    args = p.parse_args()
    if args.summarize:
        return summarize(args.summarize)
    torch.set_num_threads(1)
    cfg = load_config(CONFIG)
    model_kw = deep_model(cfg, "taxi")
    if "trace" in args.parts:
        record_at = args.record_at or sorted({min(2000, args.steps), args.steps // 2, args.steps})
        for variant in args.variants:
            algo = variant.split("_")[0]
            h = dict(deep_hyper(cfg, "taxi", algo, args.steps), hidden=args.hidden,
                     bootstrap=not args.no_bootstrap)
            if args.eval_every:
                h["eval_every"] = args.eval_every
            traced_run(variant, h, list(range(args.seeds)), model_kw, args.trace_every,
                       record_at)
    if "fit" in args.parts:
        model = taxi(**model_kw)
        q_star, n_iter = value_iteration(model, tol=1e-10, max_iter=100000)
        env = cfg["deep"]["envs"]["taxi"]
        widths = args.widths or cfg["deep"]["grid"]["hidden"]["taxi"]
        steps = args.fit_steps
        report = sorted({s for s in (steps // 10, steps // 4, steps // 2, steps) if s > 0})
        emit({"kind": "q_star", "vi_iterations": n_iter,
              "v_star_start": _r(model.start @ q_star.max(-1)), "q_star_max": _r(q_star.max()),
              "optimal_return": _r(finite_horizon_return(model, greedy_from_q(q_star)[None])[0])})
        conv = (int(env["conv_channels"]), int(env["conv_stride"]))
        runs = []  # (kind, hidden, channels, stride, lr)
        lr0 = args.fit_lrs[0]
        for H in widths:
            runs += [("conv", H, *conv, lr0), ("onehot", H, 0, 0, lr0)]
        runs.append(("conv", max(widths), args.wide_channels, args.wide_stride, lr0))
        for lr in args.fit_lrs[1:]:  # the other rates: the widest network of each kind only
            runs += [("conv", max(widths), *conv, lr), ("onehot", max(widths), 0, 0, lr)]
        for kind, H, ch, st, lr in runs:
            fit_q_star(kind, model, q_star, args.fit_members, H, ch, st, args.fit_seeds, steps,
                       lr, report)


if __name__ == "__main__":
    sys.exit(main())
