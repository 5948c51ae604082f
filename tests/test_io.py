"""Output: result.nc through xarray/netCDF4 with dims, units and the resolved config."""
import json

import jax
import numpy as np
import xarray as xr
import yaml

import sphjax
from sphjax.cli import main
from sphjax.simulate import build

from conftest import dam_break_dict


def test_cli_run_writes_dataset_with_units_and_config(tmp_path, capsys):
    cfg = tmp_path / "scene.yaml"
    cfg.write_text(yaml.safe_dump(dam_break_dict(t_end=0.02, frame=0.01)))
    out = tmp_path / "run"
    assert main(["run", str(cfg), "--out", str(out), "--set", "solver.dt_factor=0.2", "--no-progress"]) == 0
    text = capsys.readouterr().out
    for word in ("particles", "dt", "steps", "wall time", "particle-steps/s", "neighbours       mean"):
        assert word in text
    ds = xr.open_dataset(out / "result.nc")
    assert dict(ds.sizes)["time"] == 3 and dict(ds.sizes)["dim"] == 2
    assert ds["position"].dims == ("time", "particle", "dim")
    for name, unit in [("position", "m"), ("velocity", "m s-1"), ("density", "kg m-3"), ("pressure", "Pa")]:
        assert ds[name].attrs["units"] == unit and ds[name].attrs["long_name"]
    assert ds["neighbour_count"].dims == ("time", "particle")
    assert ds["time"].attrs["units"] == "s"
    np.testing.assert_allclose(ds["time"].values, [0.0, 0.01, 0.02], rtol=1e-5)
    conf = sphjax.parse_config(json.loads(ds.attrs["config"]))
    assert conf.solver.dt_factor == 0.2                     # the resolved config, with overrides
    # hydrostatic start: pressure at the bottom of the column is rho g 2a within 5 %
    p0 = ds["pressure"].isel(time=0).values
    assert abs(p0.max() / (1000 * 9.81 * 2 * 0.05715) - 1) < 0.05
    ds.close()
    assert (out / "config.yaml").exists() and (out / "summary.txt").exists()


def test_storage_is_cell_ordered_after_a_frame(tiny_dam_break):
    sim = build(tiny_dam_break)
    params, state, nbrs = sim.init()
    state, nbrs, _ = jax.jit(sim.frame_fn)(params, state, nbrs, {})
    state, nbrs, _ = jax.jit(sim.frame_fn)(params, state, nbrs, {})
    x = np.asarray(state.position)
    order = np.asarray(sim.neighbours.cell_order(state.position))
    # storage stays cell-contiguous: consecutive particles in memory are close in space
    # (they were sorted by cell at the start of the frame and have moved little since)
    gap = np.linalg.norm(np.diff(x, axis=0), axis=1)
    rng = np.random.default_rng(0)
    gap_random = np.linalg.norm(np.diff(x[rng.permutation(len(x))], axis=0), axis=1)
    assert np.median(gap) <= tiny_dam_break.cutoff
    assert np.median(gap) < 0.2 * np.median(gap_random)
    assert np.mean(np.diff(np.argsort(order)) == 1) > 0.5
    ids = np.asarray(state.particle_id)
    assert sorted(ids.tolist()) == list(range(ids.size))          # a permutation, nothing lost
