"""Statistics of direct suspension ("B") runs: d-hat and n-hat with errors, from run folders.

A run of ``python -m bie suspension`` leaves a run folder (:mod:`margio.runfolder`: its
``series.csv`` of centre heights per record, its summary and status).  From one run,
:func:`trajectory_statistics` gives d-hat(t), the MSER-5 burn-in, tau_int, the batch-means
error, the paper's n-hat, and two checks that the error can be trusted: the capsules'
layer memory (:func:`capsule_memory`: the correlation of each capsule's mean |y - H/2| in
the two halves of the window) and the slow-mode error (:func:`margio.timeseries.slow_mode_error`,
blocks that outlast the capsules' own correlation time).  :func:`suspension_statistics`
combines the seeds of one suspension (their scatter bounds the error from below from two
seeds) into the JSON that the figures and the calibration read, with each seed's
provenance.  :func:`relaxation_fit` fits d-hat(t) = d_inf + (d_0 - d_inf) e^{-t/tau};
:func:`seed_dhat_series`, :func:`nhat_windows` and :func:`start_profile` give the seeds'
transient; :func:`against_model` sets a run's d-hat beside the model's with pulls.

Definitions of the observables: :mod:`hmc.observables`; estimators: :mod:`margio.timeseries`.
"""

from __future__ import annotations

import math

import numpy as np

from margio.runfolder import read_series, run_record, run_status
from margio.tables import A_RADIUS, SPECIES, accessible

from .observables import bin_centres, dhat_series, kernel_profile, nhat_from_counts
from margio.timeseries import (batch_means, combine, finite_array, member_error, member_memory, mser,
                               n_batches_for, scatter_error, slow_mode_error, tau_int)

def trajectory_statistics(strain, y, species, H, n_bins: int = 20, burn_in=None, radius=A_RADIUS):
    """d-hat and n-hat of recorded trajectories (e.g. a BI suspension's series.csv).

    Parameters
    ----------
    strain : (T,) recorded strains, equally spaced
    y : (T, N) centre heights of the N particles at each record
    species : (N,) species index of each particle (0, 1, ...)
    H : slit width (units of a)
    n_bins : bins of the accessible region for n-hat
    burn_in : strain to discard (default: MSER-5 on the d-hat series of all species)
    radius : the smallest rest radius of the particles: the bins are of [r, H - r]

    Returns
    -------
    dict with ``dhat_t`` (T, S), and over the stationary window: ``dhat``,
    ``dhat_err`` (the slow-mode error, :func:`margio.timeseries.slow_mode_error` of the
    species' capsules: blocks of 10 times their own correlation time ``tau_capsule``, so the
    capsules' changes of layer are in it), ``dhat_err_batch`` (batch means of the species'
    mean d-hat, blocks of 10 tau_int of that mean: too small where the capsules keep their
    layers longer), ``dhat_err_capsules`` (:func:`margio.timeseries.member_error`: the
    capsules' own time means as samples, which needs no block to outlast their layers), ``nhat``,
    ``nhat_err`` (S, n_bins; batch means), ``tau`` (strain),
    ``burn_strain``, ``n_batches``, ``capsule_memory`` (:func:`capsule_memory`) and its limit
    ``memory_limit`` = 3/sqrt(N), ``layer_blocks`` (the slow-mode blocks the window holds per
    species), ``error_reliable_batch``: the window holds >= 40 tau_int (the HMC sampler's
    rule) and the particles do not keep their layers (memory <= limit), and
    ``error_reliable``: that and >= 8 slow-mode blocks for every species — a run too short
    for its slowest mode is flagged, not given a small error.
    """
    t = finite_array("strain", strain)
    y = finite_array("y", y)
    sp = np.asarray(species, dtype=int)
    if y.ndim != 2 or y.shape[0] != t.size or y.shape[1] != sp.size:
        raise ValueError(f"trajectory shapes disagree: strain {t.shape}, y {y.shape}, "
                         f"species {sp.shape}")
    if t.size < 8 or np.any(np.diff(t) <= 0):
        raise ValueError("need at least 8 records at increasing strain")
    every = float(np.mean(np.diff(t)))
    kinds, dhat_t = dhat_series(y, sp, H)
    d = mser(dhat_t) if burn_in is None else int(round(burn_in / every))
    window = dhat_t[d:]
    if window.shape[0] < 8:
        raise ValueError("stationary window too short: run longer")
    tau = tau_int(window)
    nb, reliable = n_batches_for(window.shape[0], tau)
    dh, dh_err = batch_means(window, nb)
    edges = np.linspace(*accessible(H, radius), n_bins + 1)
    per = window.shape[0] // nb
    hist = np.stack([np.stack([np.histogram(y[d + b * per:d + (b + 1) * per, sp == k], edges)[0]
                               for k in kinds]) for b in range(nb)])
    nh, nh_err = batch_means(nhat_from_counts(hist, H, radius), nb)
    memory = capsule_memory(y[d:], H)
    limit = 3.0 / np.sqrt(sp.size)
    # the same d-hat with blocks that outlast each capsule's own memory (its layer)
    members = [2.0 * np.abs(y[d:, sp == k] - H / 2) / H for k in kinds]
    layer = [slow_mode_error(x) for x in members]
    batch_ok = bool(reliable and not memory > limit)
    return dict(species=kinds.tolist(), dhat_t=dhat_t, dhat=dh,
                dhat_err=np.array([s["err"] for s in layer]), dhat_err_batch=dh_err,
                dhat_err_capsules=np.array([member_error(x) for x in members]), nhat=nh,
                nhat_err=nh_err, tau=tau * every, burn_strain=float(t[d] - t[0]),
                n_batches=nb, capsule_memory=memory, memory_limit=float(limit),
                tau_capsule=np.array([s["tau_members"] * every for s in layer]),
                layer_blocks=[s["n_blocks"] for s in layer], error_reliable_batch=batch_ok,
                error_reliable=bool(batch_ok and all(s["reliable"] for s in layer)))


