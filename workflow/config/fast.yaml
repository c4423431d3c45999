# Fast preset (default): coarse meshes and short runs; `snakemake -c2 results/fig2.pdf`
# in minutes on 2 cores. The paper's physics, at reduced resolution.
preset: fast
confinement: 0.197            # 2a/H  (H = 10.152 a)
species:
  s: {ca: 0.2, label: stiff}
  f: {ca: 0.5, label: floppy}
tables:
  external: ""                # "" = compute the tables with bie under results/tables
bie:                          # solver settings shared by all scenes
  nsub: 2                     # icosphere level (162 vertices, 320 triangles)
  dt_factor: 0.5
  scheme: rk2
  order: 2
  bending: 0                  # reduced bending modulus E_b = κ_B/(G a²) (bie.bending)
shape:
  strain: 10
migrate:                      # one capsule held at centre height y0 (units of a)
  geometry: slit                 # runs in the periodic slit (GGEM): v_m +4 to +16 % over the two-wall superposition; 2-3 s a run with the table (nsub 2, 1 thread)
  slit_method: table            # the slit's smooth remainder tabulated about the capsule: v_m within 4.4e-6 of a tol-1e-6 GGEM run (ggem at 1e-4: 3.5e-4), 2-3 s a run instead of 6-28 (data/benchmarks/slit_table_migrate.csv)
  heights: [1.25, 1.5, 2, 2.5, 3, 4, 5]   # 1.25: the fit must not extrapolate far towards the wall
  tol: 0.01                   # stop when two windows of v_m agree to 1 %
  window: 2
  transient: 2
  max_strain: 30
  table_points: 201
  overrides: {}               # per height, e.g. {"1.5": {max_strain: 60}}
collide:
  pairs: [ss, ff, sf]         # sf gives the sf and fs tables
  offsets: [0.0625, 0.125, 0.25, 0.5, 1, 1.5, 2, 2.5]   # Δ rises ~0.44·(0.125 − δ) below 0.125; hmc extrapolates linearly to 0
  x0: 5                       # start / end half-separation in x (units of a)
  x_end: 5
  far_gap: null               # null: the bie default
  overrides: {}               # per pair and offset, e.g. {sf: {"0.25": {x0: 6}}}
hmc:
  np: 100                     # N_p per replica (the paper's)
  strain: 100000              # every replica's window >= 40 tau_int (data/benchmarks/README.md#workflow-wall-times)
  replicas: 4
  seed: 1
  obs_every: 2
  bins: 40
  interp: linear
master:
  cells: 512                  # d̂ grid error ≤ 4e-4 (128 cells: up to 7e-3 for a dilute species), ~1 s a solve
  finite_np: false            # continuum master equation (N_p -> infinity)
systems:                      # the paper's two suspensions (2a/H = 0.197)
  phi04: {n0: 0.026, xi: 0.23, phi_v: 0.04, cases: [A, B, C], parameters: paper}
  phi12: {n0: 0.093, xi: 0.63, phi_v: 0.12, cases: [A], parameters: paper}
xf: [0, 0.01, 0.1, 0.25, 0.5, 0.75, 0.9, 0.99, 1]
suspension:                   # the B method: N capsules in the periodic slit (python -m bie suspension)
  source: data                 # data: the committed statistics (data/suspension/stats); run: simulate here (hours per run)
  data: data/suspension/stats
  runs: {phi04: [0, 0.5], phi12: [0, 0.25, 0.5, 0.75, 1]}   # system -> X_f simulated; phi_v from systems.<name>.phi_v
  seeds: [1]
  start: random              # the committed data's start (data/suspension/README.md), but phi_v 0.12 X_f 0.25, 0.5, 0.75: stratified, and phi_v 0.04: a start a seed (overrides)
  n: 24
  nsub: 2
  dt_factor: 1.0              # trajectories as at 0.5 to 1e-4 over 5 strain; stability margin 2.2-2.5 (nsub 2)
  scheme: rk2                 # the committed runs' integrator (the suspension preset: rkc4, docs/design.md 3.6)
  multirate: "off"            # every stage in full (the suspension preset: others, docs/workflow.md)
  strain: 300
  segment: 50                 # strain per job, each continuing the last checkpoint
  record: 0.5
  checkpoint_every: 5
  repulsion: [0.1, 1.0]
  overrides:                  # the committed runs: phi_v 0.12 with floppy capsules at range 0.25 (0.1 folds one in contact at nsub 2: X_f 1 at strain 61, X_f 0.5 seeds 2 and 3 at 18 and 59); two seeds of pure stiff phi_v 0.12; X_f 0.25, 0.5 and 0.75 from the stratified start (X_f 0.5 seed 1's random start: stats/phi12_xf0.5_random_r0.1.json); phi_v 0.04: two seeds of each start past 350 strain, where the starts agree in d-hat_s (data/benchmarks/starts_phi04_xf0.5.csv)
    phi04: {"0": {seeds: [1, 2], start: [random, stratified], burn_in: 350}, "0.5": {seeds: [1, 2, 1, 2, 1, 2], start: [random, random, stratified, stratified, inverted, inverted], burn_in: 350}}
    phi12: {"1": {repulsion: [0.25, 1.0], seeds: [1, 2]}, "0": {seeds: [1, 2]}, "0.5": {repulsion: [0.25, 1.0], start: stratified, seeds: [2, 3, 4, 5]}, "0.25": {repulsion: [0.25, 1.0], start: stratified, seeds: [1, 2]}, "0.75": {repulsion: [0.25, 1.0], start: stratified, seeds: [1, 2]}}
  slit_tol: 1.0e-4
  burn_in: null               # strain discarded by the statistics (null: MSER-5)
  bins: 12
  minutes_per_strain: 1.5     # job runtime per strain (~1 measured at N 24, nsub 2, 1 thread)
  on_fold: stop               # a folded element fails the run's job (end_run: the run ends there; the suspension and paper presets)
figures:
  fig1: {render_offset: 0.5}
  fig2: {systems: [phi04, phi12], nhat_system: phi04, nhat_xf: 0.5, bi: true, calibrated: true}
  fig3: {system: phi04, xf: [0.01, 0.99]}
  fig4: {system: phi04}
  fig5:                       # BI d-hat(t) against the model in time (snakemake -c2 results/fig5.pdf)
    system: phi12
    calibrated: true            # and the model calibrated to the B statistics
    runs: {"0": [data/suspension/phi12_xf0_n24_nsub2_s1, data/suspension/phi12_xf0_n24_nsub2_s2], "0.5": [data/suspension/phi12_xf0.5_n24_nsub2_r0.25_strat_s2, data/suspension/phi12_xf0.5_n24_nsub2_r0.25_strat_s3, data/suspension/phi12_xf0.5_n24_nsub2_r0.25_strat_s4, data/suspension/phi12_xf0.5_n24_nsub2_r0.25_strat_s5],
           "1": [data/suspension/phi12_xf1_n24_nsub2_r0.25_s1, data/suspension/phi12_xf1_n24_nsub2_r0.25_s2]}
checks:
  allow_unreliable: false     # an HMC point flagged error_reliable: false fails check_outputs.py
