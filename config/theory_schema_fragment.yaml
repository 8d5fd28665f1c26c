# PROPOSED FRAGMENT of config/schema.yaml for config/theory_fragment.yaml: add `theory` under the
# top-level `properties:` (and to `required:`). Same conventions: no unknown keys.
theory:
  type: object
  additionalProperties: false
  required: [seed, oql_trace, bonus_taylor, obe_operator]
  properties:
    seed: {type: integer, minimum: 0}
    oql_trace:
      type: object
      additionalProperties: false
      required: [steps, snapshot_every, orders, include_config_schedule, extra_schedules,
                 spread_floor, standardized_floor, rel_tol]
      properties:
        steps: {type: integer, minimum: 1}
        snapshot_every: {type: integer, minimum: 1}
        orders:
          type: array
          minItems: 1
          uniqueItems: true
          items: {type: integer, minimum: 2}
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
              alpha_exponent: {type: number, minimum: 0}
        spread_floor: {type: number, exclusiveMinimum: 0}
        standardized_floor: {type: number, minimum: 0}
        rel_tol: {type: number, exclusiveMinimum: 0}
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
            min: {type: number, exclusiveMinimum: 0}
            max: {type: number, exclusiveMinimum: 0}
            num: {type: integer, minimum: 3}
        eta_fit_max: {type: number, exclusiveMinimum: 0}
        n_ensembles: {type: integer, minimum: 1}
        value_std: {type: number, exclusiveMinimum: 0}
    obe_operator:
      type: object
      additionalProperties: false
      required: [extra_etas, families, n_pairs, value_std, perturbation_std, tol, max_iter,
                 n_random_inits, identity_tol]
      properties:
        extra_etas:
          type: array
          items: {type: number, exclusiveMinimum: 0}
        families:
          type: array
          minItems: 1
          uniqueItems: true
          items: {enum: [independent, perturbation, shift, member_shift]}
        n_pairs: {type: integer, minimum: 1}
        value_std: {type: number, exclusiveMinimum: 0}
        perturbation_std: {type: number, exclusiveMinimum: 0}
        tol: {type: number, exclusiveMinimum: 0}
        max_iter: {type: integer, minimum: 1}
        n_random_inits: {type: integer, minimum: 1}
        identity_tol: {type: number, exclusiveMinimum: 0}
