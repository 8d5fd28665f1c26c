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
data_dir: data              # [ours] published per-seed tables behind figures/ (committed, compact)
source: train               # [ours] train: every table from seeded training; published: the
                            #        per-seed tables are restored from data_dir (no training)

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
    # Readings of choices the paper leaves open; the values here are the baseline, the
    # alternatives are the `sensitivity:` readings below.
    alpha_offset: 0.0      # [authors] alpha = alpha_init (n + alpha_offset)^-alpha_exponent: n^-0.3
    alpha_counter: visit   # [ours] n counts the visits of (s, a) (MushroomRL's per-cell counter);
                           #        member_update = the lab code's shared counter (see sensitivity)
    head_draw: episode     # [paper] BQL/OQL follow one head per episode (Algorithm 1: i is drawn
                           #        when an episode ends, as in BDQN [25])
    oql_policy: head       # [paper] pi_o = argmax Q~ + Q_E with Q~ the episode's head (as BQL)
    eval_policy: vote      # [paper] "we use majority voting" (Sec. II-B b) for the ensembles
    qe_terminal: absorbing # [paper] OQL: entering the absorbing goal, Q_E's target is 0 (no future beyond a terminal state); continuing: a reading
    qe_init: 0.0           # [paper] "Q_E of OQL is initialized to 0" (Sec. III-a)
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

# Sensitivity of the tabular verdicts to every choice the paper leaves open. Each reading is one
# factor changed against the baseline (the `tabular:` section above), with the main seeds, budgets
# and all three envs; `algorithms` names the algorithms the override is applied to (a spec that
# comes out equal to the main run's reuses the main run: nothing is trained twice). Fields:
#   hyper: overrides of tabular/hyper; steps_factor: every env's budget times this (eval_every
#   unchanged); source/reason: as the tags above (shown in the report's sensitivity section).
sensitivity:
  selected: all            # [ours] the readings to run: `all` or a list of names (smoke: a few)
  readings:
    baseline:              # the main run itself (the `tabular:` section unchanged)
      source: paper
      reason: the main runs (the tabular section unchanged)
      algorithms: [ql, oiql, bql, oql]
      hyper: {}
      steps_factor: 1
    alpha_lab_counter:     # [authors] thompson q_learning/boot_q_learning.py: [deepcopy(alpha)] * M
      source: authors      # one alpha object shared by the members, stepped per member update
      reason: "lab code: the members share one counter per cell, stepped per member update; Q_E keeps the per-visit rate (a table of its own)"
      algorithms: [bql, oql]
      hyper: {alpha_counter: member_update}
      steps_factor: 1
    alpha_below_one:       # [ours] (n + 1)^-0.3: the first update no longer collapses the members
      source: ours         # onto one target (alpha < 1 from the first visit)
      reason: "alpha = (n + 1)^-0.3, below 1 from the first visit"
      algorithms: [ql, oiql, bql, oql]
      hyper: {alpha_offset: 1.0}
      steps_factor: 1
    alpha_const_0.1:       # [ours] the common constant learning rate of tabular Q-learning
      source: ours
      reason: constant alpha = 0.1
      algorithms: [ql, oiql, bql, oql]
      hyper: {alpha_init: 0.1, alpha_exponent: 0.0}
      steps_factor: 1
    eta_1:                 # [ours] an order of magnitude less optimism than the paper's eta = 10
      source: ours
      reason: eta = 1
      algorithms: [oql]
      hyper: {eta: 1.0}
      steps_factor: 1
    eta_100:               # [ours] an order of magnitude more
      source: ours
      reason: eta = 100
      algorithms: [oql]
      hyper: {eta: 100.0}
      steps_factor: 1
    members_5:             # [ours] half the ensemble (M is not stated in the paper)
      source: ours
      reason: M = 5
      algorithms: [bql, oql]
      hyper: {n_members: 5}
      steps_factor: 1
    members_20:            # [ours] twice the ensemble
      source: ours
      reason: M = 20
      algorithms: [bql, oql]
      hyper: {n_members: 20}
      steps_factor: 1
    init_variance_2:       # [paper] N(mu = 0, sigma = 2) read as variance 2 (sd sqrt 2)
      source: paper
      reason: "N(0, 2) read as variance 2: sd = sqrt(2)"
      algorithms: [ql, bql, oql]
      hyper: {init_std: 1.4142135623730951}
      steps_factor: 1
    init_std_5:            # [authors] thompson run.py draws the tables with sigma 5
      source: authors
      reason: "initial sd 5 (the lab's run.py)"
      algorithms: [ql, bql, oql]
      hyper: {init_std: 5.0}
      steps_factor: 1
    oql_mean_policy:       # [paper] pi_o = argmax Q~ + Q_E with an unindexed Q~: read as the mean
      source: paper
      reason: "OQL acts greedily on mean_m Q~_m + Q_E"
      algorithms: [oql]
      hyper: {oql_policy: mean}
      steps_factor: 1
    oql_head_per_step:     # [ours] OQL's head drawn at every step instead of once per episode
      source: ours
      reason: OQL draws its behaviour head at every step
      algorithms: [oql]
      hyper: {head_draw: step}
      steps_factor: 1
    bql_head_per_step:     # [authors] the lab code's BootPolicy draws the head at every step
      source: authors
      reason: "BQL draws its head at every step (the lab's BootPolicy)"
      algorithms: [bql]
      hyper: {head_draw: step}
      steps_factor: 1
    eval_mean:             # [ours] evaluation greedy on the ensemble mean, not the majority vote
      source: ours
      reason: evaluation greedy on the members' mean
      algorithms: [bql, oql]
      hyper: {eval_policy: mean}
      steps_factor: 1
    budget_x2:             # [ours] twice every env's step budget (the paper gives none)
      source: ours
      reason: twice the step budget
      algorithms: [ql, oiql, bql, oql]
      hyper: {}
      steps_factor: 2
    qe_continuing:         # [ours] issue 23: the non-episodic exploration value of intrinsic-reward methods
      source: ours
      reason: "entering the absorbing goal, Q_E's target is eq. 11 at the next episode's start state (Q~'s stays r)"
      algorithms: [oql]
      hyper: {qe_terminal: continuing}
      steps_factor: 1
    budget_x2_head_per_step:  # [ours] issue 23: the two readings that helped most, combined
      source: ours
      reason: "twice the step budget, BQL and OQL drawing their head at every step"
      algorithms: [ql, oiql, bql, oql]
      hyper: {head_draw: step}
      steps_factor: 2
    qe_continuing_head_per_step:  # [ours] issue 23: Q_E through the goal, head drawn per step
      source: ours
      reason: "qe_continuing with OQL's head drawn at every step"
      algorithms: [oql]
      hyper: {qe_terminal: continuing, head_draw: step}
      steps_factor: 1
    qe_init_untried:       # [ours] issue 23, from the trace (figures/table_taxi_mechanism.md): half the pairs stay untried
      source: ours
      reason: "Q_E starts at 2.06 = sd 2 x E[max of 4 N(0, 1)]: an untried action as attractive in expectation as a tried one (Q~ of a tried pair bootstraps from a max over random members)"
      algorithms: [oql]
      hyper: {qe_init: 2.0587507460079286}
      steps_factor: 1
    qe_init_15:            # [ours] issue 23: the trace's untried pairs, with the strongest optimism Taxi allows
      source: ours
      reason: "Q_E starts at 15 (Taxi's largest reward, OIQL's constant there): an untried action at least as attractive as any tried one"
      algorithms: [oql]
      hyper: {qe_init: 15.0}
      steps_factor: 1

