"""Copy suspension runs into the repository's reference data (data/suspension/<name>/).

    python benchmarks/copy_runs.py results/runs/RUN [...] --to data/suspension [--name NAME ...]

Copies ``series.csv`` (whole records only: a run still going may be mid-record),
``checkpoint.npz`` (so that the run can be continued from a clean clone: copy the folder back
and ``python -m bie suspension ... --resume``) and ``summary.json`` when there is one, and writes
``provenance.json``: the source folder, the strain of the last whole record and of the
checkpoint, the run's configuration and session history (from the checkpoint), the commit of
this checkout and the date.  The command of each run is in data/suspension/README.md.
"""
from __future__ import annotations

import argparse
import datetime
import json
import shutil
from pathlib import Path


from margio.files import checkpoint_meta, source_commit, write_json, write_text


def copy_run(src: Path, dst: Path) -> dict:
    rows = (src / "series.csv").read_text().splitlines()
    head = rows[0]
    body = [r for r in rows[1:] if r.count(",") == head.count(",")]
    n = 1 + max(int(r.split(",")[1]) for r in body)
    body = body[: len(body) // n * n]
    dst.mkdir(parents=True, exist_ok=True)
    write_text(dst / "series.csv", "\n".join([head] + body) + "\n")
    meta = checkpoint_meta(src / "checkpoint.npz")
    shutil.copyfile(src / "checkpoint.npz", dst / "checkpoint.npz")
    if (src / "summary.json").exists():
        shutil.copyfile(src / "summary.json", dst / "summary.json")
    commit = source_commit()
    prov = {"source": str(src), "records_to_strain": float(body[-1].split(",")[0]),
            "checkpoint_strain": meta["t"], "config": meta["config"],
            "sessions": meta.get("history", []), "copied_at_commit": commit,
            "copied": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}
    write_json(dst / "provenance.json", prov)
    return prov


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--to", type=Path, default=Path("data/suspension"))
    p.add_argument("--name", nargs="*", default=None, help="folder names (default: the sources')")
    a = p.parse_args()
    names = a.name or [r.name for r in a.runs]
    if len(names) != len(a.runs):
        p.error("give one --name per run")
    for src, name in zip(a.runs, names):
        prov = copy_run(src, a.to / name)
        print(f"{src} -> {a.to / name}: records to strain {prov['records_to_strain']:g}, "
              f"checkpoint at {prov['checkpoint_strain']:g}")


if __name__ == "__main__":
    main()
