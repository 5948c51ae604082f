"""The netCDF outputs (result.nc, impulse.nc, design.nc, the accuracy-cost results.nc) against
the CF conventions, checked by the IOOS compliance checker (``cf:1.8``, offline).

The one deviation allowed is the time axis's units: "s" since the start of the run, not
"<unit> since <epoch>" (there is no calendar date; see ``sphjax.post.io.TIME_ATTRS``), which
the checker reports as two high-priority findings on ``time``.  Every other high-priority
finding, and any exception inside the checker, fails; the medium ones are listed in the
message (the dimension order (time, particle, dim) of result.nc is one, kept for its readers).
"""
import warnings

import numpy as np
import pytest
import xarray as xr
import yaml
from compliance_checker.suite import CheckSuite

import sphjax
from sphjax import design
from sphjax.design.io import design_dataset
from sphjax.post.io import write_netcdf


CHECKER = "cf:1.8"
# (section, message) of the findings that the choice of time units brings, and only those
TIME_UNITS = {("§3.1 Units", "time must be in a valid units format <unit> since <epoch> not s"),
              ("§4.4 Time Coordinate", "time does not have correct time units")}


def cf_findings(path) -> dict:
    """{"high" | "medium" | "low": [(section, message)], "exceptions": [text]} of the CF checker on a file."""
    suite = CheckSuite()
    with warnings.catch_warnings():          # its other checkers' deprecation notices (ioos_sos)
        warnings.simplefilter("ignore", DeprecationWarning)
        suite.load_all_available_checkers()
    ds = suite.load_dataset(str(path))
    try:
        groups, errors = suite.run_all(ds, [CHECKER])[CHECKER]
        report = suite.build_structure(CHECKER, groups, str(path))
    finally:
        ds.close()
    out = {p: [(r.name, m) for r in report[f"{p}_priorities"] for m in r.msgs] for p in ("high", "medium", "low")}
    out["exceptions"] = [f"{name}: {exc!r}" for name, (exc, _) in errors.items()]
    return out


def assert_cf(path, allowed=frozenset()):
    """No high-priority finding outside ``allowed`` and no checker exception; the medium ones in the message."""
    f = cf_findings(path)
    high = [h for h in f["high"] if h not in allowed]
    medium = "\n  ".join(f"{s}: {m}" for s, m in f["medium"]) or "none"
    assert not high and not f["exceptions"], (
        f"{path.name}: high-priority CF findings {high}, checker exceptions {f['exceptions']}\n"
        f" medium ones:\n  {medium}")
    return f


def _beach(tmp_path):
    """A still-water beach on a profile coast: an SDF grid in result.nc and the coast's bins
    (with arc length and surface height) in impulse.nc."""
    (tmp_path / "beach.csv").write_text("x,z\n0,0\n0.3,0\n1.0,0.1\n")
    return {"name": "cf_beach", "dim": 2, "coast": {"profile": str(tmp_path / "beach.csv")},
            "fluid": [{"region": {"type": "water", "level": 0.06}, "lattice": "square"}],
            "particles": {"spacing": 0.02},
            "effects": ["gravity", "pressure", "viscosity.artificial", "walls", "impulse"], "gravity": [0, -9.81],
            "output": {"fields": ["colour", "free_surface"]}, "solver": {"t_end": 0.01, "frame_interval": 0.005}}


@pytest.mark.slow
def test_result_and_impulse_nc_follow_cf(tmp_path):
    """One run covers every writer's part: fields, flags, the coast's SDF grid, the impulse bins."""
    result = sphjax.run(sphjax.build_scene(sphjax.parse_config(_beach(tmp_path))))
    res = write_netcdf(result.to_xarray(), tmp_path / "result.nc")
    imp = write_netcdf(result.impulse_dataset(), tmp_path / "impulse.nc")
    f = assert_cf(res, allowed=TIME_UNITS)
    assert set(f["high"]) == TIME_UNITS            # the time axis is found as time, and only its units differ
    assert_cf(imp)
    with xr.open_dataset(res) as ds:               # what the readers see is unchanged
        assert ds["time"].attrs["units"] == "s" and ds["time"].dtype == np.float64
        assert ds.attrs["Conventions"] == "CF-1.8" and ds.attrs["history"].startswith("created ")
        assert list(ds["dim"].values) == ["x", "y"]
        assert "_FillValue" not in ds["time"].encoding and ds["particle"].dtype == np.int32
        assert all("units" in ds[v].attrs or "flag_meanings" in ds[v].attrs for v in ds.data_vars)
    with xr.open_dataset(imp) as ds:
        assert float(ds["peak_force"].sel(part="other")) >= 0.0
        assert all("units" in ds[v].attrs for v in ds.data_vars)


