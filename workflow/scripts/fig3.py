"""Fig. 3: n̂ = n/n0 of stiff (top) and floppy (bottom) at the X_f of figures.fig3.xf, cases A, B, C
(HMC ± error, master equation), as the JSONs carry it (n0 the species' mean density over the whole
slit).  HMC points flagged ``error_reliable: false`` are drawn open and named in the note under
the figure.  Writes PDF + CSV (with the flag and burn-in fraction of every HMC row)."""
from _wf import Log

sm = snakemake  # noqa: F821
log = Log(sm.log[0], "fig3").redirect_stderr()

import _figs as F  # noqa: E402
from _figs import plt  # noqa: E402
from margio.tables import SPECIES  # noqa: E402

meta = sm.params.meta
pts = F.points(sm.params.records)
system = meta["fig3"]["system"]
xfs = [float(x) for x in meta["fig3"]["xf"]]
CASE_TEXT = {"A": "full model", "B": "only heterogeneous collisions differ",
             "C": "only migration velocities differ"}
shades = {x: a for x, a in zip(xfs, ["-", "--", ":", "-."])}
marks = {x: mk for x, mk in zip(xfs, ["o", "s", "^", "v"])}
rows, drawn = [], {}
fig, axes = plt.subplots(2, 3, figsize=(7.2, 4.6), sharex=True, sharey="row")
for j, case in enumerate(("A", "B", "C")):
    for i, sp in enumerate(SPECIES):
        ax = axes[i, j]
        for x in xfs:
            h, m = pts[(system, case, x)]
            drawn[(system, case, x)] = h
            H = h["H"]
            yh = F.y_over_H(h["nhat"]["y"], H)
            F.errorbar_flagged(ax, yh, h["nhat"][sp], h["nhat"][sp + "_err"], bool(h["error_reliable"]),
                               f"HMC, $X_f$ = {x:g}", fmt=marks[x], ms=2.2, capsize=1, color=F.COLOR[sp],
                               alpha=0.35 + 0.65 * (x == xfs[0]) if len(xfs) > 1 else 1)
            ym = F.y_over_H(m["nhat"]["y"], H)
            ax.plot(ym, m["nhat"][sp], shades[x], color="k", lw=0.9,
                    label=F.master_label(f"master eq., $X_f$ = {x:g}", m))
            for y, v, e in zip(yh, h["nhat"][sp], h["nhat"][sp + "_err"]):
                rows.append(["abcdef"[3 * i + j], "nhat", "HMC", system, case, sp, x, "y/H", y, v, e]
                            + F.hmc_flags(h))
            for y, v in zip(ym, m["nhat"][sp]):
                rows.append(["abcdef"[3 * i + j], "nhat", "master", system, case, sp, x, "y/H", y, v, ""]
                            + F.master_flags(m))
        ax.axhline(F.nhat_mean_accessible(H), color="0.5", lw=0.6, ls=":")
        ax.set_title(f"({'abcdef'[3 * i + j]}) case {case}" + (f": {CASE_TEXT[case]}" if i == 0 else ""),
                     fontsize=6.5)
        if i == 1:
            ax.set_xlabel(r"wall-normal position $y/H$ (–)")
        if j == 0:
            ax.set_ylabel(rf"$\hat n_{sp} = n_{sp}/n_0^{sp}$, {F.species_label(meta, sp)} (–)")
        ax.set_xlim(0, 1)
        ax.legend(loc="upper center", fontsize=5.5)
sysm = F.system_parameters(meta, pts, system)
fig.suptitle(f"Number density of stiff (top) and floppy (bottom) capsules; $\\phi_v$ = {sysm['phi_v']:g} "
             f"($n_0$ = {sysm['n0']:g} $a^{{-2}}$, $\\xi$ = {sysm['xi']:g}), {meta['preset']} preset; dotted: "
             f"uniform over $a \\leq y \\leq H - a$, $H/(H - 2a)$", fontsize=7)
F.finish(fig, sm, rows, drawn, log)
