"""Statistics of the B runs of one (system, X_f): d-hat, n-hat and errors, all seeds combined.

Per seed: hmc.observables.trajectory_statistics on the run's series.csv (MSER-5 burn-in or
config suspension.burn_in, tau_int, batch means, the paper's n-hat); the seeds combined by
hmc.observables.combine, weighted by their stationary strain (as hmc_point combines HMC
replicas).  Species keys "s"/"f" as in the hmc JSONs; ``error_reliable`` is true only when
every seed's window holds >= 40 tau_int."""
from _wf import Log, limit_threads, read_json, write_json

sm = snakemake  # noqa: F821
limit_threads(sm.threads)
log = Log(sm.log[0], f"suspension_stats {sm.wildcards.system}/xf{sm.wildcards.xf}").redirect_stderr()

import os  # noqa: E402

import numpy as np  # noqa: E402
from hmc import observables as obs  # noqa: E402
from margio.tables import slit_width  # noqa: E402

H = slit_width(sm.params.confinement)
NAMES = {0: "s", 1: "f"}
per_seed, weights, summaries = [], [], []
for run, marker in zip(sm.params.runs, sm.input):
    t, y, species = obs.read_series(os.path.join(run, "series.csv"))
    st = obs.trajectory_statistics(t, y, species, H, n_bins=sm.params.bins, burn_in=sm.params.burn_in)
    per_seed.append(st)
    weights.append(float(t[-1] - t[0]) - st["burn_strain"])
    summaries.append(read_json(marker))
    log(f"{run}: strain {t[-1]:g}, burn-in {st['burn_strain']:g}, tau {st['tau']:.3g}, "
        f"dhat {np.round(st['dhat'], 4).tolist()}")
kinds = per_seed[0]["species"]
out = {"method": "BI", "system": sm.wildcards.system, "xf": float(sm.wildcards.xf), "H": H,
       "species": [NAMES[k] for k in kinds], "seeds": len(per_seed),
       "n": summaries[0]["n"], "nsub": summaries[0]["nsub"], "phi": summaries[0]["phi"],
       "strain": [s["strain"] for s in summaries], "wall_s": [s["wall_s"] for s in summaries],
       "burn_strain": [st["burn_strain"] for st in per_seed],
       "tau_strain": [st["tau"] for st in per_seed],
       "error_reliable": all(st["error_reliable"] for st in per_seed),
       "dhat": {}, "dhat_err": {}, "dhat_seeds": {},
       "nhat": {"y": obs.bin_centres(H, sm.params.bins).tolist()},
       "nhat_normalisation": "n/(X_a n0): mean 1 over 0<y<H, H/(H-2a) over a<=y<=H-a"}
for i, k in enumerate(kinds):
    a = NAMES[k]
    m, e = obs.combine([st["dhat"][i] for st in per_seed], [st["dhat_err"][i] for st in per_seed], weights)
    out["dhat"][a], out["dhat_err"][a] = float(m), float(e)
    out["dhat_seeds"][a] = [float(st["dhat"][i]) for st in per_seed]
    nm, ne = obs.combine(np.array([st["nhat"][i] for st in per_seed]),
                         np.array([st["nhat_err"][i] for st in per_seed]), weights)
    out["nhat"][a], out["nhat"][a + "_err"] = nm.tolist(), ne.tolist()
write_json(sm.output.json, out)
log("done")
