"""Independent rollouts spread over devices against the same rollouts vmapped on one device.

The design study's loss (``breakwater_design_2d``'s smoothed shore impulse, its ensemble
members jittered) is evaluated three ways, each in its own process, interleaved over the
repeats so that the machine's drift hits them alike:

- ``one``: a plain process (one CPU device), the members vmapped: what sphjax did before;
- ``vmap``: the process split into N devices (``--xla_force_host_platform_device_count``),
  the members still vmapped on device 0 (what the split costs by itself);
- ``spread``: the same split process, the members on the ``members`` mesh axis, one
  share per device (``sphjax.parallel``).

It prints the median seconds per evaluation (after the compile), the ratios, and whether
the losses are bitwise equal.  Usage:

    python experiments/parallel/members.py [--members 2] [--devices 2] [--t-end 0.4] [--repeats 5]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def worker(mode: str, members: int, devices: int, t_end: float, repeats: int, seed: int) -> dict:
    import jax
    import numpy as np

    import sphjax
    from sphjax import design
    from sphjax.parallel import members_mesh

    # the design study's scene (breakwater_design_2d names it, with no overrides), to t_end
    scene = sphjax.build_scene(sphjax.load_config("breakwater_flume_2d", [f"solver.t_end={t_end}"]))
    mesh = members_mesh(devices) if mode == "spread" else None
    f = design.loss_fn(scene, "protected", structure="breakwater", members=members, sigma=0.05, seed=seed,
                       mesh=mesh)
    params = scene.initial_params()
    fn = sphjax.jit(f)
    t0 = time.perf_counter()
    first = float(fn(params))
    compile_s = time.perf_counter() - t0
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        value = jax.block_until_ready(fn(params))
        times.append(time.perf_counter() - t0)
    assert float(value) == first
    return {"mode": mode, "devices": len(jax.devices()), "particles": int(scene.n_particles),
            "steps": int(scene.n_frames * scene.steps_per_frame), "first_call_s": compile_s,
            "times_s": times, "loss": first, "loss_hex": float(np.float64(first)).hex()}


def run_mode(mode, args) -> dict:
    env = dict(os.environ)
    flags = env.get("XLA_FLAGS", "")
    if mode != "one":
        env["XLA_FLAGS"] = f"{flags} --xla_force_host_platform_device_count={args.devices}".strip()
    cmd = [sys.executable, __file__, "--worker", mode, "--members", str(args.members), "--devices",
           str(args.devices), "--t-end", str(args.t_end), "--repeats", "1", "--seed", str(args.seed)]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--members", type=int, default=2)
    ap.add_argument("--devices", type=int, default=2)
    ap.add_argument("--t-end", type=float, default=0.4, help="rollout end time, s (the study's is 3.2)")
    ap.add_argument("--repeats", type=int, default=5, help="processes per mode, interleaved")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        print(json.dumps(worker(args.worker, args.members, args.devices, args.t_end, args.repeats, args.seed)))
        return 0
    modes = ("one", "vmap", "spread")
    rows = {m: [] for m in modes}
    for r in range(args.repeats):
        for m in modes:
            rows[m].append(run_mode(m, args))
            print(f"repeat {r}: {m:6s} {rows[m][-1]['times_s'][0]:.2f} s", flush=True)
    med = {m: statistics.median(x["times_s"][0] for x in rows[m]) for m in modes}
    first = rows["one"][0]
    print(f"\n{first['particles']} particles, {first['steps']} steps, {args.members} members, "
          f"{args.devices} devices ({platform.processor() or platform.machine()}, {os.cpu_count()} cores)")
    for m in modes:
        print(f"  {m:6s} median {med[m]:.2f} s per evaluation (first call {statistics.median(x['first_call_s'] for x in rows[m]):.1f} s)")
    print(f"  spread / one: {med['one'] / med['spread']:.2f}x faster; spread / vmap: {med['vmap'] / med['spread']:.2f}x")
    hexes = {m: {x["loss_hex"] for x in rows[m]} for m in modes}
    same = len(set().union(*hexes.values())) == 1
    print(f"  losses bitwise equal across the modes: {same} ({ {m: sorted(h) for m, h in hexes.items()} })")
    out = HERE / "out"
    out.mkdir(exist_ok=True)
    (out / f"members_{args.members}x{args.devices}.json").write_text(json.dumps(
        {"args": vars(args), "date": time.strftime("%Y-%m-%d"), "median_s": med, "rows": rows,
         "bitwise_equal": same}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
