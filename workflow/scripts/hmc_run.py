"""One HMC replica at one (system, case, X_f): thin glue over hmc.tables + hmc.sampler."""
from _wf import Log, limit_threads, write_json

sm = snakemake  # noqa: F821 (injected by Snakemake)
limit_threads(sm.threads)
log = Log(sm.log[0], f"hmc {sm.wildcards.system}/{sm.wildcards.case}/xf{sm.wildcards.xf}/r{sm.wildcards.r}").redirect_stderr()

from hmc import sampler, tables  # noqa: E402

p = sm.params
log(f"tables {p.tables} species {p.species} case {p.case} X_f={p.xf} n0={p.n0} xi={p.xi} "
    f"N_p={p.np} strain={p.strain:g} seed={p.seed}")
tab = tables.load_tables(p.tables, p.confinement, species=tuple(p.species), interp=p.interp)
model = tables.suspension(tab, p.xf, p.xi, p.case)
log(f"strain 0/{p.strain:g} started")
res = sampler.run(model, p.n0, n_particles=p.np, strain=p.strain, seed=p.seed, replicas=1, threads=1,
                  obs_every=p.obs_every, n_bins=p.bins)
dh = " ".join(f"dhat_{a}={res['dhat'][a]:.4f}±{res['dhat_err'][a]:.4f}" for a in res["species"])
log(f"strain {p.strain:g}/{p.strain:g} reached: {dh} collisions {res['collisions']} "
    f"burn-in {res['burn_in']['strain'][0]:g}", p.strain, p.strain)
res.update(system=sm.wildcards.system, replica=int(sm.wildcards.r))
write_json(sm.output[0], res)
log("done")
