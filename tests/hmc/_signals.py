"""Interrupting a running ``python -m hmc`` command as Ctrl-C would (SIGINT)."""
import signal
import subprocess
import sys
import time

import pytest


def ctrl_c_as_at_a_terminal():
    """In the child before exec: SIGINT to its default, as a terminal's foreground job has it (a job
    started in the background by a non-interactive shell, e.g. a CI runner's, inherits SIGINT
    ignored, and Python then never turns it into KeyboardInterrupt)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def interrupt_while_running(args, after: float = 8.0, wait: float = 30.0):
    """Run ``python -m hmc ARGS``, send SIGINT ``after`` seconds into it (it must still be
    running), and return (exit code, stderr, seconds from SIGINT to exit); fail if it has not
    stopped ``wait`` seconds after the signal."""
    p = subprocess.Popen([sys.executable, "-m", "hmc", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, preexec_fn=ctrl_c_as_at_a_terminal)
    time.sleep(after)
    assert p.poll() is None, p.communicate()[1]
    sent = time.monotonic()
    p.send_signal(signal.SIGINT)
    try:
        _, err = p.communicate(timeout=wait)
    except subprocess.TimeoutExpired:
        p.kill()
        p.communicate()
        pytest.fail(f"python -m hmc {args[0]} did not stop within {wait:g} s of SIGINT")
    return p.returncode, err, time.monotonic() - sent
