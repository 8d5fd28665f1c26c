"""Path helpers of the Snakemake workflow (the Snakefile and workflow/rules/*.smk import them).

Plain functions of the Snakemake ``config`` (the merged config dict), kept out of the rule files
so that those hold rules only (`snakemake --lint`: "Mixed rules and functions in same
snakefile"). Every path starts at ``config["output_root"]`` (runs, summaries) or
``config["figures_dir"]`` (figures and tables), as the rules' own patterns do.
"""
from __future__ import annotations

from obe.workflow.specs import (DEEP_READINGS_ENV, deep_grid_spec, deep_reading_is_grid_run,
                                deep_readings, grid_points, grid_tag, reading_spec,
                                scaling_reuses_main, sensitivity_readings, tabular_blocks,
                                tabular_spec, width_points)


def both(path: str) -> list[str]:
    """``path`` with its ``{ext}`` placeholder as the PDF and the PNG figure."""
    return [path.replace("{ext}", e) for e in ("pdf", "png")]


# --------------------------------------------------------------------------- deep half
def grid_runs(config: dict, env: str) -> list[str]:
    """The run table of every grid point of deep ``env`` (rule train_deep_grid's output)."""
    root = config["output_root"]
    return [f"{root}/grid/{env}/{grid_tag(p)}.csv.gz" for p in grid_points(config, env)]


def grid_expect(config: dict, env: str) -> str:
    """The run spec the DAG expects in each of :func:`grid_runs`' tables, in order, as the
    canonical JSON of ``--expect`` (rules grid_select and grid_stability)."""
    from obe.results import canonical_json

    return canonical_json([deep_grid_spec(config, env, p["algo"], p["network"], p["hidden"],
                                          p["bootstrap"]) for p in grid_points(config, env)])


def grid_benchmarks(config: dict, env: str) -> list[str]:
    """The benchmark file of every grid point of deep ``env``, in :func:`grid_runs`' order."""
    root = config["output_root"]
    return [f"{root}/benchmarks/train_deep_grid/{env}_{grid_tag(p)}.tsv"
            for p in grid_points(config, env)]


def grid_scores(config: dict, env: str) -> str:
    """The grid's score table of deep ``env`` (rule grid_select's output)."""
    return f"{config['output_root']}/grid/{env}_scores.csv.gz"


def grid_choice(config: dict, env: str) -> str:
    """The grid's choice file of deep ``env`` (rule grid_select's output; the finals' input)."""
    return f"{config['output_root']}/grid/{env}_choice.json"


def final_run(config: dict, env: str, algo: str, block: int) -> str:
    """The run table of one final block (rule train_deep's output)."""
    return f"{config['output_root']}/runs/deep/{env}/{algo}/block{block}.csv.gz"


def final_benchmark(config: dict, env: str, algo: str, block: int) -> str:
    """The benchmark file of one final block."""
    return f"{config['output_root']}/benchmarks/train_deep/{env}_{algo}_block{block}.tsv"


# --------------------------------------------------------------------------- deep readings
def deep_reading_run(config: dict, reading: str, env: str = DEEP_READINGS_ENV) -> str:
    """The run table of a trained deep reading (one block of all grid seeds; rule
    train_deep_reading's output on Taxi, train_deep_reading_env's under its env's folder on
    another env)."""
    where = reading if env == DEEP_READINGS_ENV else f"{env}/{reading}"
    return f"{config['output_root']}/runs/deep_readings/{where}/block0.csv.gz"


def deep_reading_benchmark(config: dict, reading: str, env: str = DEEP_READINGS_ENV) -> str:
    """The benchmark file of a trained deep reading's job."""
    name = reading if env == DEEP_READINGS_ENV else f"{env}_{reading}"
    return f"{config['output_root']}/benchmarks/train_deep_reading/{name}_block0.tsv"


def deep_reading_trained(config: dict, env: str = DEEP_READINGS_ENV) -> list[str]:
    """The selected deep readings of ``env`` that train (the others are the grid's own run)."""
    return [r for r in deep_readings(config, env)
            if not deep_reading_is_grid_run(config, r, env)]


def deep_reading_grid_runs(config: dict, env: str = DEEP_READINGS_ENV) -> list[str]:
    """The grid tables a reading that trains nothing is picked from (at run time, by the
    choice file): every grid point of ``env`` and a grid reading's algorithm."""
    grid_algos = {config["deep_readings"]["readings"][r]["algo"]
                  for r in deep_readings(config, env)
                  if deep_reading_is_grid_run(config, r, env)}
    root = config["output_root"]
    return [f"{root}/grid/{env}/{grid_tag(p)}.csv.gz"
            for p in grid_points(config, env) if p["algo"] in grid_algos]


