"""The theory checks as data: which checks exist, the readings and ensemble families they
compare, and the run spec of each check built from the validated config (:func:`theory_spec`)."""
from __future__ import annotations

from obe.algorithms.tabular import OPTIONAL, OPTIONS, RELEVANT
from obe.errors import InputError
from obe.results.inputs import _short, check_fields, check_keys, check_value


CHECKS = ("oql_trace", "bonus_taylor", "obe_operator")


#: Readings of eq. 11's exponent, each an explicit split Q = Q~ + Q_E updated on the same
#: transitions as a Definition-1 table. ``max_inside`` is the one the artifact uses
#: (``eta gamma max_a' [Q~_k + Q_E](s', a')``, see ``oql_targets``); the other two are the
#: typeset formula ``e^{eta gamma max_a' Q~_k(s', a') + Q_E(s', a')}`` with a' bound to
#: ``argmax Q~_k``: ``typeset_literal`` (Q_E outside eta gamma, as printed) and
#: ``typeset_scaled`` (Q_E inside eta gamma).
READINGS = ("max_inside", "typeset_literal", "typeset_scaled")


FAMILIES = ("independent", "perturbation", "shift", "member_shift")


#: Multiple of machine epsilon (times the operator's magnitude) allowed as rounding when a
#: measured contraction ratio is compared with gamma.
ROUNDING_SLACK = 64


# --------------------------------------------------------------------------- specs
def trace_hyper_keys() -> list[str]:
    """The OQL hyper-parameters an ``oql_trace`` spec holds: only what OQL reads besides the
    alpha schedule (that is in :func:`schedules`), so that an unrelated change (say BQL's mask)
    reruns nothing here; the trace implements the baseline reading only (per-visit rate,
    episode head, vote): the reading options stay out of its spec and take their baseline
    values."""
    return sorted(RELEVANT["oql"] - {"alpha_init", "alpha_exponent"} - set(OPTIONS)
                  - {"alpha_offset"} - set(OPTIONAL))


def schedules(config: dict) -> list[dict]:
    """The alpha schedules of the OQL trace: the config's own (if requested) plus the extra ones."""
    th = config["theory"]["oql_trace"]
    hyper = config["tabular"]["hyper"]
    out = []
    if th["include_config_schedule"]:
        out.append({"name": "config", "alpha_init": float(hyper["alpha_init"]),
                    "alpha_exponent": float(hyper["alpha_exponent"])})
    for sch in th["extra_schedules"]:
        out.append({"name": str(sch["name"]), "alpha_init": float(sch["alpha_init"]),
                    "alpha_exponent": float(sch["alpha_exponent"])})
    names = [s["name"] for s in out]
    if not out or len(set(names)) != len(names):
        raise ValueError(f"theory/oql_trace: need >= 1 schedule with unique names, got {names}")
    return out


def theory_spec(config: dict, check: str, env: str | None = None) -> dict:
    """The complete, self-contained description of one theory check (plain JSON data)."""
    th = config["theory"]
    tab = config["tabular"]
    if check == "oql_trace":
        if env not in tab["envs"]:
            raise ValueError(f"unknown tabular environment {env!r}; configured: {sorted(tab['envs'])}")
        hyper = {k: tab["hyper"][k] for k in trace_hyper_keys()}
        t = th["oql_trace"]
        return {"check": check, "env": env, "model": dict(tab["envs"][env]["model"]),
                "hyper": hyper, "schedules": schedules(config), "seed": int(th["seed"]),
                "steps": int(t["steps"]), "snapshot_every": int(t["snapshot_every"]),
                "orders": [int(n) for n in t["orders"]]}
    if check == "bonus_taylor":
        t = th["bonus_taylor"]
        return {"check": check, "seed": int(th["seed"]), "n_members": int(tab["hyper"]["n_members"]),
                "gammas": [float(g) for g in t["gammas"]], "etas": dict(t["etas"]),
                "eta_fit_max": float(t["eta_fit_max"]), "n_ensembles": int(t["n_ensembles"]),
                "value_std": float(t["value_std"])}
    if check == "obe_operator":
        t = th["obe_operator"]
        return {"check": check, "seed": int(th["seed"]),
                "envs": {e: dict(b["model"]) for e, b in tab["envs"].items()},
                "n_members": int(tab["hyper"]["n_members"]),
                "etas": sorted({float(tab["hyper"]["eta"]), *map(float, t["extra_etas"])}),
                "n_pairs": int(t["n_pairs"]), "families": list(t["families"]),
                "value_std": float(t["value_std"]), "perturbation_std": float(t["perturbation_std"]),
                "tol": float(t["tol"]), "max_iter": int(t["max_iter"]),
                "n_random_inits": int(t["n_random_inits"]),
                "identity_tol": float(t["identity_tol"])}
    raise ValueError(f"unknown theory check {check!r}; known: {list(CHECKS)}")


