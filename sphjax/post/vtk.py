"""A finished run folder as VTK files for ParaView: a ``.pvd`` time series of the particles
with their fields, and the coast, each solid and the domain box as surfaces.

Layout of the export folder (default ``RUN_DIR/vtk``)::

  particles.pvd                 the time series (open this in ParaView)
  particles/frame_NNNNNN.vtu    one file per saved frame (NNNNNN: its index in result.nc), VTK_VERTEX
                                cells, every particle variable of result.nc as point data named
                                ``name [units]`` (a flag, which has no units, by its name)
  solids/<name>.vtu             the coast and each solid: triangles (3D), line segments (2D), the
                                zero level set of the coast's grid in result.nc or of the solid's
                                SDF (from config.yaml) sampled at half the particle spacing
  bodies/<name>.pvd             a rigid body's surface over time (the bodies effect): its shape's
                                surface where it starts (as for a solid), moved to each frame's
                                pose (result.nc's body_position and body_angle or body_rotation)
  bodies/<name>/frame_NNNNNN.vtu  that surface in frame NNNNNN, with the body's velocity at each
                                surface point (v + omega x r) as ``velocity [m s-1]``
  domain.vtu                    the domain box's edges (lines)
  .sphjax-run                   the marker (kind "export"): --force replaces only such a folder

Coordinates: VTK points are always 3D.  A 3D run's positions are written as they are (z
vertical).  A 2D run's coordinates are (x horizontal, second coordinate vertical: gravity is
[0, -g] and the coast SDF's axes are sdf_x, sdf_z), so a 2D point (x, z) becomes (x, 0, z): the
2D scenes lie in the x-z plane, with z up as in the 3D scenes; vectors are padded the same way.
"""
from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from sphjax.errors import ConfigError
from sphjax.rundir import MARKER, Staging, check_out, is_run_dir

KIND = "export"
#: the most grid nodes sampled for one solid's surface (the node spacing grows above it)
MAX_SURFACE_NODES = 4_000_000


@dataclasses.dataclass(frozen=True)
class VTKExport:
    """What :func:`export_vtk` wrote.

    Attributes:
      folder: the export folder.
      pvd: the particles' time series (``folder / "particles.pvd"``).
      frames: frame index in result.nc -> its ``.vtu`` file.
      times: simulated time of each exported frame, s (same order as ``frames``).
      fields: result.nc variable -> point-data array name (with units) in the frame files.
      solids: coast or solid name -> its surface file.
      bodies: rigid body name -> its surface's time series (``.pvd``).
      domain: the domain box's file (None if neither result.nc nor config.yaml gives it).
      notes: messages for the user (a solid with no surface inside the domain, ...).
    """

    folder: Path
    pvd: Path
    frames: dict
    times: tuple
    fields: dict
    solids: dict
    domain: Path | None
    notes: tuple = ()
    bodies: dict = dataclasses.field(default_factory=dict)


def _marker_kind(folder: Path) -> str | None:
    """The ``kind`` in a folder's marker ("" if it cannot be read), or None without one."""
    if not is_run_dir(folder):
        return None
    try:
        return str(json.loads((Path(folder) / MARKER).read_text()).get("kind", ""))
    except (OSError, ValueError, AttributeError):
        return ""


def _check_run_dir(run_dir: Path) -> Path:
    """The result.nc of a run folder; ConfigError naming the path if it is not one."""
    if not run_dir.is_dir():
        raise ConfigError(f"{str(run_dir)!r} is not a run directory (no such folder)")
    kind = _marker_kind(run_dir)
    if kind is None:
        raise ConfigError(f"{str(run_dir)!r} is not a run directory (no {MARKER} marker: "
                          "make one with sphjax run CONFIG --out DIR)")
    if kind not in ("run", ""):
        hint = " (its runs are in its subfolders)" if kind == "comparison" else ""
        raise ConfigError(f"{str(run_dir)!r} is a sphjax {kind} folder, not a run directory{hint}")
    path = run_dir / "result.nc"
    if not path.is_file():
        raise ConfigError(f"{str(run_dir)!r} is not a finished run directory (no result.nc)")
    return path


