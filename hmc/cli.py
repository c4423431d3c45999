"""Command line: ``python -m hmc run|master|calibrate|bi-stats``.

``run``    HMC sampler (:func:`hmc.sampler.run`) -> JSON with d-hat, errors, n-hat, counters.
``master`` deterministic master equation (:func:`hmc.master.solve`) -> JSON.
``calibrate`` n0 and xi fitted to measured d-hat (:func:`hmc.calibrate.calibrate`) -> JSON.
``bi-stats`` d-hat, n-hat and errors of suspension runs, all seeds of one system and X_f
(:func:`hmc.suspension_runs.suspension_statistics`) -> JSON, the input of ``calibrate``.

Bad input (including ``--threads`` outside 1..NUMBA_NUM_THREADS, the rule of
``python -m bie``) gives one line on stderr and exit code 2; a run that fails
(a master equation that does not converge, memory exhausted) one line and exit
code 1, as ``python -m bie`` does; ``--debug`` shows the traceback instead.  Ctrl-C
stops a command within about ``hmc.sampler.CHUNK_SECONDS`` (the sampler's kernel works in
chunks), with one line and exit code 130.
Every option is range-checked (nothing is silently replaced by a default) and
the output paths are checked before the work starts; the JSON and the n-hat CSV
are written atomically after the run, so a failed run leaves no output.  The
JSON records the sha256 (and the provenance sidecar, if any) of every table read.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import time
from pathlib import Path

from margio import tables as contract

from . import tables as tb
from .model import CASES, mixture, present_species, required_species, suspension


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse prints usage too)
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        sys.exit(2)


class InputError(ValueError):
    pass


def _common(p):
    p.add_argument("--tables", required=True, help="folder with migration_<s|f>.csv, collision_<ab>.csv")
    p.add_argument("--xf", type=float, default=None, help="floppy number fraction X_f in [0, 1] of the "
                   "binary of species s and f")
    p.add_argument("--fractions", type=_fractions, default=None, metavar="NAME=X,...",
                   help="instead of --xf: a mixture of any named species (case A), e.g. s=0.4,m=0.3,f=0.3 "
                        "with the tables migration_<name>.csv and collision_<a><b>.csv of each")
    p.add_argument("--radii", type=_fractions, default=None, metavar="NAME=R,...",
                   help="with --fractions: the rest radius of a species in units of a (default 1), e.g. "
                        "p=0.5; its tables must be of that radius (their sidecars say)")
    p.add_argument("--n0", type=float, default=None, help="mean area number density (a^-2), > 0")
    p.add_argument("--xi", type=float, default=None, help="migration mixing parameter in [0, 1]")
    p.add_argument("--calibration", default=None,
                   help="take n0 and xi from a `python -m hmc calibrate` JSON instead of --n0/--xi")
    p.add_argument("--confinement", type=float, default=0.197, help="2a/H (default 0.197)")
    p.add_argument("--case", choices=CASES, default="A", help="A full, B same migration, C same Delta")
    p.add_argument("--interp", choices=("linear", "pchip"), default="linear")
    p.add_argument("--delta-cut", type=float, default=tb.DELTA_CUT)
    p.add_argument("--bins", type=int, default=40, help="n-hat bins over [a, H-a]")
    p.add_argument("--threads", type=int, default=1, help="numba/worker threads, 1..NUMBA_NUM_THREADS (default 1)")
    p.add_argument("--out", required=True, help="output JSON")
    p.add_argument("--nhat-csv", default=None, help="also write the n-hat profile as CSV")
    p.add_argument("--debug", action="store_true", help="show the traceback of an error")


def parser():
    p = _Parser(prog="python -m hmc", description="Kumar & Graham margination model: HMC sampler and master equation")
    sub = p.add_subparsers(dest="cmd", required=True, parser_class=_Parser)
    r = sub.add_parser("run", help="hydrodynamic Monte Carlo")
    _common(r)
    r.add_argument("--np", dest="np_", type=int, default=100, help="particles N_p per replica (>= 2)")
    r.add_argument("--strain", type=float, default=2e5, help="strain per replica")
    r.add_argument("--seed", type=int, default=1)
    r.add_argument("--replicas", type=int, default=None, help="independent replicas (default: --threads)")
    r.add_argument("--obs-every", type=float, default=5.0, help="strain between observations")
    r.add_argument("--burn-in", type=float, default=None, help="strain to discard (default: MSER-5)")
    m = sub.add_parser("master", help="deterministic master equation")
    _common(m)
    m.add_argument("--cells", type=int, default=None, help="finite-volume cells (default hmc.master.DEFAULT_CELLS)")
    m.add_argument("--np", dest="np_", type=int, default=None,
                   help="mean-field self-exclusion for N_p particles (studies only); default: continuum limit")
    m.add_argument("--tol", type=float, default=1e-11, help="residual |F|_1/|N|_1 per strain (default 1e-11)")
    m.add_argument("--max-steps", type=int, default=400, help="pseudo-time steps per march (default 400)")
    m.add_argument("--flux", choices=("positive", "central"), default="positive",
                   help="migration face flux: positive (upwind, keeps n >= 0; default) or central (former)")
    m.add_argument("--no-stability", dest="stability", action="store_false",
                   help="skip the eigen-analysis of the steady state (and the march to the stable state)")
    m.add_argument("--no-follow", dest="follow", action="store_false",
                   help="report an unstable symmetric state instead of marching to the stable one")
    m.add_argument("--no-grid-error", dest="grid_error", action="store_false",
                   help="skip the grid-error estimate (the same solve on cells/2, Richardson)")
    m.add_argument("--transient", type=float, default=None, metavar="STRAIN",
                   help="solve in time from --initial (default uniform) to STRAIN instead of the "
                        "steady state: d-hat(t) and n-hat(y, t)")
    m.add_argument("--every", type=float, default=None,
                   help="strain between the recorded states of --transient (default STRAIN/100)")
    m.add_argument("--initial", default=None,
                   help="--transient start: CSV with columns y,nhat_<species>... (the --nhat-csv "
                        "format; e.g. a suspension run's first window); default uniform")
    c = sub.add_parser("calibrate", help="fit n0 to a pure stiff d-hat, then xi to a mixture's "
                                         "d-hats (the paper's calibration); --joint: both "
                                         "together to every d-hat given")
    c.add_argument("--tables", required=True, help="folder with the migration and collision tables")
    c.add_argument("--confinement", type=float, default=0.197, help="2a/H (default 0.197)")
    c.add_argument("--pure", type=float, nargs=2, default=None, metavar=("DHAT", "ERR"),
                   help="d-hat of the pure stiff suspension and its error (optional with --joint)")
    c.add_argument("--mixture", type=float, nargs=5, required=True,
                   metavar=("XF", "DHAT_S", "ERR_S", "DHAT_F", "ERR_F"),
                   help="floppy fraction of the mixture and both species' d-hat with errors")
    c.add_argument("--joint", action="store_true",
                   help="fit n0 and xi together to --mixture (and --pure if given) by weighted "
                        "least squares, e.g. where no pure stiff suspension was simulated")
    c.add_argument("--cells", type=int, default=128, help="master-equation cells (default 128)")
    c.add_argument("--out", required=True, help="output JSON")
    c.add_argument("--debug", action="store_true", help="show the traceback of an error")
    c.set_defaults(nhat_csv=None, threads=1)
    b = sub.add_parser("bi-stats", help="d-hat and n-hat of `python -m bie suspension` runs (the B "
                                        "method), the seeds of one system and X_f combined")
    b.add_argument("runs", nargs="+", help="run folders (each with series.csv), all of one system and X_f")
    b.add_argument("--confinement", type=float, default=0.197, help="2a/H (default 0.197)")
    b.add_argument("--bins", type=int, default=12, help="n-hat bins over [a, H-a] (default 12)")
    b.add_argument("--burn-in", type=float, default=None,
                   help="strain discarded from every run's start (default: MSER-5 per run)")
    b.add_argument("--until", type=float, default=None,
                   help="leave out the records after this strain (default: all; e.g. the seeds "
                        "over a common length when one ran on)")
    b.add_argument("--system", default=None, help="a name stored in the JSON (e.g. phi12)")
    b.add_argument("--out", required=True, help="output JSON")
    b.add_argument("--debug", action="store_true", help="show the traceback of an error")
    b.set_defaults(nhat_csv=None, threads=1)
    return p


#: master residual tolerances that can mean convergence (per strain, |F|_1/|N|_1)
TOL_RANGE = (1e-14, 1e-6)
#: most pseudo-time steps per march
MAX_STEPS = 100_000
#: most n-hat bins
MAX_BINS = 10_000
#: dense (2M)^2 matrices the master solve holds at once (Jacobian, its factorisation, eigen-analysis)
DENSE_COPIES = 4


def _finite(x):
    return isinstance(x, (int, float)) and math.isfinite(x)


def master_memory_bytes(cells: int, n_species: int = 2) -> float:
    """Estimated peak memory of ``hmc.master.solve``: :data:`DENSE_COPIES` dense (n_species cells)^2 matrices."""
    return DENSE_COPIES * 8.0 * (n_species * cells) ** 2


def memory_limit_bytes() -> float:
    """Half the machine's physical memory (the most a run may plan to use)."""
    try:
        return 0.5 * os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - non-POSIX
        return 8e9


