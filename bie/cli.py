"""Command-line interface: ``python -m bie <scene> …``.

Bad arguments give a one-line error on stderr and exit status 2; a failed
run (blow-up, impossible geometry, memory exhausted) gives a one-line error and
exit status 1 (``--debug`` shows the traceback instead).  Output paths are
checked before the run starts; outputs (the ``--snapshots`` series included)
are written atomically, so a failed run leaves no partial file.  A starting
shape must be of the run's mesh level and (where its shear summary says) Ca; a
run that would take more than :data:`MAX_STEPS` steps is refused up front, and
a fixed ``--dt`` that the solver shortened is reported as such.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

from margio.files import source_commit
from margio.tables import FLOPPY, PAIRS, STIFF

from .mesh import NSUB_RANGE

#: the binary's pairs of like capsules (collision-table --pair)
LIKE = (STIFF + STIFF, FLOPPY + FLOPPY)

#: most time steps a run may plan (a tiny Ca or dt would otherwise run for hours silently)
MAX_STEPS = 1_000_000
#: largest start height y0/a of ``migrate`` (far above any slit; the wall kernel loses precision)
MAX_Y0 = 1000.0


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _number(name, strict):
    """argparse type: a finite float > 0 (strict) or ≥ 0."""
    def conv(s):
        try:
            v = float(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {s!r}") from None
        if not (v < float("inf") and (v > 0 if strict else v >= 0)):
            raise argparse.ArgumentTypeError(f"{name} must be {'>' if strict else '≥'} 0, got {s}")
        return v
    return conv


def _positive(name):
    return _number(name, strict=True)


def _nonneg(name):
    return _number(name, strict=False)


def _nsub(s):
    lo, hi = NSUB_RANGE
    try:
        v = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"nsub must be an integer, got {s!r}") from None
    if not lo <= v <= hi:
        raise argparse.ArgumentTypeError(f"nsub must be in {lo}..{hi}, got {v}")
    return v


def _add_common(p):
    from . import schemes
    from .quadrature import QuadratureOptions
    from .solver import DT_FACTOR

    q = QuadratureOptions()
    p.add_argument("--nsub", type=_nsub, default=2, help="icosphere level 1..5 (default 2)")
    p.add_argument("--dt", type=_positive("dt"), default=None,
                   help="fixed time step (default: automatic)")
    p.add_argument("--dt-factor", type=_positive("dt-factor"), default=DT_FACTOR,
                   help=f"safety factor of the automatic dt = f·min(scale·Ca,1)·h_min, scale the "
                        f"scheme's stability interval over rk2's (default {DT_FACTOR})")
    p.add_argument("--scheme", choices=sorted(schemes.SCHEMES), default="rk2",
                   help="time integrator (default rk2; rkc3/4/5: Runge–Kutta–Chebyshev, whose "
                        "automatic dt is longer by their stability interval)")
    p.add_argument("--order", type=int, choices=[1, 2, 4, 5], default=q.order,
                   help=f"Dunavant degree of the regular rule (default {q.order})")
    p.add_argument("--bending", type=_nonneg("bending"), default=0.0,
                   help="reduced bending modulus E_b = κ_B/(G a²) of the membrane (default 0)")
    p.add_argument("--threads", type=int, default=None, help="numba threads (default: all)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    _add_debug(p)


def _add_debug(p):
    p.add_argument("--debug", action="store_true", help="show the traceback of an error")


def _add_checkpoint(p, what):
    p.add_argument("--checkpoint", type=Path, default=None,
                   help="solver state and record (.npz), written every --checkpoint-every "
                        "strain, at Ctrl-C or SIGTERM and at the end: what --resume continues")
    p.add_argument("--checkpoint-every", type=_positive("checkpoint-every"), default=1.0,
                   help="strain between checkpoints (default 1)")
    p.add_argument("--resume", action="store_true",
                   help=f"continue the {what} of --checkpoint (same options)")


def _check_checkpoint(args, what):
    """The checkpoint options: an .npz; --resume continues one that is there, a fresh run
    does not overwrite one."""
    if args.checkpoint is not None and args.checkpoint.suffix != ".npz":
        raise ValueError(f"--checkpoint must end in .npz, got {args.checkpoint}")
    if args.resume and args.checkpoint is None:
        raise ValueError("--resume needs --checkpoint (the state to continue)")
    if args.resume and not args.checkpoint.is_file():
        raise ValueError(f"--resume: no checkpoint {args.checkpoint}")
    if not args.resume and args.checkpoint is not None and args.checkpoint.exists():
        raise ValueError(f"--checkpoint {args.checkpoint} exists: pass --resume to continue its "
                         f"{what}, or choose another path")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="python -m bie", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    s = sub.add_parser("shear", help="one capsule in unbounded shear to its steady shape")
    s.add_argument("--ca", type=_positive("Ca"), required=True, help="capillary number μγ̇r/G")
    s.add_argument("--radius", type=_positive("radius"), default=1.0,
                   help="rest radius r in units of the reference radius a (default 1); Ca is on r: G = μγ̇r/Ca")
    s.add_argument("--strain", type=_nonneg("strain"), default=10.0, help="strain γ̇t to run")
    s.add_argument("--out", type=Path, default=None, help="steady shape (.vtu)")
    s.add_argument("--json", type=Path, default=None,
                   help="summary JSON (default: --out with suffix .json)")
    _add_checkpoint(s, "shear run (also to a longer --strain)")
    _add_common(s)

    m = sub.add_parser("migrate", help="one capsule above a wall (or in the periodic slit) in "
                                        "shear: its migration velocity at height y0")
    m.add_argument("--ca", type=_positive("Ca"), required=True)
    m.add_argument("--y0", type=_positive("y0"), required=True, help="centroid height above the wall")
    m.add_argument("--radius", type=_positive("radius"), default=1.0,
                   help="rest radius r in units of the reference radius a (default 1); Ca is on r: G = μγ̇r/Ca")
    m.add_argument("--shape", type=Path, default=None,
                   help="steady unbounded shape (.vtu from `shear`); default: a sphere")
    m.add_argument("--tol", type=_positive("tol"), default=0.01,
                   help="stop when two windows agree within this relative change")
    m.add_argument("--window", type=_positive("window"), default=2.0, help="window (strain)")
    m.add_argument("--transient", type=_nonneg("transient"), default=2.0,
                   help="strain discarded before the first window")
    m.add_argument("--max-strain", type=_positive("max-strain"), default=30.0)
    m.add_argument("--geometry", choices=("wall", "slit"), default="wall",
                   help="wall: one Blake wall y = 0 (v_w; the slit table superposes two); "
                        "slit: the periodic slit of --confinement (v_m directly)")
    m.add_argument("--confinement", type=_positive("confinement"), default=0.197,
                   help="2a/H of the slit (geometry slit)")
    m.add_argument("--box", type=_positive("box"), default=None,
                   help="slit period Lx = Lz (default 2H)")
    m.add_argument("--slit-tol", type=_positive("slit-tol"), default=1e-4,
                   help="relative accuracy of the slit Green's function (default 1e-4)")
    m.add_argument("--slit-method", choices=("table", "ggem"), default="table",
                   help="table: the slit's smooth remainder tabulated about the capsule "
                        "(~20x faster); ggem: summed by GGEM every evaluation")
    m.add_argument("--out", type=Path, required=True, help="summary JSON")
    _add_common(m)

    t = sub.add_parser("migration-table", help="slit table v_m(y) from migrate runs")
    t.add_argument("runs", type=Path, nargs="+", help="migrate JSON summaries")
    t.add_argument("--ca", type=_positive("Ca"), default=None,
                   help="capillary number the runs must have (checked)")
    t.add_argument("--shape-summary", type=Path, required=True,
                   help="shear JSON summary of the same Ca (for S_yy)")
    t.add_argument("--confinement", type=_positive("confinement"), required=True,
                   help="2a/H")
    t.add_argument("--points", type=int, default=201, help="table rows")
    t.add_argument("--out", type=Path, required=True,
                   help="CSV table (y,vm); its provenance goes to the sidecar <out>.json")
    _add_debug(t)

    su = sub.add_parser("suspension", help="a capsule suspension in the periodic slit (the paper's "
                                           "B runs): centroid/D time series, checkpoints")
    su.add_argument("--ca", type=_positive("Ca"), nargs=2, required=True, metavar=("CA_S", "CA_F"),
                    help="capillary numbers of the stiff and the floppy species")
    su.add_argument("--xf", type=_nonneg("xf"), required=True, help="floppy fraction X_f")
    su.add_argument("--radii", type=_positive("radius"), nargs=2, default=[1.0, 1.0], metavar=("R_S", "R_F"),
                    help="rest radii of the stiff and the floppy species in units of a (default 1 1; "
                         "unequal radii: --start random)")
    su.add_argument("--phi", type=_positive("phi"), required=True, help="volume fraction φ_v")
    su.add_argument("--n", type=int, required=True, help="number of capsules N")
    su.add_argument("--confinement", type=_positive("confinement"), default=0.197, help="2a/H")
    su.add_argument("--strain", type=_positive("strain"), required=True)
    su.add_argument("--seed", type=int, default=1, help="seed of the random start")
    su.add_argument("--start", choices=("random", "stratified", "balanced", "inverted"), default="random",
                    help="random: centres and species at random; stratified: one capsule per "
                         "height stratum and the species dealt evenly along |y - H/2| (the "
                         "species start with the same profile in |y - H/2|); balanced: the same "
                         "dealt along y (the same profile in y: each wall's half holds the same "
                         "share of each species); inverted: the stratified centres "
                         "with the stiff capsules nearest the centreline, the floppy ones nearest "
                         "the walls (default random)")
    su.add_argument("--target-error", type=_positive("target-error"), default=None, metavar="ERR",
                    help="stop at a checkpoint time once every species' d-hat error (slow-mode "
                         "blocks, >= 8 of them) is <= ERR; --strain stays the longest run")
    su.add_argument("--decorrelations", type=_positive("decorrelations"), default=None, metavar="K",
                    help="stop at a checkpoint time once every species' stationary window spans K "
                         "capsule correlation times; --strain stays the longest run")
    su.add_argument("--multirate", choices=("off", "far", "others"), default="off",
                    help="others: every capsule's velocity from the others, the walls and the "
                         "periodic images once per time step, extrapolated by its change over the "
                         "last step, its own surface's quadratures at every stage (fastest); far: "
                         "the slit's global part once per step less the smooth flow of each "
                         "capsule's own and near partners' forces, which every stage sums afresh; "
                         "off: every stage in full (default; a resumed run may change it). Speed and "
                         "error: data/benchmarks/README.md, the suspension engine")
    su.add_argument("--aspect", type=_positive("aspect"), default=1.0,
                    help="the box's Lx/Lz; N, φ_v and H fix its area (default 1: square)")
    su.add_argument("--record", type=_positive("record"), default=0.5,
                    help="strain between rows of series.csv (default 0.5)")
    su.add_argument("--checkpoint-every", type=_positive("checkpoint-every"), default=10.0,
                    help="strain between checkpoints (default 10)")
    su.add_argument("--resume", action="store_true", help="continue the run in --out")
    su.add_argument("--snapshots", type=_positive("snapshots"), default=None, metavar="STRAIN",
                    help="ParaView snapshots of all surfaces every STRAIN (DIR/snapshots.pvd)")
    su.add_argument("--slit-tol", type=_positive("slit-tol"), default=1e-4)
    su.add_argument("--repulsion", type=_nonneg("repulsion"), nargs=2, default=[0.1, 1.0],
                    metavar=("GAP", "STRENGTH"),
                    help="range (a) and strength ε of the short-range repulsion between "
                         "capsules and with the walls (default 0.1 1; strength 0: off)")
    su.add_argument("--out", type=Path, required=True,
                    help="run folder: series.csv, checkpoint.npz, summary.json")
    _add_common(su)

    c = sub.add_parser("collide", help="pair collision in unbounded shear: Δ of each capsule")
    c.add_argument("--ca", type=_positive("Ca"), nargs=2, required=True, metavar=("CA1", "CA2"))
    c.add_argument("--offset", type=_positive("offset"), required=True, help="initial |δ|/a")
    c.add_argument("--radii", type=_positive("radius"), nargs=2, default=[1.0, 1.0], metavar=("R1", "R2"),
                   help="rest radii in units of a (default 1 1); each Ca is on its capsule's radius")
    c.add_argument("--shapes", type=Path, nargs=2, default=None, metavar=("VTU1", "VTU2"),
                   help="steady unbounded shapes; default: spheres")
    c.add_argument("--x0", type=_positive("x0"), default=None, help="start half-separation")
    c.add_argument("--x-end", type=_positive("x-end"), default=None, help="end half-separation")
    c.add_argument("--far-gap", type=_positive("far-gap"), default=None,
                   help="gap above which partners interact through point forces")
    c.add_argument("--full", action="store_true",
                   help="solve both capsules even for a homogeneous pair")
    c.add_argument("--snapshots", type=Path, default=None, help="ParaView series (.pvd)")
    _add_checkpoint(c, "collision")
    c.add_argument("--out", type=Path, required=True, help="summary JSON")
    _add_common(c)

    ct = sub.add_parser("collision-table", help="table Δ(δ) of one pair from collide runs")
    ct.add_argument("runs", type=Path, nargs="+", help="collide JSON summaries")
    which = ct.add_mutually_exclusive_group(required=True)
    which.add_argument("--pair", choices=list(PAIRS),
                       help="of the binary: sf: first capsule's Δ (stiff); fs: second capsule's Δ (floppy)")
    which.add_argument("--capsule", type=int, choices=[1, 2],
                       help="of any pair of species: the Δ of the runs' first or second capsule")
    ct.add_argument("--ca", type=_positive("Ca"), nargs=2, default=None, metavar=("CA1", "CA2"),
                    help="capillary numbers the runs must have (checked)")
    ct.add_argument("--out", type=Path, required=True,
                    help="CSV table (delta,Delta); its provenance goes to the sidecar <out>.json")
    _add_debug(ct)
    return p


def _commits(runs) -> dict:
    """A table's provenance: the commit that made it and those of its runs (older runs have none)."""
    return {"commit": source_commit(), "run_commits": sorted({r["commit"] for r in runs if r.get("commit")})}


