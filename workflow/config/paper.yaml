# Paper preset: converged resolution (hours on a workstation; see the README for SLURM).
# Same physics and systems as the fast preset, paper-quality statistics.
preset: paper
confinement: 0.197            # 2a/H  (H = 10.152 a)
species:
  s: {ca: 0.2, label: stiff}
  f: {ca: 0.5, label: floppy}
tables:
  external: ""                # "" = compute the tables with bie under results/tables
bie:                          # solver settings shared by all scenes
  nsub: 3                     # icosphere level (642 vertices, 1280 triangles)
  dt_factor: 0.5
  scheme: rk2
  order: 2
  bending: 1.0e-4             # E_b = κ_B/(G a²): keeps low-Ca shapes steady at nsub 3; moves D, v_m, Δ at Ca 0.2/0.5 by ≤ 0.35 % (docs/cli.md "Bending rigidity")
shape:
  strain: 20
migrate:                      # one capsule held at centre height y0 (units of a)
  geometry: slit           # runs in the periodic slit (GGEM): both walls and their interaction
  slit_method: table            # as fast
  heights: [1.25, 1.5, 1.75, 2, 2.5, 3, 3.5, 4, 5]
  tol: 0.005
  window: 2
  transient: 4
  max_strain: 60
  table_points: 201
  overrides: {}
collide:
  pairs: [ss, ff, sf]
  offsets: [0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1, 1.25, 1.5, 1.75, 2, 2.25, 2.5]
  x0: 6
  x_end: 6
  far_gap: null
  overrides: {}
hmc:
  np: 100                     # N_p per replica (the paper's)
  strain: 200000              # the paper: long runs, N_p = 100
  replicas: 8
  seed: 1
  obs_every: 2
  bins: 40
  interp: linear
master:
  cells: 1024                 # d̂ grid error ~1e-4 (against Richardson 512/1024), ~4 s a solve
  finite_np: false            # continuum master equation (N_p -> infinity)
systems:                      # the paper's two suspensions (2a/H = 0.197)
  phi04: {n0: 0.026, xi: 0.23, phi_v: 0.04, cases: [A, B, C], parameters: paper}
  phi12: {n0: 0.093, xi: 0.63, phi_v: 0.12, cases: [A], parameters: paper}
xf: [0, 0.01, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99, 1]
suspension:                   # the B method: N capsules in the periodic slit (python -m bie suspension)
  source: run                  # B at nsub 3 costs ~28 min per strain and job (below): the B series is workflow/config/suspension.yaml (nsub 2)
  data: data/suspension/stats
  runs: {phi04: [0, 0.25, 0.5, 0.75, 1], phi12: [0, 0.25, 0.5, 0.75, 1]}   # the B series of fig 2
  seeds: [1, 2, 3, 4]
  start: balanced            # both species start with one profile in y, each wall alike (capsules keep their layers)
  n: 24
  nsub: 3                     # = bie.nsub: B beside H on one mesh
  dt_factor: 0.5              # the stability margin of 1.0 is measured at nsub 1 and 2 only
  scheme: rk2                 # rkc4 at 0.75 is measured at nsub 2 only
  multirate: "off"            # every stage in full (the suspension preset: others, docs/workflow.md)
  strain: 1000
  segment: 25                 # strain per job, each continuing the last checkpoint
  record: 0.5
  checkpoint_every: 5
  repulsion: [0.1, 1.0]
  overrides: {}               # per system and X_f: {repulsion, dt_factor, seeds, start} of those runs (nsub 3: the folds in contact seen at nsub 2 are not known here)
  slit_tol: 1.0e-4
  burn_in: null               # strain discarded by the statistics (null: MSER-5)
  bins: 12
  minutes_per_strain: 28      # measured 27.6 (N 24, nsub 3, dt_factor 0.5, 1 thread beside a 2-thread run; python -m benchmarks suspension speed; data/benchmarks/suspension_speed_nsub3.csv)
  on_fold: end_run            # a floppy capsule's fold ends its run there (measured at nsub 2: ~1 per 1000 strain at phi_v 0.12, data/suspension/README.md; nsub 3 not measured); the statistics take the run up to it, the captions name it
figures:
  fig1: {render_offset: 0.5}
  fig2: {systems: [phi04, phi12], nhat_system: phi04, nhat_xf: 0.5, bi: false, calibrated: false}   # no B at nsub 3 (cost); suspension.yaml draws them at nsub 2
  fig3: {system: phi04, xf: [0.01, 0.99]}
  fig4: {system: phi04}
  fig5:                       # BI d-hat(t) against the model in time (snakemake -c2 results/fig5.pdf)
    system: phi12
    calibrated: false           # the committed runs are nsub 2, these tables nsub 3
    runs: {"0": [data/suspension/phi12_xf0_n24_nsub2_s1, data/suspension/phi12_xf0_n24_nsub2_s2], "0.5": [data/suspension/phi12_xf0.5_n24_nsub2_r0.25_strat_s2, data/suspension/phi12_xf0.5_n24_nsub2_r0.25_strat_s3, data/suspension/phi12_xf0.5_n24_nsub2_r0.25_strat_s4, data/suspension/phi12_xf0.5_n24_nsub2_r0.25_strat_s5]}
checks:
  allow_unreliable: false     # an HMC point flagged error_reliable: false fails check_outputs.py
