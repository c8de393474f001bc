"""Worker processes for the stages that run many independent jobs (one terrain each).

Each worker steps its own batch of robots, and the stance MPC's batched matrix products go
through BLAS. With as many workers as cores, a multithreaded BLAS in every worker runs more
threads than cores: measured on 2 cores, two rollout workers together ran at 8.4x real time
with OpenBLAS's default threads and at 27.8x with one thread each (one worker alone: 16-18x).
So every worker runs one BLAS thread, in a pool of any size and on a Dask cluster: the
trajectories are then the same bytes whatever the worker count (a multithreaded BLAS sums
in another order), which the rollouts' resume key relies on.

:func:`run_jobs` runs jobs on the local pool, or, given a scheduler address, on a Dask
cluster (``distributed``): the same function on the same arguments, so the files the jobs
write are the same bytes either way. The address is Dask's own setting,
:func:`scheduler_address`: ``DASK_SCHEDULER_ADDRESS=tcp://host:8786 dvc repro`` sends every
stage that has jobs to that cluster. It is where the work runs, not what it computes, so it
is no parameter of the pipeline: switching it leaves every stage up to date.

An interrupt (Ctrl-C, or SIGTERM from a scheduler or ``kill``) stops the workers and raises
:class:`Interrupted`, with the results that came back before it; the workers ignore Ctrl-C
themselves, so the terminal shows one line from the stage instead of a traceback per worker.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from contextlib import contextmanager, suppress
from typing import Any


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity; all of them off Linux)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def scheduler_address() -> str | None:
    """The Dask scheduler the stages send their jobs to, or None for local processes: Dask's
    ``scheduler-address`` setting, which the environment variable ``DASK_SCHEDULER_ADDRESS``
    or a Dask config file (``~/.config/dask/*.yaml``) sets."""
    import dask.config

    address = dask.config.get("scheduler-address", None)
    return str(address) if address else None


class Interrupted(Exception):
    """The run was interrupted (SIGINT or SIGTERM); ``done`` results had come back."""

    def __init__(self, done: int, total: int, signum: int):
        super().__init__(f"interrupted by {signal.Signals(signum).name} after {done} of "
                         f"{total} jobs")
        self.done, self.total, self.signum = done, total, signum


def one_blas_thread() -> None:
    """Limit this process's BLAS (and OpenMP) thread pools to one thread: the libraries
    loaded already through threadpoolctl, those loaded later (a spawned worker of
    ``python -m`` has not imported numpy yet when this runs) through the environment
    variables they read when they load."""
    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[name] = "1"
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)


def _pool_worker() -> None:
    """A local worker's start: one BLAS thread; Ctrl-C is the parent's to handle (it stops
    the workers)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    one_blas_thread()


def worker_pool(workers: int) -> ProcessPoolExecutor:
    """``workers`` spawned processes, each running one BLAS thread."""
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_pool_worker)


@contextmanager
def _signals_raise() -> Iterator[None]:
    """SIGINT and SIGTERM raise :class:`KeyboardInterrupt` carrying the signal number."""

    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt(signum)

    previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, old in previous.items():
            signal.signal(s, old)


def _signum(interrupt: KeyboardInterrupt) -> int:
    return interrupt.args[0] if interrupt.args and isinstance(interrupt.args[0], int) \
        else int(signal.SIGINT)


def run_jobs(function: Callable[[Any], Any], jobs: Sequence[Any], workers: int,
             scheduler: str | None = None) -> Iterator[Any]:
    """``function(job)`` for every job, results in the order they finish: on ``workers``
    local processes, or on the Dask cluster at ``scheduler`` (``tcp://host:8786``). On an
    interrupt the workers are stopped and :class:`Interrupted` is raised."""
    if scheduler:
        yield from _dask_jobs(function, jobs, scheduler)
        return
    done = 0
    pool = worker_pool(workers)
    try:
        with _signals_raise():
            pending = {pool.submit(function, job) for job in jobs}
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in finished:
                    result = future.result()
                    done += 1
                    yield result
    except KeyboardInterrupt as interrupt:
        _stop(pool)
        raise Interrupted(done, len(jobs), _signum(interrupt)) from None
    except BaseException:
        _stop(pool)
        raise
    pool.shutdown()


def _stop(pool: ProcessPoolExecutor, timeout_s: float = 5.0) -> None:
    """Cancel what has not started and end the workers now (their jobs write atomically,
    so a job cut short leaves no file). When this returns, no worker runs any more: a stage
    that then counts the files on disk counts what is kept.

    The workers are reaped by :mod:`multiprocessing` itself (``active_children``), never
    by another ``waitpid``: a worker reaped behind its back looks alive to it forever, and
    the pool's manager thread would then wait for it without end."""
    import psutil

    workers = multiprocessing.active_children()  # the pool's (not the resource tracker)
    descendants = []
    for worker in workers:
        with suppress(psutil.NoSuchProcess):
            descendants += psutil.Process(worker.pid).children(recursive=True)
    pool.shutdown(wait=False, cancel_futures=True)
    for worker in workers:
        worker.terminate()
    deadline = time.monotonic() + timeout_s
    while multiprocessing.active_children() and time.monotonic() < deadline:
        time.sleep(0.02)
    for worker in multiprocessing.active_children():
        worker.kill()
        worker.join()
    for child in descendants:  # a worker's own children, if any (not ours to reap)
        with suppress(psutil.NoSuchProcess):
            child.kill()


def _dask_jobs(function: Callable[[Any], Any], jobs: Sequence[Any],
               scheduler: str) -> Iterator[Any]:
    from distributed import Client, as_completed

    with Client(scheduler) as client:
        client.run(one_blas_thread)  # as the local pool's workers: one BLAS thread each
        futures = client.map(function, list(jobs), pure=False)
        done = 0
        try:
            with _signals_raise():
                for future in as_completed(futures):
                    result = future.result()
                    done += 1
                    yield result
        except KeyboardInterrupt as interrupt:
            client.cancel(futures)
            raise Interrupted(done, len(jobs), _signum(interrupt)) from None
