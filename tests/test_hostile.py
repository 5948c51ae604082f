"""A hostile corpus: plain mistakes and bad files given to the command line.

Every case must end with exit code 2, one error message that names the culprit (the key,
file, option or value), no Python traceback, and nothing left behind in the working folder
(no run folder, no partial file).  The cases run the CLI in-process (``sphjax.cli.main``)
from an empty working folder, so each costs a config check rather than a JAX start-up;
none of them reaches a compiled step."""
from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import dam_break_dict
from sphjax.cli import main

pytestmark = pytest.mark.xdist_group("hostile")


# ----------------------------------------------------------------------------- helpers
def _tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")} | {
        str(p.relative_to(root)) for p in root.rglob(".*")}


def _cli(argv, cwd: Path, capsys):
    """(exit code, stderr) of ``sphjax ARGV`` run in ``cwd``; an exception escaping main is a failure."""
    old = os.getcwd()
    os.chdir(cwd)
    try:
        try:
            code = main([str(a) for a in argv])
        except SystemExit as e:                 # argparse's own usage errors
            code = e.code
    finally:
        os.chdir(old)
    out = capsys.readouterr()
    return code, out.err, out.out


def _refused(argv, cwd: Path, capsys, *culprits: str, keep: set[str] | None = None):
    """Assert the refusal: exit 2, each ``culprit`` in the message, no traceback, nothing new in ``cwd``."""
    before = _tree(cwd) if keep is None else keep
    code, err, out = _cli(argv, cwd, capsys)
    assert code == 2, f"exit {code}\nstderr: {err}\nstdout: {out}"
    assert "Traceback" not in err + out, err
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert lines, "no message"
    message = err
    for c in culprits:
        assert c.lower() in message.lower(), f"{c!r} not named in: {message}"
    if not lines[0].startswith("usage:"):
        assert len([ln for ln in lines if ln.startswith("error")]) == 1, err
    assert _tree(cwd) == before, f"left behind: {sorted(_tree(cwd) - before)}"
    return message


def _write(cwd: Path, raw, name="scene.yaml") -> Path:
    path = cwd / name
    path.write_text(raw if isinstance(raw, str) else yaml.safe_dump(raw))
    return path


def _tiny(**over):
    raw = dam_break_dict(spacing=0.01, t_end=0.02, frame=0.01)
    for key, value in over.items():
        node = raw
        *head, last = key.split(".")
        for k in head:
            node = node.setdefault(k, {}) if not k.isdigit() else node[int(k)]
        node[last] = value
    return raw


def _coast_2d(profile_csv: str):
    raw = _tiny()
    raw["domain"] = {"lower": [0.0, 0.0], "upper": [1.0, 0.4]}
    raw["coast"] = {"profile": profile_csv}
    raw["fluid"] = [{"region": {"type": "water", "level": 0.15}, "lattice": "square",
                     "initial": {"type": "hydrostatic"}}]
    raw["particles"]["spacing"] = 0.02
    return raw


def _mesh_3d(mesh_file: str, scale=1.0):
    raw = dam_break_dict(spacing=0.02, dim=3, t_end=0.02, frame=0.01)
    raw["domain"] = {"lower": [0.0, 0.0, 0.0], "upper": [1.0, 0.5, 0.4]}
    raw["coast"] = {"mesh": mesh_file, "scale": scale}
    raw["fluid"] = [{"region": {"type": "water", "level": 0.15}, "lattice": "cubic",
                     "initial": {"type": "hydrostatic"}}]
    return raw


