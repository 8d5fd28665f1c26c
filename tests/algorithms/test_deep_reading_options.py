"""The deep readings' agent options (issue 23, config ``deep_readings:``): ``head_draw``,
``qe_terminal`` and ``qe_torso``. Each test would fail if its option did something else; the
defaults' tables keep their bytes (also ``benchmarks/deep_digest.py`` before and after)."""
import dataclasses
import math

import numpy as np
import pandas as pd
import pytest
import torch

from obe.algorithms.deep import (BDQN, ODQN, ConvHeads, DeepHyper, MLPEnsemble, UniformStream,
                                 optimistic_qe_target, seed_streams, taxi_images)
from obe.algorithms.deep.hyper import OPTIONAL
from obe.algorithms.deep.replay import Batch
from obe.algorithms.deep.targets import chosen_q, member_losses
from obe.environments.tabular import taxi
from obe.training.deep import run_deep_block, validate_hyper
from obe.training.specs import validate_spec
from obe.errors import InputError

CPU = torch.device("cpu")
TINY = dict(n_steps=240, n_members=4, hidden=8, bootstrap=True, mask_prob=2 / 3, batch_size=16,
            initial_replay=40, replay_capacity=120, target_update=20, lr=1e-3, adam_eps=1e-8,
            gamma=0.99, eval_every=80, eps_start=1.0, eps_end=0.05, eps_decay_fraction=0.5,
            chi=0.25, iota_max=1.0, eta_init=1.0, eta_min=1e-6, eta_max=1e6, qe_init_scale=0.01)
CONV = dict(network="conv", conv_channels=3, conv_stride=2)


def _agent(cls, P=32, **over):
    hp = DeepHyper(**dict(TINY, **over))
    net = MLPEnsemble(6, 3, hp.n_members, hp.hidden)
    return cls(net, hp, [seed_streams(s) for s in range(P)], (6,), torch.float32, CPU)


# ============================================================================ head_draw
@pytest.mark.parametrize("cls", [BDQN, ODQN])
def test_head_draw_step_follows_each_steps_draw(cls):
    """``step``: the followed member (ODQN: and psi) is the explore stream's draw of *this*
    step, so it changes mid-episode; at an episode start it is the per-episode reading's."""
    M = 5
    step = _agent(cls, n_members=M, head_draw="step", initial_replay=16, replay_capacity=4000)
    episode = _agent(cls, n_members=M, initial_replay=16, replay_capacity=4000)
    P = step.P
    u_copy = UniformStream([seed_streams(s)["explore"] for s in range(P)], 4)
    mid, psi_mid = 0, 0
    done = np.zeros(P, bool)
    for t in range(300):
        starting = episode.new_episode.copy()
        before, psi_before = step.member.clone(), step.psi.clone()
        for a in (step, episode):
            a.act(np.zeros((P, 6), np.float32))
        u = u_copy.next()
        if cls is ODQN:
            want = 1 + np.minimum((u[:, 2] * (M - 1)).astype(np.int64), M - 2)
            np.testing.assert_array_equal(step.psi.numpy(), (u[:, 3] < 0.25).astype(np.float32))
        else:
            want = np.minimum((u[:, 2] * M).astype(np.int64), M - 1)
        np.testing.assert_array_equal(step.member.numpy(), want)
        # at an episode start both readings draw the same member from the same number
        np.testing.assert_array_equal(step.member.numpy()[starting],
                                      episode.member.numpy()[starting])
        if t > 0:
            inside = torch.from_numpy(~starting)
            mid += int(((step.member != before) & inside).sum())
            psi_mid += int(((step.psi != psi_before) & inside).sum())
        done = np.random.default_rng(t).random(P) < 0.1
        for a in (step, episode):
            a.new_episode |= done
            a.t += 1
    assert mid > 0.3 * 300 * P  # redrawn (and moved) mid-episode: ~0.7 of the steps
    assert (psi_mid > 0) == (cls is ODQN)


# ============================================================================ qe_terminal
def _direct_qe(qn, eta, gamma):
    """Eq. 13 (mean over the M-1 unbiased members) at one s': qn (M, A) numpy, float64."""
    K = qn.shape[0] - 1
    w = [gamma * max(qn[k] + qn[0]) for k in range(1, K + 1)]
    v = [gamma * max(qn[k]) for k in range(1, K + 1)]
    return math.log(sum(math.exp(eta * x) for x in w) / K) / eta - sum(v) / K


