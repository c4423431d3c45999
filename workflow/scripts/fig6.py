"""Fig. 6: a mixture of species of unequal size and stiffness (config ``mixtures``, e.g. platelets
among red cells).  (a) n̂(y) of every species at ``mixtures.profile``: master equation (lines) and
HMC (points ± error); (b) d̂ of every species against the number fraction of ``mixtures.vary``
(master equation; HMC at the profile's point), beside the d̂ = 1/2 − r/H of a species spread
uniformly over its accessible region [r, H − r] (dotted): above it a species is nearer the walls
than chance, below it nearer the centre."""
from _wf import Log, read_json

sm = snakemake  # noqa: F821
log = Log(sm.log[0], "fig6").redirect_stderr()

import _figs as F  # noqa: E402
from _figs import plt  # noqa: E402

mix = sm.params.mixtures
species = mix["species"]
vary, profile = mix["vary"], mix["profile"]
H = 2.0 / float(sm.params.confinement)
masters = {p: read_json(path) for p, path in zip(sm.params.points, sm.input.master)}
# the master equation at the other xi of mixtures.xi_compare: compare[xi][point]
points_xi = [(p, xi) for p in sm.params.points for xi in sm.params.xi_compare]
compare = {xi: {} for xi in sm.params.xi_compare}
for (p, xi), path in zip(points_xi, sm.input.compare):
    compare[xi][p] = read_json(path)
hmc = read_json(sm.input.hmc)
color = F.species_colors(species)


def label(s):
    e = species[s]
    return f"{e['label']} ({s}: r = {e['radius']:g}a, Ca = {e['ca']:g})"


def uniform_dhat(r):
    return F.uniform_dhat(r, H)


rows = []
fig, (ax, bx) = plt.subplots(1, 2, figsize=(7.0, 3.6))
m = masters[profile]
yb = m["nhat_binned"]["y"]
for s in m["species"]:
    ax.plot(F.y_over_H(yb, H), m["nhat_binned"][s], "-", color=color[s], label=f"{label(s)}, master eq.")
    for y, v in zip(yb, m["nhat_binned"][s]):
        rows.append(["a", "nhat", "master", "mixtures", "A", s, masters[profile]["fractions"].get(vary, 0.0),
                     "y_over_H", y / H, v, ""] + F.NO_FLAGS)
for xi in sm.params.xi_compare[:1]:
    mc = compare[xi][profile]
    for s in mc["species"]:
        ax.plot(F.y_over_H(yb, H), mc["nhat_binned"][s], "--", color=color[s], lw=0.9,
                label=f"{s}, master eq. at $\\xi$ = {xi}")
        for y, v in zip(mc["nhat_binned"]["y"], mc["nhat_binned"][s]):
            rows.append(["a", f"nhat_xi{xi}", "master", "mixtures", "A", s, mc["fractions"].get(vary, 0.0),
                         "y_over_H", y / H, v, ""] + F.NO_FLAGS)
reliable = bool(hmc["error_reliable"])
burn = float(hmc["burn_in"]["max_fraction"])
for s in hmc["species"]:
    y, v, e = hmc["nhat"]["y"], hmc["nhat"][s], hmc["nhat"][s + "_err"]
    F.errorbar_flagged(ax, F.y_over_H(y, H), v, e, [reliable] * len(v), f"{s}, HMC", fmt="o", color=color[s],
                       capsize=1.5, ms=2.5)
    for yy, vv, ee in zip(y, v, e):
        rows.append(["a", "nhat", "HMC", "mixtures", "A", s, hmc["fractions"].get(vary, 0.0), "y_over_H", yy / H,
                     vv, ee, "true" if reliable else "false", burn])
ax.set_xlabel("$y/H$")
ax.set_ylabel(r"$\hat n = n_\alpha/(X_\alpha n_0)$")
fr = ", ".join(f"$X_{{{s}}}$ = {x:g}" for s, x in m["fractions"].items())
ax.set_title(f"(a) profiles at {fr}")
ax.set_xlim(0, 0.5)
# legends under the axes: the profiles fill the panel
ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2, fontsize=5.5)

order = sorted(sm.params.points, key=lambda p: masters[p]["fractions"].get(vary, 0.0))
for s in species:
    xs = [masters[p]["fractions"].get(vary, 0.0) for p in order if s in masters[p]["species"]]
    ds = [masters[p]["dhat"][s] for p in order if s in masters[p]["species"]]
    if not xs:
        continue
    bx.plot(xs, ds, "-", marker=".", color=color[s], label=f"{s}, master eq.")
    bx.axhline(uniform_dhat(species[s]["radius"]), ls=":", color=color[s], lw=0.8)
    for p, x, d in zip([p for p in order if s in masters[p]["species"]], xs, ds):
        rows.append(["b", "dhat", "master", "mixtures", "A", s, x, "x_" + vary, x, d, ""] + F.NO_FLAGS)
    for x in xs:
        rows.append(["b", "dhat_uniform", "uniform", "mixtures", "A", s, x, "x_" + vary, x,
                     uniform_dhat(species[s]["radius"]), ""] + F.NO_FLAGS)
    for xi in sm.params.xi_compare:
        dc = [compare[xi][p]["dhat"][s] for p in order if s in masters[p]["species"]]
        bx.plot(xs, dc, "--", color=color[s], lw=0.9, label=f"{s}, master eq. at $\\xi$ = {xi}")
        for x, d in zip(xs, dc):
            rows.append(["b", f"dhat_xi{xi}", "master", "mixtures", "A", s, x, "x_" + vary, x, d, ""] + F.NO_FLAGS)
for s in hmc["species"]:
    x = hmc["fractions"].get(vary, 0.0)
    F.errorbar_flagged(bx, [x], [hmc["dhat"][s]], [hmc["dhat_err"][s]], [reliable], f"{s}, HMC", fmt="o",
                       color=color[s], capsize=2)
    rows.append(["b", "dhat", "HMC", "mixtures", "A", s, x, "x_" + vary, x, hmc["dhat"][s], hmc["dhat_err"][s],
                 "true" if reliable else "false", burn])
bx.set_xlabel(f"number fraction $X_{{{vary}}}$ of {species[vary]['label']}")
bx.set_ylabel(r"$\hat d$ (–)")
bx.set_title(r"(b) $\hat d$; dotted: uniform over $[r, H - r]$")
bx.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2, fontsize=5.5)
fig.suptitle(f"Mixture of unequal sizes: $n_0$ = {mix['n0']:g} $a^{{-2}}$, $\\xi$ = {mix['xi']:g}, "
             f"2a/H = {sm.params.confinement:g} ({sm.params.preset} preset)", fontsize=7)
excess = {s: hmc["dhat"][s] - uniform_dhat(species[s]["radius"]) for s in hmc["species"]}
note = (f"At the profile, d̂ minus the uniform d̂: HMC (ξ = {mix['xi']:g}) "
        + ", ".join(f"{s} {excess[s]:+.3f} ± {hmc['dhat_err'][s]:.1g}" for s in hmc["species"]))
for xi in sm.params.xi_compare:
    mc = compare[xi][profile]
    note += f"; master at ξ = {xi}: " + ", ".join(
        f"{s} {mc['dhat'][s] - uniform_dhat(species[s]['radius']):+.3f}" for s in mc["species"])
note += "."
F.finish(fig, sm, rows, {("mixtures", "A", hmc["fractions"].get(vary, 0.0)): {
    "error_reliable": reliable, "burn_in_fraction": burn}}, log, caption=note)
