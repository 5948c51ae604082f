"""Coasts in scene configs: profile, raster and mesh sources, derived domains, bad geometry."""
import numpy as np
import pytest
import trimesh
import xarray as xr
import yaml

import sphjax
from sphjax.config import ConfigError


def _scene_file(tmp_path, coast, dim=2, level=0.1, **extra):
    g = [0, -9.81] if dim == 2 else [0, 0, -9.81]
    raw = {"name": "coast", "dim": dim, "coast": coast,
           "fluid": [{"region": {"type": "water", "level": level}, "lattice": "square" if dim == 2 else "cubic"}],
           "particles": {"spacing": 0.02 if dim == 2 else 0.05},
           "effects": ["gravity", "pressure", "viscosity.artificial", "walls"], "gravity": g,
           "solver": {"t_end": 0.02, "frame_interval": 0.01}, **extra}
    p = tmp_path / "scene.yaml"
    p.write_text(yaml.safe_dump(raw))
    return p


def test_profile_coast_derives_domain_and_keeps_water_out_of_the_ground(tmp_path):
    (tmp_path / "beach.csv").write_text("# 1:20 beach\nx,z\n0,0\n1,0\n5,0.2\n")
    scene = sphjax.load_scene(_scene_file(tmp_path, {"profile": "beach.csv"}))
    assert scene.lower == (0.0, 0.0) and scene.upper[0] == 5.0
    assert any("domain derived from the coast" in n for n in scene.notes)
    x = scene.initial_position
    ground = np.interp(x[:, 0], [0, 1, 5], [0, 0, 0.2])
    assert np.all(x[:, 1] > ground) and np.all(x[:, 1] < 0.1)
    assert x[:, 0].max() < 3.0 + 0.02                   # shoreline at x = 3 m
    res = sphjax.run(scene)
    assert np.all(res.frames["status"] == 0)


def test_raster_slice_and_shoreline_check(tmp_path):
    x = np.linspace(0, 4, 41)
    y = np.linspace(0, 1, 11)
    z = np.tile(-0.2 + 0.1 * x, (y.size, 1))
    xr.Dataset({"elevation": (("y", "x"), z)}, coords={"y": y, "x": x}).to_netcdf(tmp_path / "bathy.nc")
    scene = sphjax.load_scene(_scene_file(tmp_path, {"raster": "bathy.nc", "slice_y": 0.5}, level=0.0))
    assert scene.n_particles > 0 and scene.initial_position[:, 0].max() < 2.0 + 0.02
    with pytest.raises(ConfigError, match=r"bathy\.nc: no shoreline in the domain"):
        sphjax.load_scene(_scene_file(tmp_path, {"raster": "bathy.nc", "slice_y": 0.5}, level=0.5))


def test_mesh_coast_errors_name_the_file(tmp_path):
    bad = trimesh.creation.box(extents=[2, 1, 0.4])
    bad.update_faces(np.arange(len(bad.faces)) > 0)
    bad.export(tmp_path / "island.stl")
    with pytest.raises(ConfigError, match=r"island\.stl.*not watertight"):
        sphjax.load_scene(_scene_file(tmp_path, {"mesh": "island.stl"}, dim=3, level=0.2))
    with pytest.raises(ConfigError, match="coast.mesh: a mesh coast needs dim 3"):
        sphjax.load_scene(_scene_file(tmp_path, {"mesh": "island.stl"}, dim=2))


def test_plot_snapshot_and_animation_of_a_coast_run(tmp_path, capsys):
    from sphjax.cli import main
    (tmp_path / "beach.csv").write_text("x,z\n0,0\n1,0\n5,0.2\n")
    cfg = _scene_file(tmp_path, {"profile": "beach.csv"})
    run = tmp_path / "run"
    assert main(["run", str(cfg), "--out", str(run), "--no-progress"]) == 0
    import xarray as xr
    with xr.open_dataset(run / "result.nc") as ds:
        assert ds["coast_sdf"].dims == ("sdf_x", "sdf_z") and ds["coast_sdf"].attrs["units"] == "m"
    assert main(["plot", str(run), "--field", "pressure", "--out", str(tmp_path / "p.png")]) == 0
    import matplotlib.image as mpimg
    img = mpimg.imread(tmp_path / "p.png")
    assert img.shape[0] > 200 and img.std() > 0.05          # a real picture, not a blank canvas
    assert main(["plot", str(run), "--field", "velocity", "--animate", "--out", str(tmp_path / "v.gif")]) == 0
    assert (tmp_path / "v.gif").stat().st_size > 10_000
    assert main(["plot", str(run), "--field", "impulse"]) == 2
    assert "has no impulse.nc" in capsys.readouterr().err


