"""Reading configs: YAML files (or the name of a bundled one), ``key.path=value`` overrides,
and validation errors turned into one message that names every key path at fault."""
from __future__ import annotations

import copy
from pathlib import Path

import yaml
from pydantic import ValidationError

from sphjax.config.case import SHAPE_TAGS
from sphjax.config.scene import SceneConfig
from sphjax.data import CONFIG_DIR, bundled_configs, find_config, resolve_data_path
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
            if e["type"] == "missing":
                lines.append(f"  {path}: required key is missing")
            elif not path:        # a whole-scene check: its message names the key; the input is the whole file
                lines.append(f"  {msg}")
            else:
                lines.append(f"  {path}: {msg} (got {e.get('input')!r})")
    return "\n".join(lines)


def parse_override(text: str) -> tuple[list[str], object]:
    """Split ``"solver.dt_factor=0.2"`` into (["solver", "dt_factor"], 0.2) with YAML typing."""
    if "=" not in text:
        raise ConfigError(f"--set {text!r} must look like key.path=value")
    key, value = text.split("=", 1)
    path = key.strip().split(".")
    if not key.strip() or not all(p.strip() for p in path):
        raise ConfigError(f"--set {text!r}: the key {key.strip()!r} has an empty part")
    try:
        parsed = yaml.load(value, Loader=UniqueKeyLoader)
    except yaml.YAMLError as e:
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise ConfigError(f"--set {text!r}: the value of {key.strip()} is not valid YAML ({problem}; "
                          "balance its brackets and quote text with commas or colons)") from None
    return path, parsed


def _index(node: list, key: str, text: str, where: str) -> int:
    try:
        i = int(key)
    except ValueError:
        raise ConfigError(f"--set {text!r}: {where} is a list, so {key!r} must be an index 0..{len(node) - 1}") from None
    if not -len(node) <= i < len(node):
        raise ConfigError(f"--set {text!r}: index {i} is out of range for {where} "
                          f"({len(node)} item{'s' * (len(node) != 1)}: 0..{len(node) - 1})")
    return i


def apply_overrides(raw: dict, overrides: list[str]) -> dict:
    """Return a copy of the raw config dict with ``key.path=value`` overrides applied."""
    raw = copy.deepcopy(raw)
    for text in overrides or []:
        path, value = parse_override(text)
        node = raw
        for i, key in enumerate(path[:-1]):
            where = ".".join(path[:i + 1])
            if isinstance(node, list):
                node = node[_index(node, key, text, ".".join(path[:i]) or "the config")]
            else:
                node = node.setdefault(key, {})
            if not isinstance(node, (dict, list)):
                raise ConfigError(f"--set {text!r}: {where} is a value ({node!r}), not a section")
        last = path[-1]
        if isinstance(node, list):
            node[_index(node, last, text, ".".join(path[:-1]))] = value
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


class UniqueKeyLoader(yaml.SafeLoader):
    """YAML's safe loader, refusing a key given twice in one mapping (YAML would keep the last)."""

    def construct_mapping(self, node, deep=False):
        seen = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            try:
                hash(key)
            except TypeError:
                continue                     # let the base class report an unhashable key
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r} (first on line {seen[key] + 1}, again on line "
                    f"{key_node.start_mark.line + 1})", key_node.start_mark)
            seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


def read_yaml(path: Path, what: str = "config file") -> dict:
    """The mapping in a YAML file; ConfigError naming the file (and line) if it is not
    readable UTF-8 text, not valid YAML, has a key twice, is empty or is not a mapping."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except IsADirectoryError:
        raise ConfigError(f"{what} {str(path)!r} is a folder, not a YAML file") from None
    except OSError as e:
        raise ConfigError(f"{what} {str(path)!r} cannot be read: {e.strerror or e}") from None
    except UnicodeDecodeError as e:
        raise ConfigError(f"{what} {str(path)!r} is not a text (UTF-8) YAML file: byte {e.start} is "
                          f"0x{e.object[e.start]:02x}") from None
    if "\x00" in text:
        raise ConfigError(f"{what} {str(path)!r} is not a text YAML file (it holds NUL bytes)")
    try:
        raw = yaml.load(text, Loader=UniqueKeyLoader)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise ConfigError(f"{what} {str(path)!r} is not valid YAML{where}: {problem}") from None
    if raw is None:
        raise ConfigError(f"{what} {str(path)!r} is empty")
    if not isinstance(raw, dict):
        raise ConfigError(f"{what} {str(path)!r}: the top level must be a mapping of keys "
                          f"(it is a {type(raw).__name__})")
    return raw


def load_config(path: str | Path, overrides: list[str] | None = None) -> SceneConfig:
    """Read a YAML scene file (or a bundled scene by name), apply overrides and validate it.
    Data files it names (coast, paddle series) are resolved to absolute paths."""
    path = config_path(path)
    raw = read_yaml(path)
    if "scene" in raw and "dim" not in raw:
        raise ConfigError(f"{str(path)!r} is a design study, not a scene (it names the scene {raw['scene']!r}): "
                          f"run it with sphjax optimize {path.stem if path.parent == CONFIG_DIR else path}")
    raw = apply_overrides(raw, overrides or [])
    maker = raw.get("wavemaker") if isinstance(raw, dict) else None
    if isinstance(maker, dict) and isinstance(maker.get("file"), str):
        maker["file"] = resolve_data_path(maker["file"], path.parent)
    coast = raw.get("coast") if isinstance(raw, dict) else None
    if isinstance(coast, dict):
        for key in ("mesh", "raster", "profile"):
            if isinstance(coast.get(key), str):
                coast[key] = resolve_data_path(coast[key], path.parent)
    bodies = raw.get("bodies")
    for body in bodies if isinstance(bodies, list) else []:
        shape = body.get("shape") if isinstance(body, dict) else None
        if isinstance(shape, dict) and shape.get("type") == "mesh" and isinstance(shape.get("file"), str):
            shape["file"] = resolve_data_path(shape["file"], path.parent)
    return parse_config(raw, source=str(path))
