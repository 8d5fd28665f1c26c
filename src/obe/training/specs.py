"""The run spec a training job is given, checked before anything runs (keys, types, ranges,
the model and the hyper-parameters, as the learners will read them)."""
from __future__ import annotations

from obe.catalog import is_device, whole_periods
from obe.errors import InputError
from obe.results.inputs import _short, check_value
from obe.results.inputs import check_keys as _keys  # the one key check of every run spec


# =============================================================================== run specs
DEEP_SPEC_KEYS = {"kind", "env", "algo", "hyper", "model", "seeds", "device"}

#: The kind (:data:`obe.results.inputs.VALUE_KINDS`) of the keys both kinds of run spec share.
COMMON_KINDS = {"env": "str", "algo": "str", "model": "object", "hyper": "object"}


def _seeds_ok(seeds) -> bool:
    return (isinstance(seeds, list) and bool(seeds) and len(set(seeds)) == len(seeds)
            and all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds))


def _common(spec: dict) -> None:
    for key, kind in COMMON_KINDS.items():
        check_value(spec[key], kind, key)


def validate_spec(spec, arg: str = "--spec") -> None:
    """Check a training job's run spec before anything runs (keys, types, ranges, the model
    and the hyper-parameters, as the learners will read them): :class:`InputError` naming
    ``arg`` and the problem. A deep final spec must already hold its grid choice."""
    if not isinstance(spec, dict):
        raise InputError(f"{arg}: a run spec is a JSON object, got {type(spec).__name__}")
    kind = spec.get("kind")
    if kind not in ("tabular", "deep"):
        raise InputError(f"{arg}: kind is {kind!r}; allowed: 'tabular', 'deep'")
    if not _seeds_ok(spec.get("seeds")):
        raise InputError(f"{arg}: seeds must be a non-empty list of distinct integers >= 0, "
                         f"got {_short(spec.get('seeds'))}")
    try:
        if kind == "tabular":
            from obe.algorithms.tabular import TabularHyper
            from obe.environments.tabular import make_model
            from obe.training.tabular import SPEC_KEYS

            _keys(spec, SPEC_KEYS, "tabular run spec")
            _common(spec)
            steps, every = spec["steps"], spec["eval_every"]
            if not all(isinstance(v, int) and not isinstance(v, bool) for v in (steps, every)) \
                    or not whole_periods(steps, every):
                raise ValueError(f"steps ({steps!r}) must be a positive multiple of eval_every "
                                 f"({every!r})")
            make_model(spec["env"], **spec["model"])
            TabularHyper.from_relevant(spec["algo"], **spec["hyper"])
        else:
            from obe.algorithms.deep import ALGOS
            from obe.training.deep import validate_hyper

            _keys(spec, DEEP_SPEC_KEYS, "deep run spec")
            _common(spec)
            if spec["algo"] not in ALGOS:
                raise ValueError(f"unknown deep algorithm {spec['algo']!r}; known: "
                                 f"{list(ALGOS)}")
            from obe.training.deep import check_options

            hp, _ = validate_hyper(spec["env"], spec["hyper"])
            check_options(spec["algo"], hp)
            if (spec["algo"] == "dqn") != (hp.n_members == 1):
                raise ValueError(f"{spec['algo']} with n_members={hp.n_members}: dqn needs "
                                 "exactly 1 member, bdqn/odqn more")
            if spec["env"] == "acrobot" and spec["model"]:
                raise ValueError(f"acrobot takes no model parameters, got {sorted(spec['model'])}")
            if spec["env"] == "taxi":
                from obe.environments.tabular import taxi

                taxi(**spec["model"])
            device = spec["device"]
            if not is_device(device):
                raise ValueError(f"device {device!r}; allowed: cpu, cuda, cuda:N")
    except (ValueError, TypeError, KeyError) as err:
        text = " ".join(str(err).split()) or type(err).__name__
        if isinstance(err, KeyError):
            text = f"missing key {err}"
        raise InputError(f"{arg}: {text}") from None
