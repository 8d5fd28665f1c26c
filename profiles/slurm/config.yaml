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
  # Memory per job in MB (sbatch --mem); measured rules: set-resources below.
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

# Per-rule resources. The training rules' entries (the generated block at the top of the list)
# are generated from the published run's benchmark files, data/benchmarks/<rule>/*.tsv
# (Snakemake `benchmark:` TSVs: s = wall time, max_rss = peak MB), at 1.5x the largest
# measurement: `python -m obe slurm-resources --write` rewrites them (and the table in
# docs/cluster.md); tests/test_slurm_profile.py fails if a committed benchmark exceeds its
# rule's limit / 1.5. They hold for the committed config (config/config.yaml: deep 50k steps,
# 50-seed final blocks, 20-seed grid points, 64-seed tabular blocks); a larger budget or block
# needs new measurements (runtime grows linearly with steps and with the block's seeds, memory
# by < 1 MB per tabular seed and ~8 MB per deep seed). The slowest jobs are the 50-seed conv
# Taxi ensemble blocks (~95 min wall on a shared 2-core VM).
# The other rules (aggregation, figures, tables: seconds, < 300 MB) keep hand-set entries
# (measured with /usr/bin/time on the 2-core VM, paper config):
#   aggregate_tabular  2.3 s, 150 MB (one env, 4 algos x 64 seeds)
#   fig1/fig3_*        2.5-3.2 s, 180-192 MB
#   table_*            24 s, 241 MB with 2000 bootstrap resamples over 64 seeds
#   report and the rest: the default-resources above.
set-resources:
  # BEGIN measured: by `python -m obe slurm-resources --write` from data/benchmarks/ (and data/partial/*/benchmarks/)
  # (1.5x the largest wall time and peak RSS of the rule's committed jobs, rounded up to 10 min
  # and 100 MB, at least 10 min and 1000 MB); regenerate it, do not edit it.
  theory_taylor_data:  # 1 job(s): <= 1 s wall, <= 154 MB (slowest: taylor.tsv)
    mem_mb: 1000
    runtime: 10
    cpus_per_task: 1
  theory_trace:  # 3 job(s): <= 21 s wall, <= 162 MB (slowest: trace_taxi.tsv)
    mem_mb: 1000
    runtime: 10
    cpus_per_task: 1
  train_count_bonus:  # 9 job(s): <= 11 s wall, <= 232 MB (slowest: chain_oql.tsv)
    mem_mb: 1000
    runtime: 10
    cpus_per_task: 1
  train_count_bonus_scaling:  # 36 job(s): <= 501 s wall, <= 565 MB (slowest: chain400_oql.tsv)
    mem_mb: 1000
    runtime: 20
    cpus_per_task: 1
  train_count_bonus_tune:  # 72 job(s): <= 7 s wall, <= 212 MB (slowest: taxi_oql_eta100.tsv)
    mem_mb: 1000
    runtime: 10
    cpus_per_task: 1
  train_deep:  # 21 job(s): <= 7093 s wall, <= 739 MB (slowest: acrobot_odqn_block0.tsv)
    mem_mb: 1200
    runtime: 180
    cpus_per_task: 1
  train_deep_grid:  # 45 job(s): <= 5221 s wall, <= 903 MB (slowest: taxi_bdqn_conv_h512_noboot.tsv)
    mem_mb: 1400
    runtime: 140
    cpus_per_task: 1
  train_deep_reading:  # 11 job(s): <= 5176 s wall, <= 764 MB (slowest: odqn_baseline_block0.tsv)
    mem_mb: 1200
    runtime: 130
    cpus_per_task: 1
  train_deep_rerun:  # 1 job(s): <= 4147 s wall, <= 673 MB (slowest: taxi_odqn_block1.tsv)
    mem_mb: 1100
    runtime: 110
    cpus_per_task: 1
  train_deep_width:  # 28 job(s): <= 8404 s wall, <= 804 MB (slowest: taxi_odqn_conv_h256_noboot.tsv)
    mem_mb: 1300
    runtime: 220
    cpus_per_task: 1
  train_scaling:  # 44 job(s): <= 2597 s wall, <= 1236 MB (slowest: chain300_oql_block0.tsv)
    mem_mb: 1900
    runtime: 70
    cpus_per_task: 1
  train_scaling_gamma:  # 6 job(s): <= 570 s wall, <= 620 MB (slowest: chain400_ql_block0.tsv)
    mem_mb: 1000
    runtime: 20
    cpus_per_task: 1
  train_sensitivity:  # 117 job(s): <= 116 s wall, <= 358 MB (slowest: budget_x2_head_per_step_taxi_bql_block0.tsv)
    mem_mb: 1000
    runtime: 10
    cpus_per_task: 1
  train_tabular:  # 12 job(s): <= 25 s wall, <= 268 MB (slowest: taxi_bql_block0.tsv)
    mem_mb: 1000
    runtime: 10
    cpus_per_task: 1
  # END measured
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
# and is then reported. After a crash of Snakemake itself, see docs/cluster.md (--unlock; then
# the same command: profiles/default, applied next to this profile, has rerun-incomplete).
retries: 1

# On a failure, keep running the jobs that do not depend on it (cluster time is precious).
keep-going: true

# Print the log of a failed job, and the shell command of every job, in Snakemake's output.
show-failed-logs: true
printshellcmds: true
