"""Population-batched DQN, BDQN and ODQN in torch.

A *population* is a block of P seeds, each with an ensemble of M members. All
weights carry leading ``(seeds, members)`` axes (``(seeds,)`` for a shared
torso), every layer is one batched matmul over the population, and one Adam
step updates everything. Seeds never interact:

* the loss is a **sum** over seeds of each seed's loss, so each seed's gradient
  is exactly the gradient it would get alone (no ``1/P`` factor);
* Adam is elementwise, so each seed's update only reads its own gradients;
* each seed owns its random streams (:func:`seed_streams`): network init,
  replay sampling, bootstrap masks, exploration, environment, evaluation. A
  stream is consumed in fixed-size per-seed chunks, so seed k draws the same
  numbers whether it runs alone or in a block.

Bit-identity alone vs in a block (float32, CPU, fixed thread count) is tested
on whole runs (tables and final weights). What it took: every layer is a
``bmm`` whose per-seed matrices have the same shape for any block size (MKL
computes them independently; measured invariant); biases are folded into the
matmuls (:func:`_weights_with_bias`) because a broadcast bias's gradient is a
reduction whose summation order depends on the block size; and Adam is our
:class:`PopulationAdam` because torch's fused/foreach CPU Adam rounds the SIMD
tail of a tensor differently from its body. Elementwise transcendental ops
(``expm1``, ``log1p``, ``exp``) were measured position-invariant.

Algorithms (section II.B of the paper)
--------------------------------------
* ``dqn``: one member, epsilon-greedy behaviour, target network.
* ``bdqn`` (Osband et al. 2016): M members, a member sampled uniformly per
  episode and followed greedily, bootstrap masks stored in the replay memory,
  loss L_B summed over members, evaluation by majority vote over all members.
* ``odqn`` (Algorithm 1): member 1 (index 0 here) is Q_E, its output layer
  initialised near 0; members 2..M follow L_B; Q_E regresses on the optimistic
  target of eq. 13 (see :func:`optimistic_qe_target`); behaviour: at each
  episode start i ~ U{2..M} and psi = 1 w.p. chi, action
  argmax_a Q_i(s,a) + psi Q_1(s,a); eta adapted every C steps (each target
  update) by eq. 15 from the fraction rho of violated eq.-14 constraints over
  all mini-batch samples of the period; evaluation by majority vote over 2..M.

The three variants differ in two named methods: ``targets`` (regression
targets and weights) and ``behaviour_action``.

Package layout (one concept per module; every name is re-exported here, so
``from obe.algorithms.deep import X`` is the public interface)
------------------------------------------------------------------------------
* :mod:`.hyper`      -- ``ALGOS``, :class:`DeepHyper` (validated settings)
* :mod:`.streams`    -- per-seed random streams (:func:`seed_streams`, :class:`UniformStream`)
* :mod:`.networks`   -- :class:`MLPEnsemble` (Acrobot), :func:`taxi_images`, :class:`ConvHeads`,
  :class:`OneHotHeads` (Taxi)
* :mod:`.kernels`    -- the fused numba CPU kernels (MLP and one-hot forward and loss gradient,
  Adam)
* :mod:`.reference`  -- per-seed ``nn.Module`` references of the two networks
* :mod:`.optim`      -- :class:`PopulationAdam`
* :mod:`.replay`     -- :class:`Batch`, :class:`PopulationReplay`
* :mod:`.targets`    -- L_B, the eq.-13 Q_E target with the eq.-14 KL, eq. 15
* :mod:`.evaluation` -- majority vote, exact finite-horizon return
* :mod:`.agents`     -- :class:`PopulationAgent`, :class:`DQN`, :class:`BDQN`, :class:`ODQN`
"""
from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the same names, for type checkers and the import graph (grimp,
    # lint-imports: the layers see the edges they saw before)
    from . import kernels
    from .agents import AGENTS, BDQN, DQN, ODQN, PopulationAgent, make_agent
    from .evaluation import (VOTE_TIE_TOL, finite_horizon_return, vote_actions, vote_counts,
                             vote_policy)
    from .networks import TAXI_NETWORKS, ConvHeads, MLPEnsemble, OneHotHeads, taxi_images
    from .optim import SQRT_FLOOR, PopulationAdam
    from .reference import ReferenceConvHeads, ReferenceMLP, ReferenceOneHotHeads
    from .replay import Batch, PopulationReplay
    from .streams import NOISE_CHUNK, STREAMS, UniformStream, seed_streams
    from .targets import bootstrap_target, eta_update, optimistic_qe_target

#: Where each re-exported name lives. The package is lazy (PEP 562): a name's submodule is
#: imported on the name's first access, so importing a torch-free piece (say
#: :mod:`.hyper`, which the workflow's specs and config check read) does not import torch
#: and numba. ``from obe.algorithms.deep import X`` works as before.
_SOURCES = {
    "kernels": None,  # the submodule itself
    **dict.fromkeys(("AGENTS", "BDQN", "DQN", "ODQN", "PopulationAgent", "make_agent"),
                    "agents"),
    **dict.fromkeys(("VOTE_TIE_TOL", "finite_horizon_return", "vote_actions", "vote_counts",
                     "vote_policy"), "evaluation"),
    **dict.fromkeys(("ALGOS", "DeepHyper"), "hyper"),
    **dict.fromkeys(("TAXI_NETWORKS", "ConvHeads", "MLPEnsemble", "OneHotHeads",
                     "taxi_images"), "networks"),
    **dict.fromkeys(("SQRT_FLOOR", "PopulationAdam"), "optim"),
    **dict.fromkeys(("ReferenceConvHeads", "ReferenceMLP", "ReferenceOneHotHeads"),
                    "reference"),
    **dict.fromkeys(("Batch", "PopulationReplay"), "replay"),
    **dict.fromkeys(("NOISE_CHUNK", "STREAMS", "UniformStream", "seed_streams"), "streams"),
    **dict.fromkeys(("bootstrap_target", "eta_update", "optimistic_qe_target"), "targets"),
}


def __getattr__(name: str):
    source = _SOURCES.get(name)
    if source is None and name != "kernels":
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module = importlib.import_module(f".{source or name}", __name__)
    value = module if source is None else getattr(module, name)
    globals()[name] = value  # later accesses skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_SOURCES))


__all__ = [
    "ALGOS",
    "STREAMS",
    "DeepHyper",
    "seed_streams",
    "UniformStream",
    "MLPEnsemble",
    "ConvHeads",
    "OneHotHeads",
    "TAXI_NETWORKS",
    "taxi_images",
    "ReferenceMLP",
    "ReferenceConvHeads",
    "ReferenceOneHotHeads",
    "PopulationAdam",
    "PopulationReplay",
    "bootstrap_target",
    "optimistic_qe_target",
    "eta_update",
    "vote_counts",
    "vote_policy",
    "vote_actions",
    "finite_horizon_return",
    "PopulationAgent",
    "DQN",
    "BDQN",
    "ODQN",
    "make_agent",
]
