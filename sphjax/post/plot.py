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


def _ground_surface(ds, part: str):
    """(x (nx,), y (ny,), z (nx, ny)) of the top of a 3D coast's SDF grid in result.nc (the
    highest node inside it per column, refined linearly), or None."""
    name = f"{part.replace('.', '_')}_sdf"
    if name not in ds or ds[name].ndim != 3:
        return None
    v = ds[name].values
    zs = ds["sdf_z"].values
    inside = v < 0
    top = np.where(inside.any(axis=2), inside.shape[2] - 1 - np.argmax(inside[:, :, ::-1], axis=2), 0)
    k1 = np.clip(top + 1, 0, zs.size - 1)
    a = np.take_along_axis(v, top[..., None], axis=2)[..., 0]
    b = np.take_along_axis(v, k1[..., None], axis=2)[..., 0]
    t = np.where((b - a) != 0, -a / np.where((b - a) != 0, b - a, 1.0), 0.0)
    z = zs[top] + np.clip(t, 0, 1) * (zs[k1] - zs[top])
    x, y = ds["sdf_x"].values, ds["sdf_y"].values
    lo, hi = np.atleast_1d(ds.attrs.get("domain_lower", [-np.inf] * 3)), np.atleast_1d(ds.attrs.get("domain_upper", [np.inf] * 3))
    sx, sy = (x >= lo[0] - 1e-9) & (x <= hi[0] + 1e-9), (y >= lo[1] - 1e-9) & (y <= hi[1] + 1e-9)
    z = np.where(inside.any(axis=2), z, np.nan)[np.ix_(sx, sy)]
    z = np.where(np.isfinite(z), z, np.nanmin(z) if np.isfinite(z).any() else 0.0)
    return x[sx], y[sy], z


def _spacing_guess(x: np.ndarray) -> float:
    """A particle spacing from nearest-neighbour distances (runs without a spacing attribute)."""
    from scipy.spatial import cKDTree
    d, _ = cKDTree(x).query(x[: min(len(x), 2000)], k=2)
    return float(np.median(d[:, 1]))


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


def _solid_grids(run_dir: Path, dim: int, spacing: float):
    """{name: (values, origin, spacing)} of each solid of the run's config.yaml (2D: the (x, z)
    SDF sampled at dx/2), or {} without a config."""
    if dim != 2 or not (run_dir / "config.yaml").is_file():
        return {}
    from sphjax.post.vtk import _load_config, _sample_solid
    conf = _load_config(run_dir)
    if conf.domain is not None:
        lo, hi = conf.domain.lower, conf.domain.upper
    else:                                            # derived from the coast: result.nc has it
        with xr.open_dataset(run_dir / "result.nc") as ds:
            lo, hi = list(np.atleast_1d(ds.attrs["domain_lower"])), list(np.atleast_1d(ds.attrs["domain_upper"]))
    return {s.name: _sample_solid(s.shape, lo, hi, spacing / 2) for s in conf.solids}


def _draw_solids(ax, grids: dict, label: bool = True):
    """Fill each solid's inside (2D) in grey, with its name."""
    for name, (values, origin, h) in grids.items():
        xs = origin[0] + h[0] * np.arange(values.shape[0])
        zs = origin[1] + h[1] * np.arange(values.shape[1])
        ax.contourf(xs, zs, values.T, levels=[-1e9, 0], colors=["#8c8c8c"], alpha=0.9)
        ax.contour(xs, zs, values.T, levels=[0], colors="k", linewidths=0.8)
        inside = values < 0
        if label and inside.any():
            ix, iz = np.nonzero(inside)
            lo, hi = ax.get_ylim() if ax.get_autoscaley_on() is False else (zs.min(), zs.max())
            ax.annotate(name, (xs[ix].mean(), max(zs[iz].min(), lo)), xytext=(0, 2), textcoords="offset points",
                        ha="center", va="bottom", fontsize=7, color="white", zorder=4)


