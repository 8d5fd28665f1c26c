"""The theory checks of Sec. II (obe.theory): eq. 12, the eqs. 9-11 identity, U >= 0, the eq. 8
coefficient, the contraction and the fixed point of the optimistic Bellman operator."""
import dataclasses
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from obe.theory.specs import FAMILIES, theory_spec
from obe.theory.taylor import bonus_taylor, taylor_fit_table
from obe.theory.moments import bonus_visits_table, moment_scaling_table, predicted_moment_ratio
from obe.theory.operator import (contraction_table, expected_next_values, expected_reward,
                                 fixed_point_table, identity_table, optimistic_bellman)
from obe.theory.trace import oql_trace
from obe.algorithms.tabular import TabularHyper, reference_run
from obe.environments.tabular import TabularMDP, chain, frozen_lake
from obe.operators import bonus, central_moment

ROOT = Path(__file__).resolve().parents[2]
ORDERS = (2, 3, 4)


def hyper(alpha_init=0.5, alpha_exponent=0.3, eta=10.0, M=10):
    return TabularHyper(algo="oql", n_members=M, eta=eta, init_mean=0.0, init_std=2.0,
                        init_value=0.0, alpha_init=alpha_init, alpha_exponent=alpha_exponent,
                        epsilon_init=1.0, epsilon_exponent=0.5, bootstrap_prob=1.0)


def random_mdp(seed=0, S=6, A=3, K=3, gamma=0.9, terminal=(5,)):
    """A tiny random MDP with stochastic transitions and a terminal state."""
    rng = np.random.default_rng(seed)
    ns = rng.integers(0, S, size=(S, A, K))
    prob = rng.dirichlet(np.ones(K), size=(S, A))
    rew = rng.normal(0, 1, size=(S, A, K))
    term = np.zeros(S, bool)
    term[list(terminal)] = True
    start = np.full(S, 1.0 / S)
    return TabularMDP("random", ns, prob, rew, term, start, 20, gamma, float(rew.max()))


@pytest.fixture(scope="module")
def traces():
    """Short OQL traces on two envs for an alpha < 1 schedule and the alpha_1 = 1 schedule."""
    out = {}
    for env, model in (("chain", chain(10, gamma=0.9)), ("frozenlake", frozen_lake(gamma=0.99))):
        for name, (a0, p) in {"half": (0.5, 0.3), "config": (1.0, 0.3)}.items():
            res = oql_trace(model, hyper(a0, p), seed=1, n_steps=600, orders=ORDERS,
                                   snapshot_every=200)
            for df in res.values():
                df.insert(0, "eta", 10.0)
                df.insert(0, "alpha_exponent", p)
                df.insert(0, "alpha_init", a0)
                df.insert(0, "schedule", name)
                df.insert(0, "env", env)
            out[(env, name)] = res
    return {k: pd.concat([r[k] for r in out.values()], ignore_index=True)
            for k in ("updates", "cells", "identity")}


# --------------------------------------------------------------------------- eq. 12
@pytest.mark.parametrize("n", ORDERS)
def test_shared_target_scales_central_moments_exactly(n):
    rng = np.random.default_rng(n)
    for _ in range(50):
        q = rng.normal(0, 2, size=10)                  # (M,) members of one cell
        y, alpha = rng.normal(0, 5), rng.uniform(0.01, 0.99)
        after = q + alpha * (y - q)                    # Definition 1: one target for all members
        np.testing.assert_allclose(central_moment(after, n),
                                   (1 - alpha) ** n * central_moment(q, n), rtol=1e-9, atol=1e-14)


@pytest.mark.parametrize("options", [{}, {"head_draw": "step"}, {"oql_policy": "mean"}])
def test_trace_follows_reference_run(options):
    """The trace is reference_run's run: the same transitions, counts and rates step by step
    (the behaviour options too, which a loop of the trace's own would have to copy), and the
    same final tables."""
    model = chain(10, gamma=0.9)
    h = dataclasses.replace(hyper(0.5, 0.3), **options)
    res = oql_trace(model, h, seed=7, n_steps=400, orders=ORDERS)
    steps = []
    q_ref, q_e_ref, _, _ = reference_run(h, model, 7, 400, observer=steps.append)
    up = res["updates"]
    assert len(up) == len(steps) == 400
    for col in ("step", "s", "a", "alpha", "done"):
        assert up[col].tolist() == [getattr(ev, col) for ev in steps], col
    assert (up.n == up.groupby(["s", "a"]).cumcount() + 1).all()     # visits, this one included
    last = res["cells"][res["cells"].step == 400].sort_values(["s", "a"])
    np.testing.assert_array_equal(last.q_e.to_numpy(), q_e_ref.ravel())
    np.testing.assert_array_equal(last.m2.to_numpy(), central_moment(q_ref, 2, axis=0).ravel())


