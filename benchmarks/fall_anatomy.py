"""How the walks of a set end in falls, from the committed rollouts: the figures behind
"where d comes from" in docs/labels.md (Label repeatability).

    python benchmarks/fall_anatomy.py            # test
    python benchmarks/fall_anatomy.py --set val

Reads ``data/rollouts/<set>-*.npz`` and ``data/terrains/index.json`` (run ``dvc repro
dataset`` or ``dvc checkout rollouts`` first) and the label rule and same-patch tolerance
of ``params.yaml``, and prints per family:

- **falls**: trials that fell, their share, and the median time from a trial's start to its
  fall;
- **upright**: the share of falls whose base was tilted less than ``--upright-deg`` at the
  trial's last recorded sample, i.e. the body struck the terrain while upright (a tilt
  fall passes 50 degrees);
- **apart**: for pairs of repeats of one start that both fell and were still on the same
  patch within the label window of the first fall, how far apart their last poses lie
  (median and quartiles);
- **d by time**: the pair disagreement of single walks by time since the trial's start (is
  the start-up transient to blame?).
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from quadtrav.config import load_params, section
from quadtrav.dataset.config import DatasetConfig
from quadtrav.dataset.labels import FELL, label_samples
from quadtrav.dataset.repeats import Disagreement, repeat_pairs, same_patch_rows
from quadtrav.heightmap import SUFFIX
from quadtrav.rollouts.config import RolloutsConfig
from quadtrav.rollouts.records import TerrainRollouts

ROOT = Path(__file__).resolve().parents[1]
TIME_BINS = (1.0, 2.0, 3.0, 5.0, np.inf)


def fall_anatomy(rollouts: TerrainRollouts, cfg: DatasetConfig, flat_m: float,
                 record_hz: float, upright_deg: float) -> dict:
    """The fall figures of one terrain's rollouts (sums and lists, to be pooled)."""
    fell = rollouts.end_reason == FELL
    rows = [rollouts.samples_of(i) for i in range(rollouts.n_trials)]
    last = np.array([part.stop - 1 for part in rows])
    has_samples = np.array([part.stop > part.start for part in rows])
    tilt = np.degrees(np.abs(rollouts.pose[np.maximum(last, 0), 3:5])).max(axis=1)
    counted = fell & has_samples
    labels = label_samples(rollouts, cfg.label, flat_m, record_hz)
    outcome = np.full(rollouts.n_samples, -1, np.int8)
    outcome[labels.rows] = labels.label
    everywhere = np.ones(rollouts.n_samples, np.int8)
    apart, by_time = [], [Disagreement() for _ in TIME_BINS[:-1]]
    for a, b in repeat_pairs(rollouts):
        ia, ib = same_patch_rows(rollouts, outcome, a, b, cfg.same_patch)
        slot = np.digitize(rollouts.t[ia], TIME_BINS) - 1
        for k in range(len(by_time)):
            here = slot == k
            by_time[k] += Disagreement(int(here.sum()),
                                       int((outcome[ia][here] != outcome[ib][here]).sum()))
        if not (counted[a] and counted[b]):
            continue
        ja, _ = same_patch_rows(rollouts, everywhere, a, b, cfg.same_patch)
        first_fall = min(rollouts.end_time[a], rollouts.end_time[b])
        if len(ja) and rollouts.t[ja[-1]] + cfg.label.window_s >= first_fall:
            apart.append(float(np.hypot(*(rollouts.pose[last[a], :2]
                                          - rollouts.pose[last[b], :2]))))
    return {"trials": rollouts.n_trials, "falls": int(counted.sum()),
            "fall_times": rollouts.end_time[counted].tolist(),
            "upright": int((counted & (tilt < upright_deg)).sum()),
            "apart": apart, "by_time": by_time}


def pooled(parts: list[dict]) -> dict:
    times, apart = sum((p["fall_times"] for p in parts), []), sum((p["apart"] for p in parts), [])
    falls = sum(p["falls"] for p in parts)
    by_time = [sum((p["by_time"][k] for p in parts), Disagreement())
               for k in range(len(TIME_BINS) - 1)]
    return {"trials": sum(p["trials"] for p in parts), "falls": falls,
            "median_fall_s": float(np.median(times)) if times else None,
            "upright_share": sum(p["upright"] for p in parts) / falls if falls else None,
            "apart_m": np.percentile(apart, [25, 50, 75]).round(2).tolist() if apart else None,
            "apart_pairs": len(apart),
            "d_by_time": [{"from_s": TIME_BINS[k], "to_s": TIME_BINS[k + 1],
                           **by_time[k].report()} for k in range(len(by_time))]}


def show(name: str, r: dict) -> str:
    def pct(x):
        return "  –  " if x is None else f"{100 * x:4.0f}%"
    apart = ("–" if r["apart_m"] is None else
             f"{r['apart_m'][1]:.2f} m [{r['apart_m'][0]:.2f}, {r['apart_m'][2]:.2f}] "
             f"({r['apart_pairs']} pairs)")
    d = "  ".join("–" if b["d"] is None else f"{100 * b['d']:.1f}%" for b in r["d_by_time"])
    median = "–" if r["median_fall_s"] is None else f"{r['median_fall_s']:.1f} s"
    return (f"{name:8s} {r['falls']:5d}/{r['trials']:<5d} fell, median at {median:6s}  "
            f"upright {pct(r['upright_share'])}  apart {apart:34s}  d by time {d}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--set", default="test", help="the set whose rollouts are read")
    parser.add_argument("--upright-deg", type=float, default=15.0,
                        help="a fall with the base tilted less than this is a body strike")
    args = parser.parse_args()
    params = ROOT / "params.yaml"
    loaded = load_params(params, [])
    cfg = section(loaded, "dataset", DatasetConfig, where=params)
    record_hz = section(loaded, "rollouts", RolloutsConfig, where=params).record_hz
    needed = [ROOT / "reports/dataset.json", ROOT / "data/terrains/index.json"]
    missing = [str(path.relative_to(ROOT)) for path in needed if not path.is_file()]
    if missing:
        parser.error(f"{', '.join(missing)} missing: run `dvc repro dataset` first")
    calibration = json.loads(needed[0].read_text())["calibration"]
    index = json.loads(needed[1].read_text())
    if args.set not in index:
        parser.error(f"no set '{args.set}' in data/terrains/index.json")
    families = defaultdict(list)
    for entry in index[args.set]:
        path = ROOT / "data/rollouts" / f"{entry['name']}{SUFFIX}"
        if not path.is_file():
            parser.error(f"{path.relative_to(ROOT)} missing: run `dvc repro dataset` first")
        rollouts = TerrainRollouts.load(path)
        families[entry.get("family", "unknown")].append(fall_anatomy(
            rollouts, cfg, calibration["flat_advancement_m"], record_hz, args.upright_deg))
    bins = ", ".join(f"{a:g}-{b:g} s" for a, b in zip(TIME_BINS[:-1], TIME_BINS[1:],
                                                    strict=True))
    print(f"{args.set}: falls, upright share (tilt < {args.upright_deg:g} deg at the last "
          f"sample), how far apart repeats that both fell end, d of single walks by time since "
          f"the start ({bins})")
    for family in sorted(families):
        print(show(family, pooled(families[family])))
    print(show("all", pooled(sum(families.values(), []))))


if __name__ == "__main__":
    main()
