"""Helpers of the stability tests: one run per case and session, shared by pytest-xdist
workers through a file lock (as in tests/validation/test_dam_break.py)."""
from __future__ import annotations

import fcntl

import numpy as np


def shared(name, compute, tmp_path_factory, worker_id) -> dict:
    """``compute()`` (a dict of numbers and numpy arrays) once per test session.

    Without xdist it is computed in place; under xdist the first worker to ask computes
    it under a lock and saves it, and the others load the saved copy.
    """
    if worker_id == "master":
        return compute()
    root = tmp_path_factory.getbasetemp().parent
    with open(root / f"stability_{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        cached = root / f"stability_{name}.npz"
        if not cached.exists():
            np.savez(cached, **compute())
        return dict(np.load(cached))


def report(name, m, **extra):
    """One line with the measured criteria (shown with ``pytest -s`` or ``-rA``)."""
    items = ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}" for k, v in extra.items())
    print(f"\n{name}: N = {int(m['n_particles'])}, {int(m['steps'])} steps, "
          f"run {float(m['wall_time']):.1f} s + compile {float(m['compile_time']):.1f} s; {items}")
