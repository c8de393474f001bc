"""Time to generate train60 (the default config), against a reference measured in the same
run: writing the same number of same-sized arrays with ``numpy.savez_compressed``.

    python benchmarks/bench_terrain.py [--repeats 3]

Prints the best-of-N wall time of generating and of generating plus writing every train60
map, per-family generation times, and the ratio of generate+write to the write-only
reference (how many times the bare cost of putting the maps on disk it takes).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from quadtrav.config import compose, section
from quadtrav.terrain.generate import TerrainConfig, generate_map, plan, validate


def best_of(repeats: int, fn) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()

    cfg = section(compose(), "terrain", TerrainConfig)
    catalog = validate(cfg, "conf")
    specs = plan(cfg)["train60"]
    shape = generate_map(specs[0], cfg, catalog).shape

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)

        def generate_only():
            for spec in specs:
                generate_map(spec, cfg, catalog)

        def generate_and_write():
            for spec in specs:
                generate_map(spec, cfg, catalog).save(out / f"{spec.name}.npz")

        arrays = [np.random.default_rng(i).normal(size=shape).astype(np.float32)
                  for i in range(len(specs))]

        def reference_write():
            for i, array in enumerate(arrays):
                np.savez_compressed(out / f"ref{i}.npz", heights=array)

        generate = best_of(args.repeats, generate_only)
        total = best_of(args.repeats, generate_and_write)
        reference = best_of(args.repeats, reference_write)

    per_family: dict[str, float] = defaultdict(float)
    counts: dict[str, int] = defaultdict(int)
    for spec in specs:
        per_family[spec.family] += best_of(1, lambda s=spec: generate_map(s, cfg, catalog))
        counts[spec.family] += 1

    print(f"train60: {len(specs)} maps of {shape[1]} x {shape[0]} samples "
          f"({cfg.size_m:g} m at {cfg.resolution_m:g} m), best of {args.repeats}")
    print(f"  generate only          {generate:7.3f} s")
    print(f"  generate + write       {total:7.3f} s")
    print(f"  reference: write only  {reference:7.3f} s  (numpy.savez_compressed, same shapes)")
    print(f"  ratio generate+write / reference write: {total / reference:.2f}")
    print("  per family, mean ms per map: " + ", ".join(
        f"{name} {1000 * per_family[name] / counts[name]:.1f}" for name in sorted(per_family)))


if __name__ == "__main__":
    main()
