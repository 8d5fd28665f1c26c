"""Torch OBE operators against their numpy twins, and their float32 stability."""
import math

import numpy as np
import pytest
import torch

from obe import operators as np_ops
from obe import torch_ops


@pytest.fixture
def x64():
    return np.random.default_rng(0).normal(0.0, 3.0, size=(7, 5, 9))  # (.., .., members)


@pytest.mark.parametrize("eta", [0.0, 1e-3, 0.5, 1.0, 10.0, 300.0])
def test_log_mean_exp_matches_numpy(x64, eta):
    got = torch_ops.log_mean_exp(torch.from_numpy(x64), eta, dim=-1).numpy()
    np.testing.assert_allclose(got, np_ops.log_mean_exp(x64, eta, axis=-1), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("dim", [0, 1, 2, -1])
def test_log_mean_exp_any_axis_and_float32(x64, dim):
    got = torch_ops.log_mean_exp(torch.from_numpy(x64).float(), 2.0, dim=dim).double().numpy()
    np.testing.assert_allclose(got, np_ops.log_mean_exp(x64, 2.0, axis=dim), rtol=1e-5, atol=1e-5)


def test_log_mean_exp_limits_float32():
    x = torch.tensor([[0.0, 1.0, 2.0, 10.0]], dtype=torch.float32)
    # large eta: no overflow, tends to the max
    big = torch_ops.log_mean_exp(x * 1e3, 1e6, dim=-1)
    assert torch.isfinite(big).all()
    assert big.item() == pytest.approx(1e4 + math.log(0.25) / 1e6, abs=1e-2)
    # small eta: tends to the mean (the naive logsumexp - log M would give ~max here)
    for eta in (1e-6, 1e-12, 1e-30):
        small = torch_ops.log_mean_exp(x, eta, dim=-1)
        assert small.item() == pytest.approx(x.mean().item(), abs=1e-4)
    assert torch_ops.log_mean_exp(x, 0.0, dim=-1).item() == pytest.approx(3.25)
    # Jensen: mean <= LME <= max for any eta
    for eta in (1e-3, 1.0, 1e3):
        v = torch_ops.log_mean_exp(x, eta, dim=-1).item()
        assert 3.25 - 1e-5 <= v <= 10.0 + 1e-5


def test_per_seed_eta_tensor(x64):
    x = torch.from_numpy(x64)  # (7, 5, 9): one eta per leading row
    eta = torch.tensor([0.0, 1e-4, 0.1, 1.0, 3.0, 30.0, 1e3], dtype=torch.float64)
    got = torch_ops.log_mean_exp(x, eta.view(7, 1, 1), dim=-1)
    for i in range(7):
        ref = np_ops.log_mean_exp(x64[i], float(eta[i]), axis=-1)
        np.testing.assert_allclose(got[i].numpy(), ref, rtol=1e-10, atol=1e-10)
    b = torch_ops.beliefs(x, eta.view(7, 1, 1), dim=-1)
    for i in range(7):
        np.testing.assert_allclose(b[i].numpy(), np_ops.beliefs(x64[i], float(eta[i])), atol=1e-12)


@pytest.mark.parametrize("eta", [0.0, 0.3, 5.0])
def test_beliefs_kl_bonus_match_numpy(x64, eta):
    x = torch.from_numpy(x64)
    b = torch_ops.beliefs(x, eta, dim=-1)
    np.testing.assert_allclose(b.numpy(), np_ops.beliefs(x64, eta), atol=1e-12)
    np.testing.assert_allclose(b.sum(-1).numpy(), 1.0, atol=1e-12)
    np.testing.assert_allclose(torch_ops.kl_to_uniform(b, dim=-1).numpy(),
                               np_ops.kl_to_uniform(b.numpy()), atol=1e-12)
    np.testing.assert_allclose(torch_ops.bonus(x, eta, dim=-1).numpy(), np_ops.bonus(x64, eta),
                               atol=1e-12)
    assert (torch_ops.bonus(x, eta, dim=-1) >= 0).all()


def test_kl_extremes_and_float32_beliefs():
    M = 9
    u = torch.full((M,), 1.0 / M)
    assert torch_ops.kl_to_uniform(u).item() == pytest.approx(0.0, abs=1e-7)
    one_hot = torch.zeros(M)
    one_hot[3] = 1.0
    assert torch_ops.kl_to_uniform(one_hot).item() == pytest.approx(math.log(M), rel=1e-6)
    # huge eta * spread in float32: one-hot beliefs, finite KL = log M
    x = torch.linspace(0, 1, M, dtype=torch.float32)
    b = torch_ops.beliefs(x, 1e6)
    assert torch.isfinite(b).all() and b[-1].item() == pytest.approx(1.0)
    assert torch_ops.kl_to_uniform(b).item() == pytest.approx(math.log(M), rel=1e-5)


def test_eta_validation():
    with pytest.raises(ValueError):
        torch_ops.log_mean_exp(torch.zeros(3), -1.0)
    with pytest.raises(ValueError):
        torch_ops.log_mean_exp(torch.zeros(3), float("inf"))
    with pytest.raises(ValueError):
        torch_ops.beliefs(torch.zeros(2, 3), torch.tensor([[1.0], [-2.0]]))


def test_max_last_is_amax_bit_for_bit_and_contiguous():
    from obe.torch_ops import max_last

    gen = torch.Generator().manual_seed(0)
    x = torch.randn(4, 10, 6, 3, generator=gen)
    x[0, 0, 0, 1] = float("nan")
    x[1, 1, 1] = torch.tensor([0.0, -0.0, -1.0])
    for t in (x, x.permute(0, 2, 1, 3), x[:, 1:], torch.randn(5, 9, generator=gen)):
        want, got = t.amax(dim=-1), max_last(t)
        assert got.is_contiguous()  # later reductions sum in the layout's order
        assert torch.equal(torch.isnan(want), torch.isnan(got))
        ok = ~torch.isnan(want)
        assert torch.equal(want[ok].view(torch.int32), got[ok].view(torch.int32))
