"""Plotting helpers shared by the figure scripts (matplotlib, vector PDF, long-format CSV)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from _wf import FIG_HEADER, read_json  # noqa: E402
from hmc.observables import nhat_mean_accessible  # noqa: E402,F401 (figures draw it)
from margio.tables import PAIRS, SPECIES  # noqa: E402

plt.rcParams.update({
    "font.size": 8, "axes.titlesize": 8, "axes.labelsize": 8, "legend.fontsize": 6.5,
    "xtick.labelsize": 7, "ytick.labelsize": 7, "lines.linewidth": 1.2, "lines.markersize": 3.5,
    "pdf.fonttype": 42, "savefig.bbox": "tight", "axes.grid": True, "grid.alpha": 0.25,
})

#: the binary's species (stiff blue, floppy red) and its four pairs, in margio's order
COLOR = dict(zip(SPECIES, ("#1f5fa8", "#d2562c")))
CASE_STYLE = {"A": dict(marker="o", ls="-"), "B": dict(marker="s", ls="--"), "C": dict(marker="^", ls=":")}
PAIR_COLOR = dict(zip(PAIRS, ("#1f5fa8", "#d2562c", "#2a8f3c", "#8e44ad")))
#: the colours of a mixture's species, in the order it declares them (fig6, fig7)
SPECIES_PALETTE = ("#d2562c", "#1f5fa8", "#2a8f3c", "#8e44ad", "#7f6a00")
HEADER = FIG_HEADER
NO_FLAGS = ["", ""]  # reliable, burn_in_fraction of a row that is not an HMC estimate
OPEN = dict(mfc="white")  # an HMC point whose error bar is not reliable is drawn open


def species_colors(names) -> dict:
    """A colour for each of a mixture's species (:data:`SPECIES_PALETTE`, repeating)."""
    return {s: SPECIES_PALETTE[k % len(SPECIES_PALETTE)] for k, s in enumerate(names)}


def uniform_dhat(radius, H) -> float:
    """d̂ of a species of rest radius r spread uniformly over its accessible region [r, H − r]:
    1/2 − r/H (above it the species is nearer the walls than chance, below it nearer the centre)."""
    return 0.5 - float(radius) / float(H)


def species_label(meta, sp):
    s = meta["species"][sp]
    return f"{s['label']} (Ca = {s['ca']:g})"


def check_nhat(d, path):
    """Refuse an n̂ that is not the paper's n/n0 (mean H/(H − 2a) over the accessible region).

    Both the HMC bins and the master-equation cells are equal intervals of a ≤ y ≤ H − a, so
    their plain mean must be H/(H − 2a); the figures draw n̂ as the JSONs carry it and never
    renormalise, so a JSON of another normalisation (e.g. mean 1 there) stops the figure.

    Parameters
    ----------
    d : dict
        HMC point or master JSON (``H``, ``species``, ``nhat``).
    path : str
        Named in the error.
    """
    want = nhat_mean_accessible(float(d["H"]))
    for sp in d["species"]:
        v = d["nhat"][sp]
        got = sum(v) / len(v)
        if abs(got - want) > 1e-6 * want:
            raise ValueError(f"{path}: n-hat of {sp} has mean {got:.6g} over a <= y <= H - a, not H/(H - 2a) = "
                             f"{want:.6g} (n/n0 with n0 the mean over the whole slit); made by an older hmc? regenerate "
                             f"it: snakemake ... --forcerun hmc master")


def points(records):
    """Load the HMC and master JSON of each record {system, case, xf, hmc, master} (n̂ checked)."""
    out = {}
    for r in records:
        pair = (read_json(r["hmc"]), read_json(r["master"]))
        for d, path in zip(pair, (r["hmc"], r["master"])):
            check_nhat(d, path)
        out[(r["system"], r["case"], float(r["xf"]))] = pair
    return out


def system_parameters(meta, pts, system):
    """phi_v, n0 and xi of a system as its jobs used them (from the master JSONs: with
    ``parameters: calibrated`` the fit to the B runs, not the preset's numbers)."""
    out = dict(meta["systems"][system])
    # a JSON without them (hand-made in tests) stands for the preset's numbers
    used = {(m.get("n0", out["n0"]), m.get("xi", out["xi"]))
            for (s, _, _), (_, m) in pts.items() if s == system}
    if len(used) != 1:
        raise ValueError(f"system {system}: its points were made with different (n0, xi): {used}")
    out["n0"], out["xi"] = used.pop()
    return out


def hmc_flags(h):
    """CSV columns ``reliable``, ``burn_in_fraction`` of an HMC point (hmc_point JSON).

    Parameters
    ----------
    h : dict
        The combined point: ``error_reliable`` (every replica's window >= 40 tau_int)
        and ``burn_in_fraction`` (largest burn-in of its replicas / strain).

    Returns
    -------
    list
        ``["true" | "false", fraction]``.
    """
    return ["true" if h["error_reliable"] else "false", float(h["burn_in_fraction"])]


def bi_flags(b):
    """CSV flags of a B point (``python -m hmc bi-stats`` JSON): ``reliable`` and the largest
    burn-in fraction of its seeds."""
    frac = max(bs / s for bs, s in zip(b["burn_strain"], b["strain"]))
    return ["true" if b["error_reliable"] else "false", float(frac)]


def bi_note(stats, tables_nsub):
    """Caption note on the B points: how they were made (N, nsub, runs, strain, burn-in,
    window in tau_int), and a warning where their mesh is not the tables' (not like with like)."""
    if not stats:
        return ""
    parts = []
    for b in sorted(stats, key=lambda b: (b.get("system") or "", b["xf"])):
        win = ", ".join(f"{w:.0f}" for w in b["window_over_tau"])
        mem = "".join(f", capsule memory {m:.2f} (limit {lim:.2f})" for m, lim in
                      zip(b.get("capsule_memory", []), b.get("memory_limit", [])))
        # runs that ended on a failure (a folded element: suspension.on_fold) before their strain
        several = isinstance(b.get("start"), list)  # runs of several starts: name a run by both
        ended = "".join(f", {p.get('start', '') + ' ' if several else ''}seed {p.get('seed', k + 1)} ended by a "
                        f"{'fold' if 'fold' in p['status'] else 'failure'}"
                        f" at {s:g}" for k, (p, s) in enumerate(zip(b.get("provenance", []), b["strain"]))
                        if str(p.get("status") or "").startswith("failed"))
        blocks = "".join(f", slow-mode blocks {'/'.join(str(n) for n in run)}" for run in b.get("layer_blocks", []))
        parts.append(f"{b.get('system') or '?'} $X_f$ = {b['xf']:g}: N = {b['n']}, nsub {b['nsub']}, "
                     f"{b['seeds']} run{'s' if b['seeds'] > 1 else ''} to strain "
                     f"{'/'.join(f'{s:g}' for s in b['strain'])}{ended}, burn-in {'/'.join(f'{s:g}' for s in b['burn_strain'])}, "
                     f"window {win} $\\tau_{{int}}${mem}{blocks}")
    text = ("Squares (B): direct boundary-integral simulation of the suspension (python -m bie suspension; "
            "statistics: python -m hmc bi-stats), error bars the slow-mode error (blocks of 10 capsule "
            "correlation times) or, where larger, the runs' scatter (2 or more runs), open where the "
            "window is shorter than 40 $\\tau_{int}$ or holds fewer than 8 slow-mode blocks, or the "
            "capsules keep their layers (capsule memory, the correlation of each capsule's distance from "
            "the centreline over the window's two halves, above 3/$\\sqrt{N}$): " + "; ".join(parts) + ".")
    other = sorted({b["nsub"] for b in stats} - {tables_nsub})
    if other:
        text += (f" Not like with like: B at nsub {', '.join(map(str, other))}, the model's tables at nsub "
                 f"{tables_nsub}.")
    return text