# The thresholds that turn the paper's tabular claims (Sec. III-A) into tests (issue 35): each
# one's reading is the report's (claims table) and the sensitivity table's.
claims:
  near_optimal: 0.9        # [ours] "converging to a near-optimal solution": OQL's final return is at
                           #        least 0.9 x the best final return of any algorithm on the env
  escape_share: 0.9        # [ours] "OIQL requires more training epochs to escape the high initial
                           #        optimistic values": per seed, the steps until the greedy policy
                           #        first returns at least 0.9 x the optimal policy's return (value
                           #        iteration on the model), censored at the budget; OIQL against
                           #        OQL by the log-rank test (figures/table_tabular_escape.md).
                           #        Defined after the runs were seen (issue 35 asked for the row)

stats:
  ci: 0.95                 # [paper] 95% confidence intervals
  bootstrap_resamples: 2000  # [ours] rliable stratified bootstrap resamples (>= 2000)
  bootstrap_seed: 0        # [ours] seed of every bootstrap, so tables are reproducible

# Theory checks of Sec. II (eqs. 8, 12, the OBE operator, the eqs. 9-11 identity).
# OQL's hyper-parameters and the models come from `tabular` above.
theory:
  seed: 0                    # [ours] root seed of every theory check (init draws, trajectories,
                             #        random ensembles); SeedSequence-spawned per purpose
  oql_trace:                 # eq. 12, bonus vs visits, eqs. 9-11 identity: instrumented OQL runs
    steps: 5000              # [ours] OQL steps per env and schedule ("a few thousand"): ~1.5 s each
    snapshot_every: 500      # [ours] full-table snapshots (U of eq. 7 per cell, identity) every k steps
    orders: [2, 3, 4]        # [paper] eq. 12 holds for every n; we check n = 2, 3, 4
    include_config_schedule: true  # [ours] also run tabular.hyper's alpha = alpha_init n^-exp; with
                             #        alpha_init = 1 the first visit sets every member to the shared
                             #        target (M_n -> 0), so eq. 12 is only trivially testable there
    extra_schedules:         # [ours] alpha < 1 from the first visit, so the moments stay informative
      - {name: half, alpha_init: 0.5, alpha_exponent: 0.3}    # the config's decay, halved
      - {name: const0.1, alpha_init: 0.1, alpha_exponent: 0.0}  # constant alpha
    spread_floor: 1.0e-6     # [ours] skip an update whose member std before it is <= this times the
                             #        cell's magnitude (the moments are then float64 rounding)
    standardized_floor: 1.0e-3  # [ours] skip |M_n| <= this * M_2^(n/2) (odd moments ~0 by symmetry)
    rel_tol: 1.0e-8          # [ours] pass mark of eq. 12 / the product law (errors in units of the
                             #        predicted spread^n): measured ~1e-9, rounding-limited
  bonus_taylor:              # eq. 8 on random ensembles V'_m ~ N(0, value_std), M = tabular.hyper.n_members
    gammas: [0.5, 0.9, 0.99] # [ours] several gammas separate the missing 1/2 from the missing gamma
    etas: {min: 1.0e-4, max: 100.0, num: 61}   # [ours] log grid of eta, up to saturation (max - mean)
    eta_fit_max: 1.0e-2      # [ours] fit U/(gamma^2 M_2) = c1 eta + c2 eta^2 on eta <= this
    n_ensembles: 200         # [ours] random ensembles per gamma
    value_std: 2.0           # [paper] the N(0, 2) initialisation scale of the Q-tables
  obe_operator:              # optimistic value iteration on the known tabular models
    extra_etas: [0.1, 1000.0]  # [ours] besides tabular.hyper.eta: near the mean and near the max
    families: [independent, perturbation, shift, member_shift]  # [ours] kinds of random pairs (Q, Q')
    n_pairs: 100             # [ours] random pairs per (env, eta, family)
    value_std: 2.0           # [ours] scale of the random ensembles (times 10^U(-1, 1) per pair)
    perturbation_std: 1.0e-3 # [ours] relative size of the `perturbation` family's Q' - Q
    tol: 1.0e-10             # [ours] (O)VI stops when the sup-norm successive difference <= tol
    max_iter: 20000          # [ours] safety cap (gamma = 0.99 needs ~2,300 iterations)
    n_random_inits: 2        # [ours] initial ensembles per (env, eta), identical and random each
    identity_tol: 1.0e-10    # [ours] pass mark of the exact identities (Q~ + Q_E = Q; BE with
                             #        identical members): measured ~1e-14