@pytest.fixture
def cwd(tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    return work


# ----------------------------------------------------------------------------- config values
VALUE_CASES = {
    # key: (override, words the message must hold)
    "spacing_inf": ({"particles.spacing": math.inf}, ["particles.spacing"]),
    "spacing_nan": ({"particles.spacing": math.nan}, ["particles.spacing"]),
    "spacing_negative": ({"particles.spacing": -0.01}, ["particles.spacing"]),
    "hdx_nan": ({"particles.hdx": math.nan}, ["particles.hdx"]),
    "domain_nan": ({"domain.upper": [math.nan, 0.35]}, ["domain"]),
    "domain_inf": ({"domain.lower": [-math.inf, 0.0]}, ["domain"]),
    "domain_inverted": ({"domain.upper": [-1.0, 0.35]}, ["domain"]),
    "gravity_nan": ({"gravity": [0.0, math.nan]}, ["gravity"]),
    "gravity_inf": ({"gravity": [0.0, -math.inf]}, ["gravity"]),
    "gravity_wrong_length": ({"gravity": [0.0, -9.81, 0.0]}, ["gravity"]),
    "t_end_negative": ({"solver.t_end": -1.0}, ["solver.t_end"]),
    "t_end_inf": ({"solver.t_end": math.inf}, ["solver.t_end"]),
    "frame_interval_above_t_end": ({"solver.frame_interval": 0.5}, ["solver.frame_interval", "t_end"]),
    "frame_interval_zero": ({"solver.frame_interval": 0.0}, ["solver.frame_interval"]),
    "dt_factor_zero": ({"solver.dt_factor": 0.0}, ["solver.dt_factor"]),
    "sound_speed_too_low": ({"eos.sound_speed": 0.01}, ["eos.sound_speed", "max_speed"]),
    "sound_speed_nan": ({"eos.sound_speed": math.nan}, ["eos.sound_speed"]),
    "max_speed_string": ({"eos.max_speed": "fast"}, ["eos.max_speed"]),
    "rest_density_zero": ({"material.rest_density": 0.0}, ["material.rest_density"]),
    "unknown_key": ({"solver.t_ned": 0.1}, ["t_ned"]),
    "unknown_section": ({"solvr": {"t_end": 0.1}}, ["solvr"]),
    "unknown_effect": ({"effects": ["gravity", "pressure", "walls", "viscosity.artifical"]}, ["viscosity.artifical"]),
    "unknown_kernel": ({"kernels.default": "gaussian_c9"}, ["gaussian_c9"]),
    "unknown_lattice": ({"fluid.0.lattice": "hexagonal_closest"}, ["lattice"]),
    "fluid_outside_domain": ({"fluid.0.region.upper": [5.0, 0.2]}, ["fluid"]),
    "fluid_zero_volume": ({"fluid.0.region.upper": [0.0, 0.2]}, ["fluid"]),
    "spacing_too_fine": ({"particles.spacing": 1e-6}, ["particles.spacing", "--max-particles"]),
    "laminar_viscosity_huge": ({"effects": ["gravity", "pressure", "viscosity.laminar", "walls"],
                                "material.viscosity": 1e6}, ["steps", "material.viscosity", "--max-steps"]),
    "name_parent": ({"name": "../x"}, ["name"]),
    "name_absolute": ({"name": "/tmp/sphjax_escape"}, ["name"]),
    "name_nul": ({"name": "a\x00b"}, ["name"]),
    "name_empty": ({"name": ""}, ["name"]),
}


@pytest.mark.parametrize("case", sorted(VALUE_CASES))
def test_bad_config_value(case, cwd, capsys):
    over, words = VALUE_CASES[case]
    path = _write(cwd, _tiny(**over))
    _refused(["run", path], cwd, capsys, *words)


# ----------------------------------------------------------------------------- config files
def test_duplicate_yaml_key_is_named_with_its_line(cwd, capsys):
    path = _write(cwd, yaml.safe_dump(_tiny()) + "solver: {t_end: 1.0, frame_interval: 0.1}\n")
    _refused(["run", path], cwd, capsys, "solver", "scene.yaml", "duplicate")


@pytest.mark.parametrize("content,words", [
    (bytes(range(256)) * 4, ["scene.yaml"]),                        # a binary file
    (b"", ["scene.yaml", "empty"]),
    (b"- 1\n- 2\n", ["scene.yaml", "mapping"]),                     # a list, not a mapping
    (b"name: x\n  dim: [2\n", ["scene.yaml", "line"]),              # YAML syntax error
    (b"\xff\xfe n\x00a\x00m\x00e\x00", ["scene.yaml"]),             # UTF-16 junk
], ids=["binary", "empty", "list", "syntax", "utf16"])
def test_unreadable_config_file(content, words, cwd, capsys):
    path = cwd / "scene.yaml"
    path.write_bytes(content)
    _refused(["run", path], cwd, capsys, *words)


def test_missing_config_names_the_file_and_suggests_a_bundled_name(cwd, capsys):
    _refused(["run", "dam_brake_2d"], cwd, capsys, "dam_brake_2d", "dam_break_2d")


def test_config_that_is_a_folder(cwd, capsys):
    (cwd / "folder.yaml").mkdir()
    _refused(["run", "folder.yaml"], cwd, capsys, "folder.yaml")


def test_a_design_study_given_to_run(cwd, capsys):
    _refused(["run", "breakwater_design_2d"], cwd, capsys, "breakwater_design_2d", "optimize")


# ----------------------------------------------------------------------------- --set
@pytest.mark.parametrize("setting,words", [
    ("solver.t_end", ["solver.t_end", "="]),                          # no value
    ("=0.1", ["="]),                                                   # no key
    ("fluid.5.lattice=cubic", ["fluid.5", "index"]),                   # index out of range
    ("fluid.x.lattice=cubic", ["fluid.x"]),                            # not an index
    ("domain.upper=[1.0, 0.35", ["domain.upper"]),                     # unbalanced bracket
    ("domain.upper={a: 1", ["domain.upper"]),                          # unbalanced brace
    ("solver.t_end=soon", ["solver.t_end"]),                           # not a number
    ("solver.t_end=nan", ["solver.t_end"]),
    ("solver.t_end.value=1", ["solver.t_end"]),                        # a key below a number
    ("solvr.t_end=1", ["solvr"]),
], ids=lambda v: v if isinstance(v, str) else None)
def test_bad_set(setting, words, cwd, capsys):
    path = _write(cwd, _tiny())
    _refused(["run", path, "--set", setting], cwd, capsys, *words)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=st.text(alphabet="[]{},:=.'\"0123456789abc- \x00", min_size=1, max_size=12))
