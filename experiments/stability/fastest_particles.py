"""Where and when the violent impact's fastest particles are (issue 5, full size).

Runs the full-size violent impact (a/dx = 40, tau = 8; experiments.stability.cases.violent_impact) and
prints, for the 12 frames with the largest particle speed, that speed, where the particle is
(in column widths a), its velocity, and how many particles exceed the test's bound
2 sqrt(2 g H).  About 90 s on 2 cores.

Usage:  python experiments/stability/fastest_particles.py [a_dx]
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))     # the repository root: experiments.*

from experiments.stability import cases as st  # noqa: E402


def main(a_dx: float = 40.0):
    scene = st.violent_impact(a_dx=a_dx, tau_end=8.0)
    frames = st.run_checked(scene).frames
    x, v = np.asarray(frames["position"]), np.asarray(frames["velocity"])
    tau = np.asarray(frames["time"]) / st.tau_scale(2 * st.A)
    speed = np.linalg.norm(v, axis=-1)
    bound = 2 * np.sqrt(2 * st.G * 2 * st.A)
    print(f"a/dx = {a_dx:g}, tank {np.asarray(scene.upper) / st.A} a, bound 2 sqrt(2gH) = {bound:.3f} m/s")
    for k in sorted(np.argsort(speed.max(1))[::-1][:12]):
        i = int(np.argmax(speed[k]))
        print(f"tau {tau[k]:.2f}: max {speed[k, i]:.2f} m/s at x/a {x[k, i, 0] / st.A:.2f}, y/a {x[k, i, 1] / st.A:.2f}, "
              f"v = ({v[k, i, 0]:+.3f}, {v[k, i, 1]:+.3f}) m/s, particles above the bound {int((speed[k] > bound).sum())}")


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 40.0)