# --------------------------------------------------------------------------- sensitivity
def _tabular_jobs(config: dict) -> list[tuple[str, str, int]]:
    """Every (env, algo, block) of the main tabular runs, in the DAG's order."""
    tab = config["tabular"]
    return [(e, a, b) for e in tab["envs"] for a in tab["algorithms"]
            for b in tabular_blocks(config)]


def sens_jobs(config: dict, reading: str) -> list[tuple[str, str, int]]:
    """The (env, algo, block) that ``reading`` retrains: those whose spec differs from the
    main run's."""
    return [(e, a, b) for e, a, b in _tabular_jobs(config)
            if reading_spec(config, reading, e, a, b) != tabular_spec(config, e, a, b)]


def sens_runs(config: dict, reading: str) -> list[str]:
    """Every run table of ``reading``: its own where it retrains, else the main run's."""
    root = config["output_root"]
    own = set(sens_jobs(config, reading))
    return [f"{root}/runs/sensitivity/{reading}/{e}/{a}/block{b}.csv.gz" if (e, a, b) in own
            else f"{root}/runs/tabular/{e}/{a}/block{b}.csv.gz"
            for e, a, b in _tabular_jobs(config)]


def sens_summary(config: dict, reading: str) -> str:
    """A reading that retrains nothing (the baseline) is the main summary table itself."""
    if not sens_jobs(config, reading):
        return f"{config['figures_dir']}/table_tabular_summary.csv"
    return f"{config['output_root']}/sensitivity/{reading}/table_tabular_summary.csv"


def sens_scores(config: dict, reading: str) -> list[str]:
    """The per-seed scores of ``reading`` (its cells' intervals): the main runs' per-env scores
    for a reading that retrains nothing, else its summary job's."""
    if not sens_jobs(config, reading):
        return [f"{config['output_root']}/summary/tabular/{e}_scores.csv.gz"
                for e in config["tabular"]["envs"]]
    return [f"{config['output_root']}/sensitivity/{reading}/scores.csv.gz"]


# --------------------------------------------------------------------------- chain scaling
def scaling_run(config: dict, n: int, algo: str, block: int) -> str:
    """The run table of (N, algo, block): the main chain run where the specs agree."""
    root = config["output_root"]
    if scaling_reuses_main(config, n, algo, block):
        return f"{root}/runs/tabular/chain/{algo}/block{block}.csv.gz"
    return f"{root}/runs/scaling/chain{n}/{algo}/block{block}.csv.gz"


def gamma_check_run(config: dict, n: int, algo: str, block: int) -> str:
    """The run table of the discount check's (N, algo, block) (rule train_scaling_gamma)."""
    return f"{config['output_root']}/runs/scaling_gamma/chain{n}/{algo}/block{block}.csv.gz"


# --------------------------------------------------------------------------- published data
def training_benchmarks(benchmarks: list[str]) -> list[str]:
    """The training jobs' own benchmark files among ``benchmarks`` (the resources table's
    training rows, published beside the run tables they belong to), sorted."""
    return sorted(b for b in benchmarks
                  if "/benchmarks/train_" in b or "/benchmarks/theory/trace_" in b
                  or b.endswith("/benchmarks/theory/taylor.tsv"))


#: The runs the Taxi mechanism trace retraces (issue 23): (label, reading, algo).
#: ``baseline`` is the main run; the others are ``sensitivity:`` readings (their own runs). QL
#: is the control.
TRACED = (("QL", "baseline", "ql"), ("OQL", "baseline", "oql"),
          ("OQL qe_continuing", "qe_continuing", "oql"),
          ("OQL qe_init 2.06", "qe_init_untried", "oql"), ("OQL qe_init 15", "qe_init_15", "oql"))


def trace_jobs(config: dict) -> list[tuple[str, dict, str]]:
    """(label, run spec, run table path) of every traced (run, seed block) of ``config``: the
    :data:`TRACED` runs whose reading is selected, each block's spec as the DAG gives it and
    the path of the table that holds that run (the main run's where the reading's spec is the
    main spec)."""
    root, selected = config["output_root"], sensitivity_readings(config)
    jobs = []
    for label, reading, algo in TRACED:
        if reading not in selected:
            continue
        for b in tabular_blocks(config):
            spec = reading_spec(config, reading, "taxi", algo, b)
            own = spec != tabular_spec(config, "taxi", algo, b)
            path = (f"{root}/runs/sensitivity/{reading}/taxi/{algo}/block{b}.csv.gz" if own
                    else f"{root}/runs/tabular/taxi/{algo}/block{b}.csv.gz")
            jobs.append((label, spec, path))
    return jobs


# --------------------------------------------------------------------------- fresh results tree
def tree_mark(root: str) -> str:
    """The birth mark of the results tree ``root`` (``root/.tree``), written when the Snakefile
    is first read with this output root (a dry run too), and the path of it.

    Snakemake takes an existing output whose inputs are all missing as up to date (that is what
    lets it delete ``temp()`` files), so on a fresh clone every committed figure, whose inputs
    (``run_info.json``, the summaries) lie in the absent results tree, would be "Nothing to be
    done" forever. Rule ``run_info`` reads this mark: newer than every file of the clone, it
    makes ``run_info`` rerun, and with it every requested figure and table that reads
    ``run_info.json`` (and, through their missing inputs, only the training they need). A later
    run finds ``run_info.json`` newer than the mark and the regenerated files newer than it, so
    it does nothing; a committed file never regenerated in this tree stays older than
    ``run_info.json``, so it is rebuilt when it is asked for. A tree made before the mark existed
    gets one as old as its ``run_info.json`` (no rerun)."""
    import os
    from pathlib import Path

    mark = Path(root) / ".tree"
    if not mark.exists():
        mark.parent.mkdir(parents=True, exist_ok=True)
        tmp = mark.with_name(f".tree.{os.getpid()}.tmp")
        tmp.write_text("This results tree's birth mark (obe.dag.tree_mark): delete the whole "
                       "tree to regenerate everything.\n")
        info = Path(root) / "run_info.json"
        if info.exists():
            t = info.stat().st_mtime_ns
            os.utime(tmp, ns=(t, t))
        os.replace(tmp, mark)
    return str(mark)


def file_digest(path: str) -> str:
    """The SHA-256 of a file's bytes (``"absent"`` without the file): a rule's ``params`` value
    for a file it reads but must not take as an input. Rule ``reproduction_check`` reads the
    committed checksums, which rule ``publish`` writes: as an input they would make every
    ``figures`` run publish; as a plain path the check stayed stale after a publish rewrote them.
    Their digest is a param, so Snakemake reruns the check when they change (rerun trigger
    ``params``)."""
    from pathlib import Path

    from obe.results.published import sha256

    return sha256(path) if Path(path).is_file() else "absent"


# --------------------------------------------------------------------------- deep width
def width_runs(config: dict, env: str) -> list[str]:
    """The run table of every width point of deep ``env`` (rule train_deep_width's output)."""
    root = config["output_root"]
    return [f"{root}/width/{env}/{grid_tag(p)}.csv.gz" for p in width_points(config, env)]


def width_benchmarks(config: dict, env: str) -> list[str]:
    """The benchmark file of every width point of deep ``env``, in :func:`width_runs`' order."""
    root = config["output_root"]
    return [f"{root}/benchmarks/train_deep_width/{env}_{grid_tag(p)}.tsv"
            for p in width_points(config, env)]


def width_against_runs(config: dict, env: str) -> list[str]:
    """The grid tables the width points are compared to: the ``against`` algorithm's grid run
    at each width point, in :func:`width_runs`' order."""
    root = config["output_root"]
    against = config["deep_width"]["against"]
    return [f"{root}/grid/{env}/{grid_tag(dict(p, algo=against))}.csv.gz"
            for p in width_points(config, env)]


# --------------------------------------------------------------------------- deep reruns
def deep_reruns(config: dict) -> list[tuple[str, str, int]]:
    """The final blocks that config ``deep_reruns:`` retrains on the machine at hand (issue 34
    item 2(b)), as (env, algo, block). A config that drops a deep env or algorithm drops its
    reruns (as it drops its width points and readings); a block must be a final block."""
    from obe.catalog import DEEP, DEEP_ENV_LABEL
    from obe.errors import ConfigError
    from obe.workflow.specs import deep_final_blocks

    out = []
    for i, r in enumerate(config.get("deep_reruns") or []):
        env, algo, block = r["env"], r["algo"], int(r["block"])
        if env not in DEEP_ENV_LABEL or algo not in {a.name for a in DEEP}:
            raise ConfigError(f"deep_reruns[{i}]: {env} {algo} is not a deep env and algorithm")
        if env not in config["deep"]["envs"] or algo not in config["deep"]["algos"]:
            continue
        if block not in deep_final_blocks(config, env):
            raise ConfigError(f"deep_reruns[{i}]: {env} has no final block {block} (blocks "
                              f"{deep_final_blocks(config, env)})")
        out.append((env, algo, block))
    if len(set(out)) != len(out):
        raise ConfigError("deep_reruns: a block is listed twice")
    return out


def rerun_run(config: dict, env: str, algo: str, block: int) -> str:
    """The run table of a rerun of a final block (rule train_deep_rerun's output)."""
    return f"{config['output_root']}/reruns/deep/{env}/{algo}/block{block}.csv.gz"


def rerun_benchmark(config: dict, env: str, algo: str, block: int) -> str:
    """The benchmark file of a rerun of a final block."""
    return f"{config['output_root']}/benchmarks/train_deep_rerun/{env}_{algo}_block{block}.tsv"
