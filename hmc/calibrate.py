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

Where the pure stiff suspension was not simulated (or to use every measured d-hat at
once), :func:`fit_joint` fits n0 and xi together: the minimum of
chi^2(n0, xi) = sum_k ((d_k(n0, xi) - d_k^B) / sigma_k)^2 over all given points k
(X_f, species, d-hat, error), by trust-region least squares in (ln n0, xi) with xi in
[0, 1], and the Gauss-Newton covariance (J^T J)^-1 of the weighted residuals r_k = (d_k -
d_k^B) / sigma_k at the minimum (J by central differences); the two d-hat of one mixture
determine both parameters.  Where the minimum lies on a xi bound, n0's error is
1/|dr/dn0| and xi's the one-sided distance at which chi^2 (n0 held) rises by 1.

A steady-state calibration does not look at the approach to the steady state; that test is
:func:`transient_misfit`: the master equation in time (:func:`hmc.master.transient`) from the
measured start, against the measured d-hat_alpha(t), rms_alpha = <(d_alpha(t_k) -
d_alpha^B(t_k))^2>_k^(1/2) and the mean of ((d_alpha(t_k) - d_alpha^B(t_k)) / sigma_alpha(t_k))^2
over every stride-th record k (a shape measure: the records are correlated).

A model solve that fails inside a fit (:class:`hmc.master.NotConverged`, a non-finite
state) ends the fit with :class:`CalibrationError`, one line naming the trial point
(X_f, xi, n0, cells) and the solver's reason: a fit does not step around a point it
cannot solve, since the minimum or root may lie there.