def write_json(path: Path, data) -> None:
    """Write JSON atomically (temp file, then rename)."""
    from margio.files import write_json as _write

    _write(path, data)


def _progress(args):
    if args.quiet:
        return None
    return lambda msg: print(msg, file=sys.stderr, flush=True)


def _cmd_shear(args):
    from .scenes.driver import Output, run
    from .scenes.shear import ShearConfig

    if args.out is not None and args.out.suffix != ".vtu":
        raise ValueError(f"--out must end in .vtu, got {args.out}")
    js = args.json or (args.out.with_suffix(".json") if args.out else None)
    _check_checkpoint(args, "shear run")
    _check_outputs({"--out": args.out, "--json": js, "--checkpoint": args.checkpoint})
    _plan_steps(args, args.ca, args.strain, "--strain", args.radius)
    config = ShearConfig(ca=args.ca, radius=args.radius, strain=args.strain,
                         checkpoint_every=args.checkpoint_every, **_stepping(args))
    summary = run(config, Output(summary=js, shape=args.out, checkpoint=args.checkpoint,
                                 resume=args.resume, progress=_progress(args)))
    _report_dt(args, summary)
    _print(json.dumps({k: v for k, v in summary.items() if k != "history"}, indent=1))


def _stepping(args) -> dict:
    """The mesh, membrane and time-stepping options of a scene's configuration."""
    return dict(nsub=args.nsub, bending=args.bending, dt=args.dt, dt_factor=args.dt_factor,
                scheme=args.scheme, quadrature=_quadrature(args))


