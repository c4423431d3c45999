# Stage 1-3: bie boundary-integral runs and the tables (DESIGN.md "Tables").
# Every job runs one bie CLI command; numba gets --threads {threads}.
# The bie CLIs write their outputs atomically and exit non-zero on failure, so
# a failed job leaves no partial output (Snakemake also deletes what is there).

BIE = "python -m bie"


def _common(stage, *path):
    """Solver options of one job: bie defaults, then the stage's per-job overrides."""
    return (
        f"--nsub {setting(stage, 'nsub', *path)} --dt-factor {setting(stage, 'dt_factor', *path)} "
        f"--scheme {config['bie']['scheme']} --order {config['bie']['order']}"
    )


rule shape:
    """Steady shape of one capsule (per Ca) in unbounded shear: VTU + JSON summary."""
    output:
        vtu="results/shapes/Ca{ca}.vtu",
        summary="results/shapes/Ca{ca}.json",
    params:
        ca=lambda w: CA_BY_NAME[w.ca],
        strain=config["shape"]["strain"],
        opts=_common("shape"),
    log:
        "logs/shape/Ca{ca}.log",
    benchmark:
        "logs/benchmarks/shape/Ca{ca}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=30,
    shell:
        "{BIE} shear --ca {params.ca} --strain {params.strain} {params.opts} --threads {threads} "
        "--out {output.vtu} --json {output.summary} > {log} 2>&1"


rule migrate:
    """One capsule of one species at height y0 above one wall: migration velocity v_w(y0)."""
    input:
        shape=lambda w: shape_of(w.sp),
    output:
        "results/bie/migrate/{sp}/y{y}.json",
    params:
        ca=lambda w: CA[w.sp],
        strain=lambda w: setting("migrate", "strain", w.y),
        opts=lambda w: _common("migrate", w.y),
    log:
        "logs/migrate/{sp}/y{y}.log",
    benchmark:
        "logs/benchmarks/migrate/{sp}/y{y}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=120,
    shell:
        "{BIE} migrate --ca {params.ca} --y0 {wildcards.y} --strain {params.strain} {params.opts} "
        "--threads {threads} --shape {input.shape} --out {output} > {log} 2>&1"


rule migration_table:
    """migration_<sp>.csv (columns y,vm) across the slit from the single-wall runs."""
    input:
        summary=lambda w: shape_of(w.sp).replace(".vtu", ".json"),
        runs=expand("results/bie/migrate/{{sp}}/y{y}.json", y=HEIGHTS),
    output:
        "results/tables/migration_{sp}.csv",
    params:
        ca=lambda w: CA[w.sp],
        confinement=config["confinement"],
    log:
        "logs/migration_table/{sp}.log",
    benchmark:
        "logs/benchmarks/migration_table/{sp}.tsv"
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    shell:
        "{BIE} migration-table --ca {params.ca} --confinement {params.confinement} "
        "--shape-summary {input.summary} {input.runs} --out {output} > {log} 2>&1"


rule collide:
    """One pair collision (pair of species, initial offset d) in unbounded shear: Δ of both."""
    input:
        shapes=lambda w: [shape_of(w.pair[0]), shape_of(w.pair[1])],
    output:
        json="results/bie/collide/{pair}/d{d}.json",
        snapshots=directory("results/bie/collide/{pair}/d{d}_snapshots"),
    params:
        ca=lambda w: f"{CA[w.pair[0]]} {CA[w.pair[1]]}",
        strain=lambda w: setting("collide", "strain", w.pair, w.d),
        opts=lambda w: _common("collide", w.pair, w.d),
    log:
        "logs/collide/{pair}/d{d}.log",
    benchmark:
        "logs/benchmarks/collide/{pair}/d{d}.tsv"
    threads: 1
    resources:
        mem_mb=1500,
        runtime=240,
    shell:
        "{BIE} collide --ca {params.ca} --offset {wildcards.d} --strain {params.strain} {params.opts} "
        "--threads {threads} --shapes {input.shapes} --out {output.json} --snapshots {output.snapshots} > {log} 2>&1"


rule collision_table:
    """collision_<a><b>.csv and collision_<b><a>.csv (columns delta,Delta) from one pair's runs.

    For the s-f pair one set of runs gives both tables (stiff's Δ in sf, floppy's in fs);
    for a homogeneous pair both names are the same file.
    """
    input:
        lambda w: expand("results/bie/collide/{p}/d{d}.json", p=canonical_pair(w.a, w.b), d=OFFSETS),
    output:
        ab="results/tables/collision_{a}{b}.csv",
        ba="results/tables/collision_{b}{a}.csv",
    params:
        pair=lambda w: canonical_pair(w.a, w.b),
    log:
        "logs/collision_table/{a}{b}.log",
    benchmark:
        "logs/benchmarks/collision_table/{a}{b}.tsv"
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    shell:
        "(set -e; p={params.pair}; r=${{p:1:1}}${{p:0:1}}; "
        "{BIE} collision-table {input} --pair $p --out results/tables/collision_$p.csv; "
        "if [ $r != $p ]; then {BIE} collision-table {input} --pair $r --out results/tables/collision_$r.csv; fi"
        ") > {log} 2>&1"
