"""The config: loading (YAML overlays merged onto config/config.yaml), strict validation
against ``config/schema.yaml`` (unknown keys, wrong types, empty seed lists and unknown
algorithms fail, naming the key), and every rule a schema cannot express, each checked here
once (:func:`check_config`: contradictory settings, unwritable output folders). The run specs
the config gives each job are :mod:`obe.workflow.specs`.
"""
from __future__ import annotations

import math
from pathlib import Path

from obe import catalog
from obe.catalog import is_device, whole_periods, with_network
from obe.errors import ConfigError, _list
from obe.results.files import _writable_dir
from obe.workflow.strict import _as_list, read_yaml, strict_validator

REPO = Path(__file__).resolve().parents[3]
SCHEMA = REPO / "config" / "schema.yaml"


def _path(err) -> str:
    return "/".join(str(p) for p in err.absolute_path) or "<root>"


def _describe(err) -> str:
    """One line for a schema error: the key path, what is wrong and what is allowed."""
    where = _path(err)
    if err.validator in ("oneOf", "anyOf") and err.context:
        deepest = max(len(e.absolute_path) for e in err.context)
        if deepest > len(err.absolute_path):  # inside the alternative that got furthest
            return _describe(next(e for e in err.context if len(e.absolute_path) == deepest))
        if not isinstance(err.instance, (dict, list)):  # a number or a string where the one
            # numeric alternative (a size) is meant: that alternative's line ("write 4")
            scalar = [e for e in err.context if not (
                e.validator == "type" and set(_as_list(e.validator_value)) <= {"object", "array"})]
            if len(scalar) == 1 and scalar[0].validator in ("type", "minimum", "maximum"):
                return _describe(scalar[0])
        return f"{where}: {err.instance!r} fits none of: " + "; ".join(
            e.message for e in err.context)
    if err.validator == "additionalProperties" and isinstance(err.schema, dict):
        allowed = sorted(err.schema.get("properties", {}))
        unknown = sorted(set(err.instance) - set(allowed)) if isinstance(err.instance, dict) \
            else []
        return (f"{where}: unknown key(s) {', '.join(map(repr, unknown))}; allowed: "
                f"{', '.join(allowed)}")
    if err.validator == "type" and isinstance(err.instance, float):
        if not math.isfinite(err.instance):
            return f"{where}: {err.instance!r} is not a finite number"
        if err.instance.is_integer() and "integer" in _as_list(err.validator_value):
            return (f"{where}: {err.instance!r} is a float where an integer is meant; write "
                    f"{int(err.instance)}")
    if err.validator == "enum":
        return (f"{where}: {err.instance!r} is not allowed; allowed: "
                f"{', '.join(map(str, err.validator_value))}")
    return f"{where}: {err.message}"


#: The validator of each schema file read so far, by (path, modification time, size): reading
#: schema.yaml (pure-Python YAML) was ~90% of a validate() call, and the suite calls it
#: thousands of times; an edited or other schema file gets its own entry.
_VALIDATORS: dict[tuple, object] = {}


def with_registry(schema: dict) -> dict:
    """The schema with its algorithm enums (``$defs``: ``tabular_algo``, ``deep_algo``) filled
    from the registry (``obe.catalog``): the schema file leaves them empty, so a registered
    algorithm is a valid config name without an edit there (issue 36 item 1)."""
    defs = schema.get("$defs", {})
    for key, family in (("tabular_algo", catalog.TABULAR), ("deep_algo", catalog.DEEP)):
        if key in defs:
            defs[key] = {"enum": list(catalog.names(family))}
    return schema


def _validator(schema_path: Path):
    path = Path(schema_path)
    try:
        stat = path.stat()
    except OSError:  # read_yaml names the file in its error
        return strict_validator(with_registry(read_yaml(path)))
    key = (str(path.resolve()), stat.st_mtime_ns, stat.st_size)
    if key not in _VALIDATORS:
        _VALIDATORS[key] = strict_validator(with_registry(read_yaml(path)))
    return _VALIDATORS[key]