@pytest.mark.parametrize("options", [{"alpha_counter": "member_update"},
                                     {"qe_terminal": "continuing"}, {"qe_init": 1.0}])
def test_trace_refuses_readings_its_side_tables_do_not_follow(options):
    """The Definition-1 and typeset tables take the visit's rate and start at Q_E = 0."""
    h = dataclasses.replace(hyper(0.5, 0.3), **options)
    with pytest.raises(ValueError, match="baseline"):
        oql_trace(chain(10, gamma=0.9), h, seed=7, n_steps=10)


def test_moment_scaling_law_holds_for_alpha_below_one(traces):
    tab = moment_scaling_table(traces["updates"], ORDERS, 1e-6, 1e-3, 1e-8)
    half = tab[tab.schedule == "half"]
    assert set(half.n) == set(ORDERS) and len(half) == 2 * 2 * len(ORDERS)
    assert (half.checked > 20).all()
    assert (half.verdict == "holds").all()
    assert (half.max_standardized_error < 1e-8).all()
    assert (half.max_rel_error < 1e-6).all()
    assert (half[half.n != 3].max_rel_error < 1e-8).all()


def test_config_schedule_collapses_members_on_first_visit(traces):
    tab = moment_scaling_table(traces["updates"], ORDERS, 1e-6, 1e-3, 1e-8)
    cfg = tab[tab.schedule == "config"]
    assert (cfg.checked == 0).all()
    assert (cfg.max_collapse_residual < 1e-25).all()
    assert cfg.verdict.str.startswith("trivial").all()


def test_second_moment_follows_the_product_law(traces):
    tab = bonus_visits_table(traces["updates"], traces["cells"], 1e-6, 1e-8)
    half = tab[tab.schedule == "half"]
    assert (half.verdict == "holds").all() and (half.max_n_checked >= 10).all()
    # the bonus shrinks with visits (rank correlation over visited cells)
    assert (tab.spearman_u_vs_n.dropna() <= 0).all()
    assert (tab[tab.env == "frozenlake"].spearman_u_vs_n < 0).all()


def test_predicted_moment_ratio():
    np.testing.assert_allclose(predicted_moment_ratio([0, 1, 2, 3], 0.5, 0.0, 2),
                               [1, 0.25, 0.0625, 0.015625])
    assert predicted_moment_ratio([1, 5], 1.0, 0.3, 2)[0] == 0.0


# --------------------------------------------------------------------------- eqs. 9-11
def test_identity_split_equals_definition1(traces):
    tab = identity_table(traces["updates"], traces["identity"])
    ours = tab[tab.reading == "max_inside"]
    assert (ours.max_abs_error_updated_cells < 1e-10).all()
    assert (ours.max_abs_error_full_tables < 1e-10).all()
    # eq. 11 as typeset (Q_E outside the max over a') does not keep the identity
    assert (tab[tab.reading != "max_inside"].max_abs_error_full_tables > 1e-3).all()


# --------------------------------------------------------------------------- U >= 0
def test_bonus_is_nonnegative(traces):
    rng = np.random.default_rng(0)
    x = rng.normal(0, 3, size=(500, 10))
    for eta in (1e-6, 1e-2, 1.0, 10.0, 1e4):
        assert (bonus(x, eta, axis=1) >= 0).all()
    assert (traces["updates"].u_sample >= 0).all()
    assert (traces["cells"].u_model >= 0).all()


# --------------------------------------------------------------------------- eq. 8
def test_eq8_leading_coefficient_is_one_half_not_one():
    gammas = (0.5, 0.9, 0.99)
    data = bonus_taylor(10, gammas, np.logspace(-4, -2, 9), 40, 2.0, seed=0)
    fit = taylor_fit_table(data, 1e-2)
    assert np.allclose(fit.c1_mean, 0.5, atol=1e-4)
    assert (fit.max_abs_err_c1 < 1e-3).all()
    # eq. 8 as printed, U = eta gamma M_2, would be c1 = 1/gamma; in its units we get gamma/2
    assert (np.abs(fit.c1_mean - 1 / fit.gamma) > 0.4).all()
    np.testing.assert_allclose(fit.paper_coef_mean, fit.gamma / 2, atol=1e-4)
    # the next term: eta^2 gamma^3 M_3 / 6
    assert (fit.max_abs_err_c2 < 0.05).all()


