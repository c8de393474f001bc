"""What a result was made from, as one hash: the one rule behind every cache and resume key.

A stage's result depends on the input files it reads and on the code it runs. The code is
the *import closure* of the stage's entry module inside ``quadtrav``: every module it
imports, at the top of a file or inside a function, followed transitively, with the
``__init__.py`` of every package on the way (importing ``quadtrav.a.b`` runs
``quadtrav/a/__init__.py`` too). The closure is found by reading the sources (``ast``),
never by importing them, so it is cheap and has no side effects.

The same closure serves two masters:

- ``dvc.yaml``: each stage's code ``deps`` must cover the closure of its command's module
  (``tests/test_dvc_deps.py`` fails when they do not), so DVC reruns a stage whenever code
  it runs changes;
- the resume and cache keys of the stages that keep results between runs (rollouts per
  terrain, ablation seeds, maps, compare's per-checkpoint scores, evaluate-heightmap):
  :func:`fingerprint` over the input files' bytes, the config that matters and
  :func:`code_sha256` of the same closure, so a result DVC would redo is never kept.

``python -m quadtrav.fingerprint quadtrav.rollouts`` prints the code deps of
``python -m quadtrav.rollouts`` as dvc.yaml should list them; ``python -m
quadtrav.fingerprint --update dvc.yaml`` rewrites every stage's code deps by this rule.
"""

from __future__ import annotations

import ast
import hashlib
import json
import re
import sys
from collections.abc import Iterable, Mapping
from functools import cache
from pathlib import Path
from typing import Any

from quadtrav.errors import QuadtravError

PACKAGE = "quadtrav"
PACKAGE_DIR = Path(__file__).resolve().parent
SOURCE_ROOT = PACKAGE_DIR.parent
"""The directory holding the package (``src/``): closure files are named relative to it."""


def module_file(module: str, package_dir: Path | None = None) -> Path | None:
    """The source file of ``quadtrav[.x[.y]]`` (a module or a package's ``__init__.py``),
    or None when there is no such module (a name imported *from* a module, not a module)."""
    parts = module.split(".")
    if parts[0] != PACKAGE:
        return None
    base = _package(package_dir).joinpath(*parts[1:])
    if base.with_suffix(".py").is_file() and len(parts) > 1:
        return base.with_suffix(".py")
    if (base / "__init__.py").is_file():
        return base / "__init__.py"
    return None


def _package(package_dir: Path | None) -> Path:
    """The package's folder: ``package_dir``, else :data:`PACKAGE_DIR` as it is now."""
    return PACKAGE_DIR if package_dir is None else package_dir


def entry_module(module: str, package_dir: Path | None = None) -> str:
    """What ``python -m <module>`` runs: a package's ``__main__``, else the module itself."""
    if (_package(package_dir).joinpath(*module.split(".")[1:]) / "__main__.py").is_file():
        return f"{module}.__main__"
    return module


def _parents(module: str) -> list[str]:
    parts = module.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts))]


def _imported(source: Path, module: str, package_dir: Path) -> set[str]:
    """Modules of the package that ``source`` (the file of ``module``) imports anywhere."""
    tree = ast.parse(source.read_bytes(), filename=str(source))
    is_package = source.name == "__init__.py"
    here = module if is_package else module.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                anchor = here.split(".")
                anchor = anchor[: len(anchor) - (node.level - 1)]
                base = ".".join([*anchor, *([node.module] if node.module else [])])
            else:
                base = node.module or ""
            found.add(base)
            # ``from quadtrav.a import b`` imports the module quadtrav.a.b if there is one
            found.update(f"{base}.{alias.name}" for alias in node.names)
    return {name for name in found
            if name.split(".")[0] == PACKAGE and module_file(name, package_dir) is not None}


@cache
def _closure(modules: tuple[str, ...], package_dir: Path) -> tuple[str, ...]:
    todo = list(modules)
    seen: set[str] = set()
    while todo:
        module = todo.pop()
        if module in seen:
            continue
        source = module_file(module, package_dir)
        if source is None:
            raise ModuleNotFoundError(f"{module}: no such module in {package_dir}")
        seen.add(module)
        todo += _parents(module)
        todo += sorted(_imported(source, module, package_dir) - seen)
    return tuple(sorted(seen))


def import_closure(*modules: str, package_dir: Path | None = None) -> tuple[str, ...]:
    """Every package module that importing ``modules`` runs, sorted by name."""
    return _closure(tuple(sorted(set(modules))), _package(package_dir))


def closure_files(*modules: str, package_dir: Path | None = None) -> list[Path]:
    """The source files of :func:`import_closure`, sorted."""
    files = {module_file(m, package_dir) for m in import_closure(*modules,
                                                                  package_dir=package_dir)}
    return sorted(f for f in files if f is not None)


