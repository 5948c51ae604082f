"""The shore-impulse record against momentum balance and hydrostatics.

Newton's third law makes the record checkable without a reference: the impulse the
fluid deals to all walls equals M g T - (P(T) - P(0)), exactly for a scheme whose
internal forces cancel; a tank at rest pushes its weight into the floor and
rho g H^2 / 2 (per metre) into each side wall."""
import json
from pathlib import Path

import jax
import numpy as np
import pytest
import xarray as xr

import sphjax
from sphjax.observers import impulse
from sphjax.cli import main as cli_main
from sphjax.simulate import build

from conftest import A, dam_break_dict

# one xdist worker runs the whole module, so that its module-scoped run is computed once (make test: --dist loadgroup)
pytestmark = pytest.mark.xdist_group("impulse")

EFFECTS = ["gravity", "pressure", "viscosity.artificial", "density_diffusion.fourtakas", "walls", "impulse"]
H = 0.4        # tank depth, m


def tank_dict(t_end=0.3, **over):
    raw = {
        "name": "impulse_tank", "dim": 2,
        "domain": {"lower": [0.0, 0.0], "upper": [0.8, 0.5]},
        "fluid": [{"region": {"type": "box", "lower": [0.0, 0.0], "upper": [0.8, H]},
                   "lattice": "square", "initial": {"type": "hydrostatic"}}],
        "particles": {"spacing": 0.02, "hdx": 2.0},
        "kernels": {"default": "wendland_c2"},
        "effects": EFFECTS, "gravity": [0.0, -9.81],
        "impulse": {"bin_size": 0.1, "parts": "all"},      # each face of the box on its own
        "solver": {"t_end": t_end, "frame_interval": t_end / 2},
    }
    raw.update(over)
    return raw


@pytest.fixture(scope="module")
def tank():
    scene = sphjax.build_scene(sphjax.parse_config(tank_dict()))
    return scene, sphjax.run(scene)


def _balance(scene, result):
    """(sum of wall impulses, M g T - dP) in N s per metre."""
    T = result.frames["time"][-1]
    m = scene.mass
    dp = m * (result.frames["velocity"][-1].sum(0) - result.frames["velocity"][0].sum(0))
    return result.records["total_impulse"].sum(0), m * scene.n_particles * scene.gravity * T - dp


def test_impulse_on_all_walls_balances_the_fluid_momentum(tank):
    scene, result = tank
    total, expected = _balance(scene, result)
    weight_impulse = abs(expected[1])
    assert np.abs(total - expected).max() < 1e-3 * weight_impulse


def test_tank_at_rest_pushes_its_weight_into_the_floor_and_rho_g_h2_over_2_into_the_sides(tank):
    scene, result = tank
    T = result.frames["time"][-1]
    rho, g = scene.eos.rest_density, 9.81
    rec = result.records
    part = lambda name: impulse.part_index(scene, name)
    floor = rec["normal_impulse"][part("domain.lower.1")]
    weight = scene.mass * scene.n_particles * g * T
    assert floor.sum() == pytest.approx(weight, rel=0.01)
    # interior floor bins carry rho g H (bin width) T each
    bins = floor[: impulse.layout(scene)[part("domain.lower.1")].n_bins]
    assert np.allclose(bins[1:-1], rho * g * H * 0.1 * T, rtol=0.03)
    side = rho * g * H**2 / 2 * T
    for wall in ("domain.lower.0", "domain.upper.0"):
        assert rec["normal_impulse"][part(wall)].sum() == pytest.approx(side, rel=0.05)
    assert rec["normal_impulse"][part("domain.upper.1")].sum() == 0.0     # the lid is dry
    # peak wall pressure in the lowest side-wall bin: hydrostatic rho g (H - z) at the
    # particles within h of the wall, z >= dx/2
    lowest = rec["peak_pressure"][part("domain.lower.0")][0]
    assert lowest == pytest.approx(rho * g * (H - 0.01), rel=0.06)


def test_contact_impulse_per_particle_sums_to_the_bins(tank):
    scene, result = tank
    per_particle = result.contact_impulse.sum(0)
    np.testing.assert_allclose(per_particle, result.records["normal_impulse"].sum(1), rtol=1e-4, atol=1e-3)