def _parameters(a):
    """n0 and xi from --n0/--xi or from --calibration (exactly one of the two ways)."""
    if a.calibration is not None:
        if a.n0 is not None or a.xi is not None:
            raise InputError("--calibration gives n0 and xi: do not pass --n0/--xi with it")
        try:
            from .calibrate import parameters

            a.n0, a.xi = parameters(json.loads(Path(a.calibration).read_text()))
        except FileNotFoundError:
            raise InputError(f"--calibration: no such file {a.calibration}") from None
        except (ValueError, KeyError, TypeError) as e:
            raise InputError(f"--calibration {a.calibration}: not a calibrate JSON ({e})") from None
    elif a.n0 is None or a.xi is None:
        raise InputError("give --n0 and --xi, or --calibration")


def _fractions(text: str) -> dict:
    """``NAME=X,...`` of --fractions, as {name: X} (argparse type: ValueError is its one-line error)."""
    out = {}
    for item in text.split(","):
        name, sep, x = item.partition("=")
        if not sep:
            raise argparse.ArgumentTypeError(f"{item!r} is not NAME=X")
        try:
            out[name.strip()] = float(x)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{item!r}: {x!r} is not a number") from None
    try:
        tb.check_names(out)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    return out


def _species(a) -> tuple:
    """The species whose tables the point reads: of --fractions those of fraction > 0."""
    if a.fractions is not None:
        return tuple(n for n, x in a.fractions.items() if x > 0)
    return required_species(a.xf, a.case)


def _validate(a):
    _parameters(a)
    if (a.xf is None) == (a.fractions is None):
        raise InputError("give --xf (the binary of s and f) or --fractions (a mixture of named species)")
    if a.fractions is not None:
        fr = a.fractions
        if any(not (_finite(x) and 0.0 <= x <= 1.0) for x in fr.values()) or abs(sum(fr.values()) - 1) > 1e-12:
            raise InputError(f"--fractions must be numbers in [0, 1] summing to 1, got {fr}")
        if a.case != "A":
            raise InputError(f"--case {a.case} is a control case of the binary (--xf); --fractions is case A")
        if a.radii is not None:
            extra = sorted(set(a.radii) - set(fr))
            if extra:
                raise InputError(f"--radii names species not in --fractions: {', '.join(extra)}")
            H = tb.slit_width(a.confinement) if 0 < a.confinement < 1 else float("inf")
            bad = {n: r for n, r in a.radii.items() if not (_finite(r) and 0 < r < H / 2)}
            if bad:
                raise InputError(f"--radii must be in (0, H/2 = {H / 2:.4g}), got {bad}")
    elif a.radii is not None:
        raise InputError("--radii needs --fractions (the binary's species have radius a)")
    elif not (0.0 <= a.xf <= 1.0):
        raise InputError(f"--xf must be in [0, 1], got {a.xf}")
    if not (a.n0 > 0 and math.isfinite(a.n0)):
        raise InputError(f"--n0 must be > 0, got {a.n0}")
    if not (0.0 <= a.xi <= 1.0):
        raise InputError(f"--xi must be in [0, 1], got {a.xi}")
    if not (0.0 < a.confinement < 1.0):
        raise InputError(f"--confinement must be in (0, 1), got {a.confinement}")
    lo, hi = tb.accessible(tb.slit_width(a.confinement))
    if not (_finite(a.delta_cut) and 0 < a.delta_cut <= hi - lo):
        raise InputError(f"--delta-cut must be in (0, H-2a={hi - lo:.4g}], got {a.delta_cut}")
    if a.np_ is not None and a.np_ < 2:
        raise InputError(f"--np must be >= 2, got {a.np_}")
    lim = thread_limit()
    if not 1 <= a.threads <= lim:
        raise InputError(f"--threads must be in 1..{lim}, got {a.threads}")
    if not 2 <= a.bins <= MAX_BINS:
        raise InputError(f"--bins must be in 2..{MAX_BINS}, got {a.bins}")
    if not Path(a.tables).is_dir():
        raise InputError(f"--tables: no such folder {a.tables}")
    if a.cmd == "master":
        from . import master

        if a.cells is not None and a.cells < 8:
            raise InputError(f"--cells must be >= 8, got {a.cells}")
        cells = master.DEFAULT_CELLS if a.cells is None else a.cells
        if a.grid_error and (cells % 2 or cells < 16):
            raise InputError(f"--cells must be even and >= 16 for the grid error (or --no-grid-error), got {cells}")
        need, have = master_memory_bytes(cells), memory_limit_bytes()
        if need > have:
            raise InputError(f"--cells {cells} needs ~{need / 2**30:.3g} GiB (dense Jacobian), more than "
                             f"{have / 2**30:.3g} GiB (half this machine's memory)")
        if not (_finite(a.tol) and TOL_RANGE[0] <= a.tol <= TOL_RANGE[1]):
            raise InputError(f"--tol must be in [{TOL_RANGE[0]:g}, {TOL_RANGE[1]:g}] (a larger residual is not "
                             f"a steady state), got {a.tol}")
        if not 1 <= a.max_steps <= MAX_STEPS:
            raise InputError(f"--max-steps must be in 1..{MAX_STEPS}, got {a.max_steps}")
        if a.np_ is not None and a.np_ > 100_000:
            raise InputError(f"--np must be <= 100000, got {a.np_}")
        if a.transient is not None:
            if not (_finite(a.transient) and a.transient > 0):
                raise InputError(f"--transient must be a strain > 0, got {a.transient}")
            if a.every is not None and not (_finite(a.every) and 0 < a.every <= a.transient):
                raise InputError(f"--every must be in (0, --transient], got {a.every}")
            if a.initial is not None and not Path(a.initial).is_file():
                raise InputError(f"--initial: no such file {a.initial}")
        elif a.every is not None or a.initial is not None:
            raise InputError("--every and --initial need --transient")
    if a.cmd == "run":
        from . import sampler

        if not 2 <= a.np_ <= sampler.MAX_PARTICLES:
            raise InputError(f"--np must be in 2..{sampler.MAX_PARTICLES}, got {a.np_}")
        if not (a.strain > 0 and math.isfinite(a.strain)):
            raise InputError(f"--strain must be > 0, got {a.strain}")
        if not (_finite(a.obs_every) and a.obs_every > 0):
            raise InputError(f"--obs-every (obs_every) must be > 0, got {a.obs_every}")
        try:
            sampler.check_observations(a.strain, a.obs_every)
        except ValueError as e:
            raise InputError(f"--strain/--obs-every: {e}") from None
        if a.burn_in is not None and not (_finite(a.burn_in) and 0 <= a.burn_in <= a.strain - 40 * a.obs_every):
            raise InputError(f"--burn-in must be in [0, strain - 40 obs_every] = [0, "
                             f"{a.strain - 40 * a.obs_every:g}] (>= 40 observations left), got {a.burn_in}")
        if a.seed < 0:
            raise InputError(f"--seed must be >= 0, got {a.seed}")
        if a.replicas is not None and not 1 <= a.replicas <= 1000:
            raise InputError(f"--replicas must be in 1..1000, got {a.replicas}")
        if a.fractions is not None:
            species, given, opt = _species(a), {n: x for n, x in a.fractions.items() if x > 0}, "--fractions"
        else:
            species, given, opt = present_species(a.xf), a.xf, "--xf"
        try:
            sampler.check_species_numbers(given, a.np_, species)
        except ValueError as e:
            raise InputError(f"{opt}/--np: {e}") from None