def capsule_memory(y, H):
    """:func:`margio.timeseries.member_memory` of the particles' distance from the centreline
    |y - H/2| over the window ``y`` (T, N).

    Near 1 when particles keep their layers (a layered, jammed suspension): then d-hat of a
    species stays what its particles' start made it, and tau_int of the species' mean d-hat (which
    averages over particles that do not exchange) underestimates the error.
    :func:`trajectory_statistics` flags a window whose memory exceeds 3/sqrt(N) (3 sigma of
    independent halves) as not error_reliable.
    """
    return member_memory(np.abs(np.asarray(y, float) - H / 2))


def relaxation_fit(strain, series):
    """Exponential relaxation d(t) = d_inf + (d_0 - d_inf) exp(-t / tau), least squares.

    Parameters
    ----------
    strain : (T,) increasing strains
    series : (T,) the relaxing observable (e.g. one species' d-hat(t))

    Returns
    -------
    dict with ``tau``, ``tau_err``, ``d_inf``, ``d_inf_err``, ``d_0`` (fit values and the
    standard errors of the fit's covariance, residual-scaled), ``rms`` (residual) and
    ``resolved``: the record spans at least 3 tau and tau is determined to 30 %; an
    unresolved fit (tau beyond the record, no relaxation at all) keeps its numbers but
    says so, and one that fails gives None values with ``reason``.
    """
    from scipy.optimize import curve_fit

    t = finite_array("strain", strain)
    d = finite_array("series", series)
    if t.ndim != 1 or t.shape != d.shape or t.size < 8 or np.any(np.diff(t) <= 0):
        raise ValueError("relaxation_fit: need >= 8 records of (strain, value) at increasing strain")
    t0 = t - t[0]
    span = float(t0[-1])
    tail = d[int(0.7 * d.size):].mean()

    def model(x, d_inf, amp, rate):
        return d_inf + amp * np.exp(-rate * x)

    try:
        p, cov = curve_fit(model, t0, d, p0=(tail, d[0] - tail, 5.0 / span), maxfev=20000)
    except (RuntimeError, ValueError) as e:  # no convergence
        return dict(tau=None, tau_err=None, d_inf=None, d_inf_err=None, d_0=None, rms=None,
                    resolved=False, reason=f"fit failed: {e}")
    err = np.sqrt(np.abs(np.diag(cov))) if np.all(np.isfinite(cov)) else np.full(3, np.inf)
    rate, rate_err = p[2], err[2]
    if not rate > 0:
        return dict(tau=None, tau_err=None, d_inf=float(p[0]), d_inf_err=float(err[0]),
                    d_0=float(p[0] + p[1]), rms=float(np.sqrt(np.mean((model(t0, *p) - d) ** 2))),
                    resolved=False, reason="no relaxation (the fitted rate is not positive)")
    tau = 1.0 / rate
    tau_err = rate_err / rate ** 2
    return dict(tau=float(tau), tau_err=float(tau_err), d_inf=float(p[0]), d_inf_err=float(err[0]),
                d_0=float(p[0] + p[1]), rms=float(np.sqrt(np.mean((model(t0, *p) - d) ** 2))),
                resolved=bool(span >= 3 * tau and tau_err <= 0.3 * tau), reason=None)