def _unknown_tabular_envs(config: dict, source: str, schema: dict) -> None:
    """A tabular env the schema does not name is a gymnasium toy-text env only if its model
    gives a ``gym_id``; any other unknown name is one line naming it (not the toy-text block's
    missing keys, which would send its writer looking for the wrong fix)."""
    envs = config.get("tabular", {}).get("envs") if isinstance(config.get("tabular"), dict) \
        else None
    try:
        known = sorted(schema["properties"]["tabular"]["properties"]["envs"]["properties"])
    except (KeyError, TypeError):
        return
    if not isinstance(envs, dict):
        return
    bad = [name for name, block in envs.items() if name not in known and not (
        isinstance(block, dict) and isinstance(block.get("model"), dict)
        and "gym_id" in block["model"])]
    if bad:
        raise ConfigError(f"{source}: tabular/envs: unknown key(s) "
                          f"{', '.join(repr(b) for b in bad)}; allowed: {', '.join(known)}, or "
                          "any other name whose model gives a gymnasium toy-text gym_id")


def validate(config: dict, source: str = "config", schema_path: Path = SCHEMA) -> dict:
    """Validate ``config`` in place; raise :class:`ConfigError` naming the offending key."""
    validator = _validator(schema_path)
    _unknown_tabular_envs(config, source, validator.schema)
    errors = sorted(validator.iter_errors(config), key=lambda e: [str(p) for p in e.absolute_path])
    if errors:  # one line per problem: "<source>: <key path>: <what is wrong; what is allowed>"
        raise ConfigError("\n".join(f"{source}: {_describe(e)}" for e in errors))
    for env, block in config["tabular"]["envs"].items():
        if not whole_periods(block["steps"], block["eval_every"]):
            raise ConfigError(f"{source}: tabular/envs/{env}/steps ({block['steps']}) must be a "
                              f"multiple of eval_every ({block['eval_every']})")
    _validate_sensitivity(config, source)
    check_config(config, source)  # contradictory settings, unwritable output folders
    # after the deep section's own checks: a problem there is named at its key, not at the
    # first reading that inherits it
    _validate_deep_readings(config, source)
    return config


def _validate_sensitivity(config: dict, source: str) -> None:
    """What the schema cannot say about the readings: names, and overrides that are read."""
    from obe.algorithms.tabular.hyper import RELEVANT

    sens = config["sensitivity"]
    readings = sens["readings"]
    if sens["selected"] != "all":
        for i, name in enumerate(sens["selected"]):
            if name not in readings:
                raise ConfigError(f"{source}: sensitivity/selected/{i}: unknown reading "
                                  f"{name!r}; configured: {sorted(readings)}")
    algos = config["tabular"]["algorithms"]
    for name, r in readings.items():
        where = f"{source}: sensitivity/readings/{name}"
        for algo in r["algorithms"]:
            if algo not in algos:
                raise ConfigError(f"{where}/algorithms: {algo!r} is not in tabular/algorithms "
                                  f"{algos}")
        for key in r["hyper"]:
            if not any(key in RELEVANT[a] for a in r["algorithms"]):
                raise ConfigError(f"{where}/hyper/{key}: read by none of the reading's "
                                  f"algorithms {r['algorithms']}")


#: The deep readings' baseline and env (issue 23); :mod:`obe.workflow.specs` reads them from here
#: (that module imports this one, not the other way round).
DEEP_READINGS_BASELINE = "bdqn_baseline"
DEEP_READINGS_ENV = "taxi"


