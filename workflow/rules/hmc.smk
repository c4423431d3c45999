# Stage 4: the margination model (hmc) on the tables: HMC replicas, their combination,
# and the deterministic master equation, per system (n0, ξ) × case × X_f.
# Like the bie rules, each job is one `python -m hmc` command (options: common.smk);
# `set -x` puts the command line in the job's log, the CLI's one-line error follows it.


rule hmc:
    """One HMC replica (own seed) of one point."""
    input:
        lambda w: tables_for(w.xf, w.case) + calibration_of(w),
    output:
        "results/hmc/{system}/{case}/xf{xf}/r{r}.json",
    params:
        tables=tables_folder,
        opts=hmc_run_options,
    log:
        "logs/hmc/{system}/{case}/xf{xf}/r{r}.log",
    benchmark:
        "logs/benchmarks/hmc/{system}/{case}/xf{xf}/r{r}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=20,
    shell:
        "(set -x; python -m hmc run --tables {params.tables} {params.opts} --threads {threads} "
        "--out {output}) > {log} 2>&1"


rule hmc_point:
    """The replicas of one point combined (mean, batch-means error), with their quality flags
    (error_reliable, unreliable_replicas, burn_in_fraction) for the figures and check_outputs.py."""
    input:
        expand("results/hmc/{{system}}/{{case}}/xf{{xf}}/r{r}.json", r=REPLICAS),
    output:
        "results/hmc/{system}/{case}/xf{xf}.json",
    log:
        "logs/hmc_point/{system}/{case}/xf{xf}.log",
    benchmark:
        "logs/benchmarks/hmc_point/{system}/{case}/xf{xf}.tsv"
    threads: 1
    resources:
        mem_mb=500,
        runtime=10,
    script:
        "../scripts/hmc_point.py"


rule master:
    """Deterministic master equation, marched to steady state."""
    input:
        lambda w: tables_for(w.xf, w.case) + calibration_of(w),
    output:
        "results/master/{system}/{case}/xf{xf}.json",
    params:
        tables=tables_folder,
        opts=master_options,
    log:
        "logs/master/{system}/{case}/xf{xf}.log",
    benchmark:
        "logs/benchmarks/master/{system}/{case}/xf{xf}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=20,
    shell:
        "(set -x; python -m hmc master --tables {params.tables} {params.opts} --threads {threads} "
        "--out {output}) > {log} 2>&1"
