"""Stopping a command-line run by a signal once it is under way: SIGTERM (a batch system's time
limit) or SIGINT (Ctrl-C), once its first checkpoint exists or after a fixed time."""
import os
import signal
import subprocess
import sys
import time

from tests.hmc._signals import ctrl_c_as_at_a_terminal


def signal_run(args, sig, checkpoint=None, after: float = 0.0, wait: float = 120.0) -> tuple[int, str]:
    """Run ``python -m bie ARGS`` on one thread and send ``sig`` once ``checkpoint`` exists (or
    ``after`` seconds in, while it still runs); return its exit code and stderr."""
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    p = subprocess.Popen([sys.executable, "-m", "bie", *args], stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True, env=env,
                         preexec_fn=ctrl_c_as_at_a_terminal if sig == signal.SIGINT else None)
    t0 = time.time()
    if checkpoint is not None:
        while not checkpoint.exists() and time.time() - t0 < wait and p.poll() is None:
            time.sleep(0.05)
        assert checkpoint.exists(), p.stderr.read() if p.poll() is not None else "no checkpoint"
    else:
        time.sleep(after)
        assert p.poll() is None, p.stderr.read()
    p.send_signal(sig)
    err = p.communicate(timeout=60)[1]
    return p.returncode, err


def terminate_after_checkpoint(args, checkpoint, wait: float = 120.0) -> str:
    """SIGTERM once ``checkpoint`` exists; return stderr after asserting the exit of a terminated
    run (143) and its one line."""
    code, err = signal_run(args, signal.SIGTERM, checkpoint, wait=wait)
    assert code == 143, err
    assert "stopped: terminated by signal" in err.strip().splitlines()[-1], err
    return err


def interrupt(args, checkpoint=None, after: float = 0.0) -> str:
    """SIGINT (Ctrl-C) once ``checkpoint`` exists or ``after`` seconds in; return the one line it
    printed after asserting exit 130 and that line."""
    code, err = signal_run(args, signal.SIGINT, checkpoint, after)
    assert code == 130, err
    lines = [x for x in err.strip().splitlines() if x]
    assert lines and "interrupted (Ctrl-C)" in lines[-1], err
    return lines[-1]
