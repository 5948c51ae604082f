"""``sphjax export RUN_DIR --format vtk``: the particles of every frame and every field come back
from the VTK files exactly (float32 round trip), the .pvd lists every frame at its time, the
solids' surfaces lie on their signed distance, and bad input exits 2 naming the culprit and
leaves nothing behind."""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import jax
import jax.numpy as jnp
import meshio
import numpy as np
import pytest
import trimesh
import xarray as xr
import yaml

from conftest import A, dam_break_dict
from sphjax.cli import main
from sphjax.config import parse_config, read_yaml
from sphjax.geometry.grid import grid_sdf
from sphjax.geometry.shapes import shape_sdf

#: one worker runs the module, so that its module-scoped runs are made once
pytestmark = pytest.mark.xdist_group(__name__)


def _write(tmp: Path, raw: dict) -> Path:
    path = tmp / "scene.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def _run(tmp: Path, raw: dict) -> Path:
    out = tmp / "run"
    assert main(["run", str(_write(tmp, raw)), "--out", str(out), "--no-progress"]) == 0
    return out


def _scene_2d(tmp: Path) -> dict:
    """A 2D dam break (~170 particles, 3 frames) with a mound in the tank, a ramp coast from a
    profile at its far end, the optional colour and free-surface fields, and a rigid box
    thrown turning through the air above the tank (the bodies effect)."""
    (tmp / "ramp.csv").write_text("x,z\n0,-0.01\n0.16,-0.01\n0.2286,0.04\n")
    return dam_break_dict(
        spacing=0.006, t_end=0.02, frame=0.01, coast={"profile": str(tmp / "ramp.csv")},
        solids=[{"name": "mound", "shape": {"type": "mound", "center": [2.6 * A], "base": 0.0,
                                            "crest_height": 0.4 * A, "crest_width": 0.2 * A, "slope": 1.0}}],
        bodies=[{"name": "box", "shape": {"type": "box", "lower": [1.5 * A, 2.2 * A], "upper": [1.9 * A, 2.5 * A]},
                 "density": 500.0, "velocity": [0.5, 0.0], "angular_velocity": 4.0}],
        effects=["gravity", "pressure", "viscosity.artificial", "density_diffusion.molteni", "walls", "bodies"],
        output={"fields": ["colour", "free_surface"]})


def _scene_3d(tmp: Path) -> dict:
    """A 3D dam break (~300 particles, 3 frames) with a box and a ball in the tank and a ramp
    coast from an STL mesh at its far end."""
    w = 0.5 * A
    ramp = trimesh.convex.convex_hull(np.array([[0, 0, 0], [0, w, 0], [0.0686, 0, 0], [0.0686, w, 0],
                                                [0.0686, 0, 0.04], [0.0686, w, 0.04]]))
    ramp.export(tmp / "ramp.stl")
    return dam_break_dict(
        spacing=0.008, dim=3, t_end=0.02, frame=0.01,
        coast={"mesh": str(tmp / "ramp.stl"), "offset": [0.16, 0.0, 0.0]},
        solids=[{"name": "block", "shape": {"type": "box", "lower": [1.8 * A, 0.0, 0.0],
                                            "upper": [2.3 * A, 0.25 * A, 0.5 * A]}},
                {"name": "ball", "shape": {"type": "sphere", "center": [2.0 * A, 0.25 * A, 1.5 * A],
                                           "radius": 0.2 * A}}])