def test_geometry_paths_resolve_next_to_the_config_first(tmp_path, monkeypatch):
    from sphjax.config import load_config, resolve_data_path
    from sphjax.data import DATA_DIR
    (tmp_path / "cfg").mkdir()
    (tmp_path / "cfg" / "beach.csv").write_text("x,z\n0,0\n1,0\n5,0.2\n")     # next to the config
    (tmp_path / "beach.csv").write_text("x,z\n0,0\n2,0\n3,0.2\n")             # a decoy in the cwd
    cfg = _scene_file(tmp_path / "cfg", {"profile": "beach.csv"})
    monkeypatch.chdir(tmp_path)
    conf = load_config(cfg)
    assert conf.coast.profile == str((tmp_path / "cfg" / "beach.csv").resolve())
    scene = sphjax.load_scene(cfg)
    assert scene.upper[0] == 5.0                         # the config's beach, not the decoy
    # a name found neither next to the config nor in the cwd falls back to the bundled data
    assert resolve_data_path("synolakis_beach.csv", tmp_path / "cfg") == str(DATA_DIR / "synolakis_beach.csv")
    assert resolve_data_path("missing.csv", tmp_path) == "missing.csv"
    with pytest.raises(ConfigError, match=r"'missing\.csv' does not exist"):
        sphjax.load_scene(_scene_file(tmp_path, {"profile": "missing.csv"}))


def test_bundled_coasts_load_from_any_folder(tmp_path, monkeypatch):
    from sphjax.geometry.mesh import load_mesh
    from sphjax.data import DATA_DIR
    monkeypatch.chdir(tmp_path)
    mesh = load_mesh(DATA_DIR / "bay_coast.stl")
    assert mesh.is_watertight
    assert np.allclose(mesh.bounds, [[0, 0, 0], [2.4, 1.2, 0.05 + 1.3 / 6]], atol=1e-6)   # base 5 cm below the bed
    scene = sphjax.load_scene(_scene_file(tmp_path, {"profile": "synolakis_beach.csv"}, level=0.1))
    x = scene.initial_position
    assert 3.285 - 0.5 < x[:, 0].max() < 3.285           # shoreline of the 1:19.85 beach (dx = 0.02 m)


def _gebco(tmp_path):
    """A GEBCO-style raster: elevation(lat, lon) in m with CF attributes, a shelf rising from
    -40 m to +20 m eastwards across 0.02 degrees of longitude, with an irregular bed."""
    lon = np.linspace(10.0, 10.04, 81)
    lat = np.linspace(45.0, 45.02, 41)
    rng = np.random.default_rng(3)
    z = -40.0 + 60.0 * (lon[None, :] - 10.0) / 0.04 + rng.normal(0, 1.5, (lat.size, lon.size))
    ds = xr.Dataset({"elevation": (("lat", "lon"), z, {"units": "m", "standard_name": "height_above_mean_sea_level"})},
                    coords={"lat": ("lat", lat, {"units": "degrees_north"}), "lon": ("lon", lon, {"units": "degrees_east"})})
    ds.to_netcdf(tmp_path / "gebco.nc")


def test_gebco_window_is_cropped_resampled_and_froude_scaled(tmp_path, capsys):
    """A lon/lat window of a GEBCO-style raster, resampled to 20 m cells and placed at 1:1000:
    the derived domain is the window's size in metres times the scale, and the summary gives
    the prototype's quantities."""
    _gebco(tmp_path)
    coast = {"raster": "gebco.nc", "slice_y": 0.5, "window": {"lon": [10.01, 10.03], "lat": [45.005, 45.015]},
             "cell": 20.0, "froude_scale": 0.001}
    scene = sphjax.load_scene(_scene_file(tmp_path, coast, level=0.0, particles={"spacing": 0.002},
                                          solver={"t_end": 0.01, "frame_interval": 0.01}))
    width = 6371000.0 * np.cos(np.deg2rad(45.01)) * np.deg2rad(0.02)       # m of prototype
    assert scene.upper[0] - scene.lower[0] == pytest.approx(width * 1e-3, rel=0.02)
    assert -0.03 < scene.lower[1] < -0.015                  # the window's deepest bed, -25 m +- the noise, /1000
    res = sphjax.run(scene)
    text = res.summary()
    assert "prototype        Froude scale 1:1000" in text


@pytest.mark.parametrize("window, match", [
    ({"lon": [9.0, 10.01]}, r"coast\.window\.lon: \[9, 10\.01\] is outside the raster's lon range"),
    ({"x": [0.0, 100.0]}, r"coast\.window\.x: the raster .* is geographic"),
    ({"lon": [10.0, 10.0004]}, r"coast\.window\.lon: .* holds 1 of the raster's cells"),
    ({"lon": [10.0, 10.01]}, r"no shoreline in the domain"),                    # all under water
])
def test_bad_windows_name_the_key(tmp_path, window, match):
    _gebco(tmp_path)
    coast = {"raster": "gebco.nc", "slice_y": 0.5, "window": window, "froude_scale": 0.001}
    with pytest.raises(ConfigError, match=match):
        sphjax.load_scene(_scene_file(tmp_path, coast, level=0.0, particles={"spacing": 0.002}))
