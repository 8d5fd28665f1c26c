"""Stage: training. One job: a run spec in, a checked run table out (tabular, deep, the run-spec
check and the numerical guards that stop a job before it writes a non-finite table)."""
