"""The conv heads' fused training gradient (issue 22; conv_engine: fused) against today's
autograd path: same gradients and updated weights to float32 rounding over several steps;
a seed's bits do not depend on its block; the same seed gives the same bits."""
import json

import numpy as np
import pandas as pd
import pytest
import torch

from obe.algorithms.deep import ConvHeads, PopulationAdam, make_agent, seed_streams, taxi_images
from obe.algorithms.deep.conv_fused import conv_loss_grad
from obe.algorithms.deep.hyper import DeepHyper
from obe.environments.tabular import taxi
from obe.training.deep import run_deep_block, validate_hyper

from test_deep import tiny

CPU = torch.device("cpu")


def _autograd_grad(net, params, states, action, y, mask):
    for p in params.values():
        p.grad = None
    q = net.forward(params, states)
    M = q.shape[1]
    q_sa = torch.gather(q, 3, action.unsqueeze(1).unsqueeze(-1).expand(-1, M, -1, 1)).squeeze(-1)
    (mask * (y - q_sa) ** 2).mean(dim=2).sum().backward()
    return {k: v.grad.clone() for k, v in params.items()}


def _batch(P, M, B, n_states, seed):
    g = np.random.default_rng(seed)
    states = torch.from_numpy(g.integers(0, n_states, (P, B)))  # repeats: n_states < B
    action = torch.from_numpy(g.integers(0, 4, (P, B)))
    y = torch.from_numpy(g.normal(size=(P, M, B)).astype(np.float32))
    mask = torch.from_numpy((g.random((P, M, B)) < 2 / 3).astype(np.float32))
    return states, action, y, mask


@pytest.mark.parametrize("stride,n_states", [(2, 30), (1, 264)])
def test_fused_gradient_matches_autograd(stride, n_states):
    P, M, H, B = 3, 5, 24, 100
    net = ConvHeads(taxi_images(taxi()), 4, M, H, 6, stride, CPU)
    params = net.init_params([np.random.default_rng(k) for k in range(P)], 0.01, CPU)
    for p in params.values():
        p.requires_grad_(True)
    batch = _batch(P, M, B, n_states, 1)
    ref = _autograd_grad(net, params, *batch)
    got = conv_loss_grad(net, params, *batch)
    for k in ref:
        scale = ref[k].abs().max().item()
        assert scale > 0, k
        np.testing.assert_allclose(got[k].numpy(), ref[k].numpy(), rtol=0, atol=2e-6 * scale,
                                   err_msg=k)
    # masked-out samples contribute nothing: zeroing their targets changes no gradient bit
    states, action, y, mask = batch
    again = conv_loss_grad(net, params, states, action, torch.where(mask > 0, y, 0.0), mask)
    for k in got:
        assert torch.equal(got[k], again[k]), k


def test_fused_training_matches_autograd_over_steps():
    """Two agents, one per engine, fed the same transitions: weights agree after 30 updates."""
    h = tiny("taxi", "odqn", n_steps=800)
    hp, extra = validate_hyper("taxi", h)
    model = taxi()
    agents = []
    for engine in ("autograd", "fused"):
        net = ConvHeads(taxi_images(model), 4, hp.n_members, hp.hidden, extra["conv_channels"],
                        extra["conv_stride"], CPU, engine=engine)
        agents.append(make_agent("odqn", net, hp, [seed_streams(s) for s in (2, 9)], (),
                                 torch.int64, CPU))
    g = np.random.default_rng(5)
    for _ in range(hp.initial_replay + 30):
        s, s2 = g.integers(0, 40, 2), g.integers(0, 40, 2)
        a, r = g.integers(0, 4, 2), g.normal(size=2)
        for ag in agents:
            ag.act(s)
            ag.observe(s, a, r, s2, np.zeros(2, bool), np.zeros(2, bool))
    ref, fused = agents
    assert ref.n_updates == fused.n_updates == 31
    for k, w in ref.params.items():
        np.testing.assert_allclose(fused.params[k].detach().numpy(), w.detach().numpy(),
                                   rtol=0, atol=1e-6, err_msg=k)
        assert not torch.equal(w, ref.target[k]) or k == "b2"
    np.testing.assert_allclose(fused.eta.numpy(), ref.eta.numpy(), rtol=1e-6)


def test_fused_gradient_block_invariant():
    """A seed's gradient alone equals its slice of a block's, bit for bit."""
    P, M, H, B = 4, 5, 24, 100
    net = ConvHeads(taxi_images(taxi()), 4, M, H, 8, 2, CPU, engine="fused")
    params = net.init_params([np.random.default_rng(k) for k in range(P)], None, CPU)
    batch = _batch(P, M, B, 50, 2)
    block = {k: v.clone() for k, v in conv_loss_grad(net, params, *batch).items()}
    for i in range(P):
        one = conv_loss_grad(net, {k: v[i:i + 1] for k, v in params.items()},
                             *(x[i:i + 1] for x in batch))
        for k in one:
            assert torch.equal(one[k][0], block[k][i]), (i, k)


@pytest.mark.parametrize("algo", ["bdqn", "odqn"])
def test_fused_run_alone_or_in_a_block_and_deterministic(algo):
    h = dict(tiny("taxi", algo), conv_engine="fused")
    alone, a1 = run_deep_block("taxi", algo, h, [3])
    block, a3 = run_deep_block("taxi", algo, h, [1, 3, 8])
    pd.testing.assert_frame_equal(alone, block[block.seed == 3].reset_index(drop=True),
                                  check_exact=True)
    for k, w in a1.params.items():
        assert torch.equal(w[0], a3.params[k][1]), k
    again, _ = run_deep_block("taxi", algo, h, [3])
    pd.testing.assert_frame_equal(alone, again, check_exact=True)
    assert '"conv_engine":"fused"' in alone.config.iloc[0].replace(" ", "")
    ref, _ = run_deep_block("taxi", algo, tiny("taxi", algo), [3])  # default: today's path
    assert "conv_engine" not in ref.config.iloc[0]


