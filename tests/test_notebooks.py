"""The notebooks run: each one's code cells are executed in order in one namespace (as a
kernel would), in a temporary folder, with the Agg backend and its ``parameters`` cell
replaced by a tiny resolution; then the result is checked for physics, not just for running."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"


def code_cells(path: Path) -> list[tuple[list, str]]:
    """(tags, source) of every code cell of an nbformat-4 notebook."""
    nb = json.loads(path.read_text())
    assert nb["nbformat"] == 4
    out = []
    for cell in nb["cells"]:
        assert cell["cell_type"] in ("markdown", "code", "raw")
        if cell["cell_type"] == "code":
            src = cell["source"] if isinstance(cell["source"], str) else "".join(cell["source"])
            out.append((cell.get("metadata", {}).get("tags", []), src))
    return out


def run_notebook(path: Path, parameters: str) -> dict:
    """Execute the notebook's code cells; the ``parameters`` cell is replaced by ``parameters``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cells = code_cells(path)
    assert sum("parameters" in tags for tags, _ in cells) == 1, "one cell must be tagged 'parameters'"
    namespace = {"__name__": "__main__"}
    try:
        for k, (tags, src) in enumerate(cells):
            code = parameters if "parameters" in tags else src
            exec(compile(code, f"{path.name}[code cell {k}]", "exec"), namespace)
    finally:
        plt.close("all")
    return namespace


def test_every_notebook_is_valid_nbformat_4():
    books = sorted(NOTEBOOKS.glob("*.ipynb"))
    assert books
    for path in books:
        nb = json.loads(path.read_text())
        assert nb["nbformat"] == 4 and nb["nbformat_minor"] >= 4
        ids = [c["id"] for c in nb["cells"]]
        assert len(set(ids)) == len(ids)
        for tags, src in code_cells(path):
            compile(src, path.name, "exec")            # valid Python


@pytest.mark.slow
def test_tsunami_on_a_coast_notebook(tmp_path, monkeypatch):
    """The 2D beach at d/dx = 5 to t = 2.6 s (the wave has reached the shoreline at ~2.2 s)."""
    monkeypatch.chdir(tmp_path)
    ns = run_notebook(NOTEBOOKS / "01_tsunami_on_a_coast.ipynb", f"""
from pathlib import Path
SCENE_FILE = "tsunami_beach_2d.yaml"
SPACING = 0.02
T_END = 2.6
OUT = Path("run")
CONFIG = Path({str(ROOT / "configs" / "tsunami_beach_2d.yaml")!r})
""")
    out = tmp_path / "run"
    assert (out / "result.nc").is_file() and (out / "impulse.nc").is_file()
    heatmap = ns["HEATMAP"]
    assert heatmap.is_file() and heatmap.stat().st_size > 10_000
    assert ns["result"].error is None
    import xarray as xr
    with xr.open_dataset(out / "impulse.nc") as imp:
        normal = imp["coast_normal_impulse"].values
        assert imp.attrs["shore"] == "coast"
    # physics: the water pushes on the shore (a wall never pulls, pressure is clamped >= 0),
    # and the wave ran up: there is impulse on the beach above the still-water line, where
    # water at rest never is
    assert ns["total_shore_impulse"] > 0
    np.testing.assert_allclose(normal.sum(), ns["total_shore_impulse"], rtol=1e-5)
    assert normal.min() >= -1e-3 * normal.max()
    assert ns["dry_beach_impulse"] > 0
    print(f"total shore impulse {ns['total_shore_impulse']:.4g} N s/m, on the dry beach "
          f"{ns['dry_beach_impulse']:.4g} N s/m")


@pytest.mark.slow
def test_breakwater_design_notebook(tmp_path, monkeypatch):
    """One iteration of the run-up design study with one ensemble member (plain rollouts,
    so the study's loss and the notebook's impulse map come from the same rollout): the
    notebook end to end (an optimiser's steps are tests/test_design.py's; a second
    iteration here took another 9 rollouts of the full horizon)."""
    monkeypatch.chdir(tmp_path)
    ns = run_notebook(NOTEBOOKS / "02_breakwater_design.ipynb", f"""
from pathlib import Path
DESIGN = Path({str(ROOT / "configs" / "breakwater_design_runup_2d.yaml")!r})
ITERATIONS = 1
OVERRIDES = ["smoothing.members=1"]
OUT = Path("design")
""")
    ds = ns["ds"]
    budget = ns["conf"].constraints.budget
    assert ds.sizes["iteration"] == 1 and (tmp_path / "design" / "best_design.yaml").is_file()
    # every design holds the material budget, and the start is on it (equal budget)
    assert float(ds.material.max()) <= budget * (1 + 1e-5)
    assert float(ds.material[0]) == pytest.approx(budget, rel=1e-3)
    # physics: a taller crest shields the beach (the slope of the loss in crest height is
    # negative: -5 to -12 in every iteration of the 16-iteration experiment)
    assert np.all(ds.grad_crest_height.values < 0)
    # the run-up reaches the dry beach, and the impulse map sums to the loss of the study
    protected = ns["protected"]
    assert protected["start"] > 1.0
    assert protected["start"] == pytest.approx(float(ds.impulse[0]), rel=1e-3)
    assert ns["summary"]["best_impulse"] <= float(ds.impulse[0])


@pytest.mark.slow
def test_real_coast_notebook(tmp_path, monkeypatch):
    """The GEBCO-style window at 1:1000 and dx = 5 mm (d/dx = 5) to t = 3.5 s: the wave reaches
    the land, and the prototype quantities are the model's scaled by Froude's laws."""
    monkeypatch.chdir(tmp_path)
    ns = run_notebook(NOTEBOOKS / "03_real_coast.ipynb", """
from pathlib import Path
SPACING = 0.005
T_END = 3.5
SCALE = 0.001
WAVE_HEIGHT = 12.0
RASTER = Path("gebco_like.nc")
OUT = Path("run")
""")
    imp = ns["imp"]
    assert ns["run_up"] > 0 and np.isfinite(ns["limit"])               # the run-up wetted the land
    onshore = float(imp["onshore_impulse"].sel(part="coast"))
    assert onshore > 0
    np.testing.assert_allclose(float(imp["prototype_onshore_impulse"].sel(part="coast")),
                               onshore / 0.001 ** 2.5 * 1e-3, rtol=1e-6)   # N s/m -> kN s/m at s^(5/2)
    np.testing.assert_allclose(ns["run_up"], float(imp["run_up"]) / 0.001, rtol=1e-6)
    assert ns["INUNDATION"].is_file() and ns["IMPACT"].is_file()
