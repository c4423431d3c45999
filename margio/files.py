"""Atomic file output and the one CSV number format of the project.

Every output is written to a temporary file in its own folder and renamed over
the target only once complete (``os.replace`` is atomic on POSIX), so a run that
fails or is killed leaves either the old file or none — never a partial one.

Faults of the file system are named with the file: a write that fails for want of
space or permission, or because its folder was removed, is :class:`WriteFault` ("no space
left on device writing PATH"); a file a run appends to that is deleted or replaced under it
is :class:`VanishedFile`; a checkpoint that cannot be read is :class:`DamagedFile` ("PATH is
damaged ...").  A write killed before its rename leaves a hidden temporary beside the target
(``.STEM.XXXXXXXX.SUFFIX``), which :func:`remove_stale_temporaries` clears when a run resumes.
"""
from __future__ import annotations

import contextlib
import errno
import glob
import json
import math
import os
import tempfile
import zipfile
from pathlib import Path

#: number format of every CSV the project writes (tables, figure data)
CSV_FORMAT = "%.10g"


#: what a write fault means to the user, by errno
_WRITE_FAULTS = {errno.ENOSPC: "no space left on device", errno.EDQUOT: "disk quota exceeded",
                 errno.EACCES: "permission denied", errno.EPERM: "permission denied",
                 errno.EROFS: "read-only file system",
                 errno.ENOENT: "its folder vanished (removed during the run?)"}


class WriteFault(OSError):
    """An output could not be written (no space, no permission): a failed run, exit code 1."""

    exit_code = 1


class VanishedFile(WriteFault):
    """A file a run appends to was deleted or replaced under it: what it held is lost to the run."""


class DamagedFile(ValueError):
    """An input file (a checkpoint) exists but cannot be read as what it should be."""


def write_fault(e: OSError, path) -> WriteFault | None:
    """The :class:`WriteFault` naming ``path`` for a write's OSError, or None for another error."""
    what = _WRITE_FAULTS.get(e.errno)
    # ENOENT names a vanished folder only where the folder is gone (not a writer's missing input)
    if what is None or (e.errno == errno.ENOENT and Path(path).parent.is_dir()):
        return None
    fault = WriteFault(f"{what} writing {path}")
    fault.errno = e.errno
    return fault


def read_checkpoint(path, keys=None) -> dict:
    """The arrays of a checkpoint (.npz; all, or those of ``keys`` it has), read whole; a damaged
    one (truncated, not a zip file, no ``meta`` record) is :class:`DamagedFile` naming the file
    and what to do."""
    import zlib

    import numpy as np

    advice = ("restore it from a copy, or delete it (and the run's outputs) to start afresh; "
              "--resume needs an intact checkpoint")
    try:
        with np.load(path) as z:
            if "meta" not in z.files:
                raise DamagedFile(f"{path} is damaged (no meta record: not a checkpoint): {advice}")
            return {k: z[k] for k in (z.files if keys is None else [k for k in keys if k in z.files])}
    except (DamagedFile, FileNotFoundError):
        raise
    except (zipfile.BadZipFile, EOFError, ValueError, OSError, zlib.error) as e:
        raise DamagedFile(f"{path} is damaged ({type(e).__name__}: {e}): {advice}") from None


class AppendFile:
    """A text file a long run appends to (a series), flushed after every write, that notices
    when it is deleted or replaced under the run (the rows written so far would be lost
    silently: the run would go on writing to the unlinked file): :class:`VanishedFile`."""

    def __init__(self, path, what: str = "the rows recorded so far are lost"):
        self.path, self.what = Path(path), what
        self.fh = open(self.path, "a")
        st = os.fstat(self.fh.fileno())
        self._id = (st.st_dev, st.st_ino)

    def check(self) -> None:
        """Raise :class:`VanishedFile` if the path no longer names the file opened."""
        try:
            st = os.stat(self.path)
        except FileNotFoundError:
            how = "was deleted"
        else:
            if (st.st_dev, st.st_ino) == self._id:
                return
            how = "was replaced by another file"
        raise VanishedFile(f"{self.path} {how} under the run: {self.what}")

    def write(self, text: str) -> None:
        self.check()
        try:
            self.fh.write(text)
            self.fh.flush()
        except OSError as e:
            raise (write_fault(e, self.path) or e) from e

    def close(self) -> None:
        self.fh.close()


def temporaries(path) -> list[Path]:
    """The hidden temporaries of :func:`atomic_path` for ``path`` present in its folder."""
    path = Path(path)
    if not path.parent.is_dir():
        return []
    pattern = f".{glob.escape(path.stem)}.*{glob.escape(path.suffix)}"
    return sorted(path.parent.glob(pattern))


