"""Statistics of the B runs of one (system, X_f), all seeds combined: d-hat, n-hat and errors
(hmc.suspension_runs.suspension_statistics, as `python -m hmc bi-stats` computes them)."""
from _wf import Log, limit_threads, write_json

sm = snakemake  # noqa: F821
limit_threads(sm.threads)
log = Log(sm.log[0], f"suspension_stats {sm.wildcards.system}/xf{sm.wildcards.xf}").redirect_stderr()

from hmc import suspension_runs as sruns  # noqa: E402
from margio.tables import slit_width  # noqa: E402

out = sruns.suspension_statistics(sm.params.runs, slit_width(sm.params.confinement), n_bins=sm.params.bins,
                                burn_in=sm.params.burn_in)
out.update(system=sm.wildcards.system, bins=sm.params.bins, burn_in=sm.params.burn_in)
for run, s, b, t in zip(sm.params.runs, out["strain"], out["burn_strain"], out["tau_strain"]):
    log(f"{run}: strain {s:g}, burn-in {b:g}, tau {t:.3g}")
log(f"dhat {out['dhat']} ± {out['dhat_err']}, error_reliable {out['error_reliable']}")
write_json(sm.output.json, out)
log("done")
