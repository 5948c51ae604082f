"""What each effect costs: the step time of a scene with and without each effect, measured
side by side in one run (interleaved calls, median of repeats), printed as markdown tables.

Two scenes:

* the 2D dam break (the benchmark scene of ``sphjax bench``, scaled to ``--particles`` and
  released with the design maximum speed so the Verlet list is rebuilt as in the developed
  flow): every effect removed in turn, the alternatives swapped in, and the optional
  effects (impulse record, particle shifting, wall friction, damping zone) added in turn;
* the 2D tsunami on the Synolakis beach (configs/tsunami_beach_2d.yaml, a terrain-grid
  coast): with and without the shore-impulse record, the recording overhead of issue 3
  (target <= 1.10), and the record with ``impulse.parts: all`` (each face of the domain
  box split out and binned too, not only the coast).

    python experiments/effect_costs/run.py [--particles 20000] [--repeats 7] [--steps 100]
        [--only dam_break|beach] [--variant TEXT ...] [--json experiments/effect_costs/effect_costs.json]

The recording overhead is printed two ways: the ratio of the two medians, and the median
(with quartiles) of the ratios of each interleaved pair of calls, which cancels the slow
drifts of a shared machine that hit both calls of a pair alike.

Each variant is compiled ahead of time (a ``lax.scan`` of ``--steps`` steps); compile time
is not in the figures.
"""
from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import jax

import sphjax
from sphjax.bench import scaled_scene
from sphjax.simulate import build

ROOT = Path(__file__).resolve().parents[2]
FULL = ["gravity", "pressure", "viscosity.artificial", "density_diffusion.molteni", "walls"]
REFERENCE = "all five (reference)"


def dam_break_variants() -> dict:
    swap = lambda old, new: [new if e == old else e for e in FULL]
    return {
        REFERENCE: (FULL, []),
        "- viscosity.artificial": ([e for e in FULL if e != "viscosity.artificial"], []),
        "- density_diffusion.molteni": ([e for e in FULL if e != "density_diffusion.molteni"], []),
        "- walls (particles only clamped)": ([e for e in FULL if e != "walls"], []),
        "- gravity": ([e for e in FULL if e != "gravity"], []),
        "viscosity.laminar for artificial": (swap("viscosity.artificial", "viscosity.laminar"),
                                             ["material.viscosity=1e-6"]),
        "density_diffusion.fourtakas for molteni": (swap("density_diffusion.molteni", "density_diffusion.fourtakas"), []),
        "+ impulse (shore-impulse record)": (FULL + ["impulse"], []),
        "+ impulse, parts: all": (FULL + ["impulse"], ["impulse.parts=all"]),
        "+ shifting": (FULL + ["shifting"], []),
        "+ wall_friction (log law of the wall)": (FULL + ["wall_friction"], []),
        "+ damping (sponge zone)": (FULL + ["damping"], ["damping.axis=0", "damping.start=0.15", "damping.end=0.2286"]),
    }


def _compiled(scene, steps):
    sim = build(scene)
    params, state, nbrs = sim.init(capacity_factor=1.5)
    records = sim.init_records()

    def many(params, state, nbrs, records):
        def body(c, _):
            s, n, r = c
            s, n, rec = sim.step_fn(params, s, n)
            return (s, n, sim.accumulate(r, rec)), None          # the observers' records, as a run keeps them
        (state, nbrs, records), _ = jax.lax.scan(body, (state, nbrs, records), None, length=steps)
        return state, nbrs, records

    fn = sim.jit(many).lower(params, state, nbrs, records).compile()
    jax.block_until_ready(fn(params, state, nbrs, records))
    return lambda: jax.block_until_ready(fn(params, state, nbrs, records))


def measure(runners: dict, repeats: int, steps: int, samples: dict | None = None) -> dict:
    """name -> median step time (s), interleaved so that machine noise hits all alike;
    ``samples``, if given, receives every call's step time (name -> list)."""
    times = {name: [] for name in runners}
    for _ in range(repeats):
        for name, fn in runners.items():
            t0 = time.perf_counter()
            fn()
            times[name].append((time.perf_counter() - t0) / steps)
    if samples is not None:
        samples.update(times)
    return {name: statistics.median(v) for name, v in times.items()}