def _validate_deep_readings(config: dict, source: str) -> None:
    """What the schema cannot say about ``deep_readings``: names, the baseline, and every
    reading's hyper dict as the learners will read it (:func:`obe.training.deep.validate_hyper`
    and :func:`check_options` for its algo, on the deep settings of its algorithm with
    ``common`` where it applies and its overrides, at the pin or at a stand-in grid point: the
    grid's choice is known only at run time). The run spec itself is
    :func:`obe.workflow.specs.deep_reading_spec` (tests check the two agree)."""
    sec = config.get("deep_readings")
    if not sec:
        return
    readings = sec["readings"]
    where = f"{source}: deep_readings"
    if sec["selected"] != "all":
        for i, name in enumerate(sec["selected"]):
            if name not in readings:
                raise ConfigError(f"{where}/selected/{i}: unknown reading {name!r}; configured: "
                                  f"{sorted(readings)}")
    selected = list(readings) if sec["selected"] == "all" else list(sec["selected"])
    if selected and DEEP_READINGS_BASELINE not in selected:
        raise ConfigError(f"{where}/selected: every reading is compared to "
                          f"{DEEP_READINGS_BASELINE!r}; select it too")
    for name, r in readings.items():
        control = r.get("control")
        if control is not None and (control not in readings or control == name):
            raise ConfigError(f"{where}/readings/{name}/control: {control!r} is not another "
                              f"configured reading; configured: {sorted(readings)}")
    if DEEP_READINGS_BASELINE in readings:
        base = readings[DEEP_READINGS_BASELINE]
        if base["algo"] != "bdqn" or base["common"] or base["hyper"]:
            raise ConfigError(f"{where}/readings/{DEEP_READINGS_BASELINE}: must be BDQN with no "
                              "override (algo: bdqn, common: false, hyper: {}): the grid's run")
    _validate_readings_on(config, DEEP_READINGS_ENV, list(readings), where)
    for env, names in (sec.get("other_envs") or {}).items():
        at = f"{where}/other_envs/{env}"
        for i, name in enumerate(names):
            if name not in readings:
                raise ConfigError(f"{at}/{i}: unknown reading {name!r}; configured: "
                                  f"{sorted(readings)}")
        if names and DEEP_READINGS_BASELINE not in names:
            raise ConfigError(f"{at}: every reading is compared to {DEEP_READINGS_BASELINE!r}; "
                              "list it too")
        _validate_readings_on(config, env, names, where)


def _validate_readings_on(config: dict, env: str, names: list[str], where: str) -> None:
    """Each of the readings ``names`` as the learners of deep ``env`` will read it (nothing
    when the deep half does not run ``env``)."""
    from obe.training.deep_hyper import check_options, validate_hyper

    deep, sec = config["deep"], config["deep_readings"]
    if env not in deep["envs"]:
        return
    grid, final = deep["grid"], deep["final"]
    nets = grid["network"].get(env) or ["conv"]
    for name in names:
        r = sec["readings"][name]
        at = f"{where}/readings/{name}" + ("" if env == DEEP_READINGS_ENV else f" (on {env})")
        if r["algo"] not in deep["algos"]:
            raise ConfigError(f"{at}/algo: {r['algo']!r} is not in deep/algos "
                              f"{_list(list(deep['algos']))}")
        # `common` is Taxi's (its grid runs on it): another env takes the reading's own hyper only
        common = sec["common"] if r["common"] and env == DEEP_READINGS_ENV else {}
        h = {**deep["common"], **deep["envs"][env], **deep["algos"][r["algo"]],
             "n_steps": grid["n_steps"], **common, **r["hyper"]}
        if not final["use_grid"] and env in final["pin"]:
            h.update(final["pin"][env])
        else:  # a stand-in grid point
            h.update(network="conv" if "conv" in nets else nets[0],
                     hidden=int((grid["hidden"].get(env) or [16])[0]), bootstrap=True)
        h = with_network(h, h["network"])
        try:
            hp, _ = validate_hyper(env, h)
            check_options(r["algo"], hp)
        except (ValueError, TypeError) as err:
            text = " ".join(str(err).split())
            # the key the problem names: the reading's own, else the common one it takes
            keys = [f"{at}/hyper/{k}" for k in r["hyper"] if k in text] or \
                [f"{where}/common/{k}" for k in common if k in text] or [f"{at}/hyper"]
            raise ConfigError(f"{keys[0]} (reading {name}): {text}") from None


def merge(base: dict, overlay: dict) -> dict:
    """``base`` updated recursively by ``overlay`` (mappings merge; lists and scalars replace),
    the same merge as Snakemake's ``--configfile`` on top of the Snakefile's ``configfile:``."""
    out = dict(base)
    for key, value in overlay.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value)
        else:
            out[key] = value
    return out


def _read_mapping(path: Path) -> dict:
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level, got "
                          f"{type(data).__name__}")
    return data


