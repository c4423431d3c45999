"""Plotting helpers shared by the figure scripts (matplotlib, vector PDF, long-format CSV)."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from _wf import read_json  # noqa: E402

plt.rcParams.update({
    "font.size": 8, "axes.titlesize": 8, "axes.labelsize": 8, "legend.fontsize": 6.5,
    "xtick.labelsize": 7, "ytick.labelsize": 7, "lines.linewidth": 1.2, "lines.markersize": 3.5,
    "pdf.fonttype": 42, "savefig.bbox": "tight", "axes.grid": True, "grid.alpha": 0.25,
})

COLOR = {"s": "#1f5fa8", "f": "#d2562c"}
CASE_STYLE = {"A": dict(marker="o", ls="-"), "B": dict(marker="s", ls="--"), "C": dict(marker="^", ls=":")}
PAIR_COLOR = {"ss": "#1f5fa8", "ff": "#d2562c", "sf": "#2a8f3c", "fs": "#8e44ad"}
HEADER = ["panel", "quantity", "method", "system", "case", "species", "xf", "x_name", "x", "value", "err"]


def species_label(meta, sp):
    s = meta["species"][sp]
    return f"{s['label']} (Ca = {s['ca']:g})"


def points(records):
    """Load the HMC and master JSON of each record {system, case, xf, hmc, master}."""
    out = {}
    for r in records:
        out[(r["system"], r["case"], float(r["xf"]))] = (read_json(r["hmc"]), read_json(r["master"]))
    return out


def dhat_series(pts, system, case, sp, xfs):
    """(xf, hmc d̂, hmc err, master d̂) of species sp over the X_f where it is present."""
    rows = []
    for x in sorted(xfs):
        h, m = pts[(system, case, x)]
        if sp in h["dhat"]:
            rows.append((x, h["dhat"][sp], h["dhat_err"][sp], m["dhat"][sp]))
    return rows


def y_over_H(y, H):
    return [v / H for v in y]
