"""The coastline as one sampled SDF: from a mesh, a bathymetry raster or a cross-shore
profile, scaled, moved to the origin and placed, with the domain's extents derived
from it when the config leaves them out."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from sphjax.errors import ConfigError
from sphjax.geometry.grid import GridSDF
from sphjax.geometry.mesh import GeometryError, load_mesh, mesh_grid_sdf
from sphjax.geometry.terrain import check_shoreline, heightfield_sdf, load_profile, load_raster, profile_sdf


def check_nodes(what: str, lower, upper, spacing: float, max_nodes: int | None, key: str) -> None:
    """Refuse, before anything is allocated, a lattice of more than ``max_nodes`` nodes of
    ``spacing`` over the box [lower, upper] (the fluid fill and the SDF grids are sampled on it)."""
    if max_nodes is None:
        return
    extent = np.asarray(upper, float) - np.asarray(lower, float)
    nodes = float(np.prod(np.floor(extent / spacing) + 1))
    if nodes > max_nodes:
        raise ConfigError(f"{key} = {spacing:g} m over {what} ({' x '.join(f'{e:.4g}' for e in extent)} m) makes "
                          f"about {nodes:.3g} lattice nodes, above the limit {max_nodes:,}: coarsen {key} "
                          "(--max-particles N raises the limit to 10 N nodes; --allow-large lifts it)")


def build_coast(coast, dim: int, spacing: float, padding: float, domain=None, water_level=None,
                headroom: float = 0.0, max_nodes: int | None = None):
    """Load a coast config section and sample its SDF.

    Args:
      coast: ``config.Coast``.
      dim: 2 or 3.
      spacing: default SDF grid spacing (the particle spacing), m.
      padding: extra margin of the grid beyond the domain, m (>= the kernel support).
      domain: (lower, upper) if the config gives the domain, else None (derived here).
      water_level: still-water level, m, if a water region is used (checked to cross the ground).
      headroom: space above the higher of ground and water in a derived domain, m.
      max_nodes: refuse (ConfigError, before sampling) an SDF grid of more nodes; None: no limit.

    Returns:
      (grid, lower, upper): the GridSDF and the domain corners (D,) in m.
    """
    from sphjax.data import resolve_data_path
    coast = coast.model_copy(update={k: resolve_data_path(getattr(coast, k))
                                     for k in ("mesh", "raster", "profile") if getattr(coast, k)})
    h = coast.sdf_spacing or spacing
    scale = np.broadcast_to(np.asarray(coast.scale, float), (3,)) * (coast.froude_scale or 1.0)
    offset = np.zeros(dim) if coast.offset is None else np.asarray(coast.offset, float)
    if coast.mesh:
        mesh = load_mesh(coast.mesh, scale=scale, repair=coast.repair)
        mesh.apply_translation(offset)
        lo, hi = mesh.bounds[0].copy(), mesh.bounds[1].copy()
        source = coast.mesh
        ground_top = hi[2]
        sampler = lambda lo_, hi_: mesh_grid_sdf(mesh, h, lo_, hi_)
        zmin = lo[2]
    elif coast.raster:
        x, y, z = load_raster(coast.raster, coast.variable, window=coast.window, cell=coast.cell)
        x, y, z = x * scale[0], y * scale[1], z * scale[2]
        source = coast.raster
        if dim == 3:
            x, y, z = x + offset[0], y + offset[1], z + offset[2]
            lo = np.array([x[0], y[0], z.min()])
            hi = np.array([x[-1], y[-1], z.max()])
            sampler = lambda lo_, hi_: heightfield_sdf(x, y, z, lo_, hi_, h)
        else:
            if not y[0] <= coast.slice_y <= y[-1]:
                raise GeometryError(f"{source}: coast.slice_y = {coast.slice_y:g} m is outside the raster's "
                                    f"y range [{y[0]:g}, {y[-1]:g}] m")
            k = int(np.argmin(np.abs(y - coast.slice_y)))
            px, pz = x + offset[0], z[k] + offset[1]
            z = pz
            lo = np.array([px[0], pz.min()])
            hi = np.array([px[-1], pz.max()])
            sampler = lambda lo_, hi_: profile_sdf(px, pz, lo_, hi_, h)
        ground_top = hi[-1]
        zmin = lo[-1]
    else:
        px, pz = load_profile(coast.profile)
        px, pz = px * scale[0] + offset[0], pz * scale[1] + offset[1]
        z = pz
        source = coast.profile
        lo = np.array([px[0], pz.min()])
        hi = np.array([px[-1], pz.max()])
        ground_top = hi[1]
        zmin = lo[1]
        sampler = lambda lo_, hi_: profile_sdf(px, pz, lo_, hi_, h)
    if water_level is not None:
        if coast.mesh:
            if not zmin < water_level < ground_top:
                raise GeometryError(f"{source}: no shoreline in the domain: the mesh spans z in "
                                    f"[{zmin:.3g}, {ground_top:.3g}] m, which does not cross the water "
                                    f"level {water_level:g} m")
        else:
            check_shoreline(z, water_level, source + (" (coast.window)" if coast.window is not None else ""))
    if domain is None:
        lower, upper = lo, hi.copy()
        upper[-1] = max(ground_top, water_level if water_level is not None else ground_top) + headroom
    else:
        lower, upper = (np.asarray(a, float) for a in domain)
    check_nodes(f"the coast {Path(source).name!r}", lower - padding, upper + padding, h, max_nodes,
                "coast.sdf_spacing" if coast.sdf_spacing else "particles.spacing")
    grid: GridSDF = sampler(lower - padding, upper + padding)
    return grid, lower, upper
