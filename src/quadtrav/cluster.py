"""A Dask cluster on a batch system, for the stages' jobs (:mod:`quadtrav.parallel`).

``quadtrav cluster slurm --jobs 10`` submits 10 batch jobs through ``dask-jobqueue``, each
running one single-threaded Dask worker per core, and prints the scheduler's address;
``DASK_SCHEDULER_ADDRESS=<address> dvc repro`` in another shell then sends the rollouts'
and the maps' jobs to it. The workers run this environment's Python (the same
``requirements.lock``) and must see the workspace at the same path (a shared filesystem).
"""

from __future__ import annotations

from typing import Any

from quadtrav.errors import QuadtravError

SYSTEMS = ("slurm", "pbs")


def job_queue_cluster(system: str, cores: int, memory: str, walltime: str,
                      queue: str | None = None, account: str | None = None) -> Any:
    """A ``dask_jobqueue`` cluster of ``system`` whose every job runs ``cores`` worker
    processes of one thread each (as the local pool's workers: one BLAS thread each)."""
    import dask_jobqueue

    if system not in SYSTEMS:
        raise QuadtravError("quadtrav cluster", f"unknown batch system {system!r} "
                            f"(known: {', '.join(SYSTEMS)})")
    if cores < 1:
        raise QuadtravError("--cores", f"must be at least 1, got {cores}")
    kind = {"slurm": dask_jobqueue.SLURMCluster, "pbs": dask_jobqueue.PBSCluster}[system]
    return kind(cores=cores, processes=cores, memory=memory, walltime=walltime,
                queue=queue, account=account,
                scheduler_options={"dashboard_address": ":8787"})