def _open_result(path: Path):
    import xarray as xr
    try:
        ds = xr.open_dataset(path)
    except Exception as e:                     # netCDF, HDF5 and xarray raise many kinds
        why = (str(e).strip().splitlines() or [""])[0]
        raise ConfigError(f"{str(path)!r} cannot be read as netCDF ({type(e).__name__}: {why})") from None
    pos = ds.get("position")
    if pos is None or pos.dims != ("time", "particle", "dim") or ds.sizes["dim"] not in (2, 3) \
            or ds.sizes["time"] < 1:
        ds.close()
        raise ConfigError(f"{str(path)!r} is not a sphjax result (no position variable of dims "
                          "(time, particle, dim) with 2 or 3 dims and at least one frame)")
    return ds


def _array_name(var) -> str:
    """``name [units]`` (just the name if the variable has no units)."""
    units = var.attrs.get("units")
    return f"{var.name} [{units}]" if units not in (None, "") else str(var.name)


def _to_3d(a: np.ndarray, dim: int) -> np.ndarray:
    """(N, D) -> (N, 3): 3D unchanged; 2D (x, z) -> (x, 0, z)."""
    if dim == 3:
        return a
    out = np.zeros((a.shape[0], 3), a.dtype)
    out[:, 0], out[:, 2] = a[:, 0], a[:, 1]
    return out


def particle_fields(ds) -> list[str]:
    """The variables of a result Dataset with a particle dimension (position excluded: it is
    the points), in the Dataset's order."""
    out = []
    for name, var in ds.data_vars.items():
        rest = [d for d in var.dims if d not in ("time", "particle")]
        if name != "position" and "particle" in var.dims and len(rest) <= 1:
            out.append(str(name))
    return out


def _frame_point_data(ds, names, k: int, dim: int) -> dict:
    data = {}
    for name in names:
        var = ds[name]
        a = var.isel(time=k) if "time" in var.dims else var
        a = a.transpose("particle", ...).values
        if a.ndim == 2 and "dim" in var.dims:
            a = _to_3d(a, dim)
        data[_array_name(var)] = np.ascontiguousarray(a)
    return data


def _write_pvd(path: Path, entries) -> None:
    """A ParaView collection of (time, relative file) entries."""
    lines = ['<?xml version="1.0"?>',
             '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
             "  <Collection>"]
    lines += [f'    <DataSet timestep="{float(t)!r}" group="" part="0" file={quoteattr(f)}/>' for t, f in entries]
    lines += ["  </Collection>", "</VTKFile>", ""]
    path.write_text("\n".join(lines))


def _safe_name(name: str, taken: set) -> str:
    base = re.sub(r"[^A-Za-z0-9._-]", "_", name).strip(".") or "solid"
    out, k = base, 2
    while out.lower() in taken or out.lower() == "domain":
        out, k = f"{base}_{k}", k + 1
    taken.add(out.lower())
    return out


# ------------------------------------------------------------------ surfaces
def surface_mesh(values: np.ndarray, origin, spacing):
    """The zero level set of a sampled SDF (negative inside) as a meshio Mesh.

    3D: marching cubes, triangles facing out of the solid, with unit normals as point data
    ``normal [1]``; 2D: the zero contours as line segments in the x-z plane ((x, z) -> (x, 0, z)).
    Returns None if the SDF does not cross zero on the grid.

    Args:
      values: (n_0, ..., n_{D-1}) node values, m.
      origin, spacing: (D,) position of node 0 and node spacing, m.
    """
    import meshio
    from skimage import measure
    values = np.asarray(values, np.float64)
    origin, spacing = np.asarray(origin, float), np.asarray(spacing, float)
    if not (np.nanmin(values) < 0.0 < np.nanmax(values)):
        return None
    if values.ndim == 3:
        verts, faces, normals, _ = measure.marching_cubes(values, level=0.0, spacing=tuple(spacing),
                                                          allow_degenerate=False)
        if len(faces) == 0:
            return None
        # for an SDF negative inside, the default winding faces out; skimage's normals point
        # down the gradient, into the solid
        return meshio.Mesh(verts + origin, [("triangle", faces.astype(np.int64))],
                           point_data={"normal [1]": -normals.astype(np.float64)})
    points, segments = [], []
    start = 0
    for c in measure.find_contours(values, 0.0):
        xz = origin + c * spacing
        points.append(_to_3d(xz, 2))
        segments.append(start + np.stack([np.arange(len(c) - 1), np.arange(1, len(c))], -1))
        start += len(c)
    if not segments:
        return None
    return meshio.Mesh(np.concatenate(points), [("line", np.concatenate(segments).astype(np.int64))])


