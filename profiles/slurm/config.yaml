# Snakemake 9 profile: run the obe-artifact DAG on a SLURM cluster with Snakemake's own
# executor plugin (pip install snakemake-executor-plugin-slurm==2.8.0, the `slurm` extra).
#
#   snakemake figures --profile profiles/slurm          # from a login node, inside tmux/screen
#
# Every key is a Snakemake command-line option without its leading dashes. A flag given on the
# command line replaces the whole key here (e.g. `--default-resources ...` replaces ALL default
# resources below, not just one of them), so edit this file rather than overriding piecemeal.
# Site-specific lines are marked EDIT. .ci/slurm_test.sh runs this profile unchanged on a real
# one-node SLURM without accounting; its only overrides are `--slurm-status-command squeue`,
# `--slurm-init-seconds-before-status-checks 10` and the output paths (`--config`).

# Submit every job with `sbatch` (the plugin wraps each job in one SLURM job with one task).
executor: slurm

# At most this many SLURM jobs queued or running at once; the rest wait inside Snakemake.
# The paper-scale tabular DAG has 12 training jobs; a 1000-seed sweep with block_size 250 has
# 48. Keep it below your site's per-user job limit (often 500-1000).
jobs: 100

# Resources of every rule that has no entry under set-resources (new rules, e.g. a deep half).
default-resources:
  # EDIT: the partition (queue) to submit to; `sinfo -s` lists them. Quote a name that is also
  # a Python name (e.g. "'all'"): resource values are evaluated as Python expressions first.
  slurm_partition: "compute"
  # EDIT: uncomment where the site requires an account (`sacctmgr show assoc user=$USER`).
  # slurm_account: "mylab"
  # Memory per job in MB (sbatch --mem). Every measured job peaked at <= 241 MB.
  mem_mb: 1000
  # Wall-time limit in minutes (sbatch -t); SLURM kills a job that overruns it (TIMEOUT), so
  # a stuck job fails visibly instead of holding the DAG forever.
  runtime: 30
  # CPUs of the job (sbatch --cpus-per-task) = the rule's `threads`, which the rule also passes
  # to `python -m obe ... --threads`, where numba, torch and BLAS are pinned to that many threads.
  # An expression, so that set-threads below cannot drift apart from the CPUs requested.
  cpus_per_task: threads

# Threads per rule (default: the rule's `threads:`). The tabular kernel is single-threaded per
# block (seeds advance in lockstep along an array axis), so 1 is right; cpus_per_task follows.
set-threads:
  train_tabular: 1

# Per-rule resources, sized from the measurements (max over jobs; 2-core VM, paper config
# config/config.yaml unless noted):
#   train_tabular      results/benchmarks/train_tabular/*.tsv: 2.1-6.5 s, max_rss 214-231 MB
#                      for a block of 64 seeds x 200k steps (taxi slowest, ~0.09 s per seed);
#                      results/smoke/benchmarks: <= 1.2 s, <= 204 MB for 2 seeds x 2k steps.
#   aggregate_tabular  2.3 s, 150 MB (one env, 4 algos x 64 seeds; /usr/bin/time, no benchmark:)
#   fig1/fig3_*        2.5-3.2 s, 180-192 MB (/usr/bin/time)
#   table_*            24 s, 241 MB with 2000 bootstrap resamples over 64 seeds (/usr/bin/time)
#   train_deep_grid    results/benchmarks/train_deep_grid/*.tsv: 40-1122 s, <= 425 MB for 20
#                      seeds x 10k steps (taxi bdqn hidden 64 slowest; 2 jobs sharing 2 cores)
#   train_deep         results/benchmarks/train_deep/*.tsv: 62-980 s, <= 621 MB for a block of
#                      50 seeds x 10k steps (taxi odqn hidden 64 slowest)
#                      Both scale linearly with deep.*.n_steps (50k steps: ~5x the runtime)
#   theory_*, report   no entry: < 5 s, < 160 MB on the smoke config (results/smoke*/benchmarks/
#                      theory); the defaults above cover them
# Memory is ~180 MB of interpreter + numba/pandas plus < 1 MB per seed, so the limits below
# hold for blocks of ~1000 seeds; runtimes are the scheduler's granularity, not the need
# (short limits get backfilled sooner; most sites round up to minutes anyway).
set-resources:
  train_tabular:
    mem_mb: 1000       # 4x the 231 MB peak; leaves room for block_size up to ~1000
    runtime: 30        # minutes; a 64-seed block needs ~7 s, a 1000-seed block ~2 min
    cpus_per_task: 1   # = set-threads above
  aggregate_tabular:
    mem_mb: 2000       # reads every block of one env at once; grows with the number of seeds
    runtime: 15
    cpus_per_task: 1
  fig1_entropic_map:
    mem_mb: 1000
    runtime: 10
    cpus_per_task: 1
  fig3_returns:
    mem_mb: 1000
    runtime: 10
    cpus_per_task: 1
  fig3_time_to_max:
    mem_mb: 1000
    runtime: 10
    cpus_per_task: 1
  table_tabular_summary:
    mem_mb: 2000       # stratified bootstrap (rliable) over all seeds and algorithms
    runtime: 30        # 24 s at 64 seeds; the bootstrap grows linearly with the seed count
    cpus_per_task: 1
  train_deep_grid:
    mem_mb: 2000       # ~3x the 425 MB peak (torch + one 20-seed population)
    runtime: 90        # minutes; the slowest grid job took ~19 min at 10k steps on a shared core
    cpus_per_task: 1
  train_deep:
    mem_mb: 2000       # ~3x the 621 MB peak of a 50-seed block; ~+8 MB per extra seed
    runtime: 90        # minutes; a 50-seed Taxi ODQN block took ~16 min at 10k steps
    cpus_per_task: 1

