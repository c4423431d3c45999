# Mixtures of species of any number, stiffness and size (config `mixtures`, e.g. the overlay
# workflow/config/platelets.yaml): each species' shape, migration runs and table, every
# pair's collision runs and tables, the master equation (and one HMC check) per mixture,
# and fig6.  Solver settings are the preset's (bie, migrate, collide, hmc, master).
# Without a `mixtures` section none of these rules exists.

if MIX:
    wildcard_constraints:
        ms=_alt(MIX_NAMES),
        ma=_alt(MIX_NAMES),
        mb=_alt(MIX_NAMES),
        point=_alt(MIX_POINTS),

    rule mix_shape:
        """Steady shape of one capsule of a species (its Ca on its own radius) in unbounded shear."""
        output:
            vtu="results/mixtures/shapes/{ms}.vtu",
            summary="results/mixtures/shapes/{ms}.json",
        params:
            ca=lambda w: MIX_SPECIES[w.ms]["ca"],
            radius=lambda w: mix_radius(w.ms),
            strain=config["shape"]["strain"],
            opts=bie_options("shape"),
        log:
            "logs/mixtures/shape/{ms}.log",
        benchmark:
            "logs/benchmarks/mixtures/shape/{ms}.tsv"
        threads: 1
        resources:
            mem_mb=1000,
            runtime=10,
        shell:
            "python -m bie shear --ca {params.ca} --radius {params.radius} --strain {params.strain} {params.opts} "
            "--threads {threads} --out {output.vtu} --json {output.summary} > {log} 2>&1"

    rule mix_migrate:
        """One capsule of a species held at height y0 (units of a), as rule migrate."""
        input:
            shape="results/mixtures/shapes/{ms}.vtu",
        output:
            "results/mixtures/bie/migrate/{ms}/y{my}.json",
        wildcard_constraints:
            my=r"[0-9.]+",
        params:
            ca=lambda w: MIX_SPECIES[w.ms]["ca"],
            radius=lambda w: mix_radius(w.ms),
            opts=bie_options("migrate"),
            run=stage_options("migrate", ("tol", "window", "transient", "max_strain")),
            geometry=migrate_geometry_options(),
        log:
            "logs/mixtures/migrate/{ms}/y{my}.log",
        benchmark:
            "logs/benchmarks/mixtures/migrate/{ms}/y{my}.tsv"
        threads: 1
        resources:
            mem_mb=1000,
            runtime=15,
        shell:
            "python -m bie migrate --ca {params.ca} --radius {params.radius} --y0 {wildcards.my} {params.geometry} "
            "{params.run} {params.opts} --threads {threads} --shape {input.shape} --out {output} > {log} 2>&1"

    rule mix_migration_table:
        """migration_<species>.csv on the species' accessible region [r, H - r]."""
        input:
            summary="results/mixtures/shapes/{ms}.json",
            runs=lambda w: expand("results/mixtures/bie/migrate/{ms}/y{y}.json", ms=w.ms,
                                  y=[fmt(y) for y in MIX["heights"][w.ms]]),
        output:
            f"{MIX_TABLES}/migration_{{ms}}.csv",
        params:
            ca=lambda w: MIX_SPECIES[w.ms]["ca"],
            confinement=config["confinement"],
            points=config["migrate"]["table_points"],
        log:
            "logs/mixtures/migration_table/{ms}.log",
        threads: 1
        resources:
            mem_mb=500,
            runtime=10,
        shell:
            "python -m bie migration-table --ca {params.ca} --confinement {params.confinement} "
            "--points {params.points} --shape-summary {input.summary} {input.runs} --out {output} > {log} 2>&1"

    rule mix_collide:
        """One collision of a pair of species at offset d (units of a) in unbounded shear, from
        collide.x0 to collide.x_end times the pair's mean radius."""
        input:
            shapes=lambda w: [f"results/mixtures/shapes/{w.ma}.vtu", f"results/mixtures/shapes/{w.mb}.vtu"],
        output:
            "results/mixtures/bie/collide/{ma}-{mb}/d{md}.json",
        wildcard_constraints:
            md=r"[0-9.]+",
        params:
            ca=lambda w: f"{MIX_SPECIES[w.ma]['ca']} {MIX_SPECIES[w.mb]['ca']}",
            radii=lambda w: f"{mix_radius(w.ma)} {mix_radius(w.mb)}",
            run=lambda w: mix_collide_run(w.ma, w.mb),
            opts=bie_options("collide"),
        log:
            "logs/mixtures/collide/{ma}-{mb}/d{md}.log",
        benchmark:
            "logs/benchmarks/mixtures/collide/{ma}-{mb}/d{md}.tsv"
        threads: 1
        resources:
            mem_mb=1000,
            runtime=30,
        shell:
            "python -m bie collide --ca {params.ca} --radii {params.radii} --offset {wildcards.md} {params.run} "
            "{params.opts} --threads {threads} --shapes {input.shapes} --out {output} > {log} 2>&1"

    rule mix_collision_table:
        """collision_<a><b>.csv: Δ of species a after passing b, from the runs of the pair."""
        input:
            lambda w: expand("results/mixtures/bie/collide/{p}/d{d}.json",
                             p="-".join(mix_canonical(w.ma, w.mb)[0]), d=mix_pair_offsets(w.ma, w.mb)),
        output:
            f"{MIX_TABLES}/collision_{{ma}}{{mb}}.csv",
        params:
            capsule=lambda w: mix_canonical(w.ma, w.mb)[1],
        log:
            "logs/mixtures/collision_table/{ma}{mb}.log",
        threads: 1
        resources:
            mem_mb=500,
            runtime=10,
        shell:
            "python -m bie collision-table {input} --capsule {params.capsule} --out {output} > {log} 2>&1"

    rule mix_master:
        """The master equation of one mixture point (case A, n0 and xi of mixtures)."""
        input:
            lambda w: mix_tables(w.point),
        output:
            json="results/mixtures/{point}/master.json",
            csv="results/mixtures/{point}/master_nhat.csv",
        params:
            tables=MIX_TABLES,
            opts=lambda w: mix_options(w.point),
            cells=config["master"]["cells"],
            bins=config["hmc"]["bins"],
        log:
            "logs/mixtures/master/{point}.log",
        threads: 1
        resources:
            mem_mb=1000,
            runtime=20,
        shell:
            "(set -x; python -m hmc master --tables {params.tables} {params.opts} --cells {params.cells} "
            "--bins {params.bins} --out {output.json} --nhat-csv {output.csv}) > {log} 2>&1"

    rule mix_master_xi:
        """The master equation of one mixture point at another ξ (mixtures.xi_compare)."""
        input:
            lambda w: mix_tables(w.point),
        output:
            json="results/mixtures/{point}/master_xi{mxi}.json",
        wildcard_constraints:
            mxi=_alt(MIX_XI_COMPARE) if MIX_XI_COMPARE else "none",
        params:
            tables=MIX_TABLES,
            opts=lambda w: mix_options(w.point, w.mxi),
            cells=config["master"]["cells"],
            bins=config["hmc"]["bins"],
        log:
            "logs/mixtures/master/{point}_xi{mxi}.log",
        threads: 1
        resources:
            mem_mb=1000,
            runtime=20,
        shell:
            "(set -x; python -m hmc master --tables {params.tables} {params.opts} --cells {params.cells} "
            "--bins {params.bins} --out {output.json}) > {log} 2>&1"

    rule mix_hmc:
        """HMC of one mixture point, the check of its master equation (hmc.np, hmc.strain)."""
        input:
            lambda w: mix_tables(w.point),
        output:
            "results/mixtures/{point}/hmc.json",
        params:
            tables=MIX_TABLES,
            opts=lambda w: mix_options(w.point),
            np=MIX.get("hmc_np", config["hmc"]["np"]),
            strain=config["hmc"]["strain"],
            seed=config["hmc"]["seed"],
            obs=config["hmc"]["obs_every"],
            bins=config["hmc"]["bins"],
        log:
            "logs/mixtures/hmc/{point}.log",
        threads: 2
        resources:
            mem_mb=1000,
            runtime=30,
        shell:
            "(set -x; python -m hmc run --tables {params.tables} {params.opts} --np {params.np} "
            "--strain {params.strain} --seed {params.seed} --obs-every {params.obs} --bins {params.bins} "
            "--replicas 4 --threads {threads} --out {output}) > {log} 2>&1"

    if "profile" in MIX:

        rule fig6:
            """(a) n̂(y) of every species at mixtures.profile (master lines, HMC points); (b) d̂ of every
            species against the fraction of mixtures.vary (master), with the pure suspension's."""
            input:
                master=expand("results/mixtures/{point}/master.json", point=list(MIX["points"])),
                compare=expand("results/mixtures/{point}/master_xi{xi}.json", point=list(MIX["points"]), xi=MIX_XI_COMPARE),
                hmc=f"results/mixtures/{MIX['profile']}/hmc.json",
                tables=[f"{MIX_TABLES}/{contract.MIGRATION.filename(s)}" for s in MIX_NAMES],
                helpers=FIG_HELPERS,
            output:
                pdf=report("results/fig6.pdf", caption="../report/fig6.rst", category="Figures"),
                csv=report("results/fig6.csv", caption="../report/csv.rst", category="Figure data"),
            params:
                mixtures=MIX,
                points=list(MIX["points"]),
                xi_compare=MIX_XI_COMPARE,
                preset=config["preset"],
                confinement=config["confinement"],
            log:
                "logs/fig6.log",
            benchmark:
                "logs/benchmarks/fig6.tsv"
            threads: 1
            resources:
                mem_mb=1000,
                runtime=10,
            script:
                "../scripts/fig6.py"

    if "b" in MIX:

        rule fig7:
            """The master equation's d̂ at each point of mixtures.b (at mixtures.xi and xi_compare)
            against the direct suspension's statistics there, with pulls."""
            input:
                master=[f"results/mixtures/{p}/master.json" for p in MIX["b"]],
                compare=[f"results/mixtures/{p}/master_xi{xi}.json" for p in MIX["b"] for xi in MIX_XI_COMPARE],
                stats=[MIX["b"][p]["stats"] for p in MIX["b"]],
                helpers=FIG_HELPERS,
            output:
                pdf=report("results/fig7.pdf", caption="../report/fig7.rst", category="Figures"),
                csv=report("results/fig7.csv", caption="../report/csv.rst", category="Figure data"),
                notes=report("results/fig7.notes.txt", caption="../report/notes.rst", category="Figure data"),
            params:
                mixtures=MIX,
                points=list(MIX["b"]),
                fractions={p: MIX_POINTS[p] for p in MIX["b"]},
                xi_compare=MIX_XI_COMPARE,
                preset=config["preset"],
                confinement=config["confinement"],
            log:
                "logs/fig7.log",
            benchmark:
                "logs/benchmarks/fig7.tsv"
            threads: 1
            resources:
                mem_mb=1000,
                runtime=10,
            script:
                "../scripts/fig7.py"
