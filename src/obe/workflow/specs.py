"""The run spec the config gives each job: seeds and blocks, tabular, sensitivity-reading,
scaling and deep (grid and final) specs, and what the per-seed scores of each half must hold
(:func:`expected_scores`). Run specs are plain, sorted JSON so Snakemake's params are pure and
an unchanged config never triggers a rerun."""
from __future__ import annotations

from obe.catalog import DEEP_ENV_LABEL, with_network
from obe.errors import ConfigError
from obe.workflow.config import (DEEP_READINGS_BASELINE, DEEP_READINGS_ENV, blocks, merge,
                                 seed_list)


def tabular_blocks(config: dict) -> list[int]:
    tab = config["tabular"]
    return list(range(len(blocks(seed_list(tab["seeds"]), tab["block_size"]))))


def _require(what: str, value: str, configured) -> None:
    """ConfigError naming ``what`` unless ``value`` is one of ``configured``."""
    if value not in configured:
        shown = sorted(configured) if isinstance(configured, dict) else list(configured)
        raise ConfigError(f"unknown {what} {value!r}; configured: {shown}")


def _seed_block(seeds: dict, block_size: int, block: int, what: str) -> list[int]:
    """The seeds of block number ``block`` of ``seeds`` cut into ``block_size`` blocks."""
    all_blocks = blocks(seed_list(seeds), block_size)
    if not 0 <= block < len(all_blocks):
        raise ConfigError(f"{what} {block} out of range 0..{len(all_blocks) - 1}")
    return all_blocks[block]


# --------------------------------------------------------------------------- sensitivity readings
def sensitivity_readings(config: dict) -> list[str]:
    """The selected readings, in config order."""
    sens = config["sensitivity"]
    names = list(sens["readings"])
    return names if sens["selected"] == "all" else [n for n in names if n in sens["selected"]]


def reading_config(config: dict, reading: str) -> dict:
    """``config`` with the tabular section as the reading sees it (for one algorithm's runs,
    apply it only if the algorithm is in the reading's ``algorithms``: :func:`reading_spec`)."""
    readings = config["sensitivity"]["readings"]
    _require("sensitivity reading", reading, readings)
    r = readings[reading]
    tab = merge(config["tabular"], {"hyper": r["hyper"]})
    tab["envs"] = {e: dict(b, steps=b["steps"] * r["steps_factor"])
                   for e, b in tab["envs"].items()}
    return dict(config, tabular=tab)


def reading_spec(config: dict, reading: str, env: str, algo: str, block: int) -> dict:
    """The run spec of ``algo`` on ``env`` under ``reading``: the main spec with the reading's
    override where the reading applies to ``algo``, else the main spec itself."""
    readings = config["sensitivity"]["readings"]
    _require("sensitivity reading", reading, readings)
    cfg = reading_config(config, reading) if algo in readings[reading]["algorithms"] else config
    return tabular_spec(cfg, env, algo, block)


def without_defaults(hyper: dict, defaults: dict) -> dict:
    """``hyper`` without the settings that equal their ``defaults``: a setting added after the
    committed runs (a tabular kernel option, :data:`obe.algorithms.tabular.OPTIONAL`; a deep one,
    :data:`SPEC_DEFAULTS`) enters a run spec only off its default, so every earlier spec, and the
    committed tables checked against it, keeps its bytes."""
    return {k: v for k, v in hyper.items() if not (k in defaults and v == defaults[k])}


def tabular_spec(config: dict, env: str, algo: str, block: int) -> dict:
    """The complete, self-contained description of one tabular training job."""
    tab = config["tabular"]
    _require("tabular environment", env, tab["envs"])
    _require("tabular algorithm", algo, tab["algorithms"])
    seeds = _seed_block(tab["seeds"], tab["block_size"], block, "seed block")
    e = tab["envs"][env]
    from obe.algorithms.tabular.hyper import DEFAULTS, OPTIONAL, RELEVANT

    # a setting the config does not give takes the registry's default (obe.catalog)
    available = dict(OPTIONAL, **DEFAULTS[algo], **tab["hyper"], init_value=float(e["oiql_init"]))
    # only what this algorithm reads: an unrelated change (say BQL's mask) reruns nothing else;
    # an option newer than the committed runs only where it differs from its baseline value
    hyper = without_defaults({k: available[k] for k in sorted(RELEVANT[algo])}, OPTIONAL)
    return {
        "kind": "tabular", "env": env, "model": dict(e["model"]), "algo": algo, "hyper": hyper,
        "seeds": seeds, "steps": e["steps"], "eval_every": e["eval_every"],
    }