def nhat_windows(strain, y, species, H, windows, n_bins: int = 20, radius=A_RADIUS):
    """n-hat of each species over successive strain windows (how a profile forms).

    Parameters
    ----------
    strain : (T,) recorded strains;  y : (T, N) centre heights;  species : (N,)
    H : slit width (units of a)
    windows : increasing strain edges [t_0, t_1, ...]; window k holds the records with
        t_k <= strain < t_{k+1} (the last one includes its end)
    n_bins : bins of the accessible region
    radius : the smallest rest radius of the particles: the bins are of [r, H - r]

    Returns
    -------
    (edges (K+1,), nhat (K, S, n_bins), records (K,)): a window without records is refused.
    """
    t = finite_array("strain", strain)
    y = finite_array("y", y)
    sp = np.asarray(species, dtype=int)
    w = finite_array("windows", windows)
    if w.ndim != 1 or w.size < 2 or np.any(np.diff(w) <= 0):
        raise ValueError("windows: need >= 2 increasing strain edges")
    kinds = np.unique(sp)
    edges = np.linspace(*accessible(H, radius), n_bins + 1)
    out, rec = [], []
    for k in range(w.size - 1):
        last = k == w.size - 2
        m = (t >= w[k]) & ((t <= w[k + 1]) if last else (t < w[k + 1]))
        if not m.any():
            raise ValueError(f"strain window [{w[k]:g}, {w[k + 1]:g}) holds no records")
        counts = np.stack([np.histogram(y[m][:, sp == a], edges)[0] for a in kinds])
        out.append(nhat_from_counts(counts, H, radius))
        rec.append(int(m.sum()))
    return edges, np.stack(out), np.array(rec)


