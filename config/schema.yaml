# JSON Schema (draft 2020-12) for config/config.yaml and config/smoke.yaml.
# Every object forbids unknown keys, so a misspelled key is an error naming it.
$schema: "https://json-schema.org/draft/2020-12/schema"
description: obe-artifact workflow configuration
type: object
additionalProperties: false
required: [output_root, figures_dir, report_dir, data_dir, source, tabular, sensitivity, stats, theory, deep,
           scaling, count_bonus, claims]
$defs:
  # the registered algorithms' names: filled from obe.catalog (TABULAR, DEEP) when the schema is
  # read (obe.workflow.config.with_registry), so registering one needs no edit here
  tabular_algo: {}
  deep_algo: {}
  seeds:
    type: object
    additionalProperties: false
    required: [first, count]
    properties:
      first: {type: integer, minimum: 0, maximum: 4294967295}  # numpy SeedSequence entropy: uint32
      count: {type: integer, minimum: 1, maximum: 100000}
  positive_int: {type: integer, minimum: 1, maximum: 1000000000}  # steps, periods, sizes: 1e9 x any factor here fits int64
  grid_extension:
    type: object
    additionalProperties: false
    required: [algo, network, hidden]
    properties:
      algo: {enum: [bdqn, dqn]}
      network: {enum: [conv, onehot, mlp]}
      hidden: {type: integer, minimum: 1, maximum: 8192}
  gamma: {type: number, minimum: 0, exclusiveMaximum: 1}
  deep_reading_hyper:       # a deep reading's overrides: any deep setting but the grid's (network,
    type: object            # hidden, bootstrap) and budget, and the readings' agent options
    additionalProperties: false
    properties:
      n_members: {$ref: "#/properties/deep/properties/common/properties/n_members"}
      mask_prob: {$ref: "#/properties/deep/properties/common/properties/mask_prob"}
      batch_size: {$ref: "#/properties/deep/properties/common/properties/batch_size"}
      initial_replay: {$ref: "#/properties/deep/properties/common/properties/initial_replay"}
      replay_capacity: {$ref: "#/properties/deep/properties/common/properties/replay_capacity"}
      target_update: {$ref: "#/properties/deep/properties/common/properties/target_update"}
      lr: {$ref: "#/properties/deep/properties/common/properties/lr"}
      adam_eps: {$ref: "#/properties/deep/properties/common/properties/adam_eps"}
      gamma: {$ref: "#/properties/deep/properties/common/properties/gamma"}
      eval_every: {$ref: "#/properties/deep/properties/common/properties/eval_every"}
      eps_start: {$ref: "#/properties/deep/properties/common/properties/eps_start"}
      eps_end: {$ref: "#/properties/deep/properties/common/properties/eps_end"}
      eps_decay_fraction: {$ref: "#/properties/deep/properties/common/properties/eps_decay_fraction"}
      chi: {$ref: "#/properties/deep/properties/common/properties/chi"}
      iota_max: {$ref: "#/properties/deep/properties/common/properties/iota_max"}
      eta_init: {$ref: "#/properties/deep/properties/common/properties/eta_init"}
      eta_min: {$ref: "#/properties/deep/properties/common/properties/eta_min"}
      eta_max: {$ref: "#/properties/deep/properties/common/properties/eta_max"}
      qe_init_scale: {$ref: "#/properties/deep/properties/common/properties/qe_init_scale"}
      conv_channels: {$ref: "#/properties/deep/properties/envs/properties/taxi/properties/conv_channels"}
      conv_stride: {$ref: "#/properties/deep/properties/envs/properties/taxi/properties/conv_stride"}
      conv_engine: {$ref: "#/properties/deep/properties/envs/properties/taxi/properties/conv_engine"}
      flush_denormals: {$ref: "#/properties/deep/properties/envs/properties/taxi/properties/flush_denormals"}
      head_draw: {enum: [episode, step]}
      qe_terminal: {enum: [absorbing, continuing]}
      qe_torso: {enum: [shared, own]}
  tabular_env_common: &env_common
    oiql_init: {type: number, minimum: -1.0e+6, maximum: 1.0e+6}
    steps: {$ref: "#/$defs/positive_int"}
    eval_every: {$ref: "#/$defs/positive_int"}
  toy_text_env:             # any other tabular env: a gymnasium toy-text env read from its
    type: object            # transition table P (obe.environments.tabular.toy_text; issue 36)
    additionalProperties: false
    required: [model, oiql_init, steps, eval_every]
    properties:
      <<: *env_common
      model:
        type: object
        additionalProperties: false
        required: [gym_id]
        properties:
          gym_id: {type: string, pattern: "^[A-Za-z0-9_./:-]+-v[0-9]+$"}  # e.g. CliffWalking-v1
          gamma: {$ref: "#/$defs/gamma"}
          horizon: {$ref: "#/$defs/positive_int"}  # needed where the env registers no time limit
