"""Still water over an irregular bed, before and after settling: the peak speed of a run at
rest (as a share of sqrt(g d)) and the walls' load along gravity against the water's weight.

Three fills of each scene are run at rest for ``--run`` s: the lattice as filled (no
settling), the settling by velocity quenching alone (``settle: {quench: time}``, what
sphjax did up to stop 36) and the default settling (a quench, then the critical damping of
the gravest seiche: sphjax/settle.py).  Printed per fill: the largest speed over the run,
where and when, the 99th percentile of the speeds at that moment, the mean speed at the end,
and the largest and smallest walls' load along gravity over the run divided by the water's
weight (sampled every ``--sample`` s).

    python experiments/settle/run.py                       # 2D: bumpy bed and beach, dx 0.01
    python experiments/settle/run.py --dx 0.02 --settle 3
    python experiments/settle/run.py --dim 3 --dx 0.02      # a bumpy raster bed in 3D
    python experiments/settle/run.py --scene breakwater_flume_2d --dx 0.01   # a bundled scene
"""
from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import numpy as np


def bumpy_profile(path: Path):
    """An irregular 2D bed: bumps of 1.5 cm on a 2 cm shelf, then a 1:4 beach from x = 0.8 m."""
    x = np.linspace(0.0, 1.2, 121)
    z = 0.02 + 0.015 * np.sin(2 * np.pi * x / 0.23) * np.exp(-((x - 0.4) / 0.3) ** 2)
    z = np.where(x > 0.8, np.maximum(z, 0.02 + (x - 0.8) / 4), z)
    lines = ["# irregular bed: bumps on a shelf, 1:4 beach (experiments/settle/run.py)", "x,z"]
    lines += [f"{a:.4f},{b:.5f}" for a, b in zip(x, z)]
    path.write_text("\n".join(lines) + "\n")


def bumpy_raster(path: Path):
    """An irregular 3D bed: a shelf with bumps and a 1:4 beach along x from x = 0.5 m, elevation(y, x) in m."""
    import xarray as xr
    x = np.linspace(0.0, 0.9, 91)
    y = np.linspace(0.0, 0.4, 41)
    X, Y = np.meshgrid(x, y)
    z = 0.02 + 0.012 * np.sin(2 * np.pi * X / 0.21) * np.cos(2 * np.pi * Y / 0.17)
    z = np.where(X > 0.5, np.maximum(z, 0.02 + (X - 0.5) / 4), z)
    xr.Dataset({"elevation": (("y", "x"), z)}, coords={"x": x, "y": y}).to_netcdf(path)


def scene_config(dim: int, dx: float, folder: Path) -> dict:
    if dim == 2:
        bumpy_profile(folder / "bed.csv")
        coast, g, lattice = {"profile": str(folder / "bed.csv")}, [0.0, -9.81], "square"
    else:
        bumpy_raster(folder / "bed.nc")
        coast, g, lattice = {"raster": str(folder / "bed.nc")}, [0.0, 0.0, -9.81], "cubic"
    return {"name": f"settle_bumpy_{dim}d", "dim": dim, "dtype": "float32", "coast": coast,
            "fluid": [{"region": {"type": "water", "level": 0.1}, "lattice": lattice}],
            "particles": {"spacing": dx, "hdx": 1.3}, "material": {"rest_density": 1000.0},
            "eos": {"type": "tait", "gamma": 7.0, "max_speed": 1.3}, "kernels": {"default": "wendland_c2"},
            "density": {"method": "continuity"},
            "effects": ["gravity", "pressure", "viscosity.artificial", "density_diffusion.molteni", "walls"],
            "gravity": g, "artificial_viscosity": {"alpha": 0.05},
            "solver": {"t_end": 1.0, "frame_interval": 0.01, "dt_factor": 0.3}}