def _print(text):
    """The summary on stdout; a reader that went away (``| head``) is not an error."""
    try:
        print(text, flush=True)
    except BrokenPipeError:
        with contextlib.suppress(OSError, ValueError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())


def _check_outputs(outputs, inputs=()):
    from margio.files import check_outputs

    check_outputs(outputs, inputs)


def _plan_steps(args, ca, strain, what, radius=1.0):
    """Refuse a run of more than MAX_STEPS steps (tiny Ca or dt) before it starts."""
    from .capsule import Capsule

    if args.dt is not None:
        dt = args.dt
    else:
        sphere = Capsule.sphere(args.nsub, ca, bending=args.bending, radius=radius)
        dt = args.dt_factor * sphere.stable_time()
    steps = strain / dt if dt > 0 else float("inf")
    if not steps <= MAX_STEPS:
        raise ValueError(f"{what} {strain:g} at dt ≈ {dt:.3g} needs ~{steps:.3g} steps > {MAX_STEPS:.0e} "
                         f"(Ca {ca:g}, nsub {args.nsub}); raise --dt/--dt-factor or Ca, or run less strain")


def _report_dt(args, summary):
    """Say on stderr when the solver shortened a fixed --dt (the summary records it)."""
    if summary.get("dt_shortened") and not args.quiet:
        print(f"note: fixed --dt {args.dt:g} was shortened to land on analysis times: mean step "
              f"{summary['dt_mean']:.3g}", file=sys.stderr, flush=True)