# Deep half (Sec. III): DQN, BDQN, ODQN on Taxi and Acrobot. A job's hyper dict is
# common + envs[env] + algos[algo] + (hidden, bootstrap) from the grid or the pin, + n_steps
# of its phase. Every key is checked strictly by obe.train_deep.validate_hyper.
deep:
  common:
    n_members: 10          # [authors] n_approximators 10 (M; for ODQN: Q_E + 9 unbiased members)
    mask_prob: 0.6666666666666666  # [authors] p_mask 2/3 when bootstrapping (dqn/dqn.py default;
                           #        their gym runs used p_mask 1 = no bootstrap: the grid's "off")
    batch_size: 100        # [authors] batch_size 100
    initial_replay: 100    # [authors] initial_replay_size 100, filled with uniform-random actions
                           #        (their BootPolicy with epsilon 1 during the fill)
    replay_capacity: 5000  # [authors] max_replay_size 5000
    target_update: 100     # [authors] target_update_frequency 100 (= C of Algorithm 1: eta is
                           #        updated at every target update, Sec. II.B.c)
    lr: 1.0e-4             # [authors] Adam, learning_rate 1e-4
    adam_eps: 1.0e-8       # [authors] tf.train.AdamOptimizer default epsilon (betas 0.9, 0.999)
    gamma: 0.99            # [authors] Gym(name, horizon, .99); Taxi: generate_taxi gamma .99
    eval_every: 1000       # [authors] evaluation_frequency 1000 steps (plus one at step 0)
    eps_start: 1.0         # [ours] DQN only: linear epsilon 1 -> 0.05 over the first 10% of the
    eps_end: 0.05          #        budget (the stable-baselines3 DQN default schedule); the paper
    eps_decay_fraction: 0.1  #      gives none and the lab's ensemble runs act greedily
    chi: 0.25              # [paper] "for ODQN, we use chi = 0.25"
    iota_max: 1.0          # [paper] "iota_max = 1"
    eta_init: 1.0          # [ours] paper silent; eq. 15 adapts eta by x2 or /10.5 every C steps,
                           #        so the start value is forgotten within a few target periods
    eta_min: 1.0e-6        # [ours] clip of eta: keeps eta*gamma*Q representable in float32;
    eta_max: 1.0e+6        #        at 1e-6 the bonus is ~0, at 1e6 the log-mean-exp is the max
    qe_init_scale: 0.01    # [paper] Q_E's output layer "initialized to small values"; [ours] 0.01 x
                           #        the Glorot draw (bias 0), so Q_E ~ 0 but still has a gradient
  envs:
    taxi:
      # model: the tabular Taxi, built from tabular.envs.taxi.model (obe.config.deep_model)
      conv_channels: 8     # [ours] the paper: "a shared convolutional layer with multiple heads as
      conv_stride: 2       #        in [25]": one 3x3 conv (8 filters, stride 2, pad 1) on the
                           #        4x6x7 state image -> 3x4x8 = 96 features, then per head
                           #        Linear(96, hidden) + ReLU + Linear(hidden, 4). Sized for CPU
                           #        cost: the heads' first layer is >80% of the compute
      conv_engine: fused   # [ours] how the conv heads' training gradient is computed (issue 22):
                           #        fused = obe/algorithms/deep/conv_fused.py (the distinct states of
                           #        a batch, a hand-written backward; same loss, targets and masks,
                           #        float32 rounding differs), ~2x the autograd path over a whole
                           #        50k block (docs/deep_speed.md); every committed conv table is
                           #        made with it. autograd = the earlier path (kept out of the run
                           #        spec, so the tables made with it keep their specs' bytes)
      flush_denormals: true  # [ours] flush-to-zero + denormals-are-zero on the job's thread for the
                           #        whole run (issue 22, item 3; torch.set_flush_denormal): Adam's
                           #        moments of parameters whose gradient is 0 decay into the
                           #        subnormal range and stay there, and every later Adam pass pays
                           #        for them. It changes results wherever a value would be
                           #        subnormal, so it is a run-spec key (out of the spec at false).
                           #        Adopted from the late window of a 50k block: fused 17.7, fused +
                           #        FTZ 8.4 CPU-s per 1000 steps (docs/deep_speed.md)
    acrobot:
      eval_episodes: 10    # [ours] vote-greedy evaluation episodes per seed at each evaluation,
                           #        run to termination or the limit (the lab code ran 1000 greedy
                           #        steps, i.e. 2-10 partly truncated episodes)
      max_episode_steps: 500  # [gym] Acrobot-v1 time limit (the lab code: horizon 500)
  algos:
    dqn: {n_members: 1}    # DQN is the one-member case
    bdqn: {}
    odqn: {}
  # Cost note [ours], measured on the 2-core development VM (1 thread per job) with
  # `python benchmarks/deep_throughput.py --steps 1000 [--hidden 64]` (100-seed block, whole
  # loop incl. two evaluations): seconds per 1000 environment steps, hidden 32 / 64
  #   acrobot: dqn 3.2/4.2    bdqn 11.2/17.9    odqn 13.5/21.7
  #   taxi:    dqn 11.5/14.0  bdqn 45/79        odqn 49/89
  # (stable-baselines3 DQN on Acrobot-v1 in the same run: ~610 steps/s, i.e. 1.6 s per 1000).
  # Measured at the 50k budget below (`cpu_time` of the jobs' benchmark files, data/benchmarks/,
  # the committed runs, made by parts on AMD EPYC and Intel Xeon machines; `python
  # benchmarks/deep_cost.py`): grid 45 jobs 27,987 CPU-s (Taxi 21,909, Acrobot 6,078); finals
  # 21 jobs 38,678 CPU-s (a 20-seed Taxi conv 256 ensemble block 2,413-2,746 on a
  # znver3); the whole deep half 66,670 CPU-s (README, Speed; deviation 15). Before the
  # grid was finished (33 points, conv 128 picked; the autograd engine) it was 43,116; at the
  # earlier 10k budget 40 min wall.
  grid:                    # [paper] "a small grid search over the number of neurons of the network,
                           #        and whether to use bootstrapping or not ... maximizing the mean
                           #        return averaged over the whole learning curve, using 20 seeds"
    seeds: {first: 1000, count: 20}  # [ours] disjoint from the final seeds
    n_steps: 50000         # [authors] max_steps 50,000 (their lab code; the paper gives no step
                           #        count). The artifact's earlier 10k budget (20%) left every deep
                           #        agent at ~0 on Taxi (deviation 15)
    algorithms: [bdqn, dqn]  # [paper] ODQN uses BDQN's best setting
    network:               # [ours] the representation is a grid dimension (issue 13): the paper's
      taxi: [conv, onehot] #   conv heads fit the tabular Q* in 1 of 6 supervised fits at 16-64
                           #   units (2 of 2 at 128), one-hot heads in 6 of 6
                           #   (benchmarks/deep_taxi_diagnosis.py); onehot =
                           #   M heads Linear(264, hidden) + ReLU + Linear(hidden, 4) on the
                           #   one-hot state, no shared layer [authors' lab code: one-hot Taxi
                           #   input]. Listed first wins a tie (the paper's network). The grid
                           #   picks conv for the ensembles and onehot for DQN (deviation 16)
      acrobot: [mlp]       # [paper] one-hidden-layer MLP members
    hidden:
      taxi: [16, 32, 64]   # [ours] head hidden units
      acrobot: [16, 32, 64]  # [ours] hidden units of each member's single hidden layer
    extend:                # [issue 13, issue 23 item 4] where the grid picks its largest width for an
                           #   (algo, network), the next width for that (algo, network) only, with
                           #   the grid's bootstrap values: {env: [{algo, network, hidden}]}; the
                           #   rule is applied again to the extended grid until the pick is interior
                           #   or the width reaches 512 (8x the base grid's widest; a 20-seed conv
                           #   512 Taxi point costs ~3,430 CPU-s, twice 256's). The scores (mean
                           #   return over the curve, 20 seeds) are the committed grid's
                           #   (figures/table_grid_search.md); deviation 24
      taxi:
        - {algo: bdqn, network: conv, hidden: 128}    # round 1: conv h64 no-boot 0.134, best of
                                                      #   12 (128 no-boot 0.269, boot 0.204)
        - {algo: dqn, network: onehot, hidden: 128}   # round 1: onehot h64 2.862, best of 6
                                                      #   (128: 3.808)
        - {algo: bdqn, network: conv, hidden: 256}    # round 2: 128 no-boot picked (256 no-boot
                                                      #   1.153 [0.014, 2.291], boot 0.554)
        - {algo: dqn, network: onehot, hidden: 256}   # round 2: 128 picked (256: 5.231)
        - {algo: bdqn, network: conv, hidden: 512}    # round 3: 256 no-boot picked; 512 boot 1.087,
                                                      #   no-boot 1.083, under 1.153: the pick is
                                                      #   interior at 256 (CIs overlapping)
        - {algo: dqn, network: onehot, hidden: 512}   # round 3: 256 picked; 512 3.742 under 5.231:
                                                      #   interior at 256
      acrobot:
        - {algo: bdqn, network: mlp, hidden: 128}     # round 1: h64 boot -213.8, best of 6 (128
                                                      #   boot -211.1)
        - {algo: dqn, network: mlp, hidden: 128}      # round 1: h64 -242.5, best of 3 (128: -211.6)
        - {algo: bdqn, network: mlp, hidden: 256}     # round 2: 128 boot picked (256 boot -207.6)
        - {algo: dqn, network: mlp, hidden: 256}      # round 2: 128 picked (256: -163.3)
        - {algo: bdqn, network: mlp, hidden: 512}     # round 3: 256 boot picked; 512 no-boot -185.1
                                                      #   [-212.8, -157.4]: picked at the last width
        - {algo: dqn, network: mlp, hidden: 512}      # round 3: 256 picked; 512 -158.0 [-170.3,
                                                      #   -145.8]: picked at the last width
    bootstrap: [true, false]  # [paper] bootstrapping on / off (dqn: off only)
    score: mean_eval_return  # [paper] mean of eval_return over the whole learning curve
    stability: {reps: 2000, seed: 0}  # [ours] the grid table's "picked in" column: the selection
                           #   rule on this many bootstrap resamples of the grid seeds (one draw
                           #   for every point, as they share their seeds; seeded, so the table is
                           #   reproducible). The paper picks by point estimate and says nothing of
                           #   how stable the pick is (issue 23)
  final:
    seeds: {first: 0, count: 100}  # [paper] "100 seeds BDQN and ODQN"
    block_size:            # [ours] seeds per final job, per env; results do not depend on it (a
                           #   seed's bits are the same alone or in any block: tests/algorithms/
                           #   test_conv_fused.py, test_deep.py); only the number of jobs changes
      taxi: 20             #   Taxi: 5 jobs of 20 per algorithm, so that one job fits a session on
                           #   the slowest machine seen: a 20-seed conv 256 ODQN job took 86 min
                           #   wall on an AMD EPYC (znver1), 37-50 min on a znver3; a 50-seed block
                           #   ~3.5 h there. The cost barely changes: ODQN conv 256 fused, 1.39
                           #   against 1.36 CPU-s per 1000 steps per seed at 20 and 50 seeds
                           #   (`python benchmarks/deep_throughput.py --envs taxi --algos odqn
                           #   --networks conv --hidden 256 --seeds 20 --steps 1000`, then
                           #   --seeds 50; znver3)
      acrobot: 50          #   Acrobot: 2 blocks per run keep both cores busy to the end
    n_steps: 50000         # [authors] as the grid, so the selection criterion sees the same curves
    use_grid: true         # [ours] true: hidden/bootstrap come from the grid's result file;
                           #        false: the pin below is used and the grid is skipped
    pin:
      taxi: {network: conv, hidden: 32, bootstrap: true}
      acrobot: {network: mlp, hidden: 32, bootstrap: true}
  device: cpu              # [ours] "cuda" to time the same runs on a GPU
  checkpoint_every: 5000   # [ours] steps between a deep job's checkpoints (issue 22; results/, next
                           #        to the job's table, removed when it is written): ~9 min of the
                           #        slowest job (Taxi conv 128, 50 seeds, ~0.11 s/step on the 2-core VM),
                           #        a multiple of eval_every; 0 = none. Not in the run spec (results do
                           #        not depend on it: a resumed run is byte-identical)

