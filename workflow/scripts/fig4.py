"""Fig. 4: Δd̂ = d̂(mixture) − d̂(pure suspension of the same species, same case) against X_f,
stiff (a) and floppy (b), cases A, B, C (HMC ± error via hmc.observables.delta_dhat; master eq.).
A Δd̂ is reliable when both its HMC points are (``error_reliable``); an unreliable one is drawn open
and named in the note under the figure; cases differ by marker and line style.  The CSV carries
the flag, the larger burn-in fraction of the two points and, where both master JSONs have
``dhat_grid_err``, the master Δd̂'s grid error (in quadrature)."""
import math

from _wf import Log

sm = snakemake  # noqa: F821
log = Log(sm.log[0], "fig4").redirect_stderr()

import _figs as F  # noqa: E402
from _figs import plt  # noqa: E402
from hmc.observables import delta_dhat  # noqa: E402
from margio.tables import FLOPPY, SPECIES, STIFF  # noqa: E402

meta = sm.params.meta
pts = F.points(sm.params.records)
system = meta["fig4"]["system"]
PURE = {STIFF: 0.0, FLOPPY: 1.0}  # X_f of each species' pure suspension
rows, drawn = [], {}
fig, axes = plt.subplots(1, 2, figsize=(7.0, 2.8))
for k, sp in enumerate(SPECIES):
    ax = axes[k]
    for case in ("A", "B", "C"):
        xfs = sorted({x for (s, c, x) in pts if s == system and c == case})
        hp, mp = pts[(system, case, PURE[sp])]
        ser = [r for r in F.dhat_series(pts, system, case, sp, xfs)]
        xs, dd, ee, mm, rel, broken = [], [], [], [], [], []
        for x, d, e, m, h in ser:
            v, err = delta_dhat(d, e, hp["dhat"][sp], hp["dhat_err"][sp])
            ok = bool(h["error_reliable"] and hp["error_reliable"])
            burn = max(float(h["burn_in_fraction"]), float(hp["burn_in_fraction"]))
            drawn[(system, case, x)] = h
            drawn[(system, case, PURE[sp])] = hp
            ge_mix, ge_pure = F.master_grid_err(pts[(system, case, x)][1], sp), F.master_grid_err(mp, sp)
            gerr = float(math.hypot(ge_mix, ge_pure)) if "" not in (ge_mix, ge_pure) else ""
            xs.append(x), dd.append(float(v)), ee.append(err), mm.append(m - mp["dhat"][sp]), rel.append(ok)
            flags = ["true" if ok else "false", burn]
            rows.append(["ab"[k], "delta_dhat", "HMC", system, case, sp, x, "xf", x, float(v), err] + flags)
            mx = pts[(system, case, x)][1]
            rows.append(["ab"[k], "delta_dhat", "master", system, case, sp, x, "xf", x, m - mp["dhat"][sp], gerr]
                        + F.master_flags(mx, mp))
            if mx.get("symmetry_broken") or mp.get("symmetry_broken"):
                broken.append((x, m - mp["dhat"][sp]))
        st = F.CASE_STYLE[case]
        F.errorbar_flagged(ax, xs, dd, ee, rel, f"case {case}, HMC", fmt=st["marker"], color=F.COLOR[sp],
                           capsize=2)
        ax.plot(xs, mm, st["ls"], color=F.COLOR[sp], lw=1.0, label=f"case {case}, master eq.")
        if broken:
            ax.plot(*zip(*broken), "x", color=F.COLOR[sp], ms=6,
                    label=f"case {case}, master eq.: symmetric state unstable")
    ax.axhline(0, color="0.5", lw=0.6)
    ax.set_xlabel(r"floppy number fraction $X_f$")
    ax.set_ylabel(r"$\Delta\hat d$ = $\hat d$(mixture) $-$ $\hat d$(pure) (–)")
    ax.set_title(f"({'ab'[k]}) {F.species_label(meta, sp)}")
    ax.set_xlim(-0.03, 1.03)
    ax.legend(loc="best", ncol=2)
sysm = F.system_parameters(meta, pts, system)
fig.suptitle(f"Segregation relative to the pure suspensions; $\\phi_v$ = {sysm['phi_v']:g} ($n_0$ = {sysm['n0']:g} "
             f"$a^{{-2}}$, $\\xi$ = {sysm['xi']:g}); cases A full, B heterogeneous collisions only, "
             f"C migration only ({meta['preset']} preset)", fontsize=7)
F.finish(fig, sm, rows, drawn, log)