# --------------------------------------------------------------------------- chain scaling
def scaling_lengths(config: dict) -> list[int]:
    """The chain lengths N of the ``scaling`` section, ascending."""
    return sorted(int(n) for n in config["scaling"]["lengths"])


def scaling_algos(config: dict, n: int) -> list[str]:
    """The tabular algorithms run at chain length ``n``: the section's own ``scaling.algorithms``
    (issue 36: not ``tabular.algorithms``, so adding one to the tabular figures does not retrain
    these runs) except those whose ``scaling.max_n`` is below ``n`` (issue 24)."""
    sc = config["scaling"]
    if "algorithms" not in sc:
        raise ConfigError("scaling/algorithms: missing; list the algorithms the chain-scaling "
                          "runs train (each one of tabular/algorithms)")
    algos = list(sc["algorithms"])
    outside = [a for a in algos if a not in config["tabular"]["algorithms"]]
    if outside:
        raise ConfigError(f"scaling/algorithms: {outside} not in tabular/algorithms "
                          f"{config['tabular']['algorithms']}")
    cap = sc.get("max_n") or {}
    unknown = set(cap) - set(algos)
    if unknown:
        raise ConfigError(f"scaling/max_n: {sorted(unknown)} not in scaling/algorithms")
    return [a for a in algos if int(n) <= int(cap.get(a, n))]


def _scaling_raw_steps(config: dict, n: int) -> float:
    sc = config["scaling"]
    return max(float(sc["budget"]["floor"]), float(sc["budget"]["per_n2"]) * int(n) ** 2)


def scaling_eval_every(config: dict, n: int) -> int:
    """Evaluation period at chain length ``n`` (issue 24): the smallest multiple of
    ``scaling.eval_every`` that gives at most ``scaling.max_evals`` evaluations of the raw budget
    (so ``eval_every`` itself up to N = 100, as the main chain runs; a longer chain's exact
    evaluation costs ~N^2 per call, which would otherwise make it ~N^4 per run). Training does
    not depend on it: the learner's state after t steps is the same for any period (tested)."""
    import math

    sc = config["scaling"]
    base = int(sc["eval_every"])
    return base * max(1, int(math.ceil(_scaling_raw_steps(config, n) / (base * int(sc["max_evals"]))
                                       - 1e-12)))


def scaling_steps(config: dict, n: int) -> int:
    """Training steps at chain length ``n``: ``max(floor, per_n2 * n^2)`` rounded up to a
    multiple of :func:`scaling_eval_every` (the rule and its reason are in config/config.yaml)."""
    import math

    every = scaling_eval_every(config, n)
    return int(math.ceil(_scaling_raw_steps(config, n) / every - 1e-12)) * every


def scaling_spec(config: dict, n: int, algo: str, block: int) -> dict:
    """One chain-scaling job: the main chain job (:func:`tabular_spec`: same seeds, blocks,
    hyper-parameters, OIQL constant and gamma) with ``n_states = n``, the scaling budget and
    evaluation period. The horizon is the chain's default N + 9 (``chain()``), so a
    ``horizon`` set in ``tabular.envs.chain.model`` is not carried over to other lengths."""
    if int(n) not in scaling_lengths(config):
        raise ConfigError(f"unknown scaling chain length {n!r}; configured (scaling/lengths): "
                          f"{scaling_lengths(config)}")
    if "chain" not in config["tabular"]["envs"]:
        raise ConfigError("scaling runs are built from tabular/envs/chain, which is missing")
    if algo not in scaling_algos(config, n):
        raise ConfigError(f"{algo} does not run at chain length {n} (scaling/max_n: "
                          f"{config['scaling'].get('max_n')})")
    spec = tabular_spec(config, "chain", algo, block)
    model = {k: v for k, v in spec["model"].items() if k != "horizon"}
    model["n_states"] = int(n)
    spec.update(model=model, steps=scaling_steps(config, n),
                eval_every=scaling_eval_every(config, n))
    return spec


