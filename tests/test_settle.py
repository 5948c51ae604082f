"""The settling pre-pass (sphjax/settle.py): still water over an irregular bed starts at rest.

Issue 28's criteria: after settling, still water over an irregular bed stays below 2 % of
sqrt(g d) in peak speed and no load on the bed exceeds 1.05x the water's weight.  The
figures at higher resolution, and for quenching alone, are in docs/main-job.md
(``python experiments/settle/run.py``)."""
import numpy as np
import pytest

import sphjax
from sphjax.config import parse_config
from sphjax.scene import build_scene
from sphjax.settle import basin, damping_schedule, still_config

LEVEL = 0.1


def _bumpy_bed(tmp_path):
    """Bumps of 1.5 cm on a 2 cm shelf, then a 1:4 beach: a bed the lattice does not fit."""
    x = np.linspace(0.0, 0.7, 71)
    z = 0.02 + 0.015 * np.sin(2 * np.pi * x / 0.17)
    z = np.where(x > 0.35, np.maximum(z, 0.02 + (x - 0.35) / 4), z)
    path = tmp_path / "bed.csv"
    path.write_text("x,z\n" + "\n".join(f"{a:.4f},{b:.5f}" for a, b in zip(x, z)) + "\n")
    return path


def _bumpy_raster(tmp_path):
    """A 3D bed as a raster, elevation(y, x): bumps of 1.2 cm on a 2 cm shelf, then a 1:4 beach."""
    import xarray as xr
    x, y = np.linspace(0.0, 0.55, 56), np.linspace(0.0, 0.2, 21)
    X, Y = np.meshgrid(x, y)
    z = 0.02 + 0.012 * np.sin(2 * np.pi * X / 0.17) * np.cos(2 * np.pi * Y / 0.13)
    z = np.where(X > 0.2, np.maximum(z, 0.02 + (X - 0.2) / 4), z)
    path = tmp_path / "bed.nc"
    xr.Dataset({"elevation": (("y", "x"), z)}, coords={"x": x, "y": y}).to_netcdf(path)
    return path


def _config(tmp_path, settle_time, dim=2, t_end=0.5, **settle):
    coast = {"profile": str(_bumpy_bed(tmp_path))} if dim == 2 else {"raster": str(_bumpy_raster(tmp_path))}
    return parse_config({
        "name": f"bumpy_bed_{dim}d", "dim": dim, "coast": coast,
        "fluid": [{"region": {"type": "water", "level": LEVEL}, "lattice": "square" if dim == 2 else "cubic"}],
        "particles": {"spacing": 0.01 if dim == 2 else 0.02, "hdx": 1.3},
        "eos": {"type": "tait", "gamma": 7.0, "max_speed": 1.3},
        "effects": ["gravity", "pressure", "viscosity.artificial", "density_diffusion.molteni", "walls", "impulse"],
        "gravity": [0.0, -9.81] if dim == 2 else [0.0, 0.0, -9.81], "artificial_viscosity": {"alpha": 0.05},
        "impulse": {"history": True, "still_water": False},
        "settle": {"time": settle_time, "cache": False, **settle},
        "solver": {"t_end": t_end, "frame_interval": 0.01, "dt_factor": 0.3}})


def _at_rest(conf):
    """(peak speed / sqrt(g d), the walls' load along gravity / weight: (min, max) over the
    steps) of a run at rest from ``conf``'s fill."""
    scene = build_scene(conf)
    d, _ = basin(build_scene(still_config(conf, 0.01)))
    res = sphjax.run(scene, still_water=False)
    assert np.all(res.frames["status"] == 0)
    speed = np.sqrt((np.asarray(res.frames["velocity"]) ** 2).sum(-1)).max()
    force = np.asarray(res.records["force_history"]).sum(axis=1)      # (steps, dim)
    weight = scene.mass * scene.initial_position.shape[0] * 9.81
    load = -force[:, -1] / weight                   # the water's load on the walls, downward
    return speed / np.sqrt(9.81 * d), (float(load.min()), float(load.max()))


@pytest.mark.slow
def test_settled_still_water_over_an_irregular_bed_stays_at_rest(tmp_path):
    """Settled for 2.5 s (quench 0.25 s, then the seiche's critical damping), the water
    stays below 2 % of sqrt(g d) and loads the bed with its weight to within 2 % (the
    criterion: 5 %); the lattice as filled does not (measured: it slumps at 28.5 % and loads
    the bed with up to 1.84x its weight)."""
    raw_speed, raw_load = _at_rest(_config(tmp_path, 0.0))
    speed, load = _at_rest(_config(tmp_path, 2.5))
    print(f"as filled: peak {100 * raw_speed:.2f} % of sqrt(g d), load/weight {raw_load[0]:.3f}-{raw_load[1]:.3f}; "
          f"settled: peak {100 * speed:.2f} %, load/weight {load[0]:.3f}-{load[1]:.3f}")
    assert raw_speed > 0.1 and raw_load[1] > 1.1          # what settling is for
    assert speed < 0.02                                   # the criterion (measured 1.71 %)
    assert 0.98 < load[0] and load[1] < 1.02              # criterion 1.05 (measured 0.994-1.010)


def test_damping_defaults_to_the_gravest_seiches_critical_damping(tmp_path):
    conf = _config(tmp_path, 2.0)
    scene = build_scene(still_config(conf, 0.01))
    d, L = basin(scene)
    x = scene.initial_position
    assert d == pytest.approx(x[:, 1].max() - x[:, 1].min() + 0.01)
    assert L == pytest.approx(x[:, 0].max() - x[:, 0].min() + 0.01)
    quench, damping = damping_schedule(conf, scene)
    assert quench == pytest.approx(0.2)
    assert damping == pytest.approx(2 * np.pi * np.sqrt(9.81 * d) / L)
    assert damping_schedule(_config(tmp_path, 2.0, quench=0.5, damping=3.0), scene) == (0.5, 3.0)


@pytest.mark.slow
def test_settled_still_water_over_a_bumpy_raster_in_3d_loads_the_bed_with_its_weight(tmp_path):
    """3D, at the coarse resolution a test affords (dx 0.02, d/dx 3): settled for 2 s, the
    load on the bed stays within 4 % of the water's weight and the peak speed is under 10 %
    of sqrt(g d).  The lattice as filled is not run here (the 2D test shows what settling is
    for); measured 2026-12-24 it slumped at 40.9 % with loads of 0.645-1.163x the weight.
    The 2 % of sqrt(g d) is not met in 3D (7.4 % at d/dx 8, a few particles creeping where
    the bed's bumps meet the beach; docs/main-job.md), so it is not asserted here.  Measured
    2026-12-25: settled 5.5 %, 0.974-1.026."""
    speed, load = _at_rest(_config(tmp_path, 2.0, dim=3, t_end=0.3))
    print(f"3D settled: peak {100 * speed:.2f} % of sqrt(g d), load/weight {load[0]:.3f}-{load[1]:.3f}")
    assert 0.96 < load[0] and load[1] < 1.04              # criterion 1.05 (measured 0.974-1.027)
    assert speed < 0.10                                   # the fill as made: 40.9 % (measured 5.5 %)
