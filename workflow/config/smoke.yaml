# Smoke preset (CI): every rule runs once on a tiny problem, in about a minute of compute.
# Numbers are NOT converged; only the plumbing is checked.
preset: smoke
confinement: 0.197
species:
  s: {ca: 0.2, label: stiff}
  f: {ca: 0.5, label: floppy}
tables:
  external: ""
bie:
  nsub: 1
  dt_factor: 0.5
  scheme: rk2
  order: 1
  bending: 0                  # reduced bending modulus E_b = κ_B/(G a²) (bie.bending)
shape:
  strain: 2
migrate:
  geometry: superposed           # one-wall runs (cheapest)
  slit_method: table            # (geometry slit only)
  heights: [1.75, 3]
  tol: 0.05
  window: 1
  transient: 0.5
  max_strain: 4
  table_points: 41
  overrides: {}
collide:
  pairs: [ss, ff, sf]
  offsets: [1, 2.5]           # a collision table must reach delta_cut = 2.5 (margio.tables)
  x0: 3
  x_end: 3
  far_gap: null
  overrides: {}
hmc:
  np: 40
  strain: 2000
  replicas: 2
  seed: 1
  obs_every: 2
  bins: 20
  interp: linear
master:
  cells: 40
  finite_np: false
systems:
  phi04: {n0: 0.026, xi: 0.23, phi_v: 0.04, cases: [A, B, C], parameters: paper}
  phi12: {n0: 0.093, xi: 0.63, phi_v: 0.12, cases: [A], parameters: paper}
xf: [0, 0.025, 0.5, 0.975, 1]  # X_f N_p integer at N_p = 40 (hmc refuses a rounded X_f)
suspension:                   # the B method: N capsules in the periodic slit (python -m bie suspension)
  source: run                  # the tiny chain below is simulated (tests/workflow); fast and paper say more
  data: data/suspension/stats
  runs: {phi04: [0, 0.5]}     # tiny: a check of the job chain and the statistics, not physics
  seeds: [1]
  start: random              # a check of the job chain
  n: 4
  nsub: 1
  dt_factor: 1.0
  scheme: rk2
  multirate: "off"            # every stage in full (the suspension preset: others, docs/workflow.md)
  strain: 6
  segment: 3                  # two jobs: the second continues the first's checkpoint
  record: 0.25
  checkpoint_every: 1
  repulsion: [0.1, 1.0]
  overrides: {}               # per system and X_f: {repulsion, dt_factor} of those runs
  slit_tol: 1.0e-4
  burn_in: 0
  bins: 4
  minutes_per_strain: 1.5
  on_fold: stop               # a folded element fails the run's job (end_run: the run ends there; the suspension and paper presets)
figures:
  fig1: {render_offset: 1}
  fig2: {systems: [phi04, phi12], nhat_system: phi04, nhat_xf: 0.5, bi: false, calibrated: false}   # B points: the fast preset draws the committed ones
  fig3: {system: phi04, xf: [0.025, 0.975]}
  fig4: {system: phi04}
  fig5:                       # BI d-hat(t) against the model in time (snakemake -c2 results/fig5.pdf)
    system: phi12
    calibrated: false
    runs: {"0": [data/suspension/phi12_xf0_n24_nsub2_s1], "0.5": [data/suspension/phi12_xf0.5_n24_nsub2_s1]}
checks:
  # the smoke runs (2000 strain, N_p = 40) are shorter than 40 τ_int by design: check_outputs.py
  # lists their HMC points flagged error_reliable: false as notes instead of failing
  allow_unreliable: true
