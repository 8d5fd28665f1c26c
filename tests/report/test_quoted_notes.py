"""Issue 35 item 6 for three dated notes: docs/deep_speed.md (what the deep jobs cost, the speed
measurements of issue 22), docs/deep_taxi_diagnosis.md (issue 13's diagnosis of deep Taxi) and
docs/reliability.md (faults and bad input).

Every number such a note shows is either quoted here from the file it comes from (a benchmark
record under ``data/benchmarks/``, ``data/machines.json``, a table under ``figures/``, the
config, the schema, a test's own constant, or one of those files as committed in a named git
revision where the note says so: a revision is immutable, so such a quote cannot drift) or a
literal of one of quoting.py's kinds. ``measured`` marks the numbers of a dated run whose output
is not committed (timings, profiles, the diagnosis traces); the commands the note gives for them
are in COMMANDS, and the test checks the note still names them and their scripts exist.
For docs/reliability.md the sources are also the code and the tests themselves: each bad-input
row's error line is recomputed from the test's own input where that needs no trained table
(validate() for a config, the CLI for an argument), and its test inputs are read off the test's
source; ``example`` marks the inputs left, ``measured`` what only a run of the named test prints.
Quotes and literals are matched against the note with its whitespace collapsed, so a quote may
span a line break of the source text.
"""
from __future__ import annotations

import io
import json
import lzma
import math
import re
import subprocess
import sys
from functools import lru_cache
from pathlib import Path

import pandas as pd
import pytest
import yaml

from obe.workflow.config import PAPER_CONFIG, SMOKE_OVERLAY, load_config

from tests.report.quoting import NUMBER, commands_exist, stale, unsourced

ROOT = Path(__file__).resolve().parents[2]
FIG = ROOT / "figures"
DATA = ROOT / "data"


def _flat(text: str) -> str:
    return " ".join(text.split())


DOCS = {name: _flat((ROOT / "docs" / f"{name}.md").read_text())
        for name in ("deep_speed", "deep_taxi_diagnosis", "reliability")}


# --- sources ---------------------------------------------------------------------------------

def _csv(name: str) -> pd.DataFrame:
    return pd.read_csv(FIG / name)


def _has_history(commit: str) -> None:
    """Skip where the named revision is not in this checkout (an archive or a shallow clone has
    no history): such a quote is of the files as committed then, checkable only with them."""
    ok = subprocess.run(["git", "cat-file", "-e", f"{commit}^{{commit}}"], cwd=ROOT,
                        capture_output=True, timeout=60).returncode == 0
    if not ok:
        pytest.skip(f"the note quotes files as committed in {commit}, which this checkout's "
                    "git history does not hold")


@lru_cache(maxsize=None)
def _git(commit: str, path: str) -> bytes:
    """``path`` as committed in ``commit`` (the note names the revision)."""
    _has_history(commit)
    return subprocess.run(["git", "show", f"{commit}:{path}"], cwd=ROOT, check=True,
                          capture_output=True, timeout=60).stdout


def _git_files(commit: str, folder: str) -> list[str]:
    _has_history(commit)
    out = subprocess.run(["git", "ls-tree", "-r", "--name-only", commit, folder], cwd=ROOT,
                         check=True, capture_output=True, text=True, timeout=60).stdout
    return out.split()


def _bench_row(text: str) -> dict:
    """A Snakemake benchmark record: a header line and one line of values."""
    head, values = text.splitlines()[:2]
    row = dict(zip(head.split("\t"), values.split("\t")))
    return {key: float(value) for key, value in row.items() if key != "h:m:s"}


def _bench(path: str) -> dict:
    """``data/benchmarks/<path>`` as in the working tree."""
    return _bench_row((DATA / "benchmarks" / path).read_text())


def _bench_at(commit: str, path: str) -> dict:
    return _bench_row(_git(commit, path).decode())


def _machine(path: str) -> str:
    """The host CPU a benchmark file was measured on (data/machines.json)."""
    return json.loads((DATA / "machines.json").read_text())[f"benchmarks/{path}"]["host_cpu"]


def _config() -> dict:
    return load_config(PAPER_CONFIG)


def _smoke() -> dict:
    return load_config(PAPER_CONFIG, SMOKE_OVERLAY)


def _schema() -> dict:
    return yaml.safe_load((ROOT / "config" / "schema.yaml").read_text())


def _source(path: str) -> str:
    return (ROOT / path).read_text()


def _constant(path: str, pattern: str) -> str:
    """The one match of ``pattern``'s group in a source file (a test's or the code's constant)."""
    found = re.findall(pattern, _source(path))
    assert len(found) == 1, (path, pattern, found)
    return found[0]


def _k(x: float) -> str:
    """A count or CPU-s as the notes print them: thousands separated by commas."""
    return f"{x:,.0f}"


def _deviation(title: str) -> int:
    """The number of the deviation of paper/deviations.md whose title starts with ``title``."""
    found = re.findall(rf"^(\d+)\. \*\*{re.escape(title)}", _source("paper/deviations.md"),
                       flags=re.M)
    assert len(found) == 1, (title, found)
    return int(found[0])


# --- docs/deep_speed.md ----------------------------------------------------------------------

#: the committed revisions the note names for records that later regenerations replaced
DEEP_50K = "204789f"      # 2026-12-15: the deep half at 50k steps (autograd)
READINGS_FAST = "e8b1cbb"  # 2026-12-16: the first deep readings on the fused engine
DQN_PARTS = "7b76b56"     # 2026-12-22: the Taxi DQN finals at the finished grid (2 blocks of 50)


def _cost(path: str) -> tuple[float, float]:
    r = _bench(path)
    return r["s"], r["cpu_time"]


def _cost_range(paths) -> str:
    walls, cpus = zip(*(_cost(p) for p in paths))
    return (f"{_k(min(walls))}-{_k(max(walls))} s wall, "
            f"{_k(min(cpus))}-{_k(max(cpus))} CPU-s")


def _cost_one(path: str) -> str:
    wall, cpu = _cost(path)
    return f"{_k(wall)} s wall, {_k(cpu)} CPU-s"


def _old_deep_half() -> dict[str, float]:
    """The deep half's CPU-s as committed in DEEP_50K, split as the note splits it."""
    out = {"total": 0.0, "conv_grid": 0.0, "n_conv_grid": 0, "conv_final": 0.0, "rest": 0.0,
           "n_taxi_final": 0}
    for path in _git_files(DEEP_50K, "data/benchmarks/train_deep") + \
            _git_files(DEEP_50K, "data/benchmarks/train_deep_grid"):
        cpu = _bench_at(DEEP_50K, path)["cpu_time"]
        name = path.rsplit("/", 1)[1]
        out["total"] += cpu
        if "grid" in path and name.startswith("taxi") and "_conv_" in name:
            out["conv_grid"] += cpu
            out["n_conv_grid"] += 1
        elif "grid" not in path and name.startswith(("taxi_bdqn", "taxi_odqn")):
            out["conv_final"] += cpu
        else:
            out["rest"] += cpu
        if "grid" not in path and name.startswith("taxi"):
            out["n_taxi_final"] += 1
    return out


def _conv_params(hidden: int, seeds: int, config: dict) -> float:
    """Parameters of a block of Taxi conv heads (obe.algorithms.deep.networks.ConvHeads: conv
    (C, K+1), l1 (M, H, F+1), w2 (M, A, H), b2 (M, A) per seed), from the config's network."""
    from obe.algorithms.deep.networks import ConvHeads, taxi_images
    from obe.environments.tabular import make_model

    taxi = config["deep"]["envs"]["taxi"]
    model = make_model("taxi", **config["tabular"]["envs"]["taxi"]["model"])
    heads = ConvHeads(taxi_images(model), model.n_actions, config["deep"]["common"]["n_members"],
                      hidden, taxi["conv_channels"], taxi["conv_stride"], device="cpu")
    m, a, h, f, c, k = heads.M, heads.A, heads.H, heads.F, heads.C, heads.K
    return seeds * (c * (k + 1) + m * h * (f + 1) + m * a * h + m * a), heads


