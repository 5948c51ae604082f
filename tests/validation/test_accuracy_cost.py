"""Reduced accuracy-cost sweep (issue 5): the Taylor-Green vortex (Re = 100, t in [0, 1] s) at
L/dx = 16 and 32 with two settings (the baseline scheme and dt factor 0.4), run through the
same code as ``sphjax study accuracy-cost``; the error of the fitted decay rate must fall as
the resolution rises.  Plus the host-side pieces: the sweep plan, the Pareto front and the
observed order on synthetic numbers.

Measured (2026-12-23, 2-core AMD EPYC CPU, jax 0.10.2; pytest -s prints them): |b / b_exact - 1|
= 0.03058 (L/dx = 16) -> 0.02384 (32) for the baseline, 0.02211 -> 0.01916 for dt factor 0.4
(2026-12-12: 0.0306 -> 0.0238, 0.0221 -> 0.0192).  Each is held to 25 % of itself, so the decay
rate's error may grow to 1.25x the measured one.
"""
from __future__ import annotations

import numpy as np
import pytest

from experiments.accuracy_cost import sweep as ac

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group(__name__)]


@pytest.fixture(scope="module")
def reduced_sweep():
    specs = [ac.RunSpec("taylor_green", s, r, ladder=True) for s in ("baseline", "dt_factor=0.4") for r in (16, 32)]
    rows = ac.sweep(specs, repeats=1, time_budget_s=0.0, log=lambda *a, **k: None)
    return {(r["setting"], r["resolution"]): r for r in rows}


@pytest.mark.parametrize("setting, coarse, fine", [("baseline", 0.03058, 0.02384), ("dt_factor=0.4", 0.02211, 0.01916)])
def test_error_falls_with_resolution(reduced_sweep, setting, coarse, fine):
    lo, hi = reduced_sweep[(setting, 16)], reduced_sweep[(setting, 32)]
    print(f"\naccuracy-cost {setting}: error {lo['error']:.5f} (L/dx 16) -> {hi['error']:.5f} (32)")
    assert lo["message"] == "" and hi["message"] == ""
    assert lo["error"] == pytest.approx(coarse, rel=0.25)
    assert hi["error"] == pytest.approx(fine, rel=0.25)
    assert hi["error"] < 0.95 * lo["error"], f"{setting}: error {lo['error']:.4f} (16) -> {hi['error']:.4f} (32)"
    # what the sweep records besides the error
    assert hi["particles"] == 32 * 32 and hi["steps"] > lo["steps"]
    assert hi["wall_s"] > 0 and hi["compile_s"] > 0 and hi["peak_bytes"] > hi["output_bytes"] > 0


def test_dataset_and_observed_order(reduced_sweep):
    ds = ac.to_dataset([r for (s, _), r in sorted(reduced_sweep.items()) if s == "baseline"])
    order, res, err = ac.convergence_orders(ds)["taylor_green"]
    assert res == [16, 32]
    assert order == pytest.approx(np.log2(err[0] / err[1]))
    assert 0.1 < order < 1.5
    assert "metric_taylor_green" in ds.attrs and ds["wall_s"].attrs["units"] == "s"


def test_observed_order_of_a_known_power_law():
    rows = [{"case": "hydrostatic", "setting": "baseline", "resolution": r, "ladder": True, "error": 3.0 / r**2,
             "dtype": "float32", "message": ""} for r in (10, 20, 40)]
    order, _, _ = ac.convergence_orders(ac.to_dataset(rows))["hydrostatic"]
    assert order == pytest.approx(2.0, abs=1e-9)


