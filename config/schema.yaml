# JSON Schema (draft 2020-12) for config/config.yaml and config/smoke.yaml.
# Every object forbids unknown keys, so a misspelled key is an error naming it.
$schema: "https://json-schema.org/draft/2020-12/schema"
description: obe-artifact workflow configuration
type: object
additionalProperties: false
required: [output_root, figures_dir, report_dir, tabular, stats]
$defs:
  seeds:
    type: object
    additionalProperties: false
    required: [first, count]
    properties:
      first: {type: integer, minimum: 0}
      count: {type: integer, minimum: 1}
  positive_int: {type: integer, minimum: 1}
  gamma: {type: number, minimum: 0, exclusiveMaximum: 1}
  tabular_env_common: &env_common
    oiql_init: {type: number}
    steps: {$ref: "#/$defs/positive_int"}
    eval_every: {$ref: "#/$defs/positive_int"}
properties:
  output_root: {type: string, minLength: 1}
  figures_dir: {type: string, minLength: 1}
  report_dir: {type: string, minLength: 1}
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
        items: {enum: [ql, oiql, bql, oql]}
      hyper:
        type: object
        additionalProperties: false
        required: [n_members, eta, init_mean, init_std, alpha_init, alpha_exponent,
                   epsilon_init, epsilon_exponent, bootstrap_prob]
        properties:
          n_members: {type: integer, minimum: 2}
          eta: {type: number, exclusiveMinimum: 0}
          init_mean: {type: number}
          init_std: {type: number, minimum: 0}
          alpha_init: {type: number, exclusiveMinimum: 0, maximum: 1}
          alpha_exponent: {type: number, minimum: 0}
          epsilon_init: {type: number, minimum: 0, maximum: 1}
          epsilon_exponent: {type: number, minimum: 0}
          bootstrap_prob: {type: number, exclusiveMinimum: 0, maximum: 1}
      envs:
        type: object
        additionalProperties: false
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
                  n_states: {type: integer, minimum: 3}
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
  stats:
    type: object
    additionalProperties: false
    required: [ci, bootstrap_resamples, bootstrap_seed]
    properties:
      ci: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
      bootstrap_resamples: {type: integer, minimum: 100}
      bootstrap_seed: {type: integer, minimum: 0}
