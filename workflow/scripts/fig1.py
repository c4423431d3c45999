"""Fig. 1: (c) isolated-capsule v_m(y) of both species, (d) Δ^{ss,ff,sf,fs}(δ) from the tables,
(e) the stiff and floppy capsules at closest approach in an s–f collision (pyvista, off-screen)."""
import csv
import glob
import os

from _wf import Log, atomic_savefig, read_json, write_rows

sm = snakemake  # noqa: F821
log = Log(sm.log[0], "fig1").redirect_stderr()

import _figs as F  # noqa: E402
from _figs import plt  # noqa: E402
import numpy as np  # noqa: E402

meta = sm.params.meta
tables = sm.params.tables
H = 2.0 / meta["confinement"]


def read_table(name, cols):
    with open(os.path.join(tables, name)) as fh:
        r = list(csv.DictReader(fh))
    return [float(x[cols[0]]) for x in r], [float(x[cols[1]]) for x in r]


def closest_frame(snapdir, summary):
    """Snapshot (one VTU per frame holding both capsules, or a pair of VTUs) at the smallest gap."""
    import pyvista as pv

    key = summary.get("closest_snapshot")
    files = sorted(glob.glob(os.path.join(snapdir, "**", "*.vtu"), recursive=True))
    if not files:
        raise FileNotFoundError(f"no VTU snapshots in {snapdir}")
    if key:
        files = [f for f in files if os.path.basename(f).startswith(str(key))] or files
    best, best_gap = None, np.inf
    for f in files:
        m = pv.read(f)
        parts = m.connectivity().split_bodies() if m.n_cells else []
        if len(parts) != 2:
            continue
        a, b = (np.asarray(p.points) for p in parts)
        gap = np.min(np.linalg.norm(a[:, None, :] - b[None, :, :], axis=-1))
        if gap < best_gap:
            best, best_gap = (parts[0], parts[1], f), gap
    if best is None:
        raise ValueError(f"no snapshot in {snapdir} holds two capsules")
    return best, best_gap


def render(snapdir, summary, png):
    import pyvista as pv

    pv.OFF_SCREEN = True
    (a, b, f), gap = closest_frame(snapdir, summary)
    # label the bodies: the stiff capsule is the less deformed one (capsule 1 of the pair run)
    if np.ptp(np.asarray(a.points)[:, 0]) > np.ptp(np.asarray(b.points)[:, 0]):
        a, b = b, a
    p = pv.Plotter(off_screen=True, window_size=(900, 600))
    p.set_background("white")
    p.add_mesh(a, color=F.COLOR["s"], smooth_shading=True, show_edges=True, edge_color="0.3", line_width=0.3)
    p.add_mesh(b, color=F.COLOR["f"], smooth_shading=True, show_edges=True, edge_color="0.3", line_width=0.3)
    p.view_xy()
    p.camera.zoom(1.3)
    p.screenshot(png)
    p.close()
    return f, gap


rows = []
fig, axes = plt.subplots(1, 3, figsize=(9.0, 2.8), gridspec_kw=dict(width_ratios=[1, 1, 1.1]))
ax = axes[0]
for sp in ("s", "f"):
    y, v = read_table(f"migration_{sp}.csv", ("y", "vm"))
    ax.plot(np.array(y) / H, v, "o-", ms=2.5, color=F.COLOR[sp], label=F.species_label(meta, sp))
    rows += [["c", "vm", "bie", "", "", sp, "", "y/H", yy / H, vv, 0.0] for yy, vv in zip(y, v)]
ax.axhline(0, color="0.5", lw=0.6)
ax.set_xlabel(r"wall-normal position $y/H$ (–)")
ax.set_ylabel(r"isolated migration velocity $v_m/(\dot\gamma a)$ (–)")
ax.set_title(f"(c) wall-induced migration, $2a/H$ = {meta['confinement']:g}")
ax.set_xlim(0, 1)
ax.legend()
ax = axes[1]
names = {"ss": "s–s", "ff": "f–f", "sf": "s–f (stiff's)", "fs": "f–s (floppy's)"}
for p in ("ss", "ff", "sf", "fs"):
    d, D = read_table(f"collision_{p}.csv", ("delta", "Delta"))
    ax.plot(d, D, "o-", ms=2.5, color=F.PAIR_COLOR[p], label=rf"$\Delta^{{{p}}}$, {names[p]}")
    rows += [["d", "Delta", "bie", "", "", p, "", "delta", dd, DD, 0.0] for dd, DD in zip(d, D)]
ax.set_xlabel(r"initial offset $\delta/a$ (–)")
ax.set_ylabel(r"cross-stream displacement $\Delta/a$ (–)")
ax.set_title("(d) pair-collision displacement")
ax.legend()
ax = axes[2]
summary = read_json(sm.input.render)
frame, gap = render(sm.input.snapshots, summary, sm.output.png)
img = plt.imread(sm.output.png)
ax.imshow(img)
ax.set_axis_off()
ax.grid(False)
ax.set_title(rf"(e) s–f collision, $\delta$ = {meta['fig1']['render_offset']:g}$a$, closest approach "
             rf"(gap {gap:.2f}$a$); blue stiff, red floppy", fontsize=6.5)
rows.append(["e", "min_gap", "bie", "", "", "sf", "", "delta", float(meta["fig1"]["render_offset"]), float(gap), 0.0])
fig.tight_layout()
atomic_savefig(fig, sm.output.pdf, dpi=300)
write_rows(sm.output.csv, F.HEADER, rows)
log(f"wrote {sm.output.pdf} ({len(rows)} rows), rendering from {frame}")
