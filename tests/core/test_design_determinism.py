"""hpam design's result does not depend on BLAS threads or the engine (issue 26, point 8): the
serial engine refined on the caller's BLAS threads (the winner's alpha moved in its 9th digit,
101 against 167 solves, between 2 threads and OMP_NUM_THREADS=1 / Dask)."""

import pytest
from threadpoolctl import threadpool_limits

from hpam_core import preset
from hpam_core.infra.executors import SerialExecutor
from hpam_core.inverse import DesignProblem, StrokeTarget, design_search

PROBLEM = DesignProblem((StrokeTarget(50.0, 0.2),), base=preset("table1-a60").with_(n_joints=12))


def _run(**kw):
    s = design_search(PROBLEM, coarse=6, cache_dir=False, **kw)
    return [(c.design.to_dict(), c.margins.tolist(), c.solves, c.iterations, c.message)
            for c in s.candidates], s.solves


def test_design_is_bit_identical_for_any_blas_threads_and_engine():
    with threadpool_limits(limits=2, user_api="blas"):
        two = _run(executor=SerialExecutor())
    with threadpool_limits(limits=1, user_api="blas"):
        one = _run(executor=SerialExecutor())
    assert two == one  # bit for bit: floats compared exactly
    pytest.importorskip("distributed")
    pytest.importorskip("cryptography")
    assert _run(engine="dask", workers=1) == two
    assert _run(engine="process", workers=1) == two