def bi_caption(stats):
    """The caption's sentence on the B points: N, the box, the mesh, the starts, runs per point
    (each a seed of a start), the strain reached and what the error bars are."""
    if not stats:
        return ""

    def span(values):
        v = sorted(set(values))
        return f"{v[0]}" if len(v) == 1 else f"{v[0]}–{v[-1]}"

    from bie.scenes.suspension import mixture_box

    runs = [b["seeds"] for b in stats]  # the statistics' "seeds": its runs, a (start, seed) each
    boxes = {}
    for b in stats:
        radii = b.get("radii", {"s": 1.0, "f": 1.0})  # statistics of unit radii name none
        box = mixture_box(int(b["n"]), float(b["xf"]), float(b["phi"]), float(b["confinement"]),
                          float(b.get("aspect", 1.0)), (radii["s"], radii["f"]))
        boxes.setdefault(f"{box.lx:.1f}$a$ $\\times$ {box.lz:.1f}$a$", set()).add(f"{b['phi']:g}")
    box_text = ", ".join(f"{k} ($\\phi_v$ {'/'.join(sorted(v))})" for k, v in boxes.items())
    # a point's runs may come from several starts (a list)
    starts = "/".join(sorted({str(st) for b in stats
                              for st in (b.get("start") if isinstance(b.get("start"), list) else [b.get("start") or "random"])}))
    strain = span(int(round(s)) for b in stats for s in b["strain"])
    return (f"Squares: direct simulation of the suspension (B), N = {span(b['n'] for b in stats)} in a box "
            f"{box_text} by H, nsub {span(b['nsub'] for b in stats)}, start {starts}, {span(runs)} "
            f"run{'s' if max(runs) > 1 else ''} a point to strain {strain}; error bars: "
            f"the slow-mode error, or the runs' scatter where larger.")


def calibration_note(system, c, pulls):
    """Caption note on a system's calibrated model (dotted): its n0 and xi with errors, the fit,
    and ``pulls`` [(X_f, species, (B - model) / B error)] at the X_f not used in the fit."""
    fit = ", ".join(f"{x:g}" for x in c["fit_xf"])
    text = (f"Dotted ({system}): master eq. calibrated to the B points ({c['method'].replace('_', '-')} fit "
            f"to $X_f$ = {fit}): $n_0$ = {c['n0']['n0']:.4g} $\\pm$ {c['n0']['n0_err']:.2g}, $\\xi$ = "
            f"{c['xi']['xi']:.3g} $\\pm$ {c['xi']['xi_err']:.2g}{' (on its bound)' if c['xi']['on_bound'] else ''}, "
            f"$\\chi^2$ = {c['xi']['chi2']:.3g}")
    if pulls:
        text += ("; B $-$ calibrated model at the $X_f$ not fitted, in B errors: "
                 + ", ".join(f"$X_f$ {x:g} {sp} {p:+.1f}" for x, sp, p in sorted(pulls)) + ".")
    else:
        text += "; no B point outside the fit to test it on."
    return text


def master_flags(*masters):
    """CSV flags of a master row: ``reliable`` = "symmetry_broken" where any of the master
    solutions it is made of had an unstable symmetric state, else empty."""
    return ["symmetry_broken" if any(m.get("symmetry_broken") for m in masters) else "", ""]


def master_label(label, *masters):
    """Legend label of a master curve, saying when a symmetric state was unstable."""
    if any(m.get("symmetry_broken") for m in masters):
        return label + " (symmetric state unstable: the stable one)"
    return label


def master_grid_err(m, sp):
    """Grid error of the master equation's d̂ of ``sp`` (``dhat_grid_err``), or "" if the JSON has none."""
    e = m.get("dhat_grid_err") or {}
    return float(e[sp]) if sp in e else ""


def dhat_series(pts, system, case, sp, xfs):
    """(xf, hmc d̂, hmc err, master d̂, hmc point) of species sp over the X_f where it is present."""
    rows = []
    for x in sorted(xfs):
        h, m = pts[(system, case, x)]
        if sp in h["dhat"]:
            rows.append((x, h["dhat"][sp], h["dhat_err"][sp], m["dhat"][sp], h))
    return rows


