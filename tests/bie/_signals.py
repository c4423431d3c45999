"""Stopping a command-line run by SIGTERM once its first checkpoint exists (the tests of
runs that must keep their state when a batch system's time limit ends them)."""
import os
import signal
import subprocess
import sys
import time


def terminate_after_checkpoint(args, checkpoint, wait: float = 120.0) -> str:
    """Run ``python -m bie ARGS`` on one thread, send SIGTERM once ``checkpoint`` exists;
    return its stderr after asserting the exit of a terminated run (143) and its one line."""
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    p = subprocess.Popen([sys.executable, "-m", "bie", *args], stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True, env=env)
    t0 = time.time()
    while not checkpoint.exists() and time.time() - t0 < wait and p.poll() is None:
        time.sleep(0.05)
    assert checkpoint.exists(), p.stderr.read() if p.poll() is not None else "no checkpoint"
    p.send_signal(signal.SIGTERM)
    err = p.communicate(timeout=60)[1]
    assert p.returncode == 143, err
    assert "stopped: terminated by signal" in err.strip().splitlines()[-1], err
    return err
