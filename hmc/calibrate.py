"""Calibration of the model's two parameters, n0 and xi, against measured d-hat (the paper's way).

Kumar & Graham (2012), "Validation": n0 is tuned so that the model's d-hat of the
pure stiff suspension matches the boundary-integral (BI) value; then, with n0
fixed, xi is tuned so that both species' d-hat of the X_f = 0.5 mixture match.
Here "match" is weighted least squares on the steady master equation
(:func:`hmc.master.solve`, the N_p -> infinity limit of the HMC):

* n0: the root of d_s(n0) = d_B (one equation, one unknown; Brent's method on a
  bracket found by doubling), with sigma_n0 = sigma_B / |d d_s/d n0| (linear error
  propagation, the derivative by central differences at the root);
* xi: the minimum of chi^2(xi) = sum_a ((d_a(xi; n0) - d_a^B) / sigma_a^2)^2 over
  xi in [0, 1] (bounded Brent), with sigma_xi^2 = 2 / chi''(xi) (the curvature at
  the minimum by central differences; where the minimum is on a bound the error
  is the one-sided distance at which chi^2 rises by 1).  The n0 error is
  propagated into xi by the sensitivity d xi / d n0 of the minimum
  (sigma_xi,total^2 = sigma_xi^2 + (d xi / d n0)^2 sigma_n0^2).

The errors are those of the fit to the given d-hat errors (the BI batch-means
errors); the model's own discretisation error (master cells) is far below them
(``cells`` sets it).
"""
from __future__ import annotations

import math
import time

import numpy as np

from . import master
from . import tables as tb


def _dhat(tables, xf, xi, n0, cells, case="A"):
    model = tb.suspension(tables, xf, xi, case)
    r = master.solve(model, n0, cells, stability_check=True)
    return r.dhat


def fit_n0(tables, dhat, err, xf: float = 0.0, cells: int = 128, n0_guess: float = 0.05,
           species: str = "s", xi: float = 1.0) -> dict:
    """n0 such that the model's d-hat of ``species`` in the suspension at ``xf`` equals ``dhat``.

    Parameters
    ----------
    tables : hmc.tables.Tables
    dhat, err : the measured d-hat and its standard error (> 0)
    xf : floppy fraction of the calibrating suspension (0: pure stiff, the paper's)
    cells : master-equation cells
    species : the species whose d-hat is matched;  xi : the mixing parameter held
        (irrelevant in a pure suspension)

    Returns
    -------
    dict ``n0``, ``n0_err``, ``slope`` (d d-hat / d n0 at the root), ``model_dhat``,
    ``solves``.
    """
    if not (math.isfinite(dhat) and 0 < dhat < 1):
        raise ValueError(f"d-hat must be in (0, 1), got {dhat}")
    if not (math.isfinite(err) and err > 0):
        raise ValueError(f"the d-hat error must be > 0, got {err}")
    from scipy.optimize import brentq

    count = [0]

    def g(n0):
        count[0] += 1
        return _dhat(tables, xf, xi, n0, cells)[species] - dhat

    # more collisions (larger n0) push the stiff species out: d-hat rises with n0; bracket
    lo, hi = n0_guess / 2, n0_guess * 2
    glo, ghi = g(lo), g(hi)
    for _ in range(40):
        if glo * ghi < 0:
            break
        if glo > 0:                 # d-hat too large even at lo: smaller n0
            hi, ghi = lo, glo
            lo /= 4
            glo = g(lo)
        else:
            lo, glo = hi, ghi
            hi *= 4
            ghi = g(hi)
    else:
        raise ValueError(f"d-hat {dhat:g} is not reached by any n0 in [{lo:.3g}, {hi:.3g}]")
    n0 = brentq(g, lo, hi, xtol=1e-10 * hi, rtol=1e-10)
    h = 1e-3 * n0
    slope = (g(n0 + h) - g(n0 - h)) / (2 * h)
    return dict(n0=float(n0), n0_err=float(err / abs(slope)), slope=float(slope),
                model_dhat=float(g(n0) + dhat), solves=count[0])