def seed_dhat_series(series, H):
    """d-hat_alpha(t) of several seeds of one suspension, averaged on their common records.

    Parameters
    ----------
    series : list of (strain (T_i,), y (T_i, N), species (N,)), as :func:`read_series` gives
    H : slit width (units of a)

    Returns
    -------
    (strain (T,), kinds (S,), mean (T, S), err (T, S) or None): T is the shortest run's
    record count; err is the standard error over seeds, sd / sqrt(seeds) (None for one seed).
    """
    series = list(series)
    if not series:
        raise ValueError("seed_dhat_series: no runs")
    n_rec = min(s[0].size for s in series)
    t = np.asarray(series[0][0][:n_rec], float)
    kinds = np.unique(series[0][2])
    for s in series[1:]:
        if not np.allclose(s[0][:n_rec], t):
            raise ValueError("seed_dhat_series: the runs were recorded at different strains")
        if not np.array_equal(np.unique(s[2]), kinds):
            raise ValueError("seed_dhat_series: the runs hold different species")
    per = np.stack([dhat_series(y[:n_rec], sp, H)[1] for _, y, sp in series])  # seeds x T x S
    err = per.std(axis=0, ddof=1) / np.sqrt(per.shape[0]) if per.shape[0] > 1 else None
    return t, kinds, per.mean(axis=0), err


def spread_decay(rows, key: str, fit_from: float, agree: float) -> dict:
    """The log-linear fit of one species' spread between starts, spread = A e^{−t/τ}, against
    the window centres from ``fit_from`` on (``rows``: windows with ``strain_lo``,
    ``strain_hi`` and ``spread_<key>``, "" where fewer than two starts reach it): τ (strain;
    None where the spread does not fall) and the strain at which the fit reaches ``agree``;
    fewer than 3 windows give no fit."""
    t = np.array([0.5 * (r["strain_lo"] + r["strain_hi"]) for r in rows if r[f"spread_{key}"] != ""])
    d = np.array([r[f"spread_{key}"] for r in rows if r[f"spread_{key}"] != ""], dtype=float)
    keep = (t >= fit_from) & (d > 0)
    out = {"windows": int(keep.sum()), "tau": None, "agree_at": None}
    if keep.sum() < 3:
        return out
    slope, intercept = np.polyfit(t[keep], np.log(d[keep]), 1)
    if slope < 0:
        out.update(tau=float(-1.0 / slope), agree_at=float((intercept - math.log(agree)) / -slope))
    return out


def start_profile(series, H, width: float = 0.25):
    """The seeds' common start as master-equation initial profiles: {"s"/"f": (y, density)},
    the :func:`kernel_profile` of all seeds' first-record centres of each species."""
    series = list(series)
    kinds = np.unique(series[0][2])
    return {SPECIES_KEYS[int(q)]: kernel_profile(np.concatenate([y[0, sp == q] for _, y, sp in series]),
                                                 H, width) for q in kinds}


#: the names of a run's capsule kinds 0 and 1 (its --ca CA_S CA_F): the binary's
SPECIES_KEYS = dict(enumerate(SPECIES))


#: a suspension run's options that the statistics of several seeds must share (and the seed)
RUN_KEYS = ("ca", "xf", "phi", "n", "confinement", "nsub", "bending", "repulsion", "start", "aspect",
            "seed")


#: seeds from which their scatter bounds a BI suspension's errors from below (see suspension_statistics)
BI_MIN_SEEDS_FOR_SCATTER = 2


