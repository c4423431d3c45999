# Stage 5: the B method, direct boundary-integral simulation of the suspension
# (python -m bie suspension), its statistics and the calibration of n0 and xi.
# One run (system x X_f x start and seed) is a chain of segment jobs: the job for upto<S> runs the
# run folder <run>/ to strain S, continuing its last checkpoint (--resume) whenever there
# is one, so a job killed by a time limit (SIGTERM: summary written, exit 143) or a node
# failure is simply rerun (profiles: retries) and loses at most checkpoint_every strain.
# Each segment leaves a copy of the run's summary as its marker upto<S>.json.


rule suspension:
    """One segment of one suspension run: to strain {upto}, continuing the checkpoint."""
    input:
        suspension_previous,
    output:
        "results/suspension/{system}/xf{xf}/{run}/upto{upto}.json",
    params:
        run=lambda w: f"{suspension_dir(w)}/run",
        opts=suspension_options,
        on_fold=SUSPENSION.get("on_fold", "stop"),
    log:
        "logs/suspension/{system}/xf{xf}/{run}/upto{upto}.log",
    benchmark:
        "logs/benchmarks/suspension/{system}/xf{xf}/{run}/upto{upto}.tsv"
    threads: 2
    resources:
        mem_mb=1000,
        runtime=suspension_runtime,
    shell:
        # no checkpoint yet: start afresh (a first job that died before its first checkpoint
        # leaves only a partial series, which a fresh start replaces); numba may use the job's
        # threads whatever the caller's NUMBA_NUM_THREADS (bie refuses --threads above it);
        # a run ended by a fold (suspension.on_fold: end_run) runs no more segments
        "(set -x; export NUMBA_NUM_THREADS={threads}; "
        "if [ -n '{input}' ] && python workflow/scripts/suspension_fold.py ended {input}; then cp {input} {output}; exit 0; fi; "
        "if [ -f {params.run}/checkpoint.npz ]; then R=--resume; else rm -rf {params.run}; R=; fi; "
        "if python -m bie suspension {params.opts} --strain {wildcards.upto} --out {params.run} $R "
        "--threads {threads}; then cp {params.run}/summary.json {output}; "
        "else python workflow/scripts/suspension_fold.py end {params.run} {output} {params.on_fold}; fi) > {log} 2>&1"


rule suspension_stats:
    """d-hat, n-hat and their errors of one (system, X_f) from all its seeds (hmc.suspension_runs)."""
    input:
        lambda w: suspension_runs(w.system, w.xf),
    output:
        json="results/suspension/{system}/xf{xf}.json",
    params:
        runs=lambda w, input: [os.path.join(os.path.dirname(f), "run") for f in input],
        bins=SUSPENSION["bins"],
        burn_in=lambda w: suspension_setting(w.system, w.xf, "burn_in"),
        confinement=config["confinement"],
    log:
        "logs/suspension_stats/{system}/xf{xf}.log",
    benchmark:
        "logs/benchmarks/suspension_stats/{system}/xf{xf}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=20,
    script:
        "../scripts/suspension_stats.py"


rule calibrate:
    """n0 from the pure stiff suspension's d-hat, then xi from both species' d-hat of the
    X_f = 0.5 mixture (hmc.calibrate on the BI statistics); systems.<name>.calibration: joint
    fits both together to the mixture (and the pure stiff suspension where it was run)."""
    input:
        stats=lambda w: [bi_stats(w.system, x) for x in calibration_xf(w.system)],
        tables=all_tables(),
    output:
        "results/suspension/{system}/calibration.json",
    params:
        tables=lambda w, input: os.path.dirname(input.tables[0]),
        confinement=config["confinement"],
        cells=config["master"]["cells"],
        method=lambda w: config["systems"][w.system].get("calibration", "two_step"),
    log:
        "logs/calibrate/{system}.log",
    benchmark:
        "logs/benchmarks/calibrate/{system}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=30,
    script:
        "../scripts/calibrate.py"


rule suspension_all:
    """Every configured B run's statistics, and the calibration of each system whose runs
    allow it (X_f 0 and 0.5; with calibration: joint, 0.5) (snakemake -c2 suspension_all ...)."""
    input:
        [bi_stats(s, fmt(x)) for s, xs in SUSPENSION["runs"].items() for x in xs],
        [f"results/suspension/{s}/calibration.json" for s in SUSPENSION["runs"]
         if can_calibrate(s)],
