"""Steady state of the deterministic master equation at one (system, case, X_f): hmc.master.solve."""
from _wf import Log, limit_threads, write_json

sm = snakemake  # noqa: F821
limit_threads(sm.threads)
log = Log(sm.log[0], f"master {sm.wildcards.system}/{sm.wildcards.case}/xf{sm.wildcards.xf}").redirect_stderr()

from hmc import master, tables  # noqa: E402

p = sm.params
log(f"tables {p.tables} case {p.case} X_f={p.xf} n0={p.n0} xi={p.xi} cells={p.cells} N_p={p.n_particles}")
tab = tables.load_tables(p.tables, p.confinement, species=tuple(p.species), interp=p.interp)
model = tables.suspension(tab, p.xf, p.xi, p.case)
res = master.solve(model, p.n0, cells=p.cells, n_particles=p.n_particles)
d = res.to_dict(n_bins=p.bins)
d["system"] = sm.wildcards.system
dh = " ".join(f"dhat_{a}={d['dhat'][a]:.4f}" for a in d["species"])
log(f"steady after {d['steps']} steps (pseudo-strain {d['pseudo_time']:.3g}, residual {d['residual']:.2g}): {dh}")
write_json(sm.output[0], d)
log("done")