def _check_shape(path, ca, nsub, opt, radius=1.0):
    """Check a starting shape before the run (bie.capsule.check_shape); its Ca or None."""
    if path is None:
        return None
    from .capsule import check_shape, read_shape

    return check_shape(path, read_shape(path)[1], ca, nsub, opt, radius=radius)


def _load_runs(paths, scene):
    runs = []
    for p in paths:
        try:
            r = json.loads(Path(p).read_text())
        except FileNotFoundError:
            raise FileNotFoundError(f"{p}: no such run summary") from None
        except json.JSONDecodeError as e:
            raise ValueError(f"{p}: not JSON ({e})") from None
        if r.get("scene") != scene:
            raise ValueError(f"{p}: not a `{scene}` summary")
        runs.append(r)
    return runs


def _quadrature(args):
    from .quadrature import QuadratureOptions

    return QuadratureOptions(order=args.order)


def _cmd_migrate(args):
    from .scenes.driver import Output, run
    from .scenes.migrate import MigrateConfig

    if not args.y0 <= MAX_Y0:
        raise ValueError(f"y0 must be ≤ {MAX_Y0:g}, got {args.y0:g}")
    _check_outputs({"--out": args.out}, inputs=[args.shape] if args.shape else [])
    _check_shape(args.shape, args.ca, args.nsub, "--shape", args.radius)
    _plan_steps(args, args.ca, args.max_strain, "--max-strain", args.radius)
    config = MigrateConfig(ca=args.ca, y0=args.y0, radius=args.radius, shape=args.shape,
                           transient=args.transient,
                           window=args.window, tol=args.tol, max_strain=args.max_strain,
                           geometry=args.geometry, confinement=args.confinement, box=args.box,
                           slit_tol=args.slit_tol, slit_method=args.slit_method,
                           **_stepping(args))
    s = run(config, Output(summary=args.out, progress=_progress(args)))
    _report_dt(args, s)
    _print(json.dumps({k: v for k, v in s.items() if k != "history"}, indent=1))