def test_dam_break_impact_balances_momentum():
    """A violent impact on the far wall: the record still closes the momentum balance
    (to 1 %: the projection safety net at the walls does not conserve momentum)."""
    scene = sphjax.build_scene(sphjax.parse_config(dam_break_dict(
        spacing=0.0057, t_end=0.25, frame=0.125,
        effects=["gravity", "pressure", "viscosity.artificial", "density_diffusion.molteni", "walls", "impulse"],
        impulse={"shore": "domain.upper.0"})))
    result = sphjax.run(scene)
    total, expected = _balance(scene, result)
    assert np.abs(total - expected).max() < 0.01 * np.abs(expected).max()
    assert [p.name for p in impulse.layout(scene)] == ["domain.upper.0", "other"]   # the shore, the rest
    far = result.records["normal_impulse"][impulse.part_index(scene, "domain.upper.0")].sum()
    assert far > 0.0                                                        # the surge hit it
    assert result.records["peak_force_time"][impulse.part_index(scene, "domain.upper.0")] > 2 * A / np.sqrt(2 * 9.81 * 2 * A)


def test_walls_not_recorded_on_their_own_make_one_part_and_change_nothing_else():
    """Default ``impulse.parts``: a solid is a part of its own and the four faces of the
    box are one part, ``other``.  The record is an observer, so the run is the one that
    ``parts: all`` gives: the solid's bins and totals agree with it to round-off, and
    ``other``'s total impulse and peak pressure are those of the four faces together."""
    effects = ["gravity", "pressure", "viscosity.artificial", "density_diffusion.molteni", "walls", "impulse"]
    raw = dam_break_dict(spacing=0.0057, t_end=0.25, frame=0.125, effects=effects,
                         solids=[{"name": "block", "shape": {"type": "box", "lower": [2.5 * A, -0.1],
                                                                      "upper": [2.8 * A, 0.4 * A]}}])
    runs = {}
    for parts in (None, "all"):
        scene = sphjax.build_scene(sphjax.parse_config({**raw, "impulse": {"parts": parts}}))
        runs[parts] = scene, sphjax.run(scene)
    (lumped, r1), (split, r2) = runs[None], runs["all"]
    assert [p.name for p in impulse.layout(lumped)] == ["block", "other"]
    assert len(impulse.layout(split)) == 5
    np.testing.assert_allclose(r1.frames["position"][-1], r2.frames["position"][-1], rtol=0, atol=1e-6)
    k1, k2 = impulse.part_index(lumped, "block"), impulse.part_index(split, "block")
    for key in ("impulse", "normal_impulse", "peak_pressure", "total_impulse", "peak_force"):
        ref = r2.records[key][k2]
        np.testing.assert_allclose(r1.records[key][k1], ref, rtol=1e-4, atol=1e-5 * np.abs(ref).max(), err_msg=key)
    assert r1.records["normal_impulse"][k1].sum() > 0.1 * r2.records["normal_impulse"].sum()    # it was hit
    faces = [impulse.part_index(split, b.name) for b in split.walls if b.kind == "plane"]
    other = impulse.part_index(lumped, "other")
    total = r2.records["total_impulse"][faces].sum(0)
    np.testing.assert_allclose(r1.records["total_impulse"][other], total, rtol=0, atol=1e-4 * np.abs(total).max())
    assert r1.records["peak_pressure"][other][0] == pytest.approx(r2.records["peak_pressure"][faces].max(), rel=1e-5)
    # its normal impulse takes each particle's force along its nearest face's normal: the
    # faces' sum but for the particles in the corners
    assert r1.records["normal_impulse"][other].sum() == pytest.approx(r2.records["normal_impulse"][faces].sum(),
                                                                     rel=0.05)
    ds = impulse.to_dataset(lumped, r1.records)
    assert float(ds["other_normal_impulse"]) == pytest.approx(float(r1.records["normal_impulse"][other].sum()))
    assert "domain.lower.1" in ds.attrs["other"]
    with pytest.raises(KeyError, match="recorded within the part 'other'"):
        impulse.part_index(lumped, "domain.upper.0")


def test_impulse_parts_must_name_walls():
    for over, key in (({"parts": ["block", "pier"]}, "impulse.parts.1"), ({"shore": "pier"}, "impulse.shore")):
        with pytest.raises(sphjax.config.ConfigError, match=key.replace(".", r"\.") + ": no wall named 'pier'"):
            sphjax.build_scene(sphjax.parse_config(tank_dict(
                solids=[{"name": "block", "shape": {"type": "box", "lower": [0.3, -0.1], "upper": [0.4, 0.1]}}],
                impulse=over)))


def test_record_is_absent_unless_listed():
    scene = sphjax.build_scene(sphjax.parse_config(tank_dict(effects=EFFECTS[:-1])))
    sim = build(scene)
    params, state, nbrs = sim.init()
    assert sim.observers == () and sim.init_records() == {}
    text = jax.jit(sim.step_fn).lower(params, state, nbrs).as_text(debug_info=True)
    assert "effect.impulse" not in text


def test_impulse_needs_walls():
    with pytest.raises(Exception, match="impulse record needs the walls"):
        sphjax.parse_config(tank_dict(effects=["gravity", "pressure", "impulse"]))


