"""Adam for the population, bit-identical for a seed alone or in a block."""
from __future__ import annotations

import math

import torch

from . import kernels

__all__ = ["SQRT_FLOOR", "PopulationAdam"]

#: Added to Adam's second moment before the square root (see PopulationAdam.step).
SQRT_FLOOR = 1e-30


class PopulationAdam:
    """Adam (Kingma & Ba 2015; torch.optim.Adam's update order) built from IEEE-exact ops.

    Adam is elementwise, so one step over the stacked population parameters
    updates each seed from its own gradients only. We do not use
    ``torch.optim.Adam`` because its fused and foreach CPU kernels process the
    SIMD body of a tensor with fused multiply-adds and the tail without, so an
    element's rounding depends on its offset in the tensor -- i.e. on where the
    seed sits in the block (measured: 1 in 20 random 3x33 tensors differs
    after 30 fused steps). Here every operation is a single ``mul``, ``add``,
    ``div`` or ``sqrt``, each correctly rounded in both paths. On CPU the step
    is one numba pass (:func:`obe.algorithms.deep.kernels.adam_update`, no
    FMA contraction); elsewhere the torch ops below.
    """

    def __init__(self, params: list[torch.Tensor], lr: float, eps: float,
                 betas: tuple[float, float] = (0.9, 0.999)):
        self.params, self.lr, self.eps = list(params), float(lr), float(eps)
        self.beta1, self.beta2 = (float(b) for b in betas)
        self.exp_avg = [torch.zeros_like(p) for p in self.params]
        self.exp_avg_sq = [torch.zeros_like(p) for p in self.params]
        self._buf = [torch.empty_like(p) for p in self.params]  # scratch, no allocation per step
        self.t = 0

    def zero_grad(self) -> None:
        for p in self.params:
            p.grad = None

    @torch.no_grad()
    def step(self) -> None:
        self.t += 1
        b1, b2 = self.beta1, self.beta2
        step_size = self.lr / (1.0 - b1 ** self.t)
        bias_correction2_sqrt = math.sqrt(1.0 - b2 ** self.t)
        for p, m, v, buf in zip(self.params, self.exp_avg, self.exp_avg_sq, self._buf):
            g = p.grad
            if p.device.type == "cpu":  # the same update in one fused pass
                kernels.adam_update(
                    p.detach().view(-1).numpy(), g.contiguous().view(-1).numpy(),
                    m.view(-1).numpy(), v.view(-1).numpy(), beta1=b1, beta2=b2,
                    floor=SQRT_FLOOR, bias_correction2_sqrt=bias_correction2_sqrt,
                    eps=self.eps, step_size=step_size)
                continue
            m.mul_(b1).add_(torch.mul(g, 1.0 - b1, out=buf))  # m = b1 m + (1 - b1) g
            v.mul_(b2).add_(torch.mul(g, g, out=buf).mul_(1.0 - b2))  # v = b2 v + (1 - b2) g^2
            # + SQRT_FLOOR: torch's CPU sqrt is ~10x slower on exact zeros (parameters that
            # never got a gradient); 1e-30 moves sqrt(v) by < 1e-15, far below eps
            denom = torch.add(v, SQRT_FLOOR, out=buf).sqrt_().div_(bias_correction2_sqrt)
            denom.add_(self.eps)
            p.sub_(torch.div(m, denom, out=buf).mul_(step_size))  # p -= step * m / denom
