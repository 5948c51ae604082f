"""Independent rollouts on a ``members`` mesh axis (sphjax.parallel): the same values as on
one device, in a process split into 4 virtual CPU devices and across two processes, and the
config, flags and launch variables that ask for it."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import sphjax
from sphjax import design

HERE = Path(__file__).resolve().parent


def test_map_members_over_four_devices_is_the_vmap_bit_for_bit():
    """A pure function with reductions over 6 entries on 4 devices (padded to 8) is bitwise
    the vmapped one, and so is the reverse-mode gradient of the mean (a pathwise study's
    members).  The rollouts of a study are checked across two processes below."""
    env = dict(os.environ, XLA_FLAGS=(os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=4"))
    proc = subprocess.run([sys.executable, str(HERE / "parallel_cases.py")], env=env, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["devices"] == 4
    assert out["pure_bitwise"] and out["pure_shape"] == [6] and out["pure_grad_bitwise"]


def test_parallel_section_asks_for_no_more_devices_than_there_are(tmp_path):
    """parallel.devices beyond what JAX sees is refused when the study loads, naming the key
    and the count; without the section nothing changes (members_axis none, no mesh)."""
    import jax
    conf = design.load_study("breakwater_design_2d", max_nodes=None).config
    assert conf.parallel.members_axis == "none" and design.members_mesh_of(conf) is None
    n = len(jax.devices())
    with pytest.raises(sphjax.config.ConfigError, match=rf"parallel.devices = {n + 1}: .* {n} device"):
        design.load_study("breakwater_design_2d", ["parallel.members_axis=devices", f"parallel.devices={n + 1}"],
                          max_nodes=None)
    mesh = design.members_mesh_of(design.load_study("breakwater_design_2d", ["parallel.members_axis=devices"],
                                                    max_nodes=None).config)
    assert mesh.axis_names == ("members",) and mesh.size == n


def _free_port() -> int:
    import socket
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_two_processes_run_one_study_and_the_first_writes_it(tmp_path):
    """``sphjax optimize --distributed`` on two local processes of 2 virtual CPU devices each
    (jax.distributed, gloo): the study's 4 ensemble members, one per device of both (its 3
    central-difference points vmapped around them), one iteration, give the one-device
    study's loss and gradient to float32 rounding, not bitwise: XLA compiles one member's
    program differently from the 4-member vmap, and the free-surface flow carries the
    last-bit differences on (measured 2026-12-24: 2.8e-7 relative on the impulse, 1.8e-5 on
    the gradient; spreading the 3 points instead, with 2 members: 1.1e-6 and 1.4e-4).  Only
    process 0 writes, and process 1 prints nothing of its own."""
    import yaml
    import xarray as xr
    from test_design import wave_dict
    (tmp_path / "scene.yaml").write_text(yaml.safe_dump(wave_dict(t_end=0.03, dtype="float32", spacing=0.02)))
    (tmp_path / "design.yaml").write_text(yaml.safe_dump({
        "scene": "scene.yaml", "structure": "breakwater", "iterations": 1,
        "variables": {"crest_height": {"lower": 0.02, "upper": 0.08}},
        "smoothing": {"members": 4, "sigma": 0.05, "gradient": "finite_difference"},
        "optimizer": {"name": "adam", "learning_rate": 0.005}}))
    env = dict(os.environ, XLA_FLAGS=(os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=2"),
               JAX_COORDINATOR_ADDRESS=f"localhost:{_free_port()}", JAX_NUM_PROCESSES="2")
    cmd = [sys.executable, "-m", "sphjax.cli", "optimize", "design.yaml", "--distributed", "--out", "out",
           "--no-progress"]
    procs = [subprocess.Popen(cmd, cwd=tmp_path, env=dict(env, JAX_PROCESS_ID=str(k)), stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for k in (1, 0)]
    outs = [p.communicate(timeout=900) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outs[1][1][-3000:] + outs[0][1][-3000:]
    first = outs[1][0]
    assert "distributed: 2 processes, 4 devices in all" in first and "4 ensemble member(s) of each rollout spread over 4" in first
    # process 1: nothing but gloo's connection lines ("[Gloo] Rank 2 is connected to 3 peer
    # ranks. Expected number of connected peer ranks is : 3"), which its threads may interleave
    own = [line for line in outs[0][0].splitlines()
           if line.strip() and "[Gloo]" not in line and "peer ranks" not in line]
    assert own == []
    assert sorted(p.name for p in (tmp_path / "out").iterdir() if not p.name.startswith(".")) == [
        "best_design.yaml", "design.nc", "impulse_comparison.png", "state.npz", "summary.json"]

    study = design.load_study(tmp_path / "design.yaml")
    design.run_study(study, tmp_path / "one", progress=False, log=lambda *a: None)
    with xr.open_dataset(tmp_path / "out" / "design.nc") as a, xr.open_dataset(tmp_path / "one" / "design.nc") as b:
        i_a, i_b = float(a["impulse"][0]), float(b["impulse"][0])
        g_a, g_b = float(a["grad_crest_height"].values.ravel()[0]), float(b["grad_crest_height"].values.ravel()[0])
    print(f"two processes against one: impulse {abs(i_a / i_b - 1):.2g}, gradient {abs(g_a / g_b - 1):.2g} relative")
    assert i_a == pytest.approx(i_b, rel=2e-6)
    assert g_a == pytest.approx(g_b, rel=5e-4)


@pytest.mark.parametrize("env, names", [
    ({"JAX_COORDINATOR_ADDRESS": "localhost:1234"}, "JAX_NUM_PROCESSES, JAX_PROCESS_ID not set"),
    ({"JAX_COORDINATOR_ADDRESS": "localhost:1234", "JAX_NUM_PROCESSES": "two", "JAX_PROCESS_ID": "0"},
     "JAX_NUM_PROCESSES='two' is not a whole number"),
    ({"JAX_COORDINATOR_ADDRESS": "localhost:1234", "JAX_NUM_PROCESSES": "2", "JAX_PROCESS_ID": "2"},
     "JAX_PROCESS_ID=2 must lie in 0..JAX_NUM_PROCESSES-1 = 1"),
    ({"JAX_COORDINATOR_ADDRESS": "localhost", "JAX_NUM_PROCESSES": "2", "JAX_PROCESS_ID": "0"}, "is not host:port"),
])
def test_a_bad_launch_is_refused_naming_the_variable(tmp_path, monkeypatch, capsys, env, names):
    """--distributed with a launch variable missing or malformed: exit code 2, one line naming
    it, nothing written (checked before JAX joins anything)."""
    from sphjax.cli import main as cli_main
    for k in ("JAX_COORDINATOR_ADDRESS", "JAX_NUM_PROCESSES", "JAX_PROCESS_ID"):
        monkeypatch.delenv(k, raising=False)
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    monkeypatch.chdir(tmp_path)
    assert cli_main(["optimize", "breakwater_design_2d", "--distributed", "--out", "study"]) == 2
    err = capsys.readouterr().err
    assert names in err and err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []
