"""Timing and provenance of a benchmark run: a JSON sidecar beside every file it writes.

A benchmark command (``python -m benchmarks DOMAIN NAME ...``) runs inside one
:class:`Session`.  Every CSV or JSON result it writes through :func:`write_csv`,
:func:`append_rows` or :func:`describe` gets a sidecar ``NAME.EXT.json``
(:func:`sidecar_path`) that is rewritten after each write and once more when the command
ends, so a stopped benchmark leaves sidecars that say so.  The sidecar (format
:data:`FORMAT`)::

    {"format": 1, "file": "slit_speed.csv", "sha256": "...", "rows": N, "columns": [...],
     "regenerate": ["NUMBA_NUM_THREADS=2 python -m benchmarks slit kernel-speed"],
     "runs": [{"command": "NUMBA_NUM_THREADS=2 python -m benchmarks slit kernel-speed",
               "argv": [...], "cwd": "...", "commit": "<short hash>", "dirty": false,
               "started": "<ISO time, UTC>", "wall_s": ..., "status": "finished",
               "threads": {"numba": ..., "NUMBA_NUM_THREADS": ..., "OMP_NUM_THREADS": ...,
                           "cpus": ...},
               "machine": {"host": "...", "load_average": {"start": [...], "end": [...]},
                           "speed_ms": {"start": {"1": ms, "2": ms}, "end": {...},
                                        "kernel": "..."}},
               "versions": {"python": "...", "numpy": "...", "scipy": "...", "numba": "..."},
               "details": {...}}]}

``runs`` has one entry for a file the command wrote whole.  A file that keeps the rows of
earlier commands (an appended or extended CSV: ``keeps_rows``) keeps their entries and adds
its own; rows from before any sidecar are one entry whose fields are ``"unknown"``
(:data:`UNKNOWN`).  ``sha256`` and ``rows`` (data rows of a CSV) are those of the file as the
sidecar was written: a file changed since no longer matches (:func:`check`).  The sidecars of
the committed data (data/benchmarks/) were written from the provenance their README recorded:
their runs hold what was recorded (free text where it was a range or a remark, ``"unknown"``
where nothing was; ``rows_made`` where a run made some of the rows), and ``regenerate`` the
commands that make the file again.

The sidecar is ``FILE.json``, not the workflow tables' ``FILE``-without-suffix ``.json``
(:func:`margio.tables.meta_path`), because a benchmark's result may itself be JSON.
The commit is :func:`margio.files.source_commit` (``dirty``: a tracked file differed from
it) and the hash :func:`margio.tables.sha256_file`, the same that the workflow's table
sidecars (:func:`margio.tables.meta_path`) record.  The machine's speed is a fixed kernel
(:func:`fixed_kernel_ms`: all-pairs Stokeslet point forces of 3888 nodes) timed at the start
and the end on one thread and on the run's numba threads: timings of a loaded machine can be
read against it, and only timings of one batch compared.
"""
from __future__ import annotations

import contextlib
import csv
import datetime
import json
import os
import platform
import shlex
import sys
import time
from pathlib import Path

from margio.files import atomic_path, source_commit, write_json
from margio.tables import sha256_file

#: version of the sidecar layout
FORMAT = 1
#: the value of a provenance field that was not recorded
UNKNOWN = "unknown"
#: the environment variables that set the threads of numba and of OpenMP/BLAS
THREAD_VARIABLES = ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS")
#: what :func:`fixed_kernel_ms` times, as the sidecars name it
SPEED_KERNEL = ("bie._kernels.stokeslet_point_forces, all pairs of 3888 random nodes "
                "(24 nsub-2 capsules), the least of {repeat} calls after JIT")
#: calls of the fixed kernel per measurement in a session (``tools machine-speed``: 10)
SESSION_REPEAT = 5


def sidecar_path(path) -> Path:
    """The provenance sidecar of a benchmark output: ``slit_speed.csv`` → ``slit_speed.csv.json``."""
    path = Path(path)
    return path.with_name(path.name + ".json")


def fixed_kernel_ms(threads: int, repeat: int = 10) -> float:
    """The least time (ms) of ``repeat`` calls of the fixed kernel on ``threads`` threads."""
    import numba
    import numpy as np

    from bie import _kernels as K

    rng = np.random.default_rng(0)
    x = 3.0 * rng.normal(size=(3888, 3))
    f = rng.normal(size=x.shape)
    out = np.empty_like(x)
    me = np.arange(x.shape[0])
    K.stokeslet_point_forces(x, me, x, f, out)
    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    best = np.inf
    try:
        for _ in range(repeat):
            t = time.perf_counter()
            K.stokeslet_point_forces(x, me, x, f, out)
            best = min(best, time.perf_counter() - t)
    finally:
        numba.set_num_threads(before)
    return 1e3 * best


def machine_speed(repeat: int = SESSION_REPEAT) -> dict:
    """{threads: ms} of the fixed kernel on one thread and on numba's threads now."""
    import numba

    counts = sorted({1, numba.get_num_threads()})
    return {str(n): round(fixed_kernel_ms(n, repeat), 2) for n in counts}