# ODQN at every BDQN grid point (issue 34, item 1): the deep verdicts as a function of the width,
# bootstrapping and network instead of at one pick. Each point is one job of all grid seeds
# (deep.grid.seeds) at the grid's budget (deep.grid.n_steps), with the grid point's spec but the
# algorithm: ODQN's own settings (chi, iota_max, eta as in the finals, deep.common), the point's
# (network, hidden, bootstrap). Its comparison is BDQN's grid run at the same point: the same
# seeds, so the seeds' environment and replay streams start alike (paired by seed, see
# figures/table_deep_width.md). Runs under results/width/, published under data/width/.
deep_width:
  envs: [taxi, acrobot]    # [ours] both deep envs of the paper (issue 34: the two verdicts)
  algo: odqn               # [paper] the paper's method
  against: bdqn            # [paper] Sec. III-b: ODQN "using the best hyper-parameter setup found
                           #        for BDQN"; here at every point BDQN's grid trained, not only
                           #        its pick, so that a verdict cannot hang on the pick
  margin:                  # [ours] the equivalence margin on the curve mean (TOST, issue 35 item 1):
    taxi: 0.75             #   5% of the env's range of episode returns: Taxi 0..15 (the maximum
    acrobot: 25.0          #   reward), Acrobot -500..0 (-1 a step, 500-step limit). Chosen after
                           #   the grid's BDQN scores were seen (figures/table_grid_search.md),
                           #   before any ODQN width run; the table gives each point's smallest
                           #   margin that shows equivalence, so a reader can apply their own.
                           #   The same margins decide the deep finals' paired differences
                           #   (figures/table_deep_pairs.md: the Acrobot claim's "nearly
                           #   identical"), seen there after the finals were (issue 35)

