"""The optimistic Bellman operator and the eqs. 9-11 identity: :func:`optimistic_bellman`,
:func:`contraction_table` (max-norm contraction on random pairs of ensembles),
:func:`fixed_point_table` (the fixed point of optimistic value iteration against value
iteration) and :func:`identity_table` (``Q~ + Q_E`` against a Definition-1 table updated on the
transitions :func:`obe.theory.trace.oql_trace` recorded)."""
from __future__ import annotations

import numpy as np
import pandas as pd

from obe.environments.tabular import TabularMDP
from obe.operators import check_eta, log_mean_exp
from obe.theory.specs import FAMILIES, READINGS, ROUNDING_SLACK


# --------------------------------------------------------------------------- model helpers
def expected_next_values(q: np.ndarray, model: TabularMDP) -> np.ndarray:
    """``V'_m(s, a) = sum_s' P(s'|s, a) max_a' Q_m(s', a')`` (Problem 1); a terminal s' is worth 0.

    ``q``: (M, S, A) -> (M, S, A).
    """
    v = q.max(axis=2)                                                  # (M, S)
    w = model.prob * (~model.terminal)[model.next_state]               # (S, A, K)
    return (v[:, model.next_state] * w[None]).sum(-1)                  # (M, S, A)


def expected_reward(model: TabularMDP) -> np.ndarray:
    """``R-bar(s, a)`` (S, A)."""
    return (model.prob * model.reward).sum(-1)


# --------------------------------------------------------------------------- OBE operator
def optimistic_bellman(q: np.ndarray, model: TabularMDP, eta: float, r_bar=None) -> np.ndarray:
    """Optimistic Bellman operator (eq. 4 with Problem 1's V'): (M, S, A) -> (M, S, A).

    ``T(Q)_i(s, a) = R(s, a) + (1/eta) log mean_m exp(eta gamma V'_m(s, a))`` -- the same for
    every member i.
    """
    eta = check_eta(eta)
    r_bar = expected_reward(model) if r_bar is None else r_bar
    x = model.gamma * expected_next_values(q, model)                   # (M, S, A)
    t = r_bar + log_mean_exp(x, eta, axis=0)                           # (S, A)
    return np.broadcast_to(t, q.shape).copy()


def bellman(q1: np.ndarray, P: np.ndarray, r_bar: np.ndarray, cont: np.ndarray, gamma: float):
    """Ordinary optimal Bellman operator (eq. 1) on dense ``P[s, a, s']``: (S, A) -> (S, A)."""
    return r_bar + gamma * P @ (cont * q1.max(axis=1))


def value_iteration(model: TabularMDP, tol: float, max_iter: int):
    """Q* by value iteration on the dense model; returns (Q*, iterations)."""
    P, r_bar = model.dense()
    cont = (~model.terminal).astype(float)
    q = np.zeros_like(r_bar)
    for it in range(1, max_iter + 1):
        q_new = bellman(q, P, r_bar, cont, model.gamma)
        if np.abs(q_new - q).max() <= tol:
            return q_new, it
        q = q_new
    raise RuntimeError(f"value iteration did not reach tol={tol} in {max_iter} iterations")


def optimistic_value_iteration(model: TabularMDP, q0: np.ndarray, eta: float, tol: float,
                               max_iter: int):
    """Iterate the optimistic operator from ``q0`` (M, S, A).

    Returns (Q, iterations, max successive-difference ratio, violations): for a
    gamma-contraction every ratio ``||Q_{k+1} - Q_k|| / ||Q_k - Q_{k-1}||`` is <= gamma;
    ``violations`` counts the ratios above gamma by more than float64 rounding of the
    differences (:data:`ROUNDING_SLACK` eps ||Q|| / ||Q_k - Q_{k-1}||).
    """
    r_bar = expected_reward(model)
    eps = np.finfo(float).eps
    q, prev_diff, worst, violations = q0, None, 0.0, 0
    for it in range(1, max_iter + 1):
        q_new = optimistic_bellman(q, model, eta, r_bar)
        diff = np.abs(q_new - q).max()
        if prev_diff is not None and prev_diff > 0:
            ratio = diff / prev_diff
            slack = ROUNDING_SLACK * eps * (np.abs(q_new).max() + np.abs(q).max()) / prev_diff
            if ratio - model.gamma > slack:
                violations += 1
            if slack < 1e-6:                   # report ratios whose rounding is negligible
                worst = max(worst, ratio)
        if diff <= tol:
            return q_new, it, worst, violations
        q, prev_diff = q_new, diff
    raise RuntimeError(f"optimistic value iteration did not reach tol={tol} in {max_iter} iterations")


