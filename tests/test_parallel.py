"""Independent rollouts on a ``members`` mesh axis (sphjax.parallel): the same values as on
one device, in a process split into 4 virtual CPU devices, and the config and flag that ask
for it."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import sphjax
from sphjax import design

HERE = Path(__file__).resolve().parent


@pytest.mark.slow
def test_members_spread_over_four_devices_give_the_one_device_values():
    """A pure function over 6 entries is bitwise the vmapped one, and so is the reverse-mode
    gradient of their mean (a pathwise study's members); central differences
    (3 points) of the design loss of 4 jittered members (one member per device) and of a
    plain rollout (the 3 points over the devices, padded to 4) agree with one device to
    float32 rounding, not bitwise: XLA
    compiles one member's program differently from the 4-member vmap, and the free-surface
    flow carries the last-bit differences on (measured 2026-12-24: 3e-7 and 9e-7 relative on
    the two losses, 9e-5 and 1.8e-4 on their differences; 2e-6 on the 368-step
    flume, experiments/parallel/README.md)."""
    env = dict(os.environ, XLA_FLAGS=(os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=4"))
    proc = subprocess.run([sys.executable, str(HERE / "parallel_cases.py")], env=env, capture_output=True,
                          text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["devices"] == 4
    assert out["pure_bitwise"] and out["pure_shape"] == [6] and out["pure_grad_bitwise"]
    for case in ("members", "points"):
        (v1, g1, st1), (v4, g4, st4) = out[case]
        assert st1 == st4 == [0, 0, 0], case
        assert v4 == pytest.approx(v1, rel=3e-6), case
        assert g4 == pytest.approx(g1, rel=1e-3), case     # a difference of two rollouts 0.01 m apart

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