def _table_files(a):
    species = _species(a)
    names = [contract.MIGRATION.filename(s) for s in species]
    names += [contract.COLLISION.filename(x + y) for x in species for y in species]
    return [Path(a.tables) / n for n in names]


def _write_atomic(path, text):
    from margio.files import write_text

    write_text(path, text)


def _nhat_csv(nh, species):
    if isinstance(nh["y"], dict):
        # species of unequal radii on grids of their own: y_<a>,nhat_<a> for each
        lines = [",".join(f"y_{a},nhat_{a}" for a in species)]
        for q in range(len(nh["y"][species[0]])):
            lines.append(",".join(f"{nh['y'][a][q]:.10g},{nh[a][q]:.10g}" for a in species))
        return "\n".join(lines) + "\n"
    lines = ["y," + ",".join(f"nhat_{a}" + (f",nhat_{a}_err" if a + "_err" in nh else "") for a in species)]
    for q, y in enumerate(nh["y"]):
        row = [f"{y:.10g}"]
        for a in species:
            row.append(f"{nh[a][q]:.10g}")
            if a + "_err" in nh:
                row.append(f"{nh[a + '_err'][q]:.10g}")
        lines.append(",".join(row))
    return "\n".join(lines) + "\n"


def thread_limit() -> int:
    """Most threads a run may ask for: numba's NUMBA_NUM_THREADS (the cores, or the job's cap).

    The same rule as ``python -m bie`` (bie/cli.py): ``--threads`` outside
    1..NUMBA_NUM_THREADS is refused with one line and exit 2, never clamped.  The
    two packages share no module (hmc does not import bie), so this range check is
    duplicated there on purpose.
    """
    import numba

    return int(numba.config.NUMBA_NUM_THREADS)


