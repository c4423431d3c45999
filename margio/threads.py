"""One BLAS thread around a block of matrix products.

numpy's and scipy's OpenBLAS start a thread pool whose workers keep spinning after each call;
beside numba's threads (which own the cores) they take a core from the kernels that follow.
The slit solve (:mod:`bie.slit.grid_stokes`) and the master equation (:mod:`hmc.master`) run their
products on one BLAS thread.

``threadpoolctl.threadpool_limits`` finds the loaded libraries anew on each use (it walks the
loaded shared objects and reads their files): measured 1.2 ms a call on this 2-core machine,
up to 3.6 ms under load, against 0.02 ms for :meth:`ThreadpoolController.limit` on a
controller made once (one capsule in the slit: ~5 % of its evaluation).  The controller is
made at the first use, when numpy and scipy have loaded their BLAS.
"""
from __future__ import annotations

from threadpoolctl import ThreadpoolController

__all__ = ["one_blas_thread"]

_controller: list = []


def one_blas_thread():
    """Context manager: the BLAS libraries loaded so far run on one thread inside it."""
    if not _controller:
        _controller.append(ThreadpoolController())
    return _controller[0].limit(limits=1, user_api="blas")
