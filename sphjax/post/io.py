"""Host-side output: run results as xarray Datasets with units, written to netCDF."""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np
import xarray as xr

FIELDS = {
    "position": ("m", "particle position"),
    "velocity": ("m s-1", "particle velocity"),
    "density": ("kg m-3", "particle density"),
    "pressure": ("Pa", "particle pressure"),
    "neighbour_count": ("1", "neighbours within the kernel support"),
}


def to_dataset(result) -> xr.Dataset:
    """Frames of a :class:`sphjax.Result` as a Dataset with dims (time, particle, dim)."""
    s = result.scene
    f = result.frames
    dims = ["x", "y", "z"][: s.dim]
    data = {}
    for name, (units, long) in FIELDS.items():
        arr = f[name]
        d = ("time", "particle", "dim") if arr.ndim == 3 else ("time", "particle")
        data[name] = xr.Variable(d, arr, attrs={"units": units, "long_name": long})
    requested = s.config.output.fields
    if requested:
        from sphjax.post.recorders import colour_frames, free_surface, surface_threshold
        colour = colour_frames(s, f)
        threshold = surface_threshold(s)
        if "colour" in requested:
            data["colour"] = xr.Variable(("time", "particle"), colour.astype(np.float32), attrs={
                "units": "1", "long_name": "SPH colour function sum_j V_j W_ij (wall ghosts included)"})
        if "free_surface" in requested:
            data["free_surface"] = xr.Variable(("time", "particle"), free_surface(colour, threshold).astype(np.int8), attrs={
                "units": "1", "long_name": f"free-surface particle (colour < {threshold:.3f})",
                "threshold": threshold})
    if s.wavemaker is not None:
        paddle = np.asarray([np.asarray(s.wavemaker.at(float(t))) for t in f["time"]], float)
        data["paddle_position"] = xr.Variable(("time",), paddle[:, 0], attrs={
            "units": "m", "long_name": "wavemaker paddle position x"})
        data["paddle_velocity"] = xr.Variable(("time",), paddle[:, 1], attrs={
            "units": "m s-1", "long_name": "wavemaker paddle velocity"})
    data["status"] = xr.Variable(("time",), f["status"].astype(np.int32),
                                 attrs={"long_name": "status bitmask (0 = ok)", "units": "1"})
    ds = xr.Dataset(data, coords={
        "time": ("time", f["time"].astype(float), {"units": "s", "long_name": "simulated time"}),
        "particle": ("particle", np.arange(f["position"].shape[1]), {"long_name": "particle id"}),
        "dim": ("dim", dims, {"long_name": "spatial dimension"}),
    })
    st = result.stats
    ds.attrs.update({
        "title": f"sphjax run of scene {s.name}",
        "config": json.dumps(s.config.model_dump(mode="json")),
        "dt": s.dt, "smoothing_length": s.smoothing_length, "spacing": s.spacing,
        "sound_speed": s.sound_speed, "particle_mass": s.mass, "steps": int(st["steps"]),
        "wall_time_s": float(st["wall_time"]), "compile_time_s": float(st["compile_time"]),
        "error": result.error or "",
        "domain_lower": np.asarray(s.lower, float), "domain_upper": np.asarray(s.upper, float),
    })
    levels = [b.region.level for b in s.config.fluid if b.region.type == "water"]
    if levels:
        ds.attrs["water_level"] = float(levels[0])
    for name, grid in s.grids.items():           # the coast, for pictures
        axes = ["sdf_x", "sdf_y", "sdf_z"] if grid.dim == 3 else ["sdf_x", "sdf_z"]
        coords = {a: (a, grid.origin[k] + grid.spacing[k] * np.arange(grid.values.shape[k]), {"units": "m"})
                  for k, a in enumerate(axes)}
        ds[f"{name}_sdf"] = xr.DataArray(grid.values.astype(np.float32), dims=axes, coords=coords,
                                         attrs={"units": "m", "long_name": f"signed distance to {name} (negative inside)"})
    return ds


def write_netcdf(ds: xr.Dataset, path: str | Path) -> Path:
    """Write atomically: to a temporary file in the same folder, then rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    os.close(fd)
    try:
        ds.to_netcdf(tmp, engine="netcdf4")
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return path
