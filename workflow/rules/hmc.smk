# Stage 4: the margination model (hmc) on the tables: HMC replicas, their combination,
# and the deterministic master equation, per system (n0, ξ) × case × X_f.


def _point_params(w):
    s = config["systems"][w.system]
    return dict(
        tables=TABLES, species=required_species(w.xf, w.case), xf=float(w.xf), case=w.case,
        n0=s["n0"], xi=s["xi"], confinement=config["confinement"], interp=config["hmc"]["interp"],
    )


rule hmc:
    """One HMC replica (own seed) of one point."""
    input:
        lambda w: tables_for(w.xf, w.case),
    output:
        "results/hmc/{system}/{case}/xf{xf}/r{r}.json",
    params:
        **{k: (lambda w, k=k: _point_params(w)[k]) for k in
           ("tables", "species", "xf", "case", "n0", "xi", "confinement", "interp")},
        np=config["hmc"]["np"],
        strain=float(config["hmc"]["strain"]),
        obs_every=config["hmc"]["obs_every"],
        bins=config["hmc"]["bins"],
        seed=lambda w: hmc_seed(w.system, w.case, w.xf, w.r),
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
    """The replicas of one point combined (mean, batch-means error)."""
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
        **{k: (lambda w, k=k: _point_params(w)[k]) for k in
           ("tables", "species", "xf", "case", "n0", "xi", "confinement", "interp")},
        cells=config["master"]["cells"],
        n_particles=config["hmc"]["np"] if config["master"]["finite_np"] else None,
        bins=config["hmc"]["bins"],
    log:
        "logs/master/{system}/{case}/xf{xf}.log",
    benchmark:
        "logs/benchmarks/master/{system}/{case}/xf{xf}.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=30,
    script:
        "../scripts/master_run.py"