def _set_threads(n):
    import numba

    numba.set_num_threads(int(n))  # in range: checked by _validate


def execute(a):
    """Run one parsed command; return (the JSON-ready result, the n-hat CSV text or None)."""
    from margio.files import check_outputs

    if a.cmd == "calibrate":
        return _calibrate(a), None
    if a.cmd == "bi-stats":
        return _bi_stats(a), None
    _validate(a)
    files = _table_files(a)
    check_outputs({"--out": a.out, "--nhat-csv": a.nhat_csv}, inputs=files)
    _set_threads(a.threads)
    t0 = time.perf_counter()
    before = {f.name: contract.provenance(f) for f in files if f.is_file()}
    radii = {n: r for n, r in (a.radii or {}).items() if n in _species(a)} or None
    T = tb.load_tables(a.tables, a.confinement, species=_species(a), interp=a.interp,
                       delta_cut=a.delta_cut, radii=radii)
    if {f.name: contract.provenance(f) for f in files} != before:
        raise InputError(f"--tables: a table in {a.tables} changed while it was read; rerun")
    if a.fractions is not None:
        model = mixture(T.migration, T.collision, a.fractions, T.H, T.delta_cut, a.xi, radii=radii)
    else:
        model = suspension(T, a.xf, a.xi, a.case)
    if a.cmd == "run":
        from . import sampler

        replicas = a.replicas or a.threads
        line = sampler.ProgressLine(lambda s: print(s, file=sys.stderr, flush=True), "python -m hmc run",
                                    a.strain, replicas)
        out = sampler.run(model, a.n0, a.np_, strain=a.strain, seed=a.seed, replicas=replicas, threads=a.threads,
                          obs_every=a.obs_every, n_bins=a.bins, burn_in=a.burn_in, progress=line)
    elif a.transient is not None:
        out = _transient(a, model)
    else:
        from . import master

        res = master.solve(model, a.n0, cells=master.DEFAULT_CELLS if a.cells is None else a.cells,
                           n_particles=a.np_, tol=a.tol, max_steps=a.max_steps, flux=a.flux,
                           stability_check=a.stability, follow_unstable=a.follow)
        if a.grid_error:
            master.grid_error(res, tol=a.tol, max_steps=a.max_steps)
        out = res.to_dict(n_bins=a.bins)
    out["tables"] = str(a.tables)
    out["tables_read"] = before
    out["calibration"] = a.calibration      # None: n0 and xi given as options
    out["interp"] = a.interp
    out["confinement"] = a.confinement
    out["total_wall_time_s"] = time.perf_counter() - t0
    csv = None
    if a.nhat_csv:
        # --transient: the profile at the final strain
        nh = ({"y": out["y"], **{k: v[-1] for k, v in out["nhat"].items()}} if out.get("transient")
              else out.get("nhat_binned", out["nhat"]))
        csv = _nhat_csv(nh, out["species"])
        out["nhat_csv"] = str(a.nhat_csv)
    return out, csv