def errorbar_flagged(ax, x, y, yerr, reliable, label, **kw):
    """Error bars with reliable points filled and unreliable ones open (one legend entry each kind).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    x, y, yerr : sequence of float
    reliable : sequence of bool
        Per point (a scalar is broadcast): False draws the marker unfilled.
    label : str
        Legend label; the open points get ``label + ", error unreliable"``.
    **kw
        Passed to :meth:`~matplotlib.axes.Axes.errorbar` (``fmt``, ``color``, ...).
    """
    n = len(x)
    rel = [bool(reliable)] * n if isinstance(reliable, bool) else [bool(r) for r in reliable]
    for want, extra, lab in ((True, {}, label), (False, OPEN, f"{label}, error unreliable")):
        idx = [i for i in range(n) if rel[i] == want]
        if idx:
            ax.errorbar([x[i] for i in idx], [y[i] for i in idx], yerr=[yerr[i] for i in idx], label=lab,
                        **{**kw, **extra})


def unreliable_note(points):
    """Caption note naming the HMC points flagged ``error_reliable: false``, or "" if none.

    Parameters
    ----------
    points : iterable of (system, case, xf, hmc point JSON)

    Returns
    -------
    str
        E.g. "Open markers: HMC error not reliable (window < 40 tau_int): phi04 case A
        X_f = 0.5 (burn-in 50 %); ..." grouped by system and case.
    """
    bad = {}
    for system, case, x, h in points:
        if not h["error_reliable"]:
            bad.setdefault((system, case), {})[float(x)] = float(h["burn_in_fraction"])
    if not bad:
        return ""
    parts = []
    for (system, case), xs in sorted(bad.items()):
        items = ", ".join(f"{x:g} ({100 * b:.0f} %)" for x, b in sorted(xs.items()))
        parts.append(f"{system} case {case}: $X_f$ = {items}")
    return ("Open markers: HMC error bars not reliable (stationary window < 40 $\\tau_{int}$; "
            "burn-in fraction in brackets) at " + "; ".join(parts) + ".")


def add_note(fig, text, width=150):
    """Write ``text`` (wrapped) under the figure; no-op for an empty note."""
    if text:
        fig.text(0.01, -0.01, "\n".join(caption_lines(text, width)), ha="left", va="top", fontsize=6,
                 color="0.25")


def y_over_H(y, H):
    return [v / H for v in y]


#: the caption's words for open markers (the figure keeps a short caption; the notes file names them)
OPEN_CAPTION = ("Open markers: error bars not reliable (HMC: stationary window < 40 $\\tau_{int}$; B: also "
                "fewer than 8 slow-mode blocks or capsules that keep their layers).")


def caption_lines(text, width=150) -> list[str]:
    """The caption as it is set under a figure: ``text`` wrapped at ``width`` characters."""
    import textwrap

    return textwrap.wrap(text, width) if text else []


def finish(fig, sm, rows, drawn, log, extra_note="", caption=None):
    """Lay out; write PDF, CSV and the notes; log.

    Under the figure goes a short ``caption`` (what the markers and curves are, at most three
    lines; default: the open markers' meaning where there are any) and the name of the notes
    file; the notes (output ``notes``: the unreliable points with their burn-in, then
    ``extra_note``: B runs, calibration) go to that file and the log.
    """
    from _wf import atomic_savefig, write_rows
    from margio.files import write_text

    fig.tight_layout()
    note = unreliable_note((s, c, x, p) for (s, c, x), p in drawn.items())
    if extra_note:
        note = (note + " " if note else "") + extra_note
    if caption is None:
        caption = OPEN_CAPTION if any(not p["error_reliable"] for p in drawn.values()) else ""
    notes = getattr(sm.output, "notes", None)
    if note and notes:
        caption = (caption + " " if caption else "") + f"Details: {Path(notes).name}."
    add_note(fig, caption)
    atomic_savefig(fig, sm.output.pdf)
    write_rows(sm.output.csv, HEADER, rows)
    if notes:
        write_text(notes, "\n".join(caption_lines(note, 100)) + "\n" if note else "no notes\n")
    log(f"wrote {sm.output.pdf} and {len(rows)} rows" + (f"; {note}" if note else ""))