properties:
  output_root: {type: string, minLength: 1}
  figures_dir: {type: string, minLength: 1}
  report_dir: {type: string, minLength: 1}
  data_dir: {type: string, minLength: 1}
  source: {enum: [train, published]}
  tabular:
    type: object
    additionalProperties: false
    required: [seeds, block_size, algorithms, hyper, envs]
    properties:
      seeds: {$ref: "#/$defs/seeds"}
      block_size: {$ref: "#/$defs/positive_int"}
      algorithms:
        type: array
        minItems: 1
        uniqueItems: true
        items: {$ref: "#/$defs/tabular_algo"}
      hyper:
        type: object
        additionalProperties: false
        required: [n_members, eta, init_mean, init_std, alpha_init, alpha_exponent,
                   epsilon_init, epsilon_exponent, bootstrap_prob, alpha_offset, alpha_counter,
                   head_draw, oql_policy, eval_policy]
        properties: &tabular_hyper
          n_members: {type: integer, minimum: 2, maximum: 1000}
          eta: {type: number, exclusiveMinimum: 0, maximum: 1.0e+6}
          init_mean: {type: number, minimum: -1.0e+6, maximum: 1.0e+6}
          init_std: {type: number, minimum: 0, maximum: 1.0e+6}
          alpha_init: {type: number, exclusiveMinimum: 0, maximum: 1}
          alpha_exponent: {type: number, minimum: 0, maximum: 10}
          epsilon_init: {type: number, minimum: 0, maximum: 1}
          epsilon_exponent: {type: number, minimum: 0, maximum: 10}
          bootstrap_prob: {type: number, exclusiveMinimum: 0, maximum: 1}
          alpha_offset: {type: number, minimum: 0, maximum: 1.0e+9}
          alpha_counter: {enum: [visit, member_update]}
          head_draw: {enum: [episode, step]}
          oql_policy: {enum: [head, mean]}
          eval_policy: {enum: [vote, mean]}
          qe_terminal: {enum: [absorbing, continuing]}
          qe_init: {type: number, minimum: -1.0e+6, maximum: 1.0e+6}
          bonus_scale: {type: number, minimum: 0, maximum: 1.0e+6}
          ucb_horizon: {type: number, exclusiveMinimum: 0, maximum: 1.0e+9}
          ucb_delta: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
      envs:
        type: object
        additionalProperties: {$ref: "#/$defs/toy_text_env"}  # any other name: a toy-text env
        minProperties: 1
        properties:
          chain:
            type: object
            additionalProperties: false
            required: [model, oiql_init, steps, eval_every]
            properties:
              <<: *env_common
              model:
                type: object
                additionalProperties: false
                properties:
                  n_states: {type: integer, minimum: 3, maximum: 100000}
                  gamma: {$ref: "#/$defs/gamma"}
                  horizon: {$ref: "#/$defs/positive_int"}
          taxi:
            type: object
            additionalProperties: false
            required: [model, oiql_init, steps, eval_every]
            properties:
              <<: *env_common
              model:
                type: object
                additionalProperties: false
                properties:
                  success_prob: {type: number, minimum: 0, maximum: 1}
                  gamma: {$ref: "#/$defs/gamma"}
                  horizon: {$ref: "#/$defs/positive_int"}
          frozenlake:
            type: object
            additionalProperties: false
            required: [model, oiql_init, steps, eval_every]
            properties:
              <<: *env_common
              model:
                type: object
                additionalProperties: false
                properties:
                  gamma: {$ref: "#/$defs/gamma"}
  sensitivity:
    type: object
    additionalProperties: false
    required: [selected, readings]
    properties:
      selected:
        oneOf:
          - {const: all}
          - {type: array, minItems: 1, uniqueItems: true, items: {type: string}}
      readings:
        type: object
        minProperties: 1
        propertyNames: {pattern: "^[A-Za-z0-9_.-]+$"}
        additionalProperties:
          type: object
          additionalProperties: false
          required: [source, reason, algorithms, hyper, steps_factor]
          properties:
            source: {enum: [paper, authors, gym, ours]}
            reason: {type: string, minLength: 1}
            algorithms:
              type: array
              minItems: 1
              uniqueItems: true
              items: {$ref: "#/$defs/tabular_algo"}
            hyper:
              type: object
              additionalProperties: false
              properties: *tabular_hyper
            steps_factor: {type: integer, minimum: 1, maximum: 100}
  deep_width:               # issue 34: ODQN at every BDQN grid point (obe.workflow.specs.width_points)
    type: object
    additionalProperties: false
    required: [envs, algo, against, margin]
    properties:
      envs: {type: array, uniqueItems: true, items: {enum: [taxi, acrobot]}}
      margin:
        type: object
        additionalProperties: false
        properties:
          taxi: {type: number, exclusiveMinimum: 0, maximum: 15}      # Taxi's returns: 0..15
          acrobot: {type: number, exclusiveMinimum: 0, maximum: 500}  # Acrobot's: -500..0
      algo: {$ref: "#/$defs/deep_algo"}
      against: {enum: [bdqn, dqn]}
  deep_homogeneity:         # issue 34 item 2: the seed groups' homogeneity tests
    type: object
    additionalProperties: false
    required: [resamples, seed, alpha]
    properties:
      resamples: {type: integer, minimum: 100, maximum: 10000000}
      seed: {type: integer, minimum: 0, maximum: 4294967295}  # numpy SeedSequence's 32-bit words
      alpha: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
  deep_reruns:              # issue 34 item 2(b): final blocks rerun on the machine at hand
    type: array             # (obe.workflow.dag.deep_reruns checks each is a final block)
    items:
      type: object
      additionalProperties: false
      required: [env, algo, block]
      properties:
        env: {enum: [taxi, acrobot]}
        algo: {$ref: "#/$defs/deep_algo"}
        block: {type: integer, minimum: 0, maximum: 100000}  # a final block's number
        reason: {type: string}
  deep_readings:            # issue 23: readings of the deep half on Taxi (every hyper key is
    type: object            # checked by obe.training.deep.validate_hyper, obe.workflow.config)
    additionalProperties: false
    required: [selected, common, readings]
    properties:
      selected:
        oneOf:
          - {const: all}
          - {type: array, uniqueItems: true, items: {type: string}}
      common: {$ref: "#/$defs/deep_reading_hyper"}
      other_envs:           # issue 34 item 3: readings also run on another deep env, at its grid
        type: object        # pick and grid seeds (Taxi's are `selected`)
        propertyNames: {enum: [acrobot]}
        additionalProperties: {type: array, uniqueItems: true, items: {type: string}}
      readings:
        type: object
        minProperties: 1
        propertyNames: {pattern: "^[A-Za-z0-9_.-]+$"}
        additionalProperties:
          type: object
          additionalProperties: false
          required: [source, reason, algo, common, hyper]
          properties:
            source: {enum: [paper, authors, gym, ours]}
            reason: {type: string, minLength: 1}
            algo: {$ref: "#/$defs/deep_algo"}
            common: {type: boolean}
            hyper: {$ref: "#/$defs/deep_reading_hyper"}
            control: {type: string, minLength: 1}
  stats:
    type: object
    additionalProperties: false
    required: [ci, bootstrap_resamples, bootstrap_seed]
    properties:
      ci: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
      bootstrap_resamples: {type: integer, minimum: 100, maximum: 10000000}
      bootstrap_seed: {type: integer, minimum: 0, maximum: 4294967295}
  theory:
    type: object
    additionalProperties: false
    required: [seed, oql_trace, bonus_taylor, obe_operator]
    properties:
      seed: {type: integer, minimum: 0, maximum: 4294967295}
      oql_trace:
        type: object
        additionalProperties: false
        required: [steps, snapshot_every, orders, include_config_schedule, extra_schedules,
                   spread_floor, standardized_floor, rel_tol]
        properties:
          steps: {$ref: "#/$defs/positive_int"}
          snapshot_every: {$ref: "#/$defs/positive_int"}
          orders:
            type: array
            minItems: 1
            uniqueItems: true
            items: {type: integer, minimum: 2, maximum: 16}  # float64 moments of order > 16 overflow
          include_config_schedule: {type: boolean}
          extra_schedules:
            type: array
            items:
              type: object
              additionalProperties: false
              required: [name, alpha_init, alpha_exponent]
              properties:
                name: {type: string, pattern: "^[A-Za-z0-9_.-]+$"}
                alpha_init: {type: number, exclusiveMinimum: 0, maximum: 1}
                alpha_exponent: {type: number, minimum: 0, maximum: 10}
          spread_floor: {type: number, exclusiveMinimum: 0, maximum: 0.1}  # above 0.1 most updates are skipped
          standardized_floor: {type: number, minimum: 0, maximum: 0.1}
          rel_tol: {type: number, exclusiveMinimum: 0, maximum: 1.0e-3}  # a looser pass mark makes eq. 12 vacuous
      bonus_taylor:
        type: object
        additionalProperties: false
        required: [gammas, etas, eta_fit_max, n_ensembles, value_std]
        properties:
          gammas:
            type: array
            minItems: 1
            items: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
          etas:
            type: object
            additionalProperties: false
            required: [min, max, num]
            properties:
              min: {type: number, exclusiveMinimum: 0, maximum: 1.0e+6}
              max: {type: number, exclusiveMinimum: 0, maximum: 1.0e+6}
              num: {type: integer, minimum: 3, maximum: 100000}
          eta_fit_max: {type: number, exclusiveMinimum: 0, maximum: 1}  # the Taylor fit is for small eta
          n_ensembles: {type: integer, minimum: 1, maximum: 10000000}
          value_std: {type: number, exclusiveMinimum: 0, maximum: 1.0e+6}
      obe_operator:
        type: object
        additionalProperties: false
        required: [extra_etas, families, n_pairs, value_std, perturbation_std, tol, max_iter,
                   n_random_inits, identity_tol]
        properties:
          extra_etas:
            type: array
            items: {type: number, exclusiveMinimum: 0, maximum: 1.0e+6}
          families:
            type: array
            minItems: 1
            uniqueItems: true
            items: {enum: [independent, perturbation, shift, member_shift]}
          n_pairs: {type: integer, minimum: 1, maximum: 1000000}
          value_std: {type: number, exclusiveMinimum: 0, maximum: 1.0e+6}
          perturbation_std: {type: number, exclusiveMinimum: 0, maximum: 1}
          tol: {type: number, exclusiveMinimum: 0, maximum: 1.0e-6}  # (O)VI stop: looser makes the fixed-point check vacuous
          max_iter: {type: integer, minimum: 1, maximum: 100000000}
          n_random_inits: {type: integer, minimum: 1, maximum: 10000}
          identity_tol: {type: number, exclusiveMinimum: 0, maximum: 1.0e-6}  # a looser pass mark makes the identities vacuous
  deep:
    type: object
    additionalProperties: false
    required: [common, envs, algos, grid, final, device]
    properties:
      common:
        type: object
        additionalProperties: false
        required: [n_members, mask_prob, batch_size, initial_replay, replay_capacity,
                   target_update, lr, adam_eps, gamma, eval_every, eps_start, eps_end,
                   eps_decay_fraction, chi, iota_max, eta_init, eta_min, eta_max, qe_init_scale]
        properties:
          n_members: {type: integer, minimum: 2, maximum: 1000}
          mask_prob: {type: number, exclusiveMinimum: 0, maximum: 1}
          batch_size: {$ref: "#/$defs/positive_int"}
          initial_replay: {$ref: "#/$defs/positive_int"}
          replay_capacity: {$ref: "#/$defs/positive_int"}
          target_update: {$ref: "#/$defs/positive_int"}
          lr: {type: number, exclusiveMinimum: 0, maximum: 1}
          adam_eps: {type: number, exclusiveMinimum: 0, maximum: 1}
          gamma: {$ref: "#/$defs/gamma"}
          eval_every: {$ref: "#/$defs/positive_int"}
          eps_start: {type: number, minimum: 0, maximum: 1}
          eps_end: {type: number, minimum: 0, maximum: 1}
          eps_decay_fraction: {type: number, exclusiveMinimum: 0, maximum: 1}
          chi: {type: number, minimum: 0, maximum: 1}
          iota_max: {type: number, exclusiveMinimum: 0, maximum: 1.0e+6}
          eta_init: {type: number, exclusiveMinimum: 0, maximum: 1.0e+9}
          eta_min: {type: number, exclusiveMinimum: 0, maximum: 1.0e+9}
          eta_max: {type: number, exclusiveMinimum: 0, maximum: 1.0e+9}
          qe_init_scale: {type: number, minimum: 0, maximum: 1.0e+3}
      envs:
        type: object
        additionalProperties: false
        minProperties: 1
        properties:
          taxi:
            type: object
            additionalProperties: false
            required: [conv_channels, conv_stride]
            properties:
              conv_channels: {$ref: "#/$defs/positive_int"}
              conv_stride: {enum: [1, 2]}
              conv_engine: {enum: [autograd, fused]}
              flush_denormals: {type: boolean}
          acrobot:
            type: object
            additionalProperties: false
            required: [eval_episodes, max_episode_steps]
            properties:
              eval_episodes: {$ref: "#/$defs/positive_int"}
              max_episode_steps: {$ref: "#/$defs/positive_int"}
      algos:
        type: object
        additionalProperties: false
        required: [dqn, bdqn, odqn]
        properties:
          dqn: {type: object, additionalProperties: false, properties: {n_members: {const: 1}}}
          bdqn: {type: object, additionalProperties: false, properties: {n_members: {type: integer, minimum: 2, maximum: 1000}}}
          odqn: {type: object, additionalProperties: false, properties: {n_members: {type: integer, minimum: 2, maximum: 1000}}}
      grid:
        type: object
        additionalProperties: false
        required: [seeds, n_steps, algorithms, network, hidden, extend, bootstrap, score,
                   stability]
        properties:
          seeds: {$ref: "#/$defs/seeds"}
          n_steps: {$ref: "#/$defs/positive_int"}
          algorithms:
            type: array
            minItems: 1
            uniqueItems: true
            items: {enum: [bdqn, dqn]}
          network:
            type: object
            additionalProperties: false
            properties:
              taxi: {type: array, minItems: 1, uniqueItems: true, items: {enum: [conv, onehot]}}
              acrobot: {type: array, minItems: 1, uniqueItems: true, items: {enum: [mlp]}}
          hidden:
            type: object
            additionalProperties: false
            properties:
              taxi: {type: array, minItems: 1, uniqueItems: true, items: {$ref: "#/$defs/positive_int"}}
              acrobot: {type: array, minItems: 1, uniqueItems: true, items: {$ref: "#/$defs/positive_int"}}
          extend:
            type: object
            additionalProperties: false
            properties:
              taxi: {type: array, uniqueItems: true, items: {$ref: "#/$defs/grid_extension"}}
              acrobot: {type: array, uniqueItems: true, items: {$ref: "#/$defs/grid_extension"}}
          bootstrap:
            type: array
            minItems: 1
            uniqueItems: true
            items: {type: boolean}
          score: {enum: [mean_eval_return]}
          stability:
            type: object
            additionalProperties: false
            required: [reps, seed]
            properties:
              reps: {$ref: "#/$defs/positive_int"}
              seed: {type: integer, minimum: 0, maximum: 4294967295}  # numpy seed: uint32
      final:
        type: object
        additionalProperties: false
        required: [seeds, block_size, n_steps, use_grid, pin]
        properties:
          seeds: {$ref: "#/$defs/seeds"}
          block_size:        # one size for every deep env, or one per deep env (checked in
                             # obe.workflow.config: every deep env, no other key)
            oneOf:
              - {$ref: "#/$defs/positive_int"}
              - {type: object, minProperties: 1, additionalProperties: {$ref: "#/$defs/positive_int"}}
          n_steps: {$ref: "#/$defs/positive_int"}
          use_grid: {type: boolean}
          pin:
            type: object
            additionalProperties: false
            properties:
              taxi:
                type: object
                additionalProperties: false
                required: [network, hidden, bootstrap]
                properties:
                  network: {enum: [conv, onehot]}
                  hidden: {$ref: "#/$defs/positive_int"}
                  bootstrap: {type: boolean}
              acrobot:
                type: object
                additionalProperties: false
                required: [network, hidden, bootstrap]
                properties:
                  network: {enum: [mlp]}
                  hidden: {$ref: "#/$defs/positive_int"}
                  bootstrap: {type: boolean}
      device: {type: string, minLength: 1}
      checkpoint_every: {type: integer, minimum: 0, maximum: 1000000000}
  scaling:
    type: object
    additionalProperties: false
    required: [lengths, algorithms, budget, eval_every, max_evals, fit_min_lengths]
    properties:
      lengths:
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: integer, minimum: 3, maximum: 100000}
      algorithms:           # issue 36: the section chooses its algorithms (each in tabular/algorithms)
        type: array
        minItems: 1
        uniqueItems: true
        items: {$ref: "#/$defs/tabular_algo"}
      budget:
        type: object
        additionalProperties: false
        required: [floor, per_n2]
        properties:
          floor: {$ref: "#/$defs/positive_int"}
          per_n2: {type: number, minimum: 0, maximum: 1.0e+4}
      eval_every: {$ref: "#/$defs/positive_int"}
      max_evals: {$ref: "#/$defs/positive_int"}
      max_n:
        type: object
        propertyNames: {$ref: "#/$defs/tabular_algo"}
        additionalProperties: {type: integer, minimum: 3, maximum: 100000}
      fit_min_lengths: {type: integer, minimum: 3, maximum: 1000}
      gamma_check:
        type: object
        additionalProperties: false
        required: [lengths, discount_c, algorithms]
        properties:
          lengths:
            type: array
            uniqueItems: true
            items: {type: integer, minimum: 3, maximum: 100000}
          discount_c: {type: number, exclusiveMinimum: 0, maximum: 1.0e+4}
          algorithms:
            type: array
            uniqueItems: true
            items: {$ref: "#/$defs/tabular_algo"}
  count_bonus:              # issue 36 item 5 (obe.workflow.count_bonus checks the cross-references)
    type: object
    additionalProperties: false
    required: [algorithms, against, tune, init_value, ucb_horizon, ucb_delta, margin, scaling]
    properties:
      algorithms:
        type: array
        minItems: 1
        uniqueItems: true
        items: {$ref: "#/$defs/tabular_algo"}
      against: {$ref: "#/$defs/tabular_algo"}
      tune:
        type: object
        additionalProperties: false
        required: [seeds, grid]
        properties:
          seeds: {$ref: "#/$defs/seeds"}
          grid:
            type: object
            propertyNames: {$ref: "#/$defs/tabular_algo"}
            additionalProperties:
              type: object
              minProperties: 1
              maxProperties: 1
              additionalProperties:
                type: array
                minItems: 1
                uniqueItems: true
                items: {type: number, minimum: 0, maximum: 1.0e+6}
      init_value:
        type: object
        additionalProperties: {type: number, minimum: -1.0e+6, maximum: 1.0e+6}
      ucb_horizon: {type: number, exclusiveMinimum: 0, maximum: 1.0e+9}
      ucb_delta: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
      margin:
        type: object
        additionalProperties: {type: number, exclusiveMinimum: 0, maximum: 1.0e+6}
      scaling: {type: boolean}
  claims:                   # issue 35: the tabular claims' thresholds
    type: object
    additionalProperties: false
    required: [near_optimal, escape_share]
    properties:
      near_optimal: {type: number, exclusiveMinimum: 0, maximum: 1}
      escape_share: {type: number, exclusiveMinimum: 0, maximum: 1}
