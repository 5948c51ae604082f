"""The data shipped with sphjax: the bundled scenes and design studies (``configs/``,
addressable by name, as in ``sphjax run dam_break_2d``) and the geometry files they use."""
from __future__ import annotations

from pathlib import Path

DATA_DIR = Path(__file__).resolve().parent
CONFIG_DIR = DATA_DIR / "configs"


def bundled_configs() -> dict[str, Path]:
    """Name -> file of every bundled config (scenes and design studies), sorted by name."""
    return {p.stem: p for p in sorted(CONFIG_DIR.glob("*.yaml"))}


def describe(path: Path) -> str:
    """What a bundled config is: the first sentence of its leading comment, or ''."""
    words = []
    for line in Path(path).read_text().splitlines():
        if not line.startswith("#"):
            break
        words.append(line.lstrip("#").strip())
    text = " ".join(w for w in words if w)
    for end in (". ", ": ", "; "):
        if end in text:
            text = text[:text.index(end)]
    return text.rstrip(".")


def is_study(path: Path) -> bool:
    """Whether a config file is a design study (it names a ``scene``) rather than a scene."""
    import yaml
    try:
        raw = yaml.safe_load(Path(path).read_text())
    except yaml.YAMLError:
        return False
    return isinstance(raw, dict) and "scene" in raw and "dim" not in raw


def find_config(name: str | Path) -> Path | None:
    """The config file ``name`` names: an existing file, else a bundled config of that name
    (with or without ``.yaml``), else None."""
    p = Path(name).expanduser()
    if p.is_file():
        return p
    if p.parent == Path(".") and p.suffix in ("", ".yaml", ".yml"):
        return bundled_configs().get(p.stem)
    return None


def resolve_data_path(name: str, base: str | Path | None = None) -> str:
    """Find a data file (a coast mesh, raster or profile, a paddle series) named in a config.

    A relative name is looked up, in order, relative to ``base`` (the config file's
    folder), the working directory, then the bundled data, so ``coast: {mesh: bay_coast.stl}``
    finds the shipped coast from any folder.  The first match is returned as an absolute
    path; a name found nowhere is returned as given, for the loader to report as missing.
    """
    p = Path(name).expanduser()
    if p.is_absolute():
        return str(p)
    for folder in ([Path(base)] if base is not None else []) + [Path.cwd(), DATA_DIR]:
        if (folder / p).is_file():
            return str((folder / p).resolve())
    return name