def _versions() -> dict:
    import numba
    import numpy
    import scipy

    return {"python": platform.python_version(), "numpy": numpy.__version__,
            "scipy": scipy.__version__, "numba": numba.__version__}


def _threads() -> dict:
    import numba

    return {"numba": numba.get_num_threads(), **{v: os.environ.get(v) for v in THREAD_VARIABLES},
            "cpus": os.cpu_count()}


def _load() -> list | None:
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except OSError:
        return None


def command_line(argv) -> str:
    """The command as a shell line, with the thread variables that were set in front of it."""
    env = [f"{v}={os.environ[v]}" for v in THREAD_VARIABLES if v in os.environ]
    return " ".join(env + [shlex.join(argv)])


def unknown_run(**known) -> dict:
    """A run entry whose provenance was not recorded: every field :data:`UNKNOWN` but ``known``."""
    run = {k: UNKNOWN for k in ("command", "commit", "dirty", "started", "wall_s", "threads",
                                "machine", "versions")}
    run.update(known)
    return run


def file_facts(path) -> dict:
    """What a sidecar says of the file itself: name, sha256, and a CSV's data rows and columns."""
    path = Path(path)
    facts = {"file": path.name, "sha256": sha256_file(path)}
    if path.suffix == ".csv":
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
        facts.update(rows=max(len(rows) - 1, 0), columns=rows[0] if rows else [])
    return facts