def check_yaml_files(paths) -> None:
    """Read each config file strictly (:func:`read_yaml`): the Snakefile calls this on
    Snakemake's ``workflow.configfiles``, which Snakemake itself parsed letting a duplicated key
    silently win."""
    for path in paths:
        read_yaml(path)


def load_config(path: str | Path, *overlays: str | Path) -> dict:
    """The config at ``path`` with each overlay (e.g. ``config/smoke.yaml``) merged on top,
    validated as a whole."""
    paths = [Path(path), *map(Path, overlays)]
    config = _read_mapping(paths[0])
    for p in paths[1:]:
        config = merge(config, _read_mapping(p))
    return validate(config, " + ".join(map(str, paths)))


#: The paper-scale config and the smoke overlay (tests, CI).
PAPER_CONFIG = REPO / "config" / "config.yaml"
SMOKE_OVERLAY = REPO / "config" / "smoke.yaml"


def load_smoke() -> dict:
    """The smoke configuration: the paper config with the smoke overlay merged on top."""
    return load_config(PAPER_CONFIG, SMOKE_OVERLAY)


def check_config(config: dict, source: str = "config") -> None:
    """What the schema cannot express: contradictory settings and unwritable output folders.
    Raises :class:`obe.errors.ConfigError` naming the key path and what is allowed."""
    def bad(key: str, problem: str):
        raise ConfigError(f"{source}: {key}: {problem}")

    for key in ("output_root", "figures_dir", "report_dir"):
        reason = _writable_dir(config[key])
        if reason:
            bad(key, f"{config[key]!r} cannot be written ({reason}); choose a writable folder")
    _check_theory(config["theory"], bad)
    _check_deep_common(config, bad)
    _check_deep_grid(config, bad)
    _check_gamma_check(config, bad)
    _check_count_bonus(config, bad)


def _check_count_bonus(config: dict, bad) -> None:
    """The count-bonus section (issue 36 item 5): a grid for each tuned algorithm, of one
    hyper-parameter it reads; its envs (the tabular envs given an ``init_value``) each with a
    margin; tuning seeds disjoint from the final ones."""
    from obe.algorithms.tabular.hyper import RELEVANT

    cb, key = config["count_bonus"], "count_bonus"
    tuned = list(cb["algorithms"]) + [cb["against"]]
    if cb["against"] in cb["algorithms"]:
        bad(f"{key}/against", f"{cb['against']!r} is also in count_bonus/algorithms")
    grid = cb["tune"]["grid"]
    for algo in tuned:
        if algo not in grid:
            bad(f"{key}/tune/grid", f"no grid for {algo!r}; each of {tuned} needs one")
        (param,) = grid[algo]
        if param not in RELEVANT[algo]:
            bad(f"{key}/tune/grid/{algo}/{param}", f"not read by {algo} (it reads "
                                                   f"{sorted(RELEVANT[algo])})")
    for algo in grid:
        if algo not in tuned:
            bad(f"{key}/tune/grid/{algo}", f"not one of the tuned algorithms {tuned}")
    for env in cb["init_value"]:
        if env not in config["tabular"]["envs"]:
            bad(f"{key}/init_value/{env}",
                f"{env!r} is not a tabular env ({sorted(config['tabular']['envs'])})")
        if env not in cb["margin"]:
            bad(f"{key}/margin", f"no margin for {env!r} (every env of count_bonus/init_value "
                                 "needs one)")
    both = set(seed_list(cb["tune"]["seeds"])) & set(seed_list(config["tabular"]["seeds"]))
    if both:
        bad(f"{key}/tune/seeds", f"seeds {sorted(both)[:5]} are also final seeds "
                                 "(tabular/seeds); the tuning seeds must be disjoint")


