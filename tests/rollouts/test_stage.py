"""The rollouts stage as users run it: summary, resume after a kill, bad input."""

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from quadtrav.heightmap import Heightmap
from quadtrav.rollouts.records import TerrainRollouts

from ..conftest import assert_one_line_error, edited_package, run_module, tiny_params


def stage(root: Path) -> subprocess.CompletedProcess:
    return run_module("quadtrav.rollouts", cwd=root)


def rollout_bytes(root: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((root / "data/rollouts").glob("*.npz"))}


@pytest.fixture
def walked_project(tiny_rollouts: Path, tmp_path: Path) -> Path:
    """A fresh copy of the tiny project after one run of the stage (the session's walk,
    made by the same command: the tests of what a second run does need not walk first)."""
    root = tmp_path / "walked"
    shutil.copytree(tiny_rollouts, root)
    return root


def test_walks_every_unique_terrain_once_and_summarises(tiny_project: Path):
    result = stage(tiny_project)
    assert result.returncode == 0, result.stderr
    index = json.loads((tiny_project / "data/terrains/index.json").read_text())
    unique = {entry["name"] for entries in index.values() for entry in entries}
    assert set(p.stem for p in (tiny_project / "data/rollouts").glob("*.npz")) == unique
    summary = json.loads((tiny_project / "reports/rollouts.json").read_text())
    assert set(summary["sets"]) == {"train60", "train12", "val", "test"}
    for set_name, stats in summary["sets"].items():
        maps = len(index[set_name])  # tiny: 3 to 6 trials a map, until 9 simulated s
        assert 3 * maps <= stats["trials"] <= 6 * maps
        assert sum(stats["end_reasons"].values()) == stats["trials"]
        assert 0 < stats["simulated_s"] <= stats["trials"] * 3.0
        assert stats["samples"] >= stats["simulated_s"] * 20 * 0.9
        # one stance QP per robot every mpc.decimation control ticks (50 Hz at the defaults)
        assert stats["mpc_solves"] >= stats["simulated_s"] * 50 * 0.95
        assert 0 <= stats["mpc_failures"] <= stats["mpc_solves"]
    assert summary["mpc_solves"] == sum(TerrainRollouts.load(p).meta["mpc_solves"]
                                        for p in (tiny_project / "data/rollouts").glob("*.npz"))
    assert summary["samples"] == sum(TerrainRollouts.load(p).n_samples
                                     for p in (tiny_project / "data/rollouts").glob("*.npz"))
    assert "sim-s per wall-s" in result.stderr


def test_second_run_keeps_finished_terrains(walked_project: Path):
    before = rollout_bytes(walked_project)
    assert len(before) == 8
    again = stage(walked_project)
    assert "8 already done, 0 to walk" in again.stdout
    assert rollout_bytes(walked_project) == before


def test_changed_config_walks_again(walked_project: Path):
    (walked_project / "params.yaml").write_text(tiny_params(speed_mps=0.3))
    result = stage(walked_project)
    assert "0 already done, 8 to walk" in result.stdout


def test_a_change_upstream_walks_again_and_an_unrelated_one_does_not(walked_project: Path,
                                                                     tmp_path: Path):
    before = rollout_bytes(walked_project)

    unrelated = edited_package(tmp_path / "unrelated", "navigate/dwa.py")
    result = run_module("quadtrav.rollouts", cwd=walked_project, package=unrelated)
    assert "8 already done, 0 to walk" in result.stdout, result.stderr
    assert rollout_bytes(walked_project) == before

    victim = sorted((walked_project / "data/terrains/val").glob("*.npz"))[0]  # one data file
    heightmap = Heightmap.load(victim)
    heightmap.heights[0, 0] += 0.01
    heightmap.save(victim)
    result = stage(walked_project)
    assert "7 already done, 1 to walk" in result.stdout, result.stderr
    after = rollout_bytes(walked_project)
    assert {n for n in before if after[n] != before[n]} == {victim.name}

    # one line of heightmap.py, whose height_at decides falls: every terrain again
    edited = edited_package(tmp_path / "edited", "heightmap.py")
    result = run_module("quadtrav.rollouts", cwd=walked_project, package=edited)
    assert "0 already done, 8 to walk" in result.stdout, result.stderr
    again = rollout_bytes(walked_project)
    assert all(again[n] != after[n] for n in after)  # each file names the code it came from