def test_set_never_tracebacks(tmp_path_factory, text):
    """Any --set text is either accepted or refused with exit 2 and a message; never a traceback."""
    from sphjax.config import load_config
    from sphjax.errors import ConfigError
    work = tmp_path_factory.mktemp("set")
    path = _write(work, _tiny())
    try:
        load_config(str(path), [f"solver.t_end={text}"])
        load_config(str(path), [text])
    except ConfigError as e:
        assert str(e)


# ----------------------------------------------------------------------------- geometry files
def _profile(cwd, rows, name="beach.csv"):
    (cwd / name).write_text("x,z\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n")
    return name


GOOD_PROFILE = [(0.0, 0.0), (0.5, 0.0), (1.0, 0.3)]


@pytest.mark.parametrize("rows,words", [
    ([(0.0, 0.0), (0.7, 0.1), (0.5, 0.2), (1.0, 0.3)], ["beach.csv", "row 3"]),      # folded
    ([(0.0, 0.0), (0.5, math.nan), (1.0, 0.3)], ["beach.csv", "row 2"]),             # NaN
    ([(0.0, 0.0), (0.5, 0.0), (0.5, 0.1), (1.0, 0.3)], ["beach.csv", "row 3"]),       # duplicate x
    ([(0.0, 0.0)], ["beach.csv"]),                                                    # one row
    ([(0.0, 0.0), (0.5, "low"), (1.0, 0.3)], ["beach.csv"]),                          # text
    ([(0.0, 0.0), (0.5, math.inf), (1.0, 0.3)], ["beach.csv", "row 2"]),             # inf
], ids=["folded", "nan", "duplicate", "one_row", "text", "inf"])
def test_bad_profile_csv(rows, words, cwd, capsys):
    path = _write(cwd, _coast_2d(_profile(cwd, rows)))
    _refused(["run", path], cwd, capsys, *words)


def test_missing_profile_csv(cwd, capsys):
    path = _write(cwd, _coast_2d("nowhere.csv"))
    _refused(["run", path], cwd, capsys, "nowhere.csv")


def _raster(cwd, x, y, z, name="bay.nc"):
    import xarray as xr
    xr.Dataset({"elevation": (("y", "x"), np.asarray(z, float))},
               coords={"x": np.asarray(x, float), "y": np.asarray(y, float)}).to_netcdf(cwd / name)
    return name


