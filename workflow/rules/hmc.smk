# Stage 4: the margination model (hmc) on the tables: HMC replicas, their combination,
# and the deterministic master equation, per system (n0, ξ) × case × X_f.


def _point_argv(w):
    """Options of `python -m hmc run|master` shared by both (hmc/cli.py)."""
    s = config["systems"][w.system]
    return [
        "--tables", TABLES, "--xf", float(w.xf), "--n0", s["n0"], "--xi", s["xi"],
        "--confinement", config["confinement"], "--case", w.case, "--interp", config["hmc"]["interp"],
        "--bins", config["hmc"]["bins"],
    ]


def _hmc_argv(w):
    h = config["hmc"]
    return _point_argv(w) + [
        "--np", h["np"], "--strain", float(h["strain"]), "--seed", hmc_seed(w.system, w.case, w.xf, w.r),
        "--replicas", 1, "--obs-every", h["obs_every"],
    ]


def _master_argv(w):
    m = config["master"]
    return _point_argv(w) + ["--cells", m["cells"]] + (["--np", config["hmc"]["np"]] if m["finite_np"] else [])


rule hmc:
    """One HMC replica (own seed) of one point."""
    input:
        lambda w: tables_for(w.xf, w.case),
    output:
        "results/hmc/{system}/{case}/xf{xf}/r{r}.json",
    params:
        argv=_hmc_argv,
    log:
        "logs/hmc/{system}/{case}/xf{xf}/r{r}.log",
    benchmark:
        "logs/benchmarks/hmc/{system}/{case}/xf{xf}/r{r}.tsv"
    threads: 1
    resources:
        mem_mb=500,
        runtime=60,
    script:
        "../scripts/hmc_run.py"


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
        runtime=5,
    script:
        "../scripts/hmc_point.py"


rule master:
    """Deterministic master equation, marched to steady state."""
    input:
        lambda w: tables_for(w.xf, w.case),
    output:
        "results/master/{system}/{case}/xf{xf}.json",
    params:
        argv=_master_argv,
    log:
        "logs/master/{system}/{case}/xf{xf}.log",
    benchmark:
        "logs/benchmarks/master/{system}/{case}/xf{xf}.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=30,
    script:
        "../scripts/hmc_run.py"
