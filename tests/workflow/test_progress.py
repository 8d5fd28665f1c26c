"""`python -m obe progress`: the running jobs' latest progress bars, read from their logs."""
import os
import time

from obe.workflow.progress import latest_line, running


def test_running_jobs_are_the_logs_ending_in_a_fresh_progress_bar(tmp_path):
    logs = tmp_path / "logs" / "train_tabular"
    logs.mkdir(parents=True)
    bar = "chain/oql x64 seeds:  45%|####5     | 90000/200000 [00:10<00:12, 8810.1step/s]"
    (logs / "running.log").write_text(f"chain/oql x64 seeds:   0%|  | 0/200000\r{bar}")
    (logs / "done.log").write_text(f"{bar}\rwrote x.csv.gz: 12 rows, 64 seeds, 9.1s\n")
    (logs / "stale.log").write_text(bar)
    old = time.time() - 3600
    os.utime(logs / "stale.log", (old, old))
    assert latest_line(logs / "running.log") == bar
    assert running(tmp_path, since=600) == [("logs/train_tabular/running.log", bar)]
    assert len(running(tmp_path, since=7200)) == 2  # the stale one too, oldest first
    assert running(tmp_path, since=7200)[0][0] == "logs/train_tabular/stale.log"
