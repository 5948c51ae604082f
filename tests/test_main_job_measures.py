"""The impact measures a coastal engineer reads, against physics:

* the dynamic load (beyond the still-water load of a companion run at rest): a jittered tank
  at rest books below 1 % of a wave's dynamic impulse, and dynamic + still = total exactly;
* the onshore load (contacts above the still-water line) is zero at rest;
* the inundation record against Ritter's (1892) dam break over a dry flat bed: depth
  h(x, t) = 4 / (9 g) (sqrt(g h0) - (x - x0) / (2 t))^2 and front x0 + 2 sqrt(g h0) t;
* the ensemble comparison: members differ, and the report's numbers are the per-member data's.
"""
import numpy as np
import pytest
import xarray as xr

import sphjax
from sphjax.cli import main as cli_main
from sphjax.observers import impulse
from sphjax.observers.inundation import limits
from sphjax.runner import run, still_water_load

pytestmark = pytest.mark.xdist_group("main_job_measures")

FLUME = "breakwater_flume_2d"          # d/dx = 5: 351 particles


@pytest.fixture(scope="module")
def flume_runs():
    """The wave and a jittered tank at rest, both against one still-water companion run (the
    two scenes' companions are the same scene: the flume at rest, the same dt and sound speed)."""
    wave = sphjax.load_scene(FLUME, ["impulse.still_water=true"])
    rest = sphjax.load_scene(FLUME, ["fluid.0.initial.type=hydrostatic", "impulse.still_water=true"])
    assert (rest.dt, rest.sound_speed) == (wave.dt, wave.sound_speed)
    still = still_water_load(wave)
    return {"wave": run(wave, still_water=still), "rest": run(rest, jitter=(0.05, 1), still_water=still)}


def test_a_tank_at_rest_books_no_dynamic_impulse(flume_runs):
    """A jittered member at rest against its unjittered still-water companion: its dynamic
    impulse on the beach is below 1 % of the wave's (measured 0.34 %)."""
    wave = impulse.part_loads(flume_runs["wave"].scene, flume_runs["wave"].records)["beach"]
    rest = impulse.part_loads(flume_runs["rest"].scene, flume_runs["rest"].records)["beach"]
    assert wave["dynamic_impulse"] > 0.1 * wave["impulse"]
    assert abs(rest["dynamic_impulse"]) < 0.01 * wave["dynamic_impulse"]
    assert rest["onshore_impulse"] == 0.0 and rest["peak_onshore_force"] == 0.0


def test_dynamic_plus_still_water_load_is_the_whole_load(flume_runs):
    """Per part, the dynamic impulse vector plus the still-water force integrated over the
    same steps is the total impulse (the record's momentum balance is unchanged)."""
    res = flume_runs["wave"]
    rec = res.records
    still = rec["still_force"][: res.stats["steps"]].sum(axis=0) * res.scene.dt
    np.testing.assert_allclose(rec["dynamic_impulse"] + still, rec["total_impulse"], rtol=2e-4,
                               atol=2e-4 * np.abs(rec["total_impulse"]).max())
    bins = rec["dynamic_normal_impulse"].sum(axis=1)
    still_bins = rec["still_normal"].sum(axis=(0, 2)) * res.scene.config.solver.frame_interval
    np.testing.assert_allclose(bins + still_bins, rec["normal_impulse"].sum(axis=1), rtol=2e-4)


def ritter_scene(t_end=0.4, spacing=0.005):
    return sphjax.build_scene(sphjax.parse_config({
        "name": "ritter", "dim": 2,
        "domain": {"lower": [0.0, 0.0], "upper": [1.6, 0.2]},
        "fluid": [{"region": {"type": "box", "lower": [0.0, 0.0], "upper": [0.5, 0.1]},
                   "lattice": "square", "initial": {"type": "hydrostatic"}}],
        "particles": {"spacing": spacing, "hdx": 1.3},
        "kernels": {"default": "wendland_c2"},
        "effects": ["gravity", "pressure", "viscosity.artificial", "density_diffusion.molteni", "walls",
                    "inundation"],
        "gravity": [0.0, -9.81], "artificial_viscosity": {"alpha": 0.02}, "density_diffusion": {"delta": 0.1},
        "inundation": {"ground": "domain.lower.1", "bin_size": 0.02},
        "solver": {"t_end": t_end, "frame_interval": t_end / 4}}))