def _raster_3d(name):
    raw = _mesh_3d("unused.stl")
    raw["coast"] = {"raster": name}
    return raw


@pytest.mark.parametrize("kind", ["non_monotonic_y", "one_by_one", "nan_everywhere", "garbage"])
def test_bad_raster(kind, cwd, capsys):
    if kind == "non_monotonic_y":
        name = _raster(cwd, [0, 0.5, 1.0], [0, 0.3, 0.2, 0.5], np.zeros((4, 3)) + [[0, 0.1, 0.3]])
    elif kind == "one_by_one":
        name = _raster(cwd, [0.0], [0.0], [[0.1]])
    elif kind == "nan_everywhere":
        name = _raster(cwd, [0, 0.5, 1.0], [0, 0.5], np.full((2, 3), np.nan))
    else:
        name = "bay.nc"
        (cwd / name).write_bytes(b"CDF\x01" + bytes(100))
    keep = _tree(cwd) | {"scene.yaml"}
    path = _write(cwd, _raster_3d(name))
    _refused(["run", path], cwd, capsys, "bay.nc", keep=keep)


def _box_mesh(cwd, name, mesh):
    mesh.export(cwd / name)
    return name


@pytest.mark.parametrize("kind", ["zero_volume", "self_intersecting", "open", "garbage", "empty", "missing",
                                  "wrong_suffix"])
def test_bad_mesh(kind, cwd, capsys):
    import trimesh
    name = "coast.stl"
    if kind == "zero_volume":                                   # a box squashed flat
        m = trimesh.creation.box((1.0, 0.5, 0.2))
        m.vertices[:, 2] = 0.0
        _box_mesh(cwd, name, m)
    elif kind == "self_intersecting":                           # two boxes through each other, one mesh
        a = trimesh.creation.box((0.6, 0.4, 0.2))
        b = trimesh.creation.box((0.6, 0.4, 0.2))
        b.apply_translation((0.3, 0.1, 0.05))
        _box_mesh(cwd, name, trimesh.util.concatenate([a, b]))
    elif kind == "open":
        m = trimesh.creation.box((1.0, 0.5, 0.2))
        m.update_faces(np.arange(len(m.faces)) > 1)
        _box_mesh(cwd, name, m)
    elif kind == "garbage":
        (cwd / name).write_text("solid nothing\nthis is not an STL\n")
    elif kind == "empty":
        (cwd / name).write_bytes(b"")
    elif kind == "wrong_suffix":
        name = "coast.docx"
        (cwd / name).write_text("x")
    keep = _tree(cwd) | {"scene.yaml"}
    path = _write(cwd, _mesh_3d(name))
    _refused(["run", path], cwd, capsys, name, keep=keep)


def test_mesh_at_scale_1000_is_refused_by_the_size_guard(cwd, capsys):
    import trimesh
    trimesh.creation.box((1.0, 0.5, 0.1)).export(cwd / "coast.stl")
    raw = _mesh_3d("coast.stl", scale=1000.0)
    raw["domain"] = {"lower": [0.0, 0.0, 0.0], "upper": [1000.0, 500.0, 400.0]}
    keep = _tree(cwd) | {"scene.yaml"}
    path = _write(cwd, raw)
    _refused(["run", path], cwd, capsys, "particles", keep=keep)


# ----------------------------------------------------------------------------- output paths
def test_out_empty(cwd, capsys):
    _refused(["run", _write(cwd, _tiny()), "--out", ""], cwd, capsys, "--out")


def test_out_parent_is_a_file(cwd, capsys):
    (cwd / "afile").write_text("mine")
    _refused(["run", _write(cwd, _tiny()), "--out", "afile/run"], cwd, capsys, "afile")


def test_out_is_a_file_even_with_force(cwd, capsys):
    (cwd / "afile").write_text("mine")
    _refused(["run", _write(cwd, _tiny()), "--out", "afile", "--force"], cwd, capsys, "afile")
    assert (cwd / "afile").read_text() == "mine"


def test_out_folder_sphjax_did_not_write_even_with_force(cwd, capsys):
    (cwd / "thesis").mkdir()
    (cwd / "thesis" / "thesis.tex").write_text("x")
    _refused(["run", _write(cwd, _tiny()), "--out", "thesis", "--force"], cwd, capsys, "thesis", "did not write")