def _sample_solid(shape, lower, upper, spacing: float):
    """(values, origin, spacing) of a solid's SDF sampled over its bounds in the domain plus a
    margin, nodes at most ``spacing`` apart (coarser if there would be more than
    :data:`MAX_SURFACE_NODES`)."""
    import jax
    import jax.numpy as jnp

    from sphjax.geometry.grid import sample_grid
    from sphjax.geometry.shapes import shape_sdf
    lo, hi = shape.bounds(lower, upper)
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    dim = lo.size
    h = max(spacing, float(np.prod(hi - lo + 4 * spacing) / MAX_SURFACE_NODES) ** (1.0 / dim))
    lo, hi = lo - 2 * h, hi + 2 * h
    params = {k: jnp.asarray(v) for k, v in shape.params().items()}
    kind = shape.kind
    f = jax.jit(jax.vmap(lambda x: shape_sdf(kind, x, params)))
    grid = sample_grid(lambda pts: np.asarray(f(jnp.asarray(pts))), lo, hi, h)
    return grid.values, grid.origin, grid.spacing


def _grid_of(ds, name):
    """(values, origin, spacing) of a ``<name>_sdf`` grid in result.nc."""
    var = ds[f"{name}_sdf"]
    axes = list(var.dims)
    coords = [np.asarray(ds[a].values, float) for a in axes]
    spacing = np.array([(c[-1] - c[0]) / max(len(c) - 1, 1) for c in coords])
    return var.values, np.array([c[0] for c in coords]), spacing


def _sdf_grids(ds, dim: int) -> list[str]:
    axes = ("sdf_x", "sdf_y", "sdf_z") if dim == 3 else ("sdf_x", "sdf_z")
    return [str(n)[:-4] for n, v in ds.data_vars.items() if str(n).endswith("_sdf") and v.dims == axes]


def _domain_mesh(lower, upper):
    import meshio
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    if lower.size == 2:
        corners = _to_3d(np.array([[lower[0], lower[1]], [upper[0], lower[1]],
                                   [upper[0], upper[1]], [lower[0], upper[1]]]), 2)
        lines = [[0, 1], [1, 2], [2, 3], [3, 0]]
    else:
        corners = np.array([[(lower, upper)[(k >> a) & 1][a] for a in range(3)] for k in range(8)])
        lines = [[k, k | (1 << a)] for k in range(8) for a in range(3) if not k & (1 << a)]
    return meshio.Mesh(corners, [("line", np.asarray(lines, np.int64))])


def _load_config(run_dir: Path):
    from sphjax.config import parse_config, read_yaml
    path = run_dir / "config.yaml"
    if not path.is_file():
        raise ConfigError(f"{str(run_dir)!r} is not a run directory (no config.yaml)")
    return parse_config(read_yaml(path), source=str(path))


def _write_frames(folder: Path, ds, path: Path, names, ks) -> dict:
    """``particles/frame_NNNNNN.vtu`` for the frames ``ks`` and ``particles.pvd`` listing them;
    returns frame index -> file (relative to ``folder``)."""
    import meshio
    dim = ds.sizes["dim"]
    times = np.asarray(ds["time"].values, float)
    (folder / "particles").mkdir()
    frames = {}
    for k in ks:
        try:
            pos = _to_3d(np.ascontiguousarray(ds["position"].isel(time=k).values), dim)
            point_data = _frame_point_data(ds, names, k, dim)
        except (OSError, RuntimeError, ValueError) as e:     # a damaged file opens, then fails here
            raise ConfigError(f"{str(path)!r}: cannot read frame {k} ({type(e).__name__}: {e})") from None
        cells = [("vertex", np.arange(pos.shape[0], dtype=np.int64)[:, None])]
        frames[k] = f"particles/frame_{k:06d}.vtu"
        meshio.write(folder / frames[k], meshio.Mesh(pos, cells, point_data=point_data), file_format="vtu")
    _write_pvd(folder / "particles.pvd", [(times[k], rel) for k, rel in frames.items()])
    return frames


