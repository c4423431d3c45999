"""Helpers shared by the benchmark commands: Richardson extrapolation, the hmc options and tables,
resumed copies of suspension runs, the SCHEME:FACTOR option (CSV output and provenance:
:mod:`benchmarks._harness`)."""
from __future__ import annotations

import numpy as np

from hmc import synthetic as syn


def richardson(values):
    """Extrapolate the last three values of a sequence whose step halves each time.

    Returns (extrapolated value, observed order p, error estimate |extrapolated − finest|);
    outside the asymptotic range (differences not shrinking monotonically) the finest value,
    NaN and the last difference.
    """
    a, b, c = values[-3:]
    r = (a - b) / (b - c) if b != c else np.inf
    if not np.isfinite(r) or r <= 1.0:
        return c, float("nan"), abs(c - b)
    p = np.log2(r)
    ext = c + (c - b) / (2.0 ** p - 1.0)
    return ext, p, abs(ext - c)


def add_hmc_arguments(parser, threads: int = 2) -> None:
    """The options every hmc benchmark takes: tables folder, n0, xi, threads."""
    parser.add_argument("--tables", default=None, help="tables folder (default: synthetic tables)")
    parser.add_argument("--n0", type=float, default=0.026)
    parser.add_argument("--xi", type=float, default=0.23)
    parser.add_argument("--threads", type=int, default=threads)


def hmc_tables(args, confinement: float = 0.197):
    """(folder, hmc.tables.Tables) from ``--tables``, or the tests' synthetic tables."""
    import tempfile

    from hmc import tables as tb

    folder = args.tables or syn.synthetic_tables(tempfile.mkdtemp(prefix="hmc_bench_"))
    return folder, tb.load_tables(folder, confinement)


def resume_copy(run, dest, strain: float, **options):
    """Copy the suspension run folder ``run`` to ``dest`` and resume it for ``strain`` more.

    The run's own configuration (capsules, N, φ_v, mesh, seed, repulsion, slit tolerance)
    comes from its checkpoint; ``options`` (dt_factor, scheme, ...) go to
    :func:`bie.scenes.suspension.run_suspension`.  Returns (summary, checkpoint meta at the
    start, wall seconds).
    """
    import shutil
    import time
    from pathlib import Path

    from bie.scenes.suspension import run_suspension
    from margio.files import checkpoint_meta

    dest = Path(dest)
    shutil.copytree(run, dest)
    meta = checkpoint_meta(dest / "checkpoint.npz")
    cfg = meta["config"]
    args = dict(cas=tuple(cfg["ca"]), xf=cfg["xf"], phi=cfg["phi"], n=cfg["n"],
                confinement=cfg["confinement"], nsub=cfg["nsub"], seed=cfg["seed"],
                bending=cfg["bending"], slit_tol=cfg["slit_tol"], start=cfg.get("start", "random"),
                repulsion=tuple(cfg["repulsion"]) if cfg["repulsion"] else None)
    t = time.perf_counter()
    s = run_suspension(strain=meta["t"] + strain, out_dir=dest, resume=True,
                       checkpoint_every=strain, **args, **options)
    return s, meta, time.perf_counter() - t


def scheme_factor(text):
    """An argparse type: SCHEME:FACTOR (e.g. rkc4:0.5) as (scheme, dt factor)."""
    import argparse

    from bie import schemes

    scheme, _, f = text.partition(":")
    if scheme not in schemes.SCHEMES:
        raise argparse.ArgumentTypeError(f"unknown scheme {scheme!r} in {text!r}; choose from "
                                         f"{sorted(schemes.SCHEMES)}")
    try:
        factor = float(f)
    except ValueError:
        raise argparse.ArgumentTypeError(f"variant {text!r}: the factor after ':' must be a "
                                         f"number") from None
    if not factor > 0:
        raise argparse.ArgumentTypeError(f"variant {text!r}: the factor must be > 0")
    return scheme, factor
