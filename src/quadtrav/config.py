"""Configuration: Hydra composes ``conf/``; stages read the composed ``params.yaml``.

``conf/config.yaml`` and its groups are the source of truth. ``params.yaml`` is their
composed output (``quadtrav params`` writes it; a test checks the committed file matches),
because that is what DVC tracks: ``dvc exp run -S key=value`` recomposes conf/ into
params.yaml, and plain ``dvc repro`` reads params.yaml as committed. Stages therefore load
params.yaml, apply any ``key=value`` overrides given on their command line, and validate
their section against a dataclass schema, so a mistyped key or a wrong type fails at once
with one line naming the key.
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TypeVar

import yaml
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from quadtrav.atomic import write_text
from quadtrav.errors import QuadtravError, run_main
from quadtrav.paths import project_root

T = TypeVar("T")

PARAMS_FILE = "params.yaml"
CONF_DIR = "conf"
CONF_NAME = "config"
PARAMS_HEADER = (
    "# Generated from conf/ by `quadtrav params`: edit conf/, not this file.\n"
    "# `dvc exp run -S key=value` recomposes it with overrides; `dvc repro` reads it as is.\n"
)


def compose(overrides: Sequence[str] = (), root: Path | None = None) -> DictConfig:
    """Compose ``conf/config.yaml`` with Hydra overrides (``group=option``, ``a.b=1``)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.errors import HydraException

    conf_dir = (root or project_root()) / CONF_DIR
    try:
        with initialize_config_dir(config_dir=str(conf_dir.resolve()), version_base="1.3"):
            return hydra_compose(config_name=CONF_NAME, overrides=list(overrides))
    except (HydraException, OmegaConfBaseException) as exc:
        raise QuadtravError(conf_dir, _first_line(exc)) from exc


def params_text(cfg: DictConfig) -> str:
    """The params.yaml text for a composed config (plain YAML, keys in config order)."""
    container = OmegaConf.to_container(cfg, resolve=True)
    return PARAMS_HEADER + yaml.safe_dump(container, sort_keys=False, default_flow_style=None)


def write_params(overrides: Sequence[str] = (), root: Path | None = None) -> Path:
    """Compose conf/ and write it to params.yaml atomically; return the path."""
    root = root or project_root()
    path = root / PARAMS_FILE
    write_text(path, params_text(compose(overrides, root)))
    return path


def load_params(path: str | Path = PARAMS_FILE, overrides: Sequence[str] = ()) -> DictConfig:
    """Read params.yaml and apply ``key=value`` overrides given on a stage's command line."""
    path = Path(path)
    if not path.is_file():
        raise QuadtravError(path, "params file not found (run `quadtrav params` to compose it)")
    try:
        cfg = OmegaConf.load(path)
    except (OSError, yaml.YAMLError, OmegaConfBaseException) as exc:
        raise QuadtravError(path, f"cannot read params: {_first_line(exc)}") from exc
    if not isinstance(cfg, DictConfig):
        raise QuadtravError(path, "params must be a mapping of sections")
    for override in overrides:
        key, sep, value = override.partition("=")
        if not sep or not key:
            raise QuadtravError(override, "overrides must look like key=value")
        if OmegaConf.select(cfg, key, default=_MISSING) is _MISSING:
            raise QuadtravError(f"{path}: {key}", "unknown key in override")
        OmegaConf.update(cfg, key, yaml.safe_load(value), merge=False)
    return cfg


def load_config(params: str | Path, overrides: Sequence[str] = ()) -> tuple[DictConfig, str]:
    """A stage's config and where it came from (for messages): params.yaml with ``key=value``
    overrides, or, when any override is a Hydra group override (``optimizer=sgd`` where
    ``conf/optimizer/`` is a group, ``optimizer@models.improved.optimizer=sgd``, ``+a=b``),
    ``conf/`` composed with all of them, params.yaml left alone."""
    if any(is_group_override(o) for o in overrides):
        return compose(overrides), f"{CONF_DIR}/ (composed with the overrides)"
    return load_params(params, overrides), str(params)


