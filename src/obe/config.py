"""Config loading, strict validation and the per-job run specs the Snakefile passes on.

``load_config`` validates against ``config/schema.yaml`` (unknown keys, wrong
types, empty seed lists and unknown algorithms fail, naming the key) and then
checks what a schema cannot express (a budget that is a multiple of the
evaluation period). Run specs are plain, sorted JSON so Snakemake's params
are pure and an unchanged config never triggers a rerun.
"""
from __future__ import annotations

from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[2]
SCHEMA = REPO / "config" / "schema.yaml"


class ConfigError(ValueError):
    """A config file that does not satisfy the schema; the message names the key."""


def _path(err) -> str:
    return "/".join(str(p) for p in err.absolute_path) or "<root>"


def _describe(err) -> str:
    """One line for a schema error: the key path, what is wrong and what is allowed."""
    where = _path(err)
    if err.validator == "additionalProperties" and isinstance(err.schema, dict):
        allowed = sorted(err.schema.get("properties", {}))
        unknown = sorted(set(err.instance) - set(allowed)) if isinstance(err.instance, dict) \
            else []
        return (f"{where}: unknown key(s) {', '.join(map(repr, unknown))}; allowed: "
                f"{', '.join(allowed)}")
    if err.validator == "enum":
        return (f"{where}: {err.instance!r} is not allowed; allowed: "
                f"{', '.join(map(str, err.validator_value))}")
    return f"{where}: {err.message}"


def validate(config: dict, source: str = "config", schema_path: Path = SCHEMA) -> dict:
    """Validate ``config`` in place; raise :class:`ConfigError` naming the offending key."""
    import jsonschema

    schema = yaml.safe_load(Path(schema_path).read_text())
    validator = jsonschema.Draft202012Validator(schema)
    errors = sorted(validator.iter_errors(config), key=lambda e: [str(p) for p in e.absolute_path])
    if errors:  # one line per problem: "<source>: <key path>: <what is wrong; what is allowed>"
        raise ConfigError("\n".join(f"{source}: {_describe(e)}" for e in errors))
    for env, block in config["tabular"]["envs"].items():
        if block["steps"] % block["eval_every"]:
            raise ConfigError(f"{source}: tabular/envs/{env}/steps ({block['steps']}) must be a "
                              f"multiple of eval_every ({block['eval_every']})")
    _validate_sensitivity(config, source)
    from .checks import check_config

    check_config(config, source)  # contradictory settings, unwritable output folders
    return config


def _validate_sensitivity(config: dict, source: str) -> None:
    """What the schema cannot say about the readings: names, and overrides that are read."""
    from .algorithms.tabular import RELEVANT

    sens = config["sensitivity"]
    readings = sens["readings"]
    if sens["selected"] != "all":
        for name in sens["selected"]:
            if name not in readings:
                raise ConfigError(f"{source}: sensitivity/selected: unknown reading {name!r}; "
                                  f"configured: {sorted(readings)}")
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
    with path.open() as fh:
        data = yaml.safe_load(fh)
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level")
    return data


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


# --------------------------------------------------------------------------- seeds and blocks
def seed_list(seeds: dict) -> list[int]:
    return list(range(seeds["first"], seeds["first"] + seeds["count"]))


def blocks(seeds: list[int], block_size: int) -> list[list[int]]:
    return [seeds[i:i + block_size] for i in range(0, len(seeds), block_size)]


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


def tabular_spec(config: dict, env: str, algo: str, block: int) -> dict:
    """The complete, self-contained description of one tabular training job."""
    tab = config["tabular"]
    _require("tabular environment", env, tab["envs"])
    _require("tabular algorithm", algo, tab["algorithms"])
    seeds = _seed_block(tab["seeds"], tab["block_size"], block, "seed block")
    e = tab["envs"][env]
    from .algorithms.tabular import RELEVANT

    available = dict(tab["hyper"], init_value=float(e["oiql_init"]))
    # only what this algorithm reads: an unrelated change (say BQL's mask) reruns nothing else
    hyper = {k: available[k] for k in sorted(RELEVANT[algo])}
    return {
        "kind": "tabular", "env": env, "model": dict(e["model"]), "algo": algo, "hyper": hyper,
        "seeds": seeds, "steps": e["steps"], "eval_every": e["eval_every"],
    }


# --------------------------------------------------------------------------- chain scaling
def scaling_lengths(config: dict) -> list[int]:
    """The chain lengths N of the ``scaling`` section, ascending."""
    return sorted(int(n) for n in config["scaling"]["lengths"])


