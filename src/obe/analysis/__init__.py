"""Stage: analysis. Tables in, tables out: statistics (intervals, Kaplan-Meier), aggregation of
run tables into curves and scores, grid selection, sensitivity readings, chain scaling. Never
imports training or algorithms."""
