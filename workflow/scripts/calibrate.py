"""n0 and xi of one system fitted to its B statistics (hmc.calibrate): the paper's two steps
(n0 to the pure stiff suspension's d-hat, then xi to both species' d-hat at X_f = 0.5), or,
with systems.<name>.calibration: joint, both together to every given d-hat."""
from _wf import Log, limit_threads, read_json, write_json

sm = snakemake  # noqa: F821
limit_threads(sm.threads)
log = Log(sm.log[0], f"calibrate {sm.wildcards.system}").redirect_stderr()

from hmc import calibrate as cal  # noqa: E402
from hmc import tables as tb  # noqa: E402
from margio.tables import FLOPPY, SPECIES, STIFF  # noqa: E402

stats = {float(s["xf"]): s for s in map(read_json, sm.input.stats)}
mix = stats[0.5]
pure = stats.get(0.0)
T = tb.load_tables(sm.params.tables, sm.params.confinement, species=SPECIES)
p = None if pure is None else (pure["dhat"][STIFF], pure["dhat_err"][STIFF])
m = (mix["xf"], mix["dhat"][STIFF], mix["dhat_err"][STIFF], mix["dhat"][FLOPPY], mix["dhat_err"][FLOPPY])
try:
    if sm.params.method == "joint":
        out = cal.fit_joint(T, cal.points(p, m), cells=sm.params.cells)
    else:
        out = cal.calibrate(T, p, m, cells=sm.params.cells)
except cal.CalibrationError as e:
    # one line naming the system and the trial point; no calibration, so no figure of this system
    log(f"failed: {e}")
    raise SystemExit(1) from None
out.update(system=sm.wildcards.system, stats=list(sm.input.stats),
           bi_error_reliable=all(s["error_reliable"] for s in stats.values()))
write_json(sm.output[0], out)
log(f"{out['method']}: n0 = {out['n0']['n0']:.4g} ± {out['n0']['n0_err']:.2g}, xi = "
    f"{out['xi']['xi']:.3g} ± {out['xi']['xi_err']:.2g}")
