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
    """The first comment line of a bundled config (what it is), or ''."""
    for line in Path(path).read_text().splitlines():
        if line.startswith("#"):
            return line.lstrip("# ").strip()
        if line.strip():
            break
    return ""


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