def run_at_rest(conf, fill, t_run: float, sample: float):
    """Run ``conf``'s still water from ``fill`` (or the lattice) for ``t_run`` s; the peak
    speed and walls' load along gravity over weight, sampled every ``sample`` s."""
    from sphjax.driver import Driver
    from sphjax.scene import build_scene
    from sphjax.settle import basin, still_config
    from sphjax.simulate import build
    scene = build_scene(still_config(conf, t_run), max_nodes=None)
    d, _ = basin(scene)                          # of the lattice fill, the same for every fill
    if fill is not None:
        scene = dataclasses.replace(scene, initial_position=fill["position"].astype(scene.initial_position.dtype),
                                    initial_density=fill["density"].astype(scene.initial_density.dtype))
    scene = dataclasses.replace(scene, steps_per_frame=max(int(round(sample / scene.dt)), 1),
                                n_frames=max(int(round(t_run / sample)), 1))
    sim = build(scene)
    params, state, nbrs = sim.init()
    records = sim.init_records()
    driver = Driver(sim, params, record_frames=False)
    g = np.asarray(conf.gravity, float)
    down = g / np.linalg.norm(g)
    weight = float(np.asarray(state.mass).sum() * np.linalg.norm(g))
    peak, where, when, p99, loads = 0.0, None, 0.0, 0.0, []
    for _ in range(scene.n_frames):
        step = driver.advance(state, nbrs, records, 1)
        state, nbrs = step.state, step.nbrs
        assert int(state.status) == 0, "unstable"
        out = sim.rates_fn(params, state.position, state.velocity, state.density, state.mass, nbrs, with_aux=True)
        aux = out[-1]
        a_wall = np.asarray(aux.wall_acceleration) + np.asarray(aux.wall_unsplit_acceleration)
        # the walls' force on the water is -(its load on the walls); along gravity
        loads.append(float(-(np.asarray(state.mass)[:, None] * a_wall).sum(0) @ down) / weight)
        v = np.asarray(state.velocity)
        sp = np.sqrt((v ** 2).sum(1))
        if sp.max() > peak:
            peak, where = float(sp.max()), np.asarray(state.position)[sp.argmax()].round(3).tolist()
            when, p99 = float(state.time), float(np.percentile(sp, 99))
    c = np.sqrt(np.linalg.norm(g) * d)
    return {"peak": peak / c, "where": where, "when": when, "p99": p99 / c, "mean_end": float(sp.mean()) / c, "load_max": max(loads),
            "load_min": min(loads), "load_end": loads[-1], "n": int(scene.initial_position.shape[0]), "d": d}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dim", type=int, default=2, choices=(2, 3))
    ap.add_argument("--dx", type=float, default=0.01)
    ap.add_argument("--settle", type=float, default=4.0, help="settling time, s")
    ap.add_argument("--run", type=float, default=1.0, help="run at rest after it, s")
    ap.add_argument("--sample", type=float, default=0.005)
    ap.add_argument("--fills", default="lattice,quench,damped")
    ap.add_argument("--scene", default=None, help="a bundled scene or config file instead of the bumpy bed")
    args = ap.parse_args(argv)
    from sphjax import enable_compilation_cache
    from sphjax.config import parse_config
    from sphjax.settle import damping_schedule, settle_still_water
    enable_compilation_cache()
    with tempfile.TemporaryDirectory() as tmp:
        if args.scene:
            from sphjax.config import load_config
            raw = load_config(args.scene).model_dump(mode="json")
            raw["particles"]["spacing"] = args.dx
        else:
            raw = scene_config(args.dim, args.dx, Path(tmp))
        print(f"# {raw['name']}, dx {args.dx} m, settle {args.settle} s, run at rest {args.run} s, "
              f"{time.strftime('%Y-%m-%d')}")
        for fill in args.fills.split(","):
            t0 = time.perf_counter()
            settled, note = None, "as filled"
            if fill != "lattice":
                raw["settle"] = {"time": args.settle, "cache": False, **({"quench": args.settle} if fill == "quench" else {})}
                conf = parse_config(raw)
                settled = settle_still_water(conf)
                from sphjax.scene import build_scene
                from sphjax.settle import still_config
                q, f = damping_schedule(conf, build_scene(still_config(conf, 0.01), max_nodes=None))
                note = f"quench {q:g} s, damping {f:.3g}/s after it"
            raw["settle"] = {"time": 0.0}
            conf = parse_config(raw)
            r = run_at_rest(conf, settled, args.run, args.sample)
            print(f"{fill:8s} ({note}; {r['n']} particles, d {r['d']:.3f} m): peak speed {100 * r['peak']:.2f} % of "
                  f"sqrt(g d) at {r['where']} m, t {r['when']:.3f} s (99th percentile then {100 * r['p99']:.2f} %), mean at the end {100 * r['mean_end']:.2f} %; walls' load along g / "
                  f"weight {r['load_min']:.3f}-{r['load_max']:.3f} (end {r['load_end']:.3f}); "
                  f"{time.perf_counter() - t0:.0f} s", flush=True)


if __name__ == "__main__":
    main()
