# Stage 1-3: bie boundary-integral runs and the tables (docs/design.md "Tables").
# Every job runs one `python -m bie` command; numba gets --threads {threads}.
# The bie CLIs write their outputs atomically and exit non-zero on failure, so
# a failed job leaves no partial output (Snakemake also deletes what is there).
# Options are built in common.smk (bie_options, stage_options, collide_options).


rule shape:
    """Steady shape of one capsule (per Ca) in unbounded shear: VTU + JSON summary."""
    output:
        vtu="results/shapes/Ca{ca}.vtu",
        summary="results/shapes/Ca{ca}.json",
    params:
        ca=lambda w: CA_BY_NAME[w.ca],
        strain=config["shape"]["strain"],
        opts=bie_options("shape"),
    log:
        "logs/shape/Ca{ca}.log",
    benchmark:
        "logs/benchmarks/shape/Ca{ca}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    shell:
        "python -m bie shear --ca {params.ca} --strain {params.strain} {params.opts} --threads {threads} "
        "--out {output.vtu} --json {output.summary} > {log} 2>&1"


rule migrate:
    """One capsule of one species held at height y0: above one wall (migrate.geometry
    superposed: v_w(y0)) or in the periodic slit (slit: v_m(y0) itself)."""
    input:
        shape=lambda w: shape_of(w.sp),
    output:
        "results/bie/migrate/{sp}/y{y}.json",
    params:
        ca=lambda w: CA[w.sp],
        opts=lambda w: bie_options("migrate", w.y),
        run=lambda w: stage_options("migrate", ("tol", "window", "transient", "max_strain"), w.y),
        geometry=migrate_geometry_options(),
    log:
        "logs/migrate/{sp}/y{y}.log",
    benchmark:
        "logs/benchmarks/migrate/{sp}/y{y}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=15,
    shell:
        "python -m bie migrate --ca {params.ca} --y0 {wildcards.y} {params.geometry} {params.run} {params.opts} "
        "--threads {threads} --shape {input.shape} --out {output} > {log} 2>&1"


rule migration_table:
    """migration_<sp>.csv (columns y,vm) across the slit (bie migration-table): far-field fit
    of the single-wall runs with the two walls superposed, or, from slit runs, the runs
    themselves mirrored about H/2."""
    input:
        summary=lambda w: shape_of(w.sp).replace(".vtu", ".json"),
        runs=expand("results/bie/migrate/{{sp}}/y{y}.json", y=HEIGHTS),
    output:
        "results/tables/migration_{sp}.csv",
    params:
        ca=lambda w: CA[w.sp],
        confinement=config["confinement"],
        points=config["migrate"]["table_points"],
    log:
        "logs/migration_table/{sp}.log",
    benchmark:
        "logs/benchmarks/migration_table/{sp}.tsv"
    threads: 1
    resources:
        mem_mb=500,
        runtime=10,
    shell:
        "python -m bie migration-table --ca {params.ca} --confinement {params.confinement} --points {params.points} "
        "--shape-summary {input.summary} {input.runs} --out {output} > {log} 2>&1"


rule collide:
    """One pair collision (pair of species, initial offset d) in unbounded shear: Δ of both."""
    input:
        shapes=lambda w: [shape_of(w.pair[0]), shape_of(w.pair[1])],
    output:
        json="results/bie/collide/{pair}/d{d}.json",
    params:
        opts=collide_options,
    log:
        "logs/collide/{pair}/d{d}.log",
    benchmark:
        "logs/benchmarks/collide/{pair}/d{d}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=30,
    shell:
        "python -m bie collide {params.opts} --threads {threads} --shapes {input.shapes} "
        "--out {output.json} > {log} 2>&1"


# The stiff-floppy collision that fig1 renders is the same job with a ParaView series of both
# surfaces (.pvd + one VTU per output time) written beside its JSON.
rule collide_render:
    """collide for the stiff-floppy pair at figures.fig1.render_offset, with the snapshot series for fig1."""
    input:
        shapes=[shape_of(contract.STIFF), shape_of(contract.FLOPPY)],
    output:
        json="results/bie/collide/{pair}/d{d}.json",
        snapshots=directory("results/bie/collide/{pair}/d{d}_snapshots"),
    wildcard_constraints:
        pair=contract.STIFF + contract.FLOPPY,
        d=fmt(config["figures"]["fig1"]["render_offset"]).replace(".", r"\."),
    params:
        opts=collide_options,
    log:
        "logs/collide/{pair}/d{d}.log",
    benchmark:
        "logs/benchmarks/collide/{pair}/d{d}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=30,
    shell:
        "python -m bie collide {params.opts} --threads {threads} --shapes {input.shapes} "
        "--out {output.json} --snapshots {output.snapshots}/series.pvd > {log} 2>&1"


ruleorder: collide_render > collide


rule collision_table:
    """collision_<a><b>.csv and collision_<b><a>.csv (columns delta,Delta) from one pair's runs.

    For the s-f pair one set of runs gives both tables (stiff's Δ in sf, floppy's in fs);
    for a homogeneous pair both names are the same file, written once.
    """
    input:
        lambda w: expand("results/bie/collide/{p}/d{d}.json", p=canonical_pair(w.a, w.b), d=OFFSETS),
    output:
        ab="results/tables/collision_{a}{b}.csv",
        ba="results/tables/collision_{b}{a}.csv",
    log:
        "logs/collision_table/{a}{b}.log",
    benchmark:
        "logs/benchmarks/collision_table/{a}{b}.tsv"
    threads: 1
    resources:
        mem_mb=500,
        runtime=10,
    shell:
        "(python -m bie collision-table {input} --pair {wildcards.a}{wildcards.b} --out {output.ab} && "
        "if [ {output.ba} != {output.ab} ]; then "
        "python -m bie collision-table {input} --pair {wildcards.b}{wildcards.a} --out {output.ba}; fi"
        ") > {log} 2>&1"