def _cmd_migration_table(args):
    from margio import tables as contract

    from .tables import migration_table, slit_migration_table

    if not 10 <= args.points <= 100_000:
        raise ValueError(f"--points must be in 10..100000, got {args.points}")
    if not args.confinement < 1:
        raise ValueError(f"--confinement must be in (0, 1), got {args.confinement:g}")
    _check_outputs({"--out": args.out, "its sidecar": contract.meta_path(args.out)},
                   inputs=[*args.runs, args.shape_summary])
    if args.out.suffix != ".csv":
        raise ValueError(f"--out must end in .csv, got {args.out}")
    runs = _load_runs(args.runs, "migrate")
    shear = _load_runs([args.shape_summary], "shear")[0]
    cas = {r["ca"] for r in runs}
    if args.ca is not None and cas != {args.ca}:
        raise ValueError(f"--ca {args.ca:g} but the runs have Ca {sorted(cas)}")
    if len(cas) != 1 or shear["ca"] not in cas:
        raise ValueError(f"runs and shape summary must share one Ca; got runs {sorted(cas)}, "
                         f"shape {shear['ca']}")
    bad = [str(p) for p, r in zip(args.runs, runs) if not r.get("converged", False)]
    if bad:
        print(f"python -m bie migration-table: warning: not converged: {', '.join(bad)}",
              file=sys.stderr)
    nsubs = {r.get("nsub") for r in runs}
    if len(nsubs) != 1:
        raise ValueError(f"runs mix mesh levels nsub {sorted(map(str, nsubs))}")
    geometries = {r.get("geometry", "wall") for r in runs}
    if len(geometries) != 1:
        raise ValueError(f"runs mix geometries {sorted(geometries)}: use wall runs or slit runs")
    geometry = geometries.pop()
    table = migration_table
    if geometry == "slit":
        heights = {round(r["H"], 9) for r in runs}
        if heights != {round(contract.slit_width(args.confinement), 9)}:
            raise ValueError(f"slit runs have H {sorted(heights)} but --confinement "
                             f"{args.confinement:g} gives H = {contract.slit_width(args.confinement):.6g}")
        table = slit_migration_table
    radius = _one_radius(runs + [shear], "the runs and the shape summary")
    y, vm, coeffs = table([r["y_mean"] for r in runs], [r["vm"] for r in runs],
                          shear["stresslet"][1][1], args.confinement, args.points, radius)
    prov = {"command": "python -m bie migration-table", "ca": runs[0]["ca"], "nsub": nsubs.pop(),
            "confinement": args.confinement, "points": args.points, "geometry": geometry,
            "heights": [r["y_mean"] for r in runs],
            "runs": [str(p) for p in args.runs], "shape_summary": str(args.shape_summary),
            "not_converged": bad, **_commits(runs)}
    contract.write(args.out, contract.MIGRATION, y, vm, H=contract.slit_width(args.confinement), provenance=prov,
                   radius=radius)
    _print(json.dumps({"rows": len(y), "fit": coeffs, "out": str(args.out)}))


