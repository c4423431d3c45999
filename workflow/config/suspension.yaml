# Suspension preset: the fast preset's model (nsub 2 tables) with the paper's B series simulated
# at the same mesh (like with like): both systems x X_f {0, 0.25, 0.5, 0.75, 1} x 8 seeds, 1000
# strain each, N 48, in jobs of 100 strain (a cluster's work: 80 runs of about 5 h each, at the 184
# strain/h of the N 48 run on one shared thread with rkc4 and the held engine).
# `snakemake --workflow-profile workflow/profiles/slurm --configfile workflow/config/suspension.yaml all`
# Everything but `preset`, the suspension section and figures.fig2.bi/fig5 is the fast preset's
# (tests/workflow/test_workflow.py keeps them equal).
preset: suspension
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
  slit_method: table            # as fast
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
  source: run                  # simulate them here
  data: data/suspension/stats
  runs: {phi04: [0, 0.25, 0.5, 0.75, 1], phi12: [0, 0.25, 0.5, 0.75, 1]}   # the B series of fig 2
  seeds: [1, 2, 3, 4, 5, 6, 7, 8]   # capsules keep their layers (capsule memory ~0.97 at N 24): seed scatter is the error (one run's own errors miss it by ~2x either way: data/benchmarks/README.md, seed_errors.csv)
  start: balanced            # both species start with one profile in y, each wall alike: the random start's luck (d-hat_s - d-hat_f sd 0.09 at X_f 0.5) and the stratified start's contrast between the walls would stay for hundreds of strain
  n: 48                       # N 24 puts the pure stiff phi_v 0.12 suspension 0.01 farther out than N 48 and 96, which agree (data/suspension/README.md, finite size)
  nsub: 2                     # = bie.nsub
  dt_factor: 0.75             # with rkc4 (its step is stretched 4.9x from the first strain on): still stable at 1.25 over 5 strain of a developed phi_v 0.12 mixture
  scheme: rkc4                # 520 strain/h against rk2's 292-316 at dt_factor 1 (2 threads), collision Delta within 1.2e-3, volume drift 20x smaller (docs/design.md 3.6); the committed runs were rk2 at 1 (fast.yaml)
  multirate: others           # all but each capsule's own surface held over a step, extrapolated: the fastest engine, within the collision accuracy asked of it (data/benchmarks/README.md, the suspension engine)
  strain: 1000
  segment: 100                # strain per job, each continuing the last checkpoint
  record: 0.5
  checkpoint_every: 5
  repulsion: [0.1, 1.0]
  overrides:                  # phi_v 0.12 with floppy capsules: range 0.1 folds one in contact at nsub 2 (X_f 1: strain 61; X_f 0.5: 2 of 3 seeds, strain 18 and 59); range 0.25 folded one of two X_f 0.5 seeds at strain 395
    phi12: {"0.25": {repulsion: [0.25, 1.0]}, "0.5": {repulsion: [0.25, 1.0]}, "0.75": {repulsion: [0.25, 1.0]}, "1": {repulsion: [0.25, 1.0], scheme: rkc3}}
    phi04: {"1": {scheme: rkc3}}  # pure floppy: the advective cap binds, so rkc4's stages cost 1.45x rk2's evaluations; rkc3 at 0.75 about rk2's at 1 (72 against 66 per 3 strain), with volume error 1.4e-4 against rk2's 1.5e-3 (data/benchmarks/suspension_dt_schemes_xf1.csv)
  slit_tol: 1.0e-4
  burn_in: null               # strain discarded by the statistics (null: MSER-5)
  bins: 12
  minutes_per_strain: 1.5     # the job's time limit; measured 0.33 at N 48 (rkc4 at 0.75, multirate others, 1 thread beside three runs)
  on_fold: end_run            # a floppy capsule's fold ends its run there (nsub 2: ~1 per 1000 strain at phi_v 0.12, data/suspension/README.md); the statistics take the run up to it, the captions name it
figures:
  fig1: {render_offset: 0.5}
  fig2: {systems: [phi04, phi12], nhat_system: phi04, nhat_xf: 0.5, bi: true, calibrated: true}    # the B series above
  fig3: {system: phi04, xf: [0.01, 0.99]}
  fig4: {system: phi04}
  fig5:                       # BI d-hat(t) against the model in time (snakemake -c2 results/fig5.pdf)
    system: phi12
    calibrated: true            # and the model calibrated to the B statistics
    runs: {"0": [data/suspension/phi12_xf0_n24_nsub2_s1, data/suspension/phi12_xf0_n24_nsub2_s2], "0.5": [data/suspension/phi12_xf0.5_n24_nsub2_r0.25_strat_s2, data/suspension/phi12_xf0.5_n24_nsub2_r0.25_strat_s3, data/suspension/phi12_xf0.5_n24_nsub2_r0.25_strat_s4, data/suspension/phi12_xf0.5_n24_nsub2_r0.25_strat_s5]}
checks:
  allow_unreliable: false     # an HMC point flagged error_reliable: false fails check_outputs.py