def table(title: str, med: dict, ref: str) -> str:
    lines = [title, "", "| variant | step time (ms) | ratio to reference |", "| --- | ---: | ---: |"]
    for name, t in med.items():
        lines.append(f"| {name} | {1e3 * t:.2f} | {t / med[ref]:.3f} |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--particles", type=int, default=20000, help="dam-break size")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--steps", type=int, default=100, help="steps per timed call")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--only", choices=("dam_break", "beach"), default=None,
                    help="run one of the two scenes (beach: the recording overhead alone)")
    ap.add_argument("--variant", action="append", default=None, metavar="TEXT",
                    help="dam break: only the variants whose name contains TEXT (repeatable), "
                         "besides the reference")
    args = ap.parse_args(argv)
    results = {}
    if args.only != "beach":
        results["dam_break"] = dam_break_table(args)
    if args.only != "dam_break":
        results.update(beach_overhead(args))
    results["environment"] = __import__("sphjax.bench", fromlist=["environment"]).environment()
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2))


def dam_break_table(args) -> dict:
    runners, n_dam = {}, None
    for name, (effects, extra) in dam_break_variants().items():
        if args.variant and name != REFERENCE and not any(v in name for v in args.variant):
            continue
        overrides = [f"effects=[{', '.join(effects)}]"] + extra
        if "gravity" not in effects:
            overrides.append("eos.max_speed=1.5")
        scene, _ = scaled_scene(2, args.particles, "float32", None, args.steps, overrides)
        n_dam = scene.n_particles
        runners[name] = _compiled(scene, args.steps)
    med = measure(runners, args.repeats, args.steps)
    print(table(f"2D dam break, {n_dam} particles, float32, median of {args.repeats} calls of {args.steps} steps",
                med, REFERENCE))
    print()
    return {"particles": n_dam, "step_s": med}


def beach_overhead(args) -> dict:
    results = {}
    path = ROOT / "configs" / "tsunami_beach_2d.yaml"
    base = sphjax.load_scene(path)
    effects = list(base.config.effects)
    runners = {}
    for name, (eff, extra) in {"tsunami_beach_2d as configured": (effects, []),
                               "+ impulse (shore-impulse record)": (effects + ["impulse"], []),
                               "+ impulse, parts: all (each box face split out too)":
                                   (effects + ["impulse"], ["impulse.parts=all"])}.items():
        scene = sphjax.load_scene(path, [f"effects=[{', '.join(eff)}]"] + extra)
        runners[name] = _compiled(scene, args.steps)
    samples = {}
    med = measure(runners, args.repeats, args.steps, samples)
    results["tsunami_beach_2d"] = {"particles": base.n_particles, "step_s": med}
    print(table(f"2D tsunami on the Synolakis beach, {base.n_particles} particles, float32, "
                f"median of {args.repeats} calls of {args.steps} steps", med, "tsunami_beach_2d as configured"))
    ratio = med["+ impulse (shore-impulse record)"] / med["tsunami_beach_2d as configured"]
    pairs = sorted(a / b for a, b in zip(samples["+ impulse (shore-impulse record)"],
                                         samples["tsunami_beach_2d as configured"]))
    q = statistics.quantiles(pairs, n=4) if len(pairs) > 1 else [pairs[0]] * 3
    print(f"\nrecording overhead (impulse on / off, tsunami_beach_2d): {ratio:.3f} (ratio of medians); "
          f"paired: median {q[1]:.3f}, quartiles {q[0]:.3f}-{q[2]:.3f} over {len(pairs)} pairs")
    results["recording_overhead"] = ratio
    results["recording_overhead_paired"] = {"median": q[1], "q1": q[0], "q3": q[2], "pairs": len(pairs)}
    every = "+ impulse, parts: all (each box face split out too)"
    pairs_all = sorted(a / b for a, b in zip(samples[every], samples["tsunami_beach_2d as configured"]))
    qa = statistics.quantiles(pairs_all, n=4) if len(pairs_all) > 1 else [pairs_all[0]] * 3
    print(f"with impulse.parts: all: paired median {qa[1]:.3f}, quartiles {qa[0]:.3f}-{qa[2]:.3f}")
    results["recording_overhead_all_parts_paired"] = {"median": qa[1], "q1": qa[0], "q3": qa[2]}
    return results


if __name__ == "__main__":
    main()
