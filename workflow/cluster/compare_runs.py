"""Whether two workflow folders ran one suspension chain to the same result.

    python workflow/cluster/compare_runs.py FOLDER_A FOLDER_B [--run phi04/xf0.5/s1]

Compares, under results/suspension/ of each folder: the run's series.csv (bytes), its final
checkpoint.npz (every array, and the state record of its meta), the last segment's marker
upto<S>.json (every key; wall times, memory and sessions are listed, not counted as a
difference) and the statistics <system>/xf<X_f>.json (dhat, dhat_err, nhat). Exit 0 when the
results agree, 1 with the differences otherwise. Used for the killed-and-resumed chain of
data/cluster/README.md.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from margio.files import checkpoint_meta, read_checkpoint

# what a run records about its sessions rather than its result
BOOKKEEPING = {"peak_rss_mib", "session_time_parts_s", "session_wall_s", "sessions", "wall_s"}


def compare(a: Path, b: Path, run: str) -> list[str]:
    system, xf, seed = run.split("/")
    base = Path("results/suspension") / system / xf / seed
    bad = []
    sa, sb = ((d / base / "run/series.csv").read_bytes() for d in (a, b))
    lines = len(sa.splitlines())
    print(f"series.csv: {'identical' if sa == sb else 'DIFFERENT'} ({lines} lines)")
    if sa != sb:
        bad.append("series.csv")
    ca, cb = (read_checkpoint(d / base / "run/checkpoint.npz") for d in (a, b))
    keys = sorted((set(ca) | set(cb)) - {"meta"})
    same = sorted(ca) == sorted(cb) and all(np.array_equal(ca[k], cb[k]) for k in keys)
    ma, mb = (checkpoint_meta(d / base / "run/checkpoint.npz") for d in (a, b))
    same = same and ma["state"] == mb["state"] and ma["steps"] == mb["steps"]
    print(f"checkpoint.npz: {'identical' if same else 'DIFFERENT'} (arrays {', '.join(keys)}; "
          f"strain {ma['t']} and {mb['t']}, steps {ma['steps']} and {mb['steps']})")
    if not same:
        bad.append("checkpoint.npz")
    last = max((p for p in (a / base).glob("upto*.json")), key=lambda p: float(p.stem[4:]))
    ua, ub = (json.loads((d / base / last.name).read_text()) for d in (a, b))
    differ = sorted(k for k in set(ua) | set(ub) if ua.get(k) != ub.get(k))
    result = [k for k in differ if k not in BOOKKEEPING]
    print(f"{last.name}: {'same result' if not result else 'DIFFERENT: ' + ', '.join(result)}"
          f" (bookkeeping that differs: {', '.join(k for k in differ if k in BOOKKEEPING) or 'none'}; sessions "
          f"{[(s['strain_start'], s['strain_end']) for s in ua['sessions']]} and "
          f"{[(s['strain_start'], s['strain_end']) for s in ub['sessions']]})")
    bad += [f"{last.name}:{k}" for k in result]
    stats = Path("results/suspension") / system / f"{xf}.json"
    ta, tb = (json.loads((d / stats).read_text()) for d in (a, b))
    for k in ("dhat", "dhat_err", "nhat"):
        if ta[k] != tb[k]:
            bad.append(f"{stats.name}:{k}")
    print(f"{stats}: dhat, dhat_err, nhat {'identical' if not any(s.startswith(stats.name) for s in bad) else 'DIFFERENT'}")
    return bad


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a", type=Path)
    ap.add_argument("b", type=Path)
    ap.add_argument("--run", default="phi04/xf0.5/s1", help="SYSTEM/xfX_F/sSEED (default: the smoke chain's)")
    args = ap.parse_args(argv)
    system, xf, seed = args.run.split("/")
    for d in (args.a, args.b):
        run = d / "results/suspension" / system / xf / seed / "run"
        if not (run / "checkpoint.npz").is_file():
            print(f"compare_runs: no finished run folder {run}", file=sys.stderr)
            return 2
    bad = compare(args.a, args.b, args.run)
    if bad:
        print("differences: " + ", ".join(bad))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
