"""Physics of suspension runs: d̂_α(t), n̂_α(y) as it forms, relaxation, wall layer.

    python benchmarks/suspension_physics.py RUN_DIR [RUN_DIR ...] \
        [--windows 0 25 50 100 200 300] [--bins 12] [--out results/benchmarks/suspension_physics]
        [--master-tables results/tables --n0 0.093 --xi 0.63 --cells 256]

Each RUN_DIR is a ``python -m bie suspension`` folder (series.csv, summary.json; a run still
going or one that failed is read up to its last record).  Per run, from
:mod:`hmc.observables` (nothing computed twice): d̂_α(t) of each species, the exponential
relaxation fit of d̂_α(t) (``relaxation_fit``: τ, d̂_∞, resolved or not), n̂_α(y) over the
strain windows (``nhat_windows``; windows beyond the record are dropped), the stationary
statistics where the record allows (``trajectory_statistics``), and the wall-layer proxy
δ(t) = mean over both walls of the smallest centre-to-wall distance minus a (a sphere's gap;
the centroid-based stand-in for the cell-free layer), and whether the capsules keep their
layers: ``start_memory`` (correlation over the capsules of each one's mean |y − H/2| in the
first 10 and the last 50 strain) and the stationary window's ``capsule_memory``.  With ``--master-tables``, the
margination model in time from the run's own start (``hmc.master.transient`` from a
Gaussian kernel density, width 0.25a, of each species' initial centres; n0 and ξ given, the
paper's φ_v = 0.12 values by default) is drawn beside d̂_α(t).  Writes ``OUT/<run>.json`` and one
figure ``OUT/suspension_physics.png`` (+ .pdf) with all runs overlaid.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from hmc import observables as obs
from hmc import suspension_runs as sruns
from margio import runfolder
from margio.files import atomic_path, checkpoint_meta, write_json
from margio.tables import slit_width

SPECIES = ("stiff", "floppy")


def analyse(run: Path, windows, bins: int, master=None) -> dict:
    summary = json.loads((run / "summary.json").read_text()) if (run / "summary.json").exists() else {}
    if not summary and (run / "checkpoint.npz").exists():
        # a run still going: its configuration from the last checkpoint
        summary = checkpoint_meta(run / "checkpoint.npz")["config"]
    t, y, sp = runfolder.read_series(run / "series.csv")
    H = slit_width(summary.get("confinement", 0.197))
    kinds, dhat_t = obs.dhat_series(y, sp, H)
    fits = {SPECIES[k]: sruns.relaxation_fit(t, dhat_t[:, i]) if t.size >= 8 else None
            for i, k in enumerate(kinds)}
    w = [x for x in windows if x <= t[-1] + 1e-9]
    if len(w) >= 2:
        edges, nh, rec = sruns.nhat_windows(t, y, sp, H, w, bins)
    else:
        edges, nh, rec = None, None, None
    try:
        st = sruns.trajectory_statistics(t, y, sp, H, n_bins=bins)
        stationary = {"dhat": st["dhat"].tolist(), "dhat_err": st["dhat_err"].tolist(),
                      "burn_strain": st["burn_strain"], "tau": st["tau"],
                      "capsule_memory": st["capsule_memory"], "memory_limit": st["memory_limit"],
                      "error_reliable": st["error_reliable"]}
    except ValueError as e:
        stationary = {"reason": str(e)}
    layer = 0.5 * (np.min(y, axis=1) - 1.0 + np.min(H - y, axis=1) - 1.0)
    # does a capsule forget where it started?  correlation over the capsules of each one's mean
    # |y − H/2| in the first 10 strain and the last 50 (near 0: mixed; near 1: layers kept)
    dist = np.abs(y - H / 2)
    first, last = dist[t <= t[0] + 10].mean(axis=0), dist[t >= t[-1] - 50].mean(axis=0)
    start_memory = float(np.corrcoef(first, last)[0, 1]) if sp.size >= 3 else None
    model_t = None
    if master is not None:
        # the margination model in time from the same (uniform) start: hmc.master.transient
        from hmc import master as me
        from hmc import tables as tb
        from hmc.model import present_species, suspension

        xf = float(summary.get("xf", 0.0))
        T = tb.load_tables(master["tables"], summary.get("confinement", 0.197),
                           species=present_species(xf))
        # from the run's own start: a Gaussian kernel density (width 0.25a, as fig5, mirrored at the
        # wall-contact planes) of each species' initial centres
        init = {"sf"[k]: obs.kernel_profile(y[0, sp == k], H, 0.25) for k in kinds}
        r = me.transient(suspension(T, xf, master["xi"]), master["n0"], float(t[-1]),
                         every=float(np.mean(np.diff(t))), cells=master["cells"], nhat_init=init)
        model_t = {"n0": master["n0"], "xi": master["xi"], "tables": str(master["tables"]),
                   "strain": r["strain"].tolist(),
                   "dhat": {SPECIES["sf".index(a)]: v.tolist() for a, v in r["dhat"].items()}}
    return {
        "model_transient": model_t,
        "run": str(run), "status": summary.get("status", "running"),
        "failure": summary.get("failure"), "n": int(sp.size), "nsub": summary.get("nsub"),
        "xf": summary.get("xf"), "phi": summary.get("phi"), "H": H,
        "strain_reached": float(t[-1]), "records": int(t.size),
        "species": [SPECIES[k] for k in kinds],
        "strain": t.tolist(), "dhat_t": dhat_t.tolist(), "wall_layer_t": layer.tolist(),
        "relaxation": fits,
        "windows": None if edges is None else {"strain_edges": list(map(float, w)),
                                               "records": rec.tolist(),
                                               "y_edges": edges.tolist(), "nhat": nh.tolist()},
        "stationary": stationary,
        "start_memory": start_memory,
        "dhat_first_last_10": [dhat_t[t <= t[0] + 10].mean(axis=0).tolist(),
                               dhat_t[t >= t[-1] - 10].mean(axis=0).tolist()],
        "wall_s": summary.get("wall_s"),
    }


def plot(results, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {"stiff": "tab:blue", "floppy": "tab:red"}
    styles = ["-", "--", ":", "-."]
    fig, ax = plt.subplots(1, 4, figsize=(17, 4.2))
    for r, ls in zip(results, styles):
        label = f"N={r['n']} nsub {r['nsub']} X_f={r['xf']}"
        t = np.array(r["strain"])
        d = np.array(r["dhat_t"])
        for i, s in enumerate(r["species"]):
            ax[0].plot(t, d[:, i], ls, color=colours[s], lw=1, label=f"{s}, {label}")
            f = r["relaxation"][s]
            if f and f.get("tau"):
                tt = t - t[0]
                ax[0].plot(t, f["d_inf"] + (f["d_0"] - f["d_inf"]) * np.exp(-tt / f["tau"]), ls,
                           color="k", lw=0.8)
        m = r.get("model_transient")
        if m is not None:
            for s, d in m["dhat"].items():
                ax[0].plot(m["strain"], d, ls, color=colours[s], lw=2.2, alpha=0.45,
                           label=f"{s}, master eq. n0={m['n0']:g} ξ={m['xi']:g}")
        ax[3].plot(t, r["wall_layer_t"], ls, color="k", lw=1, label=label)
        if r["windows"] is not None:
            ye = np.array(r["windows"]["y_edges"])
            yc = 0.5 * (ye[1:] + ye[:-1]) / r["H"]
            nh = np.array(r["windows"]["nhat"])
            we = r["windows"]["strain_edges"]
            cmap = plt.get_cmap("viridis")
            for k in range(nh.shape[0]):
                for i, s in enumerate(r["species"]):
                    a = ax[1] if s == "stiff" else ax[2]
                    a.plot(yc, nh[k, i], ls, color=cmap(k / max(1, nh.shape[0] - 1)), lw=1,
                           label=f"{we[k]:g}–{we[k + 1]:g} ({label})")
    ax[0].set(xlabel="strain γ̇t", ylabel="d̂ = 2 d̄/H", title="d̂_α(t) (black: exponential fit; thick: model)")
    ax[1].set(xlabel="y/H", ylabel="n̂ = n/n0", title="n̂ stiff, by strain window")
    ax[2].set(xlabel="y/H", ylabel="n̂ = n/n0", title="n̂ floppy, by strain window")
    ax[3].set(xlabel="strain γ̇t", ylabel="min(y_c) − a (mean of both walls)",
              title="wall layer (centroid proxy)")
    for a in ax:
        a.legend(fontsize=6)
    fig.tight_layout()
    for ext in (".png", ".pdf"):
        with atomic_path(path.with_suffix(ext), suffix=ext) as tmp:
            fig.savefig(tmp, dpi=130)
    plt.close(fig)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--windows", type=float, nargs="+", default=[0, 25, 50, 100, 200, 300])
    p.add_argument("--bins", type=int, default=12)
    p.add_argument("--out", type=Path, default=Path("results/benchmarks/suspension_physics"))
    p.add_argument("--master-tables", type=Path, default=None,
                   help="overlay the master equation in time from the uniform start (hmc tables)")
    p.add_argument("--n0", type=float, default=0.093, help="model n0 (default: the paper's φ_v 0.12)")
    p.add_argument("--xi", type=float, default=0.63, help="model ξ (default: the paper's φ_v 0.12)")
    p.add_argument("--cells", type=int, default=256)
    a = p.parse_args()
    master = None if a.master_tables is None else {"tables": a.master_tables, "n0": a.n0,
                                                    "xi": a.xi, "cells": a.cells}
    a.out.mkdir(parents=True, exist_ok=True)
    results = []
    for run in a.runs:
        r = analyse(run, a.windows, a.bins, master)
        write_json(a.out / f"{run.name}.json", r)
        results.append(r)
        fits = {s: (None if f is None else (f.get("tau"), f.get("tau_err"), f.get("resolved")))
                for s, f in r["relaxation"].items()}
        print(f"{run.name}: {r['status']}, strain {r['strain_reached']:g}, d̂ first/last 10 "
              f"{np.round(r['dhat_first_last_10'], 4).tolist()} ({r['species']}), "
              f"relaxation (τ, err, resolved) {fits}, memory of the start {r['start_memory']:.2f}, "
              f"capsule memory {r['stationary'].get('capsule_memory', float('nan')):.2f}")
    plot(results, a.out / "suspension_physics")
    print(f"wrote {a.out}/suspension_physics.png")


if __name__ == "__main__":
    main()
