"""The population agents: the shared machinery (acting, replay, learning) and DQN, BDQN, ODQN."""
from __future__ import annotations

import numpy as np
import torch

from .hyper import DeepHyper
from .optim import PopulationAdam
from .replay import Batch, PopulationReplay
from .streams import UniformStream
from .targets import (bootstrap_target, chosen_q, eta_update, member_losses,
                      optimistic_qe_target)

__all__ = ["PopulationAgent", "DQN", "BDQN", "ODQN", "AGENTS", "make_agent"]


class PopulationAgent:
    """Common machinery of the three algorithms for a block of P seeds.

    ``net`` is an :class:`MLPEnsemble` or :class:`ConvHeads` with ``M`` members;
    observations are (P, D) float32 arrays (Acrobot) or (P,) state indices
    (Taxi). Subclasses define :meth:`targets` and :meth:`behaviour_action`.
    """

    name = "base"
    #: members used by evaluation's majority vote (slice over the member axis)
    eval_members = slice(None)
    #: ODQN: member 0 is Q_E (small output init, no bootstrap mask)
    has_qe = False

    def __init__(self, net, hyper: DeepHyper, streams: list[dict[str, np.random.Generator]],
                 obs_shape: tuple[int, ...], obs_dtype, device: torch.device,
                 restart_state: int | None = None):
        self.net, self.hp, self.device = net, hyper, device
        #: ODQN ``qe_terminal: continuing``: the state (the next episode's start) whose
        #: target-network values Q_E's target reads on entering an absorbing state
        self.restart_state = restart_state
        self.P = len(streams)
        self.M = net.M
        self.params = net.init_params([s["init"] for s in streams],
                                      hyper.qe_init_scale if self.has_qe else None, device)
        for p in self.params.values():
            p.requires_grad_(True)
        self.target = {k: v.detach().clone() for k, v in self.params.items()}
        self.target_table = None
        self._refresh_target_table()
        self.opt = PopulationAdam(list(self.params.values()), lr=hyper.lr, eps=hyper.adam_eps)
        self.replay = PopulationReplay(self.P, hyper.replay_capacity, int(np.prod(obs_shape)),
                                       obs_dtype, self.M, device)
        self.replay_noise = UniformStream([s["replay"] for s in streams], hyper.batch_size)
        self.mask_noise = UniformStream([s["mask"] for s in streams], self.M)
        # explore: [epsilon coin, random action, member draw, psi coin] each step
        self.explore_noise = UniformStream([s["explore"] for s in streams], 4)
        self.member = torch.zeros(self.P, dtype=torch.int64, device=device)  # (P,) followed member
        self.psi = torch.zeros(self.P, dtype=torch.float32, device=device)  # (P,) ODQN optimism
        self.new_episode = np.ones(self.P, dtype=bool)
        self.n_updates = 0
        self.t = 0

    # -------------------------------------------------------------- helpers
    def _obs_tensor(self, obs: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(obs, device=self.device)

    def q_values(self, params, obs: torch.Tensor) -> torch.Tensor:
        """(P, N, ...) observations -> (P, M, N, A)."""
        return self.net.forward(params, obs)

    def _target_q_next(self, batch: Batch) -> torch.Tensor:
        """Target-network Q at s' (P, M, B, A).

        With finitely many states (Taxi) the target network's Q of every state
        is tabulated at each target update (:meth:`_refresh_target_table`) and
        looked up; otherwise it is evaluated on the batch.
        """
        if self.target_table is None:
            return self.net.forward(self.target, batch.next_obs)
        P, B = batch.next_obs.shape
        S, MA = self.target_table.shape[1:]
        rows = batch.next_obs + self._table_offset  # row p*S + s' of the flat table
        q = self.target_table.view(P * S, MA).index_select(0, rows.view(-1))  # a row copy
        return q.view(P, B, self.M, -1).permute(0, 2, 1, 3)  # (P, M, B, A)

    @torch.no_grad()
    def _refresh_target_table(self) -> None:
        if hasattr(self.net, "forward_all"):
            q = self.net.forward_all(self.target)  # (P, M, S, A)
            self.target_table = (q.permute(0, 2, 1, 3).reshape(self.P, q.shape[2], -1)
                                 .contiguous())  # (P, S, M*A), rows looked up by index_select
            self._table_offset = (torch.arange(self.P, device=q.device) * q.shape[2]).unsqueeze(1)

    # -------------------------------------------------------------- acting
    def _redraw(self) -> torch.Tensor:
        """(P,) bool: the seeds whose followed member (and psi) is drawn now: those starting an
        episode (Algorithm 1), or every seed at every step with ``head_draw: step`` (the
        authors' lab code). The draws are the explore stream's u[:, 2], u[:, 3], which every
        step consumes anyway, so no other random number moves."""
        if self.hp.head_draw == "step":
            return torch.ones(self.P, dtype=torch.bool, device=self.device)
        return torch.from_numpy(self.new_episode).to(self.device)

    def start_episodes(self, u_member: np.ndarray, u_psi: np.ndarray) -> None:
        """Draw the followed member (and psi) for seeds starting an episode. BDQN: U{0..M-1}."""
        new = self._redraw()
        draw = torch.from_numpy(np.minimum((u_member * self.M).astype(np.int64), self.M - 1))
        self.member = torch.where(new, draw.to(self.device), self.member)

    def behaviour_action(self, q: torch.Tensor, u: np.ndarray) -> torch.Tensor:
        """Greedy action of each seed's followed member; ``q`` (P, M, A) -> (P,)."""
        rows = torch.arange(self.P, device=self.device)
        return q[rows, self.member].argmax(dim=-1)

    @torch.no_grad()
    def act(self, obs: np.ndarray) -> np.ndarray:
        """(P,) actions for the current observations; uniform-random while filling the replay."""
        u = self.explore_noise.next()  # (P, 4)
        self.start_episodes(u[:, 2], u[:, 3])
        self.new_episode[:] = False
        if self.t < self.hp.initial_replay:
            return np.minimum((u[:, 1] * self.net.A).astype(np.int64), self.net.A - 1)
        states = self._obs_tensor(obs).unsqueeze(1)
        if hasattr(self.net, "forward_members") and self.net.uses_kernels(self.params):
            # issue 22: only the heads the behaviour policy reads; the others stay 0, unread
            members = self.acting_members()  # (P, K)
            q_k = self.net.forward_members(self.params, states, members)[:, :, 0]  # (P, K, A)
            q = torch.zeros(self.P, self.M, q_k.shape[-1], dtype=q_k.dtype, device=q_k.device)
            q.scatter_(1, members.unsqueeze(2).expand_as(q_k), q_k)
        else:
            q = self.q_values(self.params, states)[:, :, 0].contiguous()  # (P, M, A)
        return self.behaviour_action(q, u).cpu().numpy()

    def acting_members(self) -> torch.Tensor:
        """(P, K) the members :meth:`behaviour_action` reads: the followed one."""
        return self.member.unsqueeze(1)

    # -------------------------------------------------------------- learning
    def observe(self, obs, action, reward, next_obs, terminated, episode_end) -> None:
        """Store one transition per seed (with fresh bootstrap masks) and learn one step."""
        u = self.mask_noise.next()  # (P, M)
        if self.hp.bootstrap:
            mask = (u < self.hp.mask_prob).astype(np.float32)
        else:
            mask = np.ones_like(u, dtype=np.float32)
        if self.has_qe:
            mask[:, 0] = 1.0  # Q_E sees every sample (eq. 13 has no mask)
        self.replay.add(obs, action, reward, next_obs, terminated, mask)
        self.new_episode |= np.asarray(episode_end, bool)
        self.t += 1
        if self.replay.size >= self.hp.initial_replay:
            self.train_step()

    def targets(self, batch: Batch, q_next: torch.Tensor) -> torch.Tensor:
        """Regression targets (P, M, B) for every member: L_B."""
        return bootstrap_target(batch.reward, q_next, batch.terminated, self.hp.gamma)

    def train_step(self) -> None:
        """One Adam step on the population loss sum_seeds sum_k mean_b m (y - Q_k(s, a))^2."""
        batch = self.replay.sample(self.replay_noise.next())
        with torch.no_grad():
            y = self.targets(batch, self._target_q_next(batch))  # (P, M, B)
        if hasattr(self.net, "loss_grad") and self.net.uses_kernels(self.params):
            grads = self.net.loss_grad(self.params, batch.obs, batch.action, y, batch.mask)
            for k, p in self.params.items():
                p.grad = grads[k]
        else:
            q_sa = chosen_q(self.q_values(self.params, batch.obs), batch.action)  # (P, M, B)
            loss = member_losses(q_sa, y, batch.mask).sum()  # sum over seeds, members
            self.opt.zero_grad()
            loss.backward()
        self.opt.step()
        self.n_updates += 1
        if self.n_updates % self.hp.target_update == 0:
            self.end_period()

    def end_period(self) -> None:
        """Every C updates: copy the online weights into the target network."""
        with torch.no_grad():
            for k, v in self.params.items():
                self.target[k].copy_(v)
        self._refresh_target_table()

    # -------------------------------------------------------------- evaluation
    @torch.no_grad()
    def eval_q(self, obs: torch.Tensor) -> torch.Tensor:
        """Q of the voting members: (P, N, ...) -> (P, M_eval, N, A)."""
        return self.q_values(self.params, obs)[:, self.eval_members].contiguous()


class BDQN(PopulationAgent):
    """Bootstrapped DQN (Osband et al. 2016): the base machinery as is."""

    name = "bdqn"


class DQN(PopulationAgent):
    """DQN: one member, epsilon-greedy with linear decay, target network."""

    name = "dqn"

    def __init__(self, net, hyper, *args, **kwargs):
        if net.M != 1:
            raise ValueError(f"dqn needs n_members = 1, got {net.M}")
        super().__init__(net, hyper, *args, **kwargs)

    def epsilon(self) -> float:
        """Linear from eps_start to eps_end over eps_decay_fraction * n_steps steps."""
        frac = min(1.0, self.t / (self.hp.eps_decay_fraction * self.hp.n_steps))
        return self.hp.eps_start + frac * (self.hp.eps_end - self.hp.eps_start)

    def behaviour_action(self, q, u):
        greedy = q[:, 0].argmax(dim=-1)  # (P,)
        rand = torch.from_numpy(np.minimum((u[:, 1] * self.net.A).astype(np.int64), self.net.A - 1))
        explore = torch.from_numpy(u[:, 0] < self.epsilon())
        return torch.where(explore.to(q.device), rand.to(q.device), greedy)


class ODQN(PopulationAgent):
    """Optimistic DQN (Algorithm 1): member 0 = Q_E, members 1..M-1 = BDQN members."""

    name = "odqn"
    eval_members = slice(1, None)
    has_qe = True

    def __init__(self, net, hyper, *args, **kwargs):
        if net.M < 3:
            raise ValueError(f"odqn needs n_members >= 3 (Q_E + at least 2 unbiased), got {net.M}")
        super().__init__(net, hyper, *args, **kwargs)
        self.eta = torch.full((self.P,), hyper.eta_init, dtype=torch.float64, device=self.device)
        self.violations = torch.zeros(self.P, dtype=torch.float64, device=self.device)  # V
        self.n_constraints = 0  # samples seen this period (the same for every seed)

    def start_episodes(self, u_member, u_psi):
        """i ~ U{2..M} (indices 1..M-1) and psi = 1 w.p. chi (Algorithm 1); with ``head_draw:
        step`` both at every step (our reading of moving Algorithm 1's per-episode draws)."""
        new = self._redraw()
        K = self.M - 1
        draw = 1 + torch.from_numpy(np.minimum((u_member * K).astype(np.int64), K - 1))
        self.member = torch.where(new, draw.to(self.device), self.member)
        psi = torch.from_numpy((u_psi < self.hp.chi).astype(np.float32)).to(self.device)
        self.psi = torch.where(new, psi, self.psi)

    def acting_members(self):
        """The followed member i and Q_E (member 0)."""
        return torch.stack([self.member, torch.zeros_like(self.member)], dim=1)

    def behaviour_action(self, q, u):
        """argmax_a Q_i(s, a) + psi Q_1(s, a)."""
        rows = torch.arange(self.P, device=self.device)
        return (q[rows, self.member] + self.psi.unsqueeze(1) * q[:, 0]).argmax(dim=-1)

    def targets(self, batch, q_next):
        y = bootstrap_target(batch.reward, q_next, batch.terminated, self.hp.gamma)  # (P, M, B)
        y_e, kl = optimistic_qe_target(q_next, batch.terminated, self.eta, self.hp.gamma,
                                       q_restart=self._target_q_restart())
        self.violations += (kl > self.hp.iota_max).sum(dim=1).to(torch.float64)  # eq. 14
        self.n_constraints += kl.shape[1]
        return torch.cat([y_e.unsqueeze(1), y[:, 1:]], dim=1)

    def _target_q_restart(self) -> torch.Tensor | None:
        """``qe_terminal: continuing``: the target network's Q at the restart state (the next
        episode's start), (P, M, 1, A), from the same target table as every s'; else None."""
        if self.hp.qe_terminal != "continuing":
            return None
        if self.target_table is None or self.restart_state is None:
            raise ValueError("qe_terminal continuing needs a tabulated target network and the "
                             "start state (Taxi)")
        row = self.target_table[:, self.restart_state]  # (P, M*A)
        return row.view(self.P, self.M, 1, -1)

    def end_period(self):
        """Target update, then eq. 15 with rho = V / (C * batch_size) of this period."""
        super().end_period()
        rho = self.violations / self.n_constraints
        self.eta = eta_update(self.eta, rho, self.hp.eta_min, self.hp.eta_max)
        self.violations.zero_()
        self.n_constraints = 0


AGENTS = {"dqn": DQN, "bdqn": BDQN, "odqn": ODQN}


def make_agent(algo: str, net, hyper: DeepHyper, streams, obs_shape, obs_dtype,
               device: torch.device, restart_state: int | None = None) -> PopulationAgent:
    if algo not in AGENTS:
        raise ValueError(f"unknown deep algorithm {algo!r}; known: {list(AGENTS)}")
    return AGENTS[algo](net, hyper, streams, obs_shape, obs_dtype, device,
                        restart_state=restart_state)