def _cmd_collide(args):
    from .scenes import collide as C
    from .scenes.driver import Output, run

    if args.snapshots is not None and args.snapshots.suffix != ".pvd":
        raise ValueError(f"--snapshots must end in .pvd, got {args.snapshots}")
    shapes_in = list(args.shapes) if args.shapes else []
    _check_checkpoint(args, "collision")
    if args.resume and args.snapshots is not None:
        raise ValueError("--snapshots cannot be continued by --resume: leave it out")
    outs = {"--out": args.out, "--snapshots": args.snapshots, "--checkpoint": args.checkpoint}
    if args.snapshots is not None:
        outs["--snapshots frames"] = args.snapshots.with_suffix("")
        if outs["--snapshots frames"].exists() and not outs["--snapshots frames"].is_dir():
            raise ValueError(f"--snapshots: its frame folder {outs['--snapshots frames']} is a file")
        outs_check = {k: v for k, v in outs.items() if k != "--snapshots frames"}
        frames = outs["--snapshots frames"].resolve()
        for k, v in (("--out", args.out), *(("--shapes", p) for p in shapes_in)):
            if frames in Path(v).resolve().parents:
                raise ValueError(f"{k} {v} lies in the --snapshots frame folder {frames}")
    else:
        outs_check = outs
    _check_outputs(outs_check, inputs=shapes_in)
    for p, ca, r in zip(shapes_in, args.ca, args.radii):
        _check_shape(p, ca, args.nsub, "--shapes", r)
    x0 = args.x0 if args.x0 is not None else C.X0
    x_end = args.x_end if args.x_end is not None else C.X_END
    stiffest = min(range(2), key=lambda i: args.ca[i] / args.radii[i])
    _plan_steps(args, args.ca[stiffest], 4.0 * (x0 + x_end) / args.offset + 20.0, "the collision's strain",
                args.radii[stiffest])
    kw = {}
    for key in ("x0", "x_end", "far_gap"):
        if getattr(args, key) is not None:
            kw[key] = getattr(args, key)
    if args.full:
        kw["symmetric"] = False
    shapes = tuple(args.shapes) if args.shapes else (None, None)
    with _staged_series(args.snapshots) as snapshots:
        config = C.CollideConfig(ca=tuple(args.ca), offset=args.offset, radii=tuple(args.radii), shapes=shapes,
                                 checkpoint_every=args.checkpoint_every, **kw, **_stepping(args))
        s = run(config, Output(summary=args.out, snapshots=snapshots, checkpoint=args.checkpoint,
                               resume=args.resume, progress=_progress(args)))
        _report_dt(args, s)
    _print(json.dumps({k: v for k, v in s.items() if k != "trajectory"}, indent=1))


