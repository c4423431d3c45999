"""Fig. 2: d̂ of both species against X_f (HMC ± error, master equation, and the B points of the
direct BI simulation, hmc bi-stats JSONs, squares, open where their error is unreliable) for each system;
n̂ = n/n0 of stiff and floppy at one X_f (n0 the species' mean density over the whole slit, as
the JSONs carry it: mean H/(H − 2a) over the accessible region).  Reads hmc_point / master JSON,
draws, writes PDF, CSV and notes: under the figure a caption of what the marks are, in the notes
file (``results/fig2.notes.txt``) the rest.  HMC points flagged ``error_reliable: false`` are drawn
open and named in the notes; the CSV carries the flag, the burn-in fraction and, where the
master JSON has it, the master equation's grid error (``dhat_grid_err``) as its ``err``.  A
master-equation point whose symmetric steady state was unstable (``symmetry_broken: true``: the
stable, symmetry-broken state is drawn) is marked with a cross and named in the notes, and
its CSV rows carry ``symmetry_broken`` in the ``reliable`` column (empty otherwise) and the
symmetric state's d̂ as an extra row (method ``master_symmetric``).  With figures.fig2.calibrated,
each drawn system with a calibration to its B statistics (rule calibrate) also gets the master
equation with the calibrated n0 and xi (dotted; CSV method ``master_calibrated``), and the notes
give, for every B point at an X_f not used in the fit, its distance from that curve in B errors
(the model's prediction tested)."""
import os

from _wf import Log, read_json

sm = snakemake  # noqa: F821
log = Log(sm.log[0], "fig2").redirect_stderr()

import _figs as F  # noqa: E402
import numpy as np  # noqa: E402
from _figs import plt  # noqa: E402
from margio.tables import SPECIES  # noqa: E402

meta = sm.params.meta
pts = F.points(sm.params.records)
systems = meta["fig2"]["systems"]
nsys, nsx = meta["fig2"]["nhat_system"], float(meta["fig2"]["nhat_xf"])
rows, drawn, broken = [], {}, set()
bi = [(r, read_json(f)) for r, f in zip(sm.params.bi, sm.input.bi)]
calib = {s: read_json(f) for s, f in zip(sm.params.calibrated, sm.input.calibration)}
tables = None
if calib:
    from hmc import calibrate as cal
    from hmc import tables as tb

    tables = tb.load_tables(os.path.dirname(sm.input.tables[0]), meta["confinement"], species=SPECIES)
cal_notes = []


# d̂ panels on top, one legend for them in a row of its own (per-panel legends overlap), n̂ below
ncols = max(2, len(systems))
fig = plt.figure(figsize=(7.0, 7.2))
grid = fig.add_gridspec(3, ncols, height_ratios=[1.0, 0.36, 1.0])
axes = np.array([[fig.add_subplot(grid[r, c]) for c in range(ncols)] for r in (0, 2)])
legend_ax = fig.add_subplot(grid[1, :])
legend_ax.axis("off")
for k, system in enumerate(systems):
    ax = axes[0, k]
    sysm = F.system_parameters(meta, pts, system)
    xfs = sorted({x for (s, c, x) in pts if s == system and c == "A"})
    for sp in SPECIES:
        ser = F.dhat_series(pts, system, "A", sp, xfs)
        x, d, e, m, h = zip(*ser)
        F.errorbar_flagged(ax, x, d, e, [p["error_reliable"] for p in h], f"{F.species_label(meta, sp)}, HMC",
                           fmt="o", color=F.COLOR[sp], capsize=2)
        ax.plot(x, m, "-", color=F.COLOR[sp], alpha=0.8, label=f"{F.species_label(meta, sp)}, master eq.")
        xb = [(xi, mi) for xi, _, _, mi, _ in ser if pts[(system, "A", xi)][1].get("symmetry_broken")]
        if xb:
            ax.plot(*zip(*xb), "x", color=F.COLOR[sp], ms=6,
                    label=f"{F.species_label(meta, sp)}, master eq.: symmetric state unstable")
        for xi, di, ei, mi, hi in ser:
            drawn[(system, "A", xi)] = hi
            mp = pts[(system, "A", xi)][1]
            rows.append([f"{'abcd'[k]}", "dhat", "HMC", system, "A", sp, xi, "xf", xi, di, ei] + F.hmc_flags(hi))
            rows.append([f"{'abcd'[k]}", "dhat", "master", system, "A", sp, xi, "xf", xi, mi,
                         F.master_grid_err(mp, sp)] + F.master_flags(mp))
            if mp.get("symmetry_broken"):
                broken.add((system, xi))
                sym = mp.get("symmetric", {}).get("dhat", {})
                if sp in sym:
                    rows.append([f"{'abcd'[k]}", "dhat", "master_symmetric", system, "A", sp, xi, "xf", xi,
                                 sym[sp], ""] + F.master_flags(mp))
    for sp in SPECIES:  # B: the direct BI simulation of the suspension
        bp = [(float(r["xf"]), b) for r, b in bi if r["system"] == system and sp in b["dhat"]]
        if bp:
            x = [xi for xi, _ in bp]
            F.errorbar_flagged(ax, x, [b["dhat"][sp] for _, b in bp], [b["dhat_err"][sp] for _, b in bp],
                               [b["error_reliable"] for _, b in bp], f"{F.species_label(meta, sp)}, BI (B)",
                               fmt="s", ms=4.5, color=F.COLOR[sp], capsize=2, zorder=3)
        for xi, b in bp:
            rows.append([f"{'abcd'[k]}", "dhat", "BI", system, "A", sp, xi, "xf", xi, b["dhat"][sp],
                         b["dhat_err"][sp]] + F.bi_flags(b))
    if system in calib:  # the model calibrated to the B points, and its prediction at the others
        c = calib[system]
        n0c, xic = cal.parameters(c)
        own = [b for r, b in bi if r["system"] == system]
        model = {x: cal.model_dhat(tables, x, xic, n0c, sm.params.cells)
                 for x in sorted(set(xfs) | {float(b["xf"]) for b in own})}
        for sp in SPECIES:
            xm = [x for x in xfs if sp in model[x]]
            ax.plot(xm, [model[x][sp] for x in xm], ":", color=F.COLOR[sp], lw=1.2,
                    label=f"{F.species_label(meta, sp)}, master eq. calibrated to B")
            rows += [[f"{'abcd'[k]}", "dhat", "master_calibrated", system, "A", sp, x, "xf", x,
                      model[x][sp], "", "", ""] for x in xm]
        cal_notes.append(F.calibration_note(system, c, cal.pulls(c, own, model)))
    ax.set_xlabel(r"floppy number fraction $X_f$")
    ax.set_ylabel(r"$\hat d = 2\bar d/H$ (–)")
    ax.set_title(f"({'ab'[k]}) $\\phi_v$ = {sysm['phi_v']:g}: $n_0$ = {sysm['n0']:g} $a^{{-2}}$, "
                 f"$\\xi$ = {sysm['xi']:g}, $2a/H$ = {meta['confinement']:g}")
    ax.set_xlim(-0.03, 1.03)
