"""Command line: ``python -m hmc run|master``.

``run``    HMC sampler (:func:`hmc.sampler.run`) -> JSON with d-hat, errors, n-hat, counters.
``master`` deterministic master equation (:func:`hmc.master.solve`) -> JSON.

Bad input (including ``--threads`` outside 1..NUMBA_NUM_THREADS, the rule of
``python -m bie``) gives one line on stderr and exit code 2; a run that fails
(a master equation that does not converge) one line and exit code 1, as
``python -m bie`` does; the JSON is written atomically (temporary file, then
rename), so a failed run leaves no output.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from . import tables as tb


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse prints usage too)
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        sys.exit(2)


class InputError(ValueError):
    pass


def _common(p):
    p.add_argument("--tables", required=True, help="folder with migration_<s|f>.csv, collision_<ab>.csv")
    p.add_argument("--xf", type=float, required=True, help="floppy number fraction X_f in [0, 1]")
    p.add_argument("--n0", type=float, required=True, help="mean area number density (a^-2), > 0")
    p.add_argument("--xi", type=float, required=True, help="migration mixing parameter in [0, 1]")
    p.add_argument("--confinement", type=float, default=0.197, help="2a/H (default 0.197)")
    p.add_argument("--case", choices=tb.CASES, default="A", help="A full, B same migration, C same Delta")
    p.add_argument("--interp", choices=("linear", "pchip"), default="linear")
    p.add_argument("--delta-cut", type=float, default=tb.DELTA_CUT)
    p.add_argument("--bins", type=int, default=40, help="n-hat bins over [a, H-a]")
    p.add_argument("--threads", type=int, default=1, help="numba/worker threads, 1..NUMBA_NUM_THREADS (default 1)")
    p.add_argument("--out", required=True, help="output JSON")
    p.add_argument("--nhat-csv", default=None, help="also write the n-hat profile as CSV")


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
    return p


def _validate(a):
    if not (0.0 <= a.xf <= 1.0):
        raise InputError(f"--xf must be in [0, 1], got {a.xf}")
    if not (a.n0 > 0 and math.isfinite(a.n0)):
        raise InputError(f"--n0 must be > 0, got {a.n0}")
    if not (0.0 <= a.xi <= 1.0):
        raise InputError(f"--xi must be in [0, 1], got {a.xi}")
    if not (0.0 < a.confinement < 1.0):
        raise InputError(f"--confinement must be in (0, 1), got {a.confinement}")
    if a.np_ is not None and a.np_ < 2:
        raise InputError(f"--np must be >= 2, got {a.np_}")
    lim = thread_limit()
    if not 1 <= a.threads <= lim:
        raise InputError(f"--threads must be in 1..{lim}, got {a.threads}")
    if a.bins < 2:
        raise InputError(f"--bins must be >= 2, got {a.bins}")
    if not Path(a.tables).is_dir():
        raise InputError(f"--tables: no such folder {a.tables}")
    if a.cmd == "master":
        if a.cells is not None and a.cells < 8:
            raise InputError(f"--cells must be >= 8, got {a.cells}")
        if a.grid_error and a.cells is not None and (a.cells % 2 or a.cells < 16):
            raise InputError(f"--cells must be even and >= 16 for the grid error (or --no-grid-error), got {a.cells}")
        if not (a.tol > 0 and math.isfinite(a.tol)):
            raise InputError(f"--tol must be > 0, got {a.tol}")
        if a.max_steps < 1:
            raise InputError(f"--max-steps must be >= 1, got {a.max_steps}")
    if a.cmd == "run":
        if not (a.strain > 0 and math.isfinite(a.strain)):
            raise InputError(f"--strain must be > 0, got {a.strain}")
        if a.replicas is not None and a.replicas < 1:
            raise InputError(f"--replicas must be >= 1, got {a.replicas}")


def _write_atomic(path, text):
    from margio.files import write_text

    write_text(path, text)


def _nhat_csv(nh, species):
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


def execute(a) -> dict:
    """Run one parsed command and return the JSON-ready result."""
    _validate(a)
    _set_threads(a.threads)
    t0 = time.perf_counter()
    T = tb.load_tables(a.tables, a.confinement, species=tb.required_species(a.xf, a.case), interp=a.interp,
                       delta_cut=a.delta_cut)
    model = tb.suspension(T, a.xf, a.xi, a.case)
    if a.cmd == "run":
        from . import sampler

        replicas = a.replicas or a.threads
        out = sampler.run(model, a.n0, a.np_, strain=a.strain, seed=a.seed, replicas=replicas, threads=a.threads,
                          obs_every=a.obs_every, n_bins=a.bins, burn_in=a.burn_in)
    else:
        from . import master

        res = master.solve(model, a.n0, cells=a.cells or master.DEFAULT_CELLS, n_particles=a.np_, tol=a.tol,
                           max_steps=a.max_steps, flux=a.flux, stability_check=a.stability, follow_unstable=a.follow)
        if a.grid_error:
            master.grid_error(res, tol=a.tol, max_steps=a.max_steps)
        out = res.to_dict(n_bins=a.bins)
    out["tables"] = str(a.tables)
    out["interp"] = a.interp
    out["confinement"] = a.confinement
    out["total_wall_time_s"] = time.perf_counter() - t0
    if a.nhat_csv:
        nh = out.get("nhat_binned", out["nhat"])
        _write_atomic(a.nhat_csv, _nhat_csv(nh, out["species"]))
        out["nhat_csv"] = str(a.nhat_csv)
    return out


def main(argv=None) -> int:
    a = parser().parse_args(argv)
    try:
        out = execute(a)
        text = json.dumps(out, indent=1, allow_nan=False)
    except (tb.TableError, InputError, ValueError, RuntimeError, FloatingPointError, OSError) as e:
        msg = " ".join(str(e).split())
        sys.stderr.write(f"python -m hmc {a.cmd}: error: {msg}\n")
        # a run that failed (e.g. hmc.master.NotConverged, exit_code 1) is not bad input (2)
        return int(getattr(e, "exit_code", 2))
    _write_atomic(a.out, text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
