"""Trainings side by side or one at a time: training and scoring throughput of each model
as one process on every core's thread against one process per core of one thread each.

    python benchmarks/bench_side_by_side.py [--seconds 8] [--cores 2]

The stages that train several models (ablation, protocols, study, scaling) choose between
(a) one training after another, each on ``cores`` torch threads, and (b) ``cores``
trainings at once, one thread each. Both are measured here in the same run, on the same
network (the conf/ models, channels-last, deterministic algorithms as the trainer runs them),
training with Adam on random 32 x 32 patches in batches of 256, then scoring in inference
mode: for (a) the samples per second of the one process, for (b) the sum over the processes
running at once. Printed and written to ``reports/benchmarks/side_by_side.json``: each, and
their ratio (b / a; above 1, side by side is faster per machine).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "reports" / "benchmarks" / "side_by_side.json"
MODELS = ("baseline", "improved")


def _throughput(job: tuple[str, int, float, Any]) -> dict[str, float]:
    """Samples per second training, then scoring, of model ``name`` on ``threads`` threads
    for ``seconds`` each; waits at ``barrier`` so that side-by-side runs start together."""
    name, threads, seconds, barrier = job
    import torch
    from omegaconf import OmegaConf

    from quadtrav.train.config import model_config
    from quadtrav.train.model import build_cnn

    torch.set_num_threads(threads)
    torch.use_deterministic_algorithms(True)
    torch.manual_seed(0)
    cfg = OmegaConf.load(ROOT / "params.yaml")
    model = build_cnn(model_config(cfg, name).architecture())
    optimizer = torch.optim.Adam(model.parameters())
    x = torch.randn(256, 32, 32)
    y = torch.randint(0, 2, (256,))

    def step() -> None:
        optimizer.zero_grad()
        torch.nn.functional.cross_entropy(model(x), y).backward()
        optimizer.step()

    step()  # warm-up
    if barrier is not None:
        barrier.wait()
    done, began = 0, time.perf_counter()
    while time.perf_counter() - began < seconds:
        step()
        done += len(x)
    train = done / (time.perf_counter() - began)
    model.eval()
    with torch.inference_mode():
        model(x)
        if barrier is not None:
            barrier.wait()
        done, began = 0, time.perf_counter()
        while time.perf_counter() - began < seconds:
            model(x)
            done += len(x)
    return {"train": train, "score": done / (time.perf_counter() - began)}


def measure(name: str, cores: int, seconds: float) -> dict[str, Any]:
    context = multiprocessing.get_context("spawn")
    with context.Pool(1) as pool:  # (a) one process, every core's thread
        alone = pool.map(_throughput, [(name, cores, seconds, None)])[0]
    manager = context.Manager()
    barrier = manager.Barrier(cores)
    with context.Pool(cores) as pool:  # (b) one process per core, one thread each
        each = pool.map(_throughput, [(name, 1, seconds, barrier)] * cores)
    manager.shutdown()
    together = {k: sum(run[k] for run in each) for k in ("train", "score")}
    return {f"one_process_{cores}_threads": {k: round(v) for k, v in alone.items()},
            f"{cores}_processes_1_thread": {k: round(v) for k, v in together.items()},
            "ratio": {k: round(together[k] / alone[k], 2) for k in ("train", "score")}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=8.0)
    parser.add_argument("--cores", type=int, default=len(os.sched_getaffinity(0)))
    args = parser.parse_args()
    results = {"cores": args.cores, "seconds": args.seconds, "unit": "samples/s",
               "models": {name: measure(name, args.cores, args.seconds) for name in MODELS}}
    for name, row in results["models"].items():
        print(f"{name}: train {row['ratio']['train']:.2f}x, score {row['ratio']['score']:.2f}x "
              f"side by side ({json.dumps(row)})")
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(results, indent=2, sort_keys=True) + "\n")
    print(f"wrote {OUT.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