def _bonus_decimal(x, eta, digits=60):
    """U = (1/eta) log mean exp(eta x) - mean x in 60-digit decimal arithmetic: the reference."""
    from decimal import Decimal, localcontext

    with localcontext() as ctx:
        ctx.prec = digits
        xs, e = [Decimal(t) for t in x], Decimal(eta)
        mean = sum(xs) / len(xs)
        lme = (sum((e * t).exp() for t in xs) / len(xs)).ln() / e
        return float(lme - mean)


def test_eq8_bonus_is_exact_to_a_few_ulps_at_every_eta():
    """The table's U (eq. 7) against 60-digit arithmetic: within 1e-13 relative from eta = 1e-6
    to 1e3. The direct form LME(x) - mean(x) (obe.operators.bonus) loses ~1/eta of it to
    cancellation (~1e-7 at eta = 1e-4), and those digits are where hosts differ."""
    from obe.theory.taylor import _bonus

    rng = np.random.default_rng(3)
    worst_direct = 0.0
    for x in rng.normal(0.0, 2.0, size=(20, 10)):
        for eta in (1e-6, 1e-4, 1e-2, 1.0, 30.0, 1e3):
            ref = _bonus_decimal(x.tolist(), eta)
            assert abs(_bonus(x.tolist(), eta) / ref - 1) < 1e-13, (x, eta)
            worst_direct = max(worst_direct, abs(float(bonus(x, eta)) / ref - 1))
    assert worst_direct > 1e-10  # the reference can tell the cancellation apart


def test_eq8_two_column_fit_matches_lapack():
    from obe.theory.taylor import _lstsq2

    rng = np.random.default_rng(4)
    eta = np.logspace(-4, -2, 21)
    X = np.stack([eta, eta ** 2], 1)
    for _ in range(20):
        y = X @ rng.normal(size=2) + rng.normal(scale=1e-3, size=eta.size)
        want = np.linalg.lstsq(X, y, rcond=None)[0]
        got = _lstsq2(eta.tolist(), (eta ** 2).tolist(), y.tolist())
        np.testing.assert_allclose(got, want, rtol=1e-9)


def test_eq8_eta_grid_is_the_log_grid_with_exact_ends():
    from obe.theory.taylor import eta_grid

    grid = eta_grid({"min": 1.0e-4, "max": 100.0, "num": 61})
    np.testing.assert_allclose(grid, np.logspace(-4, 2, 61), rtol=1e-14)
    assert grid[0] == 1e-4 and grid[20] == 1e-2 and grid[-1] == 100.0  # the fit's edge is on it


# --------------------------------------------------------------------------- OBE operator
@pytest.fixture(scope="module")
def small_models():
    return {"chain": chain(8, gamma=0.9), "random": random_mdp(0), "random2": random_mdp(1, S=8)}


def test_contraction_ratio_at_most_gamma(small_models):
    tab = contraction_table(small_models, 5, [0.1, 10.0, 1000.0], list(FAMILIES),
                                   30, 2.0, 1e-3, seed=0)
    assert tab.holds.all()
    assert (tab.max_ratio <= tab.gamma + 1e-9).all()
    # the bound is attained: a common shift Q' = Q + c moves T by exactly gamma c (no terminal)
    shift = tab[(tab.env == "chain") & (tab.family == "shift")]
    np.testing.assert_allclose(shift.max_ratio, 0.9, atol=1e-9)


def test_obe_fixed_point_with_identical_members_is_value_iteration(small_models):
    tab = fixed_point_table(small_models, 4, [0.1, 10.0], 2.0, 1e-11, 5000, 1, seed=0)
    assert tab.holds.all()
    ident = tab[tab.init == "identical"]
    assert (ident.one_step_vs_bellman < 1e-12).all()
    assert (tab.spread_after_one_step == 0).all()      # T(Q) is the same for every member
    assert (tab.max_abs_diff_to_vi < 1e-8).all()
    assert (tab.ratio_violations == 0).all()