def _read_initial(path, species):
    """{species: (y, nhat)} from a CSV with columns y, nhat_<species> (extra columns ignored)."""
    import csv

    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        raise InputError(f"--initial {path}: no rows")
    out = {}
    for a in species:
        for col in ("y", f"nhat_{a}"):
            if col not in rows[0]:
                raise InputError(f"--initial {path}: no column {col!r} (need y and nhat_<species>)")
        try:
            out[a] = ([float(r["y"]) for r in rows], [float(r[f"nhat_{a}"]) for r in rows])
        except ValueError as e:
            raise InputError(f"--initial {path}: {e}") from None
    return out


def _transient(a, model):
    """``master --transient``: the JSON of :func:`hmc.master.transient`."""
    from . import master

    cells = master.DEFAULT_CELLS if a.cells is None else a.cells
    init = None if a.initial is None else _read_initial(a.initial, model.species)
    try:
        r = master.transient(model, a.n0, a.transient, every=a.every or a.transient / 100,
                             cells=cells, nhat_init=init, n_particles=a.np_, flux=a.flux)
    except ValueError as e:
        raise InputError(f"--initial: {e}") from None
    return {"transient": True, "species": list(model.species), "strain": r["strain"].tolist(),
            "dhat": {k: v.tolist() for k, v in r["dhat"].items()},
            "y": r["y"].tolist() if r["y"].ndim == 1 else {a: r["y"][q].tolist() for q, a in enumerate(model.species)},
            "nhat": {k: v.tolist() for k, v in r["nhat"].items()}, "mass_error": r["mass_error"],
            "rhs_evaluations": r["rhs_evaluations"], "cells": r["cells"], "n0": a.n0, "xi": a.xi,
            "xf": a.xf, "case": a.case, "flux": a.flux, "initial": a.initial or "uniform",
            "wall_time_s": r["wall_time_s"]}


def _calibrate(a):
    """``calibrate``: :func:`hmc.calibrate.calibrate` on the tables of both species."""
    from margio.files import check_outputs

    from . import calibrate as cal

    if not (0.0 < a.confinement < 1.0):
        raise InputError(f"--confinement must be in (0, 1), got {a.confinement}")
    if not Path(a.tables).is_dir():
        raise InputError(f"--tables: no such folder {a.tables}")
    if not 8 <= a.cells <= 4096:
        raise InputError(f"--cells must be in 8..4096, got {a.cells}")
    xf = a.mixture[0]
    if not 0 < xf < 1:
        raise InputError(f"--mixture: X_f must be in (0, 1) (xi is fitted to a mixture), got {xf}")
    if a.pure is None and not a.joint:
        raise InputError("--pure is needed (n0 is fitted to the pure stiff suspension), or "
                         "--joint to fit n0 and xi to the mixture alone")
    given = [("--mixture (stiff)", a.mixture[1:3]), ("--mixture (floppy)", a.mixture[3:5])]
    if a.pure is not None:
        given.insert(0, ("--pure", a.pure))
    for name, (d, e) in given:
        if not (_finite(d) and 0 < d < 1 and _finite(e) and e > 0):
            raise InputError(f"{name}: d-hat must be in (0, 1) and its error > 0, got {d}, {e}")
    names = [contract.MIGRATION.filename(x) for x in contract.SPECIES]
    names += [contract.COLLISION.filename(p) for p in contract.PAIRS]
    files = [Path(a.tables) / n for n in names]
    check_outputs({"--out": a.out}, inputs=files)
    T = tb.load_tables(a.tables, a.confinement, species=contract.SPECIES)
    if a.joint:
        out = cal.fit_joint(T, cal.points(a.pure, a.mixture), cells=a.cells)
    else:
        out = cal.calibrate(T, tuple(a.pure), tuple(a.mixture), cells=a.cells)
    out.update(tables=str(a.tables), confinement=a.confinement,
               tables_read={f.name: contract.provenance(f) for f in files},
               pure=None if a.pure is None else list(a.pure), mixture=list(a.mixture))
    return out


