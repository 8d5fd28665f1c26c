"""The permutation tests of obe.analysis.homogeneity (issue 34 item 2) on groups whose answer is
known: one distribution gives large p values, a shifted group a small one."""
import numpy as np
import pandas as pd
import pytest
from scipy import stats

from obe.analysis.homogeneity import _chi2, fisher_2x2, homogeneity


def _scores(groups):
    rows = []
    for name, (saw, curve) in groups.items():
        rows += [{"group": name, "algo": "odqn", "seed": i, "curve": c, "saw_max": bool(s)}
                 for i, (s, c) in enumerate(zip(saw, curve))]
    return pd.DataFrame(rows)


def test_the_chi_square_is_pearsons():
    a, b = np.array([1, 1, 0, 0, 0.]), np.array([1, 0, 0, 0, 0, 0.])
    table = [[2, 3], [1, 5]]
    assert _chi2(a, b) == pytest.approx(stats.chi2_contingency(table, correction=False)[0])


def test_exchangeable_groups_are_not_rejected_and_a_shifted_one_is():
    rng = np.random.default_rng(0)
    same = {f"g{k}": (rng.random(20) < 0.3, rng.normal(0, 1, 20)) for k in range(5)}
    h = homogeneity(_scores(same), 2000, 0)
    assert h.p_saw_max > 0.05 and h.p_curve > 0.05
    assert list(h.groups.n) == [20] * 5
    shifted = dict(same, g5=(np.ones(20, bool), rng.normal(3, 1, 20)))
    h = homogeneity(_scores(shifted), 2000, 0)
    assert h.p_saw_max < 0.01 and h.p_curve < 0.01


def test_the_tests_are_seeded():
    rng = np.random.default_rng(1)
    groups = {f"g{k}": (rng.random(20) < 0.2, rng.normal(0, 1, 20)) for k in range(3)}
    a, b = (homogeneity(_scores(groups), 500, 7) for _ in range(2))
    assert (a.p_saw_max, a.p_curve) == (b.p_saw_max, b.p_curve)


def test_one_group_is_refused():
    with pytest.raises(ValueError, match="two groups"):
        homogeneity(_scores({"g": ([True, False], [0.0, 1.0])}), 100, 0)


def test_fisher_of_the_issue():
    """Issue 34: 7 of 20 against 9 of 100 is Fisher p ~ 0.006."""
    assert fisher_2x2(7, 20, 9, 100) == pytest.approx(0.0056, abs=5e-4)


def test_the_rank_sum_statistic_is_kruskal_wallis_h():
    """The vectorized statistic orders permutations as H does: H is recovered from it exactly,
    ties included."""
    from obe.analysis.homogeneity import _rank_sum, kruskal_from_rank_sum

    groups = [np.array([0.0, 0.0, 1.5, 2.0]), np.array([0.0, 3.0, 3.0]), np.array([5.0, 1.5])]
    ranks = stats.rankdata(np.concatenate(groups))
    ranked = np.split(ranks, np.cumsum([len(g) for g in groups])[:-1])
    h = kruskal_from_rank_sum(_rank_sum(*ranked), ranks)
    assert h == pytest.approx(stats.kruskal(*groups).statistic, rel=1e-12)


def test_holm_adjusts_step_down_and_keeps_the_order():
    from obe.analysis.statistics import holm

    # sorted 0.005, 0.01, 0.03, 0.04 -> 4 x 0.005, 3 x 0.01, 2 x 0.03 and max(1 x 0.04, 0.06)
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])
    with pytest.raises(ValueError, match="holm"):
        holm([0.1, float("nan")])


# --- groups found among run tables by their specs --------------------------------------------

def _run(algo, seeds, hidden=256, jitter=0.0, saw=()):
    """A deep run table of one job: its spec (seeds aside: algo, hidden) in the config column,
    an evaluation curve of two points per seed (seeds 0-9 and 10-19 hold the same curve values)
    and the max-reward rows."""
    import json

    spec = {"algo": algo, "env": "taxi", "hyper": {"hidden": hidden}, "kind": "deep",
            "seeds": list(seeds)}
    cfg = json.dumps({"algo": algo, "spec": spec})
    rows = []
    for s in seeds:
        for step in (0, 10):
            rows.append(("taxi", algo, s, step, "eval_return", (s * 7 % 10) * 0.01 + step + jitter,
                         cfg))
        rows.append(("taxi", algo, s, 10, "max_reward_reached", float(s in saw), cfg))
        rows.append(("taxi", algo, s, 10, "steps_to_max_reward", 10.0, cfg))
    return pd.DataFrame(rows, columns=["env", "algo", "seed", "step", "metric", "value",
                                       "config"])


