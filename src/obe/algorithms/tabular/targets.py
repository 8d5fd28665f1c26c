"""OQL maths for one transition in numpy: the split targets of eqs. 9-11 and Definition 1's
shared target (for the reference loop, the theory traces, tests and docs)."""
from __future__ import annotations

from obe.operators import log_mean_exp


# --------------------------------------------------------------------------- OQL maths
def oql_targets(q_tilde_next, q_e_next, r, done, gamma, eta):
    """Targets of the split OQL update for one transition (numpy, for tests and docs).

    Derivation. Definition 1 (with the eta that the paper's typesetting drops
    from the exponent) updates every member with one shared target

        Q_i <- (1 - alpha) Q_i + alpha y,   y = r + (1/eta) log mean_j exp(eta gamma max_a' Q_j(s', a')).

    Write Q_i = Q~_i + Q_E. Updating Q~_i with y~ and Q_E with y_E keeps the
    identity iff y~ + y_E = y. Choosing the unbiased y~ = r + gamma mean_j max_a' Q~_j(s', a')
    (eqs. 9-10) forces

        y_E = (1/eta) log mean_j exp(eta gamma max_a' [Q~_j(s', a') + Q_E(s', a')])
              - gamma mean_j max_a' Q~_j(s', a'),

    i.e. eq. 11 with the exponent read as eta * gamma * max_a'(Q~_k + Q_E), not
    (eta gamma max_a' Q~_k) + Q_E as typeset. By induction from Q_E = 0 the split
    reproduces Definition 1 exactly. A terminal s' has no future: y~ = r, y_E = 0.

    ``q_tilde_next``: (M, A) Q~(s', .); ``q_e_next``: (A,) Q_E(s', .).
    Returns (y~, y_E).
    """
    if done:
        return float(r), 0.0
    v_opt = gamma * (q_tilde_next + q_e_next[None, :]).max(axis=1)   # (M,)
    v_tilde = gamma * q_tilde_next.max(axis=1)                      # (M,)
    return float(r + v_tilde.mean()), float(log_mean_exp(v_opt, eta) - v_tilde.mean())


def definition1_target(q_next, r, done, gamma, eta):
    """Definition 1's shared target y for one transition; ``q_next``: (M, A) Q(s', .)."""
    if done:
        return float(r)
    return float(r + log_mean_exp(gamma * q_next.max(axis=1), eta))
