"""Signed distance: primitives, smooth combinations, sampled grids and meshes."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import trimesh

from sphjax.geometry import box, capsule, cylinder, halfspace, rounded_box, smooth_subtract, smooth_union, sphere
from sphjax.geometry.grid import grid_sdf, sample_grid
from sphjax.geometry.mesh import GeometryError, load_mesh, mesh_grid_sdf, mesh_sdf


def test_primitives_are_distances():
    x = jnp.array([2.0, 0.5])
    assert float(box(x, jnp.zeros(2), jnp.ones(2))) == pytest.approx(1.0)
    assert float(box(jnp.zeros(2), jnp.zeros(2), jnp.array([1.0, 2.0]))) == pytest.approx(-1.0)
    assert float(box(jnp.array([2.0, 2.0]), jnp.zeros(2), jnp.ones(2))) == pytest.approx(np.sqrt(2))
    assert float(sphere(x, jnp.zeros(2), 1.0)) == pytest.approx(np.hypot(2, 0.5) - 1)
    assert float(halfspace(jnp.array([0.0, 3.0]), jnp.zeros(2), jnp.array([0.0, 2.0]))) == pytest.approx(3.0)
    assert float(capsule(jnp.array([0.5, 1.0]), jnp.zeros(2), jnp.array([1.0, 0.0]), 0.25)) == pytest.approx(0.75)
    assert float(rounded_box(jnp.array([2.0, 0.0]), jnp.zeros(2), jnp.ones(2), 0.2)) == pytest.approx(1.0)
    assert float(cylinder(jnp.array([0.0, 0.0, 3.0]), jnp.zeros(3), 1.0, 1.0)) == pytest.approx(2.0)


def test_smooth_union_gradient_wrt_parameters_is_finite():
    """Tank wall plus breakwater as one SDF; its gradient with respect to the
    breakwater's parameters exists, is finite, and matches finite differences."""
    x = jnp.array([0.55, 0.12])

    def f(height):
        floor = halfspace(x, jnp.zeros(2), jnp.array([0.0, 1.0]))
        brk = box(x, jnp.array([0.5, 0.0]), jnp.array([0.05, height]))
        return smooth_union(floor, brk, 0.02)

    g = float(jax.grad(f)(0.1))
    fd = (float(f(0.1 + 1e-3)) - float(f(0.1 - 1e-3))) / 2e-3
    assert np.isfinite(g) and g == pytest.approx(fd, rel=1e-2)
    assert float(smooth_subtract(jnp.array(1.0), jnp.array(-0.5), 1e-6)) == pytest.approx(1.0, abs=1e-4)


def test_grid_interpolation_of_a_sphere():
    f = lambda p: np.linalg.norm(p, axis=1) - 1.0
    g = sample_grid(f, [-1.5] * 3, [1.5] * 3, 0.05)
    prm = g.params(jnp.float32)
    pts = np.random.default_rng(1).uniform(-1.4, 1.4, size=(500, 3))
    d = jax.vmap(lambda x: grid_sdf(x, **prm))(jnp.asarray(pts, jnp.float32))
    assert np.abs(np.asarray(d) - f(pts)).max() < 0.05**2 * 2
    # gradients are unit-ish normals, finite everywhere, including outside the grid
    gr = jax.vmap(jax.grad(lambda x: grid_sdf(x, **prm)))(jnp.asarray(np.vstack([pts, [[3.0, 0, 0]]]), jnp.float32))
    nrm = np.linalg.norm(np.asarray(gr), axis=1)
    assert np.all(np.isfinite(nrm)) and np.all(np.abs(nrm[:-1][np.abs(f(pts)) > 0.1] - 1) < 0.1)
    assert float(grid_sdf(jnp.array([3.0, 0.0, 0.0]), **prm)) == pytest.approx(2.0, abs=0.01)


