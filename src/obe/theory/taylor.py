"""eq. 8: :func:`bonus_taylor`, U against its small-eta expansion on random ensembles; the
leading coefficient is ``eta gamma^2 M_2 / 2`` (M_2 of V'), not ``eta gamma M_2``."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from obe.operators import bonus, central_moment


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
