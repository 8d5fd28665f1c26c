"""Numerical checks of the analytic claims of Sec. II, as pure functions returning tables.

Each check is data (a run spec built from the validated config by :func:`theory_spec`) plus a
function that returns a pandas table; :mod:`obe.theory_cli` writes the tables and draws them.

* eq. 12  -- :func:`oql_trace` runs OQL with per-update instrumentation and
  :func:`moment_scaling_table` compares the n-th central moment of the updated cell after
  the update with ``(1 - alpha)^n`` times the moment before.
* bonus vs visits -- :func:`bonus_visits_table`: the second moment of a cell after N visits
  against ``prod_i (1 - alpha_i)^2`` of its initial one, and the bonus U of eq. 7 against the
  visit count.
* eq. 8  -- :func:`bonus_taylor`: U against its small-eta expansion on random ensembles;
  the leading coefficient is ``eta gamma^2 M_2 / 2`` (M_2 of V'), not ``eta gamma M_2``.
* OBE operator -- :func:`optimistic_bellman`, :func:`contraction_table`,
  :func:`fixed_point_table`: max-norm contraction on random pairs of ensembles and the fixed
  point of optimistic value iteration against value iteration.
* eqs. 9-11 vs Definition 1 -- :func:`identity_table` (from the recorded transitions of
  :func:`oql_trace`): ``Q~ + Q_E`` against a Definition-1 table updated on the same transitions.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .algorithms.tabular import (INERT, OPTIONAL, OPTIONS, RELEVANT, U_HEAD, U_START, U_TIE,
                                 U_TRANS, TabularHyper, definition1_target, init_tables,
                                 oql_targets, seed_streams)
from .environments.tabular import TabularMDP, make_model
from .operators import bonus, central_moment, check_eta, log_mean_exp

__all__ = [
    "CHECKS", "READINGS", "FAMILIES", "theory_spec", "schedules",
    "oql_trace", "trace_spec_run", "predicted_moment_ratio", "moment_points",
    "moment_scaling_table", "bonus_visits_table", "m2_product_points", "visit_bins",
    "bonus_by_visits", "bonus_taylor", "eta_grid", "taylor_fit_table", "expected_reward",
    "expected_next_values", "optimistic_bellman", "bellman", "value_iteration",
    "optimistic_value_iteration", "random_pair", "contraction_table", "fixed_point_table",
    "identity_table",
]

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


# --------------------------------------------------------------------------- eq. 12 trace
def predicted_moment_ratio(n_visits, alpha_init: float, alpha_exponent: float, order: int = 2):
    """``prod_{i=1..N} (1 - alpha_i)^order`` with ``alpha_i = alpha_init i^-alpha_exponent``."""
    n_visits = np.asarray(n_visits, dtype=np.int64)
    top = int(n_visits.max()) if n_visits.size else 0
    i = np.arange(1, top + 1, dtype=float)
    alpha = np.minimum(alpha_init * i ** -alpha_exponent, 1.0)
    with np.errstate(divide="ignore"):                                 # alpha = 1: log 0 = -inf -> 0
        logs = np.concatenate([[0.0], np.cumsum(order * np.log1p(-alpha))])
    return np.exp(logs[n_visits])


def _moments(x: np.ndarray, orders) -> list[float]:
    d = x - x.mean()
    return [float(np.mean(d ** n)) for n in orders]


def _split_alt_target(q_t_next, q_e_next, r, done, gamma, eta, reading):
    """(y~, y_E) of eq. 11 read as typeset, with a' bound to each member's ``argmax Q~_k(s', .)``.

    ``typeset_literal``: ``(1/eta) log mean_k exp(eta gamma max Q~_k + Q_E(s', a'_k))``;
    ``typeset_scaled``: ``(1/eta) log mean_k exp(eta gamma [max Q~_k + Q_E(s', a'_k)])``;
    both minus ``gamma mean_k max Q~_k``.
    """
    if done:
        return float(r), 0.0
    v_tilde = gamma * q_t_next.max(axis=1)                             # (M,)
    q_e_at = q_e_next[q_t_next.argmax(axis=1)]                         # (M,) Q_E(s', a'_k)
    if reading == "typeset_literal":
        x = v_tilde + q_e_at / eta                                     # eta x = eta gamma max Q~ + Q_E
    elif reading == "typeset_scaled":
        x = v_tilde + gamma * q_e_at
    else:
        raise ValueError(f"unknown reading {reading!r}")
    return float(r + v_tilde.mean()), float(log_mean_exp(x, eta) - v_tilde.mean())


def oql_trace(model: TabularMDP, hyper: TabularHyper, seed: int, n_steps: int,
              orders=(2, 3, 4), snapshot_every: int | None = None) -> dict[str, pd.DataFrame]:
    """Run OQL like :func:`obe.algorithms.tabular.reference_run` and record every update.

    The trajectory (initial tables, behaviour, transitions) is exactly reference_run's for the
    same seed. Alongside the split tables (Q~, Q_E) it keeps, on the same transitions, a
    Definition-1 table ``Q_i`` and one split per alternative reading of eq. 11
    (:data:`READINGS`).

    Returns three tables:

    * ``updates``: one row per step: ``step, s, a, n`` (visits of (s, a) including this one),
      ``alpha, done, m2_init`` (cell's M_2 at t = 0), ``u_sample`` (eq. 7 with the sampled s',
      on Q = Q~ + Q_E before the update), and for ``qty`` in (``qtilde``, ``q``):
      ``{qty}_m{n}_before``, ``{qty}_m{n}_after`` and ``{qty}_scale`` (max |member| before or
      after); ``id_{reading}``: max_i |Q_i - (Q~_i + Q_E)| on the updated cell after the update.
    * ``cells``: snapshots every ``snapshot_every`` steps and at the end, one row per (s, a):
      ``n, m2, m2_init, q_e, u_model`` (eq. 7 with the model's expected V', Problem 1).
    * ``identity``: per snapshot and reading, the max abs error over all cells.
    """
    if hyper.algo != "oql":
        raise ValueError(f"oql_trace needs algo 'oql', got {hyper.algo!r}")
    orders = tuple(sorted({int(n) for n in orders} | {2}))          # M_2 is always needed (floors)
    gamma, eta = model.gamma, hyper.eta
    init_rng, rng = seed_streams(seed)
    q, q_e = init_tables(hyper, model, init_rng)                       # (M, S, A), (S, A)
    M, S, A = q.shape
    q_def = q.copy()                                                   # Definition 1 (Q_E = 0 at t=0)
    alts = {rd: (q.copy(), q_e.copy()) for rd in READINGS[1:]}
    m2_init = central_moment(q, 2, axis=0)                             # (S, A)
    n_sa = np.zeros((S, A), np.int64)
    start_cum = np.cumsum(model.start)
    start_cum[-1] = 1.0
    cum = model.cum_prob
    need_reset, s, head, t_ep = True, 0, 0, 0
    snap = snapshot_every or n_steps

    def argmax_tie(row, u):
        ties = np.flatnonzero(row == row.max())
        return int(ties[min(int(u * len(ties)), len(ties) - 1)])

    rec = {k: [] for k in ("step", "s", "a", "n", "alpha", "done", "m2_init", "u_sample")}
    for qty in ("qtilde", "q"):
        for n in orders:
            rec[f"{qty}_m{n}_before"], rec[f"{qty}_m{n}_after"] = [], []
        rec[f"{qty}_scale"] = []
    for rd in READINGS:
        rec[f"id_{rd}"] = []
    cells, ident = [], []

    def snapshot(step):
        q_full = q + q_e[None]
        u_model = bonus(gamma * expected_next_values(q_full, model), eta, axis=0)   # eq. 7
        ss, aa = np.meshgrid(np.arange(S), np.arange(A), indexing="ij")
        cells.append(pd.DataFrame({
            "step": step, "s": ss.ravel(), "a": aa.ravel(), "n": n_sa.ravel(),
            "m2": central_moment(q, 2, axis=0).ravel(), "m2_init": m2_init.ravel(),
            "q_e": q_e.ravel(), "u_model": u_model.ravel()}))
        for rd in READINGS:
            qt, qe = (q, q_e) if rd == "max_inside" else alts[rd]
            ident.append({"step": step, "reading": rd,
                          "max_abs_error": float(np.abs(q_def - (qt + qe[None])).max())})

    snapshot(0)
    for t in range(n_steps):
        u = rng.random(hyper.n_slots)
        if need_reset:
            s = int(min(np.searchsorted(start_cum, u[U_START], side="right"), S - 1))
            head = min(int(u[U_HEAD] * M), M - 1)
            t_ep, need_reset = 0, False
        a = argmax_tie(q[head, s] + q_e[s], u[U_TIE])                  # pi_o of Sec. II-A d)
        k = int(min(np.searchsorted(cum[s, a], u[U_TRANS], side="right"), cum.shape[-1] - 1))
        s2, r = int(model.next_state[s, a, k]), float(model.reward[s, a, k])
        done = bool(model.terminal[s2])
        n_sa[s, a] += 1
        alpha = hyper.alpha_init * (n_sa[s, a] + hyper.alpha_offset) ** (-hyper.alpha_exponent)

        before_t = q[:, s, a].copy()
        before_q = before_t + q_e[s, a]
        u_sample = 0.0 if done else float(bonus(gamma * (q[:, s2] + q_e[s2][None]).max(axis=1), eta))
        # the artifact's split (eqs. 9-11) ...
        y_t, y_e = oql_targets(q[:, s2], q_e[s2], r, done, gamma, eta)
        q[:, s, a] += alpha * (y_t - q[:, s, a])
        q_e[s, a] += alpha * (y_e - q_e[s, a])
        # ... Definition 1 on the same transition ...
        y_def = definition1_target(q_def[:, s2], r, done, gamma, eta)
        q_def[:, s, a] += alpha * (y_def - q_def[:, s, a])
        # ... and the typeset readings of eq. 11
        for rd, (qt, qe) in alts.items():
            ya, yb = _split_alt_target(qt[:, s2], qe[s2], r, done, gamma, eta, rd)
            qt[:, s, a] += alpha * (ya - qt[:, s, a])
            qe[s, a] += alpha * (yb - qe[s, a])

        after_t = q[:, s, a]
        after_q = after_t + q_e[s, a]
        rec["step"].append(t + 1)
        rec["s"].append(s)
        rec["a"].append(a)
        rec["n"].append(int(n_sa[s, a]))
        rec["alpha"].append(alpha)
        rec["done"].append(done)
        rec["m2_init"].append(float(m2_init[s, a]))
        rec["u_sample"].append(u_sample)
        for qty, b, af in (("qtilde", before_t, after_t), ("q", before_q, after_q)):
            for n, mb, ma in zip(orders, _moments(b, orders), _moments(af, orders)):
                rec[f"{qty}_m{n}_before"].append(mb)
                rec[f"{qty}_m{n}_after"].append(ma)
            rec[f"{qty}_scale"].append(float(max(np.abs(b).max(), np.abs(af).max())))
        for rd in READINGS:
            qt, qe = (q, q_e) if rd == "max_inside" else alts[rd]
            rec[f"id_{rd}"].append(float(np.abs(q_def[:, s, a] - (qt[:, s, a] + qe[s, a])).max()))

        t_ep += 1
        if done or t_ep >= model.horizon:
            need_reset = True
        s = s2
        if (t + 1) % snap == 0 or t + 1 == n_steps:
            if not cells or cells[-1].step.iloc[0] != t + 1:
                snapshot(t + 1)
    updates = pd.DataFrame(rec)
    return {"updates": updates, "cells": pd.concat(cells, ignore_index=True),
            "identity": pd.DataFrame(ident)}


def trace_spec_run(spec: dict) -> dict[str, pd.DataFrame]:
    """Run an ``oql_trace`` spec: every schedule on the spec's env; tables carry env and schedule."""
    model = make_model(spec["env"], **spec["model"])
    out = {"updates": [], "cells": [], "identity": []}
    for sch in spec["schedules"]:
        baseline = {k: INERT[k] for k in (*OPTIONS, "alpha_offset")}
        h = dict(baseline, **spec["hyper"], alpha_init=sch["alpha_init"],
                 alpha_exponent=sch["alpha_exponent"])
        hyper = TabularHyper.from_relevant("oql", **h)
        res = oql_trace(model, hyper, spec["seed"], spec["steps"], spec["orders"],
                        spec["snapshot_every"])
        for key, df in res.items():
            df.insert(0, "eta", hyper.eta)
            df.insert(0, "alpha_exponent", sch["alpha_exponent"])
            df.insert(0, "alpha_init", sch["alpha_init"])
            df.insert(0, "schedule", sch["name"])
            df.insert(0, "env", spec["env"])
            out[key].append(df)
    return {k: pd.concat(v, ignore_index=True) for k, v in out.items()}


def moment_points(updates: pd.DataFrame, orders, spread_floor: float,
                  standardized_floor: float) -> pd.DataFrame:
    """Eq. 12 per update, tidy: one row per (update, quantity, n).

    Columns: ``env, schedule, alpha_init, alpha_exponent, step, n_visits, alpha, quantity, n,
    m_before, m_after, predicted`` (``(1 - alpha)^n m_before``), ``measured_factor``
    (``m_after / m_before``), ``predicted_factor`` (``(1 - alpha)^n``), ``rel_error``
    (``|m_after - predicted| / |predicted|``), ``std_error`` (the same difference over
    ``((1 - alpha)^2 M_2)^(n/2)``, i.e. in units of the predicted spread) and the masks
    ``informative`` / ``checked``.

    An update is *informative* when the cell's members are spread above rounding before it
    (``sqrt(M_2) > spread_floor * scale``) and ``|M_n| > standardized_floor * M_2^(n/2)``
    (an odd moment that is ~0 by symmetry has no meaningful relative error). It is *checked*
    when it is informative and ``alpha < 1``; an ``alpha = 1`` update predicts M_n = 0 (the
    members collapse onto their shared target).
    """
    keys = ["env", "schedule", "alpha_init", "alpha_exponent"]
    frames = []
    alpha = updates.alpha.to_numpy()
    for qty in ("qtilde", "q"):
        m2b = updates[f"{qty}_m2_before"].to_numpy()
        scale = updates[f"{qty}_scale"].to_numpy()
        spread_ok = np.sqrt(np.maximum(m2b, 0.0)) > spread_floor * np.maximum(scale, 1e-300)
        for n in orders:
            mb = updates[f"{qty}_m{n}_before"].to_numpy()
            ma = updates[f"{qty}_m{n}_after"].to_numpy()
            informative = spread_ok & (np.abs(mb) > standardized_floor * np.maximum(m2b, 0) ** (n / 2))
            factor = (1.0 - alpha) ** n
            pred = factor * mb
            with np.errstate(divide="ignore", invalid="ignore"):
                measured = ma / mb
                rel = np.abs(ma - pred) / np.abs(pred)
                std = np.abs(ma - pred) / (factor * m2b ** (n / 2))
            df = updates[keys + ["step", "n", "alpha"]].rename(columns={"n": "n_visits"})
            frames.append(df.assign(quantity=qty, n=n, m_before=mb, m_after=ma, predicted=pred,
                                    measured_factor=measured, predicted_factor=factor,
                                    rel_error=rel, std_error=std, informative=informative,
                                    checked=informative & (alpha < 1.0)))
    return pd.concat(frames, ignore_index=True)


def moment_scaling_table(updates: pd.DataFrame, orders, spread_floor: float,
                         standardized_floor: float, rel_tol: float) -> pd.DataFrame:
    """Eq. 12 per (env, schedule, quantity, n): measured M_n after vs ``(1 - alpha)^n`` M_n before.

    See :func:`moment_points` for the masks. The verdict compares ``max_standardized_error``
    with ``rel_tol`` (an error in units of the predicted spread is what rounding bounds;
    ``max_rel_error`` is also reported, and for n = 3 it is inflated by near-symmetric cells).
    ``alpha = 1`` updates are reported by their residual ``|M_n after| / |M_n before|``.
    """
    pts = moment_points(updates, orders, spread_floor, standardized_floor)
    keys = ["env", "schedule", "alpha_init", "alpha_exponent", "quantity", "n"]
    rows = []
    for key, g in pts.groupby(keys, sort=False):
        chk = g[g.checked]
        coll = g[g.informative & (g.alpha >= 1.0)]
        n_checked = len(chk)
        max_std = float(chk.std_error.max()) if n_checked else np.nan
        rows.append(dict(zip(keys, key)) | {
            "updates": len(g), "alpha_one_updates": int((g.alpha >= 1.0).sum()),
            "informative": int(g.informative.sum()), "checked": n_checked,
            "max_rel_error": float(chk.rel_error.max()) if n_checked else np.nan,
            "median_rel_error": float(chk.rel_error.median()) if n_checked else np.nan,
            "max_standardized_error": max_std,
            "max_collapse_residual": float(coll.measured_factor.abs().max()) if len(coll) else np.nan,
            "verdict": _verdict(n_checked, max_std, rel_tol, bool(len(coll))),
        })
    return pd.DataFrame(rows)


def _verdict(n_checked: int, max_err: float, tol: float, collapsed: bool) -> str:
    if n_checked:
        return "holds" if max_err <= tol else "fails"
    if collapsed:
        return "trivial: alpha = 1 only, members collapse (M_n -> 0)"
    return "vacuous: no informative update"


def bonus_visits_table(updates: pd.DataFrame, cells: pd.DataFrame, spread_floor: float,
                       rel_tol: float) -> pd.DataFrame:
    """Per (env, schedule): M_2 after N visits vs ``prod (1 - alpha_i)^2`` M_2 at t = 0, and U vs n.

    The product law is checked on updates whose member spread is above rounding. ``U`` is eq. 7
    with the model's expected next values (``u_model`` of the final snapshot).
    """
    from scipy.stats import spearmanr

    rows = []
    keys = ["env", "schedule", "alpha_init", "alpha_exponent"]
    finals = cells[cells.step == cells.groupby(keys).step.transform("max")]
    for key, g in updates.groupby(keys, sort=False):
        a_init, a_exp = key[2], key[3]
        pred = predicted_moment_ratio(g.n.to_numpy(), a_init, a_exp, 2) * g.m2_init.to_numpy()
        meas = g.qtilde_m2_after.to_numpy()
        ok = (np.sqrt(np.maximum(meas, 0)) > spread_floor * g.qtilde_scale.to_numpy()) & (pred > 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = np.abs(meas - pred) / pred
        c = finals[(finals[keys[0]] == key[0]) & (finals.schedule == key[1])]
        visited = c[c.n > 0]
        rho = (float(spearmanr(visited.n, visited.u_model).statistic)
               if len(visited) > 2 and visited.u_model.nunique() > 1 else np.nan)
        max_rel = float(rel[ok].max()) if ok.any() else np.nan
        rows.append(dict(zip(keys, key)) | {
            "updates": len(g), "checked": int(ok.sum()),
            "max_n_checked": int(g.n[ok].max()) if ok.any() else 0,
            "max_rel_error_m2_product": max_rel,
            "verdict": ("holds" if max_rel <= rel_tol else "fails") if ok.any() else "vacuous",
            "min_u_sample": float(g.u_sample.min()), "min_u_model": float(c.u_model.min()),
            "cells_visited": int(len(visited)), "cells": int(len(c)),
            "median_u_unvisited": float(c[c.n == 0].u_model.median()) if (c.n == 0).any() else np.nan,
            "median_u_visited": float(visited.u_model.median()) if len(visited) else np.nan,
            "spearman_u_vs_n": rho,
        })
    return pd.DataFrame(rows)


def m2_product_points(updates: pd.DataFrame) -> pd.DataFrame:
    """Per update: ``M_2`` of Q~(s, a) after N visits over its t = 0 value, and the prediction."""
    keys = ["env", "schedule", "alpha_init", "alpha_exponent"]
    frames = []
    for key, g in updates.groupby(keys, sort=False):
        pred = predicted_moment_ratio(g.n.to_numpy(), key[2], key[3], 2)
        frames.append(g[keys + ["step", "n"]].assign(
            measured_ratio=g.qtilde_m2_after.to_numpy() / g.m2_init.to_numpy(),
            predicted_ratio=pred,
            spread_ok=np.sqrt(np.maximum(g.qtilde_m2_after.to_numpy(), 0)) > 0))
    return pd.concat(frames, ignore_index=True)


def visit_bins(n: np.ndarray) -> np.ndarray:
    """Bin index of a visit count: 0 -> 0, 1 -> 1, 2-3 -> 2, 4-7 -> 3, ... (log2 bins)."""
    n = np.asarray(n, dtype=np.int64)
    return np.where(n == 0, 0, np.floor(np.log2(np.maximum(n, 1))).astype(np.int64) + 1)


def bonus_by_visits(cells: pd.DataFrame) -> pd.DataFrame:
    """U (eq. 7, model V') and Q_E against n(s, a), pooled over snapshots, in log2 visit bins."""
    keys = ["env", "schedule"]
    c = cells.assign(bin=visit_bins(cells.n.to_numpy()))
    rows = []
    for (env, sch, b), g in c.groupby(keys + ["bin"], sort=True):
        lo = 0 if b == 0 else 2 ** (b - 1)
        rows.append({"env": env, "schedule": sch, "bin": int(b), "n_low": lo,
                     "n_high": 0 if b == 0 else 2 * lo - 1, "n_mid": float(g.n.mean()),
                     "cells": len(g), "u_median": float(g.u_model.median()),
                     "u_q25": float(g.u_model.quantile(0.25)),
                     "u_q75": float(g.u_model.quantile(0.75)),
                     "u_mean": float(g.u_model.mean()), "q_e_median": float(g.q_e.median())})
    return pd.DataFrame(rows)


# --------------------------------------------------------------------------- eq. 8
def bonus_taylor(n_members: int, gammas, etas, n_ensembles: int, value_std: float,
                 seed: int) -> pd.DataFrame:
    """U (eq. 7) on random ensembles ``V'_m ~ N(0, value_std)`` over a grid of eta and gamma.

    Columns: ``ensemble, gamma, eta, u`` and the moments ``m2, m3, m4`` of V' with the
    candidate expansions ``paper_pred`` (eq. 8 as printed: eta gamma M_2), ``first_order``
    (eta gamma^2 M_2 / 2) and ``second_order`` (first_order + eta^2 gamma^3 M_3 / 6).
    """
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 8]))
    v = rng.normal(0.0, value_std, size=(n_ensembles, n_members))     # (E, M) V'_m
    m2, m3, m4 = (central_moment(v, n, axis=1) for n in (2, 3, 4))
    etas = np.asarray(etas, float)
    frames = []
    for gamma in gammas:
        x = gamma * v                                                    # (E, M) x_m = gamma V'_m
        for eta in etas:
            u = bonus(x, eta, axis=1)                                    # eq. 7
            frames.append(pd.DataFrame({
                "ensemble": np.arange(n_ensembles), "n_members": n_members, "gamma": gamma,
                "eta": eta, "u": u,
                "m2": m2, "m3": m3, "m4": m4,
                "paper_pred": eta * gamma * m2,
                "first_order": eta * gamma ** 2 * m2 / 2,
                "second_order": eta * gamma ** 2 * m2 / 2 + eta ** 2 * gamma ** 3 * m3 / 6}))
    return pd.concat(frames, ignore_index=True)


