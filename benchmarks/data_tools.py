"""Tools for the data: copy runs into the reference data, compare two, soak a command, time the machine.

    python -m benchmarks tools NAME [options]    (python -m benchmarks tools NAME --help)

* ``copy-runs``: suspension runs into ``data/suspension/<name>/`` with their provenance;
* ``compare-series``: the differences of two suspension runs of one start (prints);
* ``soak``: a long command's memory, open files and progress lines sampled to its end;
* ``machine-speed``: the fixed kernel that the sidecars record, on 1 and 2 threads (prints);
* ``check-sidecars``: every CSV and JSON result in the folders has a sidecar that describes it.
"""
from __future__ import annotations

import csv
import datetime
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numba
import numpy as np

from hmc.observables import dhat_series
from margio.files import checkpoint_meta, source_commit, write_json, write_text
from margio.tables import SPECIES, slit_width

from ._harness import check, describe, fixed_kernel_ms, outputs


# --- copy-runs -----------------------------------------------------------------------------------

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


def copy_runs_args(p):
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--to", type=Path, default=Path("data/suspension"))
    p.add_argument("--name", nargs="*", default=None, help="folder names (default: the sources')")


def copy_runs(a):
    """Copy suspension runs into the repository's reference data (data/suspension/<name>/).

    Copies ``series.csv`` (whole records only: a run still going may be mid-record),
    ``checkpoint.npz`` (so that the run can be continued from a clean clone: copy the folder
    back and ``python -m bie suspension ... --resume``) and ``summary.json`` when there is one,
    and writes ``provenance.json``: the source folder, the strain of the last whole record and
    of the checkpoint, the run's configuration and session history (from the checkpoint), the
    commit of this checkout and the date.  The command of each run is in
    data/suspension/README.md.
    """
    names = a.name or [r.name for r in a.runs]
    if len(names) != len(a.runs):
        a.parser.error("give one --name per run")
    for src, name in zip(a.runs, names):
        prov = copy_run(src, a.to / name)
        print(f"{src} -> {a.to / name}: records to strain {prov['records_to_strain']:g}, "
              f"checkpoint at {prov['checkpoint_strain']:g}")


# --- compare-series ------------------------------------------------------------------------------