def random_pair(family: str, shape, value_std: float, perturbation_std: float,
                rng: np.random.Generator):
    """A pair of ensembles (Q, Q') of one family of :data:`FAMILIES`."""
    scale = value_std * 10.0 ** rng.uniform(-1, 1)
    q = rng.normal(0.0, scale, size=shape)
    if family == "independent":
        return q, rng.normal(0.0, scale, size=shape)
    if family == "perturbation":
        return q, q + rng.normal(0.0, perturbation_std * scale, size=shape)
    if family == "shift":                       # Q' = Q + c: ratio gamma wherever no terminal
        return q, q + rng.normal(0.0, scale)
    if family == "member_shift":                # Q'_m = Q_m + c_m: LME is not shift-equivariant
        return q, q + rng.normal(0.0, scale, size=(shape[0], 1, 1))
    raise ValueError(f"unknown pair family {family!r}; known: {list(FAMILIES)}")


def contraction_table(models: dict, n_members: int, etas, families, n_pairs: int,
                      value_std: float, perturbation_std: float, seed: int) -> pd.DataFrame:
    """``||TQ - TQ'||_inf / ||Q - Q'||_inf`` on random pairs, per (env, eta, family)."""
    rows = []
    for env_i, (env, model) in enumerate(models.items()):
        r_bar = expected_reward(model)
        shape = (n_members, model.n_states, model.n_actions)
        for eta_i, eta in enumerate(etas):
            for fam_i, fam in enumerate(families):
                rng = np.random.default_rng(
                    np.random.SeedSequence([int(seed), 4, env_i, eta_i, fam_i]))
                ratios, slack = np.empty(n_pairs), np.empty(n_pairs)
                for p in range(n_pairs):
                    q1, q2 = random_pair(fam, shape, value_std, perturbation_std, rng)
                    t1 = optimistic_bellman(q1, model, eta, r_bar)
                    t2 = optimistic_bellman(q2, model, eta, r_bar)
                    den = np.abs(q1 - q2).max()
                    ratios[p] = np.abs(t1 - t2).max() / den
                    # float64 rounding of the two operator evaluations, relative to the distance
                    slack[p] = ROUNDING_SLACK * np.finfo(float).eps * (
                        np.abs(t1).max() + np.abs(t2).max()) / den
                excess = ratios - model.gamma
                rows.append({"env": env, "eta": eta, "family": fam, "pairs": n_pairs,
                             "gamma": model.gamma, "max_ratio": float(ratios.max()),
                             "mean_ratio": float(ratios.mean()), "min_ratio": float(ratios.min()),
                             "max_excess_over_gamma": float(excess.max()),
                             "holds": bool((excess <= slack).all())})
    return pd.DataFrame(rows)


def fixed_point_table(models: dict, n_members: int, etas, value_std: float, tol: float,
                      max_iter: int, n_random_inits: int, seed: int) -> pd.DataFrame:
    """Optimistic VI from identical and from non-identical random ensembles vs value iteration."""
    rows = []
    for env_i, (env, model) in enumerate(models.items()):
        q_star, it_vi = value_iteration(model, tol, max_iter)
        shape = (n_members, model.n_states, model.n_actions)
        P, r_bar = model.dense()
        cont = (~model.terminal).astype(float)
        # both iterations stop at a successive difference <= tol: each is within tol g / (1 - g)
        bound = 2 * tol * model.gamma / (1 - model.gamma)
        for eta_i, eta in enumerate(etas):
            rng = np.random.default_rng(np.random.SeedSequence([int(seed), 5, env_i, eta_i]))
            for init in range(n_random_inits):
                base = rng.normal(0.0, value_std, size=shape[1:])
                for kind, q0 in (("identical", np.broadcast_to(base, shape).copy()),
                                 ("random", rng.normal(0.0, value_std, size=shape))):
                    q, it, worst, viol = optimistic_value_iteration(model, q0, eta, tol, max_iter)
                    t0 = optimistic_bellman(q0, model, eta)
                    diff = float(np.abs(q - q_star[None]).max())
                    rows.append({
                        "env": env, "eta": eta, "init": kind, "init_seed": init,
                        "gamma": model.gamma, "iterations": it, "vi_iterations": it_vi,
                        # identical members: one application is exactly the ordinary BE (eq. 1)
                        "one_step_vs_bellman": (float(np.abs(t0 - bellman(base, P, r_bar, cont,
                                                                          model.gamma)).max())
                                                if kind == "identical" else np.nan),
                        "spread_after_one_step": float(np.ptp(t0, axis=0).max()),
                        "max_successive_ratio": worst, "ratio_violations": viol,
                        "member_spread": float(np.ptp(q, axis=0).max()),
                        "max_abs_diff_to_vi": diff, "bound": bound, "holds": diff <= bound})
    return pd.DataFrame(rows)