def fit_xi(tables, n0: float, xf: float, dhat: dict, err: dict, cells: int = 128,
           n0_err: float = 0.0) -> dict:
    """xi minimising chi^2 of both species' d-hat in the mixture at ``xf`` with n0 fixed.

    ``dhat``/``err``: {"s": ..., "f": ...}.  Returns ``xi``, ``xi_err`` (fit, with the
    n0 error propagated when ``n0_err`` > 0), ``xi_err_fit`` (d-hat errors alone),
    ``chi2``, ``model_dhat``, ``on_bound``, ``solves``.
    """
    if not 0 < xf < 1:
        raise ValueError(f"xi is fitted to a mixture: 0 < X_f < 1, got {xf}")
    for a in ("s", "f"):
        if not (math.isfinite(dhat[a]) and 0 < dhat[a] < 1):
            raise ValueError(f"d-hat of {a} must be in (0, 1), got {dhat[a]}")
        if not (math.isfinite(err[a]) and err[a] > 0):
            raise ValueError(f"the d-hat error of {a} must be > 0, got {err[a]}")
    from scipy.optimize import minimize_scalar

    count = [0]

    def chi2(xi, n=n0):
        count[0] += 1
        d = _dhat(tables, xf, float(np.clip(xi, 0.0, 1.0)), n, cells)
        return sum(((d[a] - dhat[a]) / err[a]) ** 2 for a in ("s", "f"))

    def best(n):
        # coarse scan, then bounded Brent about the best scan point (chi^2 can be flat)
        grid = np.linspace(0.0, 1.0, 11)
        vals = [chi2(x, n) for x in grid]
        k = int(np.argmin(vals))
        a, b = grid[max(k - 1, 0)], grid[min(k + 1, 10)]
        r = minimize_scalar(lambda x: chi2(x, n), bounds=(a, b), method="bounded",
                            options={"xatol": 1e-6})
        return (r.x, r.fun) if r.fun <= vals[k] else (grid[k], vals[k])

    xi, c0 = best(n0)
    h = 1e-3
    on_bound = xi - h < 0 or xi + h > 1
    if not on_bound:
        curv = (chi2(xi + h) - 2 * c0 + chi2(xi - h)) / h ** 2
        err_fit = math.sqrt(2.0 / curv) if curv > 0 else math.inf
    else:
        # one-sided: where chi^2 rises by 1 away from the bound
        from scipy.optimize import brentq

        inward = 1.0 if xi - h < 0 else -1.0
        f = lambda s: chi2(xi + inward * s) - c0 - 1.0  # noqa: E731
        err_fit = brentq(f, 0.0, 1.0) if f(1.0) > 0 else math.inf
    total = err_fit
    sens = None
    if n0_err > 0 and math.isfinite(err_fit):
        dn = 0.5 * n0_err
        xp, _ = best(n0 + dn)
        xm, _ = best(n0 - dn)
        sens = (xp - xm) / (2 * dn)
        total = math.hypot(err_fit, sens * n0_err)
    d = _dhat(tables, xf, xi, n0, cells)
    return dict(xi=float(xi), xi_err=float(total), xi_err_fit=float(err_fit), chi2=float(c0),
                dxi_dn0=None if sens is None else float(sens), on_bound=bool(on_bound),
                model_dhat={a: float(d[a]) for a in ("s", "f")}, solves=count[0])


def calibrate(tables, pure: tuple, mixture: tuple, cells: int = 128) -> dict:
    """The paper's two-step calibration.

    ``pure`` = (d-hat, err) of the pure stiff suspension; ``mixture`` = (X_f, d_s, err_s,
    d_f, err_f).  Returns {"n0": fit_n0(...), "xi": fit_xi(...), "wall_time_s": ...}.
    """
    t0 = time.perf_counter()
    n = fit_n0(tables, pure[0], pure[1], cells=cells)
    xf, ds, es, df, ef = mixture
    x = fit_xi(tables, n["n0"], xf, {"s": ds, "f": df}, {"s": es, "f": ef}, cells=cells,
               n0_err=n["n0_err"])
    return {"n0": n, "xi": x, "cells": cells, "wall_time_s": time.perf_counter() - t0}
