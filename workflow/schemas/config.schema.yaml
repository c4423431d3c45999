$schema: "https://json-schema.org/draft/2020-12/schema"
title: Margination workflow configuration (Kumar & Graham)
description: >
  Every key is checked; a misspelt or unknown key, a missing key or a value of
  the wrong type or out of range stops Snakemake before any job, and the
  message names the key (additionalProperties is false everywhere).
type: object
additionalProperties: false
required: [preset, confinement, species, tables, bie, shape, migrate, collide, hmc, master, systems, xf, suspension, figures, checks]

$defs:
  nsub: {type: integer, minimum: 1, maximum: 5, description: "icosphere level of the capsule mesh"}
  dt_factor: {type: number, exclusiveMinimum: 0, maximum: 2, description: "safety factor of the automatic dt = f·Ca·h_min"}
  scheme: {type: string, enum: [euler, rk2, rk3, rkc3, rkc4, rkc5], description: "time integrator (bie.schemes; rkc*: Runge-Kutta-Chebyshev, whose automatic dt is stretched by its stability interval)"}
  strain: {type: number, exclusiveMinimum: 0, maximum: 1.0e+9, description: "strain γ̇t to run (finite: inf is refused)"}
  threads: {type: integer, minimum: 1, maximum: 256}
  case: {type: string, enum: [A, B, C]}
  fraction: {type: number, minimum: 0, maximum: 1}
  species_entry:
    type: object
    additionalProperties: false
    required: [ca, label]
    properties:
      ca: {type: number, exclusiveMinimum: 0, maximum: 10, description: "capillary number μγ̇a/G"}
      label: {type: string, minLength: 1}
  migrate_run:
    tol: {type: number, exclusiveMinimum: 0, maximum: 1, description: "stop when two windows of v_m agree within this relative change"}
    window: {type: number, exclusiveMinimum: 0, maximum: 1000, description: "averaging window (strain)"}
    transient: {type: number, minimum: 0, maximum: 1000, description: "strain discarded before the first window"}
    max_strain: {type: number, exclusiveMinimum: 0, maximum: 10000, description: "strain limit of one migrate run"}
  migrate_override:
    type: object
    additionalProperties: false
    description: "settings that replace the migrate defaults for one height"
    properties:
      nsub: {$ref: "#/$defs/nsub"}
      dt_factor: {$ref: "#/$defs/dt_factor"}
      tol: {$ref: "#/$defs/migrate_run/tol"}
      window: {$ref: "#/$defs/migrate_run/window"}
      transient: {$ref: "#/$defs/migrate_run/transient"}
      max_strain: {$ref: "#/$defs/migrate_run/max_strain"}
  collide_run:
    x0: {type: number, exclusiveMinimum: 1.5, maximum: 100, description: "start half-separation in x (units of a)"}
    x_end: {type: number, exclusiveMinimum: 1.5, maximum: 100, description: "end half-separation in x"}
    far_gap: {type: [number, "null"], exclusiveMinimum: 0, maximum: 100, description: "gap above which partners interact through point forces (null: bie default)"}
  collide_override:
    type: object
    additionalProperties: false
    description: "settings that replace the collide defaults for one pair and offset"
    properties:
      nsub: {$ref: "#/$defs/nsub"}
      dt_factor: {$ref: "#/$defs/dt_factor"}
      x0: {$ref: "#/$defs/collide_run/x0"}
      x_end: {$ref: "#/$defs/collide_run/x_end"}
      far_gap: {$ref: "#/$defs/collide_run/far_gap"}
  system:
    type: object
    additionalProperties: false
    required: [n0, xi, phi_v, cases, parameters]
    properties:
      parameters:
        type: string
        enum: [paper, calibrated]
        description: "paper: the model uses n0 and xi below; calibrated: the n0 and xi fitted to this system's B runs (results/suspension/<system>/calibration.json; needs suspension.runs.<system> with X_f 0 and 0.5, or 0.5 with calibration: joint)"
      calibration:
        type: string
        enum: [two_step, joint]
        default: two_step
        description: "how rule calibrate fits n0 and xi to the B statistics: two_step (the paper's: n0 to the pure stiff d-hat, then xi to the X_f 0.5 mixture) or joint (both together to the X_f 0.5 mixture, and X_f 0 where it was run: hmc.calibrate.fit_joint)"
      n0: {type: number, exclusiveMinimum: 0, maximum: 0.32, description: "mean area number density (a^-2)"}
      xi: {$ref: "#/$defs/fraction", description: "migration mixing parameter ξ"}
      phi_v: {type: number, exclusiveMinimum: 0, maximum: 1, description: "volume fraction of the BI suspension it stands for (labels only)"}
      cases: {type: array, minItems: 1, uniqueItems: true, items: {$ref: "#/$defs/case"}}