# one legend of every kind drawn in the d̂ panels (the points fill the panels; a legend inside
# hides some)
kinds = {}
for ax in axes[0, :len(systems)]:
    for handle, label in zip(*ax.get_legend_handles_labels()):
        kinds.setdefault(label, handle)
legend_ax.legend(list(kinds.values()), list(kinds.keys()), loc="center", ncol=3, fontsize=5.5,
                 frameon=False)
h, m = pts[(nsys, "A", nsx)]
drawn[(nsys, "A", nsx)] = h
H = h["H"]
for k, sp in enumerate(SPECIES):
    ax = axes[1, k]
    yh = F.y_over_H(h["nhat"]["y"], H)
    F.errorbar_flagged(ax, yh, h["nhat"][sp], h["nhat"][sp + "_err"], bool(h["error_reliable"]),
                       f"{F.species_label(meta, sp)}, HMC", fmt="o", ms=2.5, color=F.COLOR[sp], capsize=1.5)
    ym = F.y_over_H(m["nhat"]["y"], H)
    ax.plot(ym, m["nhat"][sp], "-", color="k", lw=1.0, label="master eq.")
    ax.axhline(F.nhat_mean_accessible(H), color="0.5", lw=0.6, ls=":", label=r"uniform over $a \leq y \leq H - a$")
    for y, v, e in zip(yh, h["nhat"][sp], h["nhat"][sp + "_err"]):
        rows.append(["cd"[k], "nhat", "HMC", nsys, "A", sp, nsx, "y/H", y, v, e] + F.hmc_flags(h))
    for y, v in zip(ym, m["nhat"][sp]):
        rows.append(["cd"[k], "nhat", "master", nsys, "A", sp, nsx, "y/H", y, v, ""] + F.master_flags(m))
    ax.set_xlabel(r"wall-normal position $y/H$ (–)")
    ax.set_ylabel(rf"$\hat n_{sp}(y) = n_{sp}/n_0^{sp}$ (–)")
    ax.set_title(f"({'cd'[k]}) {meta['species'][sp]['label']}, $X_f$ = {nsx:g}, $\\phi_v$ = "
                 f"{meta['systems'][nsys]['phi_v']:g}")
    ax.set_xlim(0, 1)
    ax.legend(loc="upper center")
for ax in axes[1, 2:]:
    ax.set_visible(False)
fig.suptitle(f"Mean distance from the centreline and density profiles ({meta['preset']} preset)", fontsize=8)
extra = ""
if broken:
    extra = ("Crosses: the master equation's symmetric steady state is unstable there; the stable, "
             "symmetry-broken state is drawn (" + "; ".join(f"{b} $X_f$ = {x:g}" for b, x in sorted(broken)) + ").")
extra = " ".join(t for t in (extra, F.bi_note([b for _, b in bi], sm.params.tables_nsub), *cal_notes) if t)
# under the figure only what its marks are; the rest goes to the notes file
unreliable = any(not p["error_reliable"] for p in drawn.values()) or any(not b["error_reliable"] for _, b in bi)
caption = " ".join(t for t in (
    F.OPEN_CAPTION if unreliable else "",
    "Crosses: the symmetric steady state is unstable; the stable state is drawn." if broken else "",
    F.bi_caption([b for _, b in bi]),
    "Dotted: the master equation calibrated to the B points." if cal_notes else "") if t)
F.finish(fig, sm, rows, drawn, log, extra, caption=caption)