def test_continuing_target_is_eq13_at_the_restart_state():
    rng = np.random.default_rng(3)
    P, M, B, A = 3, 5, 8, 4
    q_next = torch.from_numpy(rng.normal(0, 2, (P, M, B, A)))
    q_start = torch.from_numpy(rng.normal(0, 2, (P, M, 1, A)))
    term = torch.from_numpy(rng.random((P, B)) < 0.4)
    term[:, 0], term[:, 1] = True, False
    eta = torch.tensor([0.5, 2.0, 7.0], dtype=torch.float64)
    absorbing, kl_a = optimistic_qe_target(q_next, term, eta, 0.9)
    cont, kl_c = optimistic_qe_target(q_next, term, eta, 0.9, q_restart=q_start)
    live = ~term
    assert torch.equal(cont[live], absorbing[live]) and torch.equal(kl_c[live], kl_a[live])
    assert (absorbing[term] == 0).all()
    for p in range(P):
        want = _direct_qe(q_start[p, :, 0].numpy(), eta[p].item(), 0.9)
        np.testing.assert_allclose(cont[p][term[p]].numpy(), want, rtol=1e-10)
    assert (kl_c[term] > 0).all()  # the restart state's beliefs count in eq. 14


def test_odqn_continuing_reads_the_start_state_of_its_target_network():
    """On a real ODQN Taxi agent: the terminated samples' Q_E target is eq. 13 at Taxi's start
    state, from the target network (checked against a forward pass, not the table), the live
    samples' and every unbiased member's targets are the absorbing reading's."""
    h = dict(TINY, **CONV, qe_terminal="continuing", n_steps=160)
    _, agent = run_deep_block("taxi", "odqn", h, [0, 5])
    model = taxi()
    s0 = int(np.flatnonzero(model.start > 0)[0])
    assert agent.restart_state == s0
    P, B = agent.P, 12
    g = torch.Generator().manual_seed(0)
    next_obs = torch.randint(0, model.n_states, (P, B), generator=g)
    term = torch.zeros(P, B, dtype=torch.bool)
    term[:, ::3] = True
    batch = Batch(obs=next_obs, action=torch.zeros(P, B, dtype=torch.int64),
                  reward=torch.rand(P, B, generator=g), next_obs=next_obs, terminated=term,
                  mask=torch.ones(P, agent.M, B))
    eta = agent.eta.clone()
    y_cont = agent.targets(batch, agent._target_q_next(batch))
    agent.hp = dataclasses.replace(agent.hp, qe_terminal="absorbing")
    y_abs = agent.targets(batch, agent._target_q_next(batch))
    assert torch.equal(y_cont[:, 1:], y_abs[:, 1:])  # unbiased members: r at a terminal s'
    assert torch.equal(y_cont[:, 0][~term], y_abs[:, 0][~term])
    assert (y_abs[:, 0][term] == 0).all()
    with torch.no_grad():
        q0 = agent.net.forward(agent.target, torch.full((P, 1), s0))[:, :, 0]  # (P, M, A)
    for p in range(P):
        want = _direct_qe(q0[p].double().numpy(), eta[p].item(), agent.hp.gamma)
        np.testing.assert_allclose(y_cont[p, 0][term[p]].numpy(), want, rtol=2e-5, atol=1e-6)


# ============================================================================ qe_torso
def _conv_net(qe_torso="shared", M=4, H=6):
    return ConvHeads(taxi_images(taxi()), 4, M, H, 3, 2, CPU, qe_torso=qe_torso)


def test_own_torso_keeps_the_other_parameters_bits():
    rngs = lambda: [seed_streams(s)["init"] for s in (2, 9)]  # noqa: E731
    shared = _conv_net().init_params(rngs(), 0.01, CPU)
    own = _conv_net("own").init_params(rngs(), 0.01, CPU)
    assert set(own) == set(shared) | {"conv_e"}
    for k, v in shared.items():
        assert torch.equal(own[k], v), k
    assert own["conv_e"].shape == own["conv"].shape
    assert not torch.equal(own["conv_e"], own["conv"])
    limit = math.sqrt(6.0 / (own["conv"].shape[2] - 1 + 9 * 3))  # the same Glorot rule
    assert own["conv_e"][..., :-1].abs().max() <= limit and (own["conv_e"][..., -1] == 0).all()


def test_own_torso_is_the_shared_network_with_member_0_reading_conv_e():
    net_s, net_o = _conv_net(), _conv_net("own")
    p = net_o.init_params([seed_streams(s)["init"] for s in (1, 4)], 1.0, CPU)
    states = torch.randint(0, net_s.S, (2, 30))
    q_own = net_o.forward(p, states)
    q_shared = net_s.forward(p, states)
    np.testing.assert_allclose(q_own[:, 1:].numpy(), q_shared[:, 1:].numpy(), atol=1e-6)
    swapped = dict(p, conv=p["conv_e"])  # member 0 as it would be on conv_e as the torso
    np.testing.assert_allclose(q_own[:, :1].numpy(), net_s.forward(swapped, states)[:, :1].numpy(),
                               atol=1e-6)
    assert not np.allclose(q_own[:, 0].numpy(), q_shared[:, 0].numpy(), atol=1e-4)


def _grads(net, params, states, action, y, mask):
    ps = {k: v.detach().clone().requires_grad_(True) for k, v in params.items()}
    q_sa = chosen_q(net.forward(ps, states), action)
    member_losses(q_sa, y, mask).sum().backward()
    return {k: v.grad for k, v in ps.items()}


