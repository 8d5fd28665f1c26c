"""Workflow glue: the config (loading, validation, every config rule), the run specs the config
gives each job, the DAG's path helpers and the by-parts runs. What the Snakefile imports."""
