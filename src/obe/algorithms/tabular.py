"""Tabular QL, OIQL, BQL and OQL, batched over seeds and ensemble members.

All four algorithms share one compiled kernel (numba) that advances a block of
seeds in lockstep over a chunk of steps. A variant differs from its base in one
named function: ``_act`` (behaviour), and ``_update_ql`` / ``_update_bql`` /
``_update_oql`` (the learning rule). Every seed owns its random stream: the
kernel only consumes uniforms pre-drawn from that seed's
``np.random.Generator``, a fixed number per step, so a seed's results do not
depend on which other seeds share its block. :func:`reference_run` is a plain
per-seed Python loop of the same algorithm that the tests compare against.

Shapes: ``B`` seeds, ``M`` members, ``S`` states, ``A`` actions, ``K``
successor slots of the model.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numba
import numpy as np

from ..environments.tabular import TabularMDP
from ..operators import check_eta

ALGORITHMS = ("ql", "oiql", "bql", "oql")
_CODE = {name: i for i, name in enumerate(ALGORITHMS)}
QL, OIQL, BQL, OQL = range(4)

# uniform slots consumed per step (every step consumes all of them, used or not)
U_START, U_HEAD, U_EPS, U_RAND, U_TRANS, U_TIE = range(6)
N_FIXED_SLOTS = 6


@dataclass(frozen=True)
class TabularHyper:
    """Hyper-parameters of one tabular algorithm (every field comes from config)."""

    algo: str
    n_members: int          # M; 1 for QL and OIQL
    eta: float              # OQL optimism (eq. 4); unused by the others
    init_mean: float        # Q ~ N(init_mean, init_std) for QL, BQL, OQL (Q~ only)
    init_std: float
    init_value: float       # OIQL's optimistic constant
    alpha_init: float       # alpha(s, a) = alpha_init * n(s, a) ** -alpha_exponent
    alpha_exponent: float
    epsilon_init: float     # QL: epsilon(s) = epsilon_init * n(s) ** -epsilon_exponent
    epsilon_exponent: float
    bootstrap_prob: float   # BQL: each head sees a transition w.p. this (1 = no mask)
    # Readings of choices the paper leaves open (config/config.yaml, `sensitivity:`):
    alpha_offset: float = 0.0       # alpha = alpha_init * (n + alpha_offset) ** -alpha_exponent
    alpha_counter: str = "visit"    # n counts visits of (s, a), or "member_update": one counter
    #                                 per cell shared by the members, stepped per member update
    head_draw: str = "episode"      # BQL/OQL behaviour head drawn per "episode" or per "step"
    oql_policy: str = "head"        # OQL behaviour: greedy on Q~_head + Q_E, or on "mean"_m Q~_m + Q_E
    eval_policy: str = "vote"       # evaluation: majority "vote" of the members, or greedy on "mean"
    # Readings added after the committed runs (:data:`OPTIONAL`: absent from a run spec at
    # their default, so every earlier spec, and so every committed table, is unchanged):
    qe_terminal: str = "absorbing"  # OQL: Q_E's target on entering an absorbing state is 0
    #                                 ("absorbing"), or "continuing": eq. 11 evaluated at the
    #                                 next episode's start state (Q~'s target stays r)
    qe_init: float = 0.0            # OQL: initial value of every Q_E cell (the paper: 0)

    def __post_init__(self):
        if self.algo not in ALGORITHMS:
            raise ValueError(f"unknown tabular algorithm {self.algo!r}; known: {list(ALGORITHMS)}")
        ensemble = self.algo in ("bql", "oql")
        if ensemble and self.n_members < 2:
            raise ValueError(f"{self.algo}: n_members (M) must be >= 2, got {self.n_members}")
        if not ensemble and self.n_members != 1:
            raise ValueError(f"{self.algo}: n_members must be 1, got {self.n_members}")
        check_eta(self.eta)
        if self.algo == "oql" and self.eta == 0:
            raise ValueError("oql: eta must be > 0 (eta = 0 removes the optimism)")
        if not (0 < self.alpha_init <= 1) or self.alpha_exponent < 0:
            raise ValueError(f"alpha schedule invalid: alpha_init={self.alpha_init}, "
                             f"alpha_exponent={self.alpha_exponent}")
        if not (0 <= self.epsilon_init <= 1) or self.epsilon_exponent < 0:
            raise ValueError(f"epsilon schedule invalid: epsilon_init={self.epsilon_init}, "
                             f"epsilon_exponent={self.epsilon_exponent}")
        if not (0 < self.bootstrap_prob <= 1):
            raise ValueError(f"bootstrap_prob must be in (0, 1], got {self.bootstrap_prob}")
        if self.init_std < 0:
            raise ValueError(f"init_std must be >= 0, got {self.init_std}")
        if self.alpha_offset < 0:
            raise ValueError(f"alpha_offset must be >= 0, got {self.alpha_offset}")
        if not math.isfinite(self.qe_init):
            raise ValueError(f"qe_init must be finite, got {self.qe_init}")
        for name, allowed in OPTIONS.items():
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name} must be one of {list(allowed)}, "
                                 f"got {getattr(self, name)!r}")

    @classmethod
    def from_relevant(cls, algo: str, **kw) -> "TabularHyper":
        """Build from only the fields ``algo`` reads (see :data:`RELEVANT`).

        The other fields are set to inert values that the algorithm never reads, so a run
        spec (and hence Snakemake's rerun decision) depends only on what matters to it.
        """
        if algo not in RELEVANT:
            raise ValueError(f"unknown tabular algorithm {algo!r}; known: {list(ALGORITHMS)}")
        extra = set(kw) - RELEVANT[algo]
        missing = RELEVANT[algo] - set(kw) - set(OPTIONAL)  # an optional key defaults
        if extra or missing:
            raise ValueError(f"{algo}: hyper-parameters must be exactly {sorted(RELEVANT[algo])}; "
                             f"unexpected {sorted(extra)}, missing {sorted(missing)}")
        return cls(algo=algo, **{**INERT, **kw})

    @property
    def code(self) -> int:
        return _CODE[self.algo]

    @property
    def n_slots(self) -> int:
        """Uniforms consumed per step; BQL with a mask needs one per head."""
        masked = self.algo == "bql" and self.bootstrap_prob < 1
        return N_FIXED_SLOTS + (self.n_members if masked else 0)

    def as_dict(self) -> dict:
        return asdict(self)


#: Allowed values of the string options (the first is the baseline reading).
OPTIONS = {
    "alpha_counter": ("visit", "member_update"),
    "head_draw": ("episode", "step"),
    "oql_policy": ("head", "mean"),
    "eval_policy": ("vote", "mean"),
    "qe_terminal": ("absorbing", "continuing"),
}
#: Options added after the committed runs, with their baseline values. A run spec carries one
#: only when it differs from this value (``obe.config.tabular_spec``), so adding an option
#: changes no earlier spec; a spec without it runs the baseline value.
OPTIONAL = {"qe_terminal": "absorbing", "qe_init": 0.0}

_ALPHA = {"alpha_init", "alpha_exponent", "alpha_offset"}
_ENSEMBLE = {"alpha_counter", "head_draw", "eval_policy"}
#: The hyper-parameters each algorithm reads.
RELEVANT = {
    "ql": {"init_mean", "init_std", "epsilon_init", "epsilon_exponent"} | _ALPHA,
    "oiql": {"init_value"} | _ALPHA,
    "bql": {"n_members", "init_mean", "init_std", "bootstrap_prob"} | _ALPHA | _ENSEMBLE,
    "oql": ({"n_members", "eta", "init_mean", "init_std", "oql_policy"} | _ALPHA | _ENSEMBLE
            | set(OPTIONAL)),
}
#: Values of the fields an algorithm never reads (see TabularHyper.from_relevant).
INERT = dict(n_members=1, eta=0.0, init_mean=0.0, init_std=0.0, init_value=0.0, alpha_init=1.0,
             alpha_exponent=0.0, epsilon_init=0.0, epsilon_exponent=0.0, bootstrap_prob=1.0,
             alpha_offset=0.0, alpha_counter="visit", head_draw="episode", oql_policy="head",
             eval_policy="vote", **OPTIONAL)


# --------------------------------------------------------------------------- state
@dataclass
class BlockState:
    """Everything that evolves during training, for a block of seeds."""

    q: np.ndarray           # (B, M, S, A) Q (QL/OIQL/BQL) or Q~ (OQL)
    q_e: np.ndarray         # (B, S, A) OQL's exploration table Q_E (zeros otherwise)
    n_sa: np.ndarray        # (B, S, A) visit counts (learning rate; Q_E's under member_update)
    n_upd: np.ndarray       # (B, S, A) member updates of the cell (alpha_counter member_update)
    n_s: np.ndarray         # (B, S) state visit counts (QL's epsilon)
    s: np.ndarray           # (B,) current state
    head: np.ndarray        # (B,) head followed in this episode
    t_ep: np.ndarray        # (B,) steps into the current episode
    ep_return: np.ndarray   # (B,) undiscounted return so far in the episode
    need_reset: np.ndarray  # (B,) bool, episode must (re)start before the next step
    first_max: np.ndarray   # (B,) step at which the max reward was first seen, -1 if not yet
    step: int = 0           # steps done by every seed of the block


def seed_streams(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """(init stream, step stream) of one seed, spawned from ``SeedSequence(seed)``."""
    init_ss, step_ss = np.random.SeedSequence(int(seed)).spawn(2)
    return np.random.Generator(np.random.PCG64(init_ss)), np.random.Generator(np.random.PCG64(step_ss))


def init_tables(hyper: TabularHyper, model: TabularMDP, init_rng: np.random.Generator):
    """Initial (Q, Q_E) of one seed: N(mean, std) draws, OIQL's constant, Q_E = qe_init (0 in
    the paper; zeros for the other algorithms, which never read it)."""
    M, S, A = hyper.n_members, model.n_states, model.n_actions
    if hyper.algo == "oiql":
        q = np.full((M, S, A), hyper.init_value)
    else:
        q = init_rng.normal(hyper.init_mean, hyper.init_std, size=(M, S, A))
    q_e = np.full((S, A), float(hyper.qe_init)) if hyper.algo == "oql" else np.zeros((S, A))
    return q, q_e


def qe_restart_state(hyper: TabularHyper, model: TabularMDP) -> int:
    """The state whose values Q_E's target reads on entering an absorbing state: -1 (none: the
    target is 0) unless ``qe_terminal`` is "continuing", then the start state, which must be
    unique (every tabular env of the paper has one start state)."""
    if hyper.algo != "oql" or hyper.qe_terminal == "absorbing":
        return -1
    starts = np.flatnonzero(model.start > 0)
    if len(starts) != 1:
        raise ValueError(f"qe_terminal continuing needs one start state; {model.name} has "
                         f"{len(starts)}")
    return int(starts[0])


def init_block(hyper: TabularHyper, model: TabularMDP, seeds) -> tuple[BlockState, list]:
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("empty seed list")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"duplicate seeds in {seeds}")
    qs, qes, step_rngs = [], [], []
    for seed in seeds:
        init_rng, step_rng = seed_streams(seed)
        q, q_e = init_tables(hyper, model, init_rng)
        qs.append(q)
        qes.append(q_e)
        step_rngs.append(step_rng)
    B, S, A = len(seeds), model.n_states, model.n_actions
    state = BlockState(
        q=np.ascontiguousarray(np.stack(qs)), q_e=np.ascontiguousarray(np.stack(qes)),
        n_sa=np.zeros((B, S, A), np.int64), n_upd=np.zeros((B, S, A), np.int64),
        n_s=np.zeros((B, S), np.int64),
        s=np.zeros(B, np.int64), head=np.zeros(B, np.int64), t_ep=np.zeros(B, np.int64),
        ep_return=np.zeros(B), need_reset=np.ones(B, np.bool_), first_max=np.full(B, -1, np.int64))
    return state, step_rngs


# --------------------------------------------------------------------------- kernel pieces
@numba.njit(cache=True)
def _argmax_tie(row, u):
    """Argmax of ``row``; ties broken uniformly with the single uniform ``u``."""
    best = row[0]
    for j in range(1, row.shape[0]):
        if row[j] > best:
            best = row[j]
    count = 0
    for j in range(row.shape[0]):
        if row[j] == best:
            count += 1
    pick = min(int(u * count), count - 1)
    for j in range(row.shape[0]):
        if row[j] == best:
            if pick == 0:
                return j
            pick -= 1
    return 0  # unreachable


@numba.njit(cache=True)
def _act(code, q, q_e, n_s, s, head, u, eps_init, eps_exp, oql_mean, scratch):
    """Behaviour policy. QL: epsilon-greedy; OIQL: greedy; BQL: greedy on the current
    head; OQL: greedy on Q~_head + Q_E (the optimistic policy pi_o of Sec. II-A d) or, with
    ``oql_mean``, on mean_m Q~_m + Q_E (pi_o with an unindexed Q~)."""
    M, A = q.shape[0], q.shape[2]
    if code == QL:
        n_s[s] += 1
        eps = eps_init * n_s[s] ** (-eps_exp)
        if u[U_EPS] < eps:
            return min(int(u[U_RAND] * A), A - 1)
        return _argmax_tie(q[0, s], u[U_TIE])
    if code == OIQL:
        return _argmax_tie(q[0, s], u[U_TIE])
    if code == BQL:
        return _argmax_tie(q[head, s], u[U_TIE])
    for a in range(A):  # OQL
        if oql_mean:
            acc = 0.0
            for m in range(M):
                acc += q[m, s, a]
            scratch[a] = acc / M + q_e[s, a]
        else:
            scratch[a] = q[head, s, a] + q_e[s, a]
    return _argmax_tie(scratch[:A], u[U_TIE])


@numba.njit(cache=True)
def _learning_rates(code, n_sa, n_upd, s, a, u, boot_p, alpha_init, alpha_exp, alpha_offset,
                    per_member, rates):
    """Count this visit of (s, a) and fill ``rates[:M]`` (members) and ``rates[M]`` (Q_E).

    Baseline (``per_member`` false): every member and Q_E get alpha_init (n + offset)^-exp at
    the n-th visit. ``per_member`` (the authors' lab-code counter): one counter per cell shared
    by the members, stepped once per member update in member order, so member m of the n-th
    OQL visit gets alpha_init (M (n - 1) + m + offset)^-exp; BQL steps it only for the heads
    whose mask is on. Q_E keeps the per-visit schedule (a table of its own)."""
    M = rates.shape[0] - 1
    n_sa[s, a] += 1
    alpha = alpha_init * (n_sa[s, a] + alpha_offset) ** (-alpha_exp)
    rates[M] = alpha
    for m in range(M):
        if code == BQL and boot_p < 1.0 and u[N_FIXED_SLOTS + m] >= boot_p:
            rates[m] = 0.0  # head masked out: not updated, counter not stepped
        elif per_member:
            n_upd[s, a] += 1
            rates[m] = alpha_init * (n_upd[s, a] + alpha_offset) ** (-alpha_exp)
        else:
            rates[m] = alpha


@numba.njit(cache=True)
def _update_ql(q, s, a, r, s2, done, alpha, gamma):
    """Q-learning: Q(s,a) += alpha (r + gamma max_a' Q(s',a') - Q(s,a))."""
    v = 0.0 if done else q[0, s2].max()
    q[0, s, a] += alpha * (r + gamma * v - q[0, s, a])


@numba.njit(cache=True)
def _update_bql(q, s, a, r, s2, done, rates, gamma, u, boot_p):
    """Bootstrapped QL: every head m regresses on its own target with its rate ``rates[m]``;
    a head sees the transition only if its bootstrap mask (uniform < boot_p) is on."""
    M = q.shape[0]
    for m in range(M):
        if boot_p < 1.0 and u[N_FIXED_SLOTS + m] >= boot_p:
            continue
        v = 0.0 if done else q[m, s2].max()
        q[m, s, a] += rates[m] * (r + gamma * v - q[m, s, a])


@numba.njit(cache=True)
def _update_oql(q, q_e, s, a, r, s2, done, rates, gamma, eta, scratch, restart):
    """Optimistic QL in the explicit split of eqs. 9-11 (derivation: :func:`oql_targets`).

    ``restart`` >= 0 (``qe_terminal`` continuing): on entering an absorbing state Q_E's target
    is eq. 11 at the state ``restart`` (the next episode's start), Q~'s stays r; -1: both
    targets of an absorbing transition have no future (y~ = r, y_E = 0)."""
    M, _, A = q.shape
    y_tilde = r
    y_e = 0.0
    if done and restart >= 0:
        s2 = restart
    if not done or restart >= 0:
        # scratch[:M]  = gamma * max_a' (Q~_m + Q_E)(s', a')   (Q_m of Definition 1)
        # scratch[M:2M] = gamma * max_a' Q~_m(s', a')           (V~'_m of eq. 10)
        for m in range(M):
            best, best_t = -np.inf, -np.inf
            for b in range(A):
                x = q[m, s2, b] + q_e[s2, b]
                if x > best:
                    best = x
                if q[m, s2, b] > best_t:
                    best_t = q[m, s2, b]
            scratch[m] = gamma * best
            scratch[M + m] = gamma * best_t
        top = scratch[0]
        for m in range(1, M):
            top = max(top, scratch[m])
        acc = 0.0
        for m in range(M):
            acc += math.exp(eta * (scratch[m] - top))
        lme = top + math.log(acc / M) / eta          # (1/eta) log mean_m exp(eta gamma V'_m)
        v_bar = 0.0
        for m in range(M):
            v_bar += scratch[M + m]
        v_bar /= M                                    # gamma mean_m V~'_m        (eq. 9)
        if not done:
            y_tilde = r + v_bar
        y_e = lme - v_bar                             # eq. 11, bracketed as Q = Q~ + Q_E
    for m in range(M):
        q[m, s, a] += rates[m] * (y_tilde - q[m, s, a])  # eq. 9: one target for all members
    q_e[s, a] += rates[M] * (y_e - q_e[s, a])


@numba.njit(cache=True, parallel=True)
def _run_chunk(code, q, q_e, n_sa, n_upd, n_s, s_cur, head, t_ep, ep_ret, need_reset, first_max,
               step0, uniforms, next_state, cum_prob, reward, terminal, start_cum, horizon,
               gamma, eta, alpha_init, alpha_exp, alpha_offset, per_member, head_step, oql_mean,
               eps_init, eps_exp, boot_p, max_reward, ret_sum, ret_count, qe_restart):
    B, T, _ = uniforms.shape
    M, S, A = q.shape[1], q.shape[2], q.shape[3]
    K = next_state.shape[2]
    for b in numba.prange(B):
        scratch = np.empty(max(2 * M, A))
        rates = np.empty(M + 1)
        for t in range(T):
            u = uniforms[b, t]
            if need_reset[b]:
                s0 = 0
                while s0 < S - 1 and start_cum[s0] <= u[U_START]:
                    s0 += 1
                s_cur[b] = s0
                head[b] = min(int(u[U_HEAD] * M), M - 1)
                t_ep[b] = 0
                ep_ret[b] = 0.0
                need_reset[b] = False
            elif head_step:
                head[b] = min(int(u[U_HEAD] * M), M - 1)
            s = s_cur[b]
            a = _act(code, q[b], q_e[b], n_s[b], s, head[b], u, eps_init, eps_exp, oql_mean,
                     scratch)
            k = 0
            while k < K - 1 and cum_prob[s, a, k] <= u[U_TRANS]:
                k += 1
            s2 = next_state[s, a, k]
            r = reward[s, a, k]
            done = terminal[s2]
            _learning_rates(code, n_sa[b], n_upd[b], s, a, u, boot_p, alpha_init, alpha_exp,
                            alpha_offset, per_member, rates)
            if code == QL or code == OIQL:
                _update_ql(q[b], s, a, r, s2, done, rates[0], gamma)
            elif code == BQL:
                _update_bql(q[b], s, a, r, s2, done, rates, gamma, u, boot_p)
            else:
                _update_oql(q[b], q_e[b], s, a, r, s2, done, rates, gamma, eta, scratch,
                            qe_restart)
            ep_ret[b] += r
            t_ep[b] += 1
            if first_max[b] < 0 and r >= max_reward:
                first_max[b] = step0 + t + 1
            if done or t_ep[b] >= horizon:
                ret_sum[b] += ep_ret[b]
                ret_count[b] += 1
                need_reset[b] = True
            s_cur[b] = s2


def draw_uniforms(step_rngs, n_steps: int, n_slots: int) -> np.ndarray:
    """(B, n_steps, n_slots) uniforms, each seed's rows from its own stream."""
    return np.stack([rng.random((n_steps, n_slots)) for rng in step_rngs])


def run_chunk(hyper: TabularHyper, model: TabularMDP, state: BlockState, step_rngs,
              n_steps: int, ret_sum: np.ndarray, ret_count: np.ndarray) -> None:
    """Advance every seed of the block by ``n_steps`` steps, in place."""
    uniforms = draw_uniforms(step_rngs, n_steps, hyper.n_slots)
    start_cum = np.cumsum(model.start)
    start_cum[-1] = 1.0
    _run_chunk(hyper.code, state.q, state.q_e, state.n_sa, state.n_upd, state.n_s, state.s,
               state.head, state.t_ep, state.ep_return, state.need_reset, state.first_max,
               state.step, uniforms, model.next_state, model.cum_prob, model.reward,
               model.terminal, start_cum, model.horizon, model.gamma, hyper.eta,
               hyper.alpha_init, hyper.alpha_exponent, float(hyper.alpha_offset),
               hyper.alpha_counter == "member_update", hyper.head_draw == "step",
               hyper.oql_policy == "mean", hyper.epsilon_init, hyper.epsilon_exponent,
               hyper.bootstrap_prob, model.max_reward - 1e-9, ret_sum, ret_count,
               qe_restart_state(hyper, model))
    state.step += n_steps


# --------------------------------------------------------------------------- evaluation
@numba.njit(cache=True)
def greedy_policy(q, tol=0.0):
    """Majority-vote greedy policy ``pi[s, a]`` of an ensemble ``q`` (M, S, A).

    Each member votes for its argmax (a tie splits the vote); the policy is
    uniform over the actions with the most votes. With M = 1 this is greedy
    with uniform tie-breaking, so ties never fall to action 0.
    """
    M, S, A = q.shape
    pi = np.zeros((S, A))
    votes = np.zeros(A)
    for s in range(S):
        votes[:] = 0.0
        for m in range(M):
            best = q[m, s].max()
            c = 0
            for a in range(A):
                if q[m, s, a] == best:
                    c += 1
            for a in range(A):
                if q[m, s, a] == best:
                    votes[a] += 1.0 / c
        top = votes.max()
        c = 0
        for a in range(A):
            if votes[a] >= top - 1e-9:
                c += 1
        for a in range(A):
            if votes[a] >= top - 1e-9:
                pi[s, a] = 1.0 / c
    return pi


@numba.njit(cache=True)
def mean_greedy_policy(q):
    """Greedy policy ``pi[s, a]`` on the ensemble mean (1/M) sum_m q[m] (M, S, A), uniform over
    tied maxima. With M = 1 this equals :func:`greedy_policy`."""
    M, S, A = q.shape
    pi = np.zeros((S, A))
    mean = np.zeros(A)
    for s in range(S):
        for a in range(A):
            acc = 0.0
            for m in range(M):
                acc += q[m, s, a]
            mean[a] = acc / M
        best = mean.max()
        c = 0
        for a in range(A):
            if mean[a] == best:
                c += 1
        for a in range(A):
            if mean[a] == best:
                pi[s, a] = 1.0 / c
    return pi


@numba.njit(cache=True)
def policy_return(pi, next_state, prob, reward, terminal, start, horizon):
    """Exact expected undiscounted return of ``pi`` over ``horizon`` steps from ``start``."""
    S, A, K = next_state.shape
    v = np.zeros(S)
    v_new = np.zeros(S)
    for _ in range(horizon):
        for s in range(S):
            acc = 0.0
            for a in range(A):
                p_a = pi[s, a]
                if p_a == 0.0:
                    continue
                for k in range(K):
                    s2 = next_state[s, a, k]
                    cont = 0.0 if terminal[s2] else v[s2]
                    acc += p_a * prob[s, a, k] * (reward[s, a, k] + cont)
            v_new[s] = acc
        v, v_new = v_new, v
    return (start * v).sum()


@numba.njit(cache=True, parallel=True)
def _evaluate_block(q, next_state, prob, reward, terminal, start, horizon, on_mean):
    B = q.shape[0]
    out = np.zeros(B)
    for b in numba.prange(B):
        pi = mean_greedy_policy(q[b]) if on_mean else greedy_policy(q[b])
        out[b] = policy_return(pi, next_state, prob, reward, terminal, start, horizon)
    return out


def evaluate_block(state: BlockState, model: TabularMDP, eval_policy: str = "vote") -> np.ndarray:
    """(B,) exact return of each seed's unbiased greedy policy (Q, or Q~ for OQL): the
    members' majority vote, or with ``eval_policy="mean"`` greedy on their mean."""
    if eval_policy not in OPTIONS["eval_policy"]:
        raise ValueError(f"eval_policy must be one of {list(OPTIONS['eval_policy'])}, "
                         f"got {eval_policy!r}")
    return _evaluate_block(state.q, model.next_state, model.prob, model.reward, model.terminal,
                           model.start, model.horizon, eval_policy == "mean")


# --------------------------------------------------------------------------- OQL maths
def oql_targets(q_tilde_next, q_e_next, r, done, gamma, eta):
    """Targets of the split OQL update for one transition (numpy, for tests and docs).

    Derivation. Definition 1 (with the eta that the paper's typesetting drops
    from the exponent) updates every member with one shared target

        Q_i <- (1 - alpha) Q_i + alpha y,   y = r + (1/eta) log mean_j exp(eta gamma max_a' Q_j(s', a')).

    Write Q_i = Q~_i + Q_E. Updating Q~_i with y~ and Q_E with y_E keeps the
    identity iff y~ + y_E = y. Choosing the unbiased y~ = r + gamma mean_j max_a' Q~_j(s', a')
    (eqs. 9-10) forces

        y_E = (1/eta) log mean_j exp(eta gamma max_a' [Q~_j(s', a') + Q_E(s', a')])
              - gamma mean_j max_a' Q~_j(s', a'),

    i.e. eq. 11 with the exponent read as eta * gamma * max_a'(Q~_k + Q_E), not
    (eta gamma max_a' Q~_k) + Q_E as typeset. By induction from Q_E = 0 the split
    reproduces Definition 1 exactly. A terminal s' has no future: y~ = r, y_E = 0.

    ``q_tilde_next``: (M, A) Q~(s', .); ``q_e_next``: (A,) Q_E(s', .).
    Returns (y~, y_E).
    """
    from ..operators import log_mean_exp

    if done:
        return float(r), 0.0
    v_opt = gamma * (q_tilde_next + q_e_next[None, :]).max(axis=1)   # (M,)
    v_tilde = gamma * q_tilde_next.max(axis=1)                      # (M,)
    return float(r + v_tilde.mean()), float(log_mean_exp(v_opt, eta) - v_tilde.mean())


def definition1_target(q_next, r, done, gamma, eta):
    """Definition 1's shared target y for one transition; ``q_next``: (M, A) Q(s', .)."""
    from ..operators import log_mean_exp

    if done:
        return float(r)
    return float(r + log_mean_exp(gamma * q_next.max(axis=1), eta))


# --------------------------------------------------------------------------- reference
@dataclass(frozen=True)
class ReferenceStep:
    """One step of :func:`reference_run` as its ``observer`` sees it, just after the update.

    ``q``, ``q_e`` and ``n_sa`` are the run's live tables (after this step's update; read them,
    do not write them); the ``*_before`` fields are copies taken just before the update."""

    step: int                   # 1-based: the step's number
    s: int
    a: int
    r: float
    s2: int
    done: bool
    alpha: float                # the visit's rate (Q_E's; every member's under alpha_counter visit)
    alphas: np.ndarray          # (M,) each member's rate (a BQL head masked off is not updated)
    n_sa: np.ndarray            # (S, A) visit counts, this visit included
    q: np.ndarray               # (M, S, A) Q (Q~ for OQL) after the update
    q_e: np.ndarray             # (S, A) Q_E after the update
    q_sa_before: np.ndarray     # (M,) Q[:, s, a] before the update
    q_e_sa_before: float        # Q_E[s, a] before the update
    q_next_before: np.ndarray   # (M, A) Q[:, s2] before the update
    q_e_next_before: np.ndarray  # (A,) Q_E[s2] before the update


def reference_run(hyper: TabularHyper, model: TabularMDP, seed: int, n_steps: int,
                  observer=None):
    """A plain per-seed Python loop of the same algorithm (slow; for tests and benchmarks).

    Consumes the seed's step stream one step at a time, so agreement with the
    chunked kernel also shows that chunking does not change the stream.
    ``observer``: None, or a callable given a :class:`ReferenceStep` after every update (the
    theory traces record the run through it, :func:`obe.theory.trace.oql_trace`).
    Returns (q, q_e, first_max, episode_returns).
    """
    init_rng, rng = seed_streams(seed)
    q, q_e = init_tables(hyper, model, init_rng)
    M, S, A = q.shape
    n_sa = np.zeros((S, A), np.int64)
    n_upd = np.zeros((S, A), np.int64)
    n_s = np.zeros(S, np.int64)
    start_cum = np.cumsum(model.start)
    start_cum[-1] = 1.0
    cum = model.cum_prob
    need_reset, s, head, t_ep, ep_ret = True, 0, 0, 0, 0.0
    first_max, returns = -1, []
    restart = qe_restart_state(hyper, model)

    def argmax_tie(row, u):
        ties = np.flatnonzero(row == row.max())
        return int(ties[min(int(u * len(ties)), len(ties) - 1)])

    def rate(count):
        return hyper.alpha_init * (count + hyper.alpha_offset) ** (-hyper.alpha_exponent)

    def member_mean(rows):  # (M, A) -> (A,), summed in member order as the kernel does
        acc = np.zeros(rows.shape[1])
        for m in range(rows.shape[0]):
            acc = acc + rows[m]
        return acc / rows.shape[0]

    for t in range(n_steps):
        u = rng.random(hyper.n_slots)
        if need_reset:
            s = int(min(np.searchsorted(start_cum, u[U_START], side="right"), S - 1))
            head = min(int(u[U_HEAD] * M), M - 1)
            t_ep, ep_ret, need_reset = 0, 0.0, False
        elif hyper.head_draw == "step":
            head = min(int(u[U_HEAD] * M), M - 1)
        if hyper.algo == "ql":
            n_s[s] += 1
            eps = hyper.epsilon_init * n_s[s] ** (-hyper.epsilon_exponent)
            a = min(int(u[U_RAND] * A), A - 1) if u[U_EPS] < eps else argmax_tie(q[0, s], u[U_TIE])
        elif hyper.algo == "oiql":
            a = argmax_tie(q[0, s], u[U_TIE])
        elif hyper.algo == "bql":
            a = argmax_tie(q[head, s], u[U_TIE])
        elif hyper.oql_policy == "mean":
            a = argmax_tie(member_mean(q[:, s]) + q_e[s], u[U_TIE])
        else:
            a = argmax_tie(q[head, s] + q_e[s], u[U_TIE])
        k = int(min(np.searchsorted(cum[s, a], u[U_TRANS], side="right"), cum.shape[-1] - 1))
        s2, r = int(model.next_state[s, a, k]), float(model.reward[s, a, k])
        done = bool(model.terminal[s2])
        n_sa[s, a] += 1
        alpha = rate(n_sa[s, a])  # the visit's rate (every member's, and Q_E's)
        masked_in = [not (hyper.algo == "bql" and hyper.bootstrap_prob < 1
                          and u[N_FIXED_SLOTS + m] >= hyper.bootstrap_prob) for m in range(M)]
        alphas = np.full(M, alpha)
        if hyper.alpha_counter == "member_update":  # one counter per cell, stepped per member
            for m in range(M):
                if masked_in[m]:
                    n_upd[s, a] += 1
                    alphas[m] = rate(n_upd[s, a])
        if observer is not None:
            before = (q[:, s, a].copy(), q_e[s, a], q[:, s2].copy(), q_e[s2].copy())
        if hyper.algo in ("ql", "oiql"):
            v = 0.0 if done else q[0, s2].max()
            q[0, s, a] += alpha * (r + model.gamma * v - q[0, s, a])
        elif hyper.algo == "bql":
            for m in range(M):
                if masked_in[m]:
                    v = 0.0 if done else q[m, s2].max()
                    q[m, s, a] += alphas[m] * (r + model.gamma * v - q[m, s, a])
        else:
            y_tilde, y_e = oql_targets(q[:, s2], q_e[s2], r, done, model.gamma, hyper.eta)
            if done and restart >= 0:  # Q_E continues into the next episode's start state
                y_e = oql_targets(q[:, restart], q_e[restart], 0.0, False, model.gamma,
                                  hyper.eta)[1]
            q[:, s, a] += alphas * (y_tilde - q[:, s, a])
            q_e[s, a] += alpha * (y_e - q_e[s, a])
        if observer is not None:
            observer(ReferenceStep(t + 1, s, a, r, s2, done, alpha, alphas, n_sa, q, q_e, *before))
        ep_ret += r
        t_ep += 1
        if first_max < 0 and r >= model.max_reward - 1e-9:
            first_max = t + 1
        if done or t_ep >= model.horizon:
            returns.append(ep_ret)
            need_reset = True
        s = s2
    return q, q_e, first_max, returns
