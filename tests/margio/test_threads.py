"""margio.threads: one BLAS thread inside the block, the previous count after it."""
import numpy as np
import pytest
from threadpoolctl import threadpool_info

from margio.threads import one_blas_thread


def _blas_threads():
    return [p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"]


def test_one_blas_thread_limits_and_restores():
    np.dot(np.ones((4, 4)), np.ones((4, 4)))      # BLAS loaded
    before = _blas_threads()
    if not before:
        pytest.skip("no BLAS library reported by threadpoolctl")
    for _ in range(2):                            # the cached controller works more than once
        with one_blas_thread():
            assert set(_blas_threads()) == {1}
        assert _blas_threads() == before
    with pytest.raises(RuntimeError):             # restored when the block raises
        with one_blas_thread():
            raise RuntimeError("inside")
    assert _blas_threads() == before
