"""Nothing lost: a run streams its frames and checkpoints as it goes, so a run killed with
``kill -9`` (or interrupted with Ctrl-C / SIGTERM) and resumed with ``--resume`` ends with the
same final frame, bitwise, as the run that was never stopped.  Real subprocesses, real signals."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

from conftest import dam_break_dict

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("resume")]

FIELDS = ("position", "velocity", "density", "pressure")


def _scene_file(tmp_path) -> Path:
    """A 2D dam break of ~400 particles that reaches the shore, with the shore-impulse record:
    20 frames of ~50 steps, a checkpoint at every frame (one frame per compiled chunk)."""
    raw = dam_break_dict(spacing=0.004, t_end=0.2, frame=0.01,
                         effects=["gravity", "pressure", "viscosity.artificial", "density_diffusion.molteni",
                                  "walls", "impulse"], impulse={"shore": "domain.upper.0"})
    raw["name"] = "resume_check"
    raw["solver"]["chunk_frames"] = 1
    path = tmp_path / "scene.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def _command(*args):
    return [sys.executable, "-c", "import sys; from sphjax.cli import main; sys.exit(main())", *args]


def _done(folder: Path) -> int:
    try:
        with np.load(folder / "checkpoint.npz") as z:
            return int(z["done"])
    except (OSError, ValueError, KeyError, EOFError):
        return -1


def _interrupted_run(scene: Path, out: Path, sig, after_frames: int):
    """Start a run, send ``sig`` once it has checkpointed ``after_frames`` frames; (returncode, stderr)."""
    # as a run started in a terminal: a shell without job control starts background commands
    # (a CI script's `... &`) with SIGINT ignored, which their children inherit, and Python then
    # never raises KeyboardInterrupt (a clean-clone run started that way failed the SIGINT case);
    # so the run's Python puts Ctrl-C's handler back first (a preexec_fn would fork the
    # multithreaded test process, which JAX warns may deadlock)
    cmd = _command("run", str(scene), "--out", str(out), "--no-progress")
    cmd[2] = "import signal; signal.signal(signal.SIGINT, signal.default_int_handler); " + cmd[2]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 600
    while _done(out) < after_frames:
        assert proc.poll() is None, proc.communicate()
        assert time.time() < deadline
        time.sleep(0.02)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=600)
    return proc.returncode, err


def _final(out: Path):
    with xr.open_dataset(out / "result.nc") as ds:
        frame = {k: ds[k].isel(time=-1).values for k in FIELDS}
        times = ds["time"].values
    with xr.open_dataset(out / "impulse.nc") as imp:
        record = {k: imp[k].values for k in ("total_impulse", "peak_force", "contact_impulse")}
    return frame, times, record


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    base = tmp_path_factory.mktemp("resume")
    scene = _scene_file(base)
    out = base / "uninterrupted"
    r = subprocess.run(_command("run", str(scene), "--out", str(out), "--no-progress"), capture_output=True,
                       text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    return scene, _final(out)


def _assert_same(out, reference):
    frame, times, record = _final(out)
    ref_frame, ref_times, ref_record = reference
    np.testing.assert_array_equal(times, ref_times)
    for k in FIELDS:
        np.testing.assert_array_equal(frame[k], ref_frame[k], err_msg=k)          # bitwise
    for k in record:
        np.testing.assert_array_equal(record[k], ref_record[k], err_msg=k)


def test_a_run_killed_with_sigkill_and_resumed_ends_bitwise_as_the_uninterrupted_run(reference, tmp_path):
    scene, ref = reference
    out = tmp_path / "killed"
    code, _ = _interrupted_run(scene, out, signal.SIGKILL, after_frames=8)
    assert code == -signal.SIGKILL
    assert not (out / "result.nc").exists()                 # killed: nothing half-written, only the stream
    assert _done(out) >= 8
    r = subprocess.run(_command("run", str(scene), "--resume", str(out), "--no-progress"), capture_output=True,
                       text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    _assert_same(out, ref)
    assert not (out / "frames").exists() and not list(out.glob(".*.part"))     # cleaned up when finished


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_run_exits_130_keeps_its_frames_and_resumes_bitwise(reference, tmp_path, sig):
    """Ctrl-C or SIGTERM: exit 130, one line naming the folder and --resume, the frames so far readable.
    The resume refuses a different config, then continues to the same last frame, then refuses to
    resume a finished run."""
    scene, ref = reference
    out = tmp_path / "interrupted"
    code, err = _interrupted_run(scene, out, sig, after_frames=5)
    assert code == 130, err
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and "--resume" in lines[0] and str(out) in lines[0], err
    assert "Traceback" not in err
    with xr.open_dataset(out / "result.nc") as ds:          # the frames so far, readable
        kept = ds.sizes["time"]
    assert 6 <= kept < 21
    if sig == signal.SIGTERM:
        r = subprocess.run(_command("run", str(scene), "--resume", str(out), "--set", "solver.dt_factor=0.2"),
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 2 and "solver.dt_factor" in r.stderr and "Traceback" not in r.stderr
    r = subprocess.run(_command("run", str(scene), "--resume", str(out), "--no-progress"), capture_output=True,
                       text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    _assert_same(out, ref)
    if sig == signal.SIGTERM:
        r = subprocess.run(_command("run", str(scene), "--resume", str(out)), capture_output=True, text=True,
                           timeout=300)
        assert r.returncode == 2 and "nothing to resume" in r.stderr


def test_force_replaces_only_what_sphjax_wrote(tmp_path, monkeypatch, capsys):
    """--force never deletes a folder that sphjax did not write, nor the working folder; a sphjax
    run folder is replaced.  (In-process: the refusals come before any JAX work.)"""
    from sphjax.cli import main
    raw = dam_break_dict(spacing=0.008, t_end=0.01, frame=0.005)
    scene = tmp_path / "tiny.yaml"
    scene.write_text(yaml.safe_dump(raw))
    mine = tmp_path / "thesis"
    mine.mkdir()
    (mine / "thesis.tex").write_text("\\documentclass{article}")
    monkeypatch.chdir(tmp_path)
    for out in (mine, Path(".")):
        assert main(["run", str(scene), "--out", str(out), "--force"]) == 2
        err = capsys.readouterr().err
        assert "did not write" in err and "Traceback" not in err
    assert (mine / "thesis.tex").read_text() == "\\documentclass{article}"
    ours = tmp_path / "run"
    for _ in range(2):                                       # a sphjax run folder is replaced with --force
        assert main(["run", str(scene), "--out", str(ours), "--force", "--no-progress"]) == 0
    assert (ours / "result.nc").is_file() and (ours / ".sphjax-run").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run", "thesis", "tiny.yaml"]


@pytest.mark.parametrize("saved_culled", [True, False])
def test_a_checkpoint_restores_a_neighbour_list_whose_wall_index_came_or_went(tmp_path, saved_culled,
                                                                             monkeypatch):
    """A re-allocation can make or drop the list of particles near the walls (``walls.cull``):
    the checkpoint records which, so a resumed run restores the saved list whatever list a
    fresh start would allocate (this small tank is culled at any share of its particles)."""
    import jax.numpy as jnp

    import sphjax
    import sphjax.simulate
    from sphjax.rundir import RunFolder
    monkeypatch.setattr(sphjax.simulate, "CULL_MOST", 1.0)
    raw = dam_break_dict(spacing=0.004, t_end=0.02)
    sim = sphjax.build(sphjax.build_scene(sphjax.parse_config(raw)))
    params, state, nbrs = sim.init()
    culled = sim.allocate(params, state)
    assert culled.wall_index is not None
    plain = culled.replace(wall_index=None, wall_count=None)
    saved, template = (culled, plain) if saved_culled else (plain, culled)
    folder = RunFolder(tmp_path / "run")
    folder.path.mkdir(parents=True)
    folder.checkpoint(3, state, saved, {}, 1.15, force=True)
    done, st, nb, _, capacity = folder.load_checkpoint(state, template, {})
    assert done == 3 and capacity == pytest.approx(1.15)
    if saved_culled:
        assert np.array_equal(np.asarray(nb.wall_index), np.asarray(culled.wall_index))
        assert int(nb.wall_count) == int(culled.wall_count)
    else:
        assert nb.wall_index is None and nb.wall_count is None
    assert np.array_equal(np.asarray(nb.j), np.asarray(saved.j))
    assert np.array_equal(np.asarray(st.position), np.asarray(jnp.asarray(state.position)))
