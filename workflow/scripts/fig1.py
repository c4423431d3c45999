"""Fig. 1: (c) isolated-capsule v_m(y) of both species, (d) Δ^{ss,ff,sf,fs}(δ) from the tables,
(e) the stiff and floppy capsules at closest approach in an s–f collision (pyvista, off-screen)."""
import csv
import os

from _wf import Log, atomic_savefig, read_json, write_rows

sm = snakemake  # noqa: F821
log = Log(sm.log[0], "fig1").redirect_stderr()

import _figs as F  # noqa: E402
from _figs import plt  # noqa: E402
import numpy as np  # noqa: E402
from margio.tables import FLOPPY, PAIRS, SPECIES, STIFF, slit_width  # noqa: E402

meta = sm.params.meta
tables = sm.params.tables
H = slit_width(meta["confinement"])


def read_table(name, cols):
    with open(os.path.join(tables, name)) as fh:
        r = list(csv.DictReader(fh))
    return [float(x[cols[0]]) for x in r], [float(x[cols[1]]) for x in r]


def closest_frame(snapdir, summary):
    """The snapshot (both surfaces in one VTU) nearest in strain to the smallest gap of the run."""
    import xml.etree.ElementTree as ET

    import pyvista as pv

    traj = summary["trajectory"]
    k = int(np.argmin(traj["gap"]))
    t_min, gap = traj["strain"][k], traj["gap"][k]
    pvd = os.path.join(snapdir, "series.pvd")
    sets = [(float(e.get("timestep")), e.get("file")) for e in ET.parse(pvd).iter("DataSet")]
    t, f = min(sets, key=lambda e: abs(e[0] - t_min))
    m = pv.read(os.path.join(snapdir, f))
    n = m.n_cells // 2  # capsule 1's triangles first, then capsule 2's (same mesh level)
    return m.extract_cells(range(n)), m.extract_cells(range(n, m.n_cells)), t, gap


def render(snapdir, summary, png):
    import pyvista as pv

    pv.OFF_SCREEN = True
    a, b, t, gap = closest_frame(snapdir, summary)  # a: capsule 1 (stiff), b: capsule 2 (floppy)
    p = pv.Plotter(off_screen=True, window_size=(900, 600))
    p.set_background("white")
    for m, sp in ((a, STIFF), (b, FLOPPY)):
        p.add_mesh(m.extract_surface(algorithm=None), color=F.COLOR[sp], smooth_shading=True, show_edges=True,
                   edge_color="#333333", line_width=0.4)
    p.view_xy()  # flow x to the right, gradient y up, looking along the vorticity axis
    p.camera.zoom(1.4)
    p.screenshot(png)
    p.close()
    return t, gap


GEOMETRY = meta.get("migrate_geometry", "superposed")
RUN_LABEL = {"slit": r"BI runs in the slit $v_m(y_0)$", "superposed": r"BI runs, one wall $v_w(y_0)$"}
TABLE_LABEL = {"slit": "slit table (slit runs)", "superposed": "slit table (two walls superposed)"}

rows = []
fig, axes = plt.subplots(1, 3, figsize=(9.0, 2.8), gridspec_kw=dict(width_ratios=[1, 1, 1.1]))
ax = axes[0]
for sp in SPECIES:
    y, v = read_table(f"migration_{sp}.csv", ("y", "vm"))
    ax.plot(np.array(y) / H, v, "-", color=F.COLOR[sp], label=f"{F.species_label(meta, sp)}: {TABLE_LABEL[GEOMETRY]}")
    rows += [["c", "vm", "bie", "", "", sp, "", "y/H", yy / H, vv, 0.0] for yy, vv in zip(y, v)]
    runs = [read_json(f) for f in sm.input.migrate if f"/migrate/{sp}/" in f]
    if runs:
        y0 = np.array([r["y_mean"] for r in runs])
        vw = np.array([r["vm"] for r in runs])
        ax.plot(y0 / H, vw, "o", mfc="white", color=F.COLOR[sp], ms=3.5,
                label=f"{meta['species'][sp]['label']}: {RUN_LABEL[GEOMETRY]}")
        name = "vm_slit_run" if GEOMETRY == "slit" else "vw_one_wall"
        rows += [["c", name, "bie", "", "", sp, "", "y/H", a / H, b, 0.0] for a, b in zip(y0, vw)]
ax.axhline(0, color="0.5", lw=0.6)
ax.set_xlabel(r"wall-normal position $y/H$ (–)")
ax.set_ylabel(r"isolated migration velocity $v_m/(\dot\gamma a)$ (–)")
ax.set_title(f"(c) wall-induced migration, $2a/H$ = {meta['confinement']:g}\n"
             f"(migrate.geometry: {GEOMETRY})")
ax.set_xlim(0, 1)
ax.legend()
ax = axes[1]
names = dict(zip(PAIRS, (f"{STIFF}–{STIFF}", f"{FLOPPY}–{FLOPPY}", f"{STIFF}–{FLOPPY} (stiff's)",
                         f"{FLOPPY}–{STIFF} (floppy's)")))
for p in PAIRS:
    d, D = read_table(f"collision_{p}.csv", ("delta", "Delta"))
    ax.plot(d, D, "o-", ms=2.5, color=F.PAIR_COLOR[p], label=rf"$\Delta^{{{p}}}$, {names[p]}")
    rows += [["d", "Delta", "bie", "", "", p, "", "delta", dd, DD, 0.0] for dd, DD in zip(d, D)]
ax.set_xlabel(r"initial offset $\delta/a$ (–)")
ax.set_ylabel(r"cross-stream displacement $\Delta/a$ (–)")
ax.set_title("(d) pair-collision displacement")
ax.legend()
ax = axes[2]
summary = read_json(sm.input.render)
t_close, gap = render(sm.input.snapshots, summary, sm.output.png)
img = plt.imread(sm.output.png)
ax.imshow(img)
ax.set_axis_off()
ax.grid(False)
ax.set_title(rf"(e) s–f collision at $\delta$ = {meta['fig1']['render_offset']:g}$a$, closest approach" "\n"
             rf"($\dot\gamma t$ = {t_close:.1f}, gap {gap:.2f}$a$): stiff blue, floppy red;" "\n"
             r"view along the vorticity $z$; flow $x$ to the right, gradient $y$ up")
rows.append(["e", "min_gap", "bie", "", "", STIFF + FLOPPY, "", "delta", float(meta["fig1"]["render_offset"]), float(gap), 0.0])
fig.tight_layout()
atomic_savefig(fig, sm.output.pdf, dpi=300)
write_rows(sm.output.csv, F.HEADER, [r + F.NO_FLAGS for r in rows])  # bie rows: no HMC flags
log(f"wrote {sm.output.pdf} ({len(rows)} rows), rendering at strain {t_close:.2f}, gap {gap:.3f}")
