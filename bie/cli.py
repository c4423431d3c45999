"""Command-line interface: ``python -m bie <scene> …``.

Bad arguments give a one-line error on stderr and exit status 2; a failed
run (blow-up, impossible geometry) gives a one-line error and exit status 1.
Outputs are written atomically, so a failed run leaves no partial file.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .mesh import NSUB_RANGE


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
    from .quadrature import QuadratureOptions
    from .solver import DT_FACTOR

    q = QuadratureOptions()
    p.add_argument("--nsub", type=_nsub, default=2, help="icosphere level 1..5 (default 2)")
    p.add_argument("--dt", type=_positive("dt"), default=None,
                   help="fixed time step (default: automatic)")
    p.add_argument("--dt-factor", type=_positive("dt-factor"), default=DT_FACTOR,
                   help=f"safety factor of the automatic dt = f·min(Ca,1)·h_min (default {DT_FACTOR})")
    p.add_argument("--scheme", choices=["euler", "rk2", "rk3"], default="rk2")
    p.add_argument("--order", type=int, choices=[1, 2, 4, 5], default=q.order,
                   help=f"Dunavant degree of the regular rule (default {q.order})")
    p.add_argument("--bending", type=_nonneg("bending"), default=0.0,
                   help="reduced bending modulus E_b = κ_B/(G a²) of the membrane (default 0)")
    p.add_argument("--threads", type=int, default=None, help="numba threads (default: all)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="python -m bie", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    s = sub.add_parser("shear", help="one capsule in unbounded shear to its steady shape")
    s.add_argument("--ca", type=_positive("Ca"), required=True, help="capillary number μγ̇a/G")
    s.add_argument("--strain", type=_nonneg("strain"), default=10.0, help="strain γ̇t to run")
    s.add_argument("--out", type=Path, default=None, help="steady shape (.vtu)")
    s.add_argument("--json", type=Path, default=None,
                   help="summary JSON (default: --out with suffix .json)")
    _add_common(s)

    m = sub.add_parser("migrate", help="one capsule above a wall in shear: v_m at height y0")
    m.add_argument("--ca", type=_positive("Ca"), required=True)
    m.add_argument("--y0", type=_positive("y0"), required=True, help="centroid height above the wall")
    m.add_argument("--shape", type=Path, default=None,
                   help="steady unbounded shape (.vtu from `shear`); default: a sphere")
    m.add_argument("--tol", type=_positive("tol"), default=0.01,
                   help="stop when two windows agree within this relative change")
    m.add_argument("--window", type=_positive("window"), default=2.0, help="window (strain)")
    m.add_argument("--transient", type=_nonneg("transient"), default=2.0,
                   help="strain discarded before the first window")
    m.add_argument("--max-strain", type=_positive("max-strain"), default=30.0)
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
    t.add_argument("--out", type=Path, required=True, help="CSV table (y,vm)")

    c = sub.add_parser("collide", help="pair collision in unbounded shear: Δ of each capsule")
    c.add_argument("--ca", type=_positive("Ca"), nargs=2, required=True, metavar=("CA1", "CA2"))
    c.add_argument("--offset", type=_positive("offset"), required=True, help="initial |δ|/a")
    c.add_argument("--shapes", type=Path, nargs=2, default=None, metavar=("VTU1", "VTU2"),
                   help="steady unbounded shapes; default: spheres")
    c.add_argument("--x0", type=_positive("x0"), default=None, help="start half-separation")
    c.add_argument("--x-end", type=_positive("x-end"), default=None, help="end half-separation")
    c.add_argument("--far-gap", type=_positive("far-gap"), default=None,
                   help="gap above which partners interact through point forces")
    c.add_argument("--full", action="store_true",
                   help="solve both capsules even for a homogeneous pair")
    c.add_argument("--snapshots", type=Path, default=None, help="ParaView series (.pvd)")
    c.add_argument("--out", type=Path, required=True, help="summary JSON")
    _add_common(c)

    ct = sub.add_parser("collision-table", help="table Δ(δ) of one pair from collide runs")
    ct.add_argument("runs", type=Path, nargs="+", help="collide JSON summaries")
    ct.add_argument("--pair", choices=["ss", "ff", "sf", "fs"], required=True,
                    help="sf: first capsule's Δ (stiff); fs: second capsule's Δ (floppy)")
    ct.add_argument("--out", type=Path, required=True, help="CSV table (delta,Delta)")
    return p


def write_json(path: Path, data) -> None:
    """Write JSON atomically (temp file, then rename)."""
    from margio.files import write_json as _write

    _write(path, data)


def _progress(args):
    if args.quiet:
        return None
    return lambda msg: print(msg, file=sys.stderr, flush=True)


def _cmd_shear(args):
    from .quadrature import QuadratureOptions
    from .scenes.shear import run_shear

    if args.out is not None and args.out.suffix != ".vtu":
        raise ValueError(f"--out must end in .vtu, got {args.out}")
    summary = run_shear(args.ca, args.nsub, args.strain, dt=args.dt, dt_factor=args.dt_factor,
                        scheme=args.scheme, quadrature=QuadratureOptions(order=args.order),
                        out=args.out, progress=_progress(args), bending=args.bending)
    js = args.json or (args.out.with_suffix(".json") if args.out else None)
    if js is not None:
        write_json(js, summary)
    print(json.dumps({k: v for k, v in summary.items() if k != "history"}, indent=1))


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
    from .scenes.migrate import run_migrate

    s = run_migrate(args.ca, args.y0, nsub=args.nsub, shape=args.shape, dt=args.dt,
                    dt_factor=args.dt_factor, scheme=args.scheme, quadrature=_quadrature(args),
                    transient=args.transient, window=args.window, tol=args.tol,
                    max_strain=args.max_strain, progress=_progress(args), bending=args.bending)
    write_json(args.out, s)
    print(json.dumps({k: v for k, v in s.items() if k != "history"}, indent=1))


def _cmd_migration_table(args):
    from .tables import migration_table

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
    y, vm, coeffs = migration_table([r["y_mean"] for r in runs], [r["vm"] for r in runs],
                                    shear["stresslet"][1][1], args.confinement, args.points)
    from margio import tables as contract

    contract.write(args.out, contract.MIGRATION, y, vm, H=contract.slit_width(args.confinement))
    print(json.dumps({"rows": len(y), "fit": coeffs, "out": str(args.out)}))


def _cmd_collide(args):
    from .scenes import collide as C

    kw = {}
    for key in ("x0", "x_end", "far_gap"):
        if getattr(args, key) is not None:
            kw[key] = getattr(args, key)
    if args.full:
        kw["symmetric"] = False
    shapes = tuple(args.shapes) if args.shapes else (None, None)
    s = C.run_collide(args.ca[0], args.ca[1], args.offset, nsub=args.nsub, shapes=shapes,
                      dt=args.dt, dt_factor=args.dt_factor, scheme=args.scheme,
                      quadrature=_quadrature(args), snapshots=args.snapshots,
                      progress=_progress(args), bending=args.bending, **kw)
    write_json(args.out, s)
    print(json.dumps({k: v for k, v in s.items() if k != "trajectory"}, indent=1))


def _cmd_collision_table(args):
    from .tables import collision_table

    runs = _load_runs(args.runs, "collide")
    pairs = {tuple(r["ca"]) for r in runs}
    if len(pairs) != 1:
        raise ValueError(f"runs mix capsule pairs {sorted(pairs)}")
    which = 1 if args.pair == "fs" else 0
    d, v = collision_table(runs, which)
    from margio import tables as contract

    contract.write(args.out, contract.COLLISION, d, v)
    print(json.dumps({"rows": len(d), "pair": args.pair, "out": str(args.out)}))


COMMANDS = {"shear": _cmd_shear, "migrate": _cmd_migrate,
            "migration-table": _cmd_migration_table, "collide": _cmd_collide,
            "collision-table": _cmd_collision_table}


def main(argv=None) -> int:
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
    except (ValueError, FileNotFoundError) as e:
        print(f"python -m bie {args.command}: error: {e}", file=sys.stderr)
        return 2
    except BieError as e:
        print(f"python -m bie {args.command}: failed: {e}", file=sys.stderr)
        return 1
    return 0