def test_mesh_grid_is_kept_on_disk_and_read_back_exactly(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.delenv("SPHJAX_GEOMETRY_CACHE", raising=False)
    mesh = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
    folder = tmp_path / "sphjax" / "sdf"
    first = mesh_grid_sdf(mesh, 0.25, padding=0.3)
    assert len(list(folder.glob("*.npz"))) == 1
    again = mesh_grid_sdf(mesh, 0.25, padding=0.3)          # read back: the same grid, bit for bit
    assert np.array_equal(again.values, first.values) and np.array_equal(again.origin, first.origin)
    assert np.array_equal(again.spacing, first.spacing)
    exact = mesh_grid_sdf(mesh, 0.25, padding=0.3)
    monkeypatch.setenv("SPHJAX_GEOMETRY_CACHE", "0")
    assert np.array_equal(mesh_grid_sdf(mesh, 0.25, padding=0.3).values, exact.values)
    monkeypatch.delenv("SPHJAX_GEOMETRY_CACHE")
    moved = mesh.copy()
    moved.apply_translation([0.1, 0.0, 0.0])                # another placement is another entry
    assert not np.array_equal(mesh_grid_sdf(moved, 0.25, padding=0.3).values, first.values)
    mesh_grid_sdf(mesh, 0.2, padding=0.3)                    # and so is another spacing
    assert len(list(folder.glob("*.npz"))) == 3
    next(folder.glob("*.npz")).write_bytes(b"damaged")      # a damaged entry is sampled afresh
    for m, dx in ((mesh, 0.25), (moved, 0.25), (mesh, 0.2)):
        assert np.all(np.isfinite(mesh_grid_sdf(m, dx, padding=0.3).values))


@pytest.fixture
def box_stl(tmp_path):
    mesh = trimesh.creation.box(extents=[2.0, 1.0, 0.5])
    path = tmp_path / "coast.stl"
    mesh.export(path)
    return path


def test_mesh_loader_scales_moves_and_matches_trimesh(box_stl):
    mesh = load_mesh(box_stl, scale=2.0)
    assert np.allclose(mesh.bounds[0], 0.0) and np.allclose(mesh.bounds[1], [4.0, 2.0, 1.0])
    pts = np.random.default_rng(0).uniform([-0.5, -0.5, -0.5], [4.5, 2.5, 1.5], size=(400, 3))
    exact = -trimesh.proximity.signed_distance(mesh, pts)
    d = mesh_sdf(mesh)(pts)
    assert np.allclose(d, exact)
    inside = np.all((pts > 0) & (pts < [4.0, 2.0, 1.0]), axis=1)
    assert np.all((d < 0) == inside)
    grid = mesh_grid_sdf(mesh, spacing=0.1, padding=0.6)
    prm = grid.params(jnp.float64 if jax.config.jax_enable_x64 else jnp.float32)
    di = np.asarray(jax.vmap(lambda x: grid_sdf(x, **prm))(jnp.asarray(pts)))
    far = np.abs(exact) > 0.15                      # away from edges, where trilinear is exact-ish
    assert np.abs(di - exact)[far].max() < 0.05
    assert np.all((di < 0)[far] == inside[far])


@pytest.mark.parametrize("fmt", ["obj", "ply", "glb"])
def test_other_mesh_formats_load(tmp_path, fmt):
    path = tmp_path / f"coast.{fmt}"
    trimesh.creation.icosphere(subdivisions=2).export(path)
    mesh = load_mesh(path)
    assert mesh.is_watertight and np.allclose(mesh.bounds[0], 0.0)


def test_bad_meshes_are_named(tmp_path):
    open_mesh = trimesh.creation.box()
    open_mesh.update_faces(np.arange(len(open_mesh.faces)) > 1)       # drop two triangles
    p = tmp_path / "holey.stl"
    open_mesh.export(p)
    with pytest.raises(GeometryError, match=r"holey\.stl.*not watertight"):
        load_mesh(p)
    repaired = load_mesh(p, repair=True)
    assert repaired.is_watertight
    empty = tmp_path / "empty.stl"
    empty.write_text("solid empty\nendsolid empty\n")
    with pytest.raises(GeometryError, match=r"empty\.stl"):
        load_mesh(empty)
    with pytest.raises(GeometryError, match="does not exist"):
        load_mesh(tmp_path / "missing.stl")


def _beach_raster(tmp_path, geographic=False):
    import xarray as xr
    x = np.linspace(0, 100, 51)
    y = np.linspace(0, 40, 21)
    z = np.tile(-5.0 + 0.1 * x, (y.size, 1))             # 1:10 plane beach, shoreline at x = 50
    if geographic:
        ds = xr.Dataset({"elevation": (("lat", "lon"), z)},
                        coords={"lat": 45 + y / 111_195.0, "lon": 10 + x / (111_195.0 * np.cos(np.deg2rad(45)))})
    else:
        ds = xr.Dataset({"elevation": (("y", "x"), z)}, coords={"y": y, "x": x})
    path = tmp_path / "beach.nc"
    ds.to_netcdf(path)
    return path


@pytest.mark.parametrize("geographic", [False, True])
def test_raster_becomes_a_heightfield_sdf(tmp_path, geographic):
    from sphjax.geometry.terrain import check_shoreline, heightfield_sdf, load_raster
    x, y, z = load_raster(_beach_raster(tmp_path, geographic))
    assert x[-1] == pytest.approx(100, rel=2e-3) and y[-1] == pytest.approx(40, rel=2e-3)
    check_shoreline(z, 0.0, "beach.nc")
    g = heightfield_sdf(x, y, z, [0, 0, -6], [100, 40, 6], spacing=2.0)
    prm = g.params(jnp.float32)
    pts = np.array([[20.0, 20.0, 0.0], [80.0, 20.0, 0.0], [50.0, 10.0, 3.0]])
    d = np.asarray(jax.vmap(lambda p: grid_sdf(p, **prm))(jnp.asarray(pts, jnp.float32)))
    exact = (pts[:, 2] - (-5 + 0.1 * pts[:, 0])) / np.sqrt(1 + 0.01)   # distance to the plane
    assert np.allclose(d, exact, atol=0.15)


def test_raster_without_shoreline_is_refused(tmp_path):
    from sphjax.geometry.terrain import check_shoreline, load_raster
    _, _, z = load_raster(_beach_raster(tmp_path))
    with pytest.raises(GeometryError, match=r"beach\.nc: no shoreline"):
        check_shoreline(z, 20.0, "beach.nc")


def test_profile_csv_becomes_a_2d_sdf(tmp_path):
    from sphjax.geometry.terrain import load_profile, profile_sdf
    p = tmp_path / "profile.csv"
    p.write_text("# plane beach 1:20\nx,z\n0,-1\n20,0\n30,0.5\n")
    px, pz = load_profile(p)
    g = profile_sdf(px, pz, [0, -1.5], [30, 1.5], 0.05)
    prm = g.params(jnp.float32)
    d = float(grid_sdf(jnp.array([10.0, 0.0]), **prm))
    assert d == pytest.approx((0.0 - (-0.5)) / np.sqrt(1 + 1 / 400), abs=2e-3)
    assert float(grid_sdf(jnp.array([10.0, -1.0]), **prm)) < 0