def scaling_reuses_main(config: dict, n: int, algo: str, block: int) -> bool:
    """True when the scaling job is exactly the main chain job (same spec), so the DAG reads the
    main run instead of training it twice."""
    return ("chain" in config["tabular"]["envs"]
            and scaling_spec(config, n, algo, block) == tabular_spec(config, "chain", algo, block))


def gamma_check_lengths(config: dict) -> list[int]:
    """The chain lengths of ``scaling.gamma_check`` (issue 24's discount check), ascending;
    none when the section has no ``gamma_check``."""
    check = config["scaling"].get("gamma_check") or {}
    return sorted(int(n) for n in check.get("lengths", []))


def gamma_check_algos(config: dict, n: int) -> list[str]:
    """The algorithms of the discount check at length ``n``: ``gamma_check.algorithms`` in
    ``tabular.algorithms`` order, those that also run at ``n`` with the main discount."""
    wanted = set(config["scaling"]["gamma_check"]["algorithms"])
    return [a for a in scaling_algos(config, n) if a in wanted]


def gamma_check_gamma(config: dict, n: int) -> float:
    """The discount of the check at length ``n``: ``1 - discount_c / n`` (the rule and its
    reason are in config/config.yaml)."""
    return 1.0 - float(config["scaling"]["gamma_check"]["discount_c"]) / int(n)


def gamma_check_spec(config: dict, n: int, algo: str, block: int) -> dict:
    """One job of the discount check: the scaling job (:func:`scaling_spec`, same seeds, budget,
    evaluation period) with the chain's ``gamma`` replaced by :func:`gamma_check_gamma`."""
    if int(n) not in gamma_check_lengths(config):
        raise ConfigError(f"unknown gamma-check chain length {n!r}; configured "
                          f"(scaling/gamma_check/lengths): {gamma_check_lengths(config)}")
    if algo not in gamma_check_algos(config, n):
        raise ConfigError(f"{algo} is not in the gamma check at chain length {n} "
                          "(scaling/gamma_check/algorithms)")
    spec = scaling_spec(config, n, algo, block)
    spec["model"] = dict(spec["model"], gamma=gamma_check_gamma(config, n))
    return spec


def deep_envs(config: dict) -> list[str]:
    return list(config["deep"]["envs"])


#: Deep settings left out of the run spec at their default value (issue 22; see
#: :func:`without_defaults`): any other value enters the spec, and Snakemake retrains the jobs
#: it changes.
def _spec_defaults() -> dict:
    from obe.algorithms.deep.hyper import OPTIONAL

    return {"conv_engine": "autograd", "flush_denormals": False, **OPTIONAL}


#: ... and the deep readings' options at today's behaviour (issue 23:
#: :data:`obe.algorithms.deep.hyper.OPTIONAL`).
SPEC_DEFAULTS = _spec_defaults()


def grid_points(config: dict, env: str) -> list[dict]:
    """Every (algo, network, hidden, bootstrap) of the grid search on ``env``: the full
    product, then each ``extend`` entry (one more width for one algo and network) with the
    grid's bootstrap values. DQN has no bootstrap."""
    g = config["deep"]["grid"]

    def boots(algo):
        return g["bootstrap"] if algo != "dqn" else [False]

    points = []
    for algo in g["algorithms"]:
        for network in g["network"][env]:
            for hidden in g["hidden"][env]:
                for boot in boots(algo):
                    points.append({"algo": algo, "network": network, "hidden": int(hidden),
                                   "bootstrap": bool(boot)})
    for ext in g["extend"].get(env, []):
        for boot in boots(ext["algo"]):
            points.append({"algo": ext["algo"], "network": ext["network"],
                           "hidden": int(ext["hidden"]), "bootstrap": bool(boot)})
    return points