def _speed_quotes() -> dict[str, str]:
    c = _config()
    deep, common = c["deep"], c["deep"]["common"]
    choice = json.loads((DATA / "grid" / "taxi_choice.json").read_text())
    acro = json.loads((DATA / "grid" / "acrobot_choice.json").read_text())
    h_taxi, h_acro = choice["odqn"]["hidden"], acro["odqn"]["hidden"]
    blk_taxi, blk_acro = deep["final"]["block_size"]["taxi"], deep["final"]["block_size"]["acrobot"]
    grid_n = deep["grid"]["seeds"]["count"]
    steps_k = deep["final"]["n_steps"] // 1000
    q: dict[str, str] = {}

    # "What a job costs": data/benchmarks/ (machine per file in data/machines.json)
    reading = "train_deep_reading/odqn_baseline_block0.tsv"
    two = ["train_deep_reading/odqn_qe_continuing_block0.tsv",
           "train_deep_reading/odqn_qe_own_torso_block0.tsv"]
    assert _machine(reading) == "znver1" and {_machine(p) for p in two} == {"znver3"}
    q["| job (fused + FTZ, 50k steps) | AMD EPYC znver1 | AMD EPYC znver3 |"] = (
        f"| job (fused + FTZ, {steps_k}k steps) | AMD EPYC {_machine(reading)} | "
        f"AMD EPYC {_machine(two[0])} |")
    q["| Taxi ODQN conv 256, 20 seeds (a reading) | 5,176 s wall, 4,837 CPU-s | "
      "2,791-2,918 s wall, 2,302-2,392 CPU-s (two at once) |"] = (
        f"| Taxi ODQN conv {h_taxi}, {grid_n} seeds (a reading) | {_cost_one(reading)} | "
        f"{_cost_range(two)} (two at once) |")
    rows = {
        "| Taxi ODQN conv 256, 20 seeds (final block 0) | | 2,571 s wall, 2,453 CPU-s |":
            ("ODQN", "final block 0", "train_deep/taxi_odqn_block0.tsv", ""),
        "| Taxi BDQN conv 256, 20 seeds (reading bdqn_baseline_common) | | 2,236 s wall, "
        "2,094 CPU-s |": ("BDQN", "reading bdqn_baseline_common",
                          "train_deep_reading/bdqn_baseline_common_block0.tsv", ""),
        "| Taxi BDQN conv 256, 20 seeds (final block 0) | | 2,808 s wall, 2,449 CPU-s |":
            ("BDQN", "final block 0", "train_deep/taxi_bdqn_block0.tsv", ""),
        "| Taxi BDQN conv 256 head per step, 20 seeds (a reading) | | 3,472 s wall, 2,513 CPU-s "
        "(beside a published-mode regeneration) |":
            ("BDQN", "a reading", "train_deep_reading/bdqn_head_per_step_block0.tsv",
             " (beside a published-mode regeneration)"),
    }
    for quoted, (algo, what, path, note) in rows.items():
        assert _machine(path) == "znver3"
        per_step = " head per step" if "head_per_step" in path else ""
        n = blk_taxi if "final" in what else grid_n
        q[quoted] = (f"| Taxi {algo} conv {h_taxi}{per_step}, {n} seeds ({what}) | | "
                     f"{_cost_one(path)}{note} |")
    a0, a1 = "train_deep/acrobot_odqn_block0.tsv", "train_deep/acrobot_odqn_block1.tsv"
    assert (_machine(a0), _machine(a1)) == ("znver1", "znver3")
    q["| Acrobot ODQN mlp 512, 50 seeds | 7,093 s wall, 6,502 CPU-s (block 0) | "
      "3,946 s wall, 2,937 CPU-s (block 1, beside the same) |"] = (
        f"| Acrobot ODQN mlp {h_acro}, {blk_acro} seeds | {_cost_one(a0)} (block 0) | "
        f"{_cost_one(a1)} (block 1, beside the same) |")
    # a 50-seed block at the reading's znver1 rate, to the half hour
    hours = _cost(reading)[0] * blk_acro / grid_n / 3600
    q["a 50-seed conv 256 Taxi block (~3.5 h on znver1)"] = (
        f"a {blk_acro}-seed conv {h_taxi} Taxi block (~{round(hours * 2) / 2:g} h on "
        f"{_machine(reading)})")
    q["cuts the Taxi finals into blocks of 20"] = f"cuts the Taxi finals into blocks of {blk_taxi}"
    dqn = [f"train_deep/taxi_dqn_block{b}.tsv" for b in range(deep["final"]["seeds"]["count"]
                                                            // blk_taxi)]
    old = [p for p in _git_files(DQN_PARTS, "data/partial/deep_fused/benchmarks/train_deep")
           if "taxi_dqn_block" in p]
    q["costs 765 CPU-s in 5 blocks of 20 against 493 in 2 of 50"] = (
        f"costs {_k(sum(_cost(p)[1] for p in dqn))} CPU-s in {len(dqn)} blocks of {blk_taxi} "
        f"against {_k(sum(_bench_at(DQN_PARTS, p)['cpu_time'] for p in old))} in {len(old)} of "
        f"{deep['final']['seeds']['count'] // len(old)}")

    # "Second round": whole blocks from the benchmark files as committed then
    old_grid = _bench_at(DEEP_50K, "data/benchmarks/train_deep_grid/taxi_bdqn_conv_h128_boot.tsv")
    fast_b = _bench_at(READINGS_FAST,
                       "data/benchmarks/train_deep_reading/bdqn_baseline_common_block0.tsv")
    fast_o = _bench_at(READINGS_FAST, "data/benchmarks/train_deep_reading/odqn_baseline_block0.tsv")
    speedup = old_grid["cpu_time"] / fast_b["cpu_time"]
    q["before the 2026-12-23 regeneration replaced it) 2,293 CPU-s"] = (
        f"before the 2026-12-23 regeneration replaced it) {_k(old_grid['cpu_time'])} CPU-s")
    q["as committed in e8b1cbb) 1,078 CPU-s: **2.13x on the whole loop"] = (
        f"as committed in {READINGS_FAST}) {_k(fast_b['cpu_time'])} CPU-s: **{speedup:.2f}x on "
        f"the whole loop")
    q["ODQN fused + FTZ on the same seeds: 1,130 CPU-s"] = (
        f"ODQN fused + FTZ on the same seeds: {_k(fast_o['cpu_time'])} CPU-s")
    odqn_old = [_bench_at(DEEP_50K, f"data/benchmarks/train_deep/taxi_odqn_block{b}.tsv")
                ["cpu_time"] for b in (0, 1)]
    old_n = deep["final"]["seeds"]["count"] // 2  # the 50k finals were two blocks of 50
    per20 = sum(odqn_old) / 2 * grid_n / old_n
    q["the finals' 50-seed autograd blocks cost 5,326-5,329 CPU-s, 2,131 per 20 seeds: ~1.9x"] = (
        f"the finals' {old_n}-seed autograd blocks cost {_k(min(odqn_old))}-{_k(max(odqn_old))} "
        f"CPU-s, {_k(per20)} per {grid_n} seeds: ~{per20 / fast_o['cpu_time']:.1f}x")
    half = _old_deep_half()
    conv = half["conv_grid"] + half["conv_final"]
    projected = conv / round(speedup, 2)
    q["(43,116 CPU-s committed then, 204789f)"] = f"({_k(half['total'])} CPU-s committed then, " \
                                                  f"{DEEP_50K})"
    q["the 11 Taxi conv grid points 9,911 CPU-s and the four conv final blocks 21,943) at 2.13x "
      "cost ~14,950 CPU-s instead of 31,854; the Acrobot and one-hot jobs (11,262) are "
      "unchanged: **~26,200 CPU-s"] = (
        f"the {half['n_conv_grid']} Taxi conv grid points {_k(half['conv_grid'])} CPU-s and the "
        f"four conv final blocks {_k(half['conv_final'])}) at {speedup:.2f}x cost "
        f"~{_k(round(projected / 50) * 50)} CPU-s instead of {_k(conv)}; the Acrobot and one-hot "
        f"jobs ({_k(half['rest'])}) are unchanged: "
        f"**~{_k(round((projected + half['rest']) / 100) * 100)} CPU-s")

    # the network the measurements ran on (config + obe.algorithms.deep.networks)
    n_params, heads = _conv_params(128, 50, c)
    q["numba Adam over 6.5 M parameters"] = f"numba Adam over {n_params / 1e6:.1f} M parameters"
    q["passes over the 6.5 M parameters"] = f"passes over the {n_params / 1e6:.1f} M parameters"
    q["one Adam pass over 6.5 M parameters"] = (f"one Adam pass over {n_params / 1e6:.1f} M "
                                                f"parameters")
    q["conv heads at 128 units, 10 members, 50 seeds, batch 100"] = (
        f"conv heads at 128 units, {common['n_members']} members, 50 seeds, "
        f"batch {common['batch_size']}")
    q["three dense (seeds x 1280 x 97 x 100) matmuls"] = (
        f"three dense (seeds x {heads.M * heads.H} x {heads.F + 1} x {common['batch_size']}) "
        f"matmuls")
    q["two ReLU backward passes over (seeds, 1280, 100)"] = (
        f"two ReLU backward passes over (seeds, {heads.M * heads.H}, {common['batch_size']})")
    q["computes 1-2 of the 10 heads instead of all 10"] = (
        f"computes 1-2 of the {common['n_members']} heads instead of all {common['n_members']}")
    q["a batch of 100 from a 5,000-transition replay"] = (
        f"a batch of {common['batch_size']} from a {_k(common['replay_capacity'])}-transition "
        f"replay")
    q["as committed in 7b76b56)"] = f"as committed in {DQN_PARTS})"
    q["Whole 50k blocks"] = f"Whole {steps_k}k blocks"
    q["`cpu_time`; 20 grid seeds, conv 128, boot)"] = (f"`cpu_time`; {grid_n} grid seeds, "
                                                        f"conv 128, boot)")
    q["as committed in 204789f,"] = f"as committed in {DEEP_50K},"
    q["v2 then still acted on all 10 heads"] = (f"v2 then still acted on all "
                                                f"{common['n_members']} heads")
    q["U columns instead of 100;"] = f"U columns instead of {common['batch_size']};"
    q["the 11 Taxi conv grid points and the 6 Taxi final blocks of the config then (204789f;"] = (
        f"the {half['n_conv_grid']} Taxi conv grid points and the {half['n_taxi_final']} Taxi "
        f"final blocks of the config then ({DEEP_50K};")
    q["At the width the finished grid picks (512 units"] = (
        f"At the width the finished grid picks ({h_acro} units")

    # the tests' tolerances (tests/algorithms/test_conv_fused.py)
    fused = "tests/algorithms/test_conv_fused.py"
    grad_tol = _constant(fused, r"atol=(\S+) \* scale,")
    weight_tol = _constant(fused, r"rtol=0, atol=(\S+), err_msg=k")
    updates = _constant(fused, r"initial_replay \+ (\d+)\)")
    q["gradients within 2e-6 of their scale against autograd, weights within 1e-6 after 30 ODQN "
      "updates"] = (f"gradients within {grad_tol} of their scale against autograd, weights "
                    f"within {weight_tol} after {updates} ODQN updates")
    # Adam's first-moment decay (obe.algorithms.deep.optim)
    beta1 = _constant("src/obe/algorithms/deep/optim.py",
                      r"betas: tuple\[float, float\] = \(([\d.]+),")
    q["decays by 0.9 per step"] = f"decays by {beta1} per step"
    q["`m * 0.9` rounds back"] = f"`m * {beta1}` rounds back"
    # resumable jobs: config and schema
    slowest = max(_bench(f"{rule}/{p.name}")["s"] for rule in
                  ("train_deep", "train_deep_grid", "train_deep_reading")
                  for p in (DATA / "benchmarks" / rule).glob("*.tsv"))
    every = deep["checkpoint_every"]
    minimum = _schema()["properties"]["deep"]["properties"]["checkpoint_every"]["minimum"]
    q["config/config.yaml: 5000 steps, ~12 min of the slowest job; schema: integer >= 0, "
      "0 = off"] = (
        f"config/config.yaml: {every} steps, ~{slowest * every / deep['final']['n_steps'] / 60:.0f}"
        f" min of the slowest job; schema: integer >= {minimum}, {minimum} = off")
    exit_status = _constant("src/obe/cli/__init__.py", r"sys\.exit\((\d)\)\n    except _env")
    q["one line, exit status 2"] = f"one line, exit status {exit_status}"
    return q


#: the commands the measured numbers of docs/deep_speed.md come from
SPEED_COMMANDS = (
    "python benchmarks/deep_throughput.py --envs taxi --algos odqn --networks conv --hidden 256 "
    "--seeds 20 --steps 1000",
    "python benchmarks/deep_profile.py taxi bdqn --seeds 50 --steps 500 --hidden 128 --network "
    "conv --conv-engine fused --ftz",
    "python benchmarks/deep_late_throughput.py --make --seeds 10 --at 45000 --window 2000 --dir "
    "/work/bench_late",
    "python benchmarks/deep_late_throughput.py --seeds 10 --at 45000 --window 2000 --dir "
    "/work/bench_late --engines autograd fused --ftz 0 1",
    "python benchmarks/deep_fused_versions.py --seeds 50 --steps 400",
    "python benchmarks/deep_throughput.py --envs taxi --algos bdqn odqn --networks conv --hidden "
    "128 --seeds 50 --steps 1000 --impls torch batched",
    "python benchmarks/deep_late_throughput.py --make --seeds 10",
    "python benchmarks/deep_late_throughput.py --seeds 10 --ftz 0 1",
    "python benchmarks/deep_throughput.py --envs acrobot --algos bdqn odqn --impls batched "
    "sb3_same_work --hidden 64|128 --seeds 100 --steps 2000 --sb3-steps 5000",
    "python benchmarks/deep_throughput.py --envs acrobot --algos bdqn odqn --impls batched "
    "sb3_same_work --hidden 512 --seeds 100 --steps 1000 --sb3-steps 3000",
    "benchmarks/deep_late_throughput.py --profile",
    "benchmarks/denormals.py",
)

SPEED_LITERALS = {
    "issue": ("(issue 22)", "(issue 23's reading)", "50k block (item 3)", "the 21,600 target",
              "**To switch** (item 5)", "## 1. The conv Taxi ensembles", "## 3. Subnormals",
              "## 4. Resumable deep jobs", "(marked `issue 22`)",
              # the issue's own measurement, quoted from it
              "on the quiet machine the issue measured 10.1x at 64",
              "Why 12x cannot be met", "so 12x SB3 would mean", "item 2's target",
              "Acrobot (item 2)", "Item 2 is not done"),
    "date": ("(2026-12-22/23: the regeneration by parts)", "training jobs (2026-12-23)",
             "(2026-12-16, evening session)", "## Measured (2026-12-16,", "2026-12-22, the AMD",
             "before the 2026-12-23 regeneration"),
    "prose": ("a session has ~150 usable minutes", "the 2 cores", "the shared 2-core VM",
              "the 10% the plan set", "SHA-256", "an exact 0",
              # a core's float32 peak, from its datasheet figures
              "(two 256-bit FMA pipes at ~3.5 GHz: ~110 GFLOP/s)"),
    "command": SPEED_COMMANDS + ("`/proc/sys/kernel/sched_autogroup_enabled` = 1",
                "`echo 19 > /proc/<pid>/autogroup`", "then `--seeds 50`",
                "the whole loop restored from that one checkpoint", "steps 45,000-47,000",
                "| steps 45k-47k, 10 seeds", "BDQN conv 128, 10 seeds, fused v1 to step 45,000",
                "BDQN conv 128, 50 seeds, 400 steps",
                "| conv 128, 50 seeds |", "(BDQN conv 128, 10 seeds,",
                "`--ftz 0 1`", "make the checkpoint at 45,000 of a 50-seed conv 128 block",
                "time 45k-50k", "SB3 same work ([512], batch 100)",
                "SB3 same work is its [64] network", "at 128 the ratio",
                "per 1000 steps of 100 seeds", "at H = 512", "after step t + 1",
                "the late window is >= 10% faster"),
    "unit": ("per 1000 steps",),
    "example": ("(`torch.unique` of `p * S + s`)", "`dW1 = dh [feat; 1]^T`",
                "whenever `(t + 1) % K == 0`", "(M*H, U)", "(M, A, B) output layer"),
    # every number below was printed by one of SPEED_COMMANDS (or read off its profile) on a
    # dated, loaded machine; the tables are whole blocks of one command each
    "measured": (
        # deep_throughput.py at 20 and 50 seeds, conv 256
        "1.39 against 1.36 CPU-s per 1000 steps per seed at 20 and 50 seeds",
        # deep_profile.py (cProfile), v1 and v2; the table is one block
        "Acting was 12% of a fused training step at 50 seeds (cProfile below)",
        "| share of the whole loop | fused v1 (1,100 steps) | fused v2 (500 steps) | "
        "|---|---|---| | `torch.mm` (the per-seed products) | 34% | 35% | | `torch.bmm` (members' "
        "output layer, acting, conv basis) | 13% | 17% | | numba Adam over 6.5 M parameters "
        "(memory-bound) | 13% | 17% | | `conv_loss_grad`'s own Python | 9% | 6% | | small torch "
        "ops (`unique`, `index_select`, `view`, `relu_`, ...) | ~15% | ~5% | | acting (`act`, all "
        "10 heads) | ~12% | (v2 before `forward_members`) |",
        "its memory traffic is 17% of a fused step",
        # deep_late_throughput.py at 45k (--make, then the two engines); the table is one block
        "3,940 s wall on the shared machine",
        "| CPU-s / 1000 steps | vs autograd | |---|---|---| | autograd (today's committed path) | "
        "25.27 | 1 | | autograd + FTZ | 19.50 | 1.30x | | fused v2 | 17.70 | 1.43x | | fused v2 + "
        "FTZ | **8.40** | **3.01x** |",
        "against -23% on autograd",
        "under load average 5-10",
        # deep_fused_versions.py
        "load average ~5): autograd 71.02, fused v1 41.43 (1.71x), fused v2 35.31 (2.01x)",
        # deep_throughput.py / deep_late_throughput.py on 2026-12-16 (load, ratios, tables)
        "under load average 17-31 from other jobs", "inflated 5-9x by the load",
        "(steps 0-1000: the replay is still filling, batches hold ~16-25 distinct states)",
        "| conv 128, 50 seeds | torch (autograd, today) | batched (fused) | ratio | "
        "|---|---|---|---| | BDQN CPU-s / 1000 steps | 89.82 | 54.96 | 1.63x | | ODQN CPU-s / "
        "1000 steps | 90.61 | 56.60 | 1.60x | | (wall s / 1000 steps) | 650 / 667 | 483 / 436 |",
        "steps 6,000-7,000 restored from one checkpoint, replay full, ~35-40 distinct states a "
        "batch",
        "| late window | autograd | autograd + FTZ | fused | fused + FTZ | |---|---|---|---|---| "
        "| CPU-s / 1000 steps | 27.93 | 22.81 | 20.46 | 16.97 | | vs autograd | 1 | 1.22x | "
        "1.37x | 1.65x |",
        "So the fused engine is 1.6x on the whole loop at 50 seeds early in a block and 1.4x "
        "late (1.65x with flush-to-zero): short of the 2x target",
        "`bmm` 67% of torch's self CPU, `threshold_backward` (the ReLU backward passes) 18%, "
        "`baddbmm` 2%, `clamp_min_` 2%",
        "`mm` 44%, `bmm` 16%, `threshold_backward` 4%, `baddbmm` 3%, `index_select` 3%",
        "torch's self-CPU total fell from 207 s to 78 s",
        "(MKL well below peak at 20-40 columns), ~30 small torch ops per seed",
        "holds ~16-40 distinct Taxi states (measured on BDQN and ODQN blocks, 6 seeds: 16 at "
        "the start, 35-40 once the replay is full, step 5,000 on)",
        # deep_throughput.py on Acrobot against SB3 (hidden 64|128, then 512)
        "hidden 64: BDQN 15.3x / 15.6x, ODQN 13.1x / 17.0x; hidden 128: BDQN 8.2x / 7.0x, "
        "ODQN 7.3x / 8.1x",
        "SB3's CPU rate fell 1.8x from its quiet-machine 709 steps/s, ours 1.2x",
        "840 steps/s of CPU, BDQN 65.4 and ODQN 68.3 CPU-s", "**1.8x / 1.7x SB3**",
        # the FLOP count of one member-step at H = 512 and the rates it gives with the
        # measured times (65 us ours, 1.19 ms SB3)
        "is ~2.7 MFLOP; ours runs at 65 us per member-step, ~41 GFLOP/s. SB3 spends 1.19 ms on "
        "the same step (2.3 GFLOP/s",
        "9.9 us per member-step, ~270 GFLOP/s", "(64 units: 10-15x above)",
        # benchmarks/denormals.py
        "7.8 vs 134 ms per pass",
    ),
}


# --- docs/deep_taxi_diagnosis.md -------------------------------------------------------------

GRID_50K = "5ad580e"  # 2026-12-16: the grid's choice after its first 50k extension round


def _lr(x: float) -> str:
    return f"{x:.0e}".replace("e-0", "e-")


def _old_bdqn_curve() -> pd.Series:
    """BDQN's Taxi final runs as committed in DEEP_50K: eval_return per (seed, step)."""
    frames = []
    for path in _git_files(DEEP_50K, "data/runs/deep/taxi/bdqn"):
        raw = lzma.decompress(_git(DEEP_50K, path))
        frames.append(pd.read_csv(io.BytesIO(raw), skiprows=1))  # line 1: the spec
    t = pd.concat(frames)
    return t[t.metric == "eval_return"].set_index(["seed", "step"]).value


def _old_summary() -> pd.DataFrame:
    t = pd.read_csv(io.BytesIO(_git(DEEP_50K, "figures/table_deep_summary.csv")))
    return t[t.env == "taxi_deep"].set_index("algo")


def _ci(r, col: str, fmt: str) -> str:
    lo, hi = (f"{col}_ci_low", f"{col}_ci_high") if col != "final_return" else \
        ("final_ci_low", "final_ci_high")
    return f"{r[col]:{fmt}} [{r[lo]:{fmt}}, {r[hi]:{fmt}}]"


def _diagnosis_quotes() -> dict[str, str]:
    c = _config()
    common, taxi = c["deep"]["common"], c["deep"]["envs"]["taxi"]
    q = {"conv 8 filters, stride 2, 10 members, batch 100, C = 100, lr 1e-4, chi 0.25, "
         "iota_max 1": (
             f"conv {taxi['conv_channels']} filters, stride {taxi['conv_stride']}, "
             f"{common['n_members']} members, batch {common['batch_size']}, "
             f"C = {common['target_update']}, lr {_lr(common['lr'])}, chi {common['chi']}, "
             f"iota_max {common['iota_max']:g}")}
    q["C x batch = 10,000 constraints"] = (
        f"C x batch = {_k(common['target_update'] * common['batch_size'])} constraints")
    q["at the learners' lr 1e-4: 0.00 / 0.00"] = (f"at the learners' lr {_lr(common['lr'])}: "
                                                  f"0.00 / 0.00")
    q["(8,500-9,500 at lr 1e-4)"] = f"(8,500-9,500 at lr {_lr(common['lr'])})"
    q["(The lr-1e-4 fit at width 64"] = f"(The lr-{_lr(common['lr'])} fit at width 64"
    q["*and* at the learners' lr 1e-4"] = f"*and* at the learners' lr {_lr(common['lr'])}"
    q["conv 8 filters, stride 2 (the config's)"] = (
        f"conv {taxi['conv_channels']} filters, stride {taxi['conv_stride']} (the config's)")
    q["deviation 16); the grid picks"] = (
        f"deviation {_deviation('Taxi network and observation')}); the grid picks")
    q["(deviation 28, \"diagnosis, not a deviation\")"] = (
        f"(deviation {_deviation('Deep Taxi: why the ensembles do not learn it')}, "
        f"\"diagnosis, not a deviation\")")

    # finding 7: the runs committed until 2026-12-23 (DEEP_50K; the grid's choice GRID_50K)
    old = json.loads(_git(GRID_50K, "data/grid/taxi_choice.json"))
    b, d = old["bdqn"], old["dqn"]
    assert b["network"] == old["odqn"]["network"] == "conv" and b["bootstrap"] and \
        d["network"] == "onehot"
    q["picks conv at 128 units with bootstrapping for BDQN and so ODQN"] = (
        f"picks conv at {b['hidden']} units with bootstrapping for BDQN and so ODQN")
    q["one-hot at 128 for DQN. Final return"] = f"one-hot at {d['hidden']} for DQN. Final return"
    q["(20 seeds, `figures/table_grid_search.md`)"] = (
        f"({c['deep']['grid']['seeds']['count']} seeds, `figures/table_grid_search.md`)")
    s = _old_summary()
    q["DQN 5.92 [4.85, 7.00], 31%; BDQN 0.30 [0.11, 0.50], 7%; ODQN 0.009 [-0.009, 0.027], 4%"] = (
        f"DQN {_ci(s.loc['dqn'], 'final_return', '.2f')}, {s.loc['dqn'].fraction_reached:.0%}; "
        f"BDQN {_ci(s.loc['bdqn'], 'final_return', '.2f')}, {s.loc['bdqn'].fraction_reached:.0%}; "
        f"ODQN {_ci(s.loc['odqn'], 'final_return', '.3f')}, {s.loc['odqn'].fraction_reached:.0%}")
    from obe.environments.tabular import make_model
    model = make_model("taxi", **c["tabular"]["envs"]["taxi"]["model"])
    q["(per head Linear(264, hidden) + ReLU + Linear(hidden, 4)"] = (
        f"(per head Linear({model.n_states}, hidden) + ReLU + Linear(hidden, {model.n_actions})")
    k = c["deep"]["grid"]["n_steps"]
    q["the 50k grid's extension width"] = f"the {k // 1000}k grid's extension width"
    q["BDQN's mean curve still rises at 50k"] = f"BDQN's mean curve still rises at {k // 1000}k"
    q["the width the 50k grid adds"] = f"the width the {k // 1000}k grid adds"
    q["7. **At the authors' 50,000 steps"] = (
        f"7. **At the authors' {_k(c['deep']['final']['n_steps'])} steps")
    q["(AUC 0.007 against 0.140)"] = (f"(AUC {s.loc['odqn'].auc:.3f} against "
                                      f"{s.loc['bdqn'].auc:.3f})")
    curve = _old_bdqn_curve()
    mean = curve.groupby(level="step").mean()
    q["(0.04 at 10k, 0.17 at 40k, 0.30 at 50k)"] = (
        f"({mean[10000]:.2f} at 10k, {mean[40000]:.2f} at 40k, {mean[50000]:.2f} at 50k)")
    seeds = curve.index.get_level_values("seed")
    q["0.32 at 50k (the committed curve of seeds 0-5)"] = (
        f"{curve[seeds < 6].groupby(level='step').mean()[50000]:.2f} at 50k (the committed curve "
        f"of seeds 0-5)")
    q["against 0.09 for the committed 128-unit runs of seeds 0-7"] = (
        f"against {curve[seeds < 8].groupby(level='step').mean().mean():.2f} for the committed "
        f"{b['hidden']}-unit runs of seeds 0-7")
    q["(issue 23: three width rounds; 100 seeds;"] = (
        f"(issue 23: three width rounds; {c['deep']['final']['seeds']['count']} seeds;")
    q["(100 seeds; the runs committed until 2026-12-23"] = (
        f"({c['deep']['final']['seeds']['count']} seeds; the runs committed until 2026-12-23")

    # finding 8: the finished grid (data/grid/taxi_choice.json) and figures/
    new = json.loads((DATA / "grid" / "taxi_choice.json").read_text())
    assert new["bdqn"]["network"] == "conv" and not new["bdqn"]["bootstrap"]
    q["picks conv at 256 units without bootstrapping for BDQN and so ODQN, one-hot at 256 "
      "for DQN"] = (
        f"picks conv at {new['bdqn']['hidden']} units without bootstrapping for BDQN and so ODQN, "
        f"one-hot at {new['dqn']['hidden']} for DQN")
    hidden = sorted({p["hidden"] for p in c["deep"]["grid"]["extend"]["taxi"]})
    q["(both interior: 512 scores lower)"] = f"(both interior: {hidden[-1]} scores lower)"
    t = _csv("table_deep_summary.csv")
    t = t[t.env == "taxi_deep"].set_index("algo")
    q["DQN 6.22 [5.06, 7.37], 35%; BDQN 3.57 [2.41, 4.72], 31%; ODQN 1.17 [0.52, 1.82], 9%; "
      "AUC ODQN 0.47 [0.22, 0.72] against BDQN 1.53 [1.03, 2.02]"] = (
        f"DQN {_ci(t.loc['dqn'], 'final_return', '.2f')}, {t.loc['dqn'].fraction_reached:.0%}; "
        f"BDQN {_ci(t.loc['bdqn'], 'final_return', '.2f')}, {t.loc['bdqn'].fraction_reached:.0%}; "
        f"ODQN {_ci(t.loc['odqn'], 'final_return', '.2f')}, {t.loc['odqn'].fraction_reached:.0%}; "
        f"AUC ODQN {_ci(t.loc['odqn'], 'auc', '.2f')} against "
        f"BDQN {_ci(t.loc['bdqn'], 'auc', '.2f')}")
    r = _csv("table_deep_readings.csv").set_index("reading")
    same = r.loc["odqn_head_per_step"]
    q["(curve mean BDQN 0.77 -> 5.32, ODQN 1.11 -> 5.18; ODQN - BDQN under it -0.14 "
      "[-2.59, 2.31])"] = (
        f"(curve mean BDQN {r.loc['bdqn_baseline_common'].curve:.2f} -> "
        f"{r.loc['bdqn_head_per_step'].curve:.2f}, ODQN {r.loc['odqn_baseline'].curve:.2f} -> "
        f"{same.curve:.2f}; ODQN - BDQN under it {same.delta_same:.2f} [{same.delta_same_low:.2f}, "
        f"{same.delta_same_high:.2f}])")
    q["The deep readings (20 grid seeds,"] = (
        f"The deep readings ({r.loc['odqn_baseline'].n:.0f} grid seeds,")
    chi = {k: v for k, v in r.reason.items() if k.startswith("odqn_chi")}
    assert chi["odqn_chi_0.5"].startswith("chi = 0.5") and chi["odqn_chi_1"].startswith("chi = 1")
    q["and chi = 0.5 change nothing"] = (
        f"and {chi['odqn_chi_0.5'].split(' (')[0]} change nothing")
    q["and chi = 1 stops every seed from seeing 15"] = (
        f"and {chi['odqn_chi_1'].split(':')[0]} stops every seed from seeing 15")
    return q


#: the commands of the note (its ``Commands`` block and finding 7's deep_curve.py)
DIAG_COMMANDS = (
    "python benchmarks/deep_taxi_diagnosis.py --seeds 4 --steps 15000 --hidden 64 > diag.jsonl",
    "python benchmarks/deep_taxi_diagnosis.py --parts fit --widths 128 > fit128.jsonl",
    "python benchmarks/deep_taxi_diagnosis.py --parts trace --variants bdqn_onehot odqn_onehot "
    "\\ --seeds 4 --steps 15000 --hidden 64 > onehot.jsonl",
    "python benchmarks/deep_taxi_diagnosis.py --summarize diag.jsonl",
    "python benchmarks/deep_taxi_diagnosis.py --summarize onehot.jsonl",
    "python benchmarks/deep_curve.py taxi bdqn --network conv --seeds N --steps S --hidden H",
)

#: the note's tables, each a whole block printed by one of DIAG_COMMANDS (`--summarize` of
#: diag.jsonl: tables 1-5 and the two check lines after table 3; fit128.jsonl: 5b;
#: onehot.jsonl: table 6 and its check lines); none of these outputs is committed
DIAG_TABLES = (
    "| variant | final eval (mean) | per seed | best per seed | curve mean | seeds final < "
    "0.01 | |---|---|---|---|---|---| | bdqn | 0.000 | 0.000, 0.000, 0.000, 0.000 | 0.047, "
    "0.193, 2.0e-06, 0.057 | 0.008 | 4/4 | | odqn | 0.000 | 0.000, 0.000, 0.000, 0.000 | "
    "0.039, 1.5e-04, 0.903, 0.098 | 0.020 | 4/4 | | odqn_qe_detached | 0.107 | 0.000, 0.000, "
    "0.404, 0.024 | 0.503, 7.8e-04, 0.939, 0.914 | 0.063 | 2/4 | | odqn_chi0 | 0.000 | "
    "0.000, 0.000, 0.000, 0.000 | 0.001, 0.018, 0.028, 0.011 | 0.001 | 4/4 |",
    "| step | eval_return | q_tilde_abs_mean | heads_spread | q_tilde_action_gap | "
    "optimistic_step_share | goal_entries_per_1k_unb | replay_rewarded_share | "
    "max_reward_seen | torso_dead_units | |---|---|---|---|---|---|---|---|---|---| | 1000 | "
    "4.6e-04 | 0.229 | 0.083 | 0.011 | 0.000 | 0.000 | 0.000 | 0.000 | 22.000 | | 3000 | "
    "3.6e-05 | 0.396 | 0.106 | 0.011 | 0.000 | 1.000 | 1.7e-04 | 0.250 | 19.250 | | 6000 | "
    "0.014 | 0.615 | 0.175 | 0.010 | 0.000 | 1.250 | 1.0e-04 | 0.250 | 16.000 | | 9000 | "
    "0.018 | 0.695 | 0.210 | 0.007 | 0.000 | 1.250 | 1.5e-04 | 0.750 | 15.250 | | 12000 | "
    "0.000 | 0.713 | 0.195 | 0.008 | 0.000 | 1.250 | 2.5e-04 | 0.750 | 14.000 | | 15000 | "
    "0.000 | 0.723 | 0.167 | 0.007 | 0.000 | 1.000 | 1.5e-04 | 0.750 | 12.500 |",
    "| step | eval_return | eta | rho_mean | qe_abs_mean | q_tilde_abs_mean | heads_spread | "
    "q_tilde_action_gap | qe_goal_actions | qe_other_actions | qe_flips_greedy_action | "
    "optimistic_step_share | goal_entries_per_1k_opt | goal_entries_per_1k_unb | "
    "replay_rewarded_share | max_reward_seen | torso_dead_units | "
    "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---| | 1000 | 3.8e-05 "
    "| 19.287 | 0.095 | 0.193 | 0.227 | 0.078 | 0.013 | 0.193 | 0.193 | 0.055 | 0.160 | "
    "0.000 | 0.478 | 0.000 | 0.000 | 22.250 | | 3000 | 0.024 | 10.726 | 0.178 | 0.890 | "
    "0.406 | 0.101 | 0.011 | 0.865 | 0.890 | 0.147 | 0.201 | 5.682 | 0.932 | 1.7e-04 | 0.250 "
    "| 18.500 | | 6000 | 2.4e-05 | 12.148 | 0.152 | 2.204 | 0.672 | 0.141 | 0.008 | 2.022 | "
    "2.207 | 0.275 | 0.232 | 2.801 | 0.556 | 3.0e-04 | 0.500 | 12.000 | | 9000 | 0.006 | "
    "5.334 | 0.198 | 3.574 | 0.789 | 0.149 | 0.010 | 3.139 | 3.581 | 0.407 | 0.235 | 0.000 | "
    "1.875 | 1.5e-04 | 0.500 | 8.000 | | 12000 | 0.000 | 6.999 | 0.171 | 4.799 | 0.877 | "
    "0.148 | 0.008 | 4.040 | 4.812 | 0.507 | 0.251 | 0.000 | 1.206 | 5.0e-05 | 0.500 | 5.500 "
    "| | 15000 | 0.000 | 10.708 | 0.175 | 5.923 | 0.908 | 0.154 | 0.007 | 4.938 | 5.939 | "
    "0.481 | 0.251 | 0.000 | 0.250 | 0.000 | 0.500 | 4.750 |",
    "| step | eval_return | eta | rho_mean | qe_abs_mean | q_tilde_abs_mean | heads_spread | "
    "q_tilde_action_gap | qe_goal_actions | qe_other_actions | qe_flips_greedy_action | "
    "optimistic_step_share | goal_entries_per_1k_opt | goal_entries_per_1k_unb | "
    "replay_rewarded_share | max_reward_seen | torso_dead_units | "
    "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---| | 1000 | 1.9e-04 "
    "| 25.705 | 0.092 | 0.187 | 0.229 | 0.078 | 0.014 | 0.187 | 0.187 | 0.056 | 0.160 | "
    "0.000 | 0.478 | 0.000 | 0.000 | 22.000 | | 3000 | 0.228 | 20.396 | 0.153 | 0.862 | "
    "0.403 | 0.101 | 0.012 | 0.845 | 0.862 | 0.153 | 0.172 | 15.385 | 0.000 | 0.000 | 0.000 "
    "| 19.500 | | 6000 | 0.003 | 12.514 | 0.153 | 2.279 | 0.567 | 0.141 | 0.007 | 2.195 | "
    "2.280 | 0.296 | 0.197 | 2.971 | 0.983 | 5.0e-05 | 0.250 | 18.000 | | 9000 | 0.008 | "
    "12.822 | 0.165 | 3.699 | 0.635 | 0.140 | 0.006 | 3.447 | 3.703 | 0.442 | 0.220 | 0.546 "
    "| 1.845 | 2.0e-04 | 0.500 | 16.750 | | 12000 | 0.065 | 6.753 | 0.152 | 4.660 | 0.742 | "
    "0.153 | 0.018 | 4.267 | 4.667 | 0.503 | 0.241 | 0.528 | 1.083 | 2.0e-04 | 4.250 | "
    "15.750 | | 15000 | 0.107 | 7.997 | 0.156 | 6.508 | 0.957 | 0.266 | 0.019 | 5.868 | "
    "6.518 | 0.493 | 0.252 | 0.000 | 1.250 | 2.0e-04 | 4.250 | 13.750 |",
    "| step | eval_return | eta | rho_mean | qe_abs_mean | q_tilde_abs_mean | heads_spread | "
    "q_tilde_action_gap | qe_goal_actions | qe_other_actions | qe_flips_greedy_action | "
    "optimistic_step_share | goal_entries_per_1k_unb | replay_rewarded_share | "
    "max_reward_seen | torso_dead_units | "
    "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---| | 1000 | 5.4e-05 | "
    "21.335 | 0.092 | 0.189 | 0.231 | 0.077 | 0.012 | 0.188 | 0.189 | 0.061 | 0.000 | 0.833 "
    "| 0.000 | 0.000 | 21.750 | | 3000 | 6.1e-05 | 17.835 | 0.124 | 0.875 | 0.407 | 0.096 | "
    "0.011 | 0.848 | 0.875 | 0.154 | 0.000 | 0.250 | 8.3e-05 | 0.250 | 17.500 | | 6000 | "
    "0.008 | 9.922 | 0.185 | 2.179 | 0.630 | 0.142 | 0.008 | 2.061 | 2.181 | 0.324 | 0.000 | "
    "1.250 | 2.0e-04 | 0.250 | 14.750 | | 9000 | 1.5e-04 | 6.162 | 0.171 | 3.739 | 0.753 | "
    "0.168 | 0.007 | 3.290 | 3.747 | 0.428 | 0.000 | 1.750 | 1.5e-04 | 0.250 | 10.000 | | "
    "12000 | 0.002 | 6.063 | 0.206 | 5.196 | 0.826 | 0.172 | 0.008 | 4.439 | 5.209 | 0.480 | "
    "0.000 | 1.500 | 2.0e-04 | 0.500 | 7.250 | | 15000 | 0.000 | 9.181 | 0.191 | 6.348 | "
    "0.875 | 0.175 | 0.008 | 5.289 | 6.366 | 0.466 | 0.000 | 1.500 | 2.0e-04 | 0.500 | 4.750 "
    "|",
    "| variant | step | member 0 | share of torso-gradient norm | ratio to one unbiased head "
    "| cos(member 0, others) | |---|---|---|---|---|---| | bdqn | 2000 | head 0 (control) | "
    "0.095 [0.037, 0.157] | 0.73 [0.26, 1.25] | 0.51 [0.21, 0.81] | | bdqn | 7500 | head 0 "
    "(control) | 0.115 [0.051, 0.173] | 0.73 [0.42, 1.19] | 0.34 [-0.63, 0.72] | | bdqn | "
    "15000 | head 0 (control) | 0.168 [0.089, 0.218] | 1.01 [0.61, 1.44] | 0.72 [0.56, 0.89] "
    "| | odqn | 2000 | Q_E | 0.416 [0.141, 0.715] | 7.14 [1.03, 16.22] | 0.86 [0.80, 0.93] | "
    "| odqn | 7500 | Q_E | 0.844 [0.687, 0.984] | 76.17 [17.05, 199.52] | 0.84 [0.76, 0.93] "
    "| | odqn | 15000 | Q_E | 0.898 [0.636, 0.991] | 256.25 [10.13, 582.07] | 6.8e-03 "
    "[-0.84, 0.77] | | odqn_qe_detached | 2000 | Q_E | 0.369 [0.230, 0.553] | 4.47 [2.06, "
    "8.18] | 0.89 [0.86, 0.92] | | odqn_qe_detached | 7500 | Q_E | 0.897 [0.825, 0.971] | "
    "99.21 [32.77, 181.76] | 0.45 [-0.86, 0.89] | | odqn_qe_detached | 15000 | Q_E | 0.928 "
    "[0.900, 0.990] | 188.41 [49.16, 561.15] | -0.46 [-0.93, 0.65] | | odqn_chi0 | 2000 | "
    "Q_E | 0.375 [0.115, 0.628] | 4.59 [0.90, 10.94] | 0.79 [0.68, 0.88] | | odqn_chi0 | "
    "7500 | Q_E | 0.823 [0.387, 0.997] | 291.73 [4.90, 936.99] | 0.27 [-0.95, 0.80] | | "
    "odqn_chi0 | 15000 | Q_E | 0.964 [0.937, 0.990] | 161.60 [53.22, 338.85] | 0.14 [-0.49, "
    "0.89] |",
    "targets checked on 48 (variant, seed, step) batches: max relative error of the agent's "
    "targets vs numpy 2.33e-07, max |target-table - nn.Conv2d/numpy reference| 9.54e-07, "
    "violation counts differing: 0; Q_E residual |y_E - Q_E(s,a)| mean 0.053 vs |y_E| 3.287; "
    "rewarded samples in the batches: 0.0004. eta (eq. 15) at 1788 target updates: max "
    "relative error 0.0e+00; constraints per period [10000] (expected 10000).",
    "| net | hidden | conv (channels, stride) | lr | steps | rmse | max abs err | vote "
    "return (optimal 15.0) | first step >= 90% | worst pair (first initialisation) | "
    "|---|---|---|---|---|---|---|---|---|---| | conv | 16 | 8, 2 | 0.001 | 20000 | 0.316, "
    "0.284 | 4.27, 3.52 | 0.00, 0.00 | never, never | up at (1, 6), collected (1, 1, 1): Q* "
    "14.975, fit 10.703 | | onehot | 16 | - | 0.001 | 20000 | 4.0e-06, 1.9e-05 | 1.0e-05, "
    "3.0e-05 | 15.00, 15.00 | 3500, 3500 | up at (1, 2), collected (0, 1, 1): Q* 13.67, fit "
    "13.67 | | conv | 32 | 8, 2 | 0.001 | 20000 | 0.455, 0.125 | 8.20, 0.93 | 0.00, 0.00 | "
    "never, never | right at (0, 5), collected (1, 1, 1): Q* 14.975, fit 6.774 | | onehot | "
    "32 | - | 0.001 | 20000 | 1.6e-05, 2.4e-04 | 3.4e-05, 2.6e-04 | 15.00, 15.00 | 2000, "
    "2500 | up at (1, 2), collected (1, 1, 1): Q* 13.715, fit 13.715 | | conv | 64 | 8, 2 | "
    "0.001 | 20000 | 0.461, 0.050 | 9.17, 0.32 | 0.00, 14.99 | never, 14000 | right at (0, "
    "5), collected (1, 1, 1): Q* 14.975, fit 5.801 | | onehot | 64 | - | 0.001 | 20000 | "
    "1.4e-04, 3.3e-05 | 1.6e-04, 4.5e-05 | 15.00, 15.00 | 2000, 1500 | down at (1, 6), "
    "collected (1, 1, 1): Q* 14.662, fit 14.662 | | conv | 64 | 16, 1 | 0.001 | 20000 | "
    "0.500, 0.500 | 9.06, 9.06 | 0.00, 0.00 | never, never | right at (0, 5), collected (1, "
    "1, 1): Q* 14.975, fit 5.917 | | conv | 64 | 8, 2 | 0.0001 | 20000 | 0.077, 0.183 | "
    "0.46, 2.58 | 0.00, 0.00 | never, never | down at (2, 6), collected (1, 1, 1): Q* "
    "14.645, fit 14.186 | | onehot | 64 | - | 0.0001 | 20000 | 1.0e-06, 1.0e-06 | 4.0e-06, "
    "9.0e-06 | 15.00, 15.00 | 9500, 8500 | right at (4, 5), collected (0, 1, 0): Q* 11.696, "
    "fit 11.696 |",
    "| net | hidden | conv (channels, stride) | lr | steps | rmse | max abs err | vote "
    "return (optimal 15.0) | first step >= 90% | worst pair (first initialisation) | "
    "|---|---|---|---|---|---|---|---|---|---| | conv | 128 | 8, 2 | 0.001 | 20000 | 0.026, "
    "0.031 | 0.12, 0.14 | 15.00, 15.00 | 5500, 4500 | left at (1, 5), collected (1, 1, 1): "
    "Q* 14.669, fit 14.545 | | onehot | 128 | - | 0.001 | 20000 | 0.002, 6.4e-05 | 1.9e-03, "
    "8.2e-05 | 15.00, 15.00 | 1500, 1000 | down at (1, 5), collected (1, 1, 1): Q* 14.529, "
    "fit 14.531 | | conv | 128 | 16, 1 | 0.001 | 20000 | 0.079, 0.500 | 0.46, 9.06 | 14.99, "
    "0.00 | 5500, never | left at (1, 5), collected (1, 1, 1): Q* 14.669, fit 14.204 | | "
    "conv | 128 | 8, 2 | 0.0001 | 20000 | 0.028, 0.030 | 0.15, 0.16 | 15.00, 15.00 | 16500, "
    "15000 | left at (1, 5), collected (1, 1, 1): Q* 14.669, fit 14.517 | | onehot | 128 | - "
    "| 0.0001 | 20000 | 2.0e-06, 2.0e-06 | 8.0e-06, 1.0e-05 | 15.00, 15.00 | 7500, 6500 | "
    "down at (4, 0), collected (0, 1, 1): Q* 12.644, fit 12.644 |",
    "| variant | final eval (mean) | per seed | best per seed | curve mean | seeds final < "
    "0.01 | |---|---|---|---|---|---| | bdqn_onehot | 0.003 | 1.0e-06, 0.000, 0.000, 0.014 | "
    "5.2e-04, 0.018, 0.802, 0.327 | 0.019 | 3/4 | | odqn_onehot | 0.000 | 0.000, 0.000, "
    "0.000, 0.000 | 0.002, 0.153, 0.007, 0.594 | 0.019 | 4/4 |",
    "| step | eval_return | q_tilde_abs_mean | heads_spread | q_tilde_action_gap | "
    "optimistic_step_share | goal_entries_per_1k_unb | replay_rewarded_share | "
    "max_reward_seen | |---|---|---|---|---|---|---|---|---| | 1000 | 0.082 | 0.125 | 0.067 "
    "| 0.016 | 0.000 | 0.000 | 0.000 | 0.000 | | 3000 | 2.9e-05 | 0.292 | 0.107 | 0.018 | "
    "0.000 | 1.250 | 0.000 | 0.000 | | 6000 | 2.7e-06 | 0.684 | 0.248 | 0.019 | 0.000 | "
    "1.000 | 0.000 | 0.000 | | 9000 | 0.004 | 1.084 | 0.401 | 0.022 | 0.000 | 0.000 | 0.000 "
    "| 0.000 | | 12000 | 5.5e-04 | 1.431 | 0.521 | 0.026 | 0.000 | 1.000 | 5.0e-05 | 0.250 | "
    "| 15000 | 0.003 | 1.727 | 0.615 | 0.027 | 0.000 | 1.250 | 5.0e-05 | 0.250 |",
    "| step | eval_return | eta | rho_mean | qe_abs_mean | q_tilde_abs_mean | heads_spread | "
    "q_tilde_action_gap | qe_goal_actions | qe_other_actions | qe_flips_greedy_action | "
    "optimistic_step_share | goal_entries_per_1k_opt | goal_entries_per_1k_unb | "
    "replay_rewarded_share | max_reward_seen | "
    "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---| | 1000 | 9.2e-06 | "
    "23.600 | 0.052 | 0.118 | 0.126 | 0.067 | 0.016 | 0.111 | 0.118 | 0.097 | 0.194 | 0.000 "
    "| 0.000 | 0.000 | 0.000 | | 3000 | 0.047 | 8.504 | 0.148 | 0.679 | 0.286 | 0.104 | "
    "0.021 | 0.650 | 0.680 | 0.139 | 0.335 | 0.000 | 0.308 | 0.000 | 0.000 | | 6000 | 0.031 "
    "| 5.971 | 0.141 | 2.144 | 0.650 | 0.179 | 0.023 | 1.993 | 2.146 | 0.181 | 0.283 | 0.000 "
    "| 0.312 | 1.5e-04 | 0.250 | | 9000 | 1.6e-05 | 3.806 | 0.126 | 4.888 | 1.005 | 0.295 | "
    "0.023 | 4.499 | 4.894 | 0.326 | 0.273 | 0.000 | 0.584 | 2.5e-04 | 0.500 | | 12000 | "
    "0.000 | 2.655 | 0.148 | 8.598 | 1.371 | 0.410 | 0.027 | 7.930 | 8.610 | 0.394 | 0.264 | "
    "0.000 | 0.723 | 1.5e-04 | 0.500 | | 15000 | 0.000 | 0.753 | 0.226 | 11.968 | 1.714 | "
    "0.464 | 0.029 | 11.095 | 11.983 | 0.376 | 0.257 | 0.000 | 0.000 | 0.000 | 0.500 |",
    "targets checked on 24 (variant, seed, step) batches: max relative error of the agent's "
    "targets vs numpy 3.54e-07, max |target-table - nn.Conv2d/numpy reference| 5.23e-06, "
    "violation counts differing: 0; Q_E residual |y_E - Q_E(s,a)| mean 0.114 vs |y_E| 6.242; "
    "rewarded samples in the batches: 0.0004. eta (eq. 15) at 596 target updates: max "
    "relative error 0.0e+00; constraints per period [10000] (expected 10000).",
)
#: the findings' numbers: each span is printed by the first command (diag.jsonl) unless
#: it names table 5b (fit128.jsonl), table 6 (onehot.jsonl) or finding 7's deep_curve.py runs
DIAG_FINDINGS = (
    "the representation check (~15 min",
    "~7 min wall, loaded VM",
    "~5 CPU-min",
    "the first command 14.7 min wall, 11.7 CPU-min; the second 8.2 min wall, 4.6 CPU-min",
    "On 48 batches drawn from the agents' replay memories (4 variants x 4 seeds x steps "
    "2,000 / 7,500 / 15,000)",
    "to 2.3e-7 (relative)",
    "to 9.5e-7;",
    "exactly at all 1,788 target updates",
    "its residual on the batches is 0.053 against targets of mean 3.29 (1.6%)",
    "At 15,000 steps all four seeds of BDQN *and* of ODQN end at an evaluation return of "
    "0.000 (table 1); the best any BDQN seed reached over the curve is 0.19, ODQN 0.90 (one "
    "seed, once)",
    "0.04% of the sampled training transitions carry one, no BDQN or ODQN seed ever received "
    "more than 1 in training",
    "about once per 1,000 steps",
    "grows about linearly, 0.19 at 1k steps to 5.9 at 15k (6.5x the unbiased heads' |Q~| = "
    "0.91",
    "(0.08 -> 0.15 for ODQN, 0.08 -> 0.17 for BDQN)",
    "(means 5-20; rho 0.10-0.20 per period)",
    "it grows even faster: 12.0 at 15k (table 6)",
    "At 15k, Q_E on the goal-entering actions is 4.94 against 5.94 elsewhere, a deficit of "
    "1.0 against action gaps of Q~ of 0.007; adding Q_E changes 48% of the heads' greedy "
    "actions",
    "The optimistic episodes entered the goal 5.7 times per 1,000 steps at 3k, 2.8 at 6k and "
    "not once after 8,000 steps (all seeds), while the unbiased episodes kept entering it "
    "(0.25-1.9 per 1,000; table 2)",
    "Q_E's term is 42% of the conv torso's gradient norm at 2k steps, 84% at 7.5k and 90% at "
    "15k (range over seeds 64-99%), 7x, 76x and 256x one unbiased head's; the control, "
    "BDQN's head 0, is 10-17% and about 1x one other head (table 3)",
    "Ablations (table 1)",
    "final 0.107 (seeds 0.000, 0.000, 0.404, 0.024), curve mean 0.063 against ODQN's 0.020 "
    "and BDQN's 0.008; three of four seeds reached ~0.5-0.9 at some point, and one seed "
    "received the reward 15 in training, the only one of the 24 seed runs here. Q_E still "
    "grows (6.5 at 15k) and is still lower on the goal-entering actions (5.87 against 6.52)",
    "final 0.000, curve 0.001",
    "(Q_E's targets are ~6, the heads' residuals ~0.005)",
    "optimal return 15.00) over all 244 reachable non-terminal states x 4 actions",
    "(table 5)",
    "width 16 and 32: return 0.00 for both initialisations (rmse 0.13-0.46, max error "
    "0.9-8.2); width 64: one initialisation reaches 14.99 after 14,000 steps, the other "
    "stays at 0.00 (max error 9.17)",
    "a larger torso (16 filters, stride 1, 672 features) at width 64: 0.00 / 0.00, stuck at "
    "the same rmse 0.500 from both initialisations",
    "15.00 at widths 16, 32 and 64 for both initialisations, 90% of the optimum after "
    "1,500-3,500 steps (8,500-9,500 at lr 1e-4), errors below 3e-4",
    "In each failing fit at lr 1e-3 (table 5 shows the first initialisation's worst pair) "
    "the worst pair is the decisive one: *entering the goal with all three passengers* ((0, "
    "5) right or (1, 6) up, Q* = 14.97, fitted 5.8-10.7; the same cell with fewer passengers "
    "has Q* of 1-4 for that action)",
    "never collects the 15",
    "ends with max errors 0.46 / 2.58 elsewhere and still returns 0",
    "**At 128 units**",
    "table 5b) the plateau is gone: the config's conv network fits Q* in 2 of 2 "
    "initialisations at lr 1e-3 (90% of the optimum after 4,500-5,500 steps) *and* at the "
    "learners' lr 1e-4 (after 15,000-16,500), rmse 0.03, worst error 0.16; one-hot 2 of 2 at "
    "both rates",
    "their failure at 50k",
    "sufficient at 15k steps",
    "also end near 0 (final 0.003 / 0.000, best seeds 0.80 / 0.59, table 6): no seed "
    "received more than 1",
    "and 2.49 at 100k, 2 of 6 seeds saw 15 (at 69.6k and 71.3k steps); with `--seeds 8 "
    "--steps 50000 --hidden 256` it is 2.39 at 50k (over the curve 1.33 against 0.09 for the "
    "committed 128-unit runs of seeds 0-7), 3 of 8 seeds saw 15 (at 18.4k, 22.0k, 30.2k; "
    "none at 128)",
    "Means over the four seeds; [min, max] over seeds where shown. Step = training steps",
    "at 128 units",
    "does ODQN end at exactly 0",
    "keeps ODQN at 0",
)

DIAG_LITERALS = {
    "issue": ("(issue 13, item 1)", "The issue's \"ODQN 0.00 while BDQN stays at 0.0-0.3\" (12 "
              "seeds, 50k)", "the issue's probe found 4-7 vs 0.7-1.0",
              "(item 7)"),
    "paper": ("eq. 13", "eq.-14", "eq. 15", "eq.-15", "eqs. 11-13", "1/M normalisation"),
    "unit": ("(of 15)", "saw 15", "seeing 15", "the reward 15", "(optimal 15.0)"),
    "date": ("until 2026-12-23", "2026-12-15, loaded VM", "(`fit128.jsonl`, 2026-12-15)"),
    "command": DIAG_COMMANDS + (
        "nice -n 5", "head width 64", "seeds 0-3, 15,000 steps", "`--widths 128`", "`--summarize`",
        "# tables 1-5 below", "# table 6", "(table 5b;", "with `--seeds 6 --steps 100000 "
        "--hidden 128`", "with `--seeds 8 --steps 50000 --hidden 256`",
        "(value iteration on the same model", "20,000 steps, two initialisations"),
    "prose": (  # the note's own numbering: findings, tables, list items
              "finding 8", "finding 3", "finding 4", "finding 5", "finding 7", "findings 3-6",
              "findings 7 and 8", "**Finding 3**", "finding 7's 8-seed run", "1. **No defect",
              "2. **There is no", "3. **ODQN's Q_E", "4. **The shared torso", "5. **Representation",
              "6. **A one-hot", "8. **On the finished", "### 1-4: traced",
              "### 5: representation", "### 5b: representation", "### 6: the learners",
              "Table 3's rows", "the 2-core development VM", "one thread", "1 core",
              "Return 1 means one passenger "
              "delivered, 15 all three", "(mask 1)", "U / (1 - gamma) = 100 U"),
    "example": ("(chi = 0: Q_E shares the torso",),  # the ablation's definition
    "measured": DIAG_TABLES + DIAG_FINDINGS,
}


# --- docs/reliability.md ---------------------------------------------------------------------
#
# Its rows are test inputs and the one error line each gives. Where the code can give that line
# without training (a bad config through validate(), the function the Snakefile calls; a command
# that fails on its arguments before it reads a run table), the line is computed here from the
# test's own input (tests/results/test_reliability.py's CASES) and must be the row's; where the
# line needs the test's trained tables, its settings (budgets, evaluation steps, seed blocks) are
# computed from the smoke config and its test inputs read off the test's source. What is left
# is listed: a test input as ``example`` (naming the test), a value that a run prints and no
# file holds (a CRC, a count of NaN-spread entries, a SLURM job id) as ``measured``.

REL_TEST = "tests/results/test_reliability.py"
CONFIG_FUZZ = "tests/workflow/test_config_fuzz.py"
CLI_FUZZ = "tests/cli/test_cli_fuzz.py"


def _rel():
    """The bad-input cases, as the test defines them."""
    from tests.results import test_reliability
    return test_reliability


def _exit_statuses() -> tuple[int, int]:
    """(``python -m obe``, Snakemake): the CLI's one exit status for the project's errors (argparse
    exits 2 too); the Snakefile's config check raises ``SystemExit(text)``, whose status is 1."""
    cli = set(re.findall(r"sys\.exit\((\d+)\)", _source("src/obe/cli/__init__.py")))
    assert len(cli) == 1, cli
    assert 'raise SystemExit("\\n".join(f"error: {line}"' in _source("Snakefile")
    smk = subprocess.run([sys.executable, "-c", "raise SystemExit('error: x')"],
                         capture_output=True, timeout=60).returncode
    return int(cli.pop()), smk


def _config_error(config: dict) -> str:
    """The one line the Snakefile prints for ``config`` (``error: `` + validate()'s message)."""
    from obe.errors import ConfigError
    from obe.workflow.config import validate

    try:
        validate(config, "config")
    except ConfigError as err:
        lines = str(err).splitlines()
        assert len(lines) == 1, lines
        return f"error: {lines[0]}"
    raise AssertionError("validate() accepted the config")


def _overlaid(overlay: dict) -> dict:
    from obe.workflow.config import merge
    return merge(_smoke(), overlay)


def _flow(value) -> str:
    """A value as the rows write an overlay: YAML flow style, ``1.0e7`` for large floats."""
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_flow(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list):
        return "[" + ", ".join(_flow(v) for v in value) + "]"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float) and abs(value) >= 1e6:
        mantissa, exponent = f"{value:.1e}".split("e")
        return f"{mantissa}e{int(exponent)}"
    return str(value)


def _e(x: float) -> str:
    """A power of ten as the note writes it: 1e9, 1e-6."""
    exponent = round(math.log10(x))
    assert math.isclose(x, 10.0 ** exponent), x
    return f"1e{exponent}"


def _eta(x: float) -> str:
    """An eta of the guard tests as the note writes it: 1e-6, 1e-3, 1, 10, 1e3."""
    return str(int(x)) if x == int(x) and x < 100 else _e(x)


@lru_cache(maxsize=None)
def _config_rows() -> dict[str, str]:
    """The observed line of every config case (kinds ``smk`` and ``fn``), computed by validate()
    from the case's own overlay or edited config; ``--config key=value`` as Snakemake reads it
    (the value as YAML: an empty one is None)."""
    import tempfile

    from obe.workflow.config import merge

    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, case in _rel().CASES.items():
            if case.kind == "fn":
                out[name] = _config_error(case.make(None, None)), None
            elif case.kind == "smk":
                where = Path(tmp) / name
                where.mkdir()
                overlay, extra = case.make(None, where)
                config = _overlaid(overlay)
                assert not extra or extra[0] == "--config", extra
                for item in extra[1:]:
                    key, value = item.split("=", 1)
                    config = merge(config, {key: yaml.safe_load(value)})
                out[name] = _config_error(config).replace(str(where), "<tmp>"), (
                    overlay if not extra else None)
    return out


#: the command cases whose line needs no trained table (they fail on their arguments first),
#: run in-process with a stand-in for the test's ``mini`` fixture (its paths, not its tables)
CLI_LIVE = ("aggregate-ci-out-of-range", "aggregate-expect-count", "aggregate-expect-not-json",
            "grid-table-unpaired", "plot-without-curves", "runs-same-file-twice",
            "table-join-damaged", "table-reps-zero", "unknown-command")


@lru_cache(maxsize=None)
def _cli_rows() -> dict[str, tuple[int, str]]:
    """(exit status, the one ``error:`` line) of every ``train-*`` case and of CLI_LIVE, with the
    case's folder written ``<tmp>`` and the fixture's ``<mini>``, as the rows write them."""
    import contextlib
    import tempfile

    from obe.cli import main

    rel = _rel()
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        mini_dir = Path(tmp) / "mini"
        runs = [mini_dir / "runs" / a / f"block{b}.csv.gz" for a in ("ql", "oql") for b in (0, 1)]
        mini = rel.Mini(mini_dir, runs, [{}] * len(runs), mini_dir / "curves.csv.gz",
                        mini_dir / "scores.csv.gz", {})
        for name, case in rel.CASES.items():
            if case.kind != "cli" or not (name.startswith("train-") or name in CLI_LIVE):
                continue
            where = Path(tmp) / name
            where.mkdir()
            argv = [str(a) for a in case.make(mini, where)]
            err = io.StringIO()
            with contextlib.redirect_stderr(err), pytest.raises(SystemExit) as exc:
                main(argv)
            lines = [line for line in err.getvalue().splitlines() if "error:" in line]
            assert len(lines) == 1, (name, err.getvalue())
            out[name] = exc.value.code, (lines[0].replace(str(where), "<tmp>")
                                         .replace(str(mini_dir), "<mini>"))
    return out


def _choices_cut(line: str, keep: int = 4) -> str:
    """argparse's list of commands, cut after its first ``keep`` (the row shows the start)."""
    head, choices = re.fullmatch(r"(.*\(choose from )(.*)\)", line).groups()
    return f"{head}{', '.join(choices.split(', ')[:keep])}, ...)"


def _blocks() -> tuple[list[list[int]], list[int], list[int]]:
    """The smoke Chain runs of the ``mini`` fixture: seed blocks, evaluation steps (from 0) and
    training-return steps (from the first period)."""
    from obe.workflow.config import blocks, seed_list

    tab = _smoke()["tabular"]
    chain = tab["envs"]["chain"]
    steps, every = chain["steps"], chain["eval_every"]
    return (blocks(seed_list(tab["seeds"]), tab["block_size"]),
            list(range(0, steps + 1, every)), list(range(every, steps + 1, every)))


def _row_at(seeds: list[int], steps: list[int], index: int) -> str:
    """The ``index``-th row of one metric in a run table (seed-major, as training writes it)."""
    seed, step = [(s, t) for s in seeds for t in steps][index]
    return f"seed {seed} step {step}"


def _doc_to(anchor: str, value: str) -> str:
    """The note's text of ``value``'s length that ends with ``anchor`` (a row's test cell): the
    quote as the note shows it, so a row the code now answers otherwise reads as stale."""
    doc = DOCS["reliability"]
    end = doc.find(anchor) + len(anchor)
    return doc[max(0, end - len(value)):end] if end >= len(anchor) else anchor


def _doc_from(anchor: str, value: str) -> str:
    """As :func:`_doc_to`, for the text that starts with ``anchor`` (a row's input cell)."""
    doc = DOCS["reliability"]
    start = doc.find(anchor)
    return doc[start:start + len(value)] if start >= 0 else anchor


def _reliability_quotes() -> dict[str, str]:
    """The note's numbers by section: the config (smoke), the schema, the CLI's and the
    Snakefile's exit statuses, the lines validate() and the CLI give the tests' inputs, and the
    tests' own constants (read off their source)."""
    smoke = _smoke()
    cli, smk = _exit_statuses()
    rel = _rel()
    cases = rel.CASES
    blocks, eval_steps, train_steps = _blocks()
    q: dict[str, str] = {}

    # "How it works"
    q["an integer in [1, budget]"] = "an integer in [{}, budget]".format(_constant(
        "src/obe/results/contract.py", r"must be an integer in \[(\d+), \{steps\}\]"))
    q["prints `error: ...` with exit status 2"] = f"prints `error: ...` with exit status {cli}"

    # "Faults": the inputs are the fault tests' own constants; the settings the smoke config's
    chain_jobs = len(smoke["tabular"]["algorithms"]) * len(blocks)
    assert _constant(REL_TEST, r'f"\{root\}/summary/tabular/(\w+)_scores\.csv\.gz"\]') == "chain"
    q["its 8 training jobs and their aggregation"] = (
        f"its {chain_jobs} training jobs and their aggregation")
    q["all 8 run tables and both summaries"] = f"all {chain_jobs} run tables and both summaries"
    retries = yaml.safe_load(_source("profiles/slurm/config.yaml"))["retries"]
    q["`retries: 1` resubmits it"] = f"`retries: {retries}` resubmits it"
    q["resubmitted once by `--retries 1`"] = f"resubmitted once by `--retries {retries}`"
    q["plugin 2.8.0"] = "plugin " + _constant(
        ".ci/slurm_test.sh", r"pip install -q [^\n]*snakemake-executor-plugin-slurm==([\d.]+)")
    seeds = [int(s) for s in _constant(
        REL_TEST, r'train_deep_block\("acrobot", "odqn", _tiny_odqn\(1\.0\), \[(\d+, \d+)\]\)'
    ).split(", ")]
    poisoned = seeds[int(_constant(REL_TEST, r'agent\.params\["w2"\]\[(\d+), '))]
    at = int(_constant(REL_TEST, r"if agent\.t == (\d+):"))
    every = smoke["deep"]["common"]["eval_every"]  # _tiny_odqn keeps the smoke spec's period
    stop = (at // every + 1) * every
    q["a NaN written into seed 7's output weights at step 250 of a 2-seed ODQN block"] = (
        f"a NaN written into seed {poisoned}'s output weights at step {at} of a {len(seeds)}-seed "
        "ODQN block")
    q["the job stops at the next evaluation (step 400) naming seed 7 only"] = (
        f"the job stops at the next evaluation (step {stop}) naming seed {poisoned} only")
    q["`non-finite values at step 400, seed 7: "] = (
        f"`non-finite values at step {stop}, seed {poisoned}: ")
    other = [s for s in seeds if s != poisoned]
    q["(the NaN has spread through seed 7's gradients, not to seed 5)"] = (
        f"(the NaN has spread through seed {poisoned}'s gradients, not to seed {other[0]})")
    nan_row = int(_constant(REL_TEST, r"df\.index\[df\.metric == EVAL_RETURN\]\[(\d+)\]"))
    q["writes nothing, exit 2, names"] = f"writes nothing, exit {cli}, names"
    q["the file and the value | `error: <tmp>/x.csv.gz: not written: 1 non-finite eval_return "
      "value(s), e.g. seed 0 step 1500: nan"] = (  # the test sets one value: the 1
        "the file and the value | `error: <tmp>/x.csv.gz: not written: 1 non-finite eval_return "
        f"value(s), e.g. {_row_at(blocks[0], eval_steps, nan_row)}: nan")
    q["Q_E moves away from 0"] = "Q_E moves away from {}".format(
        _constant(REL_TEST, r"assert np\.abs\(state\.q_e\)\.max\(\) > (\d+)"))

    def etas(test: str) -> str:
        listed = _constant(REL_TEST, rf'@pytest\.mark\.parametrize\("eta", \[([^\]]*)\]\)\n'
                                     rf"def {test}\(")
        return ", ".join(_eta(float(x)) for x in listed.split(", "))

    q["eta = 1e-6, 1e-3, 1, 10, 1e3 on chain, Taxi and Frozen Lake"] = (
        f"eta = {etas('test_oql_stays_finite_for_eta_1e_6_to_1e3')} on chain, Taxi and Frozen "
        "Lake")
    tiny_steps = _constant(REL_TEST, r"bootstrap=True, n_steps=(\d+),")
    q["to 1e-6, 1e-3, 1, 1e3 on Acrobot, 400 steps"] = (
        f"to {etas('test_odqn_stays_finite_for_eta_1e_6_to_1e3')} on Acrobot, {tiny_steps} steps")
    q["`steps is 2000, expected 4000`"] = "`steps is {}, expected {}`".format(
        smoke["tabular"]["envs"]["chain"]["steps"],
        _constant(REL_TEST, r'\("steps", (\d+), "steps is \d+, expected \d+"\)'))
    q["stderr is exactly one `error:` line, exit 2, nothing written"] = (
        f"stderr is exactly one `error:` line, exit {cli}, nothing written")
    q["seed 0 of chain/oql is also in"] = f"seed {blocks[0][0]} of chain/oql is also in"

    # "Bad input": every row's exit status is its kind's (python -m obe, or the Snakefile)
    q["(2 for `python -m obe`, 1 for Snakemake)"] = (
        f"({cli} for `python -m obe`, {smk} for Snakemake)")
    for name, case in cases.items():
        value = f"({cli if case.kind == 'cli' else smk}) | `test_bad_input[{name}]` |"
        q[_doc_to(f"`test_bad_input[{name}]` |", value)] = value

    # "Configuration": validate()'s line for the test's own overlay (shown as the row's input)
    deep_every = smoke["deep"]["common"]["eval_every"]
    notes = {"config-deep-steps-not-multiple": f" (eval_every {deep_every})"}
    for name, (line, overlay) in _config_rows().items():
        value = f"`{line}` ({smk}) | `test_bad_input[{name}]` |"
        if overlay is not None:
            value = f"`{_flow(overlay)[1:-1]}`{notes.get(name, '')} | {value}"
        q[_doc_to(f"`test_bad_input[{name}]` |", value)] = value

    # "Training job arguments and run specs" and the argument rows of the other two tables
    for name, (code, line) in _cli_rows().items():
        assert code == cli, (name, code)
        if name == "unknown-command":
            line = _choices_cut(line)
        value = f"`{line}` ({code}) | `test_bad_input[{name}]` |"
        q[_doc_to(f"`test_bad_input[{name}]` |", value)] = value

    # "Run tables" and "Summaries": the test's trained smoke tables; the settings from the config
    n = len(blocks[1])
    dropped = int(_constant(REL_TEST, r"& \(df\.step == (\d+)\)"))
    kept = [s for s in eval_steps if s != dropped]
    q["eval_return rows at step 500 dropped"] = f"eval_return rows at step {dropped} dropped"
    q["eval_return has 8 rows at steps [0, 1000, 1500, 2000], expected 10: one per seed at steps "
      "[0, 500, 1000, 1500, 2000]"] = (
        f"eval_return has {n * len(kept)} rows at steps {kept}, expected {n * len(eval_steps)}: "
        f"one per seed at steps {eval_steps}")
    cut = int(_constant(REL_TEST, r"df\.iloc\[:-(\d+)\]"))
    q["last 5 rows dropped"] = f"last {cut} rows dropped"
    q["train_return has 4 rows at steps [500, 1000, 1500, 2000], expected 8: one per seed at "
      "steps [500, 1000, 1500, 2000]"] = (  # the rows of one seed are left
        f"train_return has {len(train_steps)} rows at steps {train_steps}, expected "
        f"{n * len(train_steps)}: one per seed at steps {train_steps}")
    row = int(_constant(REL_TEST, r"i = df\.index\[df\.metric == metric\]\[(\d+)\]"))
    q["1 non-finite train_return value(s), e.g. seed 2 step 1000: inf"] = (
        f"1 non-finite train_return value(s), e.g. {_row_at(blocks[1], train_steps, row)}: inf")
    q["1 non-finite eval_return value(s), e.g. seed 2 step 500: nan (allowed: finite values); "] = (
        f"1 non-finite eval_return value(s), e.g. {_row_at(blocks[1], eval_steps, row)}: nan "
        "(allowed: finite values); ")
    compact = lambda x: json.dumps(x, separators=(",", ":"))  # noqa: E731 (canonical JSON)
    q["(seeds is [0,1], expected [2,3])"] = (
        f"(seeds is {compact(blocks[0])}, expected {compact(blocks[1])})")
    kept_bytes = _constant(REL_TEST, r"_agg\(_truncate\((\d+)\)\)")
    q["first 200 bytes kept"] = f"first {kept_bytes} bytes kept"
    q["`--expect` with 8 seeds"] = "`--expect` with {} seeds".format(
        _constant(REL_TEST, r"seeds=list\(range\((\d+)\)\)"))
    q["seed set [0, 1, 2, 3] differs from"] = f"seed set {sum(blocks, [])} differs from"

    # "Found by the fuzz tests": the samples drawn per run, from the fuzz tests themselves
    # (the note no longer prints the number of cases or of text arguments: both follow every
    # config key and CLI option added, 3,577 -> 5,652 cases and 160 -> 209 arguments while it
    # was written)
    def drawn(path: str) -> str:
        """max_examples of the fuzz test that samples CASES."""
        return _constant(path, r"@settings\(max_examples=(\d+)[^@]*\n@given\(st\.sampled_from"
                               r"\(CASES\)\)")

    q["400 cases drawn per run from every (leaf, mutation) pair"] = (
        f"{drawn(CONFIG_FUZZ)} cases drawn per run from every (leaf, mutation) pair")
    q["250 cases drawn per run from every (option, bad value) pair"] = (
        f"{drawn(CLI_FUZZ)} cases drawn per run from every (option, bad value) pair")

    def mutation(label: str) -> str:
        return _constant(CONFIG_FUZZ, rf'\("{label}", ([^)]+)\)')

    huge = mutation("huge-int")
    assert huge.startswith("10 ** ")
    q["NaN, +-inf, 10^30, 1e300, -1, -1e9, 0, a boolean"] = (
        f"NaN, +-inf, 10^{huge[6:]}, {mutation('huge-float')}, {mutation('negative-int')}, "
        f"{mutation('negative-float')}, {mutation('zero')}, a boolean")
    bad = json.loads(_constant(CLI_FUZZ, r"NUMBER_BAD = (\[[^\]]*\])"))
    assert bad[:2] == ["nan", "inf"] and set(bad[6]) == {"9"}, bad
    q["or NaN, inf, -1, 0, 1e999, `abc`, 10^23 - 1,"] = (
        f"or NaN, inf, {bad[2]}, {bad[3]}, {bad[4]}, `{bad[5]}`, 10^{len(bad[6])} - 1,")

    def z_row(how: str, overlay: dict, test: str = "", note: str = "") -> None:
        value = f"`{how}`{note} | `{_config_error(_overlaid(overlay))}` ({smk})"
        value += f" | `{test}` |" if test else ""
        q[_doc_from(f"`{how}`", value)] = value

    z_row("deep: {common: {lr: .nan}}", {"deep": {"common": {"lr": math.nan}}},
          "test_snakemake_prints_the_same_line")
    z_row("theory: {obe_operator: {identity_tol: 1e300}}",
          {"theory": {"obe_operator": {"identity_tol": 1e300}}},
          "test_every_number_in_the_schema_has_a_stated_range")
    z_row("deep: {final: {block_size: 4.0}}", {"deep": {"final": {"block_size": 4.0}}},
          "test_snakemake_prints_the_same_line")
    z_row("deep: {common: {initial_replay: 400}}", {"deep": {"common": {"initial_replay": 400}}},
          note=f" (smoke n_steps {smoke['deep']['grid']['n_steps']})")
    rising = _config_error(_overlaid({"deep": {"common": {"eps_start": 0.01}}}))
    q["a rising epsilon: `deep/common/eps_start: 0.01 is below eps_end (0.05)"] = (
        "a rising epsilon: `" + rising.removeprefix("error: config: ").split(": epsilon")[0])
    q["(1) | `test_misspelled_sibling_key_is_refused_naming_it` |"] = (
        f"({smk}) | `test_misspelled_sibling_key_is_refused_naming_it` |")
    q["(1) | `test_source_published_without_data_is_one_line` |"] = (
        f"({smk}) | `test_source_published_without_data_is_one_line` |")
    schema = _schema()
    def maxima_of_tolerances(node) -> set:
        """The maximum of every ``*tol`` key anywhere in the schema."""
        if isinstance(node, list):
            return set().union(*map(maxima_of_tolerances, node))
        if not isinstance(node, dict):
            return set()
        own = {v["maximum"] for k, v in node.get("properties", {}).items() if k.endswith("tol")}
        return own.union(*map(maxima_of_tolerances, node.values()))

    tolerances = sorted(maxima_of_tolerances(schema))
    q["steps and periods <= 1e9, tolerances <= 1e-6 or 1e-3"] = (
        f"steps and periods <= {_e(schema['$defs']['positive_int']['maximum'])}, tolerances <= "
        f"{' or '.join(_e(t) for t in tolerances)}")
    index = int(_constant(CONFIG_FUZZ, r'\(\d+, "half", "extra_schedules/(\d+)/name'))
    config = _smoke()
    config["theory"]["oql_trace"]["extra_schedules"][index]["name"] = "half"
    q["`error: config: theory/oql_trace/extra_schedules/1/name: 'half' is taken (by an earlier "
      "schedule); schedule names must be unique`"] = f"`{_config_error(config)}`"
    q["`error: <file>: line 2: key 'a' is written twice in one mapping (first on line 1); the "
      "last would silently win`"] = "`error: {}`".format(_yaml_error("a: 1\na: 2\n"))
    assert '("a: 1\\na: 2\\n", "key \'a\' is written twice")' in _source(CONFIG_FUZZ)
    q["an integer above 1e9"] = "an integer above {}".format(_e(float(eval(_constant(  # noqa: S307
        "src/obe/cli/common.py", r"def _int_at_least\(low: int, high: int = (10 \*\* \d+)\)")))))
    q["give a path (or the value this option takes)`, exit 2"] = (
        f"give a path (or the value this option takes)`, exit {cli}")
    q["150 random such specs, seeded"] = "{} random such specs, seeded".format(_constant(
        CLI_FUZZ, r"@settings\(max_examples=(\d+), derandomize=True[^@]*\n@given\(_spec_cases"))
    q["env must be a non-empty string, got 12345`"] = (
        "env must be a non-empty string, got {}`").format(
        _constant(CLI_FUZZ, r"return \[(\d+), None, \[value\], \{\"v\": value\}\]"))
    q["one `error:` line naming the option or the file, exit 2"] = (
        f"one `error:` line naming the option or the file, exit {cli}")

    # "Outside the artifact"
    import errno
    q["`FileNotFoundError: [Errno 2] No such file"] = (
        f"`FileNotFoundError: [Errno {errno.ENOENT}] No such file")
    return q


def _yaml_error(text: str) -> str:
    """obe.workflow.strict.read_yaml's line for a config file holding ``text``."""
    import tempfile

    from obe.errors import ConfigError
    from obe.workflow.strict import read_yaml

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "overlay.yaml"
        path.write_text(text)
        with pytest.raises(ConfigError) as err:
            read_yaml(path)
        return str(err.value).replace(str(path), "<file>")


def _row_ids() -> tuple[str, ...]:
    """The bad-input tables' row numbers 1-67 (one per ``test_bad_input`` case, in order), each
    with its first cell's first word: identifiers, not numbers."""
    found = re.findall(r"(?<=\| )(\| (\d+) \| \S+)", DOCS["reliability"])
    assert [int(n) for _, n in found] == list(range(1, len(_rel().CASES) + 1)), found
    return tuple(text for text, _ in found)


#: the commands that print the ``measured`` numbers: the tests the rows name, and the SLURM check
REL_COMMANDS = (REL_TEST, CONFIG_FUZZ, CLI_FUZZ, ".ci/slurm_test.sh")

def _reliability_literals() -> dict[str, tuple[str, ...]]:
    """Built when a test asks (the row numbers are checked against the cases)."""
    return dict(REL_LITERALS, prose=_row_ids())


REL_LITERALS = {
    "issue": ("(issue 25)", "(issue 37)"),
    "command": ("`OBE_TRACEBACK=1`", "`CI=1`"),
    "version": ("slurm 22.05.8",),
    "unit": ("UTF-8",),  # the text encoding
    "example": (
        # Faults: the inputs of the tests named in each row (test_reliability.py)
        "`non-finite values at step 1234, seed 11: q[3, 5, 1] = inf (2 non-finite entries in "
        "all; also seeds [12])",  # test_check_finite_block_names_seed_step_and_values's inputs
        "Chain OQL block 0 copied over Chain QL block 0",  # test_stale_table_error_reaches_...
        # Training job arguments (test_bad_input's CASES)
        "ODQN with 2 members", "OQL `n_members: 1`", "`steps: 2001`", "`lr: -1.0`",
        "spec + `foo: 1`", "`--threads 0`",
        # Run tables (test_bad_input's CASES, on the mini fixture's trained tables)
        "`--ci 1.5`", "3 specs for 4 files", "OQL block 0 copied over block 1",
        "QL block copied over OQL block 1", "| 0 bytes |", "(missing [3]); delete it",
        "has 1 non-finite or non-numeric value(s), e.g. row 2: nan",
        "the configured [0, 1, 2, 3, 4, 5, ...]",
        # Summaries (test_bad_input's CASES)
        "| 2 `--scores`, 1 `--choices` |", "`--reps 0`",
        # Found by the fuzz tests (test_config_fuzz.py, test_cli_fuzz.py)
        "takes 4.0 as an integer", "e.g. `stats: {cix: 0.95}`",
        "`a: 1` then `a: 2`",
        "steps must be an integer >= 1, got 'x'",
        # Outside the artifact (test_damaged_configfile_gets_snakemakes_message's input)
        "`tabular: [` / `- 1`",
    ),
    "measured": (
        # printed by the named tests' runs; no file holds them
        "`Error in rule train_tabular`, exit 1",  # Snakemake's status for a failed job
        "`SLURM-job '155' failed", "`Trying to restart job 1.`, the run completed (exit 0)",
        "weights l1[0, 0, 0] = nan; ... (166 non-finite entries in all)",
        "(CRC check failed 0xae0e84dc != 0x734f8b1e)",
        # the fuzz tests' first run, on main before the fixes of issue 25 (a past revision)
        "On main before this change (3,577 config cases then), 264 config cases were accepted "
        "silently (NaN or inf where a float is meant, numbers overflowing int64, integral floats "
        "for integers), 12 ended in a traceback and 21 named another key; of the CLI cases, 23 "
        "ended in a traceback and 6 named no file",
    ),
}


# --- the tests -------------------------------------------------------------------------------

QUOTES = {"deep_speed": _speed_quotes, "deep_taxi_diagnosis": _diagnosis_quotes,
          "reliability": _reliability_quotes}
LITERALS = {"deep_speed": SPEED_LITERALS, "deep_taxi_diagnosis": DIAG_LITERALS,
            "reliability": _reliability_literals}
COMMANDS = {"deep_speed": SPEED_COMMANDS, "deep_taxi_diagnosis": DIAG_COMMANDS,
            "reliability": REL_COMMANDS}


@pytest.mark.parametrize("name", sorted(QUOTES))
def test_every_quoted_number_is_its_sources(name):
    assert not stale(DOCS[name], QUOTES[name]())


@pytest.mark.parametrize("name", sorted(LITERALS))
def test_no_number_without_a_source(name):
    literals = LITERALS[name]() if callable(LITERALS[name]) else LITERALS[name]
    stray = unsourced(DOCS[name], QUOTES[name](), literals)
    assert not stray, (f"numbers in docs/{name}.md without a declared source in "
                       f"{Path(__file__).name}: {stray}")


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_measured_numbers_name_their_command(name):
    assert not commands_exist(DOCS[name], COMMANDS[name], ROOT)


def test_a_changed_source_is_caught(monkeypatch):
    """The check can fail: a benchmark record that moves, and a config value that moves, make
    their quotes stale."""
    module = sys.modules[__name__]
    real_bench, real_config = _bench, _config

    def slower(path):
        row = dict(real_bench(path))
        if path == "train_deep/taxi_odqn_block0.tsv":
            row["cpu_time"] += 100.0
        return row

    def other_lr():
        c = real_config()
        c["deep"]["common"]["lr"] = 3e-4
        return c

    monkeypatch.setattr(module, "_bench", slower)
    row = ("| Taxi ODQN conv 256, 20 seeds (final block 0) | | 2,571 s wall, 2,453 CPU-s |")
    assert _speed_quotes()[row] != row
    assert any(row in line for line in stale(DOCS["deep_speed"], _speed_quotes()))
    monkeypatch.setattr(module, "_bench", real_bench)
    monkeypatch.setattr(module, "_config", other_lr)
    assert "lr 3e-4" in _diagnosis_quotes()["at the learners' lr 1e-4: 0.00 / 0.00"]
    assert stale(DOCS["deep_taxi_diagnosis"], _diagnosis_quotes())


def test_a_changed_reliability_source_is_caught(monkeypatch):
    """The reliability rows can go stale: smoke evaluation periods that move change the lines
    the config check and the run-table check print, and a fault test's input that moves changes
    the row that shows it (the cache of computed config lines is rebuilt around the change)."""
    module = sys.modules[__name__]
    real_smoke, real_source = _smoke, _source

    def other_periods():
        c = real_smoke()
        c["tabular"]["envs"]["chain"]["eval_every"] = 250
        c["deep"]["common"]["eval_every"] = 100
        return c

    def other_step(path):
        text = real_source(path)
        return text.replace("if agent.t == 250:", "if agent.t == 260:") if path == REL_TEST \
            else text

    monkeypatch.setattr(module, "_smoke", other_periods)
    monkeypatch.setattr(module, "_source", other_step)
    _config_rows.cache_clear()
    try:
        bad = stale(DOCS["reliability"], _reliability_quotes())
    finally:
        _config_rows.cache_clear()
    for shown in ("`deep: {grid: {n_steps: 450}}` (eval_every 200)",  # row 3
                  "eval_return has 8 rows at steps [0, 1000, 1500, 2000]",  # row 46
                  "the next evaluation (step 400)",  # F5: the smoke period
                  "output weights at step 250"):  # F5: the test's own input
        assert any(shown in line for line in bad), (shown, bad)


def test_an_unsourced_number_is_named():
    """A number added to a note without a quote or a literal is named."""
    doc = DOCS["deep_speed"] + " the new job cost 1,234 CPU-s."
    assert unsourced(doc, _speed_quotes(), SPEED_LITERALS) == ["1,234"]