def test_groups_are_the_tables_at_the_final_spec_and_a_same_seed_table_is_a_rerun():
    from obe.analysis.homogeneity import seed_groups

    finals = {"final0": _run("odqn", range(0, 4), saw=(1,)),
              "final1": _run("odqn", range(4, 8)),
              "bfinal": _run("bdqn", range(0, 4))}
    others = {"grid_other_width": _run("odqn", range(100, 104), hidden=64),
              "reading": _run("odqn", range(100, 104), saw=(100, 101)),
              "same_again": _run("odqn", range(100, 104), saw=(100, 101)),
              "other_bits": _run("odqn", range(100, 102), jitter=1e-12),
              "bdqn_grid": _run("bdqn", range(100, 104))}
    g = seed_groups(finals, others)
    assert list(g["odqn"].groups) == ["final0", "final1", "reading"]
    assert list(g["bdqn"].groups) == ["bfinal", "bdqn_grid"]
    reruns = {r[0]: r[1:4] for r in g["odqn"].reruns}
    assert reruns == {"same_again": ("reading", 4, 4), "other_bits": ("reading", 0, 2)}


def test_a_table_overlapping_a_group_without_being_its_rerun_is_refused():
    from obe.analysis.homogeneity import seed_groups

    finals = {"final0": _run("odqn", range(0, 4))}
    with pytest.raises(ValueError, match="overlap"):
        seed_groups(finals, {"half": _run("odqn", range(2, 6))})
    with pytest.raises(ValueError, match="differ in their spec"):
        seed_groups(dict(finals, final1=_run("odqn", range(4, 8), hidden=64)), {})


def test_the_table_tests_each_algorithm_and_corrects_the_family():
    from obe.analysis.homogeneity import (homogeneity_markdown, homogeneity_table,
                                          seed_groups)

    finals = {"final0": _run("odqn", range(0, 10), saw=range(0, 10)),
              "final1": _run("odqn", range(10, 20), saw=()),
              "bfinal": _run("bdqn", range(0, 10), saw=range(0, 10)),
              "bfinal1": _run("bdqn", range(10, 20), saw=range(10, 20))}
    t = homogeneity_table({"taxi": seed_groups(finals, {})}, 2000, 0)
    tests = t[t.kind == "test"]
    # BDQN: every seed saw the maximum, so only its curve is tested; ODQN both scores
    assert sorted(zip(tests.algo, tests.name)) == [
        ("bdqn", "curve means (Kruskal-Wallis)"),
        ("odqn", "curve means (Kruskal-Wallis)"),
        ("odqn", "seeds that saw the maximum reward (chi-square)")]
    saw = tests[tests.name.str.startswith("seeds")].iloc[0]
    assert saw.p < 0.01 and saw.p_holm == pytest.approx(min(1.0, 3 * saw.p))
    md = homogeneity_markdown(t, 0.05)
    assert "rejected" in md and "One family of 3 tests" in md


def test_the_section_leads_with_the_rejections():
    from obe.analysis.homogeneity import homogeneity_section, homogeneity_table, seed_groups

    finals = {"final0": _run("odqn", range(0, 10), saw=range(0, 10)),
              "final1": _run("odqn", range(10, 20), saw=())}
    t = homogeneity_table({"taxi": seed_groups(finals, {})}, 2000, 0)
    lead = homogeneity_section(t, 0.05).splitlines()[0]
    assert lead.startswith("1 of 2 homogeneity tests reject") and "taxi ODQN, seeds" in lead
    assert homogeneity_section(t, 0.0001).startswith("0 of 2 homogeneity tests reject")


def test_groups_that_all_score_alike_are_named_so_not_as_one_group():
    from obe.analysis.homogeneity import homogeneity_section, homogeneity_table, seed_groups

    finals = {"final0": _run("dqn", range(0, 10), saw=range(0, 10)),
              "final1": _run("dqn", range(10, 20), saw=range(10, 20))}
    one = {"final0": _run("odqn", range(0, 10))}
    for runs, want in ((finals, "2 groups whose seeds all score alike"), (one, "one group")):
        t = homogeneity_table({"taxi": seed_groups(runs, {})}, 500, 0)
        # curves equal across the groups too, so no test: both cases name why
        t = t[~((t.kind == "test") & t.name.str.startswith("curve"))]
        assert want in homogeneity_section(t, 0.05)