@contextlib.contextmanager
def _staged_series(target):
    """A ``.pvd`` series written into a hidden folder beside ``target``, moved into place on success.

    On failure the staging folder is removed: no index and no frames of a failed
    run are left (a previous series at ``target`` is kept).  On success the old
    frames are replaced by the new ones (the index refers to them by the same
    relative names).
    """
    if target is None:
        yield None
        return
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(dir=target.parent, prefix=f".{target.stem}.stage."))
    try:
        yield stage / target.name
        frames, old = target.with_suffix(""), None
        if frames.exists():
            old = Path(tempfile.mkdtemp(dir=target.parent, prefix=f".{target.stem}.old."))
            os.replace(frames, old / "frames")
        os.replace(stage / frames.name, frames)
        os.replace(stage / target.name, target)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def _one_radius(summaries, what) -> float:
    """The one capsule radius of run summaries (1 where a summary has none)."""
    radii = {float(r.get("radius", 1.0)) for r in summaries}
    if len(radii) != 1:
        raise ValueError(f"{what} mix capsule radii {sorted(radii)}")
    return radii.pop()


def _cmd_collision_table(args):
    from margio import tables as contract

    from .tables import collision_table

    _check_outputs({"--out": args.out, "its sidecar": contract.meta_path(args.out)}, inputs=args.runs)
    if args.out.suffix != ".csv":
        raise ValueError(f"--out must end in .csv, got {args.out}")
    runs = _load_runs(args.runs, "collide")
    pairs = {tuple(r["ca"]) for r in runs}
    if len(pairs) != 1:
        raise ValueError(f"runs mix capsule pairs {sorted(pairs)}")
    (ca1, ca2), = pairs
    if args.ca is not None and (ca1, ca2) != tuple(args.ca):
        raise ValueError(f"--ca {args.ca[0]:g} {args.ca[1]:g} but the runs have Ca ({ca1:g}, {ca2:g})")
    if args.pair in LIKE and ca1 != ca2:
        raise ValueError(f"--pair {args.pair} is a homogeneous pair but the runs collide Ca {ca1:g} with "
                         f"{ca2:g} (use sf/fs)")
    if args.pair is not None and args.pair not in LIKE and not ca1 < ca2:
        raise ValueError(f"--pair {args.pair} needs s-f runs (stiff first: Ca1 < Ca2), the runs have Ca "
                         f"({ca1:g}, {ca2:g})")
    nsubs = {r.get("nsub") for r in runs}
    if len(nsubs) != 1:
        raise ValueError(f"runs mix mesh levels nsub {sorted(map(str, nsubs))}")
    # the binary's unlike runs put the stiff capsule first: fs is the second capsule's Δ
    which = (1 if args.pair == FLOPPY + STIFF else 0) if args.pair is not None else args.capsule - 1
    radii = {tuple(r.get("radii", (1.0, 1.0))) for r in runs}
    if len(radii) != 1:
        raise ValueError(f"runs mix capsule radii {sorted(radii)}")
    radii = radii.pop()
    d, v = collision_table(runs, which)
    prov = {"command": "python -m bie collision-table", "pair": args.pair, "capsule": which + 1, "ca": [ca1, ca2],
            "nsub": nsubs.pop(), "offsets": [float(x) for x in d], "runs": [str(p) for p in args.runs],
            "radii": list(radii), **_commits(runs)}
    contract.write(args.out, contract.COLLISION, d, v, delta_cut=contract.pair_cutoff(*radii),
                   provenance=prov, radius=radii[which])
    _print(json.dumps({"rows": len(d), "pair": args.pair, "capsule": which + 1, "out": str(args.out)}))