def _write_solids(folder: Path, ds, conf):
    """``solids/<name>.vtu`` for the coasts (their grids in result.nc) and the solids (their
    SDFs from the config, sampled at half the particle spacing), and ``domain.vtu``; returns
    (name -> file, the domain's file or None, notes), files relative to ``folder``."""
    import meshio
    (folder / "solids").mkdir()
    spacing = float(ds.attrs.get("spacing", conf.particles.spacing))
    if "domain_lower" in ds.attrs:
        lower, upper = np.atleast_1d(ds.attrs["domain_lower"]), np.atleast_1d(ds.attrs["domain_upper"])
    elif conf.domain is not None:
        lower, upper = np.asarray(conf.domain.lower, float), np.asarray(conf.domain.upper, float)
    else:
        lower = upper = None
    solid_names = {s.name for s in conf.solids}
    surfaces = [(name, lambda name=name: _grid_of(ds, name))
                for name in _sdf_grids(ds, ds.sizes["dim"]) if name not in solid_names]
    notes = []
    if conf.solids and lower is None:
        notes.append("neither result.nc nor config.yaml gives the domain: the solids' surfaces are not written")
    elif conf.solids:
        surfaces += [(s.name, lambda s=s: _sample_solid(s.shape, lower, upper, 0.5 * spacing))
                     for s in conf.solids]
    solids, taken = {}, set()
    for name, sample in surfaces:
        mesh = surface_mesh(*sample())
        if mesh is None:
            notes.append(f"{name}: no surface inside its sampled box; not written")
            continue
        solids[name] = f"solids/{_safe_name(name, taken)}.vtu"
        meshio.write(folder / solids[name], mesh, file_format="vtu")
    domain = None
    if lower is not None:
        domain = "domain.vtu"
        meshio.write(folder / domain, _domain_mesh(lower, upper), file_format="vtu")
    return solids, domain, tuple(notes)


def _body_rotations(ds, b: int, ks, dim: int) -> np.ndarray:
    """(len(ks), D, D) rotation of body ``b`` in the frames ``ks`` (2D: from body_angle)."""
    if dim == 2:
        a = np.asarray(ds["body_angle"].isel(body=b).values, float)[ks]
        c, s = np.cos(a), np.sin(a)
        return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
    return np.asarray(ds["body_rotation"].isel(body=b).transpose("time", "dim", "axis").values, float)[ks]


def _body_extent(shape):
    """(lower, upper) corners of a box that holds a body's shape where it starts."""
    if shape.type in ("box", "mesh"):
        return shape.bounds(None, None)
    p = shape.params()
    c = np.asarray(p["center"], float)
    half = np.full(c.shape, float(p["radius"]))
    if shape.type == "cylinder":
        half[-1] = float(p["half_height"])
    return c - half, c + half


def _write_bodies(folder: Path, ds, conf, ks, spacing: float):
    """``bodies/<name>.pvd`` and its frame files for each rigid body of the run: the surface
    of its shape where it starts, moved rigidly to each frame's pose; returns (name -> pvd
    file relative to ``folder``, notes)."""
    import meshio
    if not conf.bodies:
        return {}, ()
    if "body_position" not in ds:
        return {}, ("result.nc has no body_position: the bodies' surfaces are not written",)
    dim = ds.sizes["dim"]
    times = np.asarray(ds["time"].values, float)
    names = [str(n) for n in ds["body"].values]
    (folder / "bodies").mkdir()
    out, notes, taken = {}, [], set()
    for body in conf.bodies:
        if body.name not in names:
            notes.append(f"body {body.name}: not in result.nc; not written")
            continue
        b = names.index(body.name)
        lo, hi = _body_extent(body.shape)
        mesh = surface_mesh(*_sample_solid(body.shape, lo, hi, 0.5 * spacing))
        if mesh is None:
            notes.append(f"body {body.name}: no surface on its sampled grid; not written")
            continue
        centre = np.asarray(body.shape.params()["center"], float)
        rest = (mesh.points[:, [0, 2]] if dim == 2 else mesh.points) - centre   # about the origin
        normals = mesh.point_data.get("normal [1]")
        origin = np.asarray(ds["body_position"].isel(body=b).values, float)[ks]
        velocity = np.asarray(ds["body_velocity"].isel(body=b).values, float)[ks]
        omega = np.asarray(ds["body_angular_velocity"].isel(body=b).values, float)[ks]
        rot = _body_rotations(ds, b, ks, dim)
        stem = _safe_name(body.name, taken)
        (folder / "bodies" / stem).mkdir()
        entries = []
        for j, k in enumerate(ks):
            r = rest @ rot[j].T
            if dim == 2:
                u = velocity[j] + omega[j] * np.stack([-r[:, 1], r[:, 0]], -1)
            else:
                u = velocity[j] + np.cross(omega[j], r)
            data = {"velocity [m s-1]": _to_3d(u, dim)}
            if normals is not None:
                data["normal [1]"] = normals @ rot[j].T
            rel = f"bodies/{stem}/frame_{k:06d}.vtu"
            meshio.write(folder / rel, meshio.Mesh(_to_3d(origin[j] + r, dim), mesh.cells, point_data=data),
                         file_format="vtu")
            entries.append((times[k], f"{stem}/frame_{k:06d}.vtu"))
        out[body.name] = f"bodies/{stem}.pvd"
        _write_pvd(folder / out[body.name], entries)
    return out, tuple(notes)