def is_group_override(override: str, root: Path | None = None) -> bool:
    """Whether ``override`` selects a config group option rather than setting a value."""
    key = override.partition("=")[0]
    if "@" in key or "/" in key or key.startswith(("+", "~")):
        return True
    return (root or project_root()).joinpath(CONF_DIR, key).is_dir()


def check_budget(max_samples: int, epoch_samples: int, key: str,
                 where: str | Path = "params.yaml") -> None:
    """A run's checks must fit its budget: an epoch of ``epoch_samples`` larger than
    ``max_samples`` would train past the cap it states (the first epoch runs whole)."""
    if epoch_samples > max_samples:
        raise QuadtravError(f"{where}: {key}.epoch_samples",
                            f"{epoch_samples:,} is more than {key}.max_samples "
                            f"({max_samples:,}): a run would see more samples than its cap")


def section(cfg: DictConfig, key: str, schema: type[T], where: str | Path = PARAMS_FILE) -> T:
    """Validate ``cfg[key]`` against the dataclass ``schema`` and return an instance of it.

    Unknown keys, missing keys and wrong types each raise one :class:`QuadtravError` that
    names the full key, e.g. ``params.yaml: terrain.resolutoin_m: unknown key``.
    """
    if key not in cfg:
        raise QuadtravError(f"{where}: {key}", "section missing")
    try:
        merged = OmegaConf.merge(OmegaConf.structured(schema), cfg[key])
        return OmegaConf.to_object(merged)  # type: ignore[return-value]
    except OmegaConfBaseException as exc:
        full_key = getattr(exc, "full_key", None) or ""
        name = f"{key}.{full_key}" if full_key else key
        raise QuadtravError(f"{where}: {name}", _describe(exc)) from exc


def as_dict(obj: Any) -> dict[str, Any]:
    """A dataclass config as a plain dict (for logging and metadata)."""
    return dataclasses.asdict(obj)


def flatten(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": 1}}`` -> ``{"a.b": 1}``: config as MLflow params."""
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and value:
            flat.update(flatten(value, f"{name}."))
        else:
            flat[name] = value
    return flat


class _Missing:
    pass


_MISSING = _Missing()


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _describe(exc: OmegaConfBaseException) -> str:
    message = _first_line(exc)
    if "not in" in message and "Key" in message:
        return "unknown key (check its spelling against conf/)"
    if "Missing key" in message:
        return "required key is missing"
    return message


def stage_parser(prog: str, doc: str | None, example: str) -> argparse.ArgumentParser:
    """The command line every stage shares: ``--params`` and ``key=value`` overrides
    (``example`` shows one in ``--help``); stages add their own options to it."""
    parser = argparse.ArgumentParser(prog=prog, description=doc,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--params", type=Path, default=Path(PARAMS_FILE),
                        help=f"composed config to read (default: {PARAMS_FILE})")
    parser.add_argument("overrides", nargs="*", help=f"key=value overrides, e.g. {example}")
    return parser


def run_stage(prog: str, doc: str | None, example: str,
              run: Callable[[Path, list[str]], object], argv: list[str] | None = None) -> None:
    """Parse a stage's command line (:func:`stage_parser`) and run ``run(params,
    overrides)``, bad input reported as one line (:func:`quadtrav.errors.run_main`)."""
    args = stage_parser(prog, doc, example).parse_args(argv)
    run_stage_work(lambda: run(args.params, args.overrides))


def run_stage_work(work: Callable[[], object]) -> None:
    """Run a stage's work as :func:`quadtrav.errors.run_main` does, once the tracking store
    answers (:func:`quadtrav.tracking.check_reachable`): an unreachable server is one error
    line and exit 2 within seconds, before the work, not a traceback after it."""

    def checked() -> object:
        from quadtrav.tracking import check_reachable

        check_reachable()
        return work()

    run_main(checked)
