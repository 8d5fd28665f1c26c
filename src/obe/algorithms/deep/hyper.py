"""The deep learners' names and validated hyper-parameters."""
from __future__ import annotations

import math
from dataclasses import dataclass

from obe import catalog

__all__ = ["ALGOS", "DeepHyper", "OPTIONAL", "OPTION_VALUES", "OPTION_ALGOS", "CONV_ENGINES"]

ALGOS = catalog.names(catalog.DEEP)

#: How :class:`~obe.algorithms.deep.networks.ConvHeads` computes its training gradient:
#: "autograd" (the default, every committed table) or "fused"
#: (:mod:`obe.algorithms.deep.conv_fused`; the run spec's ``conv_engine``, config/config.yaml).
#: Defined here, torch-free, so the config check reads it without torch (:mod:`.networks`
#: re-exports it).
CONV_ENGINES = ("autograd", "fused")

#: The deep readings' options (issue 23, config ``deep_readings:``), each at the value that is
#: today's behaviour: a run spec or a run table holds one only off this default, so every
#: committed spec and table keeps its bytes (``obe.workflow.specs.SPEC_DEFAULTS``).
#: ``head_draw``: the followed member (ODQN: and psi) drawn per episode (Algorithm 1) or at every
#: step (the authors' lab code); ``qe_terminal``: ODQN's Q_E target on entering an absorbing
#: state is 0 (``absorbing``, eq. 13 with no future) or eq. 13 at the next episode's start state
#: (``continuing``); ``qe_torso``: ODQN's Q_E on the shared conv torso or on one of its own.
OPTIONAL = {"head_draw": "episode", "qe_terminal": "absorbing", "qe_torso": "shared"}
#: The values each option takes.
OPTION_VALUES = {"head_draw": ("episode", "step"), "qe_terminal": ("absorbing", "continuing"),
                 "qe_torso": ("shared", "own")}
#: The algorithms that read each option (a spec never holds an option its algorithm ignores).
OPTION_ALGOS = {"head_draw": ("bdqn", "odqn"), "qe_terminal": ("odqn",), "qe_torso": ("odqn",)}


@dataclass(frozen=True)
class DeepHyper:
    """Validated deep hyper-parameters (sources: the ``deep:`` block of ``config/config.yaml``)."""

    n_steps: int            #: environment steps per seed (training budget)
    n_members: int          #: ensemble size M (dqn: must be 1)
    hidden: int             #: hidden units per member (Acrobot MLP) / per head (Taxi)
    bootstrap: bool         #: bootstrap masks on (Bernoulli(mask_prob)) or off (all ones)
    mask_prob: float        #: P(mask = 1) when bootstrapping
    batch_size: int         #: mini-batch size B
    initial_replay: int     #: transitions collected with uniform-random actions before learning
    replay_capacity: int    #: replay memory size (FIFO)
    target_update: int      #: C: gradient steps between target updates (and eta updates)
    lr: float               #: Adam learning rate
    adam_eps: float         #: Adam epsilon
    gamma: float            #: discount
    eval_every: int         #: environment steps between evaluations
    eps_start: float        #: dqn epsilon at step 0
    eps_end: float          #: dqn epsilon after decay
    eps_decay_fraction: float  #: fraction of n_steps over which epsilon decays linearly
    chi: float              #: odqn: probability of the optimistic policy per episode
    iota_max: float         #: odqn: KL bound of eq. 14
    eta_init: float         #: odqn: initial eta
    eta_min: float          #: odqn: lower clip of eta (float32 range guard)
    eta_max: float          #: odqn: upper clip of eta (float32 range guard)
    qe_init_scale: float    #: odqn: Q_E output-layer init = Glorot * this
    head_draw: str = "episode"     #: bdqn/odqn: member (and psi) drawn per "episode" or "step"
    qe_terminal: str = "absorbing"  #: odqn: Q_E target into an absorbing state: 0 or "continuing"
    qe_torso: str = "shared"       #: odqn on conv: Q_E on the "shared" torso or its "own"

    def __post_init__(self):
        checks = {
            "n_steps": self.n_steps >= 1, "n_members": self.n_members >= 1,
            "hidden": self.hidden >= 1, "mask_prob": 0.0 < self.mask_prob <= 1.0,
            "batch_size": self.batch_size >= 1,
            "initial_replay": self.initial_replay >= self.batch_size,
            "replay_capacity": self.replay_capacity >= self.initial_replay,
            "target_update": self.target_update >= 1, "lr": self.lr > 0,
            "adam_eps": self.adam_eps > 0, "gamma": 0.0 <= self.gamma < 1.0,
            "eval_every": self.eval_every >= 1 and self.n_steps % self.eval_every == 0,
            "eps_start": 0.0 <= self.eps_start <= 1.0, "eps_end": 0.0 <= self.eps_end <= 1.0,
            "eps_decay_fraction": 0.0 < self.eps_decay_fraction <= 1.0,
            "chi": 0.0 <= self.chi <= 1.0, "iota_max": self.iota_max > 0,
            "eta_min": 0.0 < self.eta_min <= self.eta_init,
            "eta_max": self.eta_init <= self.eta_max < math.inf,
            "qe_init_scale": self.qe_init_scale >= 0,
            **{k: getattr(self, k) in v for k, v in OPTION_VALUES.items()},
        }
        bad = [k for k, ok in checks.items() if not ok]
        if bad:
            raise ValueError(f"invalid deep hyper-parameter value(s): "
                             + ", ".join(f"{k}={getattr(self, k)!r}" for k in bad))

    def options(self) -> dict:
        """The readings' options (:data:`OPTIONAL`) that differ from their default."""
        return {k: getattr(self, k) for k, v in OPTIONAL.items() if getattr(self, k) != v}