def dependency_paths(*modules: str, package_dir: Path | None = None) -> list[str]:
    """The closure as few paths as cover it exactly, relative to the source root's parent
    (``src/quadtrav/robot`` when every source file under it is in the closure, else its
    files): what a stage's ``deps`` in dvc.yaml should list for its code."""
    package_dir = _package(package_dir)
    needed = set(closure_files(*modules, package_dir=package_dir))
    root = package_dir.parent.parent

    def cover(folder: Path) -> list[Path]:
        sources = set(folder.rglob("*.py"))
        if folder != package_dir and sources and sources <= needed:
            return [folder]
        paths = sorted(f for f in folder.glob("*.py") if f in needed)
        for sub in sorted(p for p in folder.iterdir() if p.is_dir()):
            paths += cover(sub)
        return paths

    return [path.relative_to(root).as_posix() for path in cover(package_dir)]


@cache
def _code_sha256(modules: tuple[str, ...], package_dir: Path) -> str:
    digest = hashlib.sha256()
    root = package_dir.parent
    for path in closure_files(*modules, package_dir=package_dir):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(hashlib.sha256(path.read_bytes()).digest())
    return digest.hexdigest()


def code_sha256(*modules: str, package_dir: Path | None = None) -> str:
    """sha256 over the names and bytes of every file in the closure of ``modules``
    (computed once per process: the sources do not change under a running stage)."""
    return _code_sha256(tuple(sorted(set(modules))), _package(package_dir))


def file_sha256(path: str | Path) -> str:
    """sha256 of a file's bytes, read in blocks; an unreadable file is one error naming it."""
    digest = hashlib.sha256()
    try:
        with open(path, "rb") as handle:
            for block in iter(lambda: handle.read(1 << 20), b""):
                digest.update(block)
    except OSError as exc:
        raise QuadtravError(path, f"cannot read ({exc.strerror or exc})") from exc
    return digest.hexdigest()


def files_sha256(paths: Iterable[str | Path]) -> dict[str, str]:
    """``{path: sha256}`` for each input file, in the order given."""
    return {Path(path).as_posix(): file_sha256(path) for path in paths}


def fingerprint(parts: Mapping[str, Any]) -> str:
    """sha256 of JSON-serialisable ``parts`` in canonical form (sorted keys): the key a
    cached result is stored under and compared with."""
    text = json.dumps(parts, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def command_module(cmd: str | list[str]) -> str:
    """The module a stage command ``python -m MODULE [args]`` runs (a package's
    ``__main__``), or that every command of a list of them runs (a stage that calls one CLI
    several times); ValueError for a command of another form or a list of several modules."""
    import shlex

    modules = set()
    for one in [cmd] if isinstance(cmd, str) else cmd:
        words = shlex.split(one)
        if words[:2] != ["python", "-m"] or len(words) < 3:
            raise ValueError(f"stage command {one!r} is not `python -m MODULE ...`")
        modules.add(entry_module(words[2]))
    if len(modules) != 1:
        raise ValueError(f"stage commands {cmd!r} run {len(modules)} modules, not one")
    return modules.pop()


def update_dvc_yaml(path: Path) -> list[str]:
    """Rewrite each stage's code deps in ``path`` (a dvc.yaml whose stages run ``python -m
    quadtrav...``) as :func:`dependency_paths` of its command, in place of the ``src/quadtrav``
    lines it lists, leaving every other line and comment as it is. Returns the stages whose
    deps changed."""
    import yaml

    raw = yaml.safe_load(path.read_text())["stages"]
    wanted = {name: dependency_paths(command_module(stage.get("do", stage)["cmd"]))
              for name, stage in raw.items()}
    prefix = f"src/{PACKAGE}"
    out: list[str] = []
    changed, stage, written = [], None, False
    for line in path.read_text().splitlines():
        header = re.match(r"^  ([\w@-]+):\s*(#.*)?$", line)
        if header:
            stage, written = header.group(1), False
        item = line.strip()
        if stage in wanted and item.startswith(f"- {prefix}"):
            if not written:
                indent = line[: len(line) - len(line.lstrip())]
                out += [f"{indent}- {dep}" for dep in wanted[stage]]
                written = True
            continue
        out.append(line)
    text = "\n".join(out) + "\n"
    if text != path.read_text():
        new = yaml.safe_load(text)["stages"]
        changed = [n for n in raw if raw[n].get("do", raw[n]).get("deps")
                   != new[n].get("do", new[n]).get("deps")]
        path.write_text(text)
    return changed


def main(argv: list[str] | None = None) -> None:
    modules = argv if argv is not None else sys.argv[1:]
    if modules[:1] == ["--update"] and len(modules) == 2:
        changed = update_dvc_yaml(Path(modules[1]))
        print(f"{modules[1]}: code deps rewritten for {', '.join(changed) or 'no stage'}")
        return
    if not modules:
        raise SystemExit("usage: python -m quadtrav.fingerprint MODULE [MODULE ...]\n"
                         "       python -m quadtrav.fingerprint --update dvc.yaml")
    entries = [entry_module(m) for m in modules]
    for path in dependency_paths(*entries):
        print(f"- {path}")
    print(f"# code sha256: {code_sha256(*entries)}")


if __name__ == "__main__":
    main()
