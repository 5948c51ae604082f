"""Reading configs: YAML files (or the name of a bundled one), ``key.path=value`` overrides,
and validation errors turned into one message that names every key path at fault."""
from __future__ import annotations

import copy
from pathlib import Path

import yaml
from pydantic import ValidationError

from sphjax.config.case import SHAPE_TAGS
from sphjax.config.scene import SceneConfig
from sphjax.data import bundled_configs, find_config, resolve_data_path
from sphjax.errors import ConfigError


def format_error(err: ValidationError, source: str) -> str:
    """One message for a pydantic error: a line per problem, each naming its key path."""
    lines = [f"invalid config {source}:"]
    for e in err.errors():
        path = ".".join(str(p) for p in e["loc"] if not (isinstance(p, str) and p in SHAPE_TAGS))
        if e["type"] == "extra_forbidden":
            lines.append(f"  {path}: unknown key")
        else:
            msg = e["msg"].removeprefix("Value error, ")
            lines.append(f"  {path or '<top level>'}: {msg} (got {e.get('input')!r})"
                         if e["type"] != "missing" else f"  {path}: required key is missing")
    return "\n".join(lines)


def parse_override(text: str) -> tuple[list[str], object]:
    """Split ``"solver.dt_factor=0.2"`` into (["solver", "dt_factor"], 0.2) with YAML typing."""
    if "=" not in text:
        raise ConfigError(f"override {text!r} must look like key.path=value")
    key, value = text.split("=", 1)
    if not key.strip():
        raise ConfigError(f"override {text!r} has an empty key")
    return key.strip().split("."), yaml.safe_load(value)


def apply_overrides(raw: dict, overrides: list[str]) -> dict:
    """Return a copy of the raw config dict with ``key.path=value`` overrides applied."""
    raw = copy.deepcopy(raw)
    for text in overrides or []:
        path, value = parse_override(text)
        node = raw
        for i, key in enumerate(path[:-1]):
            if isinstance(node, list):
                node = node[int(key)]
                continue
            node = node.setdefault(key, {})
            if not isinstance(node, (dict, list)):
                raise ConfigError(f"override {text!r}: {'.'.join(path[:i + 1])} is not a section")
        last = path[-1]
        if isinstance(node, list):
            node[int(last)] = value
        else:
            node[last] = value
    return raw


def parse_config(raw: dict, source: str = "<dict>") -> SceneConfig:
    """Validate a raw dict into a frozen :class:`SceneConfig` or raise ConfigError."""
    if not isinstance(raw, dict):
        raise ConfigError(f"invalid config {source}: the top level must be a mapping")
    try:
        return SceneConfig.model_validate(raw)
    except ValidationError as e:
        raise ConfigError(format_error(e, source)) from None


def config_path(name: str | Path, what: str = "config file") -> Path:
    """The file of a config given by path or by the name of a bundled one; ConfigError if neither."""
    path = find_config(name)
    if path is None:
        known = ", ".join(bundled_configs())
        raise ConfigError(f"{what} {str(name)!r} does not exist, and no bundled config has that name "
                          f"(bundled: {known})")
    return path


def read_yaml(path: Path, what: str = "config file") -> dict:
    """The mapping in a YAML file (an empty file is an empty mapping)."""
    try:
        raw = yaml.safe_load(Path(path).read_text())
    except yaml.YAMLError as e:
        raise ConfigError(f"{what} {str(path)!r} is not valid YAML: {e}") from None
    return raw or {}


def load_config(path: str | Path, overrides: list[str] | None = None) -> SceneConfig:
    """Read a YAML scene file (or a bundled scene by name), apply overrides and validate it.
    Data files it names (coast, paddle series) are resolved to absolute paths."""
    path = config_path(path)
    raw = apply_overrides(read_yaml(path), overrides or [])
    maker = raw.get("wavemaker") if isinstance(raw, dict) else None
    if isinstance(maker, dict) and isinstance(maker.get("file"), str):
        maker["file"] = resolve_data_path(maker["file"], path.parent)
    coast = raw.get("coast") if isinstance(raw, dict) else None
    if isinstance(coast, dict):
        for key in ("mesh", "raster", "profile"):
            if isinstance(coast.get(key), str):
                coast[key] = resolve_data_path(coast[key], path.parent)
    return parse_config(raw, source=str(path))
