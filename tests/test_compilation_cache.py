"""The CLI keeps compiled programs on disk (sphjax.enable_compilation_cache): a rerun of the
same scene reads every program back instead of compiling it, and SPHJAX_COMPILATION_CACHE=0
turns the cache off.  Each run is a fresh process, as a user's would be."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# the hydrostatic tank at H/dx = 10 for 0.2 s: two frames' chunks, compiled in ~2-5 s
ARGS = ["run", str(ROOT / "configs" / "hydrostatic_2d.yaml"), "--no-progress", "--force",
        "--set", "particles.spacing=0.1", "--set", "solver.t_end=0.2"]


def _run(tmp_path, out, **env):
    e = {k: v for k, v in os.environ.items() if k not in ("JAX_COMPILATION_CACHE_DIR", "SPHJAX_COMPILATION_CACHE")}
    # every program is stored (not only those that took over a second to compile, whose set
    # varies from run to run near the threshold), so that a rerun adds an entry exactly
    # when it compiled something afresh
    e.update(XDG_CACHE_HOME=str(tmp_path / "xdg"), JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS="0", **env)
    proc = subprocess.run([sys.executable, "-m", "sphjax.cli", *ARGS, "--out", str(tmp_path / out)],
                          env=e, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout


def _entries(tmp_path):
    folder = tmp_path / "xdg" / "sphjax" / "xla"
    return sorted(p.name for p in folder.glob("*-cache")) if folder.is_dir() else []


def test_a_rerun_reads_every_compiled_program_back(tmp_path):
    _run(tmp_path, "first")
    first = _entries(tmp_path)
    assert first, "the first run stored nothing in $XDG_CACHE_HOME/sphjax/xla"
    _run(tmp_path, "second")
    assert _entries(tmp_path) == first          # nothing compiled afresh: every program was a hit


def test_the_cache_can_be_turned_off(tmp_path):
    _run(tmp_path, "off", SPHJAX_COMPILATION_CACHE="0")
    assert _entries(tmp_path) == []
