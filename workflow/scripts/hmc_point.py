"""Combine the replicas of one HMC point (margio.timeseries.combine, weights = stationary strain).

n-hat is combined as the replicas carry it (n/n0^alpha, no renormalisation).  The point keeps
the replicas' quality flags: ``error_reliable`` (all replicas reliable: stationary window
>= 40 tau_int), ``unreliable_replicas`` (their indices), ``burn_in_fraction`` (largest burn-in
/ strain of the replicas) and ``tau_int_strain``; the figures draw an unreliable point open and
workflow/scripts/check_outputs.py refuses a preset run that has one (unless
``checks.allow_unreliable``)."""
from _wf import Log, limit_threads, read_json, write_json

sm = snakemake  # noqa: F821
limit_threads(sm.threads)
log = Log(sm.log[0], f"hmc_point {sm.wildcards.system}/{sm.wildcards.case}/xf{sm.wildcards.xf}").redirect_stderr()

import numpy as np  # noqa: E402
from margio import timeseries as ts  # noqa: E402

runs = [read_json(f) for f in sm.input]
sp = runs[0]["species"]
w = [r["stationary_strain"] for r in runs]
out = {k: runs[0][k] for k in ("model", "species", "xf", "xf_actual", "numbers", "xi", "case", "n0", "H", "L",
                               "delta_cut", "n_particles", "strain", "obs_every")}
out.update(system=sm.wildcards.system, replicas=len(runs), seeds=[r["seed"] for r in runs],
           dhat={}, dhat_err={}, dhat_replicas={}, nhat={"y": runs[0]["nhat"]["y"]},
           nhat_normalisation=runs[0].get("nhat_normalisation"))
for a in sp:
    m, e = ts.combine([r["dhat"][a] for r in runs], [r["dhat_err"][a] for r in runs], w)
    out["dhat"][a], out["dhat_err"][a] = float(m), float(e)
    out["dhat_replicas"][a] = [r["dhat"][a] for r in runs]
    nm, ne = ts.combine(np.array([r["nhat"][a] for r in runs]), np.array([r["nhat"][a + "_err"] for r in runs]), w)
    out["nhat"][a], out["nhat"][a + "_err"] = nm.tolist(), ne.tolist()
    log(f"dhat_{a} = {m:.4f} ± {e:.4f} from {len(runs)} replicas {out['dhat_replicas'][a]}")
bad = [r.get("replica", q) for q, r in enumerate(runs) if not r["error_reliable"]]
out["error_reliable"] = not bad
out["unreliable_replicas"] = bad
out["burn_in_fraction"] = float(max(r["burn_in"]["max_fraction"] for r in runs))
out["tau_int_strain"] = [t for r in runs for t in r["tau_int_strain"]]
if bad:
    log(f"error not reliable (window < 40 tau_int) in replicas {bad}; burn-in fraction "
        f"{out['burn_in_fraction']:.2f}")
out["collisions"] = sum(r["collisions"] for r in runs)
out["burn_in_strain"] = [s for r in runs for s in r["burn_in"]["strain"]]
out["stationary_strain"] = float(sum(w))
out["wall_time_s"] = float(sum(r["wall_time_s"] for r in runs))
write_json(sm.output[0], out)
log("done")