@pytest.fixture(scope="module")
def run_2d(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("export_2d")
    return _run(tmp, _scene_2d(tmp))


@pytest.fixture(scope="module")
def run_3d(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("export_3d")
    return _run(tmp, _scene_3d(tmp))


def _listing(folder: Path) -> set:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def _pvd(path: Path) -> list[tuple[float, str]]:
    root = ET.parse(path).getroot()
    assert root.get("type") == "Collection"
    return [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]


def _solid_sdf(shape, points):
    params = {k: jnp.asarray(v) for k, v in shape.params().items()}
    f = lambda x: shape_sdf(shape.kind, x, params)
    return np.asarray(jax.vmap(f)(points)), np.asarray(jax.vmap(jax.grad(f))(points))


def _array(var) -> str:
    """The VTK array name of a result.nc variable: ``name [units]``, a flag (no units) by name."""
    return f"{var.name} [{var.attrs['units']}]" if "units" in var.attrs else var.name


def _check_frames(run: Path, vtk: Path, every: int = 1, fields=None):
    """Every exported frame against result.nc: the points (2D: (x, 0, z)) and each particle
    field, bitwise and in the same dtype; the .pvd's times are result.nc's."""
    with xr.open_dataset(run / "result.nc") as ds:
        times = ds["time"].values
        entries = _pvd(vtk / "particles.pvd")
        assert [t for t, _ in entries] == times[::every].tolist()
        names = fields or [n for n, v in ds.data_vars.items() if "particle" in v.dims and n != "position"]
        dim = ds.sizes["dim"]
        for k, (_, rel) in zip(range(0, len(times), every), entries):
            assert rel == f"particles/frame_{k:06d}.vtu"
            m = meshio.read(vtk / rel)
            pos = ds["position"].isel(time=k).values
            assert m.points.dtype == pos.dtype == np.float32
            if dim == 2:
                assert np.array_equal(m.points[:, [0, 2]], pos) and np.all(m.points[:, 1] == 0)
            else:
                assert np.array_equal(m.points, pos)
            assert np.array_equal(m.cells_dict["vertex"][:, 0], np.arange(len(pos)))
            assert sorted(m.point_data) == sorted(_array(ds[n]) for n in names)
            for n in names:
                got, want = m.point_data[_array(ds[n])], ds[n].isel(time=k).values
                assert got.dtype == want.dtype
                if want.ndim == 2 and dim == 2:             # vectors padded as the points are
                    assert got.shape == (len(pos), 3) and np.all(got[:, 1] == 0)
                    got = got[:, [0, 2]]
                assert np.array_equal(got, want), n
    return entries


@pytest.mark.slow
def test_2d_run_exports_every_frame_field_and_contour(run_2d, capsys):
    assert main(["export", str(run_2d), "--format", "vtk"]) == 0
    vtk = run_2d / "vtk"
    assert f"wrote {vtk / 'particles.pvd'} (3 frames) and 2 solid surface(s)" in capsys.readouterr().out
    _check_frames(run_2d, vtk)
    assert '"kind": "export"' in (vtk / ".sphjax-run").read_text()
    assert not [p for p in run_2d.iterdir() if p.name.endswith(".part")]
    conf = parse_config(read_yaml(run_2d / "config.yaml"))
    with xr.open_dataset(run_2d / "result.nc") as ds:
        assert {"colour", "free_surface"} <= set(ds.data_vars)
        spacing = ds.attrs["spacing"]
        # the mound: its exact SDF at the contour's points, sampled at dx / 2
        m = meshio.read(vtk / "solids" / "mound.vtu")
        assert len(m.cells_dict["line"]) > 10 and np.all(m.points[:, 1] == 0)
        d, _ = _solid_sdf(conf.solids[0].shape, jnp.asarray(m.points[:, [0, 2]]))
        assert np.abs(d).max() < 0.05 * spacing
        # the coast: on the zero of the grid the run used (result.nc's coast_sdf), bilinear
        g = ds["coast_sdf"]
        origin = np.array([g["sdf_x"].values[0], g["sdf_z"].values[0]])
        step = np.array([g["sdf_x"].values[1] - origin[0], g["sdf_z"].values[1] - origin[1]])
        c = meshio.read(vtk / "solids" / "coast.vtu")
        xz = jnp.asarray(c.points[:, [0, 2]], jnp.float32)
        d = np.asarray(jax.vmap(lambda x: grid_sdf(x, origin, step, jnp.asarray(g.values)))(xz))
        assert np.abs(d).max() < 1e-3 * step.min()
        # the ramp's slope, 0.05 m over 0.0686 m, is on the contour
        on_slope = (c.points[:, 0] > 0.17) & (c.points[:, 0] < 0.22)
        assert np.allclose(c.points[on_slope, 2], -0.01 + (c.points[on_slope, 0] - 0.16) * 0.05 / 0.0686,
                           atol=0.1 * step.min())
        # the domain box's four edges in the x-z plane
        box = meshio.read(vtk / "domain.vtu")
        lo, hi = ds.attrs["domain_lower"], ds.attrs["domain_upper"]
        assert len(box.cells_dict["line"]) == 4
        assert np.allclose(box.points.min(0), [lo[0], 0, lo[1]]) and np.allclose(box.points.max(0), [hi[0], 0, hi[1]])


def test_a_rigid_body_surface_follows_its_pose(run_2d, tmp_path, capsys):
    """The bodies effect: each body's surface is a time series (bodies/<name>.pvd), in every
    frame on the body's shape at that frame's pose in result.nc (a box thrown turning: its
    contour, moved back to where it started, lies on the box's SDF), with the rigid
    velocity v + omega x r at each point."""
    vtk = tmp_path / "vtk"
    assert main(["export", str(run_2d), "--out", str(vtk)]) == 0
    assert "and 2 solid surface(s), 1 body surface series in" in capsys.readouterr().out
    conf = parse_config(read_yaml(run_2d / "config.yaml"))
    shape = conf.bodies[0].shape
    centre = np.asarray(shape.params()["center"], float)
    with xr.open_dataset(run_2d / "result.nc") as ds:
        times = ds["time"].values
        entries = _pvd(vtk / "bodies" / "box.pvd")
        assert [t for t, _ in entries] == pytest.approx(list(times)) and len(entries) == 3
        for k, (_, rel) in enumerate(entries):
            m = meshio.read(vtk / "bodies" / rel)
            assert len(m.cells_dict["line"]) > 20 and np.all(m.points[:, 1] == 0)
            o = ds["body_position"].values[k, 0]
            a = float(ds["body_angle"].values[k, 0])
            rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
            r = m.points[:, [0, 2]] - o
            d, _ = _solid_sdf(shape, jnp.asarray(r @ rot + centre))      # R^T r, back where it started
            assert np.abs(d).max() < 0.05 * ds.attrs["spacing"], k
            w, v = float(ds["body_angular_velocity"].values[k, 0]), ds["body_velocity"].values[k, 0]
            u = m.point_data["velocity [m s-1]"][:, [0, 2]]
            assert np.allclose(u, v + w * np.stack([-r[:, 1], r[:, 0]], -1), atol=1e-6)
        assert abs(a) > 0.05 and np.linalg.norm(o - centre) > 0.005    # it moved and turned


@pytest.mark.slow
def test_3d_run_exports_surfaces_on_the_solids(run_3d, capsys):
    out = run_3d.parent / "paraview"
    assert main(["export", str(run_3d), "--out", str(out)]) == 0
    assert f"wrote {out / 'particles.pvd'} (3 frames) and 3 solid surface(s)" in capsys.readouterr().out
    _check_frames(run_3d, out)
    conf = parse_config(read_yaml(run_3d / "config.yaml"))
    spacing = conf.particles.spacing
    for solid in conf.solids:
        m = meshio.read(out / "solids" / f"{solid.name}.vtu")
        tri = m.cells_dict["triangle"]
        assert len(tri) > 50
        d, grad = _solid_sdf(solid.shape, jnp.asarray(m.points))
        assert np.abs(d).max() < 0.05 * spacing, solid.name
        # the normals and the triangles' winding face out of the solid (on the box's edges and
        # corners the exact gradient is one face's normal, or half of it)
        assert np.all(np.sum(m.point_data["normal [1]"] * grad, 1) > 0.2)
        a, b, c = (m.points[tri[:, i]] for i in range(3))
        centre_grad = _solid_sdf(solid.shape, jnp.asarray((a + b + c) / 3))[1]
        assert np.mean(np.sum(np.cross(b - a, c - a) * centre_grad, 1) > 0) > 0.99
    with xr.open_dataset(run_3d / "result.nc") as ds:
        g = ds["coast_sdf"]
        axes = [g[a].values for a in ("sdf_x", "sdf_y", "sdf_z")]
        origin, step = np.array([a[0] for a in axes]), np.array([a[1] - a[0] for a in axes])
        c = meshio.read(out / "solids" / "coast.vtu")
        d = np.asarray(jax.vmap(lambda x: grid_sdf(x, origin, step, jnp.asarray(g.values)))(
            jnp.asarray(c.points, jnp.float32)))
        assert np.abs(d).max() < 1e-3 * step.min()
    ramp = trimesh.load(run_3d.parent / "ramp.stl")
    ramp.apply_translation([0.16, 0.0, 0.0])
    inside = np.all((c.points >= ramp.bounds[0] - 1e-9) & (c.points <= ramp.bounds[1] + 1e-9), axis=1)
    _, dist, _ = trimesh.proximity.closest_point(ramp, c.points[inside])
    assert inside.mean() > 0.5 and dist.max() < 0.5 * step.max()
    assert len(meshio.read(out / "domain.vtu").cells_dict["line"]) == 12


@pytest.mark.slow
def test_every_and_fields_choose_frames_and_arrays(run_2d):
    out = run_2d.parent / "some"
    assert main(["export", str(run_2d), "--out", str(out), "--every", "2", "--fields", "density,position,velocity"]) == 0
    entries = _check_frames(run_2d, out, every=2, fields=["velocity", "density"])
    assert [f for _, f in entries] == ["particles/frame_000000.vtu", "particles/frame_000002.vtu"]
    assert sorted(p.name for p in (out / "particles").iterdir()) == ["frame_000000.vtu", "frame_000002.vtu"]


@pytest.mark.slow
def test_force_replaces_only_an_earlier_export(run_2d, tmp_path, capsys):
    out = tmp_path / "vtk"
    assert main(["export", str(run_2d), "--out", str(out), "--every", "2"]) == 0
    capsys.readouterr()
    before = _listing(tmp_path)
    assert main(["export", str(run_2d), "--out", str(out)]) == 2
    assert f"export folder {str(out)!r} already exists" in capsys.readouterr().err
    assert _listing(tmp_path) == before
    assert main(["export", str(run_2d), "--out", str(out), "--force"]) == 0
    assert len(_pvd(out / "particles.pvd")) == 3
    # a run folder, and a user's folder, are never replaced
    for victim in (run_2d, tmp_path / "mine"):
        victim.mkdir(exist_ok=True)
        (victim / "notes.txt").write_text("keep me")
        kept = _listing(victim)
        assert main(["export", str(run_2d), "--out", str(victim), "--force"]) == 2
        err = capsys.readouterr().err
        assert str(victim) in err and "not replaced" in err
        assert _listing(victim) == kept and (victim / "notes.txt").read_text() == "keep me"
        (victim / "notes.txt").unlink()


@pytest.mark.slow
def test_a_failure_midway_leaves_nothing_and_keeps_the_earlier_export(run_2d, tmp_path, monkeypatch, capsys):
    out = tmp_path / "vtk"
    assert main(["export", str(run_2d), "--out", str(out), "--every", "2"]) == 0
    before = _listing(tmp_path)
    real = meshio.write
    calls = []

    def failing(path, mesh, **kw):
        calls.append(path)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        return real(path, mesh, **kw)

    monkeypatch.setattr(meshio, "write", failing)
    with pytest.raises(OSError, match="No space left"):
        main(["export", str(run_2d), "--out", str(out), "--force"])
    assert _listing(tmp_path) == before
    assert len(_pvd(out / "particles.pvd")) == 2


# ---------------------------------------------------------------- bad input, no run needed
def _fake_run(folder: Path, marker: str = '{"kind": "run"}', result: bytes | None = None) -> Path:
    folder.mkdir()
    (folder / ".sphjax-run").write_text(marker)
    (folder / "config.yaml").write_text(yaml.safe_dump(dam_break_dict()))
    if result is not None:
        (folder / "result.nc").write_bytes(result)
    return folder


@pytest.mark.parametrize("case, message", [
    ("missing", "no such folder"),
    ("plain", "is not a run directory (no .sphjax-run marker"),
    ("comparison", "is a sphjax comparison folder, not a run directory"),
    ("no_result", "is not a finished run directory (no result.nc)"),
    ("garbage", "result.nc' cannot be read as netCDF"),
    ("truncated", "result.nc' cannot be read as netCDF"),
    ("not_sphjax", "result.nc' is not a sphjax result"),
])
def test_bad_run_folders_exit_2_naming_the_path_and_write_nothing(tmp_path, capsys, case, message):
    run = tmp_path / "run"
    if case == "plain":
        run.mkdir()
        (run / "result.nc").write_text("")
    elif case == "comparison":
        _fake_run(run, '{"kind": "comparison"}')
    elif case == "no_result":
        _fake_run(run)
    elif case == "garbage":
        _fake_run(run, result=b"this is not netCDF\n" * 10)
    elif case == "truncated":
        xr.Dataset({"position": (("time", "particle", "dim"), np.zeros((2, 50, 2), np.float32))}).to_netcdf(
            tmp_path / "full.nc", engine="netcdf4")
        _fake_run(run, result=(tmp_path / "full.nc").read_bytes()[:600])
        (tmp_path / "full.nc").unlink()
    elif case == "not_sphjax":
        xr.Dataset({"elevation": (("y", "x"), np.zeros((3, 4)))}).to_netcdf(tmp_path / "other.nc")
        _fake_run(run, result=(tmp_path / "other.nc").read_bytes())
        (tmp_path / "other.nc").unlink()
    before = _listing(tmp_path)
    assert main(["export", str(run)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err and str(run) in err
    assert _listing(tmp_path) == before


def test_unknown_field_and_bad_options_exit_2(tmp_path, capsys):
    run = _fake_run(tmp_path / "run")
    ds = xr.Dataset({"position": (("time", "particle", "dim"), np.zeros((2, 5, 2), np.float32), {"units": "m"}),
                     "density": (("time", "particle"), np.ones((2, 5), np.float32), {"units": "kg m-3"})},
                    coords={"time": [0.0, 0.1]})
    ds.to_netcdf(run / "result.nc")
    before = _listing(tmp_path)
    assert main(["export", str(run), "--fields", "density,presure"]) == 2
    err = capsys.readouterr().err
    assert "--fields: 'presure' is not a particle field" in err and "density" in err
    for bad in (["--format", "vtu"], ["--every", "0"]):
        with pytest.raises(SystemExit) as e:
            main(["export", str(run), *bad])
        assert e.value.code == 2
        assert bad[1] in capsys.readouterr().err
    assert _listing(tmp_path) == before
    # the smallest result.nc exports (no solids; the domain from config.yaml), in the x-z plane
    assert main(["export", str(run)]) == 0
    m = meshio.read(run / "vtk" / "particles" / "frame_000001.vtu")
    assert m.points.shape == (5, 3) and list(m.point_data) == ["density [kg m-3]"]
    box = meshio.read(run / "vtk" / "domain.vtu")
    assert np.allclose(box.points.max(0), [4 * A, 0.0, 3.5 * A]) and not any((run / "vtk" / "solids").iterdir())