def load(run: Path):
    with open(run / "series.csv") as fh:
        r = list(csv.DictReader(fh))
    a = np.array([[float(x[k]) for k in ("strain", "capsule", "species", "x", "y", "z", "D")]
                  for x in r])
    n = int(a[:, 1].max()) + 1
    a = a[: a.shape[0] // n * n]
    return a.reshape(-1, n, 7)


def compare_series_args(p):
    p.add_argument("runs", nargs=2, type=Path)
    p.add_argument("--every", type=float, default=1.0)
    p.add_argument("--confinement", type=float, default=0.197)


def compare_series(a):
    """Differences between two suspension runs of the same start (time step, mesh, code version).

    Reads both runs' series.csv (hmc.observables columns) and prints, at their common records
    every ``--every`` strain, the largest difference of the capsule centres (x, y separately),
    of Taylor D, and d̂ of each species in both runs, with the largest y-displacement since the
    start for scale.  Used for the dt factor 1 against 0.5 check (docs/design.md, section 3.7).
    """
    H = slit_width(a.confinement)
    x, y = load(a.runs[0]), load(a.runs[1])
    ta, tb = x[:, 0, 0], y[:, 0, 0]
    sp = x[0, :, 2].astype(int)
    print("strain  max|dx|   max|dy|   max|dD|   " + "  ".join(
        f"dhat_{SPECIES[k]} (A, B)" for k in np.unique(sp)) + "   max y-displacement")
    for i, t in enumerate(ta):
        j = np.nonzero(np.abs(tb - t) < 1e-9)[0]
        if not j.size or abs(t / a.every - round(t / a.every)) > 1e-9:
            continue
        A, B = x[i], y[j[0]]
        d = [dhat_series(C[None, :, 4], sp, H)[1][0, q] for q in range(len(np.unique(sp)))
             for C in (A, B)]
        print(f"{t:6.2f}  {np.abs(A[:, 3] - B[:, 3]).max():.2e}  {np.abs(A[:, 4] - B[:, 4]).max():.2e}"
              f"  {np.abs(A[:, 6] - B[:, 6]).max():.2e}   "
              + "  ".join(f"{d[2 * q]:.5f} {d[2 * q + 1]:.5f}" for q in range(len(d) // 2))
              + f"   {np.abs(A[:, 4] - x[0, :, 4]).max():.3f}")


# --- soak ----------------------------------------------------------------------------------------

def sample(pid: int) -> dict | None:
    """RSS (MiB), open fds and threads of a running process, or None once it is gone."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
        fds = len(os.listdir(f"/proc/{pid}/fd"))
    except (FileNotFoundError, ProcessLookupError):
        return None
    fields = dict(line.split(":", 1) for line in status.splitlines() if ":" in line)
    return {"rss_mib": int(fields["VmRSS"].split()[0]) / 1024, "fds": fds,
            "threads": int(fields["Threads"].strip())}


def summarise(rows, lines, command, code, wall) -> dict:
    rss = [r["rss_mib"] for r in rows]
    q = max(len(rss) // 4, 1)
    base = max(rss[:q]) if rss else float("nan")
    tail = rss[q:] or rss
    from margio.files import source_commit

    return {
        "command": command, "commit": source_commit(), "exit_code": code, "wall_s": round(wall, 1), "samples": len(rows),
        "rss_mib_first_quarter_max": round(base, 1), "rss_mib_max": round(max(rss), 1) if rss else None,
        "rss_mib_last": round(rss[-1], 1) if rss else None,
        "rss_growth_after_first_quarter_mib": round(max(tail) - base, 1) if rss else None,
        "rss_growth_after_first_quarter_percent": round(100 * (max(tail) / base - 1), 2) if rss else None,
        "fds_min": min(r["fds"] for r in rows) if rows else None,
        "fds_max": max(r["fds"] for r in rows) if rows else None,
        "threads_max": max(r["threads"] for r in rows) if rows else None,
        "progress_lines": len(lines), "first_line": lines[0] if lines else None,
        "last_line": lines[-1] if lines else None,
    }


def soak_args(p):
    p.add_argument("--out", required=True, type=Path, help="folder for samples.csv, stderr.log, summary.json")
    p.add_argument("--every", type=float, default=5.0, help="seconds between samples")
    p.add_argument("command", nargs="...", help="-- COMMAND ...")


def soak(a):
    """Soak of a long command: its memory, open files and progress lines sampled to the end.

        python -m benchmarks tools soak --out data/benchmarks/soak/hmc -- python -m hmc run ...

    Runs the command after ``--`` and every ``--every`` s reads from /proc its resident memory
    (VmRSS), open file descriptors and threads.  Writes ``OUT/samples.csv`` (t_s, rss_mib, fds,
    threads; a row at every sample, so a killed soak keeps its samples; SIGTERM or Ctrl-C of the
    soak is passed on to the command, and the summary still written), ``OUT/stderr.log`` (the
    command's stderr: its progress lines) and ``OUT/summary.json``: the command, the commit,
    exit code, wall time, the samples' RSS at the end of the first quarter, its maximum and
    last value, and its growth over the last three quarters (MiB and %), the fds' range, the
    number of progress lines and the first and last of them.  A flat run has a growth near 0
    and one fd count throughout (files opened and closed by the run come and go between
    samples).  The soak exits with the command's exit code.
    """
    cmd = a.command[1:] if a.command[:1] == ["--"] else a.command
    if not cmd:
        a.parser.error("give the command after --")
    a.out.mkdir(parents=True, exist_ok=True)
    log = a.out / "stderr.log"
    t0 = time.perf_counter()
    rows = []
    with open(log, "w") as err, open(a.out / "samples.csv", "w") as table:
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err)

        def forward(signum, frame):       # a stop of the soak stops the command, which ends cleanly
            proc.send_signal(signum)

        signal.signal(signal.SIGTERM, forward)
        signal.signal(signal.SIGINT, forward)
        table.write("t_s,rss_mib,fds,threads\n")
        while proc.poll() is None:
            s = sample(proc.pid)
            if s is not None:
                rows.append({"t_s": round(time.perf_counter() - t0, 2), **s})
                table.write(",".join(str(v) for v in rows[-1].values()) + "\n")
                table.flush()            # the samples so far survive a kill of the soak
            time.sleep(a.every)
    wall = time.perf_counter() - t0
    lines = [x for x in log.read_text().splitlines() if x.strip()]
    out = summarise(rows, lines, " ".join(cmd), proc.returncode, wall)
    (a.out / "summary.json").write_text(json.dumps(out, indent=1) + "\n")
    describe(a.out / "samples.csv")
    describe(a.out / "summary.json")
    print(json.dumps(out, indent=1))
    sys.exit(proc.returncode)


# --- machine-speed -------------------------------------------------------------------------------

def machine_speed(a):
    """The machine's own speed: one fixed kernel, to read other timings against.

    All-pairs Stokeslet point forces of 3888 random nodes (the node count of 24 nsub-2
    capsules), ``bie._kernels.stokeslet_point_forces``, on 1 and 2 threads, the least of 10
    calls after JIT.  On the project's 2-core machine it read 28–47 ms (1 thread) and 16–31 ms
    (2 threads) within one hour with nothing else running: timings of different batches are
    not comparable, so compare codes in one batch, alternated.  Every benchmark's sidecar
    records this kernel at its start and end (least of 5 calls).
    """
    for threads in sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)}):
        print(f"machine speed: all-pairs point forces of 3888 nodes, {threads} thread(s): "
              f"{fixed_kernel_ms(threads):.1f} ms (least of 10)")


# --- check-sidecars ------------------------------------------------------------------------------

def check_sidecars_args(p):
    p.add_argument("folders", nargs="+", type=Path, help="folders of results (e.g. data/benchmarks)")


def check_sidecars(a):
    """Every CSV and JSON result under the folders has its sidecar ``FILE.json``, and the sidecar
    describes the file as it is (name, sha256, rows and columns; a format-1 ``runs`` list whose
    entries name command, commit, start, wall time, threads, machine and versions, "unknown"
    where not recorded).  Prints each problem; exits 1 if there is one.
    """
    files = [f for folder in a.folders for f in outputs(folder)]
    problems = [p for f in files for p in check(f)]
    for p in problems:
        print(p)
    if problems:
        raise SystemExit(f"check-sidecars: {len(problems)} problem(s) in {len(files)} files")
    print(f"check-sidecars: {len(files)} files, each described by its sidecar")


def _none(p):
    """A command without options."""


#: name → (arguments, command, one line of help)
COMMANDS = {
    "copy-runs": (copy_runs_args, copy_runs, "suspension runs into data/suspension/ with provenance.json"),
    "compare-series": (compare_series_args, compare_series,
                       "two suspension runs of one start: centre, D and d̂ differences (prints)"),
    "soak": (soak_args, soak, "a long command's memory, open files and progress lines to its end"),
    "machine-speed": (_none, machine_speed, "the fixed kernel on 1 and 2 threads, to read timings "
                      "against (prints)"),
    "check-sidecars": (check_sidecars_args, check_sidecars,
                       "every CSV/JSON result in the folders has a sidecar that matches it"),
}
