"""The package is the library: built as a wheel and installed apart from this checkout, the
commands run from an empty folder with the scenes and studies it ships (package data), by
name, reading nothing of the repository (configs/, tests/data/, experiments/)."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("wheel")]


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(environment, empty working folder): sphjax from a wheel of this checkout, installed
    into its own folder (the dependencies are this environment's)."""
    base = tmp_path_factory.mktemp("wheel")
    dist, site, work = base / "dist", base / "site", base / "work"
    work.mkdir()
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation",
                    "--wheel-dir", str(dist), str(ROOT)], check=True, cwd=base)
    wheels = list(dist.glob("sphjax-*.whl"))
    assert len(wheels) == 1
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", str(site),
                    str(wheels[0])], check=True, cwd=base)
    env = {**os.environ, "PYTHONPATH": str(site), "SPHJAX_COMPILATION_CACHE": "0"}
    return env, work


def _sphjax(installed, *args, timeout=900):
    env, work = installed
    return subprocess.run([sys.executable, "-c", "import sys; from sphjax.cli import main; sys.exit(main())", *args],
                          env=env, cwd=work, capture_output=True, text=True, timeout=timeout)


def test_the_installed_package_is_the_wheel_and_ships_its_scenes(installed):
    env, work = installed
    out = subprocess.run([sys.executable, "-c", "import sphjax, sphjax.data as d; print(sphjax.__file__); "
                          "print(len(d.bundled_configs()))"], env=env, cwd=work, capture_output=True, text=True,
                         check=True).stdout.split()
    assert out[0].startswith(env["PYTHONPATH"]), out[0]          # not this checkout
    assert int(out[1]) >= 15
    listing = _sphjax(installed, "list")
    assert listing.returncode == 0 and "dam_break_2d" in listing.stdout and "breakwater_design_2d" in listing.stdout


def test_run_bundled_scenes_by_name_from_an_empty_folder(installed):
    _, work = installed
    # the main job's scene: its mesh coast is package data (built, not run: the compare below runs)
    env, _ = installed
    built = subprocess.run([sys.executable, "-c", "from sphjax.config import load_config; "
                            "from sphjax.scene import build_scene; "
                            "s = build_scene(load_config('tsunami_coast_3d', ['particles.spacing=0.05'])); "
                            "print(s.n_particles, s.config.coast.mesh)"],
                           env=env, cwd=work, capture_output=True, text=True, timeout=300)
    assert built.returncode == 0, built.stderr
    n, mesh = built.stdout.split()
    assert int(n) > 100 and mesh.startswith(env["PYTHONPATH"]) and mesh.endswith("bay_coast.stl")
    # the main job's command, with and without a breakwater, on the 2D flume (coarse, short),
    # into its default folder under runs/ (each variant's run folder in it)
    r = _sphjax(installed, "compare", "breakwater_flume_2d", "--without", "breakwater", "--no-progress",
                "--members", "1", "--set", "particles.spacing=0.04", "--set", "solver.t_end=0.1",
                "--set", "impulse.still_water=false")            # no still-water runs: two compiles fewer
    assert r.returncode == 0, r.stderr
    out = work / "runs" / "compare_breakwater_flume_2d"
    assert (out / "comparison.txt").is_file() and (out / "with_breakwater" / "result.nc").is_file()


def test_optimize_and_bench_from_an_empty_folder(installed):
    _, work = installed
    r = _sphjax(installed, "optimize", "breakwater_design_2d", "--iterations", "1", "--no-progress",
                "--out", "runs/study", "--set", "smoothing.members=1",
                "--set", 'set=["solver.t_end=0.05", "solver.frame_interval=0.025", "particles.spacing=0.02"]')
    assert r.returncode == 0, r.stderr
    assert (work / "runs" / "study" / "design.nc").is_file() and (work / "runs" / "study" / "best_design.yaml").is_file()
    r = _sphjax(installed, "bench", "--cases", "2d:2000", "--steps", "20", "--repeats", "1")
    assert r.returncode == 0, r.stderr
    assert "M particle-steps/s" in r.stdout
