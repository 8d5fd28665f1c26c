#!/usr/bin/env bash
# Prove profiles/slurm on a real single-node SLURM cluster (Debian packages, no systemd).
#
#   sudo bash .ci/slurm_test.sh             # or: CI=1 bash .ci/slurm_test.sh (as root)
#   VENV=/path/to/venv  SMK_TIMEOUT=1200    # optional: venv to use, limit per snakemake run (s)
#
# Phases: install slurmctld/slurmd/slurm-client/munge (no accounting: the run uses
# `--slurm-status-command squeue`), start munged/slurmctld/slurmd without systemd, install
# snakemake-executor-plugin-slurm==2.8.0 into $VENV, run a slice of the smoke DAG through SLURM
# with profiles/slurm (issue 37: the smallest DAG that still shows what this test guards: two
# figures, one tabular and one deep, so every kind of job the profile sizes runs there: tabular
# training, aggregation, the deep grid, its selection, the deep finals, cheap local rules),
# check every target, compare with the same jobs run locally with profiles/local (the suite's
# smoke tree where it exists), check that every training table is byte-identical, cancel a
# training job mid-run (scancel) and check
# that `retries` resubmits it and the tables stay byte-identical, check that a failing SLURM
# job makes snakemake exit non-zero naming its rule, and stop every daemon this script
# started, by PID (trap on EXIT).
# Without root or apt-get it prints SKIP and exits 0, except under CI=1, where it fails.
# Recipe and pitfalls: ../shared/notes/slurm-single-node.md.
set -euo pipefail

cd "$(dirname "$0")/.."
VENV=${VENV:-.venv}
SMK_TIMEOUT=${SMK_TIMEOUT:-1200}
SLURM_ROOT=results/smoke_slurm          # output roots: never the developer's results/smoke
LOCAL_ROOT=results/smoke_local
LOGDIR=results/slurm_ci                 # snakemake outputs of each phase, for CI artifacts
# the slice of the smoke DAG (paths under the root $1): Fig. 3's Chain panel and deep Taxi panel
targets() { echo "$1/figures/fig3_returns_chain.pdf" "$1/figures/fig3_returns_taxi_deep.pdf"; }
SMOKE=(--configfile config/smoke.yaml)
POLL=${POLL:-10}   # first status check (s); ~ one job's length here (snakemake start + task)
T0=$(date +%s)

# ------------------------------------------------------------------ skip or run
in_ci() { [ "${CI:-}" = 1 ] || [ "${CI:-}" = true ]; }
skip_reason=""
if [ "$(id -u)" != 0 ]; then
  skip_reason="not root (installing SLURM needs root)"
elif ! command -v apt-get >/dev/null; then
  skip_reason="apt-get not available (needs Debian/Ubuntu packages)"
fi
if [ -n "$skip_reason" ]; then
  if in_ci; then echo "FAIL: CI=1 but the SLURM test cannot run: $skip_reason" >&2; exit 1; fi
  echo "SKIP: SLURM integration test not run: $skip_reason"
  exit 0
fi
[ -x "$VENV/bin/snakemake" ] || { echo "FAIL: no snakemake in VENV=$VENV" >&2; exit 1; }
export PATH="$(cd "$VENV/bin" && pwd):$PATH"   # sbatch --export=ALL carries it into the jobs

# ------------------------------------------------------------------ timing and cleanup
TIMINGS=()
phase_start() { PHASE=$1; PT0=$(date +%s); echo; echo "=== phase $PHASE"; }
phase_end() { local dt=$(( $(date +%s) - PT0 )); TIMINGS+=("$PHASE ${dt}s"); echo "=== phase $PHASE: ${dt}s"; }
fail() { echo "FAIL: $*" >&2; exit 1; }

