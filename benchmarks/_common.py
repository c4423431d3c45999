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


def resume_copy(source, dest, strain: float, **options):
    """Copy the suspension run folder ``source`` to ``dest`` and resume it for ``strain`` more.

    Parameters
    ----------
    source : path
        A suspension run folder with its ``checkpoint.npz``.
    dest : path
        The copy, resumed there (it must not exist).
    strain : float
        Strain to run past the checkpoint's; the copy's checkpoint is written at its end.
    **options
        Fields of :class:`bie.scenes.suspension.SuspensionConfig` the checkpoint does not
        keep (dt_factor, scheme, ...); the run's own configuration (capsules, N, φ_v, mesh,
        seed, repulsion, slit tolerance) comes from its checkpoint
        (:meth:`~bie.scenes.driver.RunConfig.from_checkpoint`).

    Returns
    -------
    tuple
        (summary, checkpoint meta at the start, wall seconds).
    """
    import shutil
    import time
    from pathlib import Path

    from bie.scenes.driver import Output, run
    from bie.scenes.suspension import SuspensionConfig
    from margio.files import checkpoint_meta

    dest = Path(dest)
    shutil.copytree(source, dest)
    meta = checkpoint_meta(dest / "checkpoint.npz")
    config = SuspensionConfig.from_checkpoint(meta["config"], strain=meta["t"] + strain,
                                              checkpoint_every=strain, **options)
    t = time.perf_counter()
    s = run(config, Output(folder=dest, resume=True))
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
