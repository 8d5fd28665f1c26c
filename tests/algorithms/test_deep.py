"""Deep DQN / BDQN / ODQN: the maths, the behaviour, batch invariance, the table."""
import math

import numpy as np
import pandas as pd
import pytest
import torch

from obe.algorithms.deep import (BDQN, ODQN, ConvHeads, DeepHyper, MLPEnsemble, OneHotHeads,
                                 PopulationAdam, ReferenceConvHeads, ReferenceOneHotHeads,
                                 ReferenceMLP, UniformStream, eta_update, finite_horizon_return,
                                 optimistic_qe_target, seed_streams, taxi_images, vote_actions,
                                 vote_policy)
from obe.environments.tabular import chain, taxi
from obe.results import COLUMNS, EVAL_RETURN, MAX_REACHED, STEPS_TO_MAX, TRAIN_RETURN
from obe.training.deep import (ACROBOT_MAX_REWARD, BatchedTabular, run_deep_block,
                               train_deep_block, validate_hyper)

CPU = torch.device("cpu")

#: A tiny but complete deep configuration (every key of the schema).
TINY = dict(n_steps=240, n_members=4, hidden=8, bootstrap=True, mask_prob=2 / 3, batch_size=16,
            initial_replay=40, replay_capacity=120, target_update=20, lr=1e-3, adam_eps=1e-8,
            gamma=0.99, eval_every=80, eps_start=1.0, eps_end=0.05, eps_decay_fraction=0.5,
            chi=0.25, iota_max=1.0, eta_init=1.0, eta_min=1e-6, eta_max=1e6, qe_init_scale=0.01)
TINY_ENV = {"taxi": dict(network="conv", conv_channels=3, conv_stride=2),
            "taxi_onehot": dict(network="onehot"),
            "acrobot": dict(network="mlp", eval_episodes=2, max_episode_steps=60)}


def tiny(env, algo, **over):
    """A tiny hyper dict; ``env`` "taxi_onehot" is Taxi on the one-hot network."""
    h = dict(TINY, **TINY_ENV[env], **over)
    if algo == "dqn":
        h["n_members"] = 1
    return h


# ============================================================================ the maths
def test_eta_update_rule_eq15():
    eta = torch.tensor([1.0, 1.0, 1.0, 4.0, 1e-6, 1e6], dtype=torch.float64)
    rho = torch.tensor([0.0, 0.05, 1.0, 0.25, 1.0, 0.0], dtype=torch.float64)
    new = eta_update(eta, rho, eta_min=1e-6, eta_max=1e6)
    expected = [2.0, 1.0, 1.0 / 10.5, 4.0 / 3.0, 1e-6, 1e6]  # last two: clipped
    np.testing.assert_allclose(new.numpy(), expected, rtol=1e-12)


def _direct_qe_target(q_next, term, eta, gamma):
    """Eq. 13's Q_E target by explicit loops over a hand-made ensemble (mean over M-1)."""
    P, M, B, A = q_next.shape
    out = np.zeros((P, B))
    kl = np.zeros((P, B))
    for p in range(P):
        for b in range(B):
            if term[p, b]:
                continue
            w = [gamma * max(q_next[p, k, b, a] + q_next[p, 0, b, a] for a in range(A))
                 for k in range(1, M)]
            v = [gamma * max(q_next[p, k, b, a] for a in range(A)) for k in range(1, M)]
            K = M - 1
            out[p, b] = math.log(sum(math.exp(eta[p] * wi) for wi in w) / K) / eta[p] - sum(v) / K
            z = [math.exp(eta[p] * wi) for wi in w]
            bel = [zi / sum(z) for zi in z]
            kl[p, b] = sum(bi * (math.log(bi) + math.log(K)) for bi in bel if bi > 0)
    return out, kl