STARTED_PIDS=()          # "name:pid" of every daemon this script started
CREATED_POLICY=0 SLURM_CONF_BACKUP="" WROTE_SLURM_CONF=0 ADDED_HOSTS_LINE=""
cleanup() {
  local rc=$?
  set +e
  if [ ${#STARTED_PIDS[@]} -gt 0 ]; then
    echo; echo "=== cleanup: stopping daemons started here"
    if printf '%s\n' "${STARTED_PIDS[@]}" | grep -q '^slurmctld:'; then
      scancel --user="$(id -un)" 2>/dev/null      # a timed-out run may leave jobs behind
      for _ in $(seq 20); do [ -z "$(squeue -h 2>/dev/null)" ] && break; sleep 0.5; done
    fi
    local entry name pid i
    for ((i=${#STARTED_PIDS[@]}-1; i>=0; i--)); do   # reverse start order: slurmd first
      entry=${STARTED_PIDS[$i]}; name=${entry%%:*}; pid=${entry#*:}
      kill -0 "$pid" 2>/dev/null || { echo "  $name (pid $pid) already gone"; continue; }
      kill "$pid"
      for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
      if kill -0 "$pid" 2>/dev/null; then kill -9 "$pid"; echo "  $name (pid $pid) SIGKILLed";
      else echo "  $name (pid $pid) stopped"; fi
    done
    # A cancelled job's snakemake can outlive its job step (it ignores SIGTERM); these
    # carry this script's output root on their command line.
    for pid in $(pgrep -f -- "output_root=($SLURM_ROOT|$LOCAL_ROOT)( |\$)" || true); do
      kill -9 "$pid" 2>/dev/null && echo "  leftover job process $pid SIGKILLed"
    done
  fi
  [ "$CREATED_POLICY" = 1 ] && rm -f /usr/sbin/policy-rc.d
  # Put slurm.conf back as it was. Left behind without a controller, it makes every
  # `scontrol` wait ~9 s, and the plugin runs `scontrol show config` when snakemake starts.
  if [ -n "$SLURM_CONF_BACKUP" ]; then mv -f "$SLURM_CONF_BACKUP" /etc/slurm/slurm.conf
  elif [ "$WROTE_SLURM_CONF" = 1 ]; then rm -f /etc/slurm/slurm.conf; fi
  [ -n "$ADDED_HOSTS_LINE" ] && sed -i "\|^$ADDED_HOSTS_LINE\$|d" /etc/hosts
  echo; echo "=== timings"
  for t in "${TIMINGS[@]}"; do echo "  $t"; done
  echo "  total $(( $(date +%s) - T0 ))s"
  if [ $rc = 0 ]; then echo "PASS: SLURM integration test"; else echo "FAIL: SLURM integration test (rc $rc)"; fi
  exit $rc
}
trap cleanup EXIT

pid_alive() { [ -s "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }

# `--config` entries that move every output path of the smoke config (output_root and each
# top-level path under it: figures_dir, report_dir, ...) to the root $1.
root_config() {
  python - "$1" <<'EOF'
import sys, yaml
cfg = yaml.safe_load(open("config/smoke.yaml"))
old, new = cfg["output_root"], sys.argv[1]
for key, val in cfg.items():
    if isinstance(val, str) and (val == old or val.startswith(old + "/")):
        print(f"{key}={new}{val[len(old):]}")
EOF
}

# Run snakemake under a hard limit: SIGTERM does not stop a snakemake waiting on SLURM, so
# `timeout -k` follows with SIGKILL. Output goes to the console and to $LOGDIR/<name>.log.
smk() {
  local name=$1; shift
  set +e
  timeout -k 30 "$SMK_TIMEOUT" snakemake "$@" 2>&1 | tee "$LOGDIR/$name.log"
  local rc=${PIPESTATUS[0]}
  set -e
  if [ "$rc" = 124 ] || [ "$rc" = 137 ]; then
    drop_stale_locks
    fail "snakemake ($name) hit the ${SMK_TIMEOUT}s limit"
  fi
  return "$rc"
}

# A SIGKILLed snakemake leaves its locks in .snakemake/locks; drop those whose outputs all lie
# in this script's output roots (never another run's), so the next run is not refused.
drop_stale_locks() {
  local out
  for out in .snakemake/locks/*.output.lock; do
    [ -e "$out" ] || continue
    grep -qv -e "^$SLURM_ROOT/" -e "^$LOCAL_ROOT/" -e "^$PWD/$LOCAL_ROOT/" "$out" && continue
    echo "removing stale lock ${out%.output.lock}.{input,output}.lock"
    rm -f "$out" "${out%.output.lock}.input.lock"
  done
}

# ------------------------------------------------------------------ 1. packages
phase_start install
PKGS="slurmctld slurmd slurm-client munge"
n_ok=$(dpkg-query -W -f '${Status}\n' $PKGS 2>/dev/null | grep -c '^install ok installed$' || true)
if [ "$n_ok" != 4 ]; then
  if [ ! -e /usr/sbin/policy-rc.d ]; then   # keep apt from starting the daemons itself
    printf '#!/bin/sh\nexit 101\n' > /usr/sbin/policy-rc.d; chmod +x /usr/sbin/policy-rc.d
    CREATED_POLICY=1
  fi
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends $PKGS >/dev/null
else
  echo "packages already installed: $PKGS"
fi
dpkg-query -W slurmctld munge
phase_end

# ------------------------------------------------------------------ 2. daemons
phase_start daemons
for d in slurmctld slurmd; do
  pid_alive /run/slurm/$d.pid && fail "$d already runs here (pid $(cat /run/slurm/$d.pid)); not touching it"
done
[ -s /etc/munge/munge.key ] || mungekey --create --keyfile=/etc/munge/munge.key
chown munge:munge /etc/munge/munge.key; chmod 400 /etc/munge/munge.key
install -d -o munge -g munge -m 755 /run/munge       # normally made by systemd-tmpfiles
if pid_alive /run/munge/munged.pid; then
  echo "munged already running (pid $(cat /run/munge/munged.pid)): using it, will not stop it"
else
  runuser -u munge -- /usr/sbin/munged
  for _ in $(seq 50); do pid_alive /run/munge/munged.pid && break; sleep 0.1; done
  STARTED_PIDS+=("munged:$(cat /run/munge/munged.pid)")
fi
munge -n | unmunge >/dev/null

H=$(hostname -s)
if ! getent hosts "$H" >/dev/null; then
  ADDED_HOSTS_LINE="127.0.0.1 $H"; echo "$ADDED_HOSTS_LINE" >> /etc/hosts
fi
# The CI partition has the profile's partition name, so the profile runs unmodified.
PARTITION=$(python -c 'import yaml; print(yaml.safe_load(open("profiles/slurm/config.yaml"))["default-resources"]["slurm_partition"])')
MEM=$(( $(free -m | awk '/^Mem:/{print $7}') * 9 / 10 ))
install -d -o slurm -g slurm /var/spool/slurmctld /var/log/slurm /run/slurm
install -d /var/spool/slurmd
if [ -e /etc/slurm/slurm.conf ] && ! grep -q '^# written by obe-artifact .ci/slurm_test.sh' /etc/slurm/slurm.conf; then
  SLURM_CONF_BACKUP=/etc/slurm/slurm.conf.obe-ci-backup; cp -a /etc/slurm/slurm.conf "$SLURM_CONF_BACKUP"
fi
WROTE_SLURM_CONF=1
# No accounting (fast): status via squeue, which needs MinJobAge >= 3 x the first status
# check interval and longer than the longest poll (180 s); 600 is safe.
cat > /etc/slurm/slurm.conf <<EOF
# written by obe-artifact .ci/slurm_test.sh
ClusterName=ci
SlurmctldHost=$H
SlurmUser=slurm
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurm/slurmctld.pid
SlurmdPidFile=/run/slurm/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
MinJobAge=600
MpiDefault=none
NodeName=$H CPUs=$(nproc) RealMemory=$MEM State=UNKNOWN
PartitionName=$PARTITION Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
/usr/sbin/slurmctld -c        # -c: forget jobs and node states of an earlier run
for _ in $(seq 50); do pid_alive /run/slurm/slurmctld.pid && break; sleep 0.1; done
STARTED_PIDS+=("slurmctld:$(cat /run/slurm/slurmctld.pid)")
/usr/sbin/slurmd
for _ in $(seq 50); do pid_alive /run/slurm/slurmd.pid && break; sleep 0.1; done
STARTED_PIDS+=("slurmd:$(cat /run/slurm/slurmd.pid)")
for _ in $(seq 60); do sinfo -h -o %t 2>/dev/null | grep -qx idle && break; sleep 1; done
sinfo
sinfo -h -o %t | grep -qx idle || { tail -20 /var/log/slurm/slurm*.log; fail "node never became idle"; }
timeout 60 srun -N1 hostname >/dev/null || fail "srun hostname failed"
scontrol show config | grep -E '^(MinJobAge|AccountingStorageType)'
phase_end

# ------------------------------------------------------------------ 3. executor plugin
phase_start plugin
"$VENV/bin/python" -m pip install -q --disable-pip-version-check snakemake-executor-plugin-slurm==2.8.0
"$VENV/bin/python" -m pip show snakemake-executor-plugin-slurm | grep -E '^(Name|Version)'
phase_end

mkdir -p "$LOGDIR"
# ------------------------------------------------------------------ 4. smoke DAG on SLURM
phase_start slurm_run
rm -rf "$SLURM_ROOT"
mapfile -t SLURM_CFG < <(root_config "$SLURM_ROOT")
mapfile -t LOCAL_CFG < <(root_config "$PWD/$LOCAL_ROOT")  # absolute: as the suite's tree
echo "output overrides: ${SLURM_CFG[*]}"
# CI-only overrides: this cluster has no accounting (squeue, not sacct), and a short first
# status check instead of the profile's 30 s keeps CI short (each DAG level waits for one).
SLURM_ARGS=(--profile profiles/slurm --slurm-status-command squeue
            --slurm-init-seconds-before-status-checks "$POLL")
smk slurm_run $(targets "$SLURM_ROOT") "${SMOKE[@]}" "${SLURM_ARGS[@]}" --config "${SLURM_CFG[@]}" \
  || fail "SLURM smoke run failed"
n_sub=$(grep -c 'has been submitted with SLURM jobid' "$LOGDIR/slurm_run.log" || true)
echo "SLURM jobs submitted: $n_sub"
[ "$n_sub" -gt 0 ] || fail "no job went through SLURM"
phase_end

# ------------------------------------------------------------------ 5. every target produced
phase_start check_targets
# --summary lists every output of the DAG with its status; all must exist and be up to date.
snakemake $(targets "$SLURM_ROOT") "${SMOKE[@]}" --config "${SLURM_CFG[@]}" --summary 2>/dev/null > "$LOGDIR/slurm_summary.tsv"
python - "$LOGDIR/slurm_summary.tsv" <<'EOF'
import csv, os, sys
rows = list(csv.DictReader(open(sys.argv[1]), delimiter="\t"))
bad = [r for r in rows if r["status"] != "ok" or r["plan"] != "no update"
       or not os.path.getsize(r["output_file"])]
print(f"{len(rows)} targets, {len(bad)} missing or out of date")
for r in bad:
    print("  ", r["output_file"], r["status"], r["plan"])
sys.exit(1 if bad or not rows else 0)
EOF
phase_end

# ------------------------------------------------------------------ 6. same DAG locally
phase_start local_run
# .ci/run's test suite ran the smoke DAG locally into $LOCAL_ROOT (OBE_SMOKE_ROOT, the same
# paths): where that tree is complete and up to date, it is the local run; else run it here.
if [ -d "$LOCAL_ROOT" ] && snakemake -n $(targets "$PWD/$LOCAL_ROOT") "${SMOKE[@]}" --config "${LOCAL_CFG[@]}" 2>&1 \
     | grep -q "Nothing to be done"; then
  echo "local run: the test suite's smoke tree $LOCAL_ROOT (complete, up to date)"
else
  rm -rf "$LOCAL_ROOT"
  smk local_run $(targets "$PWD/$LOCAL_ROOT") "${SMOKE[@]}" --profile profiles/local --config "${LOCAL_CFG[@]}" \
    || fail "local smoke run failed"
fi
phase_end

# ------------------------------------------------------------------ 7. byte-identical tables
phase_start compare
(cd "$SLURM_ROOT" && find runs grid -mindepth 2 -name '*.csv.gz' | sort) > "$LOGDIR/slurm_tables.txt"
# the local tree may hold more (the suite's whole smoke DAG): every SLURM table must be there
n_tab=$(wc -l < "$LOGDIR/slurm_tables.txt")
[ "$n_tab" -gt 0 ] || fail "no training tables"
while read -r f; do
  cmp "$SLURM_ROOT/$f" "$LOCAL_ROOT/$f" || fail "training table differs: $f"
done < "$LOGDIR/slurm_tables.txt"
echo "$n_tab training tables byte-identical (SLURM vs local)"
phase_end

# ------------------------------------------------------------------ 8. a job cancelled mid-run
phase_start cancel_retry
# A training job is cancelled while it trains (`scancel`, as an admin, a preemption or a drained
# node would). The plugin reports it failed (CANCELLED), the profile's `retries: 1` resubmits
# it, the run completes, and the table is the same bytes as the local run's.
victim=$(grep -m1 '^runs/deep/taxi/odqn/' "$LOGDIR/slurm_tables.txt" \
         || grep -m1 '^runs/' "$LOGDIR/slurm_tables.txt")   # the longest smoke job if present
rule=train_tabular; case $victim in runs/deep/*) rule=train_deep ;; esac
echo "deleting $SLURM_ROOT/$victim (rule $rule) and rerunning; its job is cancelled mid-run"
rm -f "$SLURM_ROOT/$victim"
# the deleted table itself is the target: Snakemake does not rebuild a missing intermediate file
# for a target that is still up to date
smk cancel_run "$SLURM_ROOT/$victim" --configfile config/smoke.yaml "${SLURM_ARGS[@]}" \
  --config "${SLURM_CFG[@]}" &
SMK_PID=$!
job=""
while kill -0 "$SMK_PID" 2>/dev/null; do   # until the job's trainer runs (bounded by smk's timeout)
  if pgrep -f -- "obe train .*--out $SLURM_ROOT/$victim" >/dev/null; then
    for id in $(squeue -h -t RUNNING -o %i); do
      scontrol show job -o "$id" | grep -q "$rule" && { job=$id; break; }
    done
    [ -n "$job" ] && break
  fi
  sleep 0.2
done
if [ -z "$job" ]; then
  wait "$SMK_PID" || true
  fail "never saw the $rule job of $victim running (see $LOGDIR/cancel_run.log)"
fi
echo "scancel $job (the running $rule job of $victim)"
scancel "$job"
wait "$SMK_PID" || fail "the run with a cancelled job did not complete (see $LOGDIR/cancel_run.log)"
grep -E "SLURM-job '$job' failed" "$LOGDIR/cancel_run.log" \
  || fail "the cancelled SLURM job $job was not reported as failed"
grep -E "Trying to restart job" "$LOGDIR/cancel_run.log" \
  || fail "the cancelled job was not resubmitted through retries"
[ -s "$SLURM_ROOT/$victim" ] || fail "$victim missing after the retry"
while read -r f; do
  cmp "$SLURM_ROOT/$f" "$LOCAL_ROOT/$f" || fail "training table differs after the retry: $f"
done < "$LOGDIR/slurm_tables.txt"
for f in $(cd "$SLURM_ROOT" && find summary -name '*.csv.gz' | sort); do
  cmp "$SLURM_ROOT/$f" "$LOCAL_ROOT/$f" || fail "summary table differs after the retry: $f"
done
echo "cancelled job resubmitted; every training and summary table byte-identical to the local run"
phase_end

# ------------------------------------------------------------------ 9. a failing job
phase_start failing_job
# A realistic failure: one run table is damaged on the shared file system after training
# (a bad copy, a disk fault). Its newer mtime makes the env's aggregate job rerun on SLURM,
# where reading the table fails. snakemake must exit non-zero, having seen the SLURM job
# fail, and name the rule.
bad_table=$SLURM_ROOT/$(grep -m1 '^runs/tabular/' "$LOGDIR/slurm_tables.txt")  # -> aggregate_tabular
echo "damaging $bad_table"
head -c 100 "$LOCAL_ROOT/${bad_table#"$SLURM_ROOT"/}" > "$bad_table"
# --retries 0: the profile's one retry would only repeat the same failure (~30 s more).
if smk failing_run $(targets "$SLURM_ROOT") "${SMOKE[@]}" "${SLURM_ARGS[@]}" --retries 0 --config "${SLURM_CFG[@]}"; then
  fail "snakemake exited 0 although a SLURM job failed"
fi
grep -q 'Error in rule aggregate_tabular' "$LOGDIR/failing_run.log" \
  || fail "snakemake output does not name the failing rule aggregate_tabular"
grep -Eq "SLURM-job '[0-9]+' failed" "$LOGDIR/failing_run.log" \
  || fail "the failure was not reported from SLURM's job state"
grep -E "SLURM-job '[0-9]+' failed|Error in rule" "$LOGDIR/failing_run.log" | sort -u
echo "failing SLURM job: snakemake exited non-zero and named rule aggregate_tabular"
cp "$LOCAL_ROOT/${bad_table#"$SLURM_ROOT"/}" "$bad_table"   # repair (tables are identical)
phase_end
