"""Single precision at full length (issue 5): the float32 sloshing tank of
tests/stability/test_single_precision.py run for 100,000 steps (15.6 s) instead of the CI's
5,000, and the same scene in float64 for comparison.

Prints the criteria of the CI test: integrity, energy rise over E(0) (bound 1 %), the
float32 clock error |t - n dt| / (n dt) (CI bound 1e-4 at 5k steps), and the final kinetic
energy against the initial one.

Usage:  python experiments/stability/float32_long.py [--steps 100000] [--float64]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))     # the repository root: experiments.*

from experiments.stability import cases as st  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--frames", type=int, default=500)
    ap.add_argument("--float64", action="store_true", help="also run the float64 twin")
    args = ap.parse_args()
    for dtype in ["float32"] + (["float64"] if args.float64 else []):
        scene = st.sloshing(steps=args.steps, frames=args.frames, dtype=dtype)
        t0 = time.perf_counter()
        m = st.measure("sloshing", st.run_checked(scene))
        e = m["kinetic"] + m["potential"]
        clock = abs(m["end_time"] - m["t_expected"]) / m["t_expected"]
        print(f"== sloshing {dtype}: {scene.n_particles} particles, {m['steps']} steps, dt = {scene.dt:.4g} s; "
              f"run {m['wall_time']:.1f} s, compile {m['compile_time']:.1f} s, total {time.perf_counter() - t0:.1f} s")
        print(f"   status: {m['error'] or 'clean'}; t = {m['end_time']:.6g} vs n dt = {m['t_expected']:.6g} s "
              f"(clock error {clock:.2e}); non-finite {m['nonfinite']}, outside {m['outside']}, "
              f"masses equal {m['mass_equal']}, count constant {m['count_constant']}")
        print(f"   energy rise / E(0) {(e.max() - e[0]) / e[0]:.4g} (bound 0.01); final KE / KE(0) "
              f"{m['kinetic'][-1] / m['kinetic'][0]:.3g}; max speed {m['max_speed'].max():.3g} m/s")


if __name__ == "__main__":
    main()
