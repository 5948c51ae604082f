"""Bathymetry and topography as solids: a raster ``elevation(y, x)`` (netCDF, as GEBCO
distributes it, read with xarray) or a 2D cross-shore profile (x, z) becomes a signed
distance field, negative below the ground."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from sphjax.geometry.grid import GridSDF, sample_grid
from sphjax.geometry.mesh import GeometryError

EARTH_RADIUS = 6_371_000.0  # m
ELEVATION_NAMES = ("elevation", "z", "Band1", "depth", "topo", "bathymetry")


def load_raster(path, variable: str | None = None, window=None, cell: float | None = None):
    """Read an elevation raster with xarray, cropped to ``window`` (a ``config.Window``: lon/lat
    degrees or x/y in the raster's units) and resampled (bilinear) to cells of ``cell`` m.

    Returns:
      (x, y, elevation): (nx,), (ny,) coordinates in m (lon/lat are projected about the
      raster's centre, equirectangular) and (ny, nx) elevation in m (positive up).

    Raises:
      GeometryError naming the file: missing file, no 2D elevation variable,
      coordinates that are not 1D and monotonic, or a window outside the raster or holding
      fewer than 2 x 2 of its cells (naming the key coast.window.<axis>).
    """
    import xarray as xr

    path = Path(path)
    if not path.is_file():
        raise GeometryError(f"raster file {str(path)!r} does not exist")
    try:
        ds = xr.open_dataset(path)
    except Exception as e:
        raise GeometryError(f"raster file {str(path)!r} could not be read: {e}") from None
    with ds:
        names = [variable] if variable else [n for n in ELEVATION_NAMES if n in ds] or \
            [n for n, v in ds.data_vars.items() if v.ndim == 2]
        if not names or names[0] not in ds or ds[names[0]].ndim != 2:
            raise GeometryError(f"raster file {str(path)!r}: no 2D elevation variable "
                                f"(looked for {variable or ', '.join(ELEVATION_NAMES)})")
        da = ds[names[0]]
        ydim, xdim = da.dims
        x = np.asarray(ds[xdim].values, float)
        y = np.asarray(ds[ydim].values, float)
        z = np.asarray(da.values, float)
        if names[0] == "depth":
            z = -z
        geographic = xdim.lower().startswith("lon") or ydim.lower().startswith("lat")
    for axis, c in (("x", x), ("y", y)):
        if c.ndim != 1 or c.size < 2:
            raise GeometryError(f"raster file {str(path)!r}: the {axis} coordinate must be 1D with at least "
                                f"two values (it has shape {c.shape}); a raster of one cell has no slope")
        d = np.diff(c)
        if not (np.all(d > 0) or np.all(d < 0)) or not np.all(np.isfinite(c)):
            k = int(np.nonzero(~((d > 0) if d[0] > 0 else (d < 0)))[0][0]) + 1 if np.all(np.isfinite(c)) else 0
            raise GeometryError(f"raster file {str(path)!r}: the {axis} coordinate must be finite and strictly "
                                f"monotonic, but it turns at index {k} ({c[k - 1 if k else 0]:g} then {c[k]:g})")
    if not np.any(np.isfinite(z)):
        raise GeometryError(f"raster file {str(path)!r}: the elevation {names[0]!r} holds no finite value")
    if window is not None:
        x, y, z = _crop(path, x, y, z, window, geographic)
    if geographic:
        lat0 = np.deg2rad(0.5 * (y.min() + y.max()))
        x = EARTH_RADIUS * np.cos(lat0) * np.deg2rad(x - x.min())
        y = EARTH_RADIUS * np.deg2rad(y - y.min())
    if x[0] > x[-1]:
        x, z = x[::-1], z[:, ::-1]
    if y[0] > y[-1]:
        y, z = y[::-1], z[::-1, :]
    x, y, z = x - x[0], y - y[0], np.where(np.isfinite(z), z, np.nanmin(z))
    if cell is not None:
        from scipy.interpolate import RegularGridInterpolator
        nx, ny = max(int(round(x[-1] / cell)), 1) + 1, max(int(round(y[-1] / cell)), 1) + 1
        xs, ys = np.linspace(0, x[-1], nx), np.linspace(0, y[-1], ny)
        f = RegularGridInterpolator((y, x), z)
        yy, xx = np.meshgrid(ys, xs, indexing="ij")
        z = f(np.stack([yy.ravel(), xx.ravel()], axis=1)).reshape(ny, nx)
        x, y = xs, ys
    return x, y, z


def _crop(path, x, y, z, window, geographic: bool):
    """The raster inside ``window``; errors name the key coast.window.<axis>."""
    keys = ("lon", "lat") if geographic else ("x", "y")
    other = ("x", "y") if geographic else ("lon", "lat")
    for k in other:
        if getattr(window, k) is not None:
            raise GeometryError(f"coast.window.{k}: the raster {str(path)!r} is "
                                f"{'geographic (lon/lat)' if geographic else 'projected (x/y)'}; "
                                f"give the window as {keys[0]}/{keys[1]}")
    for k, c, axis in ((keys[0], x, 1), (keys[1], y, 0)):
        w = getattr(window, k)
        if w is None:
            continue
        lo, hi = min(c[0], c[-1]), max(c[0], c[-1])
        if w[0] < lo - 1e-9 * abs(hi - lo) or w[1] > hi + 1e-9 * abs(hi - lo):
            raise GeometryError(f"coast.window.{k}: [{w[0]:g}, {w[1]:g}] is outside the raster's {k} range "
                                f"[{lo:g}, {hi:g}] ({str(path)!r})")
        sel = (c >= w[0]) & (c <= w[1])
        if sel.sum() < 2:
            raise GeometryError(f"coast.window.{k}: [{w[0]:g}, {w[1]:g}] holds {int(sel.sum())} of the raster's "
                                f"cells along {k} ({str(path)!r}); give a window at least two cells wide")
        if axis == 1:
            x, z = x[sel], z[:, sel]
        else:
            y, z = y[sel], z[sel, :]
    return x, y, z


def check_shoreline(z, water_level: float, source: str):
    """Raise if the ground never crosses the still-water level (no shoreline in the domain)."""
    if not (np.nanmin(z) < water_level < np.nanmax(z)):
        raise GeometryError(f"{source}: no shoreline in the domain: elevation spans "
                            f"[{np.nanmin(z):.3g}, {np.nanmax(z):.3g}] m, which does not cross the "
                            f"water level {water_level:g} m")


def heightfield_sdf(x, y, z, lower, upper, spacing, refine: int = 4) -> GridSDF:
    """Signed distance to the ground surface ``z = e(x, y)`` on a 3D grid.

    The surface is resampled bilinearly ``refine`` times finer than ``spacing`` and the
    unsigned distance found with a k-d tree; the sign is negative below the ground.
    """
    from scipy.interpolate import RegularGridInterpolator

    ground = RegularGridInterpolator((y, x), z, bounds_error=False, fill_value=None)
    lower = np.asarray(lower, float)
    upper = np.asarray(upper, float)
    h = spacing / refine
    xs = np.arange(lower[0] - spacing, upper[0] + spacing + h, h)
    ys = np.arange(lower[1] - spacing, upper[1] + spacing + h, h)
    gx, gy = np.meshgrid(xs, ys, indexing="xy")
    gz = ground(np.stack([gy.ravel(), gx.ravel()], -1))
    from scipy.spatial import cKDTree
    tree = cKDTree(np.stack([gx.ravel(), gy.ravel(), gz], -1))

    def f(p):
        dist, _ = tree.query(p)
        below = p[:, 2] < ground(np.stack([p[:, 1], p[:, 0]], -1))
        return np.where(below, -dist, dist)

    return sample_grid(f, lower, upper, spacing)


def load_profile(path):
    """Read a cross-shore profile CSV with columns x, z (m; ``#`` comment lines allowed).

    Returns (x, z), x strictly increasing as written.  Raises GeometryError naming the file
    (and the data row, counted from 1 after the header) for a missing or unreadable file,
    fewer than two rows, a value that is not a finite number, or x that does not increase
    (a folded or repeated profile is not sorted silently: it is probably a wrong column).
    """
    path = Path(path)
    if not path.is_file():
        raise GeometryError(f"profile file {str(path)!r} does not exist")
    try:
        data = np.loadtxt(path, delimiter=",", comments="#", skiprows=_header_rows(path), ndmin=2)
    except (ValueError, UnicodeDecodeError) as e:
        raise GeometryError(f"profile file {str(path)!r}: expected two numeric columns x, z: "
                            f"{str(e).splitlines()[0]}") from None
    if data.shape[1] < 2 or data.shape[0] < 2:
        raise GeometryError(f"profile file {str(path)!r}: expected at least two rows of x, z "
                            f"(found {data.shape[0]} row(s) of {data.shape[1]} column(s))")
    bad = np.nonzero(~np.all(np.isfinite(data[:, :2]), axis=1))[0]
    if bad.size:
        raise GeometryError(f"profile file {str(path)!r}: data row {bad[0] + 1} is not finite "
                            f"(x, z = {data[bad[0], 0]:g}, {data[bad[0], 1]:g})")
    step = np.diff(data[:, 0])
    back = np.nonzero(step <= 0)[0]
    if back.size:
        k = back[0] + 1
        what = "repeats" if step[back[0]] == 0 else "goes back from"
        raise GeometryError(f"profile file {str(path)!r}: x must increase along the profile, but data row {k + 1} "
                            f"(x = {data[k, 0]:g}) {what} the row before (x = {data[k - 1, 0]:g}); "
                            "a profile that folds back is not a ground line z(x)")
    return data[:, 0], data[:, 1]


def _header_rows(path):
    for k, line in enumerate(Path(path).read_text().splitlines()):
        if line.startswith("#") or not line.strip():
            continue
        try:
            [float(v) for v in line.split(",")]
            return 0
        except ValueError:
            return k + 1          # skip everything up to and including the header row
    return 0


def profile_sdf(px, pz, lower, upper, spacing) -> GridSDF:
    """Signed distance to the polyline ground z = profile(x) on a 2D grid (exact
    distance to the segments; negative below the ground)."""
    a = np.stack([px[:-1], pz[:-1]], -1)
    b = np.stack([px[1:], pz[1:]], -1)

    def f(p):
        ab = b - a
        t = np.clip(np.einsum("mkd,kd->mk", p[:, None, :] - a[None], ab) / np.sum(ab * ab, -1), 0, 1)
        near = a[None] + t[..., None] * ab[None]
        dist = np.min(np.linalg.norm(p[:, None, :] - near, axis=-1), axis=1)
        below = p[:, 1] < np.interp(p[:, 0], px, pz)
        return np.where(below, -dist, dist)

    return sample_grid(f, lower, upper, spacing)