def test_out_working_folder_with_force(cwd, capsys):
    _refused(["run", _write(cwd, _tiny()), "--out", ".", "--force"], cwd, capsys, "did not write")


def test_out_existing_run_without_force(cwd, capsys):
    run = cwd / "old"
    run.mkdir()
    (run / ".sphjax-run").write_text("run\n")
    _refused(["run", _write(cwd, _tiny()), "--out", "old"], cwd, capsys, "old", "--force")


def test_out_with_nul(cwd, capsys):
    _refused(["run", _write(cwd, _tiny()), "--out", "a\x00b"], cwd, capsys, "--out")


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0, reason="root writes into read-only folders")
def test_out_read_only_parent(cwd, capsys):
    ro = cwd / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        _refused(["run", _write(cwd, _tiny()), "--out", "ro/run"], cwd, capsys, "ro")
    finally:
        ro.chmod(0o700)


def test_resume_of_a_folder_that_is_not_a_run(cwd, capsys):
    (cwd / "notes").mkdir()
    _refused(["run", _write(cwd, _tiny()), "--resume", "notes"], cwd, capsys, "notes")


def test_resume_of_a_missing_folder(cwd, capsys):
    _refused(["run", _write(cwd, _tiny()), "--resume", "gone"], cwd, capsys, "gone")


@pytest.mark.parametrize("option", [["--checkpoint-every", "0"], ["--max-particles", "many"],
                                    ["--max-steps", "-5"]], ids=lambda o: o[0])
def test_bad_run_option(option, cwd, capsys):
    _refused(["run", _write(cwd, _tiny()), *option], cwd, capsys, option[0])


# ----------------------------------------------------------------------------- plot
def _fake_run(cwd, name="run"):
    run = cwd / name
    run.mkdir()
    (run / ".sphjax-run").write_text("run\n")
    return run


