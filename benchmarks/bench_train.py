"""Training throughput of the real pipeline against a plain PyTorch loop, and peak memory of
training at paper scale, for the baseline and the improved model (configs from conf/).

    python benchmarks/bench_train.py [--threads 2] [--samples 350000] [--batches 40]

Throughput: the same network, from the same initial weights, trained (a) through the
stage's pipeline, PatchDataModule over a float16 PatchSet file plus Lightning's
``Trainer.fit`` (deterministic, as the stage runs it), and (b) on float32 tensors already in
memory with a bare ``zero_grad / forward / backward / step`` loop. Both run the same number
of batches in this process, twice each, interleaved; the better of each is kept. Printed:
samples/s of each and their ratio (pipeline / plain; 1.0 = no overhead). Before and after
the model's channels-last layout: the plain loop again with the weights in torch's default
NCHW layout, and the speed-up.

Memory: a synthetic PatchSet of ``--samples`` 32 x 32 float16 patches (train60 scale) and a
validation set a quarter of that size are written to a temporary folder (or
``data/datasets/train60.npz`` and ``val.npz`` are used with ``--real`` when they exist);
then one fresh process per model loads them as the stage does and trains ``--batches``
batches and validates ``--batches`` batches. Printed: peak RSS of that process
(``ru_maxrss``) and the RSS after imports and after loading the data.
"""

from __future__ import annotations

import argparse
import json
import logging
import resource
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

MODELS = ("baseline", "improved")


