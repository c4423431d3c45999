"""Fig. 7: the model's prediction against the direct suspension (B) at the mixture points of
``mixtures.b``.  One panel per point: for every species the master equation's d̂ at
``mixtures.xi`` (filled bar) and at each ``mixtures.xi_compare`` (open bar), the B statistics'
d̂ ± σ_B (point; open where the slow-mode error is flagged unreliable), and the pull
(d̂_B − d̂_model)/σ_B (the master equation is deterministic: the pull is B's error alone; σ_B
as :func:`hmc.suspension_runs.against_model` takes it).  The
dotted line is the d̂ = 1/2 − r/H of a species spread uniformly over [r, H − r]."""
from _wf import Log, read_json

sm = snakemake  # noqa: F821
log = Log(sm.log[0], "fig7").redirect_stderr()

import _figs as F  # noqa: E402
from _figs import plt  # noqa: E402
from hmc.suspension_runs import against_model  # noqa: E402

mix = sm.params.mixtures
species = mix["species"]
H = 2.0 / float(sm.params.confinement)
points = list(sm.params.points)
fractions = sm.params.fractions
xis = [float(mix["xi"])] + [float(x) for x in sm.params.xi_compare]
n_xi = len(xis)
masters = dict(zip(points, (read_json(p) for p in sm.input.master)))
compare = {}
for (p, xi), path in zip([(p, xi) for p in points for xi in sm.params.xi_compare], sm.input.compare):
    compare.setdefault(p, {})[float(xi)] = read_json(path)
color = F.species_colors(species)

rows, notes = [], []
fig, axes = plt.subplots(1, len(points), figsize=(3.0 * len(points) + 0.6, 3.2), squeeze=False)
for ax, point, stats_path in zip(axes[0], points, sm.input.stats):
    b = read_json(stats_path)
    models = {float(mix["xi"]): masters[point], **compare.get(point, {})}
    check = against_model(b, mix["b"][point]["species"], species, fractions[point], models,
                            where=f"mixtures.b.{point} ({stats_path})")
    reliable = bool(b["error_reliable"])
    ymax = 0.0
    for k, s in enumerate(check["species"]):
        for j, xi in enumerate(xis):
            d = check["model"][xi][s]
            x0 = k - 0.3 + 0.6 * j / max(n_xi, 1)
            ax.bar(x0, d, width=0.6 / max(n_xi, 1), align="edge", color=color[s] if j == 0 else "white",
                   edgecolor=color[s], label=(f"master eq., $\\xi$ = {xi:g}" if k == 0 else None), alpha=0.85)
            rows.append(["", "dhat", "master", point, "A", s, fractions[point][s], "xi", xi, d, ""] + F.NO_FLAGS)
        F.errorbar_flagged(ax, [k], [check["b"][s]], [check["b_err"][s]], [reliable],
                           "B (suspension)" if k == 0 else "_nolegend_", fmt="o", color="black", capsize=2, ms=3.5)
        rows.append(["", "dhat", "BI", point, "B", s, fractions[point][s], "", "", check["b"][s],
                     check["b_err"][s], "true" if reliable else "false", ""])
        for xi in xis:
            rows.append(["", f"pull_xi{xi:g}", "BI-master", point, "B", s, fractions[point][s], "xi", xi,
                         check["pull"][xi][s], "", "true" if reliable else "false", ""])
        r = float(species[s]["radius"])
        ax.hlines(F.uniform_dhat(r, H), k - 0.4, k + 0.4, colors=color[s], linestyles=":", lw=0.9)
        top = max([check["b"][s] + check["b_err"][s]] + [check["model"][xi][s] for xi in xis])
        ax.text(k, top + 0.02, "\n".join(f"ξ {xi:g}: {check['pull'][xi][s]:+.1f}σ" for xi in xis), ha="center",
                va="bottom", fontsize=5.5)
        ymax = max(ymax, top + 0.05 + 0.04 * n_xi)
    ax.set_xticks(range(len(check["species"])))
    ax.set_xticklabels([f"{species[s]['label']}\n({s}: r {species[s]['radius']:g}a, Ca {species[s]['ca']:g})"
                        for s in check["species"]], fontsize=6)
    ax.set_ylim(0, max(0.6, ymax))
    ax.set_ylabel(r"$\hat d$ (–)")
    frac = ", ".join(f"$X_{{{s}}}$ = {fractions[point][s]:g}" for s in check["species"])
    ax.set_title(f"{point}: {frac}\nB: N = {b['n']}, $\\phi_v$ = {b['phi']:g}, {b['seeds']} seed(s), "
                 f"strain {', '.join(f'{x:g}' for x in b['strain'])}", fontsize=6.5)
    # under the axes: the bars and pulls fill the panel
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.22), ncol=2, fontsize=5.5)
    notes.append(f"{point}: " + "; ".join(
        f"{s} B {check['b'][s]:.3f} ± {check['b_err'][s]:.3f}, model "
        + ", ".join(f"{check['model'][xi][s]:.3f} (ξ {xi:g}, pull {check['pull'][xi][s]:+.1f})" for xi in xis)
        for s in check["species"]) + ("." if reliable else
                                      " (B's slow-mode error flagged: σ_B is the larger of it and the capsules' error)."))
fig.suptitle(f"The model's prediction against the direct suspension: $n_0$ = {mix['n0']:g} $a^{{-2}}$, "
             f"2a/H = {sm.params.confinement:g} ({sm.params.preset} preset); numbers over the bars: "
             r"pulls $(\hat d_B - \hat d_{model})/\sigma_B$", fontsize=7)
F.finish(fig, sm, rows, {}, log, extra_note=" ".join(notes),
         caption="Bars: master equation (filled at mixtures.xi, open at xi_compare); points: B ± σ_B, "
                 "the larger of its slow-mode and capsules' errors (open: slow-mode error flagged); "
                 "dotted: uniform over [r, H − r].")
