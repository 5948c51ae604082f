"""Helpers of the stability tests: one run per case and session, shared by pytest-xdist
workers through a file lock (as in tests/validation/test_dam_break.py)."""
from __future__ import annotations

from conftest import shared  # noqa: F401  (re-exported for the stability tests)


def report(name, m, **extra):
    """One line with the measured criteria (shown with ``pytest -s`` or ``-rA``)."""
    items = ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}" for k, v in extra.items())
    print(f"\n{name}: N = {int(m['n_particles'])}, {int(m['steps'])} steps, "
          f"run {float(m['wall_time']):.1f} s + compile {float(m['compile_time']):.1f} s; {items}")
