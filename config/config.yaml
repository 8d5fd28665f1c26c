# obe-artifact: paper-scale configuration (the default of `snakemake --cores 2 figures`).
# Every value the paper does not state carries its source:
#   [paper]   stated in Tosatto et al. (2019)
#   [authors] the authors' code (MushroomRL generate_taxi; carloderamo/thompson 2018 lab code)
#   [gym]     gymnasium's own environment definition
#   [ours]    our choice, with the reason
# Validated against config/schema.yaml (unknown keys are errors).

output_root: results        # [ours] generated data (git-ignored)
figures_dir: figures        # [ours] committed figures and tables
report_dir: paper           # [ours] the reproduction report (report.md, report.html)

tabular:
  seeds: {first: 0, count: 64}   # [paper] "averaging over 64 different seeds"; seeds 0..63
  block_size: 64                 # [ours] seeds per training job; results do not depend on it
  algorithms: [ql, oiql, bql, oql]   # [paper] Sec. III
  hyper:
    n_members: 10          # [authors] M = 10 heads (thompson lab code); the paper does not state M
    eta: 10.0              # [paper] "In OQL we use eta = 10"
    init_mean: 0.0         # [paper] Q(s,a) ~ N(mu = 0, sigma = 2) for QL, BQL, OQL (Q~); Q_E = 0
    init_std: 2.0          # [paper] sigma = 2 read as the standard deviation
    alpha_init: 1.0        # [authors] alpha(s,a) = n(s,a)^-0.3 (thompson: ExponentialParameter(1, exp=.3))
    alpha_exponent: 0.3    # [authors] idem; n counts visits including the current one, so the first alpha is 1
    epsilon_init: 1.0      # [authors] QL epsilon(s) = n(s)^-0.5 (thompson)
    epsilon_exponent: 0.5  # [authors] idem
    bootstrap_prob: 0.6666666666666666  # [authors] BQL: each head sees a transition w.p. 2/3
                           #        (thompson BootstrappedQLearning p = 2/3); the paper gives no mask
  envs:
    chain:
      model:
        n_states: 50       # [paper] 50-Chain
        gamma: 0.99        # [ours] paper silent; MushroomRL's default for finite MDPs
        # horizon: N + 9 = 59 [Osband et al. 2016, the paper's ref. 25] (chain() default)
      oiql_init: 1.0       # [paper] OIQL initial value 1 on N-Chain
      steps: 200000        # [ours] same for every algorithm; long enough that QL's curve levels off
      eval_every: 4000     # [ours] 51 evaluation points per curve
    taxi:
      model:
        success_prob: 0.9  # [authors] generate_taxi prob = .9
        gamma: 0.99        # [authors] generate_taxi gamma = .99
        horizon: 200       # [ours] authors use an infinite horizon; a greedy policy can then loop
                           #        forever, so episodes are truncated at 200 steps (the optimal
                           #        route is about 30 steps), as gymnasium's toy-text Taxi does
      oiql_init: 15.0      # [paper] OIQL initial value 15 on Taxi
      steps: 200000        # [ours] as for chain
      eval_every: 4000
    frozenlake:
      model:
        gamma: 0.99        # [ours] paper silent
        # map "8x8", slippery, time limit 200: [gym] FrozenLake8x8-v1
      oiql_init: 1.0       # [paper] OIQL initial value 1 on Frozen Lake
      steps: 100000        # [ours] OIQL's curve levels off by ~80k steps
      eval_every: 2000

stats:
  ci: 0.95                 # [paper] 95% confidence intervals
  bootstrap_resamples: 2000  # [ours] rliable stratified bootstrap resamples (>= 2000)
  bootstrap_seed: 0        # [ours] seed of every bootstrap, so tables are reproducible
