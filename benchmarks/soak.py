"""Soak of a long command: its memory, open files and progress lines sampled to the end.

    python benchmarks/soak.py --out data/benchmarks/soak/hmc -- python -m hmc run ...
    python benchmarks/soak.py --out data/benchmarks/soak/suspension --every 10 -- python -m bie suspension ...

Runs the command after ``--`` and every ``--every`` s reads from /proc its resident memory
(VmRSS), open file descriptors and threads.  Writes ``OUT/samples.csv`` (t_s, rss_mib, fds,
threads; a row at every sample, so a killed soak keeps its samples; SIGTERM or Ctrl-C of the
soak is passed on to the command, and the summary still written), ``OUT/stderr.log`` (the command's stderr: its progress lines) and ``OUT/summary.json``:
the command, the commit, exit code, wall time, the samples' RSS at the end of the first quarter, its maximum
and last value, and its growth over the last three quarters (MiB and %), the fds' range, the
number of progress lines and the first and last of them.  A flat run has a growth near 0 and
one fd count throughout (files opened and closed by the run come and go between samples).
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path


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


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", required=True, type=Path, help="folder for samples.csv, stderr.log, summary.json")
    p.add_argument("--every", type=float, default=5.0, help="seconds between samples")
    p.add_argument("command", nargs=argparse.REMAINDER, help="-- COMMAND ...")
    a = p.parse_args()
    cmd = a.command[1:] if a.command[:1] == ["--"] else a.command
    if not cmd:
        p.error("give the command after --")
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
    print(json.dumps(out, indent=1))
    sys.exit(proc.returncode)


if __name__ == "__main__":
    main()
