# Accuracy against cost: not part of `all`; long (the BI sweep reaches nsub 4), so it is asked
# for by name.  Both run an entry point of benchmarks/ (`python -m benchmarks --help`), found
# through PYTHONPATH from any working directory; each CSV gets its provenance sidecar (.csv.json):
#   snakemake -c2 results/benchmarks/accuracy_vs_cost.pdf
#   snakemake -c2 results/benchmarks/hmc_accuracy_vs_cost.pdf


rule accuracy_vs_cost:
    """D, v_m, Δss error against wall time over mesh level × dt factor × quadrature order."""
    output:
        pdf=report("results/benchmarks/accuracy_vs_cost.pdf", category="Benchmarks"),
        csv="results/benchmarks/accuracy_vs_cost.csv",
    log:
        "logs/benchmarks_run/accuracy_vs_cost.log",
    benchmark:
        "logs/benchmarks/accuracy_vs_cost.tsv"
    params:
        root=workflow.basedir,
    threads: 2
    resources:
        mem_mb=4000,
        runtime=600,
    shell:
        "NUMBA_NUM_THREADS={threads} PYTHONPATH={params.root:q}${{PYTHONPATH:+:$PYTHONPATH}} python -m benchmarks "
        "bie accuracy-vs-cost --out {output.pdf} > {log} 2>&1"


rule hmc_accuracy_vs_cost:
    """HMC statistical error and master-equation grid error of d̂ against wall time."""
    output:
        pdf=report("results/benchmarks/hmc_accuracy_vs_cost.pdf", category="Benchmarks"),
        csv="results/benchmarks/hmc_accuracy_vs_cost.csv",
    log:
        "logs/benchmarks_run/hmc_accuracy_vs_cost.log",
    benchmark:
        "logs/benchmarks/hmc_accuracy_vs_cost.tsv"
    params:
        root=workflow.basedir,
    threads: 2
    resources:
        mem_mb=2000,
        runtime=30,
    shell:
        "NUMBA_NUM_THREADS={threads} PYTHONPATH={params.root:q}${{PYTHONPATH:+:$PYTHONPATH}} python -m benchmarks "
        "hmc accuracy-vs-cost --threads {threads} --out {output.pdf} > {log} 2>&1"
