"""Command-line interface: ``python -m bie <scene> …``.

Bad arguments give a one-line error on stderr and exit status 2; a failed
run (blow-up, impossible geometry) gives a one-line error and exit status 1.
Outputs are written atomically, so a failed run leaves no partial file.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from .mesh import NSUB_RANGE


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _positive(name):
    def conv(s):
        try:
            v = float(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {s!r}") from None
        if not (v > 0 and v < float("inf")):
            raise argparse.ArgumentTypeError(f"{name} must be > 0, got {s}")
        return v
    return conv


def _nonneg(name):
    def conv(s):
        try:
            v = float(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {s!r}") from None
        if not (v >= 0 and v < float("inf")):
            raise argparse.ArgumentTypeError(f"{name} must be ≥ 0, got {s}")
        return v
    return conv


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
                   help=f"safety factor of the automatic dt = f·Ca·h_min (default {DT_FACTOR})")
    p.add_argument("--scheme", choices=["euler", "rk2", "rk3"], default="rk2")
    p.add_argument("--order", type=int, choices=[1, 2, 4, 5], default=q.order,
                   help=f"Dunavant degree of the regular rule (default {q.order})")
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
    return p


def write_json(path: Path, data) -> None:
    """Write JSON atomically (temp file, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=1))
    os.replace(tmp, path)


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
                        out=args.out, progress=_progress(args))
    js = args.json or (args.out.with_suffix(".json") if args.out else None)
    if js is not None:
        write_json(js, summary)
    print(json.dumps({k: v for k, v in summary.items() if k != "history"}, indent=1))


COMMANDS = {"shear": _cmd_shear}


def main(argv=None) -> int:
    from .errors import BieError

    args = build_parser().parse_args(argv)
    if args.threads is not None:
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
