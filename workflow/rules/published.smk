# Published mode (`--config source=published`): every per-seed table the figures are computed
# from is restored from the committed data/ tree instead of trained, so any figure or table
# regenerates in seconds, byte-identical to the committed one. Included from the Snakefile after
# PUBLISHED_RUNS is known; uses its globals R, DATA, PUBLISHED_RUNS, PUBLISHED_BENCH.
import os
import re

from obe.results.published import packed_path  # noqa: E402

PACKED = {p: str(packed_path(p, R, DATA)) for p in PUBLISHED_RUNS + PUBLISHED_BENCH}
_MISSING = [q for q in PACKED.values() if not os.path.exists(q)]
if _MISSING:
    raise SystemExit(  # one line, as the config errors: no traceback of the rule file
        f"error: config: source: 'published', but {len(_MISSING)} published tables are missing "
        f"under data_dir {DATA}/ (first: {_MISSING[0]}); restore them with `git checkout -- "
        f"{DATA}`, or train with --config source=train"
    )


ruleorder: restore_published > train_tabular
ruleorder: restore_published > train_sensitivity
ruleorder: restore_published > train_scaling
ruleorder: restore_published > train_scaling_gamma
ruleorder: restore_published > train_deep_grid
ruleorder: restore_published > train_deep
ruleorder: restore_published > train_deep_reading
ruleorder: restore_published > train_deep_width
ruleorder: restore_published > train_deep_reading_env
ruleorder: restore_published > train_deep_rerun
ruleorder: restore_published > train_count_bonus_tune
ruleorder: restore_published > train_count_bonus
ruleorder: restore_published > train_count_bonus_scaling
ruleorder: restore_published > theory_trace
ruleorder: restore_published > theory_taylor_data


rule restore_published:
    """One per-seed table (or its training job's benchmark file) restored from data/, exact
    bytes."""
    input:
        lambda w: PACKED[f"{R}/{w.path}"],
    output:
        f"{R}/{{path}}",
    log:
        f"{R}/logs/restore_published/{{path}}.log",
    wildcard_constraints:
        path="|".join(re.escape(p[len(R) + 1 :]) for p in PACKED),
    conda:
        "../../envs/obe.yaml"
    shell:
        "python -m obe restore --packed {input} --out {output} > {log} 2>&1"


localrules:
    restore_published,