def test_conv_engine_validated():
    with pytest.raises(ValueError, match="conv_engine"):
        validate_hyper("taxi", dict(tiny("taxi", "bdqn"), conv_engine="fast"))
    with pytest.raises(ValueError, match="conv_engine"):
        validate_hyper("taxi", dict(tiny("taxi_onehot", "bdqn"), conv_engine="fused"))
    _, extra = validate_hyper("taxi", dict(tiny("taxi", "bdqn"), conv_engine="autograd"))
    assert "conv_engine" not in extra  # the default leaves the table's bytes as they were


def _flushes() -> bool:
    """Whether this thread flushes subnormals to zero right now."""
    return float(torch.tensor([1e-39]) * torch.tensor([1.0])) == 0.0


def test_flush_denormals_validated_and_recorded():
    with pytest.raises(TypeError, match="flush_denormals"):
        validate_hyper("taxi", dict(tiny("taxi", "bdqn"), flush_denormals="yes"))
    _, extra = validate_hyper("taxi", dict(tiny("taxi", "bdqn"), flush_denormals=False))
    assert "flush_denormals" not in extra  # the default leaves the table's bytes as they were
    _, extra = validate_hyper("acrobot", dict(tiny("acrobot", "bdqn"), flush_denormals=True))
    assert extra["flush_denormals"] is True  # on enters the table's config


def test_flush_denormals_on_during_the_job_only(monkeypatch):
    """The wrapper sets FTZ/DAZ for the job's whole body and clears it after, also on error."""
    import obe.training.deep as deep
    seen = []

    def body(*args, **kwargs):
        seen.append(_flushes())
        if kwargs.get("fail"):
            raise RuntimeError("boom")
        return "ok"

    monkeypatch.setattr(deep, "_run_deep_block", body)
    assert not _flushes()
    assert deep.run_deep_block("taxi", "bdqn", {"flush_denormals": True}, [0]) == "ok"
    assert seen == [True] and not _flushes()
    with pytest.raises(RuntimeError, match="boom"):
        deep.run_deep_block("taxi", "bdqn", {"flush_denormals": True}, [0], fail=True)
    assert seen == [True, True] and not _flushes()
    deep.run_deep_block("taxi", "bdqn", {}, [0])
    assert seen[-1] is False  # off by default


def test_flush_denormals_run_table():
    """A real tiny run with FTZ: its table records the setting; alone or in a block, same bits."""
    h = dict(tiny("taxi", "bdqn"), conv_engine="fused", flush_denormals=True)
    block, _ = run_deep_block("taxi", "bdqn", h, [0, 1])
    alone, _ = run_deep_block("taxi", "bdqn", h, [1])
    assert json.loads(block["config"].iloc[0])["flush_denormals"] is True
    pd.testing.assert_frame_equal(block[block.seed == 1].reset_index(drop=True),
                                  alone.reset_index(drop=True))
    assert not _flushes()


def test_forward_members_matches_forward():
    """Acting on the fused engine computes only the read heads: the same Q as the full forward."""
    net = ConvHeads(taxi_images(taxi()), 4, 5, 16, 3, 2, CPU, engine="fused")
    rngs = [np.random.default_rng(s) for s in range(3)]
    params = net.init_params(rngs, 0.01, CPU)
    states = torch.tensor([[0, 7], [263, 100], [5, 5]])
    members = torch.tensor([[2, 0], [4, 0], [1, 0]])
    full = net.forward(params, states)  # (P, M, N, A)
    some = net.forward_members(params, states, members)  # (P, K, N, A)
    want = torch.stack([full[p, members[p]] for p in range(3)])
    torch.testing.assert_close(some, want, rtol=1e-6, atol=1e-6)


def test_fused_own_torso_matches_autograd():
    """qe_torso own on the fused engine (issue 23): the same gradients as autograd's, Q_E's own
    conv receiving only Q_E's, and acting's Q_E read from it."""
    images = taxi_images(taxi())
    nets = {e: ConvHeads(images, 4, 4, 8, 3, 2, CPU, engine=e, qe_torso="own")
            for e in ("autograd", "fused")}
    rngs = [np.random.default_rng(s) for s in range(3)]
    params = nets["autograd"].init_params(rngs, 0.01, CPU)
    for p in params.values():
        p.requires_grad_(True)
    states, action, y, mask = _batch(3, 4, 40, 30, seed=5)
    want = _autograd_grad(nets["autograd"], params, states, action, y, mask)
    got = conv_loss_grad(nets["fused"], params, states, action, y, mask)
    assert set(got) == set(want) == {"conv", "conv_e", "l1", "w2", "b2"}
    for k in want:
        scale = float(want[k].abs().max())
        assert scale > 0
        torch.testing.assert_close(got[k], want[k], rtol=0, atol=2e-6 * scale)
    only_qe = torch.zeros_like(mask)
    only_qe[:, 0] = 1.0
    g_e = conv_loss_grad(nets["fused"], params, states, action, y, only_qe)
    assert (g_e["conv"] == 0).all() and g_e["conv_e"].abs().sum() > 0
    with torch.no_grad():
        full = nets["autograd"].forward(params, states[:, :2])
        members = torch.tensor([[2, 0], [1, 0], [3, 0]])
        some = nets["fused"].forward_members(params, states[:, :2], members)
    torch.testing.assert_close(some, torch.stack([full[p, members[p]] for p in range(3)]),
                               rtol=1e-6, atol=1e-6)