@pytest.mark.slow
def test_killed_stage_resumes_to_the_same_files(tiny_project: Path, tmp_path: Path):
    import shutil

    reference = tmp_path / "reference"
    shutil.copytree(tiny_project, reference)
    assert stage(reference).returncode == 0

    process = subprocess.Popen([sys.executable, "-m", "quadtrav.rollouts"], cwd=tiny_project,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                               start_new_session=True)
    deadline = time.monotonic() + 300
    out = tiny_project / "data/rollouts"
    while time.monotonic() < deadline and len(list(out.glob("*.npz"))) < 3:
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    done = len(list(out.glob("*.npz")))
    assert 3 <= done < 8, f"kill came too late to test resuming ({done} of 8 done)"

    resumed = stage(tiny_project)
    assert resumed.returncode == 0, resumed.stderr
    assert f"{done} already done" in resumed.stdout
    assert rollout_bytes(tiny_project) == rollout_bytes(reference)
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]  # no temp files left


def test_corrupt_heightmap_is_one_error_before_any_simulation(tiny_project: Path):
    victim = next((tiny_project / "data/terrains/val").glob("*.npz"))
    victim.write_bytes(b"not a heightmap")
    result = stage(tiny_project)
    assert_one_line_error(result, victim.name, "cannot read heightmap")
    assert not list(tiny_project.glob("data/rollouts/*.npz"))


def test_missing_terrains_are_named(tmp_path: Path):
    (tmp_path / "params.yaml").write_text(tiny_params())
    result = stage(tmp_path)
    assert_one_line_error(result, "index.json", "run the terrain stage first")


def test_unknown_set_is_named(tiny_project: Path):
    result = run_module("quadtrav.rollouts", "rollouts.sets=[train60, nope]", cwd=tiny_project)
    assert_one_line_error(result, "rollouts.sets", "no terrain set 'nope'")


def test_render_trial(walked_project: Path):
    # the longest trial of the project (on these hard maps many end within a second)
    files = sorted((walked_project / "data/rollouts").glob("*.npz"))
    rollout, trial = max(((f, int(np.argmax(TerrainRollouts.load(f).end_time))) for f in files),
                         key=lambda ft: TerrainRollouts.load(ft[0]).end_time[ft[1]])
    result = run_module("quadtrav.cli", "render-trial", str(rollout), "--trial", str(trial),
                        "--out", "trial.gif", "--width", "160", "--height", "120",
                        "--every", "10", cwd=walked_project)
    if "no offscreen renderer" in result.stderr:
        assert_one_line_error(result, "no offscreen renderer")
        pytest.skip("no EGL or OSMesa here: the one-line message was checked instead")
    assert result.returncode == 0, result.stderr
    assert "largest deviation from the recorded base path 0.0000 m" in result.stdout
    from PIL import Image

    with Image.open(walked_project / "trial.gif") as gif:
        assert gif.n_frames >= 5 and gif.size == (160, 120)


def test_robot_config_typo_is_named(tiny_project: Path):
    params = tiny_project / "params.yaml"
    params.write_text(params.read_text().replace("foot_radius:", "foot_radios:"))
    result = stage(tiny_project)
    assert_one_line_error(result, "params.yaml: robot", "foot_radios")


def test_an_unrunnable_robot_value_is_named_before_any_simulation(tiny_project: Path):
    params = tiny_project / "params.yaml"
    params.write_text(params.read_text().replace("f_max: 600.0", "f_max: 2.0"))
    result = stage(tiny_project)
    assert_one_line_error(result, "params.yaml: robot", "mpc.f_min")
    assert not list((tiny_project / "data/rollouts").glob("*.npz"))


def test_repeats_beyond_the_trial_limit_are_named(tiny_project: Path):
    result = run_module("quadtrav.rollouts", "rollouts.repeats=0", cwd=tiny_project)
    assert_one_line_error(result, "params.yaml: rollouts.repeats", "between 1 and")


