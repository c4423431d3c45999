"""Synthetic tables of the model, for tests, benchmarks and trying the workflow without BI runs.

:func:`synthetic_tables`: the migration law of a point force above each wall superposed in the
slit, v_m = A (1/y^2 - 1/(H - y)^2) (Smart & Leighton 1991 give the 1/y^2 far field of a
deformable drop), and a smooth Delta^{ab}(delta) = c_ab (1 - (delta/delta_cut)^2)^2 in the
paper's ordering Delta^fs < Delta^ff, Delta^ss < Delta^sf.

:func:`sized_tables`: species of any names and rest radii r, with the same laws on each
species' own scales, v_m = A ((r/y)^2 - (r/(H - y))^2) on [r, H - r] and
Delta^{ab} = c_ab (1 - (delta/cut_ab)^2)^2 up to the pair's cut-off (:func:`margio.tables.pair_cutoff`),
each with a sidecar recording its radius.

:func:`dense_tables`: the same migration law with the amplitudes U_s = 0.156, U_f = 0.212 and
Delta^{ab}(delta) = A_ab delta exp(-delta/0.7) (A_ss 0.50, A_ff 0.40, A_sf 0.62, A_fs 0.28): a
suspension whose symmetric steady state is unstable at n0 = 0.093, xi = 0.63
(:data:`N0_DENSE`, :data:`XI_DENSE`; the master equation's stability tests and benchmark).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from margio import tables as contract

from .tables import DELTA_CUT, PAIRS, SPECIES, accessible, slit_width

DENSE_U = (0.156, 0.212)
DENSE_A = dict(zip(PAIRS, (0.50, 0.40, 0.62, 0.28)))  # ss, ff, sf, fs
N0_DENSE, XI_DENSE = 0.093, 0.63


def write_table(path, columns, x, v):
    """Write a two-column table."""
    path = Path(path)
    with open(path, "w") as fh:
        fh.write(",".join(columns) + "\n")
        for a, b in zip(x, v):
            fh.write(f"{a:.17g},{b:.17g}\n")


def synthetic_tables(folder, confinement=0.197, amp=(0.02, 0.05), coef=None, n_y=81, n_delta=26,
                     delta_cut=DELTA_CUT):
    """Write synthetic tables: v_m = A (1/y^2 - 1/(H - y)^2) and a smooth Delta.

    Delta^{ab}(delta) = c_ab (1 - (delta/delta_cut)^2)^2, with default
    c = {ss: 0.3, ff: 0.25, sf: 0.4, fs: 0.15} (the paper's ordering
    Delta^fs < Delta^ff, Delta^ss < Delta^sf).  Returns the folder.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    H = slit_width(confinement)
    coef = coef or dict(zip(PAIRS, (0.3, 0.25, 0.4, 0.15)))
    y = np.linspace(*accessible(H), n_y)
    for sp, A in zip(SPECIES, amp):
        write_table(folder / f"migration_{sp}.csv", ("y", "vm"), y, A * (1 / y**2 - 1 / (H - y) ** 2))
    d = np.linspace(delta_cut / n_delta, delta_cut, n_delta)
    for p in PAIRS:
        write_table(folder / f"collision_{p}.csv", ("delta", "Delta"), d, coef[p] * (1 - (d / delta_cut) ** 2) ** 2)
    return folder


def dense_tables(folder, n_delta=50):
    """The dense suspension's tables (module docstring) in ``folder``; returns the folder."""
    folder = synthetic_tables(folder, amp=DENSE_U)
    d = np.linspace(DELTA_CUT / n_delta, DELTA_CUT, n_delta)
    for p, a in DENSE_A.items():
        write_table(Path(folder) / f"collision_{p}.csv", ("delta", "Delta"), d, a * d * np.exp(-d / 0.7))
    return folder


def sized_tables(folder, radii: dict, amp: dict, coef: dict, confinement=0.197, n_y=81, n_delta=26):
    """Write the tables of species of rest radii ``radii`` ({name: r}): ``amp[name]`` is A of
    v_m = A ((r/y)^2 - (r/(H - y))^2) on [r, H - r], ``coef[a + b]`` is c_ab of
    Delta^{ab} = c_ab (1 - (delta/cut_ab)^2)^2 on (0, cut_ab].  Every table gets a sidecar
    (its radius, and ``command`` naming this function).  Returns the folder."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    H = slit_width(confinement)
    made = {"command": "hmc.synthetic.sized_tables"}
    for a, r in radii.items():
        y = np.linspace(*accessible(H, r), n_y)
        contract.write(folder / contract.MIGRATION.filename(a), contract.MIGRATION, y,
                       amp[a] * ((r / y) ** 2 - (r / (H - y)) ** 2), H, provenance=made, radius=r)
    for a, ra in radii.items():
        for b, rb in radii.items():
            cut = contract.pair_cutoff(ra, rb)
            d = np.linspace(cut / n_delta, cut, n_delta)
            contract.write(folder / contract.COLLISION.filename(a + b), contract.COLLISION, d,
                           coef[a + b] * (1 - (d / cut) ** 2) ** 2, H, cut, provenance={**made, "radii": [ra, rb]},
                           radius=ra)
    return folder