def grid_tag(point: dict) -> str:
    """The file stem of a grid point: ``{algo}_{network}_h{hidden}_{boot|noboot}``."""
    return (f"{point['algo']}_{point['network']}_h{point['hidden']}_"
            f"{boot_tag(point['bootstrap'])}")


def boot_tag(bootstrap: bool) -> str:
    return "boot" if bootstrap else "noboot"


def deep_hyper(config: dict, env: str, algo: str, n_steps: int) -> dict:
    """The deep hyper dict of (env, algo): common, then env, then algo settings, and the
    budget. Without ``hidden``/``bootstrap``: those come from the grid point, the grid's
    choice file or the final pin."""
    return without_defaults({**_deep_settings(config, env, algo), "n_steps": int(n_steps)},
                            SPEC_DEFAULTS)


def _deep_settings(config: dict, env: str, algo: str) -> dict:
    """The configured deep settings of (env, algo): common, then env, then algo, defaults kept."""
    d = config["deep"]
    _require("deep environment", env, d["envs"])
    _require("deep algorithm", algo, d["algos"])
    return {**d["common"], **d["envs"][env], **d["algos"][algo]}


def deep_model(config: dict, env: str) -> dict:
    """The environment model's parameters of a deep job: deep Taxi is the tabular Taxi, built
    from ``tabular.envs.taxi.model`` (one definition for both halves); Acrobot has none."""
    if env != "taxi":
        return {}
    tab_envs = config["tabular"]["envs"]
    if "taxi" not in tab_envs:
        raise ConfigError("deep Taxi is built from tabular/envs/taxi/model, which is missing")
    return dict(tab_envs["taxi"]["model"])


def deep_grid_spec(config: dict, env: str, algo: str, network: str, hidden: int,
                   bootstrap: bool) -> dict:
    """One grid-search job: all grid seeds of one (env, algo, network, hidden, bootstrap)."""
    point = {"algo": algo, "network": network, "hidden": int(hidden), "bootstrap": bool(bootstrap)}
    if point not in grid_points(config, env):
        raise ConfigError(f"{point} is not a point of the grid for {env}")
    return _grid_seeds_spec(config, env, point)


def _grid_seeds_spec(config: dict, env: str, point: dict) -> dict:
    """The job of ``point`` (algo, network, hidden, bootstrap) on all grid seeds at the grid's
    budget, with the algorithm's own deep settings (a grid point's and a width point's job)."""
    g = config["deep"]["grid"]
    hyper = dict(deep_hyper(config, env, point["algo"], g["n_steps"]), hidden=point["hidden"],
                 bootstrap=point["bootstrap"])
    return {"kind": "deep", "env": env, "algo": point["algo"],
            "hyper": with_network(hyper, point["network"]), "model": deep_model(config, env),
            "seeds": seed_list(g["seeds"]), "device": config["deep"]["device"]}


def deep_final_block_size(config: dict, env: str) -> int:
    """Seeds per final job of ``env``: ``deep/final/block_size``, one size or one per env."""
    size = config["deep"]["final"]["block_size"]
    return int(size[env]) if isinstance(size, dict) else int(size)


def deep_final_blocks(config: dict, env: str) -> list[int]:
    """The final block numbers of ``env`` (their count depends on the env's block size)."""
    f = config["deep"]["final"]
    return list(range(len(blocks(seed_list(f["seeds"]), deep_final_block_size(config, env)))))


def _with_pin(config: dict, env: str, hyper: dict) -> dict:
    """``hyper`` as a final-style job runs it: unchanged with ``use_grid`` (the grid's choice
    file supplies network, hidden, bootstrap), else with the final runs' pin merged."""
    f = config["deep"]["final"]
    if f["use_grid"]:
        return hyper
    if env not in f["pin"]:
        raise ConfigError(f"deep/final/pin has no entry for {env!r} (use_grid is false)")
    pin = dict(f["pin"][env])
    return with_network(dict(hyper, **pin), pin["network"])