# Is each deep algorithm's run at its final spec one distribution over its seed groups (issue 34
# item 2: ODQN on Taxi saw 15 in 7 of its 20 grid seeds and in 9 of its 100 final seeds)? Rule
# table_deep_homogeneity (obe.analysis.homogeneity): the groups are the final blocks and every
# grid point, reading and width point at that spec on the grid seeds; a run of seeds a group
# holds is a rerun (compared bit for bit), not another sample.
deep_homogeneity:
  resamples: 100000        # [ours] permutations per test: a Monte Carlo p of 0.01 has a standard
                           #   error of 0.0003 (sqrt(p (1 - p) / resamples))
  seed: 0                  # [ours] the permutations' seed (the p values are deterministic)
  alpha: 0.05              # [ours] family-wise level: Holm over every test of the table (one
                           #   family: the homogeneity tests of all deep envs and algorithms;
                           #   the Taxi ODQN counts were seen before this test was defined,
                           #   which is why the whole family is corrected, not the one test)

# Issue 34 item 2(b): final blocks retrained on the machine the DAG runs on. Rule
# train_deep_rerun trains each with the final job's own spec and seeds (deep_final_spec: nothing
# here enters it) into results/reruns/deep/<env>/<algo>/block<b>.csv.gz; the homogeneity table
# then compares it with the committed block seed by seed, bit for bit, and counts what it saw.
deep_reruns:
  - env: taxi              # [ours] ODQN's final block 1, seeds 20-39: the block that saw the
    algo: odqn             #   reward 15 in 0 of 20 seeds (issue 34's example), made on an AMD
    block: 1               #   EPYC znver3 host (data/machines.json); rerun on whatever machine
                           #   runs the DAG (its run_info.json and machines.json say which)
    reason: "the final block with 0 of 20 seeds at the reward 15, rerun on another CPU: does the machine change the bits, the counts, or neither?"