def _bi_stats(a):
    """``bi-stats``: :func:`hmc.suspension_runs.suspension_statistics` of the given run folders."""
    import shlex

    from margio.files import check_outputs, source_commit
    from margio.tables import slit_width

    from . import suspension_runs as sruns

    if not (0.0 < a.confinement < 1.0):
        raise InputError(f"--confinement must be in (0, 1), got {a.confinement}")
    if not 1 <= a.bins <= MAX_BINS:
        raise InputError(f"--bins must be in 1..{MAX_BINS}, got {a.bins}")
    if a.burn_in is not None and not (_finite(a.burn_in) and a.burn_in >= 0):
        raise InputError(f"--burn-in must be a strain >= 0, got {a.burn_in}")
    if a.until is not None and not (_finite(a.until) and a.until > 0):
        raise InputError(f"--until must be a strain > 0, got {a.until}")
    series = [Path(r) / "series.csv" for r in a.runs]
    for r, f in zip(a.runs, series):
        if not f.is_file():
            raise InputError(f"{r}: no series.csv (not a `python -m bie suspension` run folder)")
    check_outputs({"--out": a.out}, inputs=series)
    out = sruns.suspension_statistics(a.runs, slit_width(a.confinement), n_bins=a.bins,
                                    burn_in=a.burn_in, until=a.until)
    if a.confinement != out.get("confinement", a.confinement):
        raise InputError(f"--confinement {a.confinement}: the runs were made at {out['confinement']}")
    out.update(system=a.system, bins=a.bins, burn_in=a.burn_in,
               command=" ".join(["python -m hmc"] + [shlex.quote(x) for x in a.argv]), commit=source_commit())
    return out


def _write_outputs(a, text, csv):
    """Write the JSON and the n-hat CSV together: both renamed into place, or neither."""
    from margio.files import atomic_path

    with contextlib.ExitStack() as stack:
        if csv is not None:
            tmp_csv = stack.enter_context(atomic_path(a.nhat_csv))
            tmp_csv.write_text(csv)
        tmp = stack.enter_context(atomic_path(a.out))
        tmp.write_text(text)


def main(argv=None) -> int:
    """Parse, run, write; return the exit code (0 done, 1 failed run, 2 bad input, 130 Ctrl-C)."""
    a = parser().parse_args(argv)
    a.argv = list(sys.argv[1:] if argv is None else argv)
    try:
        out, csv = execute(a)
        text = json.dumps(out, indent=1, allow_nan=False)
        _write_outputs(a, text + "\n", csv)
    except BaseException as e:  # one line; --debug for the traceback
        if a.debug or isinstance(e, SystemExit):
            raise
        if isinstance(e, KeyboardInterrupt):
            # Ctrl-C: the sampler's kernel returns to Python between chunks (hmc.sampler.CHUNK_SECONDS);
            # the outputs are written only at the end, atomically, so nothing is left behind
            sys.stderr.write(f"python -m hmc {a.cmd}: interrupted (Ctrl-C); nothing was written\n")
            return 130
        msg = " ".join(str(e).split()) or type(e).__name__
        if isinstance(e, MemoryError):
            msg = f"out of memory ({msg}); use fewer cells, particles or observations"
            code = 1
        elif isinstance(e, (tb.TableError, InputError)):
            code = int(getattr(e, "exit_code", 2))
        elif isinstance(e, (ValueError, RuntimeError, FloatingPointError, OSError)):
            # a run that failed (e.g. hmc.master.NotConverged, exit_code 1) is not bad input (2)
            code = int(getattr(e, "exit_code", 2))
        else:
            msg, code = f"internal error: {type(e).__name__}: {msg} (rerun with --debug)", 1
        sys.stderr.write(f"python -m hmc {a.cmd}: error: {msg}\n")
        return code
    return 0


if __name__ == "__main__":
    sys.exit(main())