def _check_theory(theory: dict, bad) -> None:
    trace = theory["oql_trace"]
    names = ["config"] if trace["include_config_schedule"] else []
    for i, sch in enumerate(trace["extra_schedules"]):
        if sch["name"] in names:
            taken = ("reserved for the config's own schedule while include_config_schedule is "
                     "true" if sch["name"] == "config" and trace["include_config_schedule"]
                     else "by an earlier schedule")
            bad(f"theory/oql_trace/extra_schedules/{i}/name",
                f"{sch['name']!r} is taken ({taken}); schedule names must be unique")
        names.append(sch["name"])
    if not names:
        bad("theory/oql_trace/extra_schedules", "no schedule to trace (include_config_schedule "
                                                "is false); add one")
    bt = theory["bonus_taylor"]["etas"]
    if not bt["min"] < bt["max"]:
        bad("theory/bonus_taylor/etas", f"min ({bt['min']}) must be below max ({bt['max']})")


def _check_gamma_check(config: dict, bad) -> None:
    """The chain-scaling section's algorithms are tabular ones (issue 36: it lists its own), and
    issue 24's discount check: its lengths are scaling lengths (the check compares with their
    runs at the chain's discount), its algorithms scaling ones, and its discount
    ``1 - discount_c / N`` lies in (0, 1) and differs from the chain's at every length."""
    sc = config["scaling"]
    for i, algo in enumerate(sc["algorithms"]):
        if algo not in config["tabular"]["algorithms"]:
            bad(f"scaling/algorithms/{i}", f"{algo!r} is not in tabular/algorithms "
                                           f"{config['tabular']['algorithms']}")
    check = sc.get("gamma_check")
    if not check:
        return
    key = "scaling/gamma_check"
    for i, n in enumerate(check["lengths"]):
        if n not in sc["lengths"]:
            bad(f"{key}/lengths/{i}", f"{n} is not in scaling/lengths {sc['lengths']}")
    for i, algo in enumerate(check["algorithms"]):
        if algo not in sc["algorithms"]:
            bad(f"{key}/algorithms/{i}", f"{algo!r} is not in scaling/algorithms "
                                         f"{sc['algorithms']}")
    c = check["discount_c"]
    main = config["tabular"]["envs"].get("chain", {}).get("model", {}).get("gamma", 0.99)
    for n in check["lengths"]:
        gamma = 1.0 - float(c) / n
        if not 0.0 < gamma < 1.0:
            bad(f"{key}/discount_c", f"{c} gives gamma = 1 - {c}/{n} = {gamma!r} at N = {n}; "
                                     "it must lie in (0, 1): 0 < discount_c < N")
        if gamma == main:
            bad(f"{key}/discount_c", f"{c} gives the chain's own gamma {main} at N = {n}: "
                                     "nothing to check")


def _check_deep_common(config: dict, bad) -> None:
    """The deep settings against the budget and each other."""
    deep = config["deep"]
    common = deep["common"]
    for sec in ("grid", "final"):
        n = deep[sec]["n_steps"]
        if not whole_periods(n, common["eval_every"]):
            bad(f"deep/{sec}/n_steps", f"{n} must be a multiple of deep/common/eval_every "
                                       f"({common['eval_every']})")
        if common["initial_replay"] >= n:
            bad("deep/common/initial_replay", f"{common['initial_replay']} random warm-up steps "
                                              f"leave nothing to learn in deep/{sec}/n_steps "
                                              f"({n}); must be below it")
        if common["target_update"] > n - common["initial_replay"]:
            bad("deep/common/target_update", f"{common['target_update']} gradient steps between "
                                             f"target (and eta) updates: never reached in "
                                             f"deep/{sec}/n_steps ({n}) minus initial_replay "
                                             f"({common['initial_replay']})")
    if common["eps_start"] < common["eps_end"]:
        bad("deep/common/eps_start", f"{common['eps_start']} is below eps_end "
                                     f"({common['eps_end']}): epsilon would rise during training")
    if not common["eta_min"] <= common["eta_init"] <= common["eta_max"]:
        bad("deep/common/eta_init", f"{common['eta_init']} must lie in [eta_min, eta_max] = "
                                    f"[{common['eta_min']}, {common['eta_max']}]")
    if common["initial_replay"] < common["batch_size"]:
        bad("deep/common/initial_replay", f"{common['initial_replay']} must be >= batch_size "
                                          f"({common['batch_size']})")
    if common["replay_capacity"] < common["initial_replay"]:
        bad("deep/common/replay_capacity", f"{common['replay_capacity']} must be >= "
                                           f"initial_replay ({common['initial_replay']})")
    for algo, over in deep["algos"].items():
        m = over.get("n_members", common["n_members"])
        if algo == "odqn" and m < 3:
            where = "deep/algos/odqn/n_members" if "n_members" in over else \
                "deep/common/n_members"
            bad(where, f"ODQN needs >= 3 members (Q_E and >= 2 unbiased), got {m}")
    device = deep["device"]
    if not is_device(device):
        bad("deep/device", f"{device!r} is not a device; allowed: cpu, cuda, cuda:N")
    if "taxi" in deep["envs"] and "taxi" not in config["tabular"]["envs"]:
        bad("deep/envs/taxi", "deep Taxi is built from tabular/envs/taxi/model, which is "
                              "missing; add tabular/envs/taxi or drop deep/envs/taxi")


