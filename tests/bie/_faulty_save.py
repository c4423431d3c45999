"""``python -m bie`` with its N-th checkpoint write cut short, for the tests of what a run keeps.

    python -m tests.bie._faulty_save hang N MARKER ARGS...   # half written, MARKER made, then waits
    python -m tests.bie._faulty_save full N MARKER ARGS...   # half written, then ENOSPC

Every checkpoint (``bie.solver.Solver.save``, shared by all scenes) is written by ``np.savez``
into the temporary file of ``margio.files.atomic_path``.  The N-th such write puts half of its
bytes there and then either waits (the test kills the process there: a kill inside a
checkpoint write) or fails as a full disk does.
"""
from __future__ import annotations

import errno
import io
import sys
import time
from pathlib import Path

import numpy as np


def main() -> int:
    mode, nth, marker, *args = sys.argv[1:]
    nth = int(nth)
    real = np.savez
    calls = [0]

    def savez(file, *a, **k):
        calls[0] += 1
        if calls[0] != nth:
            return real(file, *a, **k)
        buf = io.BytesIO()
        real(buf, *a, **k)
        data = buf.getvalue()
        file.write(data[: len(data) // 2])
        file.flush()
        if mode == "full":
            raise OSError(errno.ENOSPC, "No space left on device")
        Path(marker).write_text("inside the write\n")
        time.sleep(3600)

    np.savez = savez
    from bie.cli import main as bie_main

    return bie_main(args)


if __name__ == "__main__":
    sys.exit(main())