properties:
  preset: {type: string, enum: [fast, paper, smoke, suspension], description: "name of the preset (labels, logs)"}
  confinement: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 0.5, description: "2a/H"}
  species:
    type: object
    additionalProperties: false
    required: [s, f]
    description: "stiff (s) and floppy (f) capsules; hmc knows exactly these two"
    properties:
      s: {$ref: "#/$defs/species_entry"}
      f: {$ref: "#/$defs/species_entry"}
  tables:
    type: object
    additionalProperties: false
    required: [external]
    properties:
      external:
        type: string
        description: >
          folder with precomputed migration_/collision_ CSV tables (docs/design.md
          "Tables"); empty: compute them with bie under results/tables
  bie:
    type: object
    additionalProperties: false
    required: [nsub, dt_factor, scheme, order, bending]
    description: "solver settings shared by all bie scenes"
    properties:
      nsub: {$ref: "#/$defs/nsub"}
      bending: {type: number, minimum: 0, maximum: 1, description: "reduced bending modulus E_b = kappa_B/(G a^2) of every membrane (0: none)"}
      dt_factor: {$ref: "#/$defs/dt_factor"}
      scheme: {$ref: "#/$defs/scheme"}
      order: {type: integer, enum: [1, 2, 4, 5], description: "Dunavant degree of the regular rule"}
  shape:
    type: object
    additionalProperties: false
    required: [strain]
    properties:
      strain: {$ref: "#/$defs/strain"}
  migrate:
    type: object
    additionalProperties: false
    required: [geometry, slit_method, heights, tol, window, transient, max_strain, table_points, overrides]
    properties:
      geometry:
        type: string
        enum: [superposed, slit]
        description: "superposed: one-wall (Blake) runs, v_m(y) = v_w(y) − v_w(H − y); slit: runs in the periodic slit (GGEM), v_m(y) measured with both walls (heights ≤ H/2)"
      slit_method:
        type: string
        enum: [table, ggem]
        description: "geometry slit: table = the slit's smooth remainder G_slit − S − I_0 − I_H tabulated about the capsule (bie.slit.remainder_table, ~1 ms an evaluation at nsub 2), ggem = summed by GGEM every evaluation (~24 ms)"
      heights:
        type: array
        minItems: 2
        uniqueItems: true
        items: {type: number, exclusiveMinimum: 1, maximum: 1000, description: "capsule centre height y0/a above the wall"}
      tol: {$ref: "#/$defs/migrate_run/tol"}
      window: {$ref: "#/$defs/migrate_run/window"}
      transient: {$ref: "#/$defs/migrate_run/transient"}
      max_strain: {$ref: "#/$defs/migrate_run/max_strain"}
      table_points: {type: integer, minimum: 10, maximum: 10000, description: "rows of migration_<sp>.csv"}
      overrides:
        type: object
        description: "per height (key: the height as written in heights, e.g. '2.5')"
        additionalProperties: {$ref: "#/$defs/migrate_override"}
  collide:
    type: object
    additionalProperties: false
    required: [pairs, offsets, x0, x_end, far_gap, overrides]
    properties:
      pairs:
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: string, enum: [ss, ff, sf]}
        description: "collisions to simulate; sf gives both the sf and the fs table"
      offsets:
        type: array
        minItems: 2
        uniqueItems: true
        items: {type: number, exclusiveMinimum: 0, maximum: 2.5, description: "initial offset δ/a (≤ δ_cut)"}
        contains: {type: number, minimum: 2.5}
        description: "must include δ_cut = 2.5: a collision table has to reach it (margio.tables)"
      x0: {$ref: "#/$defs/collide_run/x0"}
      x_end: {$ref: "#/$defs/collide_run/x_end"}
      far_gap: {$ref: "#/$defs/collide_run/far_gap"}
      overrides:
        type: object
        description: "per pair, then per offset (e.g. {sf: {'0.5': {x0: 6}}})"
        additionalProperties: false
        properties:
          ss: {type: object, additionalProperties: {$ref: "#/$defs/collide_override"}}
          ff: {type: object, additionalProperties: {$ref: "#/$defs/collide_override"}}
          sf: {type: object, additionalProperties: {$ref: "#/$defs/collide_override"}}
  hmc:
    type: object
    additionalProperties: false
    required: [np, strain, replicas, seed, obs_every, bins, interp]
    properties:
      np: {type: integer, minimum: 2, maximum: 100000, description: "N_p particles per replica; X_f N_p must be an integer >= 1 for every mixture X_f (hmc refuses |round(X_f N_p)/N_p - X_f| > 1e-3)"}
      strain: {$ref: "#/$defs/strain"}
      replicas: {type: integer, minimum: 1, maximum: 1000, description: "independent replicas (one job each)"}
      seed: {type: integer, minimum: 0}
      obs_every: {type: number, exclusiveMinimum: 0, maximum: 1.0e+6, description: "strain between observations; strain/obs_every must be 40..1e7 (hmc refuses otherwise)"}
      bins: {type: integer, minimum: 4, maximum: 1000}
      interp: {type: string, enum: [linear, pchip]}
  master:
    type: object
    additionalProperties: false
    required: [cells, finite_np]
    properties:
      cells: {type: integer, minimum: 8, maximum: 4096}
      finite_np: {type: boolean, description: "true: mirror the HMC N_p; false: continuum limit"}
  systems:
    type: object
    minProperties: 1
    description: "suspensions (n0, ξ) with the cases run for each"
    propertyNames: {pattern: "^[A-Za-z][A-Za-z0-9_]*$"}
    additionalProperties: {$ref: "#/$defs/system"}
  xf:
    type: array
    minItems: 2
    uniqueItems: true
    items: {$ref: "#/$defs/fraction"}
    description: "floppy number fractions X_f (include 0 and 1: the pure suspensions)"
  figures:
    type: object
    additionalProperties: false
    required: [fig1, fig2, fig3, fig4, fig5]
    properties:
      fig1:
        type: object
        additionalProperties: false
        required: [render_offset]
        properties:
          render_offset: {type: number, exclusiveMinimum: 0, maximum: 2.5, description: "offset of the s–f collision rendered (one of collide.offsets)"}
      fig2:
        type: object
        additionalProperties: false
        required: [systems, nhat_system, nhat_xf, bi, calibrated]
        properties:
          systems: {type: array, minItems: 1, items: {type: string}}
          nhat_system: {type: string}
          nhat_xf: {$ref: "#/$defs/fraction"}
          bi: {type: boolean, description: "draw the B points (suspension.runs of the drawn systems, from suspension.source) beside H"}
          calibrated: {type: boolean, description: "with bi: also draw the master equation with each drawn system's calibration to its B statistics (rule calibrate; systems whose runs allow one), and say how far each B point not used in the fit lies from it"}
      fig3:
        type: object
        additionalProperties: false
        required: [system, xf]
        properties:
          system: {type: string}
          xf: {type: array, minItems: 1, items: {$ref: "#/$defs/fraction"}}
      fig4:
        type: object
        additionalProperties: false
        required: [system]
        properties:
          system: {type: string}
      fig5:
        type: object
        additionalProperties: false
        required: [system, runs, calibrated]
        description: "d-hat(t) of B runs (suspension folders with series.csv) against the master equation in time from their start; not part of all"
        properties:
          system: {type: string, description: "the system whose n0 and xi the model uses"}
          calibrated: {type: boolean, description: "also draw the model with the calibration to the B statistics (rule calibrate, suspension.source)"}
          runs:
            type: object
            description: "X_f (as a string, e.g. '0.5') -> run folders (seeds) of that X_f"
            additionalProperties: {type: array, minItems: 1, items: {type: string, minLength: 1}}
  suspension:
    type: object
    additionalProperties: false
    required: [source, data, runs, seeds, start, n, nsub, dt_factor, strain, segment, record, checkpoint_every, repulsion, slit_tol, burn_in, bins, minutes_per_strain]
    description: "direct boundary-integral simulation of the suspension (the paper's B method; python -m bie suspension); targets results/suspension/<system>/xf<X_f>.json"
    properties:
      source:
        enum: [data, run]
        description: "where the B statistics come from: data (the committed <data>/<system>_xf<X_f>.json, made by python -m hmc bi-stats on the runs in data/suspension) or run (simulate suspension.runs here: hours per run)"
      data: {type: string, minLength: 1, description: "folder of the committed B statistics (source: data)"}
      runs:
        type: object
        description: "system -> the X_f simulated (the volume fraction is systems.<name>.phi_v); with source: data, the X_f whose committed statistics are used"
        propertyNames: {pattern: "^[A-Za-z][A-Za-z0-9_]*$"}
        additionalProperties: {type: array, minItems: 1, uniqueItems: true, items: {$ref: "#/$defs/fraction"}}
      seeds: {type: array, minItems: 1, uniqueItems: true, items: {type: integer, minimum: 0}, description: "independent starts per (system, X_f); combined by suspension_stats"}
      start:
        enum: [random, stratified, balanced, inverted]
        description: "the runs' start (python -m bie suspension --start): random centres and species, or stratified (one capsule per height stratum, the species dealt evenly along |y - H/2|: both species start with the same profile in |y - H/2|, which the capsules keep for hundreds of strain), or balanced (the same dealt along y: the same profile in y, each wall's half with the same share of each species), or inverted (the stratified centres, stiff capsules nearest the centreline: the start farthest from the segregated state)"
      n: {type: integer, minimum: 1, maximum: 10000, description: "capsules N per run; X_f N must be whole"}
      nsub: {$ref: "#/$defs/nsub"}
      dt_factor: {$ref: "#/$defs/dt_factor"}
      scheme: {$ref: "#/$defs/scheme", description: "the runs' time integrator (default: bie.scheme); rkc4 at dt_factor 0.75 makes ~1.7x the strain per hour of rk2 at 1.0 (docs/design.md, section 3.6)"}
      strain: {$ref: "#/$defs/strain"}
      segment: {type: number, exclusiveMinimum: 0, maximum: 1.0e+6, description: "strain per job; each job continues the run from its checkpoint (--resume)"}
      record: {type: number, exclusiveMinimum: 0, maximum: 1000, description: "strain between rows of series.csv"}
      checkpoint_every: {type: number, exclusiveMinimum: 0, maximum: 1.0e+6, description: "strain between checkpoints (what a killed job loses at most)"}
      repulsion:
        type: array
        minItems: 2
        maxItems: 2
        items: {type: number, minimum: 0, maximum: 100}
        description: "[range d0/a, strength ε] of the short-range repulsion (strength 0: off)"
      overrides:
        type: object
        default: {}
        description: "per system and X_f, the repulsion, dt_factor, scheme, seeds, start (one, or one a seed) or burn-in of its runs, e.g. {phi12: {\"1\": {repulsion: [0.25, 1.0]}, \"0\": {seeds: [1, 2]}}} (a pure floppy suspension at phi_v 0.12, nsub 2 folds a capsule in contact at range 0.1)"
        additionalProperties:
          type: object
          additionalProperties:
            type: object
            additionalProperties: false
            properties:
              repulsion: {type: array, minItems: 2, maxItems: 2, items: {type: number, minimum: 0, maximum: 100}}
              dt_factor: {$ref: "#/$defs/dt_factor"}
              scheme: {$ref: "#/$defs/scheme"}
              seeds: {type: array, minItems: 1, items: {type: integer, minimum: 0}, description: "the point's seeds; with a start list one a run, and a seed may repeat under other starts"}
              start:
                oneOf:
                  - {enum: [random, stratified, balanced, inverted]}
                  - {type: array, minItems: 1, items: {enum: [random, stratified, balanced, inverted]}}
                description: "the point's start, or one a seed (as long as seeds: each (start, seed) a run, in results/suspension/<system>/xf<X_f>/<start>_s<seed>); runs from different starts need burn_in"
              burn_in: {type: [number, "null"], minimum: 0, description: "the point's burn-in (strain); where its runs have different starts, the strain by which they have forgotten it (python -m benchmarks suspension starts)"}
      slit_tol: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 0.1, description: "GGEM tolerance of the slit Green's function"}
      target_error: {type: [number, "null"], exclusiveMinimum: 0, default: null, description: "stopping rule (python -m bie suspension --target-error): a run stops once every species' slow-mode d-hat error is at most this over >= 8 blocks; its remaining segments then end at once (null: run to strain)"}
      multirate: {enum: ["off", far, others], default: "off", description: "python -m bie suspension --multirate: far holds the slit's far part over a step; others holds all but each capsule's own surface, extrapolated (more capsule-strain per hour; speed and error: data/benchmarks/README.md, the suspension engine); off: every stage in full"}
      decorrelations: {type: [number, "null"], exclusiveMinimum: 0, default: null, description: "stopping rule (--decorrelations): a run stops once every species' stationary window spans this many capsule correlation times (null: run to strain)"}
      burn_in: {type: [number, "null"], minimum: 0, description: "strain discarded by the statistics (null: MSER-5)"}
      bins: {type: integer, minimum: 2, maximum: 1000, description: "n-hat bins of the statistics"}
      minutes_per_strain: {type: number, exclusiveMinimum: 0, maximum: 1000, description: "job runtime per strain unit (resources.runtime of a segment; measured ~1 at N 24, nsub 2, dt_factor 1, 1 thread)"}
      on_fold:
        enum: [stop, end_run]
        default: stop
        description: "a run whose capsule folds an element (bie's inverted-element check): stop (the job fails, and everything downstream with it) or end_run (the run ends there, its later segments run nothing, the statistics take it up to the fold and the figure captions name it; workflow/scripts/suspension_fold.py)"
  checks:
    type: object
    additionalProperties: false
    required: [allow_unreliable]
    description: "what workflow/scripts/check_outputs.py accepts in a finished run"
    properties:
      allow_unreliable:
        type: boolean
        description: >
          true: HMC points flagged error_reliable false (stationary window < 40 τ_int) are
          listed as notes instead of failing the check; only for presets whose runs are
          too short by design (smoke)
  mixtures:
    type: object
    additionalProperties: false
    required: [species, heights, offsets, n0, xi, points]
    description: "species of any number, stiffness and size and their mixtures (workflow/rules/mixtures.smk, results/fig6.pdf); an overlay such as workflow/config/platelets.yaml"
    properties:
      species:
        type: object
        minProperties: 1
        description: "name -> capillary number on the species' own radius, rest radius (units of a), label; no name may begin another"
        additionalProperties:
          type: object
          additionalProperties: false
          required: [ca, radius, label]
          properties:
            ca: {type: number, exclusiveMinimum: 0, maximum: 10, description: "capillary number μγ̇r/G on the capsule's own radius r"}
            radius: {type: number, exclusiveMinimum: 0, maximum: 5, description: "rest radius r in units of a"}
            label: {type: string, minLength: 1}
      heights:
        type: object
        description: "species -> migrate heights y0 (units of a), each in (r, H/2]"
        additionalProperties: {type: array, minItems: 2, uniqueItems: true, items: {type: number, exclusiveMinimum: 0}}
      offsets: {type: array, minItems: 2, uniqueItems: true, items: {type: number, exclusiveMinimum: 0, maximum: 2.5}, description: "collision offsets in units of the pair's mean radius (r_a + r_b)/2, up to the cut-off 2.5"}
      n0: {type: number, exclusiveMinimum: 0, maximum: 0.32, description: "mean area number density of all capsules (a^-2)"}
      xi: {$ref: "#/$defs/fraction", description: "migration mixing parameter ξ"}
      points:
        type: object
        minProperties: 1
        description: "mixture name -> {species: number fraction}, fractions summing to 1"
        additionalProperties: {type: object, minProperties: 1, additionalProperties: {$ref: "#/$defs/fraction"}}
      vary: {type: string, description: "fig6 (b): d-hat against this species' fraction (fig6 needs vary and profile)"}
      profile: {type: string, description: "fig6 (a): the mixture whose profiles are drawn, with its HMC check"}
      hmc_np: {type: integer, minimum: 2, maximum: 100000, description: "N_p of the profile's HMC check (default hmc.np)"}
      xi_compare: {type: array, uniqueItems: true, items: {$ref: "#/$defs/fraction"}, description: "fig6 also draws the master equation at these ξ (dashed), e.g. [1]: each species its own isolated-capsule migration"}
      b:
        type: object
        minProperties: 1
        description: "fig7: mixture point -> the direct suspension's statistics there (python -m hmc bi-stats of bie suspension runs) and the declared names of the run's two capsule kinds, in --ca order"
        additionalProperties:
          type: object
          additionalProperties: false
          required: [stats, species]
          properties:
            stats: {type: string, minLength: 1, description: "the bi-stats JSON (e.g. under data/suspension/stats)"}
            species: {type: array, minItems: 2, maxItems: 2, uniqueItems: true, items: {type: string}, description: "the names of the run's first and second capsule kinds"}