@pytest.mark.parametrize("qe_torso", ["shared", "own"])
def test_own_torso_stops_q_e_gradient_at_its_own_conv(qe_torso):
    """Perturbing Q_E's loss leaves the shared conv's gradient unchanged with an own torso
    (and changes it with the shared one: the control); conv_e gets Q_E's gradient only."""
    net = _conv_net(qe_torso)
    params = net.init_params([seed_streams(s)["init"] for s in (0, 3)], 1.0, CPU)
    P, M, B = 2, net.M, 20
    g = torch.Generator().manual_seed(1)
    states = torch.randint(0, net.S, (P, B), generator=g)
    action = torch.randint(0, 4, (P, B), generator=g)
    y = torch.randn(P, M, B, generator=g)
    mask = torch.ones(P, M, B)
    y2 = y.clone()
    y2[:, 0] += 5.0 * torch.randn(P, B, generator=g)  # another Q_E loss, same unbiased losses
    g1, g2 = _grads(net, params, states, action, y, mask), _grads(net, params, states, action, y2,
                                                                  mask)
    if qe_torso == "own":
        assert torch.equal(g1["conv"], g2["conv"])
        assert not torch.equal(g1["conv_e"], g2["conv_e"])
        only_unbiased = mask.clone()
        only_unbiased[:, 0] = 0.0
        g_u = _grads(net, params, states, action, y, only_unbiased)
        assert (g_u["conv_e"] == 0).all() and torch.equal(g_u["conv"], g1["conv"])
        only_qe = torch.zeros_like(mask)
        only_qe[:, 0] = 1.0
        g_e = _grads(net, params, states, action, y, only_qe)
        assert (g_e["conv"] == 0).all() and torch.equal(g_e["conv_e"], g1["conv_e"])
        assert g_e["conv_e"].abs().sum() > 0
    else:
        assert not torch.allclose(g1["conv"], g2["conv"])


def test_own_torso_refuses_other_networks():
    with pytest.raises(ValueError, match="qe_torso 'own' needs network conv"):
        validate_hyper("taxi", dict(TINY, network="onehot", qe_torso="own"))
    with pytest.raises(ValueError, match="qe_terminal 'continuing' needs one start state"):
        validate_hyper("acrobot", dict(TINY, network="mlp", eval_episodes=2,
                                       max_episode_steps=60, qe_terminal="continuing"))
    with pytest.raises(ValueError, match="head_draw must be one of"):
        validate_hyper("taxi", dict(TINY, **CONV, head_draw="sometimes"))


@pytest.mark.parametrize("option", [{"head_draw": "step"}, {"qe_torso": "own"},
                                    {"qe_terminal": "continuing"}])
def test_an_option_its_algorithm_ignores_is_refused(option):
    """A spec never holds a setting that changes nothing (DQN reads none, BDQN only head_draw)."""
    algos = ["dqn"] + ([] if "head_draw" in option else ["bdqn"])
    for algo in algos:
        h = dict(TINY, **CONV, **option, n_members=1 if algo == "dqn" else 4)
        spec = {"kind": "deep", "env": "taxi", "algo": algo, "hyper": h, "model": {},
                "seeds": [0], "device": "cpu"}
        with pytest.raises(InputError, match="is read by"):
            validate_spec(spec)
        with pytest.raises(ValueError, match="is read by"):
            run_deep_block("taxi", algo, h, [0])


# ============================================================================ whole runs
def test_defaults_written_out_give_todays_table():
    """Every option at its default, written into the hyper dict, is today's run: same table
    bytes (config column included: the defaults stay out of it)."""
    h = dict(TINY, **CONV, n_steps=160)
    today, _ = run_deep_block("taxi", "odqn", h, [0, 2])
    explicit, _ = run_deep_block("taxi", "odqn", dict(h, **OPTIONAL), [0, 2])
    pd.testing.assert_frame_equal(today, explicit)
    assert today.to_csv().encode() == explicit.to_csv().encode()


@pytest.mark.parametrize("algo,option", [
    ("bdqn", {"head_draw": "step"}),
    ("odqn", {"head_draw": "step", "qe_terminal": "continuing", "qe_torso": "own"}),
])
def test_readings_identical_alone_or_in_a_block(algo, option):
    """Seed 3 alone and as the middle seed of a block: same table, bit-identical weights; and
    the reading changes the run (its options are in the table's config)."""
    h = dict(TINY, **CONV, **option)
    alone, a1 = run_deep_block("taxi", algo, h, [3])
    block, a3 = run_deep_block("taxi", algo, h, [1, 3, 8])
    pd.testing.assert_frame_equal(alone, block[block.seed == 3].reset_index(drop=True))
    for name, w in a1.params.items():
        assert torch.equal(w[0], a3.params[name][1]), name
    assert ("conv_e" in a1.params) == ("qe_torso" in option)
    import json
    assert all(json.loads(alone.config.iloc[0])["hyper"][k] == v for k, v in option.items())
    base, a0 = run_deep_block("taxi", algo, dict(TINY, **CONV), [3])
    assert not torch.equal(a0.params["l1"], a1.params["l1"])
