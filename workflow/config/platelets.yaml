# Platelets and white cells among red cells: an overlay on a preset (fast by default; paper resolution with
# --configfile workflow/config/paper.yaml workflow/config/platelets.yaml).
#   snakemake -c2 results/fig6.pdf --configfile workflow/config/platelets.yaml
# Species of any number: each with its capillary number Ca = mu gamma-dot r / G on its own
# rest radius r (units of the reference radius a), tables under results/mixtures/tables.
mixtures:
  species:
    r: {ca: 0.5, radius: 1.0, label: red cells}       # the fast preset's floppy capsule
    p: {ca: 0.05, radius: 0.5, label: platelets}      # small and stiff
    w: {ca: 0.1, radius: 1.5, label: white cells}     # large and stiff, dilute
  heights:                    # migrate heights y0 (units of a), from 1.25 r (the binary's 1.25 a) to H/2
    r: [1.25, 1.5, 2, 2.5, 3, 4, 5]
    p: [0.625, 0.75, 1, 1.25, 1.5, 2, 2.5, 3, 4, 5]
    w: [1.875, 2.25, 2.5, 3, 4, 5]
  offsets: [0.0625, 0.125, 0.25, 0.5, 1, 1.5, 2, 2.5]   # collision offsets in units of the pair's mean radius (r_a + r_b)/2
  n0: 0.026                   # the phi_v 0.04 system's (paper): number density of all capsules
  xi: 0.23                    # the suspension velocity's mixing; xi_compare: fig6 also at these (dashed)
  xi_compare: [1]             # 1: each species with its own isolated-capsule v_m (the paper's xi is fitted to an equal-size binary)
  points:                     # name -> number fractions (summing to 1); white cells at 1 %
    p0.01: {r: 0.98, p: 0.01, w: 0.01}
    p0.05: {r: 0.94, p: 0.05, w: 0.01}
    p0.1: {r: 0.89, p: 0.1, w: 0.01}
    p0.2: {r: 0.79, p: 0.2, w: 0.01}
    p0.3: {r: 0.69, p: 0.3, w: 0.01}
  vary: p                     # fig6 (b): d-hat against this species' fraction
  profile: p0.05              # fig6 (a): the profiles of this point, and its HMC check
  hmc_np: 200                 # N_p of the HMC check (10 platelets and 2 white cells at p0.05)
  b:                          # a direct suspension of red cells and platelets (no white cells; data/suspension/README.md): fig7
    r0.8_p0.2: {stats: data/suspension/stats/plt_phi04_xr0.8.json, species: [p, r]}