def read_sidecar(path) -> dict | None:
    """The sidecar of ``path`` (None where there is none or it is not readable JSON)."""
    side = sidecar_path(path)
    try:
        data = json.loads(side.read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def check(path) -> list[str]:
    """What is wrong with the sidecar of ``path`` (empty: it describes the file as it is)."""
    side = read_sidecar(path)
    if side is None:
        return [f"{sidecar_path(path)}: missing or not JSON"]
    problems = []
    facts = file_facts(path)
    for key, value in facts.items():
        if side.get(key) != value:
            problems.append(f"{sidecar_path(path)}: {key} {side.get(key)!r}, the file has {value!r}")
    runs = side.get("runs")
    if side.get("format") != FORMAT or not isinstance(runs, list) or not runs:
        problems.append(f"{sidecar_path(path)}: not a format-{FORMAT} sidecar with runs")
    else:
        for i, run in enumerate(runs):
            missing = [k for k in ("command", "commit", "started", "wall_s", "threads", "machine",
                                   "versions") if k not in run]
            if missing:
                problems.append(f"{sidecar_path(path)}: run {i} lacks {missing}")
    return problems


def is_sidecar(path) -> bool:
    """A sidecar is ``FILE.json`` beside the ``FILE`` it describes."""
    path = Path(path)
    return path.name.endswith(".json") and (path.parent / path.name[: -len(".json")]).is_file()


def outputs(folder) -> list[Path]:
    """The CSV and JSON results under ``folder`` (every one of them should have a sidecar)."""
    return sorted(p for p in Path(folder).rglob("*") if p.is_file() and p.suffix in (".csv", ".json")
                  and not is_sidecar(p))


class Session:
    """One benchmark command: its provenance, and the sidecars of the files it writes.

    Parameters
    ----------
    argv : list of str
        The command as typed (``["python", "-m", "benchmarks", ...]``).
    speed : bool
        Time the fixed kernel (:func:`machine_speed`) at the start and at the end.
    """

    def __init__(self, argv, speed: bool = True):
        commit = source_commit()
        self.argv = [str(a) for a in argv]
        self.cwd = os.getcwd()
        self.command = command_line(self.argv)
        self.commit = commit.removesuffix("+dirty") if commit else None
        self.dirty = None if commit is None else commit.endswith("+dirty")
        self.started = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
        self.speed = speed
        self._t0 = time.perf_counter()
        self.load = {"start": _load(), "end": None}
        self.speed_ms = {"start": machine_speed() if speed else None, "end": None}
        self.status = "running"
        self.wall_s = None
        self._files: dict[Path, dict] = {}
        self._versions = _versions()

    def run(self, details=None) -> dict:
        """This command's entry in a sidecar's ``runs``."""
        machine = {"host": platform.node(), "load_average": dict(self.load),
                   "speed_ms": {**self.speed_ms, "kernel": SPEED_KERNEL.format(repeat=SESSION_REPEAT)}
                   if self.speed else "not measured (--no-machine-speed)"}
        entry = {"command": self.command, "argv": self.argv, "cwd": self.cwd,
                 "commit": self.commit, "dirty": self.dirty, "started": self.started,
                 "wall_s": round(self.wall_s if self.wall_s is not None
                                 else time.perf_counter() - self._t0, 3),
                 "status": self.status, "threads": _threads(), "machine": machine,
                 "versions": self._versions}
        if details:
            entry["details"] = details
        return entry

    def before_write(self, path, keeps_rows: bool = False) -> None:
        """Note what the file held before this command first writes it.

        ``keeps_rows``: the command keeps the file's earlier rows (it appends, or rewrites
        them with its own): their runs stay in the sidecar.
        """
        path = Path(path).resolve()
        if path in self._files:
            return
        earlier, again = [], []
        if keeps_rows and path.is_file():
            side = read_sidecar(path)
            if side is not None and isinstance(side.get("runs"), list):
                earlier = list(side["runs"])
                again = list(side.get("regenerate") or [])
                if side.get("sha256") != sha256_file(path):
                    earlier.append(unknown_run(note="the file changed after the runs above wrote it"))
            else:
                earlier = [unknown_run(note="rows written before the file had a sidecar")]
        self._files[path] = {"earlier": earlier, "regenerate": again, "details": None}

    def wrote(self, path, details=None) -> None:
        """(Re)write the sidecar of a file this command has just written."""
        path = Path(path).resolve()
        self.before_write(path)
        entry = self._files[path]
        if details is not None:
            entry["details"] = details
        this = self.run(entry["details"])
        # the commands that make the file again: the earlier runs' and this one's
        again = entry["regenerate"] + [c for c in [this["command"]] if c not in entry["regenerate"]]
        side = {"format": FORMAT, **file_facts(path), "regenerate": again,
                "runs": entry["earlier"] + [this]}
        write_json(sidecar_path(path), side)

    def close(self, status: str = "finished") -> None:
        """The command has ended: its wall time, the end's load and speed into every sidecar."""
        self.wall_s = time.perf_counter() - self._t0
        self.status = status
        self.load["end"] = _load()
        if self.speed:
            try:
                self.speed_ms["end"] = machine_speed()
            except Exception as e:        # a failed benchmark must still close its sidecars
                self.speed_ms["end"] = f"not measured: {e}"
        for path in self._files:
            if path.is_file():
                self.wrote(path)
        print(f"# {self.summary()}", file=sys.stderr, flush=True)

    def summary(self) -> str:
        """One line of provenance for the log (printed at the start and the end)."""
        speed = self.speed_ms["end"] if self.speed_ms["end"] is not None else self.speed_ms["start"]
        return (f"benchmark {self.status}: commit {self.commit}{'+dirty' if self.dirty else ''}, "
                f"numba threads {_threads()['numba']}, load {_load()}, machine speed "
                + (", ".join(f"{v} ms on {k}" for k, v in speed.items()) if isinstance(speed, dict)
                   else "not measured")
                + (f", wall {self.wall_s:.1f} s" if self.wall_s is not None else ""))


_current: list[Session] = []


def current() -> Session:
    """The session of the running command (one without a machine speed where none was opened)."""
    if not _current:
        _current.append(Session(sys.argv, speed=False))
    return _current[-1]


@contextlib.contextmanager
def session(argv, speed: bool = True):
    """Run a benchmark command inside a :class:`Session`; its sidecars are closed however it ends."""
    s = Session(argv, speed)
    _current.append(s)
    print(f"# {s.summary()}", file=sys.stderr, flush=True)
    status = "finished"
    try:
        yield s
    except SystemExit as e:
        if e.code not in (None, 0):
            status = f"exited {e.code}"
        raise
    except KeyboardInterrupt:
        status = "interrupted"
        raise
    except BaseException as e:
        status = f"failed: {type(e).__name__}: {e}"[:300]
        raise
    finally:
        _current.remove(s)
        s.close(status)


def write_csv(path, rows, fields=None, *, keeps_rows: bool = False, details=None) -> None:
    """Write a list of dicts as CSV (columns ``fields``, default the first row's), atomically,
    creating the folder; then its sidecar.

    ``keeps_rows``: ``rows`` include rows of earlier commands read from this file (their
    runs stay in the sidecar).  ``details``: benchmark-specific provenance for the sidecar.
    """
    s = current()
    s.before_write(path, keeps_rows)
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(fields or rows[0]))
        w.writeheader()
        w.writerows(rows)
    s.wrote(path, details)
    print(f"wrote {path}")


def append_rows(path, rows, fields) -> None:
    """Append rows to a CSV (the header first where the file is new); then its sidecar.  A
    killed command keeps the rows appended so far.  Rows with a column the file's header lacks
    make the file again with both headers' columns (the earlier rows' new cells empty), so that
    no row stands shifted against the header."""
    path = Path(path)
    s = current()
    s.before_write(path, keeps_rows=True)
    path.parent.mkdir(parents=True, exist_ok=True)
    fields = list(fields)
    header = None
    if path.is_file():
        with open(path, newline="") as fh:
            header = next(csv.reader(fh), None)
    if header and not set(fields) <= set(header):
        with open(path, newline="") as fh:
            old = list(csv.DictReader(fh))
        union = header + [f for f in fields if f not in header]
        with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=union)
            w.writeheader()
            w.writerows(old + list(rows))
    else:
        with open(path, "a", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=header or fields)
            if not header:
                w.writeheader()
            w.writerows(rows)
            fh.flush()
    s.wrote(path)


def describe(path, details=None) -> None:
    """The sidecar of a file the command wrote by other means (a JSON result, a CSV written
    as it went)."""
    s = current()
    s.before_write(path)
    s.wrote(path, details)
