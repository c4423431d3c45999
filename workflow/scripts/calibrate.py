"""n0 and xi of one system fitted to its B statistics (hmc.calibrate.calibrate): n0 to the pure
stiff suspension's d-hat, then xi to both species' d-hat at X_f = 0.5."""
from _wf import Log, limit_threads, read_json, write_json

sm = snakemake  # noqa: F821
limit_threads(sm.threads)
log = Log(sm.log[0], f"calibrate {sm.wildcards.system}").redirect_stderr()

from hmc import calibrate as cal  # noqa: E402
from hmc import tables as tb  # noqa: E402

pure, mix = read_json(sm.input.pure), read_json(sm.input.mixture)
T = tb.load_tables(sm.params.tables, sm.params.confinement, species=("s", "f"))
out = cal.calibrate(T, (pure["dhat"]["s"], pure["dhat_err"]["s"]),
                    (mix["xf"], mix["dhat"]["s"], mix["dhat_err"]["s"], mix["dhat"]["f"],
                     mix["dhat_err"]["f"]), cells=sm.params.cells)
out.update(system=sm.wildcards.system, pure=sm.input.pure, mixture=sm.input.mixture,
           bi_error_reliable=bool(pure["error_reliable"] and mix["error_reliable"]))
write_json(sm.output[0], out)
log(f"n0 = {out['n0']['n0']:.4g} ± {out['n0']['n0_err']:.2g}, xi = {out['xi']['xi']:.3g} ± "
    f"{out['xi']['xi_err']:.2g}")
