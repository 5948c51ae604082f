"""Peak memory of the reverse-mode shore-impulse gradient against rollout length.

The rollout is checkpointed per frame and per step (solver.checkpoint), so the backward
pass stores one carry per frame plus one per step of the frame being replayed: memory
grows with n_frames + steps_per_frame, not with their product.  This script compiles
jax.value_and_grad of the design loss of configs/breakwater_flume_2d.yaml for several
rollout lengths, with and without checkpointing, and prints XLA's buffer sizes
(compiled.memory_analysis(): temporaries + arguments + outputs), which is the peak device
memory of the call, without running it.

Run: python experiments/design/memory.py [--frames 2 4 8 16 32] [--steps-per-frame 100]
"""
from __future__ import annotations

import argparse
from pathlib import Path

import jax

import sphjax
from sphjax import design

ROOT = Path(__file__).resolve().parents[2]


def peak_bytes(scene):
    f = design.loss_fn(scene, "protected", structure="breakwater", capacity_factor=2.0)
    p0 = scene.initial_params()
    g = sphjax.jit(jax.value_and_grad(lambda h: f(design.with_variables(p0, "breakwater", {"crest_height": h}))))
    m = g.lower(p0.solids["breakwater"]["crest_height"]).compile().memory_analysis()
    return m.temp_size_in_bytes + m.argument_size_in_bytes + m.output_size_in_bytes


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, nargs="+", default=[2, 4, 8, 16, 32])
    ap.add_argument("--steps-per-frame", type=int, default=100)
    args = ap.parse_args(argv)
    print("| frames | steps | peak MB, checkpointed | peak MB, no checkpoint |")
    print("|---|---|---|---|")
    for nf in args.frames:
        base = sphjax.load_scene(ROOT / "configs" / "breakwater_flume_2d.yaml")
        frame = args.steps_per_frame * base.dt
        over = [f"solver.frame_interval={frame:.9g}", f"solver.t_end={nf * frame:.9g}", f"solver.dt={base.dt:.9g}"]
        mb = [peak_bytes(sphjax.load_scene(ROOT / "configs" / "breakwater_flume_2d.yaml", over + [f"solver.checkpoint={c}"])) / 1e6
              for c in ("true", "false")]
        print(f"| {nf} | {nf * args.steps_per_frame} | {mb[0]:.1f} | {mb[1]:.1f} |", flush=True)


if __name__ == "__main__":
    main()