# ------------------------------------------------------------------ the export
def export_vtk(run_dir, out=None, force: bool = False, every: int = 1, fields=None) -> VTKExport:
    """Write a run folder's particles and solids as VTK files (see the module docstring).

    The export is written into a hidden sibling of ``out`` and moved into place at the end,
    so a failure leaves nothing behind.

    Args:
      run_dir: a folder written by ``sphjax run`` (its marker, config.yaml and result.nc).
      out: the export folder (default ``run_dir / "vtk"``).
      force: replace ``out`` if it exists and is an earlier export (its marker's kind is
        ``export``); any other folder is refused.
      every: export every ``every``-th frame (frames 0, every, 2 every, ...).
      fields: the particle variables of result.nc to write (default: all; ``position`` is
        always written, as the points).

    Returns:
      A :class:`VTKExport` of what was written.

    Raises:
      ConfigError: naming the path or value at fault: not a run folder, a missing or
        unreadable result.nc or config.yaml, an unknown field, ``every`` below 1, an
        existing ``out`` without ``force`` or one that the exporter did not write.
    """
    run_dir = Path(run_dir)
    if int(every) != every or every < 1:
        raise ConfigError(f"--every {every}: give a whole number of at least 1")
    path = _check_run_dir(run_dir)
    conf = _load_config(run_dir)
    with _open_result(path) as ds:
        available = particle_fields(ds)
        if fields is None:
            names = available
        else:
            wanted = [f.strip() for f in fields if f.strip()]
            for f in wanted:
                if f != "position" and f not in available:
                    raise ConfigError(f"--fields: {f!r} is not a particle field of {str(path)!r} "
                                      f"(its fields: position, {', '.join(available)})")
            names = [f for f in available if f in wanted]
        out = check_out(run_dir / "vtk" if out is None else out, force=force, kind="export")
        if out.exists() and _marker_kind(out) != KIND:
            raise ConfigError(f"--force: {str(out)!r} is a sphjax {_marker_kind(out) or 'unknown'} folder, "
                              "not an export; it is not replaced: choose another folder with --out")
        times = np.asarray(ds["time"].values, float)
        ks = list(range(0, len(times), int(every)))
        with Staging(out, kind=KIND) as stage:
            frames = _write_frames(stage.path, ds, path, names, ks)
            solids, domain, notes = _write_solids(stage.path, ds, conf)
            spacing = float(ds.attrs.get("spacing", conf.particles.spacing))
            bodies, body_notes = _write_bodies(stage.path, ds, conf, ks, spacing)
            folder = stage.commit()
        field_names = {name: _array_name(ds[name]) for name in names}
    return VTKExport(folder=folder, pvd=folder / "particles.pvd",
                     frames={k: folder / rel for k, rel in frames.items()},
                     times=tuple(float(times[k]) for k in ks), fields=field_names,
                     solids={name: folder / rel for name, rel in solids.items()},
                     domain=None if domain is None else folder / domain, notes=notes + body_notes,
                     bodies={name: folder / rel for name, rel in bodies.items()})
