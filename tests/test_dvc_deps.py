"""dvc.yaml's code deps follow one rule: each stage lists exactly the import closure of the
module its command runs (quadtrav.fingerprint), so DVC reruns a stage whenever code it runs
changes, and never for code it does not run."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from quadtrav.fingerprint import (
    closure_files,
    code_sha256,
    command_module,
    dependency_paths,
    entry_module,
    import_closure,
)

from .conftest import ROOT

PACKAGE_DEPS = "src/quadtrav"


def pipeline_files() -> list[Path]:
    """dvc.yaml and each kept profile's ``profiles/<name>/dvc.yaml``."""
    return [ROOT / "dvc.yaml", *sorted((ROOT / "profiles").glob("*/dvc.yaml"))]


def stages() -> dict[str, dict]:
    """Each stage of dvc.yaml and of the profiles (a foreach stage by its ``do`` body), a
    profile's named ``<file>:<stage>`` as DVC names it."""
    found = {}
    for path in pipeline_files():
        prefix = "" if path.parent == ROOT else f"{path.relative_to(ROOT).as_posix()}:"
        raw = yaml.safe_load(path.read_text())["stages"]
        found.update({f"{prefix}{name}": stage.get("do", stage) for name, stage in raw.items()})
    return found


def test_the_default_pipeline_holds_no_profile_stage_and_needs_none():
    default = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]
    profiles = {name: stage for name, stage in stages().items() if ":" in name}
    assert {"profiles/study/dvc.yaml:study",
            "profiles/protocols_long/dvc.yaml:protocols_long"} <= set(profiles)
    assert not {name.split(":")[1] for name in profiles} & set(default)

    def paths(stage: dict, key: str) -> set[str]:
        return {next(iter(e)) if isinstance(e, dict) else e for e in stage.get(key, [])}

    made_by_profiles = set().union(*(paths(s, k) for s in profiles.values()
                                     for k in ("outs", "metrics", "plots")))
    needed_by_default = set().union(*(paths(s.get("do", s), "deps") for s in default.values()))
    # a default stage reading a profile's output would pull the profile into `dvc repro`
    assert not {d for d in needed_by_default for out in made_by_profiles
                if d == out or d.startswith(f"{out}/") or out.startswith(f"{d}/")}
    for stage in profiles.values():
        assert stage.get("wdir") == "../.."  # paths as the default pipeline's


def code_deps(stage: dict) -> list[str]:
    return [d for d in stage.get("deps", []) if d.startswith(PACKAGE_DEPS)]


@pytest.mark.parametrize("name", sorted(stages()))
def test_stage_code_deps_are_its_import_closure(name: str):
    stage = stages()[name]
    module = command_module(stage["cmd"])
    needed = {p.relative_to(ROOT).as_posix() for p in closure_files(module)}
    listed = code_deps(stage)
    covered = {f for f in needed for dep in listed if f == dep or f.startswith(f"{dep}/")}
    missing = sorted(needed - covered)
    extra = []
    for dep in listed:
        path = ROOT / dep
        files = ({p.relative_to(ROOT).as_posix() for p in path.rglob("*.py")} if path.is_dir()
                 else {dep})
        if not files <= needed:
            extra.append(f"{dep} ({', '.join(sorted(files - needed))} not imported)")
    assert not missing and not extra, (
        f"dvc.yaml stage {name!r} (`{stage['cmd']}`):\n"
        f"  missing deps: {missing}\n  deps it does not import: {extra}\n"
        f"  its deps should be (python -m quadtrav.fingerprint {module}):\n    "
        + "\n    ".join(dependency_paths(module)))


def write_package(root: Path, files: dict[str, str]) -> Path:
    package = root / "quadtrav"
    for name, text in files.items():
        (package / name).parent.mkdir(parents=True, exist_ok=True)
        (package / name).write_text(text)
    return package


def test_closure_follows_imports_anywhere_and_package_inits(tmp_path: Path):
    package = write_package(tmp_path, {
        "__init__.py": "",
        "a/__init__.py": "from .b import thing\n",
        "a/b.py": "thing = 1\n",
        "a/__main__.py": "def main():\n    from quadtrav.c import helper\n",
        "c.py": "import quadtrav.d.e\nhelper = 2\n",
        "d/__init__.py": "",
        "d/e.py": "import numpy\n",
        "unrelated.py": "",
    })
    assert entry_module("quadtrav.a", package) == "quadtrav.a.__main__"
    assert import_closure("quadtrav.a.__main__", package_dir=package) == (
        "quadtrav", "quadtrav.a", "quadtrav.a.__main__", "quadtrav.a.b", "quadtrav.c",
        "quadtrav.d", "quadtrav.d.e")
    assert dependency_paths("quadtrav.a.__main__", package_dir=package) == [
        f"{tmp_path.name}/quadtrav/__init__.py", f"{tmp_path.name}/quadtrav/c.py",
        f"{tmp_path.name}/quadtrav/a", f"{tmp_path.name}/quadtrav/d"]


def test_code_hash_changes_with_any_closure_file_only(tmp_path: Path):
    files = {"__init__.py": "", "a.py": "from quadtrav import b\n", "b.py": "x = 1\n",
             "other.py": "y = 1\n"}
    before = code_sha256("quadtrav.a", package_dir=write_package(tmp_path / "one", files))
    same = code_sha256("quadtrav.a", package_dir=write_package(
        tmp_path / "two", {**files, "other.py": "y = 2\n"}))
    changed = code_sha256("quadtrav.a", package_dir=write_package(
        tmp_path / "three", {**files, "b.py": "x = 2\n"}))
    assert before == same != changed


def test_command_module_of_one_command_or_a_list_running_one_module():
    assert command_module("python -m quadtrav.cli plan x.npz") == "quadtrav.cli"
    assert command_module(["python -m quadtrav.cli sample-dem a.tif",
                           "python -m quadtrav.cli plan a.npz"]) == "quadtrav.cli"
    with pytest.raises(ValueError, match="2 modules"):
        command_module(["python -m quadtrav.cli plan a.npz", "python -m quadtrav.summary"])
    with pytest.raises(ValueError, match="is not `python -m"):
        command_module(["python -m quadtrav.cli plan a.npz", "bash run.sh"])