def _study(tmp_path):
    """A design study's config (tests/test_design.py's), loaded: its scene is built, not run."""
    from test_design import wave_dict
    (tmp_path / "scene.yaml").write_text(yaml.safe_dump(wave_dict(t_end=0.03, dtype="float32", spacing=0.02)))
    raw = {"scene": "scene.yaml", "structure": "breakwater",
           "variables": {"center": {"lower": 0.3, "upper": 0.45}, "crest_height": {"lower": 0.02, "upper": 0.08}},
           "constraints": {"method": "projection", "budget": 0.004, "keep_out": [{"lower": [0.2], "upper": [0.25]}]},
           "optimizer": {"name": "adam", "learning_rate": 0.005}, "iterations": 2}
    (tmp_path / "design.yaml").write_text(yaml.safe_dump(raw))
    return design.load_study(tmp_path / "design.yaml")


def _history(n=3):
    """Iteration records as :func:`sphjax.design.study.run_study` keeps them (made up)."""
    return [{"loss": 1.0 - 0.1 * i, "impulse": 2.0 - 0.1 * i, "status": 0, "material": 0.003, "grad_norm": 0.5,
             "parts": {"impulse": 1.0 - 0.1 * i, "material": 0.0, "penalty": 0.0},
             "params": {"center": [0.38 + 0.01 * i], "crest_height": 0.06}, "grad": {"center": [0.1], "crest_height": 0.2},
             "constraints": {"bounds.center": -0.01, "budget": -0.001, "keep_out.0": -0.1}, "wall_time": 1.5,
             **({"fd_dropped": 1} if i == 1 else {})} for i in range(n)]


def test_design_nc_follows_cf(tmp_path):
    study = _study(tmp_path)
    path = write_netcdf(design_dataset(_history(), study.config, study.scene), tmp_path / "design.nc")
    assert_cf(path)
    with xr.open_dataset(path) as ds:
        assert ds["material"].attrs["units"] == "m2" and ds["grad_center"].attrs["units"] == "m-1"
        assert ds["constraint_budget"].attrs["units"] == "m2" and int(ds["fd_dropped"][1]) == 1
        assert ds["iteration"].dtype == np.int32 and ds["status"].dtype == np.int32


def test_accuracy_cost_results_nc_follows_cf(tmp_path):
    from experiments.accuracy_cost import sweep
    rows = [{"case": "dam_break", "setting": "baseline", "resolution": r, "ladder": True, "dtype": "float32",
             "message": "", "error": 0.1 / r, "wall_s": 0.01 * r, "particles": 100 * r} for r in (10, 20)]
    path = write_netcdf(sweep.to_dataset(rows, {"machine": "test"}), tmp_path / "results.nc")
    assert_cf(path)
    with xr.open_dataset(path) as ds:
        assert ds["ladder"].dtype == bool and list(ds["case"].values) == ["dam_break"] * 2


def test_status_flags_name_every_status_bit():
    from sphjax.post.io import STATUS_BITS, status_attrs
    from sphjax.state import Status
    assert [b for b, _ in STATUS_BITS] == sorted(Status.NAMES)
    a = status_attrs()
    assert len(a["flag_masks"]) == len(a["flag_meanings"].split()) and a["flag_masks"].dtype == np.int32


def test_the_check_fails_on_what_write_netcdf_prevents(tmp_path):
    """The checker sees the faults: the same design.nc written by plain ``to_netcdf`` (int64
    iteration, status and counts) and with a variable's long_name dropped fails."""
    study = _study(tmp_path)
    ds = design_dataset(_history(), study.config, study.scene)
    ds["fd_dropped"] = ds["fd_dropped"].astype(np.int64)
    del ds["loss_penalty"].attrs["long_name"]
    ds.to_netcdf(tmp_path / "plain.nc")
    with pytest.raises(AssertionError, match="datatype is int64"):
        assert_cf(tmp_path / "plain.nc")
    high = cf_findings(tmp_path / "plain.nc")["high"]
    assert any("long_name or/and standard_name is highly recommended for variable loss_penalty" in m for _, m in high)