@pytest.mark.parametrize("kind", ["missing_folder", "no_result", "garbage", "truncated", "foreign"])
def test_plot_of_a_bad_run(kind, cwd, capsys):
    import xarray as xr
    if kind == "missing_folder":
        target = "nowhere"
    else:
        run = _fake_run(cwd)
        target = "run"
        if kind == "garbage":
            (run / "result.nc").write_bytes(os.urandom(2048))
        elif kind == "truncated":
            xr.Dataset({"pressure": (("time", "particle"), np.zeros((3, 10)))},
                       coords={"time": [0.0, 0.1, 0.2]}).to_netcdf(run / "full.nc")
            data = (run / "full.nc").read_bytes()
            (run / "full.nc").unlink()
            (run / "result.nc").write_bytes(data[: len(data) // 2])
        elif kind == "foreign":
            xr.Dataset({"temperature": (("lat",), np.zeros(4))}).to_netcdf(run / "result.nc")
    _refused(["plot", target, "--out", "p.png"], cwd, capsys, target)


@pytest.mark.parametrize("time", ["nan", "inf", "-1", "1e9"])
def test_plot_time_outside_the_run(time, small_run, cwd, capsys):
    _refused(["plot", small_run, "--time", time, "--out", "p.png"], cwd, capsys, "--time")


def test_plot_impulse_of_a_run_without_the_record(small_run, cwd, capsys):
    _refused(["plot", small_run, "--field", "impulse", "--out", "p.png"], cwd, capsys, "impulse.nc")


def test_plot_field_not_in_the_run(small_run, cwd, capsys):
    _refused(["plot", small_run, "--field", "viscous_force", "--out", "p.png"], cwd, capsys, "viscous_force")


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    """A finished tiny run (the one case here that runs a simulation)."""
    base = tmp_path_factory.mktemp("small_run")
    path = base / "tiny.yaml"
    path.write_text(yaml.safe_dump(_tiny()))
    code = main(["run", str(path), "--out", str(base / "run"), "--no-progress"])
    assert code == 0
    return base / "run"


# ----------------------------------------------------------------------------- bench
@pytest.mark.parametrize("cases,words", [
    ("2d:1e12", ["2d:1e12"]),
    ("4d:100", ["4d"]),
    ("2d:abc", ["abc"]),
    ("2d:-5", ["-5"]),
    ("2d", ["2d"]),
    ("", ["--cases"]),
    ("2d:1000,,3d", ["--cases"]),
], ids=["huge", "4d", "abc", "negative", "no_count", "empty", "empty_item"])
def test_bad_bench_cases(cases, words, cwd, capsys):
    _refused(["bench", "--cases", cases], cwd, capsys, *words)


@pytest.mark.parametrize("option", [["--steps", "0"], ["--repeats", "-1"], ["--steps", "x"]], ids=str)
def test_bad_bench_option(option, cwd, capsys):
    _refused(["bench", *option], cwd, capsys, option[0])


# ----------------------------------------------------------------------------- optimize / compare
def _study(cwd, **over):
    from sphjax.data import find_config
    raw = yaml.safe_load(Path(find_config("breakwater_design_2d")).read_text())
    raw["scene"] = str(Path(find_config("breakwater_flume_2d")))
    raw.update(over)
    path = cwd / "study.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


@pytest.mark.parametrize("over,words", [
    ({"optimizer": {"name": "adamm", "learning_rate": 0.01}}, ["adamm"]),
    ({"optimizer": {"name": "adam", "learning_rate": 0.01, "options": {"betaa": 0.9}}}, ["betaa"]),
    ({"optimizer": {"name": "adam", "learning_rate": -1.0}}, ["learning_rate"]),
    ({"variables": {"centre": {"lower": 0.6, "upper": 1.1}}}, ["centre"]),
    ({"variables": {"center": {"lower": 1.2, "upper": 0.6}}}, ["center"]),
    ({"structure": "pier"}, ["pier"]),
    ({"scene": "no_such_scene.yaml"}, ["no_such_scene.yaml"]),
    ({"iterations": 0}, ["iterations"]),
], ids=["optimiser_name", "optax_option", "learning_rate", "variable", "bounds", "structure", "scene", "iterations"])
def test_bad_study(over, words, cwd, capsys):
    path = _study(cwd, **over)
    _refused(["optimize", path, "--out", "study"], cwd, capsys, *words)


@pytest.mark.parametrize("iterations", ["-1", "0", "many"])
def test_bad_optimize_iterations(iterations, cwd, capsys):
    _refused(["optimize", _study(cwd), "--iterations", iterations, "--out", "study"], cwd, capsys, "--iterations")


def test_a_scene_given_to_optimize(cwd, capsys):
    _refused(["optimize", "dam_break_2d", "--out", "study"], cwd, capsys, "dam_break_2d")


def test_compare_without_a_solid_the_scene_lacks(cwd, capsys):
    _refused(["compare", "breakwater_flume_2d", "--without", "pier", "--out", "cmp"], cwd, capsys, "pier")


def test_compare_of_a_scene_without_the_impulse_record(cwd, capsys):
    _refused(["compare", _write(cwd, _tiny()), "--without", "breakwater", "--out", "cmp"], cwd, capsys,
             "breakwater")


@pytest.mark.parametrize("args,words", [
    (["--members", "0"], ["--members"]),
    (["--members", "2", "--jitter", "0.9"], ["--jitter"]),
    (["--members", "2", "--jitter", "0"], ["--jitter"]),
    (["--set", "inundation.ground=pier", "--set", "effects=[gravity, pressure, walls, impulse, inundation]"],
     ["inundation.ground", "pier"]),
    (["--set", "impulse.filter=-1"], ["impulse.filter"]),
], ids=["no_members", "jitter_too_large", "no_jitter", "ground", "filter"])
def test_bad_compare_options(args, words, cwd, capsys):
    _refused(["compare", "breakwater_flume_2d", "--without", "breakwater", "--out", "cmp", *args], cwd, capsys,
             *words)


def test_unknown_command(cwd, capsys):
    _refused(["rnu", "dam_break_2d"], cwd, capsys, "rnu")


def test_bundled_coast_at_scale_1000_with_the_domain_derived_from_it(cwd, capsys):
    """The domain comes from the mesh: its SDF grid is refused before it is sampled."""
    _refused(["run", "tsunami_coast_3d", "--set", "coast.scale=1000", "--set", "domain=null"], cwd, capsys,
             "bay_coast.stl", "particles.spacing", "--allow-large")