def test_optimistic_operator_limits():
    model = random_mdp(2)
    rng = np.random.default_rng(0)
    q = rng.normal(0, 1, size=(6, model.n_states, model.n_actions))
    v = expected_next_values(q, model)
    r_bar = expected_reward(model)
    lo = optimistic_bellman(q, model, 1e-8)[0]
    hi = optimistic_bellman(q, model, 1e8)[0]
    np.testing.assert_allclose(lo, r_bar + model.gamma * v.mean(0), atol=1e-6)   # eta -> 0: mean
    np.testing.assert_allclose(hi, r_bar + model.gamma * v.max(0), atol=1e-6)    # eta -> inf: max


# --------------------------------------------------------------------------- config and CLI
def merged_config():
    config = yaml.safe_load((ROOT / "config/config.yaml").read_text())
    if "theory" not in config:
        config.update(yaml.safe_load((ROOT / "config/theory_fragment.yaml").read_text()))
    return config


def test_fragment_validates_against_merged_schema(tmp_path):
    from obe.errors import ConfigError
    from obe.workflow.config import validate

    schema = yaml.safe_load((ROOT / "config/schema.yaml").read_text())
    if "theory" not in schema["properties"]:
        schema["properties"].update(yaml.safe_load(
            (ROOT / "config/theory_schema_fragment.yaml").read_text()))
        schema["required"].append("theory")
    path = tmp_path / "schema.yaml"
    path.write_text(yaml.safe_dump(schema))
    config = merged_config()
    validate(config, "merged", schema_path=path)
    bad = json.loads(json.dumps(config))
    bad["theory"]["oql_trace"]["stepz"] = 1
    with pytest.raises(ConfigError, match="stepz"):
        validate(bad, "bad", schema_path=path)


def test_specs_are_plain_json():
    config = merged_config()
    for env in config["tabular"]["envs"]:
        spec = theory_spec(config, "oql_trace", env)
        assert json.loads(json.dumps(spec)) == spec
        assert [s["name"] for s in spec["schedules"]][0] == "config"
        assert set(spec["hyper"]) == {"n_members", "eta", "init_mean", "init_std"}
    for check in ("bonus_taylor", "obe_operator"):
        spec = theory_spec(config, check)
        assert json.loads(json.dumps(spec)) == spec
    assert config["tabular"]["hyper"]["eta"] in theory_spec(config, "obe_operator")["etas"]
    with pytest.raises(ValueError, match="unknown theory check"):
        theory_spec(config, "nope")


def test_every_spec_the_config_gives_passes_its_check():
    """What theory_spec builds from the config and from the smoke overlay is what the commands
    accept (validate_theory_spec), for every check and env."""
    from obe.theory.specs import validate_theory_spec
    from obe.workflow.config import load_config

    for config in (merged_config(), load_config(ROOT / "config/config.yaml",
                                                ROOT / "config/smoke.yaml")):
        for env in config["tabular"]["envs"]:
            validate_theory_spec(theory_spec(config, "oql_trace", env), "oql_trace")
        for check in ("bonus_taylor", "obe_operator"):
            validate_theory_spec(theory_spec(config, check), check)


