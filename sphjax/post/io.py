"""Host-side output: run results as xarray Datasets with units, written to netCDF
following the CF conventions (:data:`CONVENTIONS`; docs/main-job.md, "The output files")."""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np
import xarray as xr

from sphjax.post.cf import (CONVENTIONS, STATUS_BITS, TIME_ATTRS, cf_attrs, grid_axis_attrs,  # noqa: F401
                             status_attrs)

# (units, long_name) of each field.  No CF standard name fits these: the ocean names
# (sea_water_density, sea_water_pressure, sea_water_x_velocity, ...) are for sea water (a
# scene's fluid may be fresh water of any rest density), the pressure here is the EOS gauge
# pressure (sea_water_pressure includes the air's), and the position and velocity are
# vectors along ``dim`` where CF names one component each.  So long_name only.
FIELDS = {
    "position": ("m", "particle position"),
    "velocity": ("m s-1", "particle velocity"),
    "density": ("kg m-3", "particle density"),
    "pressure": ("Pa", "particle pressure"),
    "neighbour_count": ("1", "neighbours within the kernel support"),
}


def _body_variables(scene, f) -> dict:
    """The rigid bodies' frames (``body_*``, :meth:`sphjax.bodies.RigidBodies.frame_record`)
    as variables over (time, body, ...); per metre of depth in 2D."""
    per = " per metre of depth" if scene.dim == 2 else ""
    out = {
        "body_position": xr.Variable(("time", "body", "dim"), f["body_origin"], attrs={
            "units": "m", "long_name": "rigid body origin (the centre of its shape)"}),
        "body_velocity": xr.Variable(("time", "body", "dim"), f["body_velocity"], attrs={
            "units": "m s-1", "long_name": "rigid body velocity"}),
        "body_force": xr.Variable(("time", "body", "dim"), f["body_force"], attrs={
            "units": "N m-1" if scene.dim == 2 else "N", "long_name": f"force of the fluid on the body{per}"}),
        "body_contact_force": xr.Variable(("time", "body", "dim"), f["body_contact_force"], attrs={
            "units": "N m-1" if scene.dim == 2 else "N", "long_name": (
                f"contact force on the body{per} (other bodies, solids, the domain's faces) in the frame's last step")}),
        "body_peak_contact_force": xr.Variable(("time", "body"), f["body_peak_contact_force"], attrs={
            "units": "N m-1" if scene.dim == 2 else "N", "long_name": f"largest contact force on the body so far{per}, "
            "over every step"}),
        "body_peak_contact_time": xr.Variable(("time", "body"), f["body_peak_contact_time"], attrs={
            "units": "s", "long_name": "start of the step of the largest contact force so far"}),
    }
    if "body_peak_part_contact_force" in f:
        out["body_part_contact_force"] = xr.Variable(
            ("time", "body", "contact_part", "dim"), f["body_part_contact_force"], attrs={
                "units": "N m-1" if scene.dim == 2 else "N", "long_name": f"contact force on the body from each "
                f"contact part{per} in the frame's last step (they sum to body_contact_force)"})
        out["body_peak_part_contact_force"] = xr.Variable(
            ("time", "body", "contact_part"), f["body_peak_part_contact_force"], attrs={
                "units": "N m-1" if scene.dim == 2 else "N", "long_name": f"largest contact force on the body from "
                f"each contact part so far{per}, over every step (the body's peak impact on a structure)"})
        out["body_peak_part_contact_time"] = xr.Variable(
            ("time", "body", "contact_part"), f["body_peak_part_contact_time"], attrs={
                "units": "s", "long_name": "start of the step of the largest contact force from the part so far"})
    rot, w, tq = f["body_rotation"], f["body_angular_velocity"], f["body_torque"]
    if scene.dim == 2:
        angle = f["body_angle"] if "body_angle" in f else np.arctan2(rot[..., 1, 0], rot[..., 0, 0])
        out["body_angle"] = xr.Variable(("time", "body"), angle, attrs={
            "units": "rad", "long_name": "rigid body rotation angle, counter-clockwise (not wrapped)"})
        out["body_angular_velocity"] = xr.Variable(("time", "body"), w[..., 0], attrs={
            "units": "rad s-1", "long_name": "rigid body angular velocity, counter-clockwise"})
        out["body_torque"] = xr.Variable(("time", "body"), tq[..., 0], attrs={
            "units": "N m m-1", "long_name": f"torque of the fluid on the body about its origin{per}"})
    else:
        out["body_rotation"] = xr.Variable(("time", "body", "dim", "axis"), rot, attrs={
            "long_name": "rigid body rotation matrix (columns: the body's axes)"})
        out["body_angular_velocity"] = xr.Variable(("time", "body", "dim"), w, attrs={
            "units": "rad s-1", "long_name": "rigid body angular velocity"})
        out["body_torque"] = xr.Variable(("time", "body", "dim"), tq, attrs={
            "units": "N m", "long_name": "torque of the fluid on the body about its origin"})
    if "mooring_tension" in f:
        units = "N m-1" if scene.dim == 2 else "N"
        out["mooring_tension"] = xr.Variable(("time", "mooring"), f["mooring_tension"], attrs={
            "units": units, "long_name": f"mooring line tension{per} in the frame's last step (the mean of "
            "its engine substeps)"})
        out["mooring_peak_tension"] = xr.Variable(("time", "mooring"), f["mooring_peak_tension"], attrs={
            "units": units, "long_name": f"largest mooring line tension so far{per}, over every step"})
        out["mooring_peak_time"] = xr.Variable(("time", "mooring"), f["mooring_peak_time"], attrs={
            "units": "s", "long_name": "start of the step of the largest tension so far"})
    return out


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
                "long_name": f"free-surface particle (colour < {threshold:.3f})", "threshold": threshold,
                "flag_values": np.array([0, 1], np.int8), "flag_meanings": "interior free_surface"})
    if s.wavemaker is not None:
        paddle = np.asarray([np.asarray(s.wavemaker.at(float(t))) for t in f["time"]], float)
        data["paddle_position"] = xr.Variable(("time",), paddle[:, 0], attrs={
            "units": "m", "long_name": "wavemaker paddle position x"})
        data["paddle_velocity"] = xr.Variable(("time",), paddle[:, 1], attrs={
            "units": "m s-1", "long_name": "wavemaker paddle velocity"})
    coords_more = {}
    if "body_origin" in f:
        data.update(_body_variables(s, f))
        coords_more["body"] = ("body", np.asarray([b.name for b in s.config.bodies], object),
                               {"long_name": "rigid body (the scene's bodies section)"})
        if "body_peak_part_contact_force" in f:
            from sphjax.bodies.mjcf import contact_parts
            coords_more["contact_part"] = ("contact_part", np.asarray(contact_parts(s), object), {
                "long_name": "what a body's contact forces are booked against: a domain face, a solid, a coast "
                "or a body"})
        lines = [f"{b.name}.{j}" for b in s.config.bodies for j in range(len(b.moorings))]
        if lines:
            coords_more["mooring"] = ("mooring", np.asarray(lines, object), {
                "long_name": "mooring line: <body>.<index in its moorings>"})
    data["status"] = xr.Variable(("time",), f["status"].astype(np.int32), attrs=status_attrs())
    ds = xr.Dataset(data, coords={**coords_more,
        "time": ("time", f["time"].astype(float), dict(TIME_ATTRS)),
        "particle": ("particle", np.arange(f["position"].shape[1], dtype=np.int32),
                     {"long_name": "particle id (original order)", "units": "1"}),
        "dim": ("dim", dims, {"long_name": "spatial dimension (axis of position and velocity)"}),
    })
    st = result.stats
    ds.attrs.update(cf_attrs(f"sphjax run of scene {s.name}",
                             f"weakly compressible SPH, {s.dim}D, {s.dtype}, effects: {', '.join(s.effects)}"))
    ds.attrs.update({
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
        coords = {a: (a, grid.origin[k] + grid.spacing[k] * np.arange(grid.values.shape[k]),
                      {"units": "m", "long_name": f"{a[4:]} of the signed-distance grid nodes", **grid_axis_attrs(s, k)})
                  for k, a in enumerate(axes)}
        ds[f"{name}_sdf"] = xr.DataArray(grid.values.astype(np.float32), dims=axes, coords=coords,
                                         attrs={"units": "m", "long_name": f"signed distance to {name} (negative inside)"})
    return ds


def _cf_encoded(ds: xr.Dataset) -> xr.Dataset:
    """A shallow copy of ``ds`` whose netCDF encoding keeps it within CF §2.2 and §2.5.1: no
    ``_FillValue`` on coordinate variables (xarray gives every float variable a NaN one),
    int64 written as int32 (CF-1.8 has no 64-bit integers; values beyond int32 are an
    error), and string coordinates (``dim``, ``part``, ...) as char arrays, which CF §6.1
    calls labels and xarray reads back as strings.  Integer attributes (``steps``) become
    int32 likewise."""
    ds = ds.copy(deep=False)
    for attrs in [ds.attrs, *(v.attrs for v in ds.variables.values())]:
        for k, v in attrs.items():
            if isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) \
                    and np.iinfo(np.int32).min <= v <= np.iinfo(np.int32).max:
                attrs[k] = np.int32(v)
    for name, var in ds.variables.items():
        e = var.encoding
        if name in ds.coords and var.dtype.kind == "f" and "_FillValue" not in e:
            e["_FillValue"] = None
        if var.dtype.kind in "iu" and var.dtype.itemsize == 8:
            vals = np.asarray(var.values)
            if vals.size and (vals.min() < np.iinfo(np.int32).min or vals.max() > np.iinfo(np.int32).max):
                raise OverflowError(f"{name}: values beyond int32, which CF-1.8 files cannot hold")
            e["dtype"] = "int32"
        if name in ds.coords and var.dtype.kind in "OU" and "dtype" not in e:
            e["dtype"] = "S1"
    return ds


def write_netcdf(ds: xr.Dataset, path: str | Path) -> Path:
    """Write atomically: to a temporary file in the same folder, then rename.

    The encoding keeps the file within CF (see :func:`_cf_encoded`); ``ds`` is not changed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    os.close(fd)
    try:
        _cf_encoded(ds).to_netcdf(tmp, engine="netcdf4")
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return path
