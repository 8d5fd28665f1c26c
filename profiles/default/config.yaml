# Snakemake 9 workflow profile: Snakemake applies profiles/default/ (next to the Snakefile) to
# every run of this workflow, with or without `--profile profiles/slurm` (or profiles/local);
# its keys win over that profile's, so it holds only what every run here wants and nothing about
# where jobs run (executor, cores, resources: those are the other profiles' business).
# `--workflow-profile none` skips it.

# A failed job's log is printed in the console: the job's one `error: <file>: ...; delete it and
# rerun` line (and the command's own message) reaches the reader, not only its log file.
show-failed-logs: true

# Outputs of jobs that an interrupted Snakemake never saw finish (Ctrl-C, a killed terminal,
# a reboot) are rerun on the next run instead of stopping it with IncompleteFilesException:
# every job writes through a temporary file and a rename, so such an output is at worst
# recomputed, never half-written (docs/reliability.md).
rerun-incomplete: true

# The console: Snakemake's own, with job lines over 300 characters (the file lists of `input:`
# and `reason:`, a failed job's `shell:`) cut at an item boundary and marked; error messages are
# never cut, and the whole text is in Snakemake's log under .snakemake/log/. The plugin is
# src/snakemake_logger_plugin_obe (installed with the package; `--logger` on the command line
# replaces it).
logger: obe