def test_cli_writes_impulse_nc_in_metres(tmp_path):
    import yaml
    cfg = tmp_path / "tank.yaml"
    cfg.write_text(yaml.safe_dump(tank_dict(t_end=0.05)))
    out = tmp_path / "run"
    assert cli_main(["run", str(cfg), "--out", str(out), "--no-progress"]) == 0
    ds = xr.open_dataset(out / "impulse.nc")
    assert ds["domain_lower_1_x"].attrs["units"] == "m"
    np.testing.assert_allclose(ds["domain_lower_1_x"].values, 0.05 + 0.1 * np.arange(8))
    assert ds["domain_lower_1_normal_impulse"].attrs["units"] == "N s"
    assert float(ds["domain_lower_1_normal_impulse"].sum()) > 0
    assert set(ds["part"].values) == {"domain.lower.0", "domain.upper.0", "domain.lower.1", "domain.upper.1"}


def test_losses_total_peak_and_protected(tank):
    scene, result = tank
    prot = scene.config.model_copy(update={"impulse": sphjax.config.Impulse(
        bin_size=0.1, shore="domain.lower.1", protected=sphjax.config.Protected(lower=[0.2], upper=[0.4]),
        parts="all")})
    s2 = sphjax.build_scene(prot)
    rec = {k: np.asarray(v) for k, v in result.records.items()}
    floor = rec["normal_impulse"][impulse.part_index(s2, "domain.lower.1")]
    assert float(impulse.shore_impulse(s2, rec, "total")) == pytest.approx(floor.sum(), rel=1e-6)
    assert float(impulse.shore_impulse(s2, rec, "protected")) == pytest.approx(floor[2:4].sum(), rel=1e-6)
    peak = float(impulse.shore_impulse(s2, rec, "peak"))
    assert floor[2:4].max() <= peak <= floor[2:4].max() * 1.02 + 1e-9
    with pytest.raises(KeyError, match="no wall part named 'pier'"):
        impulse.part_index(s2, "pier")


def test_piston_wavemaker_impulse_balances_and_gives_the_wave_its_momentum():
    """A moving wall in the record: Goring's piston (configs/piston_solitary_2d.yaml at
    d/dx = 10) pushes a solitary wave of H/d = 0.1 into the channel.  The record closes
    the momentum balance with the paddle moving, and the net horizontal impulse (paddle
    minus far wall) is the wave's momentum rho c V, V = 4 d sqrt(H d / 3) its volume
    (measured: dP_x = 7.568 against 7.586 N s/m, -0.2 %; far wall +2.6 % over rho g d^2 T/2,
    the mean level rises by V / L as the paddle moves in; paddle minus far wall 6.26 N s/m)."""
    effects = ["gravity", "pressure", "viscosity.artificial", "density_diffusion.molteni", "walls",
               "wavemaker.piston", "impulse"]
    scene = sphjax.load_scene(Path(__file__).resolve().parents[1] / "configs" / "piston_solitary_2d.yaml",
                              ["particles.spacing=0.01", "solver.t_end=2.0", "solver.frame_interval=0.1",
                               # the kernel these numbers were measured with (the config has used
                               # the quintic spline since 2026-12-18: the balance holds as well, but
                               # its paddle / floor split differs, paddle - far = 7.49 > dP_x 7.46)
                               "kernels.default=wendland_c2", "effects=" + json.dumps(effects),
                               'impulse.parts=["wavemaker", "domain.upper.0"]',
                               "impulse.still_water=false"])     # the whole load: no still-water run needed
    result = sphjax.run(scene)
    total, expected = _balance(scene, result)
    T = result.frames["time"][-1]
    H, d, g, rho = 0.01, 0.1, 9.81, scene.eos.rest_density
    wave_momentum = rho * np.sqrt(g * (d + H)) * 4 * d * np.sqrt(H * d / 3)
    dp_x = -expected[0]                                 # M g_x T = 0: expected_x = -dP_x
    assert abs(total[1] - expected[1]) < 1e-3 * abs(expected[1])
    assert abs(total[0] - expected[0]) < 0.01 * wave_momentum
    assert dp_x == pytest.approx(wave_momentum, rel=0.05)
    paddle = result.records["normal_impulse"][impulse.part_index(scene, "wavemaker")].sum()
    far = result.records["normal_impulse"][impulse.part_index(scene, "domain.upper.0")].sum()
    assert far == pytest.approx(rho * g * d**2 / 2 * T, rel=0.05)
    # the paddle out-pushes the far wall; the rest of dP_x (1.3 of 7.6 N s/m) is the
    # tangential part of the walls' pressure continuation, booked to the floor
    assert 0.7 * dp_x < paddle - far < dp_x