def test_inundation_of_a_dry_bed_follows_ritter():
    """The largest depth over the run and the inundation limit of a dam break (h0 = 0.1 m,
    x0 = 0.5 m, dx = 5 mm) at t = 0.4 s, against Ritter's solution: depth within 3 % of h0
    between x0 + 0.1 m and x0 + 0.5 m (measured 1.9 %).  The wetted front (measured 0.640 m from
    x0) lies between the point where Ritter's depth is one particle (0.527 m) and his
    frictionless tip (0.792 m), where the depth goes to zero and no particle can follow."""
    h0, x0, g = 0.1, 0.5, 9.81
    scene = ritter_scene()
    res = run(scene)
    T = float(res.frames["time"][-1])
    rec = res.observations["inundation"]
    ds = res.impulse_dataset()
    x = ds["inundation_x"].values
    c = np.sqrt(g * h0)
    ritter = np.where(x - x0 < 2 * c * T, 4 / (9 * g) * np.clip(c - (x - x0) / (2 * T), 0, None) ** 2, 0.0)
    ritter = np.where(x < x0, np.maximum(ritter, 0), ritter)
    band = (x > x0 + 0.1) & (x < x0 + 0.5)
    err = np.abs(ds["max_depth"].values[band] - ritter[band]).max() / h0
    front = limits(scene, rec)["inundation_limit"] - x0
    print(f"Ritter: depth error {err:.3f} h0, front {front:.3f} m vs {2 * c * T:.3f} m")
    assert err < 0.03
    one_particle = 2 * T * (c - np.sqrt(9 * g * scene.spacing / 4))      # Ritter depth = dx there
    assert one_particle < front < 2 * c * T


def test_compare_runs_an_ensemble_and_reports_its_members(tmp_path, monkeypatch, capsys):
    """``sphjax compare`` with 2 members per variant: the members differ, the report's means and
    p-values are those of the per-member numbers in comparison.nc, and it says cuts/raises."""
    monkeypatch.chdir(tmp_path)
    code = cli_main(["compare", FLUME, "--without", "breakwater", "--members", "2", "--no-progress",
                     "--out", "cmp", "--set", "solver.t_end=0.6", "--set", "solver.frame_interval=0.2"])
    assert code == 0
    ds = xr.open_dataset(tmp_path / "cmp" / "comparison.nc")
    per = ds["beach__dynamic_impulse"].values                   # (variant, member)
    assert per.shape == (2, 2) and np.all(np.isfinite(per))
    assert per[0, 0] != per[0, 1] and per[1, 0] != per[1, 1]     # the jitter makes members differ
    k = list(ds["measure"].values).index("beach__dynamic_impulse")
    np.testing.assert_allclose(ds["report_mean_a"].values[k], per[0].mean(), rtol=1e-6)
    np.testing.assert_allclose(ds["report_mean_b"].values[k], per[1].mean(), rtol=1e-6)
    from scipy.stats import ttest_ind
    np.testing.assert_allclose(ds["report_p"].values[k], ttest_ind(per[0], per[1], equal_var=False).pvalue,
                               rtol=1e-6)
    text = (tmp_path / "cmp" / "comparison.txt").read_text()
    assert "members each" in text and ("cuts" in text or "raises" in text)
    assert "removes -" not in text
    assert (tmp_path / "cmp" / "comparison.png").is_file()
    for label in ("with_breakwater", "without_breakwater"):
        assert (tmp_path / "cmp" / label / "member_1" / "impulse.nc").is_file()
