"""The deep readings' table and report section (obe.analysis.deep_readings) on hand-made run
tables whose answers are known."""
import numpy as np
import pandas as pd
import pytest

from obe import results
from obe.analysis import deep_readings as dr

SEEDS = list(range(1000, 1010))
META = {"bdqn_baseline": {"algo": "bdqn", "source": "paper", "reason": "the grid's run"},
        "odqn_up": {"algo": "odqn", "source": "ours", "reason": "better", "control": "odqn_same"},
        "odqn_down": {"algo": "odqn", "source": "ours", "reason": "worse",
                      "control": "odqn_same"},
        "odqn_same": {"algo": "odqn", "source": "ours", "reason": "noise"},
        "bdqn_other": {"algo": "bdqn", "source": "authors", "reason": "per step",
                       "control": "bdqn_baseline"}}


def _run(algo, curve_of_seed, reached_of_seed, steps=(0, 100, 200), seeds=SEEDS):
    rows = []
    for s in seeds:
        for t in steps:
            rows.append((s, t, results.EVAL_RETURN, curve_of_seed(s, t)))
        rows.append((s, steps[-1], results.STEPS_TO_MAX, steps[-1]))
        rows.append((s, steps[-1], results.MAX_REACHED, float(reached_of_seed(s))))
    df = pd.DataFrame(rows, columns=["seed", "step", "metric", "value"])
    return df.assign(env="taxi", algo=algo)


def _runs():
    rng = np.random.default_rng(0)
    noise = {s: rng.normal(0, 2.0) for s in SEEDS}
    base = lambda s, t: noise[s] + t / 100  # noqa: E731
    return {
        "bdqn_baseline": _run("bdqn", base, lambda s: s % 5 == 0),
        "odqn_up": _run("odqn", lambda s, t: base(s, t) + 1.0 + 0.01 * (s % 3), lambda s: True),
        "odqn_down": _run("odqn", lambda s, t: base(s, t) - 2.0, lambda s: False),
        "odqn_same": _run("odqn", lambda s, t: base(s, t) + (0.3 if s % 2 else -0.3),
                          lambda s: s % 2 == 0),
        "bdqn_other": _run("bdqn", base, lambda s: s % 5 == 0),
    }


def test_scores_differences_and_verdicts():
    t = dr.readings_table(_runs(), META, "bdqn_baseline", 0.95).set_index("reading")
    assert list(t.index) == list(META)
    assert t.loc["bdqn_baseline", "verdict"] == dr.BASELINE_WORD
    assert t.loc["odqn_up", "verdict"] == dr.ABOVE and t.loc["odqn_down", "verdict"] == dr.BELOW
    assert t.loc["odqn_same", "verdict"] == dr.NO_DIFFERENCE
    assert t.loc["bdqn_other", "delta"] == 0 and t.loc["bdqn_other", "verdict"] == dr.NO_DIFFERENCE
    assert t.loc["odqn_down", "delta"] == pytest.approx(-2.0)
    # paired over seeds: the baseline's seed noise cancels, so the CI is tight around +1.01
    assert t.loc["odqn_up", "delta_high"] - t.loc["odqn_up", "delta_low"] < 0.05
    assert t.loc["odqn_up", "curve_low"] < t.loc["bdqn_baseline", "curve_high"]  # unpaired overlap
    assert t.loc["bdqn_baseline", "saw_max"] == pytest.approx(0.2)
    assert t.loc["odqn_up", "saw_max"] == 1.0 and t.loc["odqn_down", "saw_max"] == 0.0
    assert t.loc["odqn_down", "final"] == pytest.approx(np.mean([v for v in
                                                                 _noise_final("odqn_down")]))
    assert (t.n == len(SEEDS)).all()


def _noise_final(name):
    df = _runs()[name]
    ev = df[(df.metric == results.EVAL_RETURN) & (df.step == 200)]
    return ev.value.to_numpy()


def test_section_answers_from_the_table():
    runs = _runs()
    t = dr.readings_table(runs, META, "bdqn_baseline", 0.95)
    yes = dr.section_markdown(t, 0.95, "bdqn_baseline", "../figures/fig_deep_readings.png")
    assert yes.startswith("**Yes.**") and "1 of 3 ODQN readings" in yes and "odqn_up" in yes
    assert "fig_deep_readings.png" in yes
    without = {k: v for k, v in runs.items() if k != "odqn_up"}
    no = dr.section_markdown(dr.readings_table(without, META, "bdqn_baseline", 0.95), 0.95,
                             "bdqn_baseline", None)
    assert no.startswith("**No.**") and "closest is odqn_same" in no
    md = dr.table_markdown(t, 0.95, 200, 15.0, "bdqn_baseline")
    assert sum(line.startswith("| ") for line in md.splitlines()) == len(META) + 1
    assert "saw 15" in md


