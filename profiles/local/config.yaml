# Snakemake 9 profile for the laptop default: every job runs on this machine.
#
#   snakemake figures --profile profiles/local
#
# Named `local`, not `default`: Snakemake applies profiles/default/ to every run implicitly,
# which would also leak these settings into a cluster run with --profile profiles/slurm.
# profiles/default/ holds only what every run wants wherever it runs (a failed job's log in
# the console, incomplete outputs rerun) and is applied next to this profile.

# Run the jobs as local processes (Snakemake's built-in executor).
executor: local

# Use at most 2 CPU cores at once; each training job uses its rule's `threads` (1) cores.
# Raise to your core count (`nproc`), or use `cores: all`.
cores: 2

# On a failure, finish the jobs that do not depend on it before exiting non-zero.
keep-going: true

# Print the log of a failed job, and the shell command of every job.
show-failed-logs: true
printshellcmds: true
