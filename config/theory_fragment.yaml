# obe-artifact: theory checks of Sec. II (issue 5). PROPOSED FRAGMENT: merge the `theory:` block
# into config/config.yaml (and config/smoke.yaml; the values are already small) and the block of
# config/theory_schema_fragment.yaml into config/schema.yaml `properties:` (+ `required:`).
# Read by workflow/rules/theory.smk through obe.theory.theory_spec; no defaults live in code.
# Hyper-parameters of OQL (M, eta, init, the config's alpha schedule) and the models are taken
# from tabular.hyper and tabular.envs, so the checks run the configuration of the experiments.
#   [paper] stated in Tosatto et al. (2019)   [ours] our choice, with the reason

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