def synthetic_patchset(path: Path, n: int, patch: int, seed: int) -> None:
    """A PatchSet file of n separable patches (written uncompressed: deflating 0.7 GB takes
    minutes and changes nothing of what is measured; PatchSet.load reads either)."""
    rng = np.random.default_rng(seed)
    patches = np.empty((n, patch, patch), dtype=np.float16)
    label = (rng.random(n) < 0.65).astype(np.int8)  # ~65% traversable, like IDSIA's data
    chunk = 20_000
    for start in range(0, n, chunk):
        stop = min(start + chunk, n)
        block = rng.normal(0.0, 0.02, size=(stop - start, patch, patch)).astype(np.float32)
        steps = label[start:stop] == 0
        block[steps, :, patch // 2:] += 0.25
        patches[start:stop] = block
    meta = json.dumps({"set": path.stem, "terrains": ["synthetic"], "families": ["synthetic"]})
    np.savez(path, patches=patches, label=label, own=label, p=label.astype(np.float32),
             walks=np.ones(n, np.int16), advancement=np.zeros(n, np.float32),
             terrain=np.zeros(n, np.int16), family=np.zeros(n, np.int16),
             pose=np.zeros((n, 3), np.float32), meta=np.array(meta))


def model_setup(name: str):
    from quadtrav.config import compose
    from quadtrav.train.config import model_config, train_config

    cfg = compose(["dataset.patch.size=32"])
    return model_config(cfg, name, "conf"), train_config(cfg, "conf")


WARMUP = 5  # batches left out of every rate: first-call costs, not steady training


def pipeline_rate(name: str, train_file: Path, val_file: Path, batches: int, seed: int) -> float:
    """Samples/s of training batches through PatchDataModule + Lightning Trainer.fit."""
    import lightning as L
    from lightning.pytorch.callbacks import Callback

    class BatchClock(Callback):
        def __init__(self):
            self.ends: list[float] = []
            self.samples: list[int] = []

        def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx):
            self.ends.append(time.perf_counter())
            self.samples.append(len(batch[1]))

    from quadtrav.train.data import PatchDataModule
    from quadtrav.train.model import build_cnn
    from quadtrav.train.module import TraversabilityModule

    cfg, train = model_setup(name)
    datamodule = PatchDataModule(train_file, val_file, train.batch_size, seed, cfg.patch_size)
    L.seed_everything(seed, verbose=False)
    module = TraversabilityModule(build_cnn(cfg.architecture()), cfg.optimizer)
    clock = BatchClock()
    trainer = L.Trainer(max_epochs=1, limit_train_batches=WARMUP + batches, limit_val_batches=1,
                        accelerator="cpu", devices=1, deterministic=True, logger=False,
                        callbacks=[clock], enable_checkpointing=False,
                        num_sanity_val_steps=0, enable_progress_bar=False,
                        enable_model_summary=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        trainer.fit(module, datamodule=datamodule)
    return sum(clock.samples[WARMUP:]) / (clock.ends[-1] - clock.ends[WARMUP - 1])


def plain_rate(name: str, patches, labels, batches: int, seed: int,
               layout: str = "channels_last") -> float:
    """Samples/s of the same network on preloaded float32 tensors with a bare loop; with
    ``layout="contiguous"`` its weights are turned back to torch's default NCHW layout (the
    model before it was built channels-last)."""
    import torch
    import torch.nn.functional as F

    from quadtrav.train.model import build_cnn
    from quadtrav.train.module import make_optimizer

    cfg, train = model_setup(name)
    torch.manual_seed(seed)
    net = build_cnn(cfg.architecture()).train()
    if layout == "contiguous":
        net = net.to(memory_format=torch.contiguous_format)
    optimizer = make_optimizer(net.parameters(), cfg.optimizer)
    order = torch.randperm(len(labels), generator=torch.Generator().manual_seed(seed))
    started = 0.0
    for b in range(WARMUP + batches):
        if b == WARMUP:
            started = time.perf_counter()
        index = order[b * train.batch_size:(b + 1) * train.batch_size]
        optimizer.zero_grad()
        loss = F.cross_entropy(net(patches[index]), labels[index])
        loss.backward()
        optimizer.step()
    return batches * train.batch_size / (time.perf_counter() - started)


def throughput(args, tmp: Path) -> None:
    import torch

    torch.set_num_threads(args.threads)
    n = args.throughput_samples
    train_file, val_file = tmp / "speed_train.npz", tmp / "speed_val.npz"
    synthetic_patchset(train_file, n, 32, seed=1)
    synthetic_patchset(val_file, 2_000, 32, seed=2)
    from quadtrav.train.patches import load_patches

    data = load_patches(train_file)
    patches = data.patches.float().unsqueeze(1)  # the plain loop gets float32, in memory
    labels = data.labels
    print(f"throughput, {args.threads} thread(s), batch 256, 32 x 32 patches, "
          f"{args.speed_batches} batches per measurement, best of 2 interleaved:")
    for name in MODELS:
        pipeline, plain, before = [], [], []
        for _ in range(2):
            before.append(plain_rate(name, patches, labels, args.speed_batches, 0, "contiguous"))
            plain.append(plain_rate(name, patches, labels, args.speed_batches, seed=0))
            pipeline.append(pipeline_rate(name, train_file, val_file, args.speed_batches, 0))
        print(f"  {name:9s} pipeline {max(pipeline):7.0f} samples/s   plain loop "
              f"{max(plain):7.0f} samples/s   ratio {max(pipeline) / max(plain):.2f}")
        print(f"  {'':9s} plain loop with NCHW weights (before channels-last) "
              f"{max(before):7.0f} samples/s: channels-last x{max(plain) / max(before):.2f}")


def memory_child(name: str, train_file: str, val_file: str, batches: int, threads: int) -> None:
    """Run in a fresh process: load like the stage, train and validate a few batches."""
    def rss_mb() -> float:
        with open("/proc/self/status") as handle:
            for line in handle:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024
        return float("nan")

    import lightning as L
    import torch

    from quadtrav.train.data import PatchDataModule
    from quadtrav.train.model import build_cnn
    from quadtrav.train.module import TraversabilityModule
    from quadtrav.train.patches import load_patches

    torch.set_num_threads(threads)
    cfg, train = model_setup(name)
    after_imports = rss_mb()
    train_data = load_patches(train_file, cfg.patch_size)
    val_data = load_patches(val_file, cfg.patch_size)
    after_load = rss_mb()
    datamodule = PatchDataModule(train_data, val_data, train.batch_size, 0)
    module = TraversabilityModule(build_cnn(cfg.architecture()), cfg.optimizer)
    trainer = L.Trainer(max_epochs=1, limit_train_batches=batches, limit_val_batches=batches,
                        accelerator="cpu", devices=1, deterministic=True, logger=False,
                        enable_checkpointing=False, num_sanity_val_steps=0,
                        enable_progress_bar=False, enable_model_summary=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        trainer.fit(module, datamodule=datamodule)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps({"after_imports_mb": after_imports, "after_load_mb": after_load,
                      "peak_mb": peak, "train": len(train_data), "val": len(val_data)}))


def memory(args, tmp: Path) -> None:
    real = Path("data/datasets")
    if args.real and (real / "train60.npz").is_file() and (real / "val.npz").is_file():
        train_file, val_file, kind = real / "train60.npz", real / "val.npz", "real"
    else:
        train_file, val_file, kind = tmp / "train60.npz", tmp / "val.npz", "synthetic"
        started = time.perf_counter()
        synthetic_patchset(train_file, args.samples, 32, seed=3)
        synthetic_patchset(val_file, args.samples // 4, 32, seed=4)
        seconds = time.perf_counter() - started
        print(f"memory: wrote {args.samples} + {args.samples // 4} synthetic 32 x 32 patches "
              f"({train_file.stat().st_size / 1e9:.2f} GB) in {seconds:.0f} s")
    print(f"memory, {kind} data, {args.batches} training + {args.batches} validation batches, "
          "fresh process per model:")
    for name in MODELS:
        result = subprocess.run(
            [sys.executable, __file__, "--memory-child", name, str(train_file), str(val_file),
             "--batches", str(args.batches), "--threads", str(args.threads)],
            capture_output=True, text=True, check=True)
        stats = json.loads(result.stdout.strip().splitlines()[-1])
        print(f"  {name:9s} peak RSS {stats['peak_mb'] / 1024:5.2f} GB   (after imports "
              f"{stats['after_imports_mb'] / 1024:.2f} GB, after loading {stats['train']} + "
              f"{stats['val']} patches {stats['after_load_mb'] / 1024:.2f} GB)")


def main() -> None:
    import lightning  # noqa: F401  (it sets its own log level on import; quieten it after)

    logging.getLogger("lightning.pytorch").setLevel(logging.WARNING)  # no per-fit banners
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--samples", type=int, default=350_000,
                        help="training patches of the memory measurement (train60 scale)")
    parser.add_argument("--batches", type=int, default=40,
                        help="batches trained and validated in the memory measurement")
    parser.add_argument("--throughput-samples", type=int, default=30_000)
    parser.add_argument("--speed-batches", type=int, default=60,
                        help="training batches per throughput measurement")
    parser.add_argument("--real", action="store_true",
                        help="measure memory on data/datasets/{train60,val}.npz if present")
    parser.add_argument("--skip-memory", action="store_true")
    parser.add_argument("--skip-throughput", action="store_true")
    parser.add_argument("--memory-child", nargs=3, metavar=("MODEL", "TRAIN", "VAL"),
                        help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.memory_child:
        memory_child(*args.memory_child, args.batches, args.threads)
        return
    with tempfile.TemporaryDirectory() as tmp:
        if not args.skip_throughput:
            throughput(args, Path(tmp))
        if not args.skip_memory:
            memory(args, Path(tmp))


if __name__ == "__main__":
    main()
