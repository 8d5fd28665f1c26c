"""Deep targets on real training batches, and the Taxi diagnosis script's machinery.

``benchmarks/deep_taxi_diagnosis.py`` re-runs deep Taxi training with tracing; these tests
pin that its loop *is* the training of :func:`obe.training.deep.train_deep_block` (same
evaluation returns), that the agents' eq.-13 targets, eq.-14 violation counts and eq.-15
eta updates agree with an independent float64 numpy recomputation on batches drawn from a
real replay memory, and that the diagnostic ablation does what it says.
"""
import importlib.util
from pathlib import Path

import numpy as np
import pytest
import torch

from obe.algorithms.deep import ODQN, ConvHeads, DeepHyper, seed_streams, taxi_images
from obe.environments.tabular import taxi
from obe.training.deep import train_deep_block

ROOT = Path(__file__).resolve().parents[2]
TINY = dict(n_steps=400, n_members=4, hidden=8, bootstrap=True, mask_prob=2 / 3, batch_size=16,
            initial_replay=40, replay_capacity=200, target_update=20, lr=1e-3, adam_eps=1e-8,
            gamma=0.99, eval_every=100, eps_start=1.0, eps_end=0.05, eps_decay_fraction=0.5,
            chi=0.25, iota_max=1.0, eta_init=1.0, eta_min=1e-6, eta_max=1e6, qe_init_scale=0.01,
            network="conv", conv_channels=3, conv_stride=2)