def suspension_statistics(runs, H, n_bins: int = 12, burn_in=None, until=None):
    """d-hat and n-hat of one suspension (one system and X_f) from all its seeds.

    Each run folder's ``series.csv`` goes through :func:`trajectory_statistics`
    (MSER-5 burn-in unless ``burn_in`` strain is given, tau_int, the slow-mode error, the
    paper's n-hat); the seeds are combined by :func:`margio.timeseries.combine`, weighted by
    their stationary strain, as HMC replicas are, except that the seed scatter bounds the
    error from below already at ``BI_MIN_SEEDS_FOR_SCATTER`` (2) seeds: few seeds are all a
    BI series has, and where there are several their scatter is the one error that holds
    every mode.  ``error_reliable`` is true only when every seed's is (its window holds
    >= 40 tau_int, its capsules do not keep their layers, and >= 8 slow-mode blocks).

    Parameters
    ----------
    runs : folders of ``python -m bie suspension`` runs (same system and X_f)
    H : slit width (units of a)
    n_bins : bins of the accessible region for n-hat
    burn_in : strain discarded from the start of every run (None: MSER-5 per run).  Runs from
        different starts (``--start``) are combined only with a burn-in given: the strain by
        which they have forgotten their start (``python -m benchmarks suspension starts``)
    until : strain after which every run's records are left out (None: all of them), e.g. to
        take the seeds of a point over a common length when one of them ran on

    Returns
    -------
    dict (JSON-ready) with species keys "s"/"f" as the HMC JSONs: ``start`` (the runs' start, or
    the sorted list of their starts where they differ), ``dhat``,
    ``dhat_err`` (the seeds' slow-mode errors combined, bounded below by their scatter) and
    beside it ``dhat_err_batch`` (the seeds' batch-means errors combined, no scatter: what a
    run's correlation time alone would claim), ``dhat_err_capsules`` (the seeds' capsule errors,
    :func:`trajectory_statistics`, combined as ``dhat_err``) and ``dhat_err_scatter`` (None for one seed),
    per seed ``tau_capsule_strain``, ``layer_blocks`` and ``error_reliable_batch``,
    ``dhat_seeds``, ``nhat`` (``y``, per species and ``<sp>_err``),
    ``until``, per seed ``strain`` (last record used), ``burn_strain``, ``tau_strain``,
    ``window_over_tau``, ``capsule_memory``, ``memory_limit``, and ``provenance`` (each run's provenance or summary,
    and its ``status`` from its summary: :func:`margio.files.run_status`).
    """
    import os

    runs = list(runs)
    if not runs:
        raise ValueError("suspension_statistics: no runs")
    per, weights, prov, last, radii = [], [], [], [], []
    for run in runs:
        t, y, species = read_series(os.path.join(run, "series.csv"))
        if until is not None:
            keep = t <= until + 1e-9
            if keep.sum() < 2:
                raise ValueError(f"{run}: no records up to strain {until:g} (its first is at {t[0]:g})")
            t, y = t[keep], y[keep]
        src, rec = run_record(run)
        cfg = rec.get("config", rec)  # a copied run keeps its options under "config"
        radii.append([float(r) for r in cfg.get("radii", [1.0, 1.0])])
        st = trajectory_statistics(t, y, species, H, n_bins=n_bins, burn_in=burn_in, radius=min(radii[-1]))
        if per and st["species"] != per[0]["species"]:
            raise ValueError(f"{run}: species {st['species']}, the first run has {per[0]['species']}")
        per.append(st)
        weights.append(float(t[-1] - t[0]) - st["burn_strain"])
        last.append(float(t[-1]))
        opts = {"start": "random", "aspect": 1.0,   # runs from before these options had none
                **{k: cfg[k] for k in RUN_KEYS if k in cfg}}
        if isinstance(opts.get("repulsion"), dict):     # summary.json: {gap, strength}
            opts["repulsion"] = [opts["repulsion"]["gap"], opts["repulsion"]["strength"]]
        prov.append(dict(run=run, source=src, status=run_status(run), **{k: rec[k] for k in
                    ("sessions", "records_to_strain", "copied_at_commit", "wall_s") if k in rec},
                    **opts))
    for k in RUN_KEYS[:-1]:  # all but the seed must agree (the start: see below)
        vals = {repr(p.get(k)) for p in prov}
        if len(vals) > 1 and not (k == "start" and burn_in is not None):
            raise ValueError(f"suspension_statistics: the runs differ in {k}: {sorted(vals)}"
                             + (" (runs from different starts are combined only past a common burn-in, "
                                "the strain by which they have forgotten their start: give burn_in)"
                                if k == "start" else ""))
    pairs = [(p["start"], p.get("seed")) for p in prov]
    if len(set(pairs)) < len(pairs):
        raise ValueError(f"suspension_statistics: a run is given twice (start, seed): {sorted(pairs)}")
    starts = sorted({p["start"] for p in prov})
    if any(r != radii[0] for r in radii):
        raise ValueError(f"suspension_statistics: the runs differ in radii: {radii}")
    kinds = per[0]["species"]
    unit = radii[0] == [1.0, 1.0]
    out = {"method": "BI", "H": float(H), **{k: prov[0].get(k) for k in RUN_KEYS[:-1]},
           "start": starts[0] if len(starts) == 1 else starts, "species": [SPECIES_KEYS[k] for k in kinds],
           "seeds": len(per), "strain": last, "until": until,
           "burn_strain": [st["burn_strain"] for st in per],
           "tau_strain": [st["tau"] for st in per],
           "window_over_tau": [w / st["tau"] if st["tau"] > 0 else float("inf")
                               for w, st in zip(weights, per)],
           "capsule_memory": [st["capsule_memory"] for st in per],
           "memory_limit": [st["memory_limit"] for st in per],
           "error_reliable": all(st["error_reliable"] for st in per),
           "error_reliable_batch": [st["error_reliable_batch"] for st in per],
           "tau_capsule_strain": [st["tau_capsule"].tolist() for st in per],
           "layer_blocks": [st["layer_blocks"] for st in per],
           "dhat": {}, "dhat_err": {}, "dhat_err_batch": {}, "dhat_err_capsules": {}, "dhat_err_scatter": {},
           "dhat_seeds": {},
           **({} if unit else {"radii": {SPECIES_KEYS[k]: radii[0][k] for k in range(2)}}),
           "nhat": {"y": bin_centres(H, n_bins, min(radii[0])).tolist()},
           "nhat_normalisation": "n/(X_a n0): mean 1 over 0<y<H, H/(H-2a) over a<=y<=H-a",
           "provenance": prov}
    for i, k in enumerate(kinds):
        a = SPECIES_KEYS[k]
        ms, es = [st["dhat"][i] for st in per], [st["dhat_err"][i] for st in per]
        m, e = combine(ms, es, weights, min_replicas=BI_MIN_SEEDS_FOR_SCATTER)
        out["dhat"][a], out["dhat_err"][a] = float(m), float(e)
        out["dhat_err_batch"][a] = float(combine(ms, [st["dhat_err_batch"][i] for st in per], weights,
                                                 min_replicas=len(ms) + 1)[1])
        out["dhat_err_capsules"][a] = float(combine(ms, [st["dhat_err_capsules"][i] for st in per], weights,
                                                    min_replicas=BI_MIN_SEEDS_FOR_SCATTER)[1])
        out["dhat_err_scatter"][a] = float(scatter_error(ms, weights)) if len(ms) > 1 else None
        out["dhat_seeds"][a] = [float(x) for x in ms]
        nm, ne = combine(np.array([st["nhat"][i] for st in per]),
                         np.array([st["nhat_err"][i] for st in per]), weights,
                         min_replicas=BI_MIN_SEEDS_FOR_SCATTER)
        out["nhat"][a], out["nhat"][a + "_err"] = nm.tolist(), ne.tolist()
    return out