# Deep readings on Taxi (issue 23, item 3): each reading is ODQN or BDQN on deep Taxi at the grid's
# seeds (deep.grid.seeds) and budget (deep.grid.n_steps), one job of all 20 seeds, on top of the
# grid's chosen setting (network, hidden, bootstrap) for BDQN, which ODQN takes as the finals do
# (results/grid/taxi_choice.json), with its `hyper` overrides of the deep settings (every key checked
# by obe.training.deep.validate_hyper; the options head_draw, qe_terminal and qe_torso of
# obe.algorithms.deep.hyper.OPTIONAL). `common` is applied to every reading whose own `common` is
# true (where it changes nothing, e.g. conv_engine: fused, it may only make the runs cheaper).
# Overrides are taken against the settings' defaults (obe.workflow.specs.SPEC_DEFAULTS), not against
# deep.envs, so a `common` equal to the grid's settings still counts as one.
# A reading of a grid algorithm (bdqn) whose overrides come out empty trains nothing: it is the
# grid's own run at the chosen point (bdqn_baseline, the baseline every reading is compared to).
# Fields: source/reason as the tags above (shown in the report's deep-readings section); algo;
# common: whether `common` applies; hyper: the reading's overrides.
# control: the reading this one differs from by its own overrides only (same seeds, same
# `common`), so that the difference against it is what the change itself does: the ODQN
# readings against odqn_baseline, the BDQN ones and odqn_baseline (the paper's claim on one
# machine) against bdqn_baseline_common, that one against bdqn_baseline (the machine).
deep_readings:
  selected: all            # [ours] the readings to run: `all` or a list of names (all nine are
                           #        trained and published, issue 23, by parts)
  other_envs:              # issue 34 item 3: the readings also run on another deep env, at its
    acrobot:               #   grid pick (results/grid/acrobot_choice.json) and the grid seeds;
      - bdqn_baseline      #   [paper] the grid's own BDQN run at the pick (trains nothing)
      - bdqn_head_per_step #   [authors] the one lever that moved Taxi (the lab's BootPolicy)
      - odqn_baseline      #   [paper] ODQN at BDQN's pick, as the finals: the control of
                           #   odqn_head_per_step (its spec is the width point's at the pick,
                           #   so the homogeneity table shows it as a rerun of that run)
      - odqn_head_per_step #   [ours] ODQN with the same change (against bdqn_head_per_step: the
                           #   paper's claim under the change). No bdqn_baseline_common: Acrobot's
                           #   grid pick ran on an AMD EPYC with numba's skylake-avx512 target,
                           #   as these readings (data/machines.json). `common` is Taxi's (its conv engine and
                           #   flush-to-zero, which its grid runs on) and is not applied here:
                           #   on Acrobot a reading differs from the grid's run by its own
                           #   `hyper` only
  common:                  # [ours] hyper applied to every reading with common: true: the fast
    conv_engine: fused     #        conv engine and flush-to-zero of issue 22 (docs/deep_speed.md;
    flush_denormals: true  #        ~2x cheaper). Since the grid itself runs on them (deep.envs.taxi),
                           #        they change no spec; they stay here so that bdqn_baseline_common
                           #        keeps an override and so its own table: the grid's point
                           #        retrained on the readings' machine
  readings:
    bdqn_baseline:         # the grid's chosen BDQN point itself (trains nothing)
      source: paper
      reason: "BDQN at the grid's choice, the grid's own run (Sec. III-b: the grid seeds, the whole-curve score)"
      algo: bdqn
      common: false
      hyper: {}
    bdqn_baseline_common:  # [ours] the baseline's spec retrained on the machine of the readings (the
                           #   grid's point was made on another CPU, whose float32 sums round
                           #   differently: the machine spread every reading is judged against)
      source: ours
      reason: "bdqn_baseline's spec retrained on the readings' machine (another CPU rounds the float32 sums differently: the machine spread)"
      algo: bdqn
      common: true
      hyper: {}
      control: bdqn_baseline
    odqn_baseline:         # [paper] ODQN at BDQN's choice (as the finals), on the grid seeds
      source: paper
      reason: "ODQN at BDQN's grid choice (Sec. III-b: 'using the best hyper-parameter setup found for BDQN')"
      algo: odqn
      common: true
      hyper: {}
      control: bdqn_baseline_common
    bdqn_head_per_step:    # [authors] the lab code's BootPolicy draws the head at every step
      source: authors
      reason: "BDQN draws its behaviour head at every step (the lab's BootPolicy; Algorithm 1 and [25]: per episode)"
      algo: bdqn
      common: true
      hyper: {head_draw: step}
      control: bdqn_baseline_common
    odqn_head_per_step:    # [ours] our reading of moving Algorithm 1's per-episode draws of i and psi to every step
      source: ours
      reason: "ODQN draws its head i ~ U{2..M} and psi ~ Bernoulli(chi) at every step (Algorithm 1 draws both per episode)"
      algo: odqn
      common: true
      hyper: {head_draw: step}
      control: odqn_baseline
    odqn_qe_continuing:    # [ours] the non-episodic exploration value of intrinsic-reward methods (tabular qe_continuing)
      source: ours
      reason: "entering the absorbing goal, Q_E's target is eq. 13 at the next episode's start state (the unbiased members' stays r)"
      algo: odqn
      common: true
      hyper: {qe_terminal: continuing}
      control: odqn_baseline
    odqn_qe_own_torso:     # [ours] docs/deep_taxi_diagnosis.md: Q_E gives 84-90% of the shared torso's gradient
      source: ours
      reason: "Q_E on a conv layer of its own (same init rule), so its gradient no longer reaches the unbiased heads' shared torso"
      algo: odqn
      common: true
      hyper: {qe_torso: own}
      control: odqn_baseline
    odqn_chi_0.5:          # [ours] twice the paper's share of optimistic episodes
      source: ours
      reason: "chi = 0.5 (the paper: 0.25): half the episodes optimistic"
      algo: odqn
      common: true
      hyper: {chi: 0.5}
      control: odqn_baseline
    odqn_chi_1:            # [ours] every episode optimistic, as OQL's policy in the tabular case
      source: ours
      reason: "chi = 1: every episode optimistic (OQL's policy, Sec. II-B)"
      algo: odqn
      common: true
      hyper: {chi: 1.0}
      control: odqn_baseline

