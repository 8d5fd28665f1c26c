# obe-artifact: smoke overlay (tiny budgets, own output root) for tests and CI.
# An OVERLAY on config/config.yaml: it holds only what differs from the paper config, so a paper
# value cannot drift away from the smoke runs. Snakemake merges it recursively on top of the
# Snakefile's `configfile:` (`--configfile config/smoke.yaml`); Python code uses
# `obe.config.load_config("config/config.yaml", "config/smoke.yaml")`, the same merge (lists and
# scalars replace, mappings merge). Every value here is [ours]: sized for seconds, not science.

output_root: results/smoke  # smoke runs never touch the full-scale outputs
figures_dir: results/smoke/figures
report_dir: results/smoke/paper
data_dir: results/smoke/data  # a smoke `publish` never touches the committed data/

tabular:
  seeds: {count: 4}
  block_size: 2
  envs:
    chain: {steps: 2000, eval_every: 500}
    taxi: {steps: 2000, eval_every: 500}
    frozenlake: {steps: 2000, eval_every: 500}

sensitivity:
  selected: [baseline, eta_1]  # the baseline (reuses the main runs) and one OQL-only override

deep_readings:              # the grid's run, two retrained BDQN readings and three ODQN readings at the
                            # smoke grid's 2 seeds and 400 steps (odqn_qe_own_torso is left out:
                            # the smoke grid may pick the one-hot network, which has no torso)
  selected: [bdqn_baseline, bdqn_baseline_common, bdqn_head_per_step, odqn_baseline,
             odqn_head_per_step, odqn_qe_continuing]

deep_reruns:                # the smoke's one final block of each deep algorithm has block 0 only:
  - {env: taxi, algo: odqn, block: 0}  # rerun on the same machine, it must be bit-identical

stats:
  bootstrap_resamples: 200

theory:
  oql_trace: {steps: 1000, snapshot_every: 250}
  bonus_taylor: {n_ensembles: 20}
  obe_operator: {extra_etas: [], n_pairs: 10, n_random_inits: 1}

deep:
  common: {eval_every: 200}
  envs:
    acrobot: {eval_episodes: 2, max_episode_steps: 100}
  grid:
    seeds: {count: 2}
    n_steps: 400
    hidden: {taxi: [16], acrobot: [16]}
    extend:  # one extension point in the DAG; acrobot: none (the main config's 128-unit
             # extensions would otherwise merge in: the overlay replaces per env)
      taxi: [{algo: dqn, network: onehot, hidden: 32}]
      acrobot: []
  final:
    seeds: {count: 4}
    block_size: 4
    n_steps: 400
    pin:
      taxi: {hidden: 16}
      acrobot: {hidden: 16}

scaling:
  lengths: [10, 50]        # one trained length, and 50, which reuses the smoke main chain runs
  budget: {floor: 2000, per_n2: 0.5}  # 2000 steps at every length (0.5 * 50^2 < 2000)
  eval_every: 500
  gamma_check: {lengths: [10]}  # the discount check at the trained length (gamma 0.9)

count_bonus:                # two tuning points per learner, one for OQL, on 2 tuning seeds
  tune:
    seeds: {count: 2}
    grid:
      mbieql: {bonus_scale: [0.01, 0.1]}
      ucbq: {bonus_scale: [0.001, 0.01]}
      oql: {eta: [10.0]}
