"""Fig. 5: d̂_α(t) of B runs against the master equation in time from the same start.

Per X_f of figures.fig5.runs: each run's series.csv (margio.runfolder.read_series) gives d̂_α(t)
(hmc.observables.dhat_series); the seeds are averaged on their common records (standard
error over seeds where there are >= 2).  The model: hmc.master.transient from the runs' start
(a Gaussian kernel density, width 0.25a, of all seeds' initial centres of each species, mirrored
at the wall-contact planes) with the system's n0 and xi (its calibration JSON when the system's
parameters are calibrated), and with figures.fig5.calibrated also with the calibration to the B
statistics (dotted; CSV method master_transient_calibrated), on master.cells cells, recorded at
the runs' record interval."""
import json

from _wf import Log, limit_threads, read_json

sm = snakemake  # noqa: F821
limit_threads(sm.threads)
log = Log(sm.log[0], "fig5").redirect_stderr()

import _figs as F  # noqa: E402
from _figs import plt  # noqa: E402
import numpy as np  # noqa: E402
from hmc import master as me  # noqa: E402
from hmc import suspension_runs as sruns  # noqa: E402
from margio import runfolder  # noqa: E402
from hmc import tables as tb  # noqa: E402
from hmc.model import present_species, suspension  # noqa: E402
from margio.tables import SPECIES, slit_width  # noqa: E402

#: width (a) of the kernel density of the runs' initial centres that starts the model: narrow, so
#: that the model's d̂(0) is the runs' (0.5a moved it by 0.012 for 6 capsules, 0.25a by < 0.005)
KDE_WIDTH = 0.25
meta = sm.params.meta
H = slit_width(meta["confinement"])
system = sm.params.system
def _calibration(files):
    from hmc.calibrate import parameters

    return parameters(read_json(files[0] if isinstance(files, list) else files))


# the models drawn: the system's (its calibration when parameters: calibrated), and with
# figures.fig5.calibrated the calibration to the B statistics beside it
if sm.input.calibration:
    models = [("calibrated", *_calibration(sm.input.calibration), "--")]
else:
    models = [("preset", meta["systems"][system]["n0"], meta["systems"][system]["xi"], "--")]
    if sm.input.extra_calibration:
        models.append(("calibrated", *_calibration(sm.input.extra_calibration), ":"))
runs = {float(x): dirs for x, dirs in sm.params.runs.items()}
rows = []
fig, axes = plt.subplots(1, len(runs), figsize=(3.6 * len(runs), 3.2), squeeze=False)
for k, (xf, dirs) in enumerate(sorted(runs.items())):
    ax = axes[0, k]
    series = [runfolder.read_series(f"{d}/series.csv") for d in dirs]
    try:
        t, kinds, mean, err = sruns.seed_dhat_series(series, H)
    except ValueError as e:
        raise ValueError(f"fig5, X_f = {xf:g}: {e}") from None
    kinds = [int(q) for q in kinds]
    n_seeds = len(series)
    init = sruns.start_profile(series, H, KDE_WIDTH)
    T = tb.load_tables(sm.params.tables, meta["confinement"], species=present_species(xf))
    res = [me.transient(suspension(T, xf, xi), n0, float(t[-1]), every=float(np.mean(np.diff(t))),
                        cells=sm.params.cells, nhat_init=init) for _, n0, xi, _ in models]
    for i, q in enumerate(kinds):
        a = SPECIES[q]
        lab = F.species_label(meta, a)
        ax.plot(t, mean[:, i], "-", color=F.COLOR[a], lw=1.2, label=f"{lab}, BI ({n_seeds} seed"
                f"{'s' if n_seeds > 1 else ''})")
        if err is not None:
            ax.fill_between(t, mean[:, i] - err[:, i], mean[:, i] + err[:, i], color=F.COLOR[a], alpha=0.2)
        for (name, n0, xi, ls), r in zip(models, res):
            ax.plot(r["strain"], r["dhat"][a], ls, color=F.COLOR[a], lw=1.2,
                    label=f"{lab}, master eq. ({name}: $n_0$ {n0:.3g}, $\\xi$ {xi:.2g})")
        for j, tt in enumerate(t):
            rows.append(["abcd"[k], "dhat", "BI", system, "A", a, xf, "strain", float(tt), float(mean[j, i]),
                         "" if err is None else float(err[j, i]), "", ""])
        for (name, *_), r in zip(models, res):
            method = "master_transient" if name == models[0][0] else f"master_transient_{name}"
            for tt, v in zip(r["strain"], r["dhat"][a]):
                rows.append(["abcd"[k], "dhat", method, system, "A", a, xf, "strain", float(tt),
                             float(v), "", "", ""])
    ax.set_xlabel(r"strain $\dot\gamma t$")
    ax.set_ylabel(r"$\hat d = 2\bar d/H$ (–)")
    ax.set_title(f"({'abcd'[k]}) $X_f$ = {xf:g}", fontsize=8)
    ax.legend(fontsize=6)
    log(f"X_f {xf:g}: {n_seeds} runs to strain {t[-1]:g}; model mass error "
        f"{max(r['mass_error'] for r in res):.2g}")
fig.suptitle(f"Approach to the steady state, {system}: BI against the master equation in time from the "
             "same start", fontsize=7)
drawn = {}
F.finish(fig, sm, rows, drawn, log)