The errors are those of the fit to the given d-hat errors (the BI batch-means
errors); the model's own discretisation error (master cells) is far below them
(``cells`` sets it).
"""
from __future__ import annotations

import math
import time

import numpy as np

from . import master
from margio.tables import FLOPPY, SPECIES, STIFF

from .model import present_species, suspension


class CalibrationError(RuntimeError):
    """A model solve failed at a trial point of a fit (a failed run, not bad input: exit code 1)."""

    exit_code = 1


def model_dhat(tables, xf, xi, n0, cells, case="A") -> dict:
    """The steady master equation's d-hat per species of the suspension at ``xf`` (the model a
    calibration fits, and what a calibrated model predicts).

    Raises :class:`CalibrationError` naming the point when the solve fails.
    """
    model = suspension(tables, xf, xi, case)
    try:
        r = master.solve(model, n0, cells, stability_check=True)
    except (master.NotConverged, FloatingPointError) as e:
        raise CalibrationError(f"the model solve at X_f {xf:g}, xi {xi:.10g}, n0 {n0:.10g} ({cells} cells, "
                               f"case {case}) failed: {e}") from e
    return r.dhat


def fit_n0(tables, dhat, err, xf: float = 0.0, cells: int = 128, n0_guess: float = 0.05,
           species: str = STIFF, xi: float = 1.0) -> dict:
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
        return model_dhat(tables, xf, xi, n0, cells)[species] - dhat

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
    for a in SPECIES:
        if not (math.isfinite(dhat[a]) and 0 < dhat[a] < 1):
            raise ValueError(f"d-hat of {a} must be in (0, 1), got {dhat[a]}")
        if not (math.isfinite(err[a]) and err[a] > 0):
            raise ValueError(f"the d-hat error of {a} must be > 0, got {err[a]}")
    from scipy.optimize import minimize_scalar

    count = [0]

    def chi2(xi, n=n0):
        count[0] += 1
        d = model_dhat(tables, xf, float(np.clip(xi, 0.0, 1.0)), n, cells)
        return sum(((d[a] - dhat[a]) / err[a]) ** 2 for a in SPECIES)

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
    d = model_dhat(tables, xf, xi, n0, cells)
    return dict(xi=float(xi), xi_err=float(total), xi_err_fit=float(err_fit), chi2=float(c0),
                dxi_dn0=None if sens is None else float(sens), on_bound=bool(on_bound),
                model_dhat={a: float(d[a]) for a in SPECIES}, solves=count[0])


def fit_joint(tables, points, cells: int = 128, n0_guess: float = 0.05) -> dict:
    """n0 and xi fitted together to every given d-hat (weighted least squares).

    Parameters
    ----------
    tables : hmc.tables.Tables
    points : sequence of (X_f, species, d-hat, error); at least one point of a mixture
        (0 < X_f < 1), and at least two points in all
    cells : master-equation cells;  n0_guess : where the search for n0 starts

    Returns
    -------
    dict ``n0`` {``n0``, ``n0_err``}, ``xi`` {``xi``, ``xi_err``, ``chi2``, ``on_bound``,
    ``model_dhat`` (one per point)}, ``covariance`` (2x2, n0 and xi; None on a bound),
    ``correlation``, ``fit_xf`` (the X_f fitted), ``dof`` (points - 2), ``solves``,
    ``method`` "joint".
    """
    pts = [(float(x), str(a), float(d), float(e)) for x, a, d, e in points]
    if len(pts) < 2:
        raise ValueError(f"n0 and xi need at least two d-hat, got {len(pts)}")
    if not any(0 < x < 1 for x, *_ in pts):
        raise ValueError("xi is fitted to a mixture: give at least one point with 0 < X_f < 1")
    for x, a, d, e in pts:
        if not 0 <= x <= 1:
            raise ValueError(f"X_f must be in [0, 1], got {x}")
        if a not in present_species(x):
            raise ValueError(f"species {a!r} is absent at X_f = {x:g}")
        if not (math.isfinite(d) and 0 < d < 1):
            raise ValueError(f"d-hat of {a} at X_f = {x:g} must be in (0, 1), got {d}")
        if not (math.isfinite(e) and e > 0):
            raise ValueError(f"the d-hat error of {a} at X_f = {x:g} must be > 0, got {e}")
    from scipy.optimize import least_squares

    count = [0]
    xfs = sorted({x for x, *_ in pts})

    def resid(n0, xi):
        # one solve per distinct X_f serves all its points
        count[0] += len(xfs)
        xi = float(np.clip(xi, 0.0, 1.0))
        d = {x: model_dhat(tables, x, xi, n0, cells) for x in xfs}
        return np.array([(d[x][a] - db) / e for x, a, db, e in pts])

    t0 = time.perf_counter()
    # start: n0 matching the first point at xi = 1/2, then the best xi of a coarse scan
    x0, a0, d0, e0 = pts[0]
    start = fit_n0(tables, d0, e0, xf=x0, cells=cells, n0_guess=n0_guess, species=a0, xi=0.5)
    count[0] += start["solves"]
    grid = np.linspace(0.0, 1.0, 6)
    xi_start = float(grid[int(np.argmin([np.sum(resid(start["n0"], x) ** 2) for x in grid]))])
    # trust-region least squares in (ln n0, xi): a handful of Jacobians, not a simplex crawl
    r = least_squares(lambda u: resid(math.exp(u[0]), u[1]),
                      [math.log(start["n0"]), min(max(xi_start, 1e-3), 1 - 1e-3)],
                      bounds=([math.log(1e-6), 0.0], [math.log(10.0), 1.0]),
                      method="trf", x_scale=[1.0, 0.1], xtol=1e-10, ftol=1e-12, gtol=1e-12)
    n0, xi = math.exp(r.x[0]), float(np.clip(r.x[1], 0.0, 1.0))
    r0 = resid(n0, xi)
    c0 = float(r0 @ r0)
    hn, hx = 1e-3 * n0, 1e-3
    on_bound = xi - hx < 0 or xi + hx > 1
    # Jacobian of the weighted residuals at the minimum (central differences; one-sided in xi
    # at a bound); Gauss-Newton covariance (J^T J)^-1, = 2 H^-1 of chi^2 where the fit is exact
    jn = (resid(n0 + hn, xi) - resid(n0 - hn, xi)) / (2 * hn)
    cov = corr = None
    if not on_bound:
        jx = (resid(n0, xi + hx) - resid(n0, xi - hx)) / (2 * hx)
        jtj = np.array([[jn @ jn, jn @ jx], [jn @ jx, jx @ jx]])
        if np.linalg.cond(jtj) < 1e12:
            cov = np.linalg.inv(jtj)
            n0_err, xi_err = math.sqrt(cov[0, 0]), math.sqrt(cov[1, 1])
            corr = float(cov[0, 1] / (n0_err * xi_err))
        else:                   # the data do not determine both parameters
            n0_err = xi_err = math.inf
    else:
        from scipy.optimize import brentq

        n0_err = 1.0 / math.sqrt(jn @ jn) if jn @ jn > 0 else math.inf
        inward = 1.0 if xi - hx < 0 else -1.0
        f = lambda s: float(np.sum(resid(n0, xi + inward * s) ** 2)) - c0 - 1.0  # noqa: E731
        xi_err = brentq(f, 0.0, 1.0) if f(1.0) > 0 else math.inf
    d = {x: model_dhat(tables, x, xi, n0, cells) for x in xfs}
    return {"method": "joint",
            "n0": dict(n0=float(n0), n0_err=float(n0_err)),
            "xi": dict(xi=xi, xi_err=float(xi_err), chi2=c0, on_bound=bool(on_bound),
                       model_dhat=[float(d[x][a]) for x, a, *_ in pts]),
            "covariance": None if cov is None else cov.tolist(), "correlation": corr,
            "points": [list(p) for p in pts], "fit_xf": xfs, "dof": len(pts) - 2,
            "solves": count[0],
            "cells": cells, "wall_time_s": time.perf_counter() - t0}


def transient_misfit(tables, xf, n0, xi, strain, dhat, err=None, nhat_init=None, cells: int = 128,
                     stride: int = 10, case: str = "A") -> dict:
    """How far the master equation in time misses a measured d-hat_alpha(t) from the same start.

    The model is :func:`hmc.master.transient` of the suspension at ``xf`` with (n0, xi), from
    ``nhat_init`` (as there; None: uniform) to ``strain[-1]``, recorded at the measurement's
    interval and interpolated to its strains.  It is compared at every ``stride``-th record:
    a suspension's records are correlated over tau_int, so the mean chi^2 per compared point
    is a measure of the shape's misfit, not a likelihood.  This tests the parameters a
    steady-state calibration gives where that calibration did not look: the approach to the
    steady state (and it shows whether the measured window was stationary).

    Parameters
    ----------
    tables : hmc.tables.Tables
    xf, n0, xi, case : the model (:func:`hmc.model.suspension`, :func:`hmc.master.transient`)
    strain : (T,) measured strains, increasing from the start
    dhat : {species: (T,)} measured d-hat; err : the same with their errors (> 0), or None
    cells : master-equation cells
    stride : compare every stride-th record

    Returns
    -------
    dict with ``rms`` {species: rms of model - measured}, ``chi2_per_point`` (mean over the
    compared records and species of ((model - measured) / err)^2; None without ``err``),
    ``points`` (compared records), ``model`` {species: (T,)} and ``mass_error``.
    """
    t = np.asarray(strain, float)
    if t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0):
        raise ValueError("transient_misfit: strain must be an increasing series of >= 2 records")
    if not stride >= 1:
        raise ValueError(f"transient_misfit: stride must be >= 1, got {stride}")
    species = sorted(dhat)
    if err is not None and sorted(err) != species:
        raise ValueError(f"transient_misfit: errors for {sorted(err)}, d-hat for {species}")
    for a in species:
        if np.shape(dhat[a]) != t.shape or not np.all(np.isfinite(dhat[a])):
            raise ValueError(f"transient_misfit: d-hat of {a} must be {t.size} finite values")
        if err is not None and (np.shape(err[a]) != t.shape or not np.all(np.asarray(err[a]) > 0)):
            raise ValueError(f"transient_misfit: the errors of {a} must be {t.size} values > 0")
    model = suspension(tables, xf, xi, case)
    if sorted(model.species) != species:
        raise ValueError(f"transient_misfit: measured species {species}, the model at X_f {xf:g} "
                         f"has {sorted(model.species)}")
    span = float(t[-1] - t[0])
    r = master.transient(model, n0, span, every=span / (t.size - 1), cells=cells,
                         nhat_init=nhat_init)
    m = {a: np.interp(t - t[0], r["strain"], r["dhat"][a]) for a in species}
    sel = np.arange(0, t.size, int(stride))
    rms = {a: float(np.sqrt(np.mean((m[a][sel] - np.asarray(dhat[a])[sel]) ** 2))) for a in species}
    chi2 = None
    if err is not None:
        chi2 = float(np.mean([((m[a][sel] - np.asarray(dhat[a])[sel]) / np.asarray(err[a])[sel]) ** 2
                              for a in species]))
    return {"rms": rms, "chi2_per_point": chi2, "points": int(sel.size), "model": m,
            "mass_error": r["mass_error"]}


def parameters(calibration: dict) -> tuple[float, float]:
    """(n0, xi) of a calibration (the dict of :func:`calibrate` or :func:`fit_joint`)."""
    return float(calibration["n0"]["n0"]), float(calibration["xi"]["xi"])


def pulls(calibration: dict, stats, model: dict) -> list:
    """The calibrated model tested where it was not fitted: (X_f, species, (d_B - d_model) /
    sigma_B) for every B statistics (``python -m hmc bi-stats`` dicts) at an X_f outside the
    calibration's ``fit_xf``; ``model``: {X_f: d-hat per species} of the calibrated model at
    (at least) those X_f."""
    out = []
    for b in stats:
        x = float(b["xf"])
        if x not in calibration["fit_xf"]:
            out += [(x, a, (b["dhat"][a] - model[x][a]) / b["dhat_err"][a]) for a in b["dhat"]]
    return out


def points(pure, mixture) -> list:
    """:func:`fit_joint` points from the two-step inputs: ``pure`` (d-hat, err) or None and
    ``mixture`` (X_f, d_s, err_s, d_f, err_f)."""
    xf, ds, es, df, ef = mixture
    pts = [] if pure is None else [(0.0, STIFF, pure[0], pure[1])]
    return pts + [(xf, STIFF, ds, es), (xf, FLOPPY, df, ef)]


def calibrate(tables, pure: tuple, mixture: tuple, cells: int = 128) -> dict:
    """The paper's two-step calibration.

    ``pure`` = (d-hat, err) of the pure stiff suspension; ``mixture`` = (X_f, d_s, err_s,
    d_f, err_f).  Returns {"method": "two_step", "n0": fit_n0(...), "xi": fit_xi(...),
    "fit_xf": [0, X_f], "wall_time_s": ...}.
    """
    t0 = time.perf_counter()
    n = fit_n0(tables, pure[0], pure[1], cells=cells)
    xf, ds, es, df, ef = mixture
    x = fit_xi(tables, n["n0"], xf, {STIFF: ds, FLOPPY: df}, {STIFF: es, FLOPPY: ef}, cells=cells,
               n0_err=n["n0_err"])
    return {"method": "two_step", "n0": n, "xi": x, "fit_xf": [0.0, float(xf)], "cells": cells,
            "wall_time_s": time.perf_counter() - t0}