@pytest.fixture(scope="module")
def diag():
    spec = importlib.util.spec_from_file_location(
        "deep_taxi_diagnosis", ROOT / "benchmarks" / "deep_taxi_diagnosis.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _traced(diag, variant, **over):
    lines = []
    evals, agent = diag.traced_run(variant, dict(TINY, **over), [0, 2], {}, trace_every=200,
                                   record_at=[200, 400], out=lines.append)
    return evals, agent, lines


@pytest.mark.parametrize("variant,algo", [("bdqn", "bdqn"), ("odqn", "odqn")])
def test_traced_run_is_the_training_run(diag, variant, algo):
    """The diagnosis' loop trains exactly as train_deep_block: same evaluation returns."""
    evals, _, _ = _traced(diag, variant)
    table = train_deep_block("taxi", algo, dict(TINY), [0, 2])
    ev = table[table.metric == "eval_return"].pivot(index="step", columns="seed", values="value")
    np.testing.assert_array_equal(evals, ev.to_numpy())


def test_targets_eta_and_violations_match_numpy_on_replay_batches(diag):
    """On batches of a real replay memory: the target table equals per-seed nn.Conv2d
    references on the target weights; the agent's L_B and eq.-13 Q_E targets equal a float64
    numpy recomputation; the eq.-14 violation counts agree; eta follows eq. 15 at every
    target update with rho over C * batch_size constraints."""
    _, _, lines = _traced(diag, "odqn")
    checks = [ln for ln in lines if ln["kind"] == "targets_check"]
    assert len(checks) == 4
    for c in checks:
        assert c["q_next_vs_reference_max_abs"] < 1e-5
        assert c["y_max_rel_err"] < 1e-5, c
        assert c["violations_agent"] == c["violations_hand"]
    periods = [ln for ln in lines if ln["kind"] == "periods"]
    assert len(periods) == 2
    for p in periods:
        assert p["n_periods"] == (TINY["n_steps"] - TINY["initial_replay"] + 1) // 20
        assert p["constraints_per_period"] == [20 * 16] == [p["expected_constraints"]]
        assert p["eta_check_max_rel_err"] < 1e-12
        assert len(set(p["eta"])) > 1  # eta moved


def test_hand_targets_catch_a_wrong_normalisation(diag):
    """The numpy check is sensitive: eq. 13 with the printed 1/M instead of 1/(M-1) differs."""
    rng = np.random.default_rng(0)
    P, M, B, A = 2, 5, 7, 3
    q = rng.normal(0, 1, (P, M, B, A))
    term = np.zeros((P, B), bool)
    eta = np.array([0.5, 3.0])
    y, _ = diag.hand_targets(q, np.zeros((P, B)), term, 0.9, eta, 1.0)
    x_opt = 0.9 * (q[:, 1:] + q[:, :1]).max(-1)
    x_unb = 0.9 * q[:, 1:].max(-1)
    printed = (np.log(np.exp(eta[:, None, None] * x_opt).sum(1) / M) / eta[:, None]
               - x_unb.sum(1) / M)
    assert np.abs(y[:, 0] - printed).min() > 1e-3


def test_qe_detached_ablation_keeps_qe_out_of_the_torso(diag):
    """QEDetachedODQN: the conv torso's gradient is exactly that of the unbiased heads' loss;
    Q_E's head still gets its gradient."""
    hp = DeepHyper(**{k: v for k, v in TINY.items() if not k.startswith("conv") and k != "network"})
    model = taxi()
    streams = [seed_streams(s) for s in (0, 1)]

    def agent(cls):
        net = ConvHeads(taxi_images(model), 4, hp.n_members, hp.hidden, 3, 2,
                        torch.device("cpu"))
        return cls(net, hp, streams, (), torch.int64, torch.device("cpu"))

    a = agent(diag.QEDetachedODQN)
    rng = np.random.default_rng(0)
    for _ in range(hp.initial_replay):  # fill the memory without learning
        a.replay.add(rng.integers(0, 264, 2), rng.integers(0, 4, 2), np.zeros(2),
                     rng.integers(0, 264, 2), np.zeros(2, bool), np.ones((2, hp.n_members)))
    captured, sample = {}, a.replay.sample
    a.replay.sample = lambda u: captured.setdefault("batch", sample(u))
    a.opt.step = lambda: captured.update({k: p.grad.clone() for k, p in a.params.items()})
    before = {k: v.detach().clone() for k, v in a.params.items()}
    a.train_step()
    batch = captured["batch"]
    with torch.no_grad():
        y = ODQN.targets(a, batch, a._target_q_next(batch))
    params = {k: v.requires_grad_(True) for k, v in before.items()}
    q = a.net.forward(params, batch.obs)
    idx = batch.action.unsqueeze(1).unsqueeze(-1).expand(-1, a.M, -1, 1)
    q_sa = torch.gather(q, 3, idx).squeeze(-1)
    per = (batch.mask * (y - q_sa) ** 2).mean(dim=2)  # (P, M)
    (g_unb,) = torch.autograd.grad(per[:, 1:].sum(), params["conv"], retain_graph=True)
    (g_all,) = torch.autograd.grad(per.sum(), params["conv"])
    torch.testing.assert_close(captured["conv"], g_unb, rtol=1e-5, atol=1e-9)
    assert not torch.allclose(g_all, g_unb, rtol=1e-3, atol=0)  # Q_E would reach the torso
    assert captured["w2"][:, 0].abs().sum() > 0  # Q_E's own head is trained


def test_one_hot_heads_are_the_mlp_on_one_hot_rows(diag):
    """The one-hot prototype's column lookup equals MLPEnsemble's matmul on one-hot inputs."""
    from obe.algorithms.deep import MLPEnsemble
    S, A, M, H, P, N = 20, 4, 3, 5, 2, 9
    net = diag.OneHotHeads(S, A, M, H)
    params = net.init_params([np.random.default_rng(k) for k in range(P)], 0.01,
                             torch.device("cpu"))
    params["l1"][..., -1] += 0.3  # nonzero first-layer biases
    params["b2"] += 0.2
    states = torch.from_numpy(np.random.default_rng(5).integers(0, S, (P, N)))
    x = torch.eye(S)[states]  # (P, N, S)
    want = MLPEnsemble(S, A, M, H).forward_bmm(params, x)
    torch.testing.assert_close(net.forward(params, states), want, rtol=1e-6, atol=1e-6)
    assert net.forward_all(params).shape == (P, M, S, A)


def test_one_hot_odqn_targets_match_numpy(diag):
    _, _, lines = _traced(diag, "odqn_onehot")
    checks = [ln for ln in lines if ln["kind"] == "targets_check"]
    assert checks and all(c["y_max_rel_err"] < 1e-5 and c["q_next_vs_reference_max_abs"] < 1e-5
                          and c["violations_agent"] == c["violations_hand"] for c in checks)