def test_summary_table_of_a_four_rung_ladder():
    """A ladder of four (a/dx 10 to 80) gets rows coarse ... finest in order (it used to crash
    the report at the end of the full sweep), and a case without the fourth rung says n/a."""
    rows = [{"case": "dam_break", "setting": "baseline", "resolution": r, "ladder": True, "error": 1.0 / r,
             "wall_s": 0.01 * r, "cpu_s": 0.02 * r, "dtype": "float32", "message": ""} for r in (10, 20, 40, 80)]
    rows += [{"case": "hydrostatic", "setting": "baseline", "resolution": r, "ladder": True, "error": 0.01,
              "wall_s": 0.01 * r, "cpu_s": 0.02 * r, "dtype": "float32", "message": ""} for r in (10, 20, 40)]
    table = ac.summary_markdown(ac.to_dataset(rows)).splitlines()
    labels = [line.split(" | ")[0].lstrip("| ") for line in table[2:]]
    assert labels == [f"baseline, {r} resolution" for r in ("coarse", "middle", "fine", "finest")]
    assert table[-1].startswith("| baseline, finest resolution | **80: 0.0125 / 0.8 s (1.6)** |")  # least error: on the front
    assert table[-1].rstrip(" |").endswith("n/a")


def test_a_two_rung_fine_shares_the_three_rung_fine_row():
    """Rungs are matched by name, so a two-rung ladder's fine run sits on the fine row of a
    three-rung ladder (and the names of every ladder length sort in ladder order)."""
    for names in ac.LADDER_NAMES.values():
        assert sorted(names, key=ac.RANK_NAMES.index) == list(names)
    rows = [{"case": "dam_break", "setting": "baseline", "resolution": r, "ladder": True, "error": 1.0 / r,
             "wall_s": 0.01 * r, "cpu_s": 0.02 * r, "dtype": "float32", "message": ""} for r in (10, 20, 40)]
    rows += [{"case": "hydrostatic", "setting": "baseline", "resolution": r, "ladder": True, "error": 0.01,
              "wall_s": 0.01 * r, "cpu_s": 0.02 * r, "dtype": "float32", "message": ""} for r in (10, 40)]
    table = ac.summary_markdown(ac.to_dataset(rows)).splitlines()
    assert [line.split(" | ")[0].lstrip("| ") for line in table[2:]] == [
        f"baseline, {r} resolution" for r in ("coarse", "middle", "fine")]
    assert table[3].rstrip(" |").endswith("n/a")                  # no middle rung for the tank
    assert "40: 0.01 / 0.4 s (0.8)" in table[4]


def test_pareto_front():
    wall = [1.0, 2.0, 3.0, 0.5, np.nan]
    err = [0.1, 0.05, 0.2, 0.3, 0.01]
    assert ac.pareto_mask(wall, err).tolist() == [True, True, False, True, False]


def test_plan_varies_one_choice_at_a_time():
    specs = ac.plan(["hydrostatic", "taylor_green"], ["baseline", "summation", "float64"])
    base = {c.name: c.baseline_resolution for c in ac.CASES.values()}
    for s in specs:
        assert s.setting == "baseline" or s.resolution == base[s.case]
    ladders = sorted(s.resolution for s in specs if s.case == "hydrostatic" and s.ladder)
    assert ladders == list(ac.CASES["hydrostatic"].ladder)
    assert [s.setting for s in specs][-2:] == ["float64", "float64"]      # x64 runs last
    assert ac.scene_for(ac.RunSpec("taylor_green", "laminar", 16)) is None  # its viscosity is the physics


def test_a_rung_that_overflows_is_rerun_and_says_so(monkeypatch):
    """timed_run re-allocates an overflowing neighbour buffer and runs the rung again from
    t = 0: the row records the re-allocation and the time lost, and the frames equal those
    of a run that never overflowed."""
    import sphjax
    from sphjax.simulate import Simulation

    from conftest import dam_break_dict
    scene = sphjax.build_scene(sphjax.parse_config(dam_break_dict(spacing=0.008, t_end=0.04)))
    plain, stats = ac.timed_run(scene, repeats=1, time_budget_s=0.0)
    assert stats["reallocations"] == 0 and stats["overflow_s"] == 0.0
    init = Simulation.init
    monkeypatch.setattr(Simulation, "init", lambda self, params=None, capacity_factor=None:
                        init(self, params, capacity_factor=0.3))          # far too small a buffer
    frames, stats = ac.timed_run(scene, repeats=1, time_budget_s=0.0)
    assert stats["error"] is None
    assert stats["reallocations"] >= 1 and stats["overflow_s"] > 0.0
    np.testing.assert_allclose(frames["position"], plain["position"], atol=1e-6)