def scaling_steps(config: dict, n: int) -> int:
    """Training steps at chain length ``n``: ``max(floor, per_n2 * n^2)`` rounded up to a
    multiple of ``scaling.eval_every`` (the rule and its reason are in config/config.yaml)."""
    import math

    sc = config["scaling"]
    every = int(sc["eval_every"])
    raw = max(float(sc["budget"]["floor"]), float(sc["budget"]["per_n2"]) * int(n) ** 2)
    return int(math.ceil(raw / every - 1e-12)) * every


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
    spec = tabular_spec(config, "chain", algo, block)
    model = {k: v for k, v in spec["model"].items() if k != "horizon"}
    model["n_states"] = int(n)
    spec.update(model=model, steps=scaling_steps(config, n),
                eval_every=int(config["scaling"]["eval_every"]))
    return spec


def scaling_reuses_main(config: dict, n: int, algo: str, block: int) -> bool:
    """True when the scaling job is exactly the main chain job (same spec), so the DAG reads the
    main run instead of training it twice."""
    return ("chain" in config["tabular"]["envs"]
            and scaling_spec(config, n, algo, block) == tabular_spec(config, "chain", algo, block))


# --------------------------------------------------------------------------- deep half
DEEP_ENV_LABEL = {"taxi": "taxi_deep", "acrobot": "acrobot"}  # figure/summary names


def deep_envs(config: dict) -> list[str]:
    return list(config["deep"]["envs"])


#: The networks a deep env can run on (the grid's ``network`` values): Taxi's conv torso with
#: heads or one-hot heads (``obe.algorithms.deep.ConvHeads`` / ``OneHotHeads``), Acrobot's MLPs.
DEEP_NETWORKS = {"taxi": ("conv", "onehot"), "acrobot": ("mlp",)}
#: Every network name of any deep env (choice files, the grid rule's wildcard).
ALL_NETWORKS = tuple(sorted({n for nets in DEEP_NETWORKS.values() for n in nets}))
#: Env settings read by one network only: dropped from the other networks' specs, so that
#: changing them reruns only the runs that read them.
NETWORK_KEYS = {"conv": ("conv_channels", "conv_stride", "conv_engine")}
#: Deep settings left out of the run spec at their default value (issue 22): the committed
#: specs predate them, so their default keeps the specs' bytes; any other value enters the
#: spec (Snakemake then retrains the jobs it changes).
SPEC_DEFAULTS = {"conv_engine": "autograd"}


def with_network(hyper: dict, network: str) -> dict:
    """``hyper`` with its ``network`` set and the other networks' settings dropped."""
    out = dict(hyper, network=network)
    for net, keys in NETWORK_KEYS.items():
        if net != network:
            for k in keys:
                out.pop(k, None)
    return out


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
    d = config["deep"]
    _require("deep environment", env, d["envs"])
    _require("deep algorithm", algo, d["algos"])
    out = {**d["common"], **d["envs"][env], **d["algos"][algo], "n_steps": int(n_steps)}
    for key, default in SPEC_DEFAULTS.items():
        if out.get(key) == default:
            del out[key]
    return out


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
    g = config["deep"]["grid"]
    point = {"algo": algo, "network": network, "hidden": int(hidden), "bootstrap": bool(bootstrap)}
    if point not in grid_points(config, env):
        raise ConfigError(f"{point} is not a point of the grid for {env}")
    hyper = dict(deep_hyper(config, env, algo, g["n_steps"]), hidden=int(hidden),
                 bootstrap=bool(bootstrap))
    return {"kind": "deep", "env": env, "algo": algo, "hyper": with_network(hyper, network),
            "model": deep_model(config, env),
            "seeds": seed_list(g["seeds"]), "device": config["deep"]["device"]}


def deep_final_blocks(config: dict) -> list[int]:
    f = config["deep"]["final"]
    return list(range(len(blocks(seed_list(f["seeds"]), f["block_size"]))))


def deep_final_spec(config: dict, env: str, algo: str, block: int) -> dict:
    """One final-run job. With ``use_grid`` the (network, hidden, bootstrap) are *not* in the
    spec: the job reads them from the grid rule's choice file (its input), so the DAG carries
    "pick on the grid seeds, run on the final seeds"."""
    f = config["deep"]["final"]
    seeds = _seed_block(f["seeds"], f["block_size"], block, "deep seed block")
    hyper = deep_hyper(config, env, algo, f["n_steps"])
    if not f["use_grid"]:
        if env not in f["pin"]:
            raise ConfigError(f"deep/final/pin has no entry for {env!r} (use_grid is false)")
        pin = dict(f["pin"][env])
        hyper = with_network(dict(hyper, **pin), pin["network"])
    return {"kind": "deep", "env": env, "algo": algo, "hyper": hyper,
            "model": deep_model(config, env),
            "seeds": seeds, "device": config["deep"]["device"]}