# Seed blocks: one training job = one (env, algo, block of `tabular.block_size` seeds), and
# the kernel steps the whole block in lockstep along a leading seed axis, so a bigger block
# costs far less than the same seeds as separate jobs. Results are batch-invariant, so
# block_size changes only the number and length of jobs, never a number in a table.
# How a lab picks it (block_size is experiment config, not a profile key: it names the
# output files, so it is set in a config file, e.g. a small overlay
#   snakemake figures --profile profiles/slurm --configfile config/config.yaml sweep.yaml
# with sweep.yaml = "tabular: {seeds: {first: 0, count: 1000}, block_size: 250}"):
#   jobs     = envs x algorithms x ceil(seeds.count / block_size)      (3 x 4 x ... here)
#   job time ~ 1 s + block_size x (per-seed seconds, from the benchmark tsv: s / seeds)
# Aim for jobs of >= 5-10 minutes (scheduler overhead per job is seconds to minutes) and for
# no more jobs than the `jobs:` limit above; then raise `runtime` to ~3x the expected time.
# With ~0.1 s per seed at 200k steps the tabular half is cheap: 1000 seeds fit in one block
# (12 jobs of ~2 min).
# Snakemake `groups:`/`group-components:` are deliberately not used for this: a group job
# asks for the SUM of its members' CPUs and memory (tried: 12 one-CPU training jobs became
# one `sbatch --cpus-per-task=12 --mem 12000`, which a smaller node never starts, so it pends
# forever), and each member still pays a Snakemake start-up; a bigger seed block is cheaper.

# Wait this long after a submission before the first status check, then poll again every
# N s (+10 s per poll that sees nothing finish, capped at 180 s). Jobs here last seconds to
# minutes; 30 s keeps the status queries cheap for the controller. CI uses 10.
slurm-init-seconds-before-status-checks: 30

# How the plugin learns that a job ended. `sacct` (the accounting database) is the right
# choice on a cluster with accounting (slurmdbd), i.e. almost every production cluster.
# WITHOUT accounting (AccountingStorageType=accounting_storage/none; `sacct` prints
# "Slurm accounting storage is disabled") sacct fails and the plugin waits forever without
# an error. Switch to squeue there: `--slurm-status-command squeue` on the command line (or
# `squeue` here). squeue forgets finished jobs after MinJobAge (`scontrol show config |
# grep MinJobAge`); it must be >= 3 x slurm-init-seconds-before-status-checks, and >= 180 s
# to survive the longest poll interval.
slurm-status-command: sacct

# Failed status queries in a row (e.g. a busy slurmdbd) before a job counts as failed.
slurm-status-attempts: 5

# Seconds to wait for an output file to appear on the shared file system after its job ended
# (NFS/Lustre attribute caches lag behind the compute node).
latency-wait: 60

# Resubmit a failed job once: absorbs a node failure or preemption; a genuine bug fails twice
# and is then reported. After a crash of Snakemake itself, see docs/cluster.md (--unlock,
# --rerun-incomplete).
retries: 1

# On a failure, keep running the jobs that do not depend on it (cluster time is precious).
keep-going: true

# Print the log of a failed job, and the shell command of every job, in Snakemake's output.
show-failed-logs: true
printshellcmds: true
