"""The theory checks as data: which checks exist, the readings and ensemble families they
compare, and the run spec of each check built from the validated config (:func:`theory_spec`)."""
from __future__ import annotations

from obe.algorithms.tabular import OPTIONAL, OPTIONS, RELEVANT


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
        # only what OQL reads besides the alpha schedule (that is in `schedules`), so that an
        # unrelated change (say BQL's mask) reruns nothing here
        # the trace implements the baseline reading only (per-visit rate, episode head, vote):
        # the reading options stay out of its spec and take their baseline values
        oql_keys = sorted(RELEVANT["oql"] - {"alpha_init", "alpha_exponent"} - set(OPTIONS)
                          - {"alpha_offset"} - set(OPTIONAL))
        hyper = {k: tab["hyper"][k] for k in oql_keys}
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
