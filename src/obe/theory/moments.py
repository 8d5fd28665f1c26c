"""eq. 12 and the bonus against visits: :func:`moment_scaling_table` compares the n-th central
moment of the updated cell after an update with ``(1 - alpha)^n`` times the moment before (from
the traces of :mod:`obe.theory.trace`); :func:`bonus_visits_table`: the second moment of a cell
after N visits against ``prod_i (1 - alpha_i)^2`` of its initial one, and the bonus U of eq. 7
against the visit count."""
from __future__ import annotations

import numpy as np
import pandas as pd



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