def check_run_species(stats: dict, names, species: dict, fractions: dict, where: str = "B") -> None:
    """Refuse a B run that is not the mixture it is set beside.

    The two capsule kinds of a ``python -m bie suspension`` run (its ``--ca CA_S CA_F``, keys
    "s" and "f" of the statistics) are the declared species ``names`` (two names, in that
    order); their capillary numbers, radii and the run's X_f (the second kind's number
    fraction) must be those of ``species`` and ``fractions``.

    Parameters
    ----------
    stats : the JSON of :func:`suspension_statistics` (``python -m hmc bi-stats``)
    names : the declared names of the run's first and second capsule kinds
    species : name -> {"ca", "radius"} (the workflow's ``mixtures.species``)
    fractions : name -> number fraction of the mixture point
    where : named in the errors (the config entry and the file)

    Raises
    ------
    ValueError
        Names not two declared species, or a run of other capsules or fractions.
    """
    names = list(names)
    if len(names) != 2 or len(set(names)) != 2:
        raise ValueError(f"{where}: species must name the run's two capsule kinds, got {names}")
    unknown = [s for s in names if s not in species]
    if unknown:
        raise ValueError(f"{where}: species not declared: {unknown}")
    keys = [SPECIES_KEYS[i] for i in range(2)]
    radii = stats.get("radii") or {k: A_RADIUS for k in keys}    # a run of equal radii records none
    for i, (k, s) in enumerate(zip(keys, names)):
        want_ca, want_r = float(species[s]["ca"]), float(species[s]["radius"])
        got_ca, got_r = float(stats["ca"][i]), float(radii[k])
        if abs(got_ca - want_ca) > 1e-9 * want_ca or abs(got_r - want_r) > 1e-9:
            raise ValueError(f"{where}: the run's capsule kind {i + 1} has Ca {got_ca:g} and radius {got_r:g}; "
                             f"{s} is declared with Ca {want_ca:g} and radius {want_r:g}")
    other = sorted(set(s for s, x in fractions.items() if x > 0) - set(names))
    if other:
        raise ValueError(f"{where}: the point also holds {other}; the run has only {names}")
    if abs(float(stats["xf"]) - float(fractions.get(names[1], 0.0))) > 1e-9:
        raise ValueError(f"{where}: the run's X_f {float(stats['xf']):g} (fraction of {names[1]}) is not the "
                         f"point's {float(fractions.get(names[1], 0.0)):g}")