def eta_grid(spec_etas: dict) -> np.ndarray:
    """The log grid ``{min, max, num}`` of eta values."""
    return np.logspace(math.log10(spec_etas["min"]), math.log10(spec_etas["max"]),
                       int(spec_etas["num"]))


def taylor_fit_table(data: pd.DataFrame, eta_fit_max: float) -> pd.DataFrame:
    """Fit ``U / (gamma^2 M_2) = c1 eta + c2 eta^2`` per ensemble for eta <= eta_fit_max.

    The paper's eq. 8 predicts ``c1 = 1 / gamma`` (U = eta gamma M_2); the expansion of
    ``(1/eta) log mean exp(eta x)`` predicts ``c1 = 1/2``, and ``c2 = gamma M_3 / (6 M_2)``.
    ``paper_coef`` is the fitted slope in the paper's units (U / (eta gamma M_2), claimed 1).
    """
    rows = []
    small = data[data.eta <= eta_fit_max]
    for gamma, g in small.groupby("gamma"):
        c1s, c2_err = [], []
        for _, e in g.groupby("ensemble"):
            y = (e.u / (gamma ** 2 * e.m2)).to_numpy()
            X = np.stack([e.eta.to_numpy(), e.eta.to_numpy() ** 2], 1)
            (c1, c2), *_ = np.linalg.lstsq(X, y, rcond=None)
            c1s.append(c1)
            pred_c2 = gamma * e.m3.iloc[0] / (6 * e.m2.iloc[0])
            c2_err.append(abs(c2 - pred_c2))
        c1s = np.asarray(c1s)
        rows.append({"gamma": gamma, "ensembles": len(c1s), "etas_in_fit": int(g.eta.nunique()),
                     "eta_fit_max": eta_fit_max,
                     "c1_mean": float(c1s.mean()), "c1_min": float(c1s.min()),
                     "c1_max": float(c1s.max()),
                     "c1_predicted": 0.5, "c1_paper": 1.0 / gamma,
                     "paper_coef_mean": float(gamma * c1s.mean()), "paper_coef_claimed": 1.0,
                     "max_abs_err_c1": float(np.abs(c1s - 0.5).max()),
                     "max_abs_err_c2": float(np.max(c2_err))})
    return pd.DataFrame(rows)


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