def test_unpaired_seeds_are_refused():
    runs = _runs()
    runs["odqn_up"] = runs["odqn_up"][runs["odqn_up"].seed != 1003]
    with pytest.raises(ValueError, match="pairs the same seeds"):
        dr.readings_table(runs, META, "bdqn_baseline", 0.95)


def test_curves_per_reading_and_step():
    c = dr.readings_curves(_runs(), 0.95)
    g = c[(c.reading == "odqn_down") & (c.step == 100)].iloc[0]
    assert g.n == len(SEEDS) and g.algo == "odqn" and g.ci_low < g["mean"] < g.ci_high
    assert len(c) == len(META) * 3


def test_each_reading_against_its_control():
    """The control columns pair a reading with the one it differs from by its own change: the
    difference is the reading's curve minus its control's per seed, with its own verdict; a
    reading without a control (or whose control is not run) has none."""
    runs = _runs()
    t = dr.readings_table(runs, META, "bdqn_baseline", 0.95).set_index("reading")
    # odqn_up - odqn_same per seed: +1 + 0.01 (s % 3) -/+ 0.3 by parity: mean known exactly
    want = np.mean([1.0 + 0.01 * (s % 3) - (0.3 if s % 2 else -0.3) for s in SEEDS])
    assert t.loc["odqn_up", "control"] == "odqn_same"
    assert t.loc["odqn_up", "delta_control"] == pytest.approx(want)
    assert t.loc["odqn_up", "verdict_control"] == dr.ABOVE
    assert t.loc["odqn_down", "verdict_control"] == dr.BELOW
    assert t.loc["bdqn_other", "delta_control"] == 0
    assert t.loc["bdqn_other", "verdict_control"] == dr.NO_DIFFERENCE
    assert t.loc["odqn_same", "control"] == "" and np.isnan(t.loc["odqn_same", "delta_control"])
    without = {k: v for k, v in runs.items() if k != "odqn_same"}  # the control not run
    t2 = dr.readings_table(without, META, "bdqn_baseline", 0.95).set_index("reading")
    assert t2.loc["odqn_up", "control"] == "" and t2.loc["odqn_up", "verdict_control"] == ""
    sec = dr.section_markdown(t.reset_index(), 0.95, "bdqn_baseline", None)
    assert "odqn_up - odqn_same" in sec and "that lower it: odqn_down" in sec
    assert "What no reading explains" not in sec  # odqn_up beats the baseline
    no = dr.section_markdown(t2.reset_index(), 0.95, "bdqn_baseline", None)
    assert "What no reading explains" not in no  # odqn_up still beats it (no control run)
    no_up = {k: v for k, v in runs.items() if k != "odqn_up"}
    sec3 = dr.section_markdown(dr.readings_table(no_up, META, "bdqn_baseline", 0.95), 0.95,
                               "bdqn_baseline", None)
    assert "What no reading explains: none of the single changes tested on ODQN (odqn_down)" \
        in sec3
    bad = dict(META, odqn_same=dict(META["odqn_same"], control="odqn_same"))
    with pytest.raises(ValueError, match="itself"):
        dr.readings_table(runs, bad, "bdqn_baseline", 0.95)
    assert "odqn_same: " in dr.table_markdown(t.reset_index(), 0.95, 200, 15.0, "bdqn_baseline")