def against_model(stats: dict, names, species: dict, fractions: dict, models: dict, where: str = "B") -> dict:
    """A B suspension's d-hat beside the model's at the same mixture, with pulls.

    The run must be the mixture's (:func:`check_run_species`).  The pull of species alpha
    against the model at a given xi is (d-hat_B - d-hat_model) / sigma_B: the master equation
    is deterministic, so B's error is the only one.  sigma_B is the larger of
    :func:`suspension_statistics`' ``dhat_err`` (the slow-mode error, too small where the run
    holds fewer blocks than its capsules' layer memory needs, as its flag says) and
    ``dhat_err_capsules`` (which holds for such a run too), where the statistics have it.

    Parameters
    ----------
    stats, names, species, fractions, where : as :func:`check_run_species`
    models : xi -> master-equation JSON (``dhat`` per species) of that point

    Returns
    -------
    dict: ``species`` (the names), ``b``/``b_err`` (name -> d-hat, error), ``model`` and
    ``pull`` (xi -> name -> value).

    Raises
    ------
    ValueError
        As :func:`check_run_species`; a d-hat or error that is not finite, or an error <= 0.
    """
    names = list(names)
    check_run_species(stats, names, species, fractions, where)
    keys = [SPECIES_KEYS[i] for i in range(2)]
    out = {"species": names, "b": {}, "b_err": {}, "model": {}, "pull": {}}
    for k, s in zip(keys, names):
        d = float(stats["dhat"][k])
        e = max(float(stats["dhat_err"][k]), float((stats.get("dhat_err_capsules") or {}).get(k, 0.0)))
        if not (np.isfinite(d) and np.isfinite(e) and e > 0):
            raise ValueError(f"{where}: d-hat of {s} is {d} ± {e}: no finite, positive error to pull with")
        out["b"][s], out["b_err"][s] = d, e
    for xi, m in models.items():
        missing = [s for s in names if s not in m["dhat"]]
        if missing:
            raise ValueError(f"{where}: the master equation at xi {xi:g} has no d-hat of {missing}")
        out["model"][float(xi)] = {s: float(m["dhat"][s]) for s in names}
        out["pull"][float(xi)] = {s: (out["b"][s] - out["model"][float(xi)][s]) / out["b_err"][s] for s in names}
    return out