def _cmd_suspension(args):
    from .scenes.driver import Output, run
    from .scenes.suspension import SuspensionConfig

    if args.out.exists() and not args.out.is_dir():
        raise ValueError(f"--out {args.out} is a file: it must be a run folder")
    stiffest = min(range(2), key=lambda i: args.ca[i] / args.radii[i])
    _plan_steps(args, args.ca[stiffest], args.strain, "--strain", args.radii[stiffest])
    stepping = _stepping(args)
    # --order does not reach a suspension run (its checkpoint does not keep the quadrature):
    # it runs the default rule
    del stepping["quadrature"]
    config = SuspensionConfig(ca=tuple(args.ca), radii=tuple(args.radii), xf=args.xf, phi=args.phi, n=args.n,
                              strain=args.strain, confinement=args.confinement, seed=args.seed,
                              start=args.start, aspect=args.aspect, record=args.record,
                              checkpoint_every=args.checkpoint_every, slit_tol=args.slit_tol,
                              repulsion=None if args.repulsion[1] == 0 else tuple(args.repulsion),
                              snapshot_every=args.snapshots, target_error=args.target_error,
                              decorrelations=args.decorrelations, multirate=args.multirate, **stepping)
    s = run(config, Output(folder=args.out, resume=args.resume, progress=_progress(args)))
    _print(json.dumps({k: v for k, v in s.items() if k != "species"}, indent=1))


COMMANDS = {"shear": _cmd_shear, "migrate": _cmd_migrate, "suspension": _cmd_suspension,
            "migration-table": _cmd_migration_table, "collide": _cmd_collide,
            "collision-table": _cmd_collision_table}


def _kept_at_interrupt(args) -> str:
    """What a run interrupted by Ctrl-C leaves: the suspension's run folder (series, checkpoint and a
    summary saying it stopped), a checkpointed run's state of its last whole step, else nothing
    (every output is written whole at the end)."""
    if args.command == "suspension":
        return f"the run folder {args.out} keeps its series, checkpoint and summary; --resume continues"
    if getattr(args, "checkpoint", None) is not None:
        return f"the state of the last whole step is in {args.checkpoint}; --resume continues"
    return "nothing was written"


def main(argv=None) -> int:
    """Parse and run one command; return the exit code (0 done, 1 failed run, 2 bad input,
    130 Ctrl-C, 143 SIGTERM)."""
    from margio.files import WriteFault
    from margio.tables import TableError

    from .errors import BieError

    args = build_parser().parse_args(argv)
    if getattr(args, "threads", None) is not None:
        import numba

        if not 1 <= args.threads <= numba.config.NUMBA_NUM_THREADS:
            print(f"python -m bie: error: --threads must be in 1..{numba.config.NUMBA_NUM_THREADS}",
                  file=sys.stderr)
            return 2
        numba.set_num_threads(args.threads)
    try:
        COMMANDS[args.command](args)
    except BaseException as e:  # one line; --debug for the traceback
        if args.debug or isinstance(e, SystemExit):
            raise
        if isinstance(e, KeyboardInterrupt):
            print(f"python -m bie {args.command}: interrupted (Ctrl-C); {_kept_at_interrupt(args)}",
                  file=sys.stderr)
            return 130
        msg = " ".join(str(e).split()) or type(e).__name__
        if type(e).__name__ == "Terminated":      # SIGTERM during a checkpointed run
            print(f"python -m bie {args.command}: stopped: {msg}", file=sys.stderr)
            return 143
        if isinstance(e, (BieError, WriteFault)):
            print(f"python -m bie {args.command}: failed: {msg}", file=sys.stderr)
            return 1
        if isinstance(e, (ValueError, FileNotFoundError, TableError)):
            print(f"python -m bie {args.command}: error: {msg}", file=sys.stderr)
            return 2
        if isinstance(e, MemoryError):
            msg = f"out of memory ({msg}); use a lower --nsub"
        else:
            msg = f"internal error: {type(e).__name__}: {msg} (rerun with --debug)"
        print(f"python -m bie {args.command}: failed: {msg}", file=sys.stderr)
        return 1
    return 0
