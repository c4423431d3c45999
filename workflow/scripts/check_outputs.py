"""Check that a finished workflow run left non-trivial figures and figure data.

    python workflow/scripts/check_outputs.py [--results results] [--configfile workflow/config/smoke.yaml]
                                             [--figures 2]

For fig1..fig4: the PDF exists and is a PDF of some size; the CSV has the long-format
header, only finite numbers, and the rows the figure must draw: v_m of both species and
Δ of the four pairs (fig1); d̂ of both species by HMC and master equation for every
system of figures.fig2, and n̂ of both species (fig2); n̂ of both species for cases A, B, C
at every X_f of figures.fig3 (fig3); Δd̂ of both species for cases A, B, C (fig4).
Every HMC row carries its point's ``reliable`` flag (true/false) and burn-in fraction.  An HMC
point of the preset whose error bar is not reliable (``error_reliable: false`` in
results/hmc/<system>/<case>/xf<X_f>.json: a stationary window shorter than 40 τ_int) fails the
check, naming the point, unless the preset sets ``checks.allow_unreliable: true`` (the smoke
preset, whose runs are tiny by design), in which case each such point is still listed as a note.
``--figures`` checks only the figures named (``--figures 2`` after the main command,
``snakemake -c2 results/fig2.pdf``) and the HMC points they draw.
Exit 0 when all hold, 1 with one line per failure otherwise.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

import yaml

from hmc.model import present_species
from margio.tables import PAIRS, SPECIES

HEADER = ["panel", "quantity", "method", "system", "case", "species", "xf", "x_name", "x", "value", "err", "reliable",
          "burn_in_fraction"]


def fmt(x):
    return f"{float(x):g}"


def _number(v):
    try:
        return float(v)
    except ValueError:
        return float("nan")


FIGURES = (1, 2, 3, 4)


def hmc_points(results: Path, cfg: dict, figures=FIGURES):
    """(system, case, X_f, path) of every HMC point of the preset (systems x cases x xf) that the
    ``figures`` draw: fig2 case A of its systems, fig3 and fig4 every case of their system."""
    f = cfg["figures"]
    drawn = set()
    if 2 in figures:
        drawn |= {(s, "A") for s in f["fig2"]["systems"]}
    for n in (3, 4):
        if n in figures:
            drawn |= {(f[f"fig{n}"]["system"], c) for c in cfg["systems"][f[f"fig{n}"]["system"]]["cases"]}
    return [(system, case, fmt(x), results / "hmc" / system / case / f"xf{fmt(x)}.json")
            for system, sysm in cfg["systems"].items() for case in sysm["cases"] for x in cfg["xf"]
            if (system, case) in drawn]


def unreliable_points(results: Path, cfg: dict, figures=FIGURES):
    """The preset's HMC points flagged ``error_reliable: false``, and problems reading them.

    Returns
    -------
    (list of str, list of str)
        One line per unreliable point (naming system, case, X_f, file, unreliable
        replicas and burn-in fraction), and one per missing or unreadable point.
    """
    flagged, bad = [], []
    for system, case, xf, path in hmc_points(results, cfg, figures):
        try:
            h = json.loads(path.read_text())
            ok, burn = h["error_reliable"], float(h["burn_in_fraction"])
        except (OSError, ValueError, KeyError) as e:
            bad.append(f"{path}: HMC point missing or without error_reliable/burn_in_fraction ({e})")
            continue
        if not ok:
            flagged.append(f"HMC point {system} case {case} X_f = {xf} ({path}) has error_reliable false "
                           f"(stationary window < 40 tau_int in replicas {h.get('unreliable_replicas')}; "
                           f"burn-in {100 * burn:.0f} % of the run)")
    return flagged, bad


def check(results: Path, cfg: dict, notes: list | None = None, figures=FIGURES) -> list[str]:
    """Problems of a finished run (one line each) in the ``figures``; notes (allowed unreliable
    points) go to ``notes``."""
    bad = []
    rows = {}
    for n in figures:
        pdf, csvf = results / f"fig{n}.pdf", results / f"fig{n}.csv"
        if not pdf.is_file():
            bad.append(f"{pdf}: missing")
        elif pdf.read_bytes()[:5] != b"%PDF-" or pdf.stat().st_size < 5000:
            bad.append(f"{pdf}: not a PDF or nearly empty ({pdf.stat().st_size} bytes)")
        if not csvf.is_file():
            bad.append(f"{csvf}: missing")
            rows[n] = []
            continue
        with open(csvf, newline="") as fh:
            r = list(csv.reader(fh))
        if not r or r[0] != HEADER:
            bad.append(f"{csvf}: header {r[0] if r else None} is not {HEADER}")
            rows[n] = []
            continue
        rows[n] = [dict(zip(HEADER, x)) for x in r[1:]]
        if len(rows[n]) < 10:
            bad.append(f"{csvf}: only {len(rows[n])} rows")
        for i, x in enumerate(rows[n], start=2):
            hmc = x["method"] == "HMC"
            # err: HMC statistical error (always), master grid error or nothing (empty) otherwise
            for k in ("x", "value", "err") + (("burn_in_fraction",) if hmc else ()):
                if k == "err" and not hmc and x[k] == "":
                    continue
                if not math.isfinite(_number(x[k])):
                    bad.append(f"{csvf}: line {i}: {k} = {x[k]!r} is not a finite number")
                    break
            if hmc and x["reliable"] not in ("true", "false"):
                bad.append(f"{csvf}: line {i}: HMC row with reliable = {x['reliable']!r} (want true or false)")

    def need(n, what, **sel):
        if n not in figures:
            return
        got = [x for x in rows.get(n, []) if all(x[k] == v for k, v in sel.items())]
        if not got:
            bad.append(f"results/fig{n}.csv: no rows for {what} ({', '.join(f'{k}={v}' for k, v in sel.items())})")
        elif len({x["value"] for x in got}) < 2 and len(got) > 2:
            bad.append(f"results/fig{n}.csv: {what} is constant ({got[0]['value']})")

    for sp in SPECIES:
        need(1, f"v_m of {sp}", quantity="vm", species=sp)
    for p in PAIRS:
        need(1, f"Delta^{p}", quantity="Delta", species=p)
    if 1 in figures and (not (results / "fig1_collision.png").is_file()
                         or (results / "fig1_collision.png").stat().st_size < 2000):
        bad.append(f"{results / 'fig1_collision.png'}: missing or empty rendering")
    f = cfg["figures"]
    for system in f["fig2"]["systems"]:
        for sp in SPECIES:
            for m in ("HMC", "master"):
                need(2, f"dhat of {sp} by {m}", quantity="dhat", method=m, system=system, case="A", species=sp)
    if f["fig2"].get("bi"):  # the B points of every configured (system, X_f) that fig2 draws
        for system in f["fig2"]["systems"]:
            for x in cfg["suspension"]["runs"].get(system, []):
                for sp in present_species(float(x)):
                    need(2, f"B dhat of {sp} at X_f={x}", quantity="dhat", method="BI", system=system,
                         species=sp, xf=fmt(x))
    for sp in SPECIES:
        for m in ("HMC", "master"):
            need(2, f"nhat of {sp} by {m}", quantity="nhat", method=m, species=sp, xf=fmt(f["fig2"]["nhat_xf"]))
    for case in ("A", "B", "C"):
        for sp in SPECIES:
            for x in f["fig3"]["xf"]:
                for m in ("HMC", "master"):
                    need(3, f"nhat of {sp}, case {case}, X_f={x}, {m}", quantity="nhat", case=case, species=sp,
                         xf=fmt(x), method=m)
            for m in ("HMC", "master"):
                need(4, f"delta_dhat of {sp}, case {case}, {m}", quantity="delta_dhat", case=case, species=sp,
                     method=m)
    allow = bool(cfg.get("checks", {}).get("allow_unreliable", False))
    flagged, unread = unreliable_points(results, cfg, figures)
    bad += unread
    for line in flagged:
        if allow:
            if notes is not None:
                notes.append(line + "; allowed by checks.allow_unreliable")
        else:
            bad.append(line + ": run longer (hmc.strain) or more replicas")
    return bad


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", type=Path, default=Path("results"))
    ap.add_argument("--configfile", type=Path, default=Path("workflow/config/fast.yaml"))
    ap.add_argument("--figures", type=int, nargs="+", choices=FIGURES, default=list(FIGURES),
                    help="check only these figures (default: 1 2 3 4)")
    a = ap.parse_args(argv)
    cfg = yaml.safe_load(a.configfile.read_text())
    notes = []
    figures = tuple(sorted(set(a.figures)))
    bad = check(a.results, cfg, notes, figures)
    for b in notes:
        print(f"check_outputs: note: {b}")
    for b in bad:
        print(f"check_outputs: {b}")
    n = sum(1 for k in figures if (a.results / f"fig{k}.csv").is_file())
    print(f"check_outputs: {a.results}: {n}/{len(figures)} figure CSVs, {len(bad)} problem(s)")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