# Beyond the paper (issue 12): time to the far reward of the N-Chain against its length N, the
# deep-exploration test of Osband et al. (2016), the paper's ref. [25]: polynomial growth for
# deep exploration, exponential for dithering. Every job is a main chain job with another
# n_states (obe.config.scaling_spec): the seeds and blocks are tabular.seeds / tabular.block_size,
# the algorithms tabular.algorithms, the hyper-parameters tabular.hyper, OIQL's constant and
# gamma tabular.envs.chain (not repeated here, so they cannot drift apart); the horizon is the
# chain's default N + 9 [Osband et al. 2016]. A job whose spec equals the main chain job's (N = 50
# with the budget below) reads the main run instead of training again.
scaling:
  lengths: [10, 20, 30, 40, 50, 60, 80, 100, 150, 200, 300, 400]  # [ours] issue 12: 10-100, 10x
                           #        around the paper's 50; issue 24: past 100, where the fits put
                           #        OQL's crossover with QL, up to 400. One job (64 seeds, 1 thread;
                           #        CPU-s, data/benchmarks/train_scaling, on the loaded shared
                           #        2-core machine): N = 300: QL 88, OIQL 83, BQL 192, OQL 126;
                           #        N = 400: QL 126, OIQL 121, BQL 324, OQL 181
  algorithms: [ql, oiql, bql, oql]  # [paper] the four of Fig. 3's tabular panels; listed here, not
                           #        taken from tabular/algorithms, so that an algorithm added to the
                           #        tabular figures does not spread into (and retrain) these runs
  budget:                  # [ours] steps(N) = max(floor, per_n2 * N^2), rounded up to a multiple of
                           #        the evaluation period: 200k for N <= 50, then 288k, 512k, 800k,
                           #        1.8M, 3.2M, 7.2M, 12.8M
    floor: 200000          # [ours] the main chain budget, so N = 50 is exactly the main run (reused)
    per_n2: 80             # [ours] 80 * 50^2 = 200k: grows as N^2 past 50, the growth a deep explorer
                           #        keeps up with; measured (figures/table_chain_scaling.md): the
                           #        fastest median (OIQL) is 37 steps at N = 10, 35k at N = 100 and
                           #        0.31M at N = 200, >= 10x inside the budget; QL's and OQL's
                           #        medians are inside it too (N = 200: 1.95M, 1.78M of 3.2M) but
                           #        near it (22% and 38% of their seeds censored at N = 200); slower
                           #        growth is right-censored, which the Kaplan-Meier estimate handles.
                           #        At N = 300 and 400 no median is reached in 7.2M and 12.8M steps
                           #        (N = 300: QL 12%, OQL 2%, OIQL and BQL 0% of the seeds; N = 400:
                           #        none): the discount, not the budget, for OIQL at least (the
                           #        gamma_check below: with gamma = 1 - 1/N, 100% of OIQL's seeds reach
                           #        s_N at both, medians 1.0M and 2.4M, 14% and 18% of the budget)
  eval_every: 4000         # [ours] as tabular.envs.chain.eval_every (needed for the N = 50 reuse)
  max_evals: 200           # [ours] period(N) = the smallest multiple of eval_every with at most 200
                           #        evaluations per run: 4000 up to N = 100 (those runs unchanged),
                           #        12k, 16k, 36k at N = 150, 200, 300 (64k at 400); the exact
                           #        evaluation costs ~N^2 a call, so a fixed 4000 would make a run
                           #        cost ~N^4 (3,200 evaluations at N = 400, ~2x the training); the
                           #        steps to the far reward are counted every step and the final
                           #        return is at the budget
  fit_min_lengths: 3       # [ours] fewest lengths with a reached median for a growth fit (the slope's
                           #        t-interval needs n - 2 >= 1 degrees of freedom)
  gamma_check:             # [ours] issue 24: is the discount why no median is reached at N >= 300?
                           #        OIQL's optimism (an untried action is worth 1) seen d states away
                           #        is worth gamma^d at s_1, where staying pays 0.001 / (1 - gamma)
                           #        (0.1 at 0.99), so its frontier stalls at d* = ln(1000 (1 - gamma)) /
                           #        -ln(gamma) = 229 states at gamma = 0.99. The same runs (seeds,
                           #        budget, period) with another gamma test it; measured
                           #        (figures/table_chain_scaling_gamma.md): with 1 - 1/N, OIQL reaches
                           #        s_N on 100% of the seeds at N = 300 and at 400 (medians 1.0M and
                           #        2.4M; at 400 its final return stays the near reward's 0.409), QL
                           #        12% -> 6% and 0% -> 0%, OQL 2% -> 9% and 0% -> 2%: the discount
                           #        stalls OIQL, not QL or OQL. Cost: 700 CPU-s for the six jobs (QL
                           #        70 + 150, OIQL 69 + 121, OQL 108 + 181)
    lengths: [300, 400]    # [ours] the lengths where no median is reached at gamma = 0.99
    discount_c: 1.0        # [ours] gamma(N) = 1 - c / N; c = 1 (1 - gamma = 1/N) about maximizes
                           #        d* / N (c = e N / 1000 to first order): d* = 361 at N = 300 (past the
                           #        chain: OIQL predicted to reach s_N), 366 at N = 400 (short of it;
                           #        no gamma gives d* > 1000 / e = 368, so OIQL predicted to fail at
                           #        400 with any gamma: it did not fail, the bound, which assumes
                           #        converged values, is not tight there); 1 - 1/(10 N) would make
                           #        staying worth 0.01 N >= 3, more than any optimism of 1
    algorithms: [ql, oiql, oql]   # [ours] only OIQL's prediction is sharp (QL's and OQL's optimism is
                           #        a N(0, 2) draw or a bonus, not 1); BQL left out: its median is
                           #        not reached from N = 50 on, where d* = 229 is far past the chain,
                           #        so the discount cannot be what stops it, and its two jobs (~520
                           #        CPU-s, as its N = 300, 400 runs) would be 43% of the check's cost
                           #        (BQL at 400 was stopped at 52%: a 40-min job on the loaded machine)