@pytest.mark.parametrize("check, change, named", [
    ("bonus_taylor", {"seed": None}, "missing key(s) ['seed']"),
    ("bonus_taylor", {"extra": 1}, "unknown key(s) ['extra']"),
    ("bonus_taylor", {"seed": "0"}, "seed must be an integer >= 0, got '0'"),
    ("bonus_taylor", {"gammas": [0.5, "x"]}, "gammas[1] must be a finite number > 0"),
    ("bonus_taylor", {"gammas": []}, "gammas must be a non-empty list"),
    ("bonus_taylor", {"etas": {"min": 1e-3, "max": 1.0}}, "etas: missing key(s) ['num']"),
    ("bonus_taylor", {"etas": {"min": 1.0, "max": 1e-3, "num": 3}}, "etas: min (1.0) > max"),
    ("bonus_taylor", {"n_members": 1}, "n_members must be >= 2"),
    ("bonus_taylor", {"value_std": True}, "value_std must be a finite number > 0, got true"),
    ("bonus_taylor", {"check": "obe_operator"}, "check is 'obe_operator'"),
    ("oql_trace", {"hyper": {"eta": 1.0}}, "hyper: missing key(s)"),
    ("oql_trace", {"hyper": {"eta": "x", "init_mean": 0, "init_std": 1, "n_members": 3}},
     "hyper: eta must be a finite number"),
    ("oql_trace", {"schedules": [{"name": "a", "alpha_init": 0.5}]},
     "schedules[0]: missing key(s) ['alpha_exponent']"),
    ("oql_trace", {"schedules": [{"name": "a", "alpha_init": 2.0, "alpha_exponent": 0.0}]},
     "alpha schedule invalid"),
    ("oql_trace", {"orders": [1, 2]}, "orders must be moment orders >= 2"),
    ("oql_trace", {"model": {"n_statez": 5}}, "n_statez"),
    ("oql_trace", {"env": "nowhere"}, "unknown tabular environment 'nowhere'"),
    ("obe_operator", {"families": ["independent", "nope"]}, "families: unknown ['nope']"),
    ("obe_operator", {"envs": {"chain": "x"}}, "envs: chain must be a JSON object"),
    ("obe_operator", {"max_iter": 0}, "max_iter must be an integer >= 1, got 0"),
])
def test_bad_spec_is_one_line_naming_the_key(check, change, named):
    from obe.errors import InputError
    from obe.theory.specs import validate_theory_spec

    config = merged_config()
    spec = theory_spec(config, check, "chain" if check == "oql_trace" else None)
    for key, value in change.items():
        if value is None:
            del spec[key]
        else:
            spec[key] = value
    with pytest.raises(InputError) as err:
        validate_theory_spec(spec, check, "--spec")
    text = str(err.value)
    assert text.startswith(f"--spec: {check} spec: ") and "\n" not in text
    assert named in text, text
    with pytest.raises(InputError, match="a JSON object"):
        validate_theory_spec([spec], check)


def test_cli_writes_tables_and_figures(tmp_path):
    from obe.cli import main

    config = merged_config()
    spec = theory_spec(config, "oql_trace", "chain")
    spec.update(steps=300, snapshot_every=100, model={"n_states": 10, "gamma": 0.9})
    t = tmp_path
    main(["theory", "trace", "--spec", json.dumps(spec), "--updates", f"{t}/u.csv.gz",
          "--cells", f"{t}/c.csv.gz", "--identity", f"{t}/i.csv.gz"])
    floors = ["--orders", "2", "3", "4", "--spread-floor", "1e-6", "--standardized-floor", "1e-3"]
    main(["theory", "moment-table", "--updates", f"{t}/u.csv.gz", *floors, "--rel-tol", "1e-8",
          "--csv", f"{t}/m.csv", "--md", f"{t}/m.md"])
    main(["theory", "moment-figure", "--updates", f"{t}/u.csv.gz", *floors, "--out", f"{t}/m.png"])
    main(["theory", "visits-table", "--updates", f"{t}/u.csv.gz", "--cells", f"{t}/c.csv.gz",
          "--spread-floor", "1e-6", "--rel-tol", "1e-8", "--csv", f"{t}/v.csv",
          "--md", f"{t}/v.md"])
    tspec = theory_spec(config, "bonus_taylor")
    tspec.update(n_ensembles=5, etas={"min": 1e-3, "max": 10.0, "num": 9})
    main(["theory", "taylor", "--spec", json.dumps(tspec), "--data", f"{t}/t.csv.gz"])
    main(["theory", "taylor-table", "--data", f"{t}/t.csv.gz", "--eta-fit-max", "1e-2",
          "--csv", f"{t}/t.csv", "--md", f"{t}/t.md"])
    ospec = theory_spec(config, "obe_operator")
    ospec.update(envs={"chain": {"n_states": 6, "gamma": 0.8}}, n_pairs=3, n_random_inits=1,
                 etas=[10.0])
    main(["theory", "obe-operator", "--spec", json.dumps(ospec), "--updates", f"{t}/u.csv.gz",
          "--identity", f"{t}/i.csv.gz", "--csv", f"{t}/o.csv", "--md", f"{t}/o.md"])
    moments = pd.read_csv(t / "m.csv")
    assert set(moments.n) == {2, 3, 4} and set(moments.schedule) >= {"config"}
    op = pd.read_csv(t / "o.csv")
    assert op.as_expected.all()
    assert "identity Q~ + Q_E = Q (eqs. 9-11 vs Def. 1)" in set(op.check)
    for name in ("m.md", "v.md", "t.md", "o.md"):
        text = (t / name).read_text()
        header = text.splitlines()[0]
        assert text.splitlines()[1].count("|") == header.count("|") - header.count("\\|")
    assert (t / "m.png").stat().st_size > 1000
