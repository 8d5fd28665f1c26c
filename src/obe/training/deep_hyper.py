"""The deep hyper dict's check, torch-free: :func:`validate_hyper`, :func:`check_options`,
:func:`table_hyper` (re-exported by :mod:`obe.training.deep`, their public home). Kept apart
from the trainer so the workflow's config check (:mod:`obe.workflow.config`) validates the
deep readings without importing torch or numba (issue 21, suite time)."""
from __future__ import annotations

import dataclasses

import numpy as np

from obe.algorithms.deep.hyper import (CONV_ENGINES, OPTION_ALGOS, OPTION_VALUES, OPTIONAL,
                                       DeepHyper)
from obe.catalog import DEEP_NETWORKS, NETWORK_KEYS

__all__ = ["ENVS", "ENV_KEYS", "validate_hyper", "check_options", "table_hyper"]

ENVS = ("taxi", "acrobot")

#: Environment-specific integer keys of a deep hyper dict, beside the DeepHyper fields and
#: ``network``; keys of one network only (NETWORK_KEYS) are required for that network alone.
ENV_KEYS = {
    "taxi": {"conv_channels": int, "conv_stride": int},
    "acrobot": {"eval_episodes": int, "max_episode_steps": int},
}


def validate_hyper(env_name: str, hyper: dict) -> tuple[DeepHyper, dict]:
    """Strict check of a deep hyper dict: every key known, every key present, types right.

    Returns the :class:`DeepHyper` and the env-specific settings.
    """
    if env_name not in ENVS:
        raise ValueError(f"unknown deep environment {env_name!r}; known: {list(ENVS)}")
    fields = {f.name: f.type for f in dataclasses.fields(DeepHyper) if f.name not in OPTIONAL}
    network = hyper.get("network")
    if network not in DEEP_NETWORKS[env_name]:
        raise ValueError(f"deep hyper-parameter network for {env_name} must be one of "
                         f"{list(DEEP_NETWORKS[env_name])}, got {network!r}")
    # issue 22: the conv heads' optional gradient engine (absent = "autograd", today's path)
    hyper = dict(hyper)
    engine = hyper.pop("conv_engine", None)
    if engine is not None and (network != "conv" or engine not in CONV_ENGINES):
        raise ValueError(f"deep hyper-parameter conv_engine must be one of {list(CONV_ENGINES)} "
                         f"and only with network conv; got {engine!r} with {network!r}")
    # issue 22: flush-to-zero around the training loop (absent = off, today's path)
    ftz = hyper.pop("flush_denormals", None)
    if ftz is not None and not isinstance(ftz, (bool, np.bool_)):
        raise TypeError(f"deep hyper-parameter flush_denormals must be a bool, got {ftz!r}")
    # issue 23: the deep readings' options (absent = their default, today's behaviour)
    options = {}
    for name, allowed in OPTION_VALUES.items():
        v = hyper.pop(name, OPTIONAL[name])
        if v not in allowed:
            raise ValueError(f"deep hyper-parameter {name} must be one of {list(allowed)}, "
                             f"got {v!r}")
        options[name] = v
    if options["qe_torso"] != OPTIONAL["qe_torso"] and network != "conv":
        raise ValueError(f"deep hyper-parameter qe_torso {options['qe_torso']!r} needs network "
                         f"conv (a torso to share or not), got {network!r}")
    if options["qe_terminal"] != OPTIONAL["qe_terminal"] and env_name != "taxi":
        raise ValueError(f"deep hyper-parameter qe_terminal {options['qe_terminal']!r} needs one "
                         f"start state (taxi), got {env_name!r}")
    other = {k for net, keys in NETWORK_KEYS.items() if net != network for k in keys}
    env_keys = {k: t for k, t in ENV_KEYS[env_name].items() if k not in other}
    known = set(fields) | set(env_keys) | {"network"}
    unknown = sorted(set(hyper) - known)
    if unknown:
        raise ValueError(f"unknown deep hyper-parameter(s) for {env_name}: {', '.join(unknown)}")
    missing = sorted(known - set(hyper))
    if missing:
        raise ValueError(f"missing deep hyper-parameter(s) for {env_name}: {', '.join(missing)}")
    casters = {"int": int, "float": float, "bool": bool}
    core = {}
    for name, typ in fields.items():
        v = hyper[name]
        want = casters[typ if isinstance(typ, str) else typ.__name__]
        if want is bool and not isinstance(v, (bool, np.bool_)):
            raise TypeError(f"deep hyper-parameter {name} must be a bool, got {v!r}")
        if want is int and (isinstance(v, bool) or float(v) != int(v)):
            raise TypeError(f"deep hyper-parameter {name} must be an integer, got {v!r}")
        core[name] = want(v)
    extra = {"network": network}
    for name, want in env_keys.items():
        v = hyper[name]
        if isinstance(v, bool) or float(v) != int(v) or int(v) < 1:
            raise TypeError(f"deep hyper-parameter {name} must be a positive integer, got {v!r}")
        extra[name] = want(v)
    if "conv_stride" in extra and extra["conv_stride"] not in (1, 2):
        raise ValueError(f"conv_stride must be 1 or 2, got {extra['conv_stride']}")
    if engine not in (None, "autograd"):  # the default stays out of the table (its bytes)
        extra["conv_engine"] = engine
    if ftz:  # the default (off) stays out of the table, as conv_engine's
        extra["flush_denormals"] = True
    return DeepHyper(**core, **options), extra


def check_options(algo: str, hp: DeepHyper) -> None:
    """A reading's option (:data:`obe.algorithms.deep.hyper.OPTIONAL`) off its default only
    for an algorithm that reads it (a spec never holds a setting that changes nothing)."""
    for name in hp.options():
        if algo not in OPTION_ALGOS[name]:
            raise ValueError(f"deep hyper-parameter {name} is read by {list(OPTION_ALGOS[name])}"
                             f" only, not {algo}")


def table_hyper(hp: DeepHyper) -> dict:
    """The hyper dict a run table records: every field, the readings' options only off their
    default (so a table of today's behaviour keeps its bytes)."""
    return {k: v for k, v in dataclasses.asdict(hp).items()
            if not (k in OPTIONAL and v == OPTIONAL[k])}