def test_an_odqn_reading_beats_bdqn_only_above_bdqn_with_the_same_change():
    """A change that lifts both ensembles (the head drawn every step) puts the ODQN reading
    above the baseline; it beats BDQN only if it is also above the BDQN reading with the same
    overrides."""
    meta = {"bdqn_baseline": {"algo": "bdqn", "source": "paper", "reason": "grid", "common": False,
                              "hyper": {}},
            "bdqn_step": {"algo": "bdqn", "source": "authors", "reason": "step", "common": True,
                          "hyper": {"head_draw": "step"}},
            "odqn_step": {"algo": "odqn", "source": "ours", "reason": "step", "common": True,
                          "hyper": {"head_draw": "step"}},
            "odqn_chi": {"algo": "odqn", "source": "ours", "reason": "chi", "common": True,
                         "hyper": {"chi": 1.0}}}
    rng = np.random.default_rng(1)
    noise = {s: rng.normal(0, 1.0) for s in SEEDS}
    base = lambda s, t: noise[s] + t / 100  # noqa: E731
    runs = {"bdqn_baseline": _run("bdqn", base, lambda s: False),
            "bdqn_step": _run("bdqn", lambda s, t: base(s, t) + 5 + 0.1 * (s % 2), lambda s: True),
            "odqn_step": _run("odqn", lambda s, t: base(s, t) + 4 + 0.1 * (s % 3), lambda s: True),
            "odqn_chi": _run("odqn", lambda s, t: base(s, t) + (0.01 if s % 2 else -0.01),
                             lambda s: False)}
    t = dr.readings_table(runs, meta, "bdqn_baseline", 0.95).set_index("reading")
    assert t.loc["odqn_step", "bdqn_same"] == "bdqn_step" and t.loc["odqn_chi", "bdqn_same"] == ""
    assert t.loc["odqn_step", "verdict"] == dr.ABOVE
    assert t.loc["odqn_step", "verdict_same"] == dr.BELOW
    assert t.loc["bdqn_step", "bdqn_same"] == ""  # only ODQN readings have one
    sec = dr.section_markdown(t.reset_index(), 0.95, "bdqn_baseline", None)
    assert sec.startswith("**No.**") and "but none above BDQN with the same change" in sec
    assert "against bdqn_step (below)" in sec
    assert "Of the ODQN readings, 1 are above the baseline, 0 below and 1 show no" in sec
    # without the BDQN reading of that change, being above the baseline is enough
    alone = {k: v for k, v in runs.items() if k != "bdqn_step"}
    sec2 = dr.section_markdown(dr.readings_table(alone, meta, "bdqn_baseline", 0.95), 0.95,
                               "bdqn_baseline", None)
    assert sec2.startswith("**Yes.**") and "odqn_step" in sec2


def test_a_difference_the_family_does_not_support_is_not_called_above():
    """Issue 35 item 3: a marginal difference whose own 95% CI excludes 0 but whose paired test
    does not survive Holm over the table's differences is 'no difference after Holm'."""
    rng = np.random.default_rng(1)
    noise = {s: rng.normal(0, 2.0) for s in SEEDS}
    base = lambda s, t: noise[s] + t / 100  # noqa: E731
    jitter = {s: rng.normal(0, 1.0) for s in SEEDS}
    centred = {s: jitter[s] - np.mean(list(jitter.values())) for s in SEEDS}
    shift = 2.5 * np.std(list(centred.values()), ddof=1) / np.sqrt(len(SEEDS))  # t = 2.5, p ~ 0.03
    runs = {"bdqn_baseline": _run("bdqn", base, lambda s: False),
            "odqn_up": _run("odqn", lambda s, t: base(s, t) + shift + centred[s], lambda s: True)}
    meta = {"bdqn_baseline": META["bdqn_baseline"],
            "odqn_up": {"algo": "odqn", "source": "ours", "reason": "marginal"}}
    for k in range(4):  # four readings with no difference: the family has five tests
        runs[f"bdqn_noise{k}"] = _run("bdqn", lambda s, t, k=k: base(s, t)
                                      + 0.5 * centred[SEEDS[(SEEDS.index(s) + k + 1) % 10]],
                                      lambda s: False)
        meta[f"bdqn_noise{k}"] = {"algo": "bdqn", "source": "ours", "reason": "noise"}
    t = dr.readings_table(runs, meta, "bdqn_baseline", 0.95).set_index("reading")
    r = t.loc["odqn_up"]
    assert r.delta_low > 0 and r.p < 0.05 <= r.p_holm, (r.p, r.p_holm)
    assert r.verdict == dr.NOT_AFTER_HOLM
    assert (t.loc[[f"bdqn_noise{k}" for k in range(4)], "verdict"] == dr.NO_DIFFERENCE).all()


def test_the_papers_advantage_is_named_on_taxi_only():
    """Issue 34 item 3: the same section on another env names that env, and says that no change
    produces "the advantage the paper reports" only on Taxi (the paper reports one there; on
    Acrobot it reports nearly identical curves)."""
    no_up = {k: v for k, v in _runs().items() if k != "odqn_up"}
    t = dr.readings_table(no_up, META, "bdqn_baseline", 0.95)
    taxi = dr.section_markdown(t, 0.95, "bdqn_baseline", "fig.png")
    acrobot = dr.section_markdown(t, 0.95, "bdqn_baseline", "fig.png", "Acrobot",
                                  "figures/table_deep_readings_acrobot.md")
    assert "the advantage the paper reports for ODQN on Taxi" in taxi
    assert "advantage the paper reports" not in acrobot
    assert "Deep readings on Acrobot: learning curves" in acrobot
    assert "`figures/table_deep_readings_acrobot.md`" in acrobot
    assert "Deep readings on Acrobot" in dr.table_markdown(t, 0.95, 200, 0.0, "bdqn_baseline",
                                                           "Acrobot")
