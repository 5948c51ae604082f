"""Figures and animations of a run directory: particles coloured by a field, with units,
the domain walls and the coast drawn in."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from sphjax.config import ConfigError

FIELDS = {
    "pressure": ("pressure", "pressure", "Pa"),
    "velocity": ("velocity", "speed |u|", "m/s"),
    "density": ("density", "density", "kg/m³"),
    "neighbour_count": ("neighbour_count", "neighbours within the kernel support", "1"),
    "viscous_force": ("viscous_acceleration", "viscous acceleration |a_visc|", "m/s²"),
}


def open_run_file(run_dir, name: str = "result.nc", needs=("time", "position")) -> xr.Dataset:
    """Open ``RUN_DIR/name`` (a run's result.nc or impulse.nc), checked: ConfigError naming the
    folder or file if the folder is missing, the file is missing, unreadable (corrupt,
    truncated, not netCDF) or lacks the variables ``needs`` (a file some other program wrote)."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ConfigError(f"run folder {str(run_dir)!r} does not exist")
    path = run_dir / name
    if not path.is_file():
        hint = " (list the 'impulse' effect in the scene)" if name == "impulse.nc" else ""
        raise ConfigError(f"{str(run_dir)!r} is not a finished run folder: it has no {name}{hint}")
    try:
        ds = xr.open_dataset(path, engine="netcdf4")
        missing = [v for v in needs if v not in ds.variables]
    except Exception as e:          # netCDF4/HDF5 raise OSError, KeyError, ValueError... for a bad file
        raise ConfigError(f"{str(path)!r} cannot be read as a sphjax {name} (corrupt, truncated or not "
                          f"netCDF: {type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''})") from None
    if missing:
        ds.close()
        raise ConfigError(f"{str(path)!r} is not a sphjax {name}: it lacks {', '.join(missing)}")
    return ds


def frame_index(times, time: float | None, option: str = "--time") -> int:
    """The frame nearest ``time`` (s; None: the last); ConfigError if it is not finite or lies
    outside the run's frames by more than half a frame interval."""
    times = np.asarray(times, float)
    if time is None:
        return len(times) - 1
    half = 0.5 * float(np.min(np.diff(times))) if len(times) > 1 else 0.0
    if not np.isfinite(time) or not times[0] - half <= time <= times[-1] + half:
        raise ConfigError(f"{option} {time:g}: the run's frames span t = {times[0]:g} to {times[-1]:g} s")
    return int(np.argmin(np.abs(times - time)))


def _field_values(ds, field, t_index):
    var, label, unit = FIELDS[field]
    if var not in ds:
        raise ConfigError(f"field {field!r} is not in this run's result.nc (it has "
                          f"{', '.join(k for k in FIELDS if FIELDS[k][0] in ds)})")
    a = ds[var].isel(time=t_index).values
    if a.ndim == 2:
        a = np.linalg.norm(a, axis=-1)
    return a, f"{label} [{unit}]"


def _draw_walls(ax, ds, dim):
    import matplotlib.patches as mpatches
    cfg = ds.attrs.get("domain_lower"), ds.attrs.get("domain_upper")
    if cfg[0] is not None:
        lo, hi = np.atleast_1d(cfg[0]), np.atleast_1d(cfg[1])
        ax.add_patch(mpatches.Rectangle((lo[0], lo[-1] if dim == 2 else lo[1]), hi[0] - lo[0],
                                        (hi[-1] - lo[-1]) if dim == 2 else (hi[1] - lo[1]),
                                        fill=False, lw=1.2, ec="k"))
    if "coast_sdf" in ds:
        sdf = ds["coast_sdf"]
        if dim == 2:
            ax.contourf(sdf["sdf_x"], sdf["sdf_z"], sdf.values.T, levels=[-1e9, 0], colors=["#b59a6a"], alpha=0.9)
            ax.contour(sdf["sdf_x"], sdf["sdf_z"], sdf.values.T, levels=[0], colors="k", linewidths=1)
        else:   # plan view: the ground's outline at the still-water level
            k = int(np.argmin(np.abs(sdf["sdf_z"].values - float(ds.attrs.get("water_level", 0.0)))))
            ax.contour(sdf["sdf_x"], sdf["sdf_y"], sdf.values[:, :, k].T, levels=[0], colors="k", linewidths=1)


def snapshot(run_dir, field: str = "pressure", time: float | None = None, out=None):
    """Draw particles coloured by ``field`` at the frame nearest ``time`` (s; default last).

    Returns the PNG path (default ``RUN_DIR/<field>_t<time>.png``).
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    if field not in FIELDS:
        raise ConfigError(f"unknown field {field!r}; choose one of {', '.join(FIELDS)}")
    with open_run_file(run_dir) as ds:
        times = ds["time"].values
        k = frame_index(times, time)
        x = ds["position"].isel(time=k).values
        vals, label = _field_values(ds, field, k)
        dim = x.shape[1]
        fig, ax = plt.subplots(figsize=(9, 4.5), constrained_layout=True)
        xs, ys = (x[:, 0], x[:, 1]) if dim == 2 else (x[:, 0], x[:, 1])
        size = max(0.5, 4000.0 / max(len(xs), 1))
        sc = ax.scatter(xs, ys, c=vals, s=size, cmap="viridis", linewidths=0)
        _draw_walls(ax, ds, dim)
        fig.colorbar(sc, ax=ax, label=label)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]" if dim == 3 else "z [m]")
        ax.set_title(f"{ds.attrs.get('title', '')}  t = {times[k]:.3f} s" + ("  (plan view)" if dim == 3 else ""))
        out = Path(out) if out else run_dir / f"{field}_t{times[k]:.3f}.png"
        fig.savefig(out, dpi=130)
        plt.close(fig)
    return out


def animate(run_dir, field: str = "pressure", out=None, fps: int = 10):
    """Write a GIF (or MP4 if ``out`` ends in .mp4 and ffmpeg exists) of the whole run."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import animation

    run_dir = Path(run_dir)
    if field not in FIELDS:
        raise ConfigError(f"unknown field {field!r}; choose one of {', '.join(FIELDS)}")
    with open_run_file(run_dir) as ds:
        pos = ds["position"].values
        times = ds["time"].values
        frames = [_field_values(ds, field, k)[0] for k in range(len(times))]
        label = _field_values(ds, field, 0)[1]
        fig, ax = plt.subplots(figsize=(9, 4.5), constrained_layout=True)
        lo, hi = np.percentile(np.concatenate(frames), [1, 99])
        sc = ax.scatter(pos[0][:, 0], pos[0][:, 1], c=frames[0], s=max(0.5, 4000.0 / pos.shape[1]),
                        vmin=lo, vmax=hi, cmap="viridis", linewidths=0)
        _draw_walls(ax, ds, pos.shape[2])
        fig.colorbar(sc, ax=ax, label=label)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        title = ax.set_title("")

        def update(k):
            sc.set_offsets(pos[k][:, :2])
            sc.set_array(frames[k])
            title.set_text(f"t = {times[k]:.3f} s")
            return sc, title

        anim = animation.FuncAnimation(fig, update, frames=len(times), blit=False)
        out = Path(out) if out else run_dir / f"{field}.gif"
        writer = animation.FFMpegWriter(fps=fps) if out.suffix == ".mp4" else animation.PillowWriter(fps=fps)
        anim.save(out, writer=writer)
        plt.close(fig)
    return out


def impulse_heatmap(run_dir, part: str | None = None, out=None):
    """The shore-impulse record of a run (``impulse.nc``): in 3D a plan-view heatmap of the
    normal impulse per bin on ``part`` (default: the shore) over the coast outline; in 2D
    the impulse per bin along the shore (with its arc length) and the peak wall pressure.
    Returns the PNG path (default ``RUN_DIR/impulse_<part>.png``)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    path = run_dir / "impulse.nc"
    with open_run_file(run_dir, "impulse.nc", needs=("part", "peak_force")) as imp:
        parts = [str(p) for p in imp["part"].values]
        binned = [p for p in parts if imp[f"{p.replace('.', '_')}_normal_impulse"].ndim > 0]
        if not part and not imp.attrs.get("shore") and not binned:
            raise ConfigError(f"{str(path)!r} has no part with surface bins (only {', '.join(parts)}); "
                              "name walls in the scene's impulse.parts to map them")
        peak = imp["peak_force"].sel(part=binned).values if binned else None
        part = part or imp.attrs.get("shore") or binned[int(np.argmax(peak))]
        if part not in parts:
            raise ConfigError(f"impulse.nc has no part {part!r}; parts are {', '.join(parts)}")
        if part not in binned:
            raise ConfigError(f"impulse.nc: part {part!r} has no surface bins (one sum over several walls); "
                              f"choose one of {', '.join(binned) or 'none'}")
        key = part.replace(".", "_")
        var = imp[f"{key}_normal_impulse"]
        dims = var.dims
        if len(dims) == 2:
            fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
            x, y = imp[dims[0]].values, imp[dims[1]].values
            vals = np.ma.masked_where(var.values <= 0, var.values)
            mesh = ax.pcolormesh(x, y, vals.T, shading="nearest", cmap="inferno")
            fig.colorbar(mesh, ax=ax, label="normal impulse per bin [N s]")
            res = run_dir / "result.nc"
            if res.is_file():
                with xr.open_dataset(res) as ds:
                    _draw_walls(ax, ds, 3)
            ax.set_aspect("equal")
            ax.set_xlabel(f"{dims[0].rsplit('_', 1)[-1]} [m]")
            ax.set_ylabel(f"{dims[1].rsplit('_', 1)[-1]} [m]")
            ax.set_title(f"impulse on {part}: total {float(var.sum()):.4g} N s, "
                         f"peak force {float(imp['peak_force'].sel(part=part)):.4g} N")
        else:
            fig, (ax, ax2) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True, constrained_layout=True)
            x = imp[dims[0]].values
            ax.bar(x, var.values, width=np.diff(x).mean() if x.size > 1 else 1.0, color="#c0392b")
            ax.set_ylabel("normal impulse per bin\n[N s per m]")
            ax.set_title(f"impulse on {part}: total {float(var.sum()):.4g} N s/m")
            arc = f"{key}_arc_length"
            if arc in imp.coords:
                sec = ax.secondary_xaxis("top", functions=(lambda v, x=x, s=imp[arc].values: np.interp(v, x, s),
                                                           lambda v, x=x, s=imp[arc].values: np.interp(v, s, x)))
                sec.set_xlabel("arc length along the shore [m]")
            ax2.plot(x, imp[f"{key}_peak_pressure"].values, "k.-")
            ax2.set_ylabel("peak wall pressure [Pa]")
            ax2.set_xlabel(f"{dims[0].rsplit('_', 1)[-1]} [m]")
        out = Path(out) if out else run_dir / f"impulse_{key}.png"
        fig.savefig(out, dpi=130)
        plt.close(fig)
    return out