def _check_deep_grid(config: dict, bad) -> None:
    """The grid's extensions, and what the final runs need of the grid (or of the pins)."""
    deep = config["deep"]
    # checked with use_grid false too: a bad extension is an error before it is ever used
    grid = deep["grid"]
    for env, exts in grid["extend"].items():
        where = f"deep/grid/extend/{env}"
        if env not in deep["envs"]:
            bad(where, f"{env!r} is not a deep env ({_list(sorted(deep['envs']))})")
        for i, ext in enumerate(exts):
            if ext["algo"] not in grid["algorithms"]:
                bad(f"{where}/{i}/algo", f"{ext['algo']!r} is not a grid algorithm "
                                         f"({_list(grid['algorithms'])})")
            if ext["network"] not in grid["network"].get(env, []):
                bad(f"{where}/{i}/network", f"{ext['network']!r} is not in "
                                            f"deep/grid/network/{env}")
            if ext["hidden"] in grid["hidden"].get(env, []):
                bad(f"{where}/{i}/hidden", f"{ext['hidden']} is already in "
                                           f"deep/grid/hidden/{env}")
    final = deep["final"]
    if isinstance(final["block_size"], dict):
        for env in sorted(set(final["block_size"]) - set(deep["envs"])):
            bad(f"deep/final/block_size/{env}", f"{env!r} is not a deep env "
                                                f"({_list(sorted(deep['envs']))})")
        for env in sorted(set(deep["envs"]) - set(final["block_size"])):
            bad("deep/final/block_size", f"no entry for deep env {env!r}; add "
                                         f"deep/final/block_size/{env}: seeds per job (or give "
                                         "one size for every env)")
    if final["use_grid"]:
        for env in deep["envs"]:
            if env not in grid["hidden"]:
                bad("deep/grid/hidden", f"no entry for deep env {env!r}; add "
                                        f"deep/grid/hidden/{env}: [sizes]")
            if env not in grid["network"]:
                bad("deep/grid/network", f"no entry for deep env {env!r}; add "
                                         f"deep/grid/network/{env}: [networks]")
        needs = {"dqn": "dqn", "bdqn": "bdqn", "odqn": "bdqn"}
        for algo in deep["algos"]:
            if needs[algo] not in grid["algorithms"]:
                bad("deep/grid/algorithms", f"{algo} takes its setting from the grid's "
                                            f"{needs[algo]} points; add {needs[algo]!r}")
        overlap = sorted(set(seed_list(grid["seeds"])) & set(seed_list(final["seeds"])))
        if overlap:
            bad("deep/grid/seeds and deep/final/seeds",
                f"share seeds {_list(overlap)}; the grid must pick on seeds disjoint from "
                "deep/final/seeds (move deep/grid/seeds/first or deep/final/seeds/first)")
    else:
        for env in deep["envs"]:
            if env not in final["pin"]:
                bad("deep/final/pin", f"no entry for deep env {env!r} (use_grid is false); "
                                      f"add deep/final/pin/{env}: {{network, hidden, bootstrap}}")


# --------------------------------------------------------------------------- seeds and blocks
def seed_list(seeds: dict) -> list[int]:
    return list(range(seeds["first"], seeds["first"] + seeds["count"]))


def blocks(seeds: list[int], block_size: int) -> list[list[int]]:
    return [seeds[i:i + block_size] for i in range(0, len(seeds), block_size)]
