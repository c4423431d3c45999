# Stage 5: figures (docs/design.md "Figures"): vector PDF + long-format CSV of every plotted
# number, declared as report() outputs (snakemake --report report.html).

META = dict(
    preset=config["preset"], confinement=config["confinement"], species=config["species"],
    systems=config["systems"], migrate_geometry=config["migrate"]["geometry"], **config["figures"],
)


FIG2 = [r for s in config["figures"]["fig2"]["systems"] for r in figure_records(s, ["A"], XF)]
if config["figures"]["fig2"]["nhat_system"] not in config["figures"]["fig2"]["systems"]:
    FIG2 += figure_records(config["figures"]["fig2"]["nhat_system"], ["A"], [fmt(config["figures"]["fig2"]["nhat_xf"])])
FIG3 = figure_records(config["figures"]["fig3"]["system"], ["A", "B", "C"], [fmt(x) for x in config["figures"]["fig3"]["xf"]])
FIG4 = figure_records(config["figures"]["fig4"]["system"], ["A", "B", "C"], XF)
# fig2's B points: every configured B (system, X_f) of the drawn systems (suspension.source)
FIG2_BI = [dict(system=s, xf=fmt(x), stats=bi_stats(s, fmt(x)))
           for s in config["figures"]["fig2"]["systems"] for x in config["suspension"]["runs"].get(s, [])
           ] if config["figures"]["fig2"]["bi"] else []
# and, with figures.fig2.calibrated, the calibration of each drawn system whose B runs allow one
FIG2_CAL = {s: f"results/suspension/{s}/calibration.json" for s in config["figures"]["fig2"]["systems"]
            if FIG2_BI and config["figures"]["fig2"]["calibrated"] and can_calibrate(s)}
# the figure scripts' shared helpers as inputs: Snakemake's code trigger sees only a rule's own
# script, so an edit to _figs.py (style, captions) or _wf.py would not redraw the figures
FIG_HELPERS = [f"{workflow.basedir}/workflow/scripts/{h}" for h in ("_figs.py", "_wf.py")]
RENDER = f"results/bie/collide/sf/d{fmt(config['figures']['fig1']['render_offset'])}"
RENDER_JSON = f"{RENDER}.json"
RENDER_SNAPSHOTS = f"{RENDER}_snapshots"


rule fig1:
    """(c) v_m(y) of both species, (d) Δ^{ss,ff,sf,fs}(δ), (e) s-f collision at closest approach (pyvista)."""
    input:
        tables=all_tables(),
        migrate=[] if EXTERNAL else expand("results/bie/migrate/{sp}/y{y}.json", sp=SPECIES, y=HEIGHTS),
        render=RENDER_JSON,
        snapshots=RENDER_SNAPSHOTS,
        helpers=FIG_HELPERS,
    output:
        pdf=report("results/fig1.pdf", caption="../report/fig1.rst", category="Figures"),
        csv=report("results/fig1.csv", caption="../report/csv.rst", category="Figure data"),
        png="results/fig1_collision.png",
    params:
        meta=META,
        tables=lambda w, input: os.path.dirname(input.tables[0]),
    log:
        "logs/fig1.log",
    benchmark:
        "logs/benchmarks/fig1.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=20,
    script:
        "../scripts/fig1.py"


rule fig2:
    """(a, b) d̂ vs X_f per system, HMC ± error, master equation and the B points (direct BI
    simulation, figures.fig2.bi); (c, d) n̂ at one X_f."""
    input:
        record_files(FIG2),
        bi=[r["stats"] for r in FIG2_BI],
        calibration=list(FIG2_CAL.values()),
        tables=all_tables() if FIG2_CAL else [],
        helpers=FIG_HELPERS,
    output:
        pdf=report("results/fig2.pdf", caption="../report/fig2.rst", category="Figures"),
        csv=report("results/fig2.csv", caption="../report/csv.rst", category="Figure data"),
        notes=report("results/fig2.notes.txt", caption="../report/notes.rst", category="Figure data"),
    params:
        meta=META,
        records=FIG2,
        bi=FIG2_BI,
        calibrated=list(FIG2_CAL),
        cells=config["master"]["cells"],
        tables_nsub=config["bie"]["nsub"],
    log:
        "logs/fig2.log",
    benchmark:
        "logs/benchmarks/fig2.tsv"
    threads: 1
    resources:
        mem_mb=500,
        runtime=20,
    script:
        "../scripts/fig2.py"


rule fig3:
    """n̂ of stiff and floppy at X_f = 0.01, 0.99 (config), cases A, B, C."""
    input:
        record_files(FIG3),
        helpers=FIG_HELPERS,
    output:
        pdf=report("results/fig3.pdf", caption="../report/fig3.rst", category="Figures"),
        csv=report("results/fig3.csv", caption="../report/csv.rst", category="Figure data"),
        notes=report("results/fig3.notes.txt", caption="../report/notes.rst", category="Figure data"),
    params:
        meta=META,
        records=FIG3,
    log:
        "logs/fig3.log",
    benchmark:
        "logs/benchmarks/fig3.tsv"
    threads: 1
    resources:
        mem_mb=500,
        runtime=20,
    script:
        "../scripts/fig3.py"


rule fig4:
    """Δd̂ of stiff and floppy vs X_f, cases A, B, C."""
    input:
        record_files(FIG4),
        helpers=FIG_HELPERS,
    output:
        pdf=report("results/fig4.pdf", caption="../report/fig4.rst", category="Figures"),
        csv=report("results/fig4.csv", caption="../report/csv.rst", category="Figure data"),
        notes=report("results/fig4.notes.txt", caption="../report/notes.rst", category="Figure data"),
    params:
        meta=META,
        records=FIG4,
    log:
        "logs/fig4.log",
    benchmark:
        "logs/benchmarks/fig4.tsv"
    threads: 1
    resources:
        mem_mb=500,
        runtime=20,
    script:
        "../scripts/fig4.py"


FIG5 = config["figures"]["fig5"]
FIG5_CALIBRATION = calibration_of(types.SimpleNamespace(system=FIG5["system"]))  # [] unless calibrated


rule fig5:
    """d̂_α(t) of B runs (mean ± error over seeds) against the master equation in time from
    their start, with the system's n0 and ξ (its calibration when parameters: calibrated)."""
    input:
        tables=all_tables(),
        series=[f"{d}/series.csv" for ds in FIG5["runs"].values() for d in ds],
        calibration=FIG5_CALIBRATION,
        extra_calibration=[f"results/suspension/{FIG5['system']}/calibration.json"]
        if FIG5["calibrated"] and not FIG5_CALIBRATION else [],
        helpers=FIG_HELPERS,
    output:
        pdf=report("results/fig5.pdf", caption="../report/fig5.rst", category="Figures"),
        csv=report("results/fig5.csv", caption="../report/csv.rst", category="Figure data"),
        notes=report("results/fig5.notes.txt", caption="../report/notes.rst", category="Figure data"),
    params:
        meta=META,
        runs=FIG5["runs"],
        system=FIG5["system"],
        cells=config["master"]["cells"],
        tables=lambda w, input: os.path.dirname(input.tables[0]),
    log:
        "logs/fig5.log",
    benchmark:
        "logs/benchmarks/fig5.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=20,
    script:
        "../scripts/fig5.py"
