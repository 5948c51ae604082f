"""Coastline meshes (STL, OBJ, PLY, GLB via trimesh): load, check, scale, move to the
origin, and turn into a sampled signed-distance grid (negative inside the solid)."""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np

from sphjax.errors import GeometryError
from sphjax.geometry.grid import GridSDF, sample_grid

SUFFIXES = {".stl", ".obj", ".ply", ".glb", ".gltf", ".off"}


def load_mesh(path, scale=1.0, repair: bool = False, to_origin: bool = True):
    """Load a triangle mesh and prepare it as a solid.

    Args:
      path: mesh file (STL, OBJ, PLY or GLB).
      scale: float or (3,) factors applied to the model's coordinates (model units -> m).
      repair: try to close holes and fix normals if the mesh is not watertight.
      to_origin: translate so that the mesh's bounding box starts at the origin.

    Returns:
      a watertight ``trimesh.Trimesh`` in metres.

    Raises:
      GeometryError: the file is missing or unreadable, the mesh is empty, or it is not
        watertight (and ``repair`` is off or could not close it).
    """
    import trimesh

    path = Path(path)
    if not path.is_file():
        raise GeometryError(f"mesh file {str(path)!r} does not exist")
    if path.suffix.lower() not in SUFFIXES:
        raise GeometryError(f"mesh file {str(path)!r}: unsupported format {path.suffix!r}; use one of {sorted(SUFFIXES)}")
    try:
        mesh = trimesh.load(path, force="mesh")
    except Exception as e:  # trimesh raises many types for bad files
        raise GeometryError(f"mesh file {str(path)!r} could not be read: {e}") from None
    if not isinstance(mesh, trimesh.Trimesh) or mesh.is_empty or len(mesh.faces) == 0:
        raise GeometryError(f"mesh file {str(path)!r}: the mesh is empty (no triangles)")
    if not mesh.is_watertight:
        if repair:
            mesh.merge_vertices()
            trimesh.repair.fill_holes(mesh)
            trimesh.repair.fix_normals(mesh)
        if not mesh.is_watertight:
            edges = trimesh.grouping.group_rows(mesh.edges_sorted, require_count=1)
            hint = "repair could not close it" if repair else "set repair: true to try to close it"
            raise GeometryError(f"mesh file {str(path)!r}: the mesh is not watertight "
                                f"({len(edges)} open edges); {hint}")
    mesh = mesh.copy()
    mesh.apply_scale(scale)
    check_solid(mesh, path)
    if mesh.volume < 0:
        mesh.invert()
    if to_origin:
        mesh.apply_translation(-mesh.bounds[0])
    return mesh


def check_solid(mesh, path) -> None:
    """Raise GeometryError naming ``path`` if a watertight mesh encloses no volume (flat, or
    scaled to nothing) or is made of bodies that pass through each other (a self-intersecting
    surface has no well-defined inside, so its signed distance would be wrong)."""
    extent = mesh.bounds[1] - mesh.bounds[0]
    box = float(np.prod(extent))
    if not np.all(np.isfinite(mesh.vertices)):
        raise GeometryError(f"mesh file {str(path)!r}: some vertex coordinates are not finite")
    if box <= 0 or abs(mesh.volume) <= 1e-9 * box:
        raise GeometryError(f"mesh file {str(path)!r}: the mesh encloses no volume (bounding box "
                            f"{' x '.join(f'{e:.3g}' for e in extent)} m, volume {abs(mesh.volume):.3g} m^3)")
    if mesh.body_count < 2:
        return
    bodies = mesh.split(only_watertight=False)
    for i in range(len(bodies)):
        for j in range(i + 1, len(bodies)):
            a, b = bodies[i], bodies[j]
            if np.any(a.bounds[1] < b.bounds[0]) or np.any(b.bounds[1] < a.bounds[0]):
                continue
            if np.any(b.contains(a.vertices)) or np.any(a.contains(b.vertices)):
                raise GeometryError(f"mesh file {str(path)!r}: the mesh is self-intersecting (its bodies {i} and {j} "
                                    "pass through or lie inside each other, so it has no single inside); merge them "
                                    "with a boolean union first")


def mesh_sdf(mesh):
    """Vectorised exact SDF of a watertight mesh, (M, 3) points -> (M,), negative inside."""
    import trimesh

    def f(points):
        return -trimesh.proximity.signed_distance(mesh, np.asarray(points, float))
    return f


#: bump when the sampling changes, so that grids cached by an older version are not read
GRID_CACHE_VERSION = 1


def grid_cache_dir() -> Path:
    """Where sampled mesh SDF grids are kept: $XDG_CACHE_HOME/sphjax/sdf (~/.cache/sphjax/sdf)."""
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "sphjax" / "sdf"


def _grid_key(mesh, lo, hi, spacing) -> str:
    h = hashlib.sha256()
    for a in (np.ascontiguousarray(mesh.vertices, float), np.ascontiguousarray(mesh.faces, np.int64),
              np.asarray(lo, float), np.asarray(hi, float), np.asarray([spacing, GRID_CACHE_VERSION], float)):
        h.update(a.tobytes())
        h.update(str(a.shape).encode())
    return h.hexdigest()[:32]


def mesh_grid_sdf(mesh, spacing: float, lower=None, upper=None, padding: float = 0.0) -> GridSDF:
    """Sample the mesh's SDF on a grid of node spacing <= ``spacing`` over [lower, upper]
    (default: the mesh bounds grown by ``padding``).

    The exact distance of every node (trimesh) takes ~17 s for the bundled bay at its default
    resolution, so the sampled grid is kept on disk (:func:`grid_cache_dir`), keyed by the placed
    mesh's vertices and faces, the box and the spacing, and read back by a later build of the
    same geometry; ``SPHJAX_GEOMETRY_CACHE=0`` turns that off."""
    lo = mesh.bounds[0] - padding if lower is None else np.asarray(lower, float)
    hi = mesh.bounds[1] + padding if upper is None else np.asarray(upper, float)
    if os.environ.get("SPHJAX_GEOMETRY_CACHE", "1") == "0":
        return sample_grid(mesh_sdf(mesh), lo, hi, spacing)
    path = grid_cache_dir() / f"{_grid_key(mesh, lo, hi, spacing)}.npz"
    if path.is_file():
        try:
            with np.load(path) as z:
                return GridSDF(origin=z["origin"], spacing=z["spacing"], values=z["values"])
        except (OSError, ValueError, KeyError):      # a damaged entry: sample afresh and replace it
            pass
    grid = sample_grid(mesh_sdf(mesh), lo, hi, spacing)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f"{path.stem}.{os.getpid()}.tmp.npz")
        np.savez(tmp, origin=grid.origin, spacing=grid.spacing, values=grid.values)
        os.replace(tmp, path)
    except OSError:                                  # a read-only cache: the grid is still right
        pass
    return grid