def remove_stale_temporaries(path) -> list[Path]:
    """Remove what killed writes of ``path`` left (call only where no other process writes it,
    e.g. when a run resumes); returns the files removed."""
    gone = temporaries(path)
    for p in gone:
        with contextlib.suppress(FileNotFoundError):
            p.unlink()
    return gone


@contextlib.contextmanager
def atomic_path(path, suffix: str | None = None):
    """Yield a temporary path beside ``path``; on success rename it to ``path``.

    ``suffix``: the temporary file's suffix (default: the target's, so that
    writers that choose a format by extension — meshio, matplotlib — still do).
    On an exception the temporary file is removed and the target left as it was.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.",
                                   suffix=path.suffix if suffix is None else suffix)
    except OSError as e:
        raise (write_fault(e, path) or e) from e
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    try:
        os.chmod(tmp, 0o666 & ~umask)  # the mode of a file opened normally (mkstemp's is 0600)
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException as e:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        fault = write_fault(e, path) if isinstance(e, OSError) and not isinstance(e, WriteFault) else None
        if fault is not None:
            raise fault from e
        raise


def write_text(path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def write_json(path, data) -> None:
    """JSON, atomically; NaN/inf refused (a JSON reader would not take them)."""
    write_text(path, json.dumps(data, indent=1, allow_nan=False))


def format_number(v) -> str:
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"non-finite value {v}")
        return CSV_FORMAT % v
    return str(v)


def csv_text(path, header, rows) -> str:
    """The text of a CSV with a header row; floats in :data:`CSV_FORMAT`, non-finite refused.

    ``path`` only names the file in the messages.
    """
    header = list(header)
    lines = [",".join(header)]
    for r in rows:
        r = list(r)
        if len(r) != len(header):
            raise ValueError(f"{path}: row {r} has {len(r)} fields, the header {len(header)}")
        try:
            lines.append(",".join(format_number(float(v) if hasattr(v, "dtype") else v) for v in r))
        except ValueError as e:
            raise ValueError(f"{path}: {e} in row {r}") from None
    return "\n".join(lines) + "\n"


def write_csv(path, header, rows) -> None:
    """CSV with a header row, atomically; floats in :data:`CSV_FORMAT`, non-finite refused."""
    write_text(path, csv_text(path, header, rows))


def check_outputs(outputs: dict, inputs=()) -> None:
    """Check output paths before any work starts; raise ``ValueError`` naming the option.

    Parameters
    ----------
    outputs : dict
        Option name (e.g. ``"--out"``) → path (``None``: not requested).
    inputs : iterable of path
        Files the command reads; no output may be one of them.

    Refused: an output that is an existing directory, whose parent is an
    existing file (or otherwise cannot be created), in a folder that cannot be
    written, two options naming the same file, an output that is an input.
    Nothing is created.
    """
    seen = {}
    ins = {Path(p).resolve() for p in inputs if p is not None}
    for opt, p in outputs.items():
        if p is None:
            continue
        path = Path(p)
        if str(p) == "" or path.name in ("", ".", ".."):
            raise ValueError(f"{opt}: not a file name: {str(p)!r}")
        if path.is_dir():
            raise ValueError(f"{opt}: {path} is a directory")
        r = path.resolve()
        if r in seen:
            raise ValueError(f"{opt} and {seen[r]} name the same file {path}")
        if r in ins:
            raise ValueError(f"{opt}: {path} is also an input of the command")
        seen[r] = opt
        parent = r.parent
        while not parent.exists():
            parent = parent.parent
        if not parent.is_dir():
            raise ValueError(f"{opt}: cannot create {path}: {parent} is not a directory")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise ValueError(f"{opt}: cannot write in {parent} (permission denied)")


def checkpoint_meta(path) -> dict:
    """The JSON ``meta`` record of a checkpoint written by ``bie.solver.Solver.save`` (a
    suspension's ``checkpoint.npz``, a collision's or a shear run's ``--checkpoint``: strain,
    steps, configuration, the scene's record), without loading its state arrays."""
    return json.loads(str(read_checkpoint(path, ["meta"])["meta"]))


def source_commit(where=None) -> str | None:
    """The short commit of this source checkout (None for an installed copy or without git):
    the provenance that runs, data and benchmarks record.  ``+dirty`` is appended when a
    tracked file differs from that commit: the code that ran was not the commit's.
    ``where``: a folder of another checkout (default: this package's)."""
    import subprocess

    try:
        out = subprocess.run(["git", "-C", str(where or Path(__file__).parent), "describe", "--always",
                              "--abbrev=7", "--dirty=+dirty", "--match=NO-TAGS-USED"],
                             capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None
