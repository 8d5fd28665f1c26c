"""Provisional deep readings (issue 23) while they are trained by parts (under config.yaml or an
overlay on it, as the fast-engine regeneration of issue 22 was):
the readings whose tables exist under results/ (and the grid's own run, bdqn_baseline, which
trains nothing), judged exactly as the table_deep_readings rule judges them
(obe.analysis.deep_readings: same tables, same checks against the config's specs, same CI).
Provisional because a reading whose control has not run yet is shown without its paired
comparison; the pipeline's table waits for every selected reading.

    python -m obe restore-tree --data data --results results  # or a part's data/partial/<name>
    python benchmarks/deep_readings_provisional.py

Prints the readings' markdown table and the report section's text (nothing is written)."""
from __future__ import annotations

import argparse
from pathlib import Path

from obe.analysis import deep_readings as dr
from obe.cli.common import _with_choice
from obe.cli.readings import _grid_pick
from obe.environments.tabular import taxi
from obe.results.contract import read_run_tables
from obe.workflow.config import PAPER_CONFIG, load_config
from obe.workflow.dag import deep_reading_grid_runs, deep_reading_run, grid_choice
from obe.workflow.specs import (DEEP_READINGS_BASELINE, DEEP_READINGS_ENV,
                                deep_reading_is_grid_run, deep_reading_spec, deep_readings)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", nargs="+", default=[str(PAPER_CONFIG)],
                    help="config files, merged in order (default: config/config.yaml)")
    args = ap.parse_args()
    config = load_config(*args.config)
    ci = float(config["stats"]["ci"])
    choice = grid_choice(config, DEEP_READINGS_ENV)
    meta = config["deep_readings"]["readings"]
    tables, missing = {}, []
    for name in deep_readings(config):
        want = _with_choice(deep_reading_spec(config, name), choice)
        if deep_reading_is_grid_run(config, name):
            tables[name] = _grid_pick(deep_reading_grid_runs(config), want)
        elif Path(deep_reading_run(config, name)).exists():
            tables[name] = read_run_tables([deep_reading_run(config, name)], [want])
        else:
            missing.append(name)
    names = list(tables)
    table = dr.readings_table(tables, {n: meta[n] for n in names}, DEEP_READINGS_BASELINE, ci)
    base = _with_choice(deep_reading_spec(config, DEEP_READINGS_BASELINE), choice)
    print(f"provisional: {len(names)} of {len(names) + len(missing)} readings "
          f"(not yet trained: {', '.join(missing) or 'none'})\n")
    print(dr.table_markdown(table, ci, int(base["hyper"]["n_steps"]),
                            float(taxi(**base["model"]).max_reward), DEEP_READINGS_BASELINE))
    print(dr.section_markdown(table, ci, DEEP_READINGS_BASELINE, None))


if __name__ == "__main__":
    main()