def deep_final_spec(config: dict, env: str, algo: str, block: int) -> dict:
    """One final-run job. With ``use_grid`` the (network, hidden, bootstrap) are *not* in the
    spec: the job reads them from the grid rule's choice file (its input), so the DAG carries
    "pick on the grid seeds, run on the final seeds"."""
    f = config["deep"]["final"]
    seeds = _seed_block(f["seeds"], deep_final_block_size(config, env), block,
                        f"deep seed block of {env}")
    hyper = _with_pin(config, env, deep_hyper(config, env, algo, f["n_steps"]))
    return {"kind": "deep", "env": env, "algo": algo, "hyper": hyper,
            "model": deep_model(config, env),
            "seeds": seeds, "device": config["deep"]["device"]}


# =============================================================================== expectations
def expected_scores(config: dict, half: str, env: str) -> dict:
    """What the per-seed scores of ``env`` must hold under ``config``: env label, algorithms,
    seeds and budget (the Snakefile passes this to the table rules as ``--expect``)."""
    if half == "tabular":
        tab = config["tabular"]
        return {"env": env, "algos": list(tab["algorithms"]), "seeds": seed_list(tab["seeds"]),
                "budget": int(tab["envs"][env]["steps"])}
    final = config["deep"]["final"]
    return {"env": DEEP_ENV_LABEL[env], "algos": list(config["deep"]["algos"]),
            "seeds": seed_list(final["seeds"]), "budget": int(final["n_steps"])}


# =============================================================================== deep readings
# DEEP_READINGS_BASELINE, DEEP_READINGS_ENV: the reading every other is compared to and the
# readings' env (issue 23; defined in obe.workflow.config, which checks them, imported above).


def deep_readings(config: dict, env: str = DEEP_READINGS_ENV) -> list[str]:
    """The selected deep readings of deep ``env``, in config order: on Taxi ``selected``, on
    another env its ``other_envs`` list (issue 34 item 3); none without a ``deep_readings``
    section or when the deep half does not run ``env``."""
    sec = config.get("deep_readings")
    if not sec or env not in config["deep"]["envs"]:
        return []
    names = list(sec["readings"])
    if env != DEEP_READINGS_ENV:
        chosen = (sec.get("other_envs") or {}).get(env) or []
        return [n for n in names if n in chosen]
    return names if sec["selected"] == "all" else [n for n in names if n in sec["selected"]]


def deep_reading_envs(config: dict) -> list[str]:
    """The deep envs with readings: Taxi first, then the ``other_envs`` in config order."""
    sec = config.get("deep_readings") or {}
    envs = [DEEP_READINGS_ENV] + list(sec.get("other_envs") or {})
    return [e for e in envs if deep_readings(config, e)]


def deep_reading_overrides(config: dict, reading: str, env: str = DEEP_READINGS_ENV) -> dict:
    """The reading's changes to the grid's run on ``env``: ``common`` (if the reading takes it,
    on Taxi only: those are Taxi's grid settings), then its own ``hyper``, without a setting at
    its default (:data:`SPEC_DEFAULTS`) that the grid's run has at the default too (it changes
    nothing). A setting back at its default over a grid value off it (``conv_engine: autograd``
    over the fused engine) stays: it is a change, and :func:`deep_reading_spec` then leaves it
    out of the spec with the grid's value."""
    sec = config["deep_readings"]
    _require("deep reading", reading, sec["readings"])
    r = sec["readings"][reading]
    grid = _deep_settings(config, env, r["algo"])
    common = sec["common"] if r["common"] and env == DEEP_READINGS_ENV else {}
    changes = {**common, **r["hyper"]}
    return {k: v for k, v in changes.items()
            if not (k in SPEC_DEFAULTS and v == SPEC_DEFAULTS[k]
                    and grid.get(k, SPEC_DEFAULTS[k]) == v)}


