"""sphjax against PySPH on PySPH's own 2D dam break, side by side in one process tree.

    python experiments/peers/run.py --setup        # once: PySPH 1.0b2 into experiments/peers/.venv-pysph
    python experiments/peers/run.py [--repeats 3] [--tf 0.3]

PySPH is not a dependency of sphjax: ``--setup`` builds it (Cython, a few minutes) into its own
venv.  Each repeat runs, in turn, PySPH's example (``python -m pysph.examples.dam_break_2d
--openmp --tf TF --disable-output``, OpenMP on every core) and ``sphjax run`` of
``pysph_dam_break_2d.yaml`` (the same column, tank, spacing and equation of state), each a fresh
process, and reads from each its stepping time (PySPH's "Run took", sphjax's ``wall time``) and
the whole process's wall time.  Prints the medians and the ratios, repeat by repeat.
"""
from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
VENV = HERE / ".venv-pysph"
PYSPH = "pysph==1.0b2"


def setup() -> int:
    """Build PySPH into its own venv (network and a C compiler needed)."""
    if not (VENV / "bin" / "python").exists():
        subprocess.run([sys.executable, "-m", "venv", str(VENV)], check=True)
    pip = [str(VENV / "bin" / "python"), "-m", "pip", "install", "--quiet"]
    subprocess.run(pip + ["--upgrade", "pip", "setuptools", "wheel", "cython<3.1", "numpy<2", "mako", "pytools",
                          "compyle", "cyarray"], check=True)
    subprocess.run(pip + ["--no-build-isolation", PYSPH], check=True)
    out = subprocess.run([str(VENV / "bin" / "python"), "-c", "import pysph; print(pysph.__version__)"],
                         capture_output=True, text=True, check=True)
    print(f"PySPH {out.stdout.strip()} in {VENV}")
    return 0


def _timed(cmd, env=None, cwd=None):
    t0 = time.perf_counter()
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=cwd)
    wall = time.perf_counter() - t0
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))} failed:\n{out.stdout[-2000:]}\n{out.stderr[-2000:]}")
    return wall, out.stdout + out.stderr


def run_pysph(tf: float, tmp: Path) -> dict:
    env = {**os.environ, "OMP_NUM_THREADS": str(os.cpu_count())}
    wall, text = _timed([str(VENV / "bin" / "python"), "-m", "pysph.examples.dam_break_2d", "--openmp", "--tf",
                         str(tf), "--disable-output", "-d", str(tmp / "pysph_out")], env=env, cwd=tmp)
    m = re.search(r"Run took:\s*([0-9.]+)\s*secs", text)
    n = re.search(r"(\d+)\s+particles", text)
    return {"wall": wall, "stepping": float(m.group(1)) if m else float("nan"),
            "particles": int(n.group(1)) if n else None}


def run_sphjax(tf: float, tmp: Path) -> dict:
    wall, text = _timed([sys.executable, "-m", "sphjax.cli", "run", str(HERE / "pysph_dam_break_2d.yaml"),
                         "--set", f"solver.t_end={tf}", "--out", str(tmp / "sphjax_out"), "--force",
                         "--no-progress"], cwd=ROOT)
    step = float(re.search(r"wall time\s+([0-9.]+) s \(\+ compile ([0-9.]+) s\)", text).group(1))
    comp = float(re.search(r"wall time\s+[0-9.]+ s \(\+ compile ([0-9.]+) s\)", text).group(1))
    split = re.search(r"^time\s+(.*)$", text, re.M)
    return {"wall": wall, "stepping": step, "compile": comp, "split": split.group(1) if split else "",
            "particles": int(re.search(r"^particles\s+(\d+)", text, re.M).group(1))}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--setup", action="store_true", help="build PySPH into experiments/peers/.venv-pysph")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--tf", type=float, default=0.3, help="simulated time, s")
    args = p.parse_args(argv)
    if args.setup:
        return setup()
    if not (VENV / "bin" / "python").exists():
        print(f"error: no PySPH venv at {VENV}: run python experiments/peers/run.py --setup first", file=sys.stderr)
        return 2
    import tempfile
    rows = []
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        run_sphjax(args.tf, tmp)                       # warm-up: the compilation cache holds the programs after it
        run_pysph(args.tf, tmp)                        # and PySPH's extension is built and cached
        for k in range(args.repeats):
            a, b = run_sphjax(args.tf, tmp), run_pysph(args.tf, tmp)
            rows.append((a, b))
            print(f"repeat {k}: sphjax stepping {a['stepping']:.2f} s, whole run {a['wall']:.2f} s ({a['split']}); "
                  f"PySPH stepping {b['stepping']:.2f} s, whole run {b['wall']:.2f} s", flush=True)
    med = lambda xs: statistics.median(xs)
    print()
    print(f"PySPH's dam_break_2d to t = {args.tf:g} s, {args.repeats} repeats after a warm-up of each, "
          f"{os.cpu_count()} cores (PySPH: OpenMP; sphjax: XLA's threads)")
    print("| | sphjax | PySPH | sphjax / PySPH (median of the pairs) |")
    print("|---|---:|---:|---:|")
    print(f"| particles | {rows[0][0]['particles']:,} fluid | {rows[0][1]['particles'] or 'n/a'} (with its wall particles) | |")
    for key, label in (("stepping", "stepping, s"), ("wall", "whole run, s")):
        print(f"| {label} | {med([a[key] for a, _ in rows]):.2f} | {med([b[key] for _, b in rows]):.2f} | "
              f"**{med([a[key] / b[key] for a, b in rows]):.2f}** |")
    print(f"| compile (sphjax, warm cache), s | {med([a['compile'] for a, _ in rows]):.2f} | | |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
