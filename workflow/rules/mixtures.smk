# Mixtures of species of any number, stiffness and size (config `mixtures`, e.g. the overlay
# workflow/config/platelets.yaml): each species' shape, migration runs and table, every
# pair's collision runs and tables, the master equation (and one HMC check) per mixture,
# and fig6.  Solver settings are the preset's (bie, migrate, collide, hmc, master).
# Without a `mixtures` section none of these rules exists.

MIX = config.get("mixtures")


def _check_mixtures(m, H):
    """What the schema cannot say: names, fractions, heights and the figure's choices."""
    from hmc.tables import check_names

    names = list(m["species"])
    try:
        check_names(names)
    except ValueError as e:
        config_error("mixtures.species", str(e))
    for s, e in m["species"].items():
        if not 2 * e["radius"] < H:
            config_error(f"mixtures.species.{s}.radius", f"{e['radius']} does not fit the slit (H = {H:.4g})")
        hs = m["heights"].get(s)
        if hs is None:
            config_error("mixtures.heights", f"no heights for species {s!r}")
        bad = [y for y in hs if not e["radius"] < y <= H / 2]
        if bad:
            config_error(f"mixtures.heights.{s}", f"{bad} outside (r, H/2] = ({e['radius']:g}, {H / 2:.4g}]")
    extra = sorted(set(m["heights"]) - set(names))
    if extra:
        config_error("mixtures.heights", f"species not declared: {extra}")
    for p, fr in m["points"].items():
        unknown = sorted(set(fr) - set(names))
        if unknown:
            config_error(f"mixtures.points.{p}", f"species not declared: {unknown}")
        if abs(sum(fr.values()) - 1.0) > 1e-9:
            config_error(f"mixtures.points.{p}", f"fractions sum to {sum(fr.values()):.6g}, not 1")
    if m["vary"] not in names:
        config_error("mixtures.vary", f"{m['vary']!r} is not a declared species {names}")
    if m["profile"] not in m["points"]:
        config_error("mixtures.profile", f"{m['profile']!r} is not a mixtures.points entry")

if MIX:
    MIX_SPECIES = MIX["species"]
    MIX_NAMES = list(MIX_SPECIES)
    MIX_POINTS = MIX["points"]
    MIX_H = contract.slit_width(config["confinement"])
    _check_mixtures(MIX, MIX_H)
    # the pairs simulated: each unordered pair once, in the declared order of its species
    MIX_PAIRS = [(a, b) for i, a in enumerate(MIX_NAMES) for b in MIX_NAMES[i:]]
    MIX_TABLES = "results/mixtures/tables"

    def mix_radius(sp):
        return float(MIX_SPECIES[sp]["radius"])

    def mix_pair_offsets(a, b):
        """The pair's offsets in units of a: mixtures.offsets times (r_a + r_b)/2."""
        scale = 0.5 * (mix_radius(a) + mix_radius(b))
        return [fmt(d * scale) for d in MIX["offsets"]]

    def mix_collide_run(a, b):
        """--x0/--x-end/--far-gap of the pair: collide's settings (units of a for radius-a
        capsules) times the pair's mean radius, so every pair starts at the same relative distance."""
        scale = 0.5 * (mix_radius(a) + mix_radius(b))
        c = config["collide"]
        opts = f"--x0 {fmt(c['x0'] * scale)} --x-end {fmt(c['x_end'] * scale)}"
        return opts + (f" --far-gap {fmt(c['far_gap'] * scale)}" if c.get("far_gap") is not None else "")

    def mix_canonical(a, b):
        """(the simulated pair, the capsule whose Δ is the table of a after b)."""
        return ((a, b), 1) if MIX_NAMES.index(a) <= MIX_NAMES.index(b) else ((b, a), 2)

    def mix_tables(point):
        """The tables a mixture point reads (its species of fraction > 0)."""
        sps = [s for s, x in MIX_POINTS[point].items() if x > 0]
        return [f"{MIX_TABLES}/{contract.MIGRATION.filename(s)}" for s in sps] + [
            f"{MIX_TABLES}/{contract.COLLISION.filename(a + b)}" for a in sps for b in sps
        ]

    MIX_XI_COMPARE = [fmt(x) for x in MIX.get("xi_compare", [])]

    def mix_options(point, xi=None):
        """--fractions/--radii/--n0/--xi of `python -m hmc` for one mixture point (``xi``: instead
        of mixtures.xi)."""
        fr = ",".join(f"{s}={x}" for s, x in MIX_POINTS[point].items())
        radii = ",".join(f"{s}={mix_radius(s)}" for s, x in MIX_POINTS[point].items())
        return (f"--fractions {fr} --radii {radii} --n0 {MIX['n0']} --xi {MIX['xi'] if xi is None else xi} "
                f"--confinement {config['confinement']} --interp {config['hmc']['interp']}")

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

    rule fig6:
        """(a) n̂(y) of every species at mixtures.profile (master lines, HMC points); (b) d̂ of every
        species against the fraction of mixtures.vary (master), with the pure suspension's."""
        input:
            master=expand("results/mixtures/{point}/master.json", point=list(MIX_POINTS)),
            compare=expand("results/mixtures/{point}/master_xi{xi}.json", point=list(MIX_POINTS), xi=MIX_XI_COMPARE),
            hmc=f"results/mixtures/{MIX['profile']}/hmc.json",
            tables=[f"{MIX_TABLES}/{contract.MIGRATION.filename(s)}" for s in MIX_NAMES],
            helpers=FIG_HELPERS,
        output:
            pdf=report("results/fig6.pdf", caption="../report/fig6.rst", category="Figures"),
            csv=report("results/fig6.csv", caption="../report/csv.rst", category="Figure data"),
        params:
            mixtures=MIX,
            points=list(MIX_POINTS),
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