# --------------------------------------------------------------------------- eqs. 9-11
def identity_table(updates: pd.DataFrame, identity: pd.DataFrame) -> pd.DataFrame:
    """Max |Q_i - (Q~_i + Q_E)| per (env, schedule, reading) over recorded transitions and tables."""
    rows = []
    keys = ["env", "schedule"]
    for key, g in updates.groupby(keys, sort=False):
        idn = identity[(identity.env == key[0]) & (identity.schedule == key[1])]
        for rd in READINGS:
            rows.append(dict(zip(keys, key)) | {
                "eta": float(g.eta.iloc[0]), "reading": rd, "transitions": len(g),
                "max_abs_error_updated_cells": float(g[f"id_{rd}"].max()),
                "max_abs_error_full_tables": float(idn[idn.reading == rd].max_abs_error.max())})
    return pd.DataFrame(rows)


def obe_operator_table(contraction: pd.DataFrame, fixed: pd.DataFrame, identity: pd.DataFrame,
                       identity_tol: float) -> pd.DataFrame:
    """All operator-level checks in one long table: ``check, env, eta, setting, n, measured,
    bound, holds``."""
    rows = []
    for r in contraction.itertuples():
        rows.append({"check": "contraction ratio (sup norm) of T", "env": r.env, "eta": r.eta,
                     "setting": f"pairs: {r.family}", "n": r.pairs, "measured": r.max_ratio,
                     "bound": r.gamma, "holds": r.holds,
                     "detail": f"mean {r.mean_ratio:.4f}, min {r.min_ratio:.4f}"})
    for (env, eta), g in fixed.groupby(["env", "eta"], sort=False):
        gamma = g.gamma.iloc[0]
        ident = g[g.init == "identical"]
        for check, col, sub, bound in (
                ("identical members: T(Q) = BE(Q) after one step", "one_step_vs_bellman", ident,
                 identity_tol),
                ("members identical after one application", "spread_after_one_step", g, 0.0),
                ("OVI successive-difference ratio", "max_successive_ratio", g, gamma),
                ("OVI fixed point = VI Q* (identical init)", "max_abs_diff_to_vi", ident,
                 g.bound.iloc[0]),
                ("OVI fixed point = VI Q* (random init)", "max_abs_diff_to_vi", g[g.init == "random"],
                 g.bound.iloc[0])):
            val = float(sub[col].max())
            ok = (int(sub.ratio_violations.sum()) == 0 if col == "max_successive_ratio"
                  else val <= bound)
            detail = f"OVI iterations {int(sub.iterations.min())}-{int(sub.iterations.max())}"
            if col == "max_successive_ratio":
                detail += (f"; {int(sub.ratio_violations.sum())} ratios above gamma beyond "
                           "float64 rounding")
            rows.append({"check": check, "env": env, "eta": eta, "setting": f"{len(sub)} inits",
                         "n": len(sub), "measured": val, "bound": bound, "holds": bool(ok),
                         "detail": detail})
    for r in identity.itertuples():
        val = max(r.max_abs_error_updated_cells, r.max_abs_error_full_tables)
        rows.append({"check": "identity Q~ + Q_E = Q (eqs. 9-11 vs Def. 1)", "env": r.env,
                     "eta": r.eta, "setting": f"eq. 11 {r.reading}, alpha {r.schedule}",
                     "n": r.transitions, "measured": val, "bound": identity_tol,
                     "holds": bool(val <= identity_tol),
                     "detail": "max over updated cells and full tables"
                     + ("" if r.reading == "max_inside" else "; typeset reading: expected to fail")})
    df = pd.DataFrame(rows)
    # every check is a claim expected to hold, except the typeset readings of eq. 11 (erratum)
    df.insert(df.columns.get_loc("holds") + 1, "as_expected",
              df.holds | df.setting.str.contains("typeset"))
    return df
