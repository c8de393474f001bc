"""Worker processes for the stages that simulate robots in parallel.

Each worker steps its own batch of robots, and the stance MPC's batched matrix products go
through BLAS. With as many workers as cores, a multithreaded BLAS in every worker runs more
threads than cores: measured on 2 cores, two rollout workers together ran at 8.4x real time
with OpenBLAS's default threads and at 27.8x with one thread each (one worker alone: 16-18x).
So a pool of several workers gives each one BLAS thread.
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor


def one_blas_thread() -> None:
    """Limit this process's BLAS (and OpenMP) thread pools to one thread: the libraries
    loaded already through threadpoolctl, those loaded later (a spawned worker of
    ``python -m`` has not imported numpy yet when this runs) through the environment
    variables they read when they load."""
    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[name] = "1"
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)


def worker_pool(workers: int) -> ProcessPoolExecutor:
    """``workers`` spawned processes; with more than one, each runs one BLAS thread."""
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=one_blas_thread if workers > 1 else None)