def _frame_2d(ax, fig, x, spacing, extent=None, min_ratio: float = 0.25):
    """Crop a 2D picture to the water (``extent``: (x0, x1, z0, z1), default the particles plus
    a margin) and exaggerate the vertical axis so that the picture is at least ``min_ratio`` as
    high as it is wide; returns the exaggeration factor (1: none)."""
    if extent is None:
        pad = 4 * spacing
        extent = (x[:, 0].min() - pad, x[:, 0].max() + pad, x[:, 1].min() - pad, x[:, 1].max() + 2 * pad)
    x0, x1, z0, z1 = extent
    ratio = (z1 - z0) / max(x1 - x0, 1e-12)
    ex = 1.0 if ratio >= min_ratio else float(np.ceil(min_ratio / ratio))
    ax.set_xlim(x0, x1)
    ax.set_ylim(z0, z1)
    ax.set_aspect(ex)
    return ex


def _marker_size(ax, fig, spacing: float, ex: float = 1.0) -> float:
    """Scatter marker area (points^2) so that a particle covers about its dx on the page."""
    fig.canvas.draw()
    bbox = ax.get_window_extent()
    x0, x1 = ax.get_xlim()
    per_m = bbox.width / max(x1 - x0, 1e-12) * 72.0 / fig.dpi
    return float(np.clip((spacing * per_m) ** 2, 0.05, 200.0))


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
        spacing = float(ds.attrs.get("spacing", 0.0)) or _spacing_guess(x)
        fig, ax = plt.subplots(figsize=(10, 4.5), constrained_layout=True)
        if dim == 3:                # plan view: the top of the water drawn last
            order = np.argsort(x[:, 2])
            x, vals = x[order], vals[order]
        _draw_walls(ax, ds, dim)
        ex = 1.0
        if dim == 2:
            solids = _solid_grids(run_dir, dim, spacing)
            lo, hi = np.atleast_1d(ds.attrs["domain_lower"]), np.atleast_1d(ds.attrs["domain_upper"])
            tops = [g[1][1] + g[2][1] * np.nonzero((g[0] < 0).any(axis=0))[0].max()
                    for g in solids.values() if (g[0] < 0).any()]
            z1 = min(float(hi[-1]), max([float(x[:, 1].max()) + 4 * spacing] + tops))
            ex = _frame_2d(ax, fig, x, spacing, extent=(float(lo[0]), float(hi[0]), float(lo[-1]), z1))
            _draw_solids(ax, solids)
        else:
            ax.set_aspect("equal")
        size = _marker_size(ax, fig, spacing, ex) if spacing else 2.0
        sc = ax.scatter(x[:, 0], x[:, 1], c=vals, s=size, cmap="viridis", linewidths=0, zorder=3)
        fig.colorbar(sc, ax=ax, label=label, shrink=0.9)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]" if dim == 3 else ("z [m]" + (f" (vertical exaggerated x{ex:g})" if ex > 1 else "")))
        ax.set_title(f"{ds.attrs.get('title', '')}  t = {times[k]:.3f} s" + ("  (plan view, top particles)" if dim == 3 else ""))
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
        dynamic = f"{key}_dynamic_normal_impulse" in imp
        var = imp[f"{key}_dynamic_normal_impulse"] if dynamic else imp[f"{key}_normal_impulse"]
        what = "dynamic normal impulse" if dynamic else "normal impulse"
        peak_name = "peak_dynamic_force" if dynamic else "peak_force"
        peak = float(imp[peak_name].sel(part=part))
        peak_t = float(imp[peak_name + "_time"].sel(part=part))
        dims = var.dims
        if len(dims) == 2:
            x, y = imp[dims[0]].values, imp[dims[1]].values
            vals = var.values
            vmax = float(np.abs(vals).max()) or 1.0
            cmap, norm = (("RdBu_r", matplotlib.colors.Normalize(-vmax, vmax)) if dynamic
                          else ("inferno", matplotlib.colors.Normalize(0, vmax)))
            res = run_dir / "result.nc"
            surface = None
            if res.is_file():
                with xr.open_dataset(res) as ds:
                    surface = _ground_surface(ds, part)
                    level = float(ds.attrs.get("water_level", np.nan))
            fig = plt.figure(figsize=(13, 5), constrained_layout=True)
            if surface is not None:
                # the coast as a surface, coloured by the record of the bin above each point
                ax3 = fig.add_subplot(1, 2, 1, projection="3d")
                gx, gy, gz = surface
                ix = np.clip(np.searchsorted(x, gx, side="left"), 0, x.size - 1)
                iy = np.clip(np.searchsorted(y, gy, side="left"), 0, y.size - 1)
                colours = matplotlib.colormaps[cmap](norm(vals[np.ix_(ix, iy)]))
                step = max(1, int(np.ceil(max(gx.size, gy.size) / 120)))
                X, Y = np.meshgrid(gx[::step], gy[::step], indexing="ij")
                ax3.plot_surface(X, Y, gz[::step, ::step], facecolors=colours[::step, ::step], rstride=1, cstride=1,
                                 linewidth=0, antialiased=False, shade=False)
                if np.isfinite(level):
                    ax3.contour(X, Y, gz[::step, ::step], levels=[level], colors="k", linewidths=1.2, offset=None)
                ax3.set_box_aspect((np.ptp(gx), np.ptp(gy), max(np.ptp(gz) * 4, 0.1 * np.ptp(gx))))
                ax3.view_init(elev=35, azim=-120)
                ax3.set_xlabel("x [m]")
                ax3.set_ylabel("y [m]")
                ax3.set_zlabel("z [m] (x4)")
                ax3.set_title(f"{what} on the {part} surface (black: still-water shoreline)", fontsize=9)
                ax = fig.add_subplot(1, 2, 2)
            else:
                ax = fig.add_subplot(1, 1, 1)
            mesh = ax.pcolormesh(x, y, (vals if dynamic else np.ma.masked_where(vals <= 0, vals)).T,
                                 shading="nearest", cmap=cmap, norm=norm)
            fig.colorbar(mesh, ax=ax, label=f"{what} per bin [N s]")
            if res.is_file():
                with xr.open_dataset(res) as ds:
                    _draw_walls(ax, ds, 3)
            ax.set_aspect("equal")
            ax.set_xlabel(f"{dims[0].rsplit('_', 1)[-1]} [m]")
            ax.set_ylabel(f"{dims[1].rsplit('_', 1)[-1]} [m]")
            ax.set_title(f"{what} on {part}: total {float(var.sum()):.4g} N s\n"
                         f"peak {'dynamic ' if dynamic else ''}force {peak:.4g} N at t = {peak_t:.3g} s (plan view)",
                         fontsize=9)
        else:
            fig, (ax, ax2) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True, constrained_layout=True)
            x = imp[dims[0]].values
            ax.bar(x, var.values, width=np.diff(x).mean() if x.size > 1 else 1.0,
                   color=np.where(var.values >= 0, "#c0392b", "#2471a3"))
            ax.axhline(0, color="k", lw=0.5)
            ax.set_ylabel(f"{what} per bin\n[N s per m]")
            ax.set_title(f"{what} on {part}: total {float(var.sum()):.4g} N s/m\npeak {'dynamic ' if dynamic else ''}"
                         f"force {peak:.4g} N/m at t = {peak_t:.3g} s", fontsize=10)
            if "ground_z" in imp and not isinstance(imp.attrs.get("still_water_level_m"), str):
                g, gx = imp["ground_z"].values, imp["inundation_x"].values
                lv = float(imp.attrs["still_water_level_m"])
                above = np.nonzero(g > lv)[0]
                if above.size:
                    for a in (ax, ax2):
                        a.axvline(gx[above[0]], color="#1f618d", ls="--", lw=1)
                    ax.annotate("still-water shoreline", (gx[above[0]], ax.get_ylim()[1]), fontsize=7,
                                color="#1f618d", ha="right", va="top", rotation=90)
            for name, (values, origin, h) in _solid_grids(run_dir, 2, float(np.diff(x).mean()) / 2).items():
                if name == part:
                    continue
                xs_in = origin[0] + h[0] * np.nonzero((values < 0).any(axis=1))[0]
                if xs_in.size:
                    ax.axvspan(xs_in.min(), xs_in.max(), color="#8c8c8c", alpha=0.25, lw=0)
                    ax.annotate(name, ((xs_in.min() + xs_in.max()) / 2, ax.get_ylim()[1]), fontsize=7,
                                ha="center", va="top")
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