def test_sigterm_stops_the_workers_keeps_complete_files_and_says_so(tiny_project: Path):
    process = subprocess.Popen([sys.executable, "-m", "quadtrav.rollouts"], cwd=tiny_project,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    chunks: list[str] = []
    reader = threading.Thread(target=lambda: chunks.extend(iter(
        lambda: process.stderr.read(64), "")), daemon=True)
    reader.start()
    # Signal once the stage itself has counted two terrains (its progress bar), not when a
    # second file appears: a worker renames its file a moment before the stage hears of it,
    # and a signal in that moment would test the test's timing, not the stage.
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and "| 2/8 [" not in "".join(chunks):
        time.sleep(0.05)
    process.send_signal(signal.SIGTERM)  # to the stage alone, as a scheduler or kill would
    process.wait(timeout=120)
    reader.join(timeout=10)
    stderr = "".join(chunks)
    out = tiny_project / "data/rollouts"
    assert process.returncode == 128 + signal.SIGTERM
    done = len(list(out.glob("*.npz")))
    assert 2 <= done < 8, f"the signal came too late to test stopping ({done} of 8 done)"
    last = stderr.strip().splitlines()[-1]
    assert last == (f"rollouts: stopped by SIGTERM on 1 local process(es): {done} of 8 "
                    f"terrains done and kept in data/rollouts/; `dvc repro` resumes the rest")
    assert "Traceback" not in stderr and "leaked semaphore" not in stderr
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]  # no partial files
    for path in out.glob("*.npz"):
        TerrainRollouts.load(path)  # every file kept is complete
    resumed = stage(tiny_project)
    assert resumed.returncode == 0 and f"{done} already done" in resumed.stdout


def test_a_dask_cluster_writes_the_same_bytes_as_the_local_pool(tiny_project: Path,
                                                                 walked_project: Path):
    from distributed import LocalCluster

    local = walked_project  # the local pool's files: the stage as configured, one process
    assert OmegaConf.load(local / "params.yaml").rollouts.workers == 1
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        result = run_module("quadtrav.rollouts", cwd=tiny_project,
                            env={"DASK_SCHEDULER_ADDRESS": cluster.scheduler_address})
    assert result.returncode == 0, result.stderr[-2000:]
    assert f"to walk on {cluster.scheduler_address}" in result.stdout
    assert rollout_bytes(tiny_project) == rollout_bytes(local)
    assert len(rollout_bytes(local)) == 8


def test_a_sets_share_walks_that_sets_maps_again_and_the_dataset_reads_them(walked_project: Path):
    """A share for val (a tenth: 0.9 s, one group of 3 trials): the dataset refuses val's
    walks made without it; the stage walks val's maps again and no other, keeping a prefix
    of the same trials; the dataset then reads every map as walked."""
    index = json.loads((walked_project / "data/terrains/index.json").read_text())
    val = {Path(entry["file"]).name for entry in index["val"]}
    before = rollout_bytes(walked_project)
    whole = {name: TerrainRollouts.load(walked_project / "data/rollouts" / name) for name in val}
    (walked_project / "params.yaml").write_text(tiny_params(set_budget={"val": 0.1}))
    refused = run_module("quadtrav.dataset", cwd=walked_project)
    assert_one_line_error(refused, "data/rollouts/val-000-hills.npz: walked from another")

    result = stage(walked_project)
    assert f"{8 - len(val)} already done, {len(val)} to walk" in result.stdout, result.stderr
    after = rollout_bytes(walked_project)
    assert {n for n in before if after[n] != before[n]} == val
    for name in val:  # the same trials, fewer of them: a prefix of the full budget's walk
        cut = TerrainRollouts.load(walked_project / "data/rollouts" / name)
        assert cut.meta["simulated_s"] >= 0.9 and cut.n_trials >= 3
        assert cut.n_trials <= whole[name].n_trials
        np.testing.assert_array_equal(cut.end_time, whole[name].end_time[:cut.n_trials])
        np.testing.assert_array_equal(cut.pose, whole[name].pose[whole[name].trial < cut.n_trials])
    kept = [TerrainRollouts.load(walked_project / "data/rollouts" / n).n_trials for n in val]
    assert sum(kept) < sum(whole[n].n_trials for n in val)  # the share kept fewer trials
    read = run_module("quadtrav.dataset", cwd=walked_project)
    assert read.returncode == 0, read.stderr


def test_a_share_of_an_unwalked_set_is_named(tiny_project: Path):
    (tiny_project / "params.yaml").write_text(tiny_params(set_budget={"trian60": 0.5}))
    assert_one_line_error(stage(tiny_project), "rollouts.set_budget.trian60",
                          "no such set among rollouts.sets")