def deep_reading_is_grid_run(config: dict, reading: str, env: str = DEEP_READINGS_ENV) -> bool:
    """True when the reading is the grid's own run at the chosen point: a grid algorithm with
    no override, while the finals use the grid (it trains nothing, it reads the grid's table)."""
    d = config["deep"]
    return (d["final"]["use_grid"] and not deep_reading_overrides(config, reading, env)
            and config["deep_readings"]["readings"][reading]["algo"] in d["grid"]["algorithms"])


def deep_reading_spec(config: dict, reading: str, env: str = DEEP_READINGS_ENV) -> dict:
    """The run spec of a deep reading on ``env``: all grid seeds, the grid's budget, the deep
    settings of its algorithm on ``env`` with the reading's overrides. With ``use_grid`` the
    (network, hidden, bootstrap) are not in it: the job reads them from the grid's choice file
    (as the finals), and the grid's run at that point has exactly this spec plus the choice;
    without, the final runs' pin."""
    d = config["deep"]
    algo = config["deep_readings"]["readings"][reading]["algo"]
    hyper = without_defaults({**deep_hyper(config, env, algo, d["grid"]["n_steps"]),
                              **deep_reading_overrides(config, reading, env)}, SPEC_DEFAULTS)
    hyper = _with_pin(config, env, hyper)
    return {"kind": "deep", "env": env, "algo": algo, "hyper": hyper,
            "model": deep_model(config, env), "seeds": seed_list(d["grid"]["seeds"]),
            "device": d["device"]}


# =============================================================================== deep width
def width_envs(config: dict) -> list[str]:
    """The deep envs of the width comparison (issue 34): those of ``deep_width.envs`` that the
    deep half runs (a config that drops a deep env drops its comparison, as the deep readings
    drop with Taxi), while the finals use the grid (the comparison is against the grid's runs);
    none without a ``deep_width`` section."""
    sec = config.get("deep_width")
    if not sec or not config["deep"]["final"]["use_grid"]:
        return []
    return [e for e in sec["envs"] if e in config["deep"]["envs"]]


def width_points(config: dict, env: str) -> list[dict]:
    """The width comparison's points of ``env``: every grid point of ``deep_width.against``
    (network, hidden, bootstrap, in the grid's order), each as a point of ``deep_width.algo``."""
    sec = config["deep_width"]
    return [dict(p, algo=sec["algo"]) for p in grid_points(config, env)
            if p["algo"] == sec["against"]]


def deep_width_spec(config: dict, env: str, network: str, hidden: int, bootstrap: bool) -> dict:
    """One width job: all grid seeds at the grid's budget, the grid point's (network, hidden,
    bootstrap) and ``deep_width.algo``'s own settings: the grid spec of the point with
    the algorithm replaced."""
    algo = config["deep_width"]["algo"]
    point = {"algo": algo, "network": network, "hidden": int(hidden), "bootstrap": bool(bootstrap)}
    if point not in width_points(config, env):
        raise ConfigError(f"{point} is not a point of the width comparison for {env}")
    return _grid_seeds_spec(config, env, point)


def deep_margins(config: dict) -> dict:
    """Deep label (``DEEP_ENV_LABEL``) -> the equivalence margin of the finals' paired
    differences (``deep_width.margin``: one margin per env for every deep comparison on its
    returns), for every deep env."""
    margins = config["deep_width"]["margin"]
    missing = [e for e in deep_envs(config) if e not in margins]
    if missing:
        raise ConfigError(f"deep_width/margin: no margin for {', '.join(missing)} (the deep "
                          "finals' paired differences need one per deep env)")
    return {DEEP_ENV_LABEL[e]: float(margins[e]) for e in deep_envs(config)}


def width_margins(config: dict) -> dict:
    """env -> the equivalence margin of the width comparison (``deep_width.margin``), for every
    env of :func:`width_envs`."""
    margins = config["deep_width"]["margin"]
    missing = [e for e in width_envs(config) if e not in margins]
    if missing:
        raise ConfigError(f"deep_width/margin: no margin for {', '.join(missing)}")
    return {e: float(margins[e]) for e in width_envs(config)}