def test_odqn_qe_target_against_direct_formula():
    rng = np.random.default_rng(0)
    P, M, B, A = 3, 5, 6, 3
    q_next = rng.normal(0, 2, (P, M, B, A))
    term = rng.random((P, B)) < 0.3
    eta = np.array([0.5, 2.0, 7.0])
    gamma = 0.9
    got, kl = optimistic_qe_target(torch.from_numpy(q_next), torch.from_numpy(term),
                                   torch.from_numpy(eta), gamma)
    want, want_kl = _direct_qe_target(q_next, term, eta, gamma)
    np.testing.assert_allclose(got.numpy(), want, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(kl.numpy(), want_kl, rtol=1e-10, atol=1e-10)
    assert (got.numpy()[term] == 0).all()


def test_qe_target_is_the_bonus_and_vanishes_for_identical_members():
    """With Q_E^T = 0, target_E = U(gamma max Q~_k) of eq. 7 (>= 0); identical members -> 0.

    (With the printed 1/M normalisation it would be -(1/eta) log(M/(M-1)) != 0 here.)"""
    from obe import torch_ops
    rng = np.random.default_rng(1)
    q = torch.from_numpy(rng.normal(0, 1, (2, 6, 4, 3)))
    q[:, 0] = 0.0
    eta = torch.tensor([1.5, 0.2], dtype=torch.float64)
    got, _ = optimistic_qe_target(q, torch.zeros(2, 4, dtype=torch.bool), eta, 0.99)
    x = 0.99 * q[:, 1:].amax(-1)  # (P, M-1, B)
    np.testing.assert_allclose(got.numpy(), torch_ops.bonus(x, eta.view(2, 1, 1), dim=1).numpy(),
                               atol=1e-12)
    same = q.clone()
    same[:, 1:] = q[:, 1:2]
    got_same, kl_same = optimistic_qe_target(same, torch.zeros(2, 4, dtype=torch.bool), eta, 0.99)
    np.testing.assert_allclose(got_same.numpy(), 0.0, atol=1e-12)
    np.testing.assert_allclose(kl_same.numpy(), 0.0, atol=1e-12)


def test_violation_count_and_rho_over_a_period():
    """rho = V / (C * batch) uses every sampled constraint of the period (Algorithm 1)."""
    agent = _tiny_agent(ODQN, n_members=4, batch_size=5, target_update=2, eta_init=1.0)
    # two hand-made periods: first all violated (one-hot beliefs), then none (identical members)
    spread = torch.zeros(agent.P, 4, 5, 3)
    spread[:, 1:, :, 0] = torch.tensor([0.0, 50.0, 100.0]).view(1, 3, 1)
    term = torch.zeros(agent.P, 5, dtype=torch.bool)
    batch = _FakeBatch(reward=torch.zeros(agent.P, 5), terminated=term)
    for _ in range(2):
        agent.targets(batch, spread)
    assert agent.n_constraints == 10 and (agent.violations == 10).all()
    agent.end_period()  # rho = 1 -> eta / 10.5
    np.testing.assert_allclose(agent.eta.numpy(), 1.0 / 10.5)
    for _ in range(2):
        agent.targets(batch, torch.zeros(agent.P, 4, 5, 3))
    agent.end_period()  # rho = 0 -> eta * 2
    np.testing.assert_allclose(agent.eta.numpy(), 2.0 / 10.5)


class _FakeBatch:
    def __init__(self, **kw):
        self.__dict__.update(kw)


# ============================================================================ evaluation
def test_vote_policy_splits_ties_uniformly():
    # members' greedy actions per state: state 0 -> [0, 0, 1] (0 wins); state 1 -> [0, 1, 2] (tie)
    q = torch.zeros(1, 3, 2, 3)
    for m, (a0, a1) in enumerate([(0, 0), (0, 1), (1, 2)]):
        q[0, m, 0, a0] = 1.0
        q[0, m, 1, a1] = 1.0
    pi = vote_policy(q)[0].numpy()
    np.testing.assert_allclose(pi, [[1, 0, 0], [1 / 3, 1 / 3, 1 / 3]])
    u = torch.tensor([[0.9, 0.1], [0.9, 0.5], [0.9, 0.9]])  # three draws for the two states
    acts = vote_actions(q.expand(3, -1, -1, -1), u).numpy()
    np.testing.assert_array_equal(acts, [[0, 0], [0, 1], [0, 2]])


def test_vote_splits_a_members_own_ties():
    """A member with tied maxima splits its vote (as the tabular greedy_policy)."""
    q = torch.zeros(1, 2, 1, 3)
    q[0, 0, 0] = torch.tensor([1.0, 1.0, 0.0])  # member 0: half a vote to actions 0 and 1
    q[0, 1, 0] = torch.tensor([0.0, 2.0, 0.0])  # member 1: action 1
    np.testing.assert_allclose(vote_policy(q)[0, 0].numpy(), [0, 1, 0])


def test_finite_horizon_return_on_the_chain():
    m = chain(5)  # start s_2, reward 1 on arriving in (or staying at) s_5; horizon 14
    right = np.zeros((1, 5, 2))
    right[..., 1] = 1.0
    # 3 steps to reach s_5, then 11 more steps pushing against the end: 12 rewards of 1
    assert finite_horizon_return(m, right)[0] == pytest.approx(12.0)
    left = np.zeros((1, 5, 2))
    left[..., 0] = 1.0
    assert finite_horizon_return(m, left)[0] == pytest.approx(1e-3 * 14)  # s_1 from step 1 on
    half = np.full((1, 5, 2), 0.5)
    v = finite_horizon_return(m, np.concatenate([right, left, half]))
    assert v[0] > v[2] > v[1]


def test_taxi_images_encode_the_state():
    model = taxi()
    img = taxi_images(model)
    info = model.info
    n_cells = len(info["cells"])
    assert img.shape == (model.n_states, 4, 6, 7)
    for s in [0, 5, 40, 100, 263]:
        cell, f = info["cells"][s % n_cells], info["flags"][s // n_cells]
        assert img[s, 1].sum() == 1 and img[s, 1][cell] == 1
        uncollected = [p for p, got in zip(info["passengers"], f) if not got]
        assert img[s, 2].sum() == len(uncollected) and all(img[s, 2][p] == 1 for p in uncollected)
        assert img[s, 0].sum() == sum(row.count("#") for row in info["grid"])
        assert img[s, 3].sum() == 1
    assert len({img[s].tobytes() for s in range(model.n_states)}) == model.n_states


# ============================================================================ networks vs reference
def _mse(q_sa, y):
    """Sum over seeds/members of the mean over the batch, as PopulationAgent.train_step."""
    return ((y - q_sa) ** 2).mean(-1).sum()


@pytest.mark.parametrize("kind", ["mlp", "conv", "onehot"])
def test_batched_network_matches_per_seed_modules(kind):
    """Forward, gradients and one Adam step of the population equal plain nn.Modules per seed."""
    P, M, H, N = 3, 4, 16, 25
    rngs = [np.random.default_rng(10 + k) for k in range(P)]
    data = np.random.default_rng(0)
    if kind == "mlp":
        net = MLPEnsemble(6, 3, M, H)
        obs = torch.from_numpy(data.normal(size=(P, N, 6)).astype(np.float32))
        make_ref = lambda: ReferenceMLP(6, 3, M, H)  # noqa: E731
    else:
        model = taxi()
        images = taxi_images(model)
        net = ConvHeads(images, 4, M, H, channels=5, stride=1, device=CPU)
        obs = torch.from_numpy(data.integers(0, model.n_states, (P, N)))
        make_ref = lambda: ReferenceConvHeads(images, 4, M, H, channels=5, stride=1)  # noqa: E731
    if kind == "onehot":  # the torch path (autograd); the kernels are tested against it below
        S = taxi().n_states
        net = OneHotHeads(S, 4, M, H)
        make_ref = lambda: ReferenceOneHotHeads(S, 4, M, H)  # noqa: E731
    params = net.init_params(rngs, qe_scale=0.01, device=CPU)
    for p in params.values():
        p.requires_grad_(True)
    refs = [make_ref().load_population(params, k) for k in range(P)]
    actions = torch.from_numpy(data.integers(0, net.A, (P, N)))
    y = torch.from_numpy(data.normal(size=(P, M, N)).astype(np.float32))

    q = net.forward(params, obs)  # (P, M, N, A)
    q_sa = torch.gather(q, 3, actions.view(P, 1, N, 1).expand(-1, M, -1, 1)).squeeze(-1)
    opt = PopulationAdam(list(params.values()), lr=1e-2, eps=1e-8)
    _mse(q_sa, y).backward()
    opt.step()
    for k, ref in enumerate(refs):
        qk = ref(obs[k])  # (M, N, A)
        np.testing.assert_allclose(q[k].detach().numpy(), qk.detach().numpy(), atol=1e-5)
        qk_sa = torch.gather(qk, 2, actions[k].view(1, N, 1).expand(M, -1, 1)).squeeze(-1)
        ref_opt = torch.optim.Adam(ref.parameters(), lr=1e-2)
        _mse(qk_sa, y[k]).backward()
        ref_opt.step()
        after = make_ref().load_population({n: v.detach() for n, v in params.items()}, k)
        for (name, p_ref), p_pop in zip(ref.named_parameters(), after.parameters()):
            np.testing.assert_allclose(p_pop.detach().numpy(), p_ref.detach().numpy(), atol=1e-6,
                                       err_msg=f"{kind} seed {k}: {name} after one Adam step")


@pytest.mark.parametrize("H,N", [(5, 1), (16, 7), (33, 100)])
def test_fused_kernels_match_autograd(H, N):
    """The numba forward equals the bmm path and the fused loss gradient equals autograd's,
    at sizes off the SIMD width (vector tails), with zero masks and nonzero output biases."""
    P, M = 3, 4
    net = MLPEnsemble(6, 3, M, H)
    params = net.init_params([np.random.default_rng(k) for k in range(P)], 0.01, CPU)
    data = np.random.default_rng(1)
    params["b2"] += torch.from_numpy(data.normal(size=(P, M, 3)).astype(np.float32))
    obs = torch.from_numpy(data.normal(size=(P, N, 6)).astype(np.float32))
    action = torch.from_numpy(data.integers(0, 3, (P, N)))
    y = torch.from_numpy(data.normal(size=(P, M, N)).astype(np.float32))
    mask = torch.from_numpy((data.random((P, M, N)) < 0.6).astype(np.float32))
    mask[1, 2] = 0.0  # a member that sees none of the batch: zero gradient
    assert net.uses_kernels(params)
    with torch.no_grad():
        q_fused = net.forward(params, obs)
    for p in params.values():
        p.requires_grad_(True)
    q = net.forward(params, obs)  # autograd needed: the bmm path
    np.testing.assert_allclose(q_fused.numpy(), q.detach().numpy(), rtol=1e-5, atol=1e-5)
    q_sa = torch.gather(q, 3, action.view(P, 1, N, 1).expand(-1, M, -1, 1)).squeeze(-1)
    (mask * (y - q_sa) ** 2).mean(dim=2).sum().backward()
    grads = net.loss_grad(params, obs, action, y, mask)
    for name, p in params.items():
        np.testing.assert_allclose(grads[name].numpy(), p.grad.numpy(), rtol=1e-4, atol=1e-6,
                                   err_msg=name)
        assert not grads[name][1, 2].any(), name
        assert grads[name][0].abs().sum() > 0, name


@pytest.mark.parametrize("H,N", [(5, 1), (16, 7), (33, 100)])
def test_onehot_kernels_match_autograd(H, N):
    """The one-hot kernels equal the torch path (forward) and autograd (loss gradient), also
    on repeated calls with other states (only the rows the last call wrote are cleared)."""
    P, M, S = 3, 4, 264
    net = OneHotHeads(S, 4, M, H)
    params = net.init_params([np.random.default_rng(k) for k in range(P)], 0.01, CPU)
    data = np.random.default_rng(1)
    for p in params.values():
        p += torch.from_numpy(data.normal(0.0, 0.1, p.shape).astype(np.float32))
    states = torch.from_numpy(data.integers(0, S, (P, N)))
    states[0, 0] = states[0, -1]  # a repeated state
    action = torch.from_numpy(data.integers(0, 4, (P, N)))
    y = torch.from_numpy(data.normal(size=(P, M, N)).astype(np.float32))
    mask = torch.from_numpy((data.random((P, M, N)) < 0.6).astype(np.float32))
    mask[1, 2] = 0.0  # a member that sees none of the batch: zero gradient
    assert net.uses_kernels(params)
    with torch.no_grad():
        q_fused = net.forward(params, states)
        np.testing.assert_allclose(q_fused.numpy(), net.forward_torch(params, states).numpy(),
                                   rtol=1e-5, atol=1e-6)
    for p in params.values():
        p.requires_grad_(True)
    q = net.forward(params, states)  # autograd: the torch path
    q_sa = torch.gather(q, 3, action.view(P, 1, N, 1).expand(-1, M, -1, 1)).squeeze(-1)
    (mask * (y - q_sa) ** 2).mean(dim=2).sum().backward()
    other = torch.from_numpy(data.integers(0, S, (P, N)))
    net.loss_grad(params, other, action, y, mask)  # writes other rows first
    grads = net.loss_grad(params, states, action, y, mask)
    for name, p in params.items():
        np.testing.assert_allclose(grads[name].numpy(), p.grad.numpy(), rtol=1e-4, atol=1e-7,
                                   err_msg=name)
        assert not grads[name][1, 2].any(), name
        assert grads[name][0].abs().sum() > 0, name
    untouched = np.setdiff1d(np.arange(S), states[0].numpy())
    assert not grads["emb"][0][:, untouched].any()


def test_onehot_init_is_mlp_ensembles_on_one_hot_inputs():
    """OneHotHeads draws MLPEnsemble(S, ...)'s weights (stored state-major) and computes the
    same function on one-hot rows."""
    P, M, H, S = 2, 3, 8, 264
    rngs = lambda: [np.random.default_rng(5 + k) for k in range(P)]  # noqa: E731
    oh = OneHotHeads(S, 4, M, H).init_params(rngs(), 0.01, CPU)
    mlp = MLPEnsemble(S, 4, M, H).init_params(rngs(), 0.01, CPU)
    assert torch.equal(oh["emb"][:, :, :S], mlp["l1"][..., :S].transpose(2, 3))
    assert torch.equal(oh["w2"], mlp["w2"]) and not oh["emb"][:, :, S].any()


def test_mlp_falls_back_to_bmm_for_other_shapes():
    """The kernels are compiled for Acrobot's (6 inputs, 3 actions); other shapes use bmm."""
    net = MLPEnsemble(4, 2, 3, 8)
    params = net.init_params([np.random.default_rng(0)], None, CPU)
    assert not net.uses_kernels(params)
    with torch.no_grad():
        assert net.forward(params, torch.zeros(1, 5, 4)).shape == (1, 3, 5, 2)


def test_population_adam_matches_torch_and_is_position_invariant():
    """Same update as torch.optim.Adam (to rounding); bit-identical for a seed alone or in a block
    (torch's fused Adam fails the latter on such shapes: the SIMD tail rounds differently)."""
    gen = torch.Generator().manual_seed(0)
    P, n = 3, 33
    w0 = torch.randn(P, n, generator=gen)
    grads = [torch.randn(P, n, generator=gen) * 10.0 ** (-3 * (i % 3)) for i in range(30)]
    block, alone, ref = (w0.clone().requires_grad_(True), w0[1:2].clone().requires_grad_(True),
                         w0.clone().requires_grad_(True))
    opt_b, opt_a = PopulationAdam([block], 1e-3, 1e-8), PopulationAdam([alone], 1e-3, 1e-8)
    opt_r = torch.optim.Adam([ref], lr=1e-3, eps=1e-8)
    for g in grads:
        block.grad, alone.grad, ref.grad = g.clone(), g[1:2].clone(), g.clone()
        opt_b.step(), opt_a.step(), opt_r.step()
    assert torch.equal(block[1], alone[0])
    np.testing.assert_allclose(block.detach().numpy(), ref.detach().numpy(), rtol=0, atol=1e-6)


# ============================================================================ masks and heads
def _tiny_agent(cls, **over):
    h = dict(TINY, **over)
    hp = DeepHyper(**h)
    P = 64
    streams = [seed_streams(s) for s in range(P)]
    net = MLPEnsemble(6, 3, hp.n_members, hp.hidden)
    return cls(net, hp, streams, (6,), torch.float32, CPU)


@pytest.mark.parametrize("cls", [BDQN, ODQN])
@pytest.mark.parametrize("bootstrap", [True, False])
def test_bootstrap_masks(cls, bootstrap):
    agent = _tiny_agent(cls, bootstrap=bootstrap, n_members=6, initial_replay=1000,
                        replay_capacity=1000, batch_size=16)
    P = agent.P
    for _ in range(200):
        agent.observe(np.zeros((P, 6), np.float32), np.zeros(P, int), np.zeros(P),
                      np.zeros((P, 6), np.float32), np.zeros(P, bool), np.zeros(P, bool))
    mask = agent.replay.data[:, :200, -agent.M:].permute(0, 2, 1).numpy()  # (P, M, T)
    unbiased = mask[:, 1:] if cls is ODQN else mask
    if bootstrap:
        assert abs(unbiased.mean() - 2 / 3) < 0.01
        assert set(np.unique(unbiased)) == {0.0, 1.0}
        # masks differ between seeds and members
        assert not np.array_equal(mask[0], mask[1]) and not np.array_equal(mask[0, 1], mask[0, 2])
    else:
        assert (unbiased == 1).all()
    if cls is ODQN:
        assert (mask[:, 0] == 1).all()  # Q_E regresses on every sample


@pytest.mark.parametrize("cls", [BDQN, ODQN])
def test_member_and_psi_drawn_per_episode(cls):
    agent = _tiny_agent(cls, n_members=5, chi=0.25, initial_replay=16, replay_capacity=4000)
    P = agent.P
    members, psis, switched_mid_episode = [], [], 0
    done = np.zeros(P, bool)
    for t in range(400):
        before = agent.member.clone()
        agent.act(np.zeros((P, 6), np.float32))
        if t > 0:
            switched_mid_episode += int(((agent.member != before) & torch.from_numpy(~done)).sum())
        members.append(agent.member.numpy().copy())
        psis.append(agent.psi.numpy().copy())
        done = np.random.default_rng(t).random(P) < 0.1
        agent.new_episode |= done
        agent.t += 1
    members, psis = np.stack(members), np.stack(psis)
    assert switched_mid_episode == 0
    lo = 1 if cls is ODQN else 0
    assert members.min() == lo and members.max() == 4
    counts = np.bincount(members.ravel(), minlength=5)[lo:]
    assert counts.min() > 0.7 * counts.mean()
    if cls is ODQN:
        assert 0.2 < psis.mean() < 0.3
    else:
        assert (psis == 0).all()


def test_odqn_behaviour_and_dqn_epsilon():
    agent = _tiny_agent(ODQN, n_members=3)
    q = torch.zeros(agent.P, 3, 2)
    q[:, 0] = torch.tensor([0.0, 5.0])  # Q_E favours action 1
    q[:, 1] = torch.tensor([1.0, 0.0])  # followed member favours action 0
    agent.member[:] = 1
    agent.psi[:] = 0.0
    assert (agent.behaviour_action(q, None) == 0).all()  # psi = 0: pi_u
    agent.psi[:] = 1.0
    assert (agent.behaviour_action(q, None) == 1).all()  # psi = 1: argmax Q_i + Q_1
    from obe.algorithms.deep import DQN
    dqn = _tiny_agent(DQN, n_members=1, n_steps=1000, eps_decay_fraction=0.1, eps_start=1.0,
                      eps_end=0.05, eval_every=1000)
    assert dqn.epsilon() == 1.0
    dqn.t = 50
    assert dqn.epsilon() == pytest.approx(0.525)
    dqn.t = 100
    assert dqn.epsilon() == pytest.approx(0.05)
    dqn.t = 900
    assert dqn.epsilon() == pytest.approx(0.05)


def test_uniform_stream_is_block_invariant():
    a = UniformStream([seed_streams(7)["replay"]], 3)
    b = UniformStream([seed_streams(s)["replay"] for s in (1, 7, 9)], 3)
    for _ in range(250):  # crosses several pre-drawn chunks
        np.testing.assert_array_equal(a.next()[0], b.next()[1])


def test_batched_tabular_transitions_follow_the_model():
    model = taxi()
    P = 4000
    env = BatchedTabular(model, UniformStream([np.random.default_rng(i) for i in range(P)], 2))
    s0 = env.state.copy()
    assert (model.start[s0] > 0).all()
    s2, r, term, trunc, _ = env.step(np.full(P, 3))  # right, from the start cell
    for k in range(model.prob.shape[-1]):
        p = model.prob[s0[0], 3, k]
        if p > 0:
            frac = np.mean(s2 == model.next_state[s0[0], 3, k])
            assert abs(frac - p) < 0.03


# ============================================================================ whole runs
@pytest.mark.parametrize("env", ["taxi", "taxi_onehot", "acrobot"])
@pytest.mark.parametrize("algo", ["dqn", "bdqn", "odqn"])
def test_seed_results_identical_alone_or_in_a_block(env, algo):
    """Seed 3 alone and as the middle seed of a block: same table, bit-identical weights."""
    h = tiny(env, algo)
    env = env.split("_")[0]
    alone, agent1 = run_deep_block(env, algo, h, [3])
    block, agent3 = run_deep_block(env, algo, h, [1, 3, 8])
    pd.testing.assert_frame_equal(alone, block[block.seed == 3].reset_index(drop=True))
    assert agent1.n_updates == agent3.n_updates > 0
    for name, w in agent1.params.items():
        assert torch.equal(w[0], agent3.params[name][1]), name
        assert not torch.equal(agent3.params[name][0], agent3.params[name][1]) or name[0] == "b"
    if algo == "odqn":
        assert agent1.eta[0].item() == agent3.eta[1].item()


def test_block_invariance_at_realistic_sizes():
    """10 members, 32 hidden units, batch 100: seed 4 alone == seed 4 in a block of 12."""
    h = tiny("acrobot", "odqn", n_members=10, hidden=32, batch_size=100, initial_replay=100,
             replay_capacity=300, target_update=25, n_steps=200, eval_every=200)
    _, a1 = run_deep_block("acrobot", "odqn", h, [4])
    _, a12 = run_deep_block("acrobot", "odqn", h, list(range(12)))
    for name, w in a1.params.items():
        assert torch.equal(w[0], a12.params[name][4]), name
    assert torch.equal(a1.eta[0], a12.eta[4])


def test_table_format_and_metrics():
    h = tiny("acrobot", "odqn")
    df = train_deep_block("acrobot", "odqn", h, [0, 1])
    assert list(df.columns) == COLUMNS
    assert set(df.metric) == {EVAL_RETURN, TRAIN_RETURN, STEPS_TO_MAX, MAX_REACHED}
    ev = df[df.metric == EVAL_RETURN]
    assert sorted(ev.step.unique()) == [0, 80, 160, 240]
    assert ((ev.value >= -60) & (ev.value <= 0)).all()
    last = df[df.metric == STEPS_TO_MAX]
    assert (last.step == 240).all() and ((last.value >= 1) & (last.value <= 240)).all()
    reached = df[df.metric == MAX_REACHED].set_index("seed").value
    steps = last.set_index("seed").value
    assert (steps[reached == 0] == 240).all()  # censored at the budget
    assert ACROBOT_MAX_REWARD == 0.0


def test_validate_hyper_is_strict():
    h = tiny("taxi", "bdqn")
    with pytest.raises(ValueError, match="learning_rate"):
        validate_hyper("taxi", dict(h, learning_rate=1e-3))
    with pytest.raises(ValueError, match="eval_episodes"):
        validate_hyper("taxi", dict(h, eval_episodes=3))
    missing = dict(h)
    del missing["chi"]
    with pytest.raises(ValueError, match="chi"):
        validate_hyper("taxi", missing)
    with pytest.raises(TypeError, match="bootstrap"):
        validate_hyper("taxi", dict(h, bootstrap="yes"))
    with pytest.raises(ValueError, match="dqn"):
        train_deep_block("taxi", "dqn", h, [0])
    with pytest.raises(ValueError, match="batch_size"):
        validate_hyper("taxi", dict(h, batch_size=0))
    with pytest.raises(ValueError, match="network"):
        validate_hyper("taxi", dict(h, network="mlp"))
    with pytest.raises(ValueError, match="conv_channels"):  # a conv setting on the one-hot net
        validate_hyper("taxi", dict(h, network="onehot"))
    hp, extra = validate_hyper("taxi", tiny("taxi_onehot", "bdqn"))
    assert extra == {"network": "onehot"}