# Beyond the paper (issue 36 item 5): OBE's bonus is implicit (no counts); how does OQL compare
# with the explicit count-based bonus it replaces when both get the same tuning? Two count-bonus
# learners (obe.catalog: mbieql, ucbq) and OQL's eta are each tuned on a small grid on seeds
# disjoint from the final seeds, picked by the deep grid's rule (the highest mean over the tuning
# seeds of each seed's mean evaluation return over the curve; ties to the smaller value), then run
# on the main seeds and budgets of the three tabular envs (tabular.seeds, tabular.envs) and in the
# chain-length scaling (scaling.lengths and budgets, with Chain's pick). OQL appears twice: at the
# paper's eta = 10 (the main runs, reused) and at its tuned eta. Report section "OBE against the
# explicit count bonus" (figures/table_count_bonus.md, fig_count_bonus, table_count_bonus_scaling).
count_bonus:
  algorithms: [mbieql, ucbq]  # [ours] MBIE-QL: Q-learning whose target adds beta / sqrt(n(s, a))
                           #        (Strehl and Littman 2008's MBIE-EB bonus, in a model-free
                           #        update, with the tabular learners' rate n^-0.3); UCB-Q: Dong,
                           #        Wang, Chen and Wang 2019 (ICLR 2020), "Q-learning with UCB
                           #        exploration is sample efficient for infinite-horizon MDP", the
                           #        published discounted variant of Jin et al. 2018's UCB-H: rate
                           #        (H + 1)/(H + k), bonus scale sqrt(H iota(k) / k), acting greedily
                           #        on Q-hat, the running minimum of its Q. Both act greedily
  against: oql             # [paper] the paper's method
  tune:
    seeds: {first: 1000, count: 20}  # [ours] disjoint from the final seeds 0..63; 20 as the deep grid
    grid:                  # [ours] factor-3 steps over three decades, then extended downward (0 and
                           #        one more step) after the first grid's picks fell on its lower
                           #        edge on the tuning seeds (MBIE-QL 0.001 on Chain and Frozen Lake,
                           #        UCB-Q 0.0001 on both, OQL's eta = 1 on Frozen Lake); a scale of 0
                           #        is the learner without its bonus (MBIE-QL: OIQL exactly)
      mbieql: {bonus_scale: [0.0, 0.0003, 0.001, 0.003, 0.01, 0.03, 0.1, 0.3, 1.0]}  # beta, the
                           #        reward's units (Chain's and Frozen Lake's max reward is 1)
      ucbq: {bonus_scale: [0.0, 0.00003, 0.0001, 0.0003, 0.001, 0.003, 0.01, 0.03, 0.1]}  # Dong
                           #        et al.'s c2 / (1 - gamma); sqrt(H iota(1)) ~ 30 at H = 100, so a
                           #        first visit's bonus is ~30x the scale
      oql: {eta: [0.3, 1.0, 3.0, 10.0, 30.0, 100.0]}  # [ours] the paper's eta = 10 among them
  init_value:              # [ours] the value of an unvisited pair: the optimistic constant the paper
    chain: 1.0             #        gives OIQL on each env (Sec. III-a), so MBIE-QL at beta = 0 is
    taxi: 15.0             #        OIQL and the bonus is the one difference. Both sources start at
    frozenlake: 1.0        #        V_max = r_max / (1 - gamma) (100, 1500, 100 here); at V_max the
                           #        greedy policies of both learners stayed at a return of ~0 on Taxi
                           #        and Frozen Lake within their budgets on the tuning seeds
                           #        (benchmarks/count_bonus_init.py), chosen after that check, which
                           #        ran on tuning seeds only (report: deviations)
  ucb_horizon: 100.0       # [ours] UCB-Q's H: Dong et al. set H = ln(1 / ((1 - gamma) eps1)) /
                           #        ln(1 / gamma) from a target accuracy eps1 and constants that an
                           #        experiment does not fix; 1 / (1 - gamma) = 100, the effective horizon
  ucb_delta: 0.1           # [ours] UCB-Q's confidence delta in iota(k); the scale absorbs the rest
  margin:                  # [ours] TOST margins on the curve mean (statistics as the deep pairs):
    chain: 0.6             #        5% of the optimal policy's return (value iteration on the model,
    taxi: 0.75             #        evaluated as the runs are): Chain 12, Taxi 15, Frozen Lake 0.86;
    frozenlake: 0.04       #        fixed before any count-bonus run was seen
  scaling: true            # [ours] also run the tuned learners at every scaling.lengths chain