# --------------------------------------------------------------------------- checking a spec
#: The keys of each check's spec (what :func:`theory_spec` builds) and the kind of each value
#: (:data:`obe.results.inputs.VALUE_KINDS`, the run specs' own check).
SPEC_FIELDS = {
    "oql_trace": {"check": "str", "env": "str", "model": "object", "hyper": "object",
                  "schedules": "[object]", "seed": "seed", "steps": "count",
                  "snapshot_every": "count", "orders": "[int]"},
    "bonus_taylor": {"check": "str", "seed": "seed", "n_members": "count",
                     "gammas": "[positive]", "etas": "object", "eta_fit_max": "positive",
                     "n_ensembles": "count", "value_std": "positive"},
    "obe_operator": {"check": "str", "seed": "seed", "envs": "object", "n_members": "count",
                     "etas": "[nonneg]", "n_pairs": "count", "families": "[str]",
                     "value_std": "positive", "perturbation_std": "positive", "tol": "positive",
                     "max_iter": "count", "n_random_inits": "count", "identity_tol": "positive"},
}
SCHEDULE_FIELDS = {"name": "str", "alpha_init": "positive", "alpha_exponent": "nonneg"}
ETA_GRID_FIELDS = {"min": "positive", "max": "positive", "num": "count"}


def _check_spec(spec: dict, check: str) -> None:
    """:func:`validate_theory_spec` without the wrapping: ValueError/TypeError naming the key."""
    from obe.algorithms.tabular import INERT, TabularHyper
    from obe.environments.tabular import make_model

    what = f"{check} spec"
    check_fields(spec, SPEC_FIELDS[check], what)
    if spec["check"] != check:
        raise ValueError(f"{what}: check is {spec['check']!r}; this command runs {check!r}")
    if check in ("bonus_taylor", "obe_operator") and spec["n_members"] < 2:
        raise ValueError(f"{what}: n_members must be >= 2 (an ensemble), got {spec['n_members']}")
    if check == "oql_trace":
        if any(n < 2 for n in spec["orders"]):
            raise ValueError(f"{what}: orders must be moment orders >= 2, got "
                             f"{_short(spec['orders'])}")
        try:
            make_model(spec["env"], **spec["model"])
        except (ValueError, TypeError) as err:
            raise ValueError(f"{what}: env/model: {err}") from None
        hyper = spec["hyper"]
        check_keys(hyper, trace_hyper_keys(), f"{what}: hyper")
        for key in trace_hyper_keys():
            check_value(hyper[key], "count" if key == "n_members" else "number",
                        f"{what}: hyper: {key}")
        names = []
        for i, sch in enumerate(spec["schedules"]):
            check_fields(sch, SCHEDULE_FIELDS, f"{what}: schedules[{i}]")
            names.append(sch["name"])
            baseline = {k: INERT[k] for k in (*OPTIONS, "alpha_offset")}
            try:  # as trace_spec_run builds it
                TabularHyper.from_relevant("oql", **dict(baseline, **hyper,
                                                         alpha_init=sch["alpha_init"],
                                                         alpha_exponent=sch["alpha_exponent"]))
            except (ValueError, TypeError) as err:
                raise ValueError(f"{what}: hyper/schedules[{i}]: {err}") from None
        if len(set(names)) != len(names):
            raise ValueError(f"{what}: schedules: names must be unique, got {names}")
    elif check == "bonus_taylor":
        check_fields(spec["etas"], ETA_GRID_FIELDS, f"{what}: etas")
        if spec["etas"]["min"] > spec["etas"]["max"]:
            raise ValueError(f"{what}: etas: min ({spec['etas']['min']}) > max "
                             f"({spec['etas']['max']})")
    else:
        if not spec["envs"]:
            raise ValueError(f"{what}: envs must name at least one tabular environment")
        for env, model in spec["envs"].items():
            check_value(model, "object", f"{what}: envs: {env}")
            try:
                make_model(env, **model)
            except (ValueError, TypeError) as err:
                raise ValueError(f"{what}: envs: {env}: {err}") from None
        unknown = sorted(set(spec["families"]) - set(FAMILIES))
        if unknown:
            raise ValueError(f"{what}: families: unknown {unknown}; known: {list(FAMILIES)}")


def validate_theory_spec(spec, check: str, arg: str = "--spec") -> None:
    """Check the run spec of theory check ``check`` before anything runs, as the training
    specs are checked (:func:`obe.training.specs.validate_spec`): exactly the keys
    :func:`theory_spec` builds (:data:`SPEC_FIELDS`), each value of its kind, the model and
    OQL's hyper-parameters as the check will build them. :class:`InputError` naming ``arg``
    and the key otherwise, one line."""
    if check not in SPEC_FIELDS:
        raise ValueError(f"unknown theory check {check!r}; known: {list(CHECKS)}")
    try:
        _check_spec(spec, check)
    except (ValueError, TypeError) as err:
        raise InputError(f"{arg}: {' '.join(str(err).split())}") from None