def inundation_map(run_dir, out=None):
    """The inundation record of a run (``impulse.nc`` of a scene with the ``inundation``
    observer): in 2D the ground profile with the highest water surface over the run (ground +
    largest depth), the still-water level, the run-up and the inundation limit, above the
    largest flow speed and momentum flux h U^2 per bin; in 3D plan-view maps of the largest
    onshore depth and momentum flux with the still-water shoreline.  Returns the PNG path
    (default ``RUN_DIR/inundation.png``)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    with open_run_file(run_dir, "impulse.nc", needs=("max_depth", "ground_z")) as ds:
        ground, depth = ds["ground_z"].values, ds["max_depth"].values
        flux, speed = ds["max_momentum_flux"].values, ds["max_speed"].values
        onshore = ds["onshore"].values.astype(bool)
        level = ds.attrs.get("still_water_level_m", "none")
        level = None if isinstance(level, str) else float(level)
        if ground.ndim == 1:
            x = ds["inundation_x"].values
            fig, (ax, ax2) = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True, constrained_layout=True)
            surface = ground + depth
            ax.fill_between(x, ground.min() - 0.01, ground, color="#b59a6a", step="mid", lw=0, label="ground")
            ax.fill_between(x, ground, surface, where=depth > 0, color="#5dade2", step="mid", alpha=0.7, lw=0,
                            label="largest water depth over the run")
            if level is not None:
                ax.axhline(level, color="#1f618d", ls="--", lw=1, label=f"still water z = {level:g} m")
            ru, ru_x = float(ds["run_up"]), float(ds["run_up_x"])
            ax.plot([ru_x], [ru + (level or 0.0)], "rv", label=f"run-up {ru * 100:.3g} cm above still water")
            lim = float(ds["inundation_limit"])
            if np.isfinite(lim):
                ax.axvline(lim, color="r", lw=0.8, ls=":", label=f"inundation limit x = {lim:.3f} m")
            wet = onshore & (depth > 0)
            if wet.any():
                lo_x = x[onshore].min() - 0.3 * (x[onshore].max() - x[onshore].min() + 0.1)
                ax.set_xlim(max(x[0], lo_x), x[-1])
            sel = (x >= ax.get_xlim()[0])
            ztop = max(float(surface[sel].max()), float(ground[sel].max()))
            ax.set_ylim(float(ground[sel].min()) - 0.005, ztop + 0.01)
            solids = {k: v for k, v in _solid_grids(run_dir, 2, float(x[1] - x[0])).items()
                      if k != ds.attrs.get("inundation_ground")}
            _draw_solids(ax, solids)
            ax.set_ylabel("z [m]")
            ax.legend(fontsize=7, loc="upper left")
            ax.set_title("inundation: the highest water over the ground (volume depth per bin)")
            ax2.step(x, flux, where="mid", color="k", label="largest momentum flux h U² [m³/s²]")
            ax2.set_ylabel("h U² [m³/s²]")
            ax3 = ax2.twinx()
            ax3.step(x, speed, where="mid", color="#c0392b", alpha=0.7)
            ax3.set_ylabel("largest depth-averaged speed U [m/s]", color="#c0392b")
            ax2.set_xlabel("x [m]")
        else:
            x, y = ds["inundation_x"].values, ds["inundation_y"].values
            fig, axes = plt.subplots(1, 2, figsize=(13, 4.5), constrained_layout=True)
            for ax, vals, lab, cmap in ((axes[0], depth, "largest onshore depth [m]", "Blues"),
                                        (axes[1], flux, "largest onshore momentum flux h U² [m³/s²]", "magma_r")):
                m = ax.pcolormesh(x, y, np.ma.masked_where(~onshore | (vals <= 0), vals).T, cmap=cmap,
                                  shading="nearest")
                if level is not None:
                    ax.contour(x, y, ground.T, levels=[level], colors="k", linewidths=1)
                fig.colorbar(m, ax=ax, label=lab)
                ax.set_aspect("equal")
                ax.set_xlabel("x [m]")
                ax.set_ylabel("y [m]")
            axes[0].set_title("onshore inundation (black: still-water shoreline)")
        out = Path(out) if out else run_dir / "inundation.png"
        fig.savefig(out, dpi=130)
        plt.close(fig)
    return out
