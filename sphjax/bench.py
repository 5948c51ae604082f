"""Forward speed benchmark: particle-steps per second of the dam break in 2D and 3D at
chosen sizes, with the compile time reported separately.  ``sphjax bench --help``.

Each case is the dam-break config scaled to a target particle count by its lattice
spacing (everything else as in the file).  One timed call advances one frame of
``--steps`` steps through :meth:`Simulation.frame_fn`, jitted and compiled ahead of
time, so the compile time is measured on its own; the figure reported is the median
over ``--repeats`` calls, each continuing from the state the previous one reached.

By default the column starts with a uniform horizontal velocity equal to the scene's
design maximum speed ``sqrt(2 g H)`` (``--initial-speed``), so that particles move as
far per step as in the developed flow and the Verlet list is rebuilt as often
(``rebuild every`` in the table); a column released from rest barely moves during a
short benchmark and would flatter the figure.  ``--initial-speed 0`` gives that case.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import sys
from pathlib import Path

import jax

from sphjax.argtypes import positive_int
from sphjax.errors import ConfigError

DEFAULT_CASES = "2d:5000,2d:20000,2d:80000,3d:50000"
QUICK_CASES = "2d:5000,2d:20000"


def base_config(dim: int) -> dict:
    """Raw config dict of the bundled 2D or 3D dam break (``dam_break_2d``, ``dam_break_3d``)."""
    from sphjax.config import load_config
    return load_config(f"dam_break_{dim}d").model_dump()


def scaled_scene(dim: int, n_target: int, dtype: str = "float32", initial_speed: float | None = None,
                 steps: int = 100, overrides: list[str] | None = None):
    """The dam break of ``dim`` dimensions with about ``n_target`` particles.

    The lattice spacing is scaled by (N_file / n_target)^(1/D) (twice, to correct
    for the lattice's rounding at the region edges); one frame is ``steps`` steps.

    Args:
      initial_speed: uniform initial velocity along +x in m/s; None: the scene's design
        maximum speed.  0 leaves the column at rest.
      overrides: ``key.path=value`` strings applied to the config.

    Returns:
      (scene, initial speed used in m/s).
    """
    from sphjax.config import apply_overrides, parse_config
    from sphjax.scene import build_scene
    raw = base_config(dim)
    raw["dtype"] = dtype
    if overrides:
        raw = apply_overrides(raw, overrides)
    scene = build_scene(parse_config(raw))
    for _ in range(2):
        raw["particles"]["spacing"] = scene.spacing * (scene.n_particles / n_target) ** (1.0 / dim)
        scene = build_scene(parse_config(raw))
    speed = scene.max_speed if initial_speed is None else float(initial_speed)
    if speed:
        for block in raw["fluid"]:
            block["initial"]["velocity"] = [speed] + [0.0] * (dim - 1)
    raw["solver"]["frame_interval"] = steps * scene.dt
    raw["solver"]["t_end"] = steps * scene.dt
    scene = build_scene(parse_config(raw))
    return scene, speed


def default_steps(n_particles: int, quick: bool) -> int:
    """Steps per timed call: about 3 M particle-steps, 50..400 (``quick``: 0.6 M, 20..400),
    so that a call spans several neighbour rebuilds."""
    budget, least = (0.6e6, 20) if quick else (3e6, 50)
    return int(min(400, max(least, round(budget / n_particles / 10) * 10)))


def bench_case(dim: int, n_target: int, repeats: int, steps: int | None, quick: bool, dtype: str,
               initial_speed: float | None, overrides: list[str] | None, log=print) -> dict:
    """Time one case.

    Args:
      dim, n_target: the dam break's dimension and target particle count.
      repeats: timed calls (after one untimed warm-up call).
      steps: steps per call (None: :func:`default_steps`).

    Returns:
      dict of the figures in the table: wall and CPU seconds per call (median, min,
      max), million particle-steps per second, compile seconds, steps per neighbour
      rebuild over the timed calls, pair counts, ...
    """
    from sphjax.driver import Driver
    from sphjax.simulate import build
    from sphjax.state import Status
    if steps is None:
        probe, _ = scaled_scene(dim, n_target, dtype, initial_speed, 10, overrides)
        steps = default_steps(probe.n_particles, quick)
    scene, speed = scaled_scene(dim, n_target, dtype, initial_speed, steps, overrides)
    sim = build(scene)
    n = scene.n_particles
    log(f"  {dim}D, {n} particles, {steps} steps per call: allocating and compiling ...")
    params, state, nbrs = sim.init()
    records = sim.init_records()
    driver = Driver(sim, params, max_reallocations=3, record_frames=False)
    calls = []                                     # (wall s, CPU s, rebuilds); the first call warms up
    while len(calls) < repeats + 1:
        try:
            step = driver.advance(state, nbrs, records, 1)
        except RuntimeError as e:                  # the neighbour list kept overflowing
            raise RuntimeError(f"{dim}D, {n} particles: {e}") from None
        status = int(step.state.status)
        if status:
            raise RuntimeError(f"{dim}D, {n} particles: the run went unstable ({Status.describe(status)})")
        calls.append((step.wall, step.cpu, step.rebuilds))
        state, nbrs, records = step.state, step.nbrs, step.records
    compile_time, reallocations = driver.compile_time, driver.reallocations
    memory = program_memory(driver.program(state, nbrs, records, 1))
    device_peak = device_peak_bytes()
    timed = calls[1:]
    walls = [c[0] for c in timed]
    med = statistics.median(walls)
    return {
        "case": f"{dim}D dam break", "dim": dim, "particles": n, "dtype": dtype, "steps": steps,
        "repeats": repeats, "dt": scene.dt, "initial_speed": speed,
        "compile_s": compile_time, "median_s": med, "min_s": min(walls), "max_s": max(walls),
        "cpu_s": statistics.median(c[1] for c in timed),
        "mpsteps_per_s": n * steps / med / 1e6,
        "mpsteps_per_s_best": n * steps / min(walls) / 1e6,
        "steps_per_rebuild": steps * len(timed) / max(sum(c[2] for c in timed), 1),
        "partners_per_row": int(nbrs.j.shape[1]) if nbrs.i is None else None,
        "pairs": int(nbrs.n_pairs), "pair_slots": nbrs.capacity, "reallocations": reallocations,
        "skin_h": scene.config.neighbours.skin, "format": scene.config.neighbours.format,
        "cores": statistics.median(c[1] for c in timed) / med,
        "pairs_per_particle": int(nbrs.n_pairs) / n,
        "memory_bytes": memory, "bytes_per_particle": memory / n,
        "device_peak_bytes": device_peak,
    }


def program_memory(compiled) -> int:
    """Bytes one compiled call holds at its peak, from XLA's memory analysis: its arguments
    (state, neighbour list, records), outputs not aliased to them, and temporaries."""
    m = compiled.memory_analysis()
    if m is None:
        return 0
    return int(m.argument_size_in_bytes + m.output_size_in_bytes - m.alias_size_in_bytes + m.temp_size_in_bytes)


def device_peak_bytes() -> int | None:
    """The device's peak memory in use so far (bytes; GPUs), or None where the backend keeps no
    count (CPU)."""
    stats = jax.devices()[0].memory_stats()
    return int(stats["peak_bytes_in_use"]) if stats and "peak_bytes_in_use" in stats else None


def markdown(rows: list[dict]) -> str:
    """The results as a markdown table."""
    head = ("| case | particles | steps/call | M particle-steps/s (median) | best | cores (CPU s / wall s) | "
            "pairs / particle | wall s/call | compile s | rebuild every | pairs / slots | memory, bytes / particle "
            "| re-allocations |")
    lines = [head, "|" + "|".join(["---"] * (head.count("|") - 1)) + "|"]
    for r in rows:
        lines.append(f"| {r['case']} ({r['dtype']}) | {r['particles']} | {r['steps']} | "
                     f"**{r['mpsteps_per_s']:.2f}** | {r['mpsteps_per_s_best']:.2f} | {r['cores']:.2f} | "
                     f"{r['pairs_per_particle']:.1f} | {r['median_s']:.3f} | {r['compile_s']:.1f} | "
                     f"{r['steps_per_rebuild']:.1f} steps | {r['pairs']} / {r['pair_slots']} | "
                     f"{r['bytes_per_particle']:,.0f} | {r['reallocations']} |")
    return "\n".join(lines)


def environment() -> str:
    """One line describing the machine and JAX set-up."""
    dev = jax.devices()[0]
    return (f"jax {jax.__version__}, backend {jax.default_backend()} ({dev.device_kind}), "
            f"{os.cpu_count()} CPUs, {platform.processor() or platform.machine()}, "
            f"load average {os.getloadavg()[0]:.1f}, XLA_FLAGS={os.environ.get('XLA_FLAGS', '')!r}")


#: the largest case bench builds without --allow-large
MAX_CASE_PARTICLES = 20_000_000


def parse_cases(text: str, max_particles: int | None = MAX_CASE_PARTICLES) -> list[tuple[int, int]]:
    """'2d:20000,3d:50k' -> [(2, 20000), (3, 50000)]; ConfigError naming the case otherwise
    (a size below 100 particles or above ``max_particles``)."""
    if not text.strip():
        raise ConfigError("--cases is empty: give comma-separated DIM:PARTICLES, e.g. 2d:20000,3d:50k")
    out = []
    for item in text.split(","):
        dim, _, size = item.strip().lower().partition(":")
        usage = f"--cases: case {item.strip()!r}: use 2d:N or 3d:N, e.g. 2d:20000 or 3d:50k"
        if dim not in ("2d", "3d") or not size:
            raise ConfigError(usage)
        mult = 1000 if size.endswith("k") else 1
        try:
            n = float(size.removesuffix("k")) * mult
        except ValueError:
            raise ConfigError(f"{usage} ({size!r} is not a number)") from None
        if not math.isfinite(n) or n < 100:
            raise ConfigError(f"--cases: case {item.strip()!r}: the particle count must be at least 100")
        if max_particles is not None and n > max_particles:
            raise ConfigError(f"--cases: case {item.strip()!r} asks for {n:,.0f} particles, above the limit "
                              f"{max_particles:,} (--allow-large to build it anyway)")
        out.append((int(dim[0]), int(n)))
    return out


def main(argv=None) -> int:
    """Run the benchmark; prints a markdown table.  Returns the exit code."""
    p = argparse.ArgumentParser(prog="sphjax bench", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cases", default=None,
                   help=f"comma-separated DIM:PARTICLES (default {DEFAULT_CASES}; with --quick {QUICK_CASES})")
    p.add_argument("--repeats", type=positive_int, default=None, help="timed calls per case (default 5, quick 3)")
    p.add_argument("--steps", type=positive_int, default=None,
                   help="steps per timed call (default ~2 M particle-steps)")
    p.add_argument("--allow-large", action="store_true",
                   help=f"build cases above {MAX_CASE_PARTICLES:,} particles")
    p.add_argument("--quick", action="store_true", help="small cases, fewer steps and repeats")
    p.add_argument("--dtype", default="float32", choices=["float32", "float64"])
    p.add_argument("--initial-speed", type=float, default=None,
                   help="initial +x speed of the column in m/s (default: the design maximum speed; 0: at rest)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="config override for every case, e.g. --set neighbours.skin=0.3")
    p.add_argument("--json", help="also write the results to this JSON file")
    args = p.parse_args(list(argv) if argv is not None else None)
    if args.dtype == "float64":
        jax.config.update("jax_enable_x64", True)
    try:
        cases = parse_cases(args.cases if args.cases is not None else (QUICK_CASES if args.quick else DEFAULT_CASES),
                            None if args.allow_large else MAX_CASE_PARTICLES)
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    repeats = args.repeats if args.repeats is not None else (3 if args.quick else 5)
    print(f"sphjax bench: {environment()}")
    rows, failed = [], []
    for dim, n in cases:
        try:
            rows.append(bench_case(dim, n, repeats, args.steps, args.quick, args.dtype, args.initial_speed, args.set))
        except ConfigError as e:               # a bad --set: nothing was timed
            print(f"error: {e}", file=sys.stderr)
            return 2
        except RuntimeError as e:              # an unstable or overflowing case: report, go on
            print(f"  -> failed: {e}")
            failed.append(f"{dim}D, ~{n} particles: {e}")
            continue
        r = rows[-1]
        print(f"  -> {r['mpsteps_per_s']:.2f} M particle-steps/s on {r['cores']:.2f} cores, "
              f"{r['pairs_per_particle']:.1f} pairs per particle (compile {r['compile_s']:.1f} s)")
    print()
    if not rows:
        return 1
    print(markdown(rows))
    speeds = sorted({round(r["initial_speed"], 3) for r in rows})
    print(f"\nmedian of {repeats} calls after one warm-up call; initial column speed {speeds} m/s; "
          f"skin {rows[0]['skin_h']} h, {rows[0]['format']} neighbour rows; cores: CPU time over wall time of "
          f"the timed calls; pairs: each pair once; memory: what one compiled call holds at its peak "
          f"(XLA's memory analysis: state, neighbour list, outputs, temporaries).")
    peaks = [r["device_peak_bytes"] for r in rows if r["device_peak_bytes"] is not None]
    if peaks:
        print(f"device peak memory in use: {max(peaks) / 2**30:.2f} GiB")
    for f in failed:
        print(f"FAILED: {f}")
    if args.json:
        Path(args.json).write_text(json.dumps({"environment": environment(), "results": rows, "failed": failed},
                                              indent=2))
    return 1 if failed else 0
