"""A deep regeneration made by parts: which of its jobs' outputs exist, and packing them.

A deep half at the authors' budget takes longer than one working session on a 2-core machine,
so it is run by parts (README "A run longer than a session: by parts"): each part trains what it
can, :func:`deep_part` tells which deep outputs under the results root are done *for this config*
(a table counts only if it holds the run the DAG expects at its path, checked as the
aggregation rules check it), and ``python -m obe publish-part`` packs them under
``data/partial/<name>/`` with their jobs' benchmark files, so the next part restores them
(``python -m obe restore-tree``) and Snakemake plans only what is missing.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from obe.errors import InputError
from obe.results.contract import check_run_table
from obe.results.published import (MACHINES_FILE, cpu_label,  # noqa: F401 - re-exported
                                    machines_record)
from obe.results.summaries import read_choice
from obe.results.inputs import read_csv
from obe.workflow.specs import (DEEP_READINGS_ENV, deep_envs, deep_final_blocks, deep_final_spec,
                                deep_grid_spec, deep_reading_envs, deep_reading_spec,
                                deep_width_spec, grid_points, grid_tag, width_envs, width_points)
from obe.workflow.dag import (deep_reading_benchmark, deep_reading_run, deep_reading_trained,
                              deep_reruns, final_benchmark, final_run, grid_benchmarks,
                              grid_choice, grid_runs, grid_scores, rerun_benchmark, rerun_run,
                              width_benchmarks, width_runs)
from obe.catalog import merge_choice


@dataclass
class Part:
    """``done``: files to publish (tables, their benchmark files, grid selections), in the
    DAG's order; ``missing``: one line per job whose output is absent or not this config's."""
    done: list[Path] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)
    #: tables that exist but hold another run than the DAG expects at their path (and their
    #: jobs' benchmark files, where present): Snakemake keeps a table that exists, so these
    #: are what ``python -m obe drop-stale`` removes for the job to be trained again
    stale: list[Path] = field(default_factory=list)

    def judge(self, name: str, table: Path, bench: Path, spec: dict) -> bool:
        """Record the job ``name`` (its table, benchmark file and expected run ``spec``) as
        done, missing or stale; True when done."""
        if not table.exists():
            self.missing.append(f"{name}: not trained")
            return False
        try:
            check_run_table(read_csv(table, "run table"), table, spec)
        except InputError as err:
            self.missing.append(f"{name}: {err.problem}")
            self.stale += [table] + ([bench] if bench.exists() else [])
            return False
        if not bench.exists():
            self.missing.append(f"{name}: its benchmark file {bench} is missing")
            return False
        self.done += [table, bench]
        return True


def deep_part(config: dict) -> Part:
    """What of the deep half of ``config`` exists under ``config["output_root"]``.

    A grid selection (scores + choice file) counts only when every grid point of its env is
    done and the choice file is not older than any of them (the rule ran on these tables);
    a final block only when its env's selection counts (with ``use_grid``), since its spec
    holds the chosen setting."""
    use_grid = config["deep"]["final"]["use_grid"]
    part = Part()
    choices = {}
    for env in deep_envs(config):
        choice = None
        if use_grid:
            tables = []
            for p, table, bench in zip(grid_points(config, env), map(Path, grid_runs(config, env)),
                                       map(Path, grid_benchmarks(config, env))):
                spec = deep_grid_spec(config, env, p["algo"], p["network"], p["hidden"],
                                      p["bootstrap"])
                if part.judge(f"grid point {env} {grid_tag(p)}", table, bench, spec):
                    tables.append(table)
            scores, choice_file = Path(grid_scores(config, env)), Path(grid_choice(config, env))
            complete = len(tables) == len(grid_points(config, env))
            if complete and scores.exists() and choice_file.exists() and \
                    choice_file.stat().st_mtime >= max(t.stat().st_mtime for t in tables):
                choice = read_choice(choice_file, list(config["deep"]["algos"]))
                choices[env] = choice
                part.done += [scores, choice_file]
            else:
                part.missing.append(f"grid selection {env}: " + (
                    "waits for its grid points" if not complete else
                    "not run on these grid tables"))
        for algo in config["deep"]["algos"]:
            for block in deep_final_blocks(config, env):
                name = f"final {env} {algo} block{block}"
                if use_grid and choice is None:
                    part.missing.append(f"{name}: waits for the grid selection")
                    continue
                spec = deep_final_spec(config, env, algo, block)
                if use_grid:
                    spec = dict(spec, hyper=merge_choice(spec["hyper"], choice, algo))
                part.judge(name, Path(final_run(config, env, algo, block)),
                           Path(final_benchmark(config, env, algo, block)), spec)
    for env in deep_reading_envs(config):
        _deep_readings_part(config, part, choices.get(env), env)
    _deep_width_part(config, part)
    _deep_reruns_part(config, part, choices)
    return part


def _deep_reruns_part(config: dict, part: Part, choices: dict) -> None:
    """The reruns of final blocks (issue 34 item 2(b)): each is its final block's job, so it
    counts as the final block does (after its env's grid selection, with ``use_grid``)."""
    use_grid = config["deep"]["final"]["use_grid"]
    for env, algo, block in deep_reruns(config):
        name = f"rerun {env} {algo} block{block}"
        if use_grid and env not in choices:
            part.missing.append(f"{name}: waits for the grid selection")
            continue
        spec = deep_final_spec(config, env, algo, block)
        if use_grid:
            spec = dict(spec, hyper=merge_choice(spec["hyper"], choices[env], algo))
        part.judge(name, Path(rerun_run(config, env, algo, block)),
                   Path(rerun_benchmark(config, env, algo, block)), spec)


def _deep_width_part(config: dict, part: Part) -> None:
    """The width runs (issue 34): each is its own job of the grid seeds with its whole spec
    (no grid choice in it), so it counts as soon as its table holds that run."""
    for env in width_envs(config):
        for p, table, bench in zip(width_points(config, env), map(Path, width_runs(config, env)),
                                   map(Path, width_benchmarks(config, env))):
            spec = deep_width_spec(config, env, p["network"], p["hidden"], p["bootstrap"])
            part.judge(f"width point {env} {grid_tag(p)}", table, bench, spec)


def _deep_readings_part(config: dict, part: Part, choice: dict | None, env: str) -> None:
    """The trained deep readings of ``env`` (issue 23; issue 34 item 3 on Acrobot) as the
    finals: each counts once its env's grid selection does (with ``use_grid``) and its table
    holds the reading's run at that choice."""
    use_grid = config["deep"]["final"]["use_grid"]
    for reading in deep_reading_trained(config, env):
        name = f"deep reading {reading}" + ("" if env == DEEP_READINGS_ENV else f" on {env}")
        if use_grid and choice is None:
            part.missing.append(f"{name}: waits for the grid selection")
            continue
        spec = deep_reading_spec(config, reading, env)
        if use_grid:
            spec = dict(spec, hyper=merge_choice(spec["hyper"], choice, spec["algo"]))
        part.judge(name, Path(deep_reading_run(config, reading, env)),
                   Path(deep_reading_benchmark(config, reading, env)), spec)


def stale_files(data_root: str | Path, keep: list[Path]) -> list[Path]:
    """Files under ``data_root`` (but its ``*.md`` and its machines record) not in ``keep``."""
    data_root = Path(data_root)
    if not data_root.is_dir():
        return []
    keep = {Path(k) for k in keep}
    return sorted(p for p in data_root.rglob("*")
                  if p.is_file() and p.suffix != ".md" and p.name != MACHINES_FILE
                  and p not in keep)


def _made_on(m: dict | None) -> str:
    if not m:
        return "machine not recorded"
    return f"made on {cpu_label(m)}, numba target {m['numba_target']}"


def status_markdown(part: Part, root: str | Path, sources: str,
                    machines: dict | None = None) -> str:
    """``STATUS.md`` of a published part: what it holds (with the machine each table was made
    on, from ``machines``: done path -> machine, see :func:`machines_record`) and which jobs
    are still missing."""
    tables = [p for p in part.done if p.name.endswith((".csv.gz", ".json"))]
    lines = [
        "# Status of this part (written by `python -m obe publish-part`)", "",
        f"Config: `{sources}`. Done: {len(tables)} tables and selections (with their jobs' "
        f"benchmark files), checked against the specs this config gives their paths.", "",
        "## Done", ""]
    lines += [f"- `{Path(p).relative_to(root).as_posix()}`"
              + ("" if machines is None else f" ({_made_on(machines.get(Path(p)))})")
              for p in tables] or ["- nothing"]
    lines += ["", "## Missing", ""]
    lines += [f"- {m}" for m in part.missing] or ["- nothing: the part is complete"]
    return "\n".join(lines) + "\n"

