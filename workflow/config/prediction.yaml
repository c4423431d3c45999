# The paper's prediction test: its phi_v 0.04 parameters predict other binaries "with no
# adjustment", (Ca_s, Ca_f) = (0.1, 0.5) and (0.3, 0.4) at X_f 0.5.  An overlay on a preset
# (fast by default) declaring the four capsules as species of radius a:
#   snakemake -c2 results/mixtures/ca0.1_0.5/master.json results/mixtures/ca0.3_0.4/master.json \
#       --configfile workflow/config/prediction.yaml
mixtures:
  species:
    s1: {ca: 0.1, radius: 1.0, label: stiff (Ca 0.1)}
    f5: {ca: 0.5, radius: 1.0, label: floppy (Ca 0.5)}
    s3: {ca: 0.3, radius: 1.0, label: stiff (Ca 0.3)}
    f4: {ca: 0.4, radius: 1.0, label: floppy (Ca 0.4)}
  heights:                    # the fast preset's migrate heights
    s1: [1.25, 1.5, 2, 2.5, 3, 4, 5]
    f5: [1.25, 1.5, 2, 2.5, 3, 4, 5]
    s3: [1.25, 1.5, 2, 2.5, 3, 4, 5]
    f4: [1.25, 1.5, 2, 2.5, 3, 4, 5]
  offsets: [0.0625, 0.125, 0.25, 0.5, 1, 1.5, 2, 2.5]   # the fast preset's collide offsets
  n0: 0.026                   # the paper's phi_v 0.04 calibration
  xi: 0.23
  points:
    ca0.1_0.5: {s1: 0.5, f5: 0.5}
    ca0.3_0.4: {s3: 0.5, f4: 0.5}
  b:                          # the direct suspensions at these points (data/suspension/README.md): fig7
    ca0.1_0.5: {stats: data/suspension/stats/pred_phi04_ca0.1_0.5.json, species: [s1, f5]}
    ca0.3_0.4: {stats: data/suspension/stats/pred_phi04_ca0.3_0.4.json, species: [s3, f4]}
  xi_compare: [0]             # fig7 also at xi 0, where our B calibration of phi_v 0.04 puts it (data/suspension/README.md)
