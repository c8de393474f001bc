"""The local worker pool under a stop: once :class:`Interrupted` is raised, no worker runs,
so what a stage then counts on disk is what is kept."""

from __future__ import annotations

import multiprocessing
import os
import random
import signal
import threading
import time
from pathlib import Path

import pytest

from quadtrav.atomic import write_text
from quadtrav.parallel import Interrupted, run_jobs


def write_after(job: tuple[str, float]) -> str:
    """Sleep, then write one file atomically (as every stage's job does)."""
    path, seconds = job
    time.sleep(seconds)
    write_text(Path(path), "done\n")
    return path


def _files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if not p.name.startswith("."))


@pytest.mark.parametrize("attempt", range(6))
def test_a_stop_while_workers_write_leaves_nothing_running(tmp_path: Path, attempt: int):
    # jobs finishing every few milliseconds on two workers: the signal lands while one of
    # them is writing or about to, the race a stop line's count must not lose
    rng = random.Random(attempt)
    jobs = [(str(tmp_path / f"{i:03d}.txt"), rng.uniform(0.005, 0.03)) for i in range(400)]
    received: list[str] = []
    stopper = threading.Timer(rng.uniform(1.5, 2.5),
                              lambda: os.kill(os.getpid(), signal.SIGTERM))
    with pytest.raises(Interrupted) as stop:
        stopper.start()
        for path in run_jobs(write_after, jobs, 2):
            received.append(path)
    stopper.join()
    assert stop.value.signum == signal.SIGTERM and stop.value.done == len(received)
    assert not multiprocessing.active_children()  # every worker ended and reaped
    counted = _files(tmp_path)
    time.sleep(0.3)
    assert _files(tmp_path) == counted  # nothing finished writing after the stop
    assert len(received) <= len(counted) < len(jobs)
    assert all(Path(p).read_text() == "done\n" for p in received)


def test_the_pool_runs_every_job_once_without_a_stop(tmp_path: Path):
    jobs = [(str(tmp_path / f"{i}.txt"), 0.0) for i in range(8)]
    assert sorted(run_jobs(write_after, jobs, 2)) == sorted(path for path, _ in jobs)
    assert not multiprocessing.active_children()
