"""Where a run's time goes before it steps: per bundled scene, the scene build, the set-up
(initial state, neighbour allocation, the rates at t = 0, the first frame record) and the cold
compile of its rollout chunk, each in a fresh process with the on-disk compilation cache off,
then the same set-up and compile again with a warm cache (a rerun).  Prints a markdown table.

    python experiments/startup/run.py [--scenes dam_break_2d,tsunami_coast_3d] [--code CHECKOUT] [--json FILE]

Each scene runs in its own subprocess (``--one NAME``), so that no compiled program, lru
cache or traced kernel table of one scene serves the next, and each gets a fresh cache folder.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def one(name: str) -> dict:
    """Time one scene in this process (cache as the environment says)."""
    t0 = time.perf_counter()
    import sphjax
    try:
        from sphjax._clock import IMPORT_STARTED
    except ImportError:            # a commit before the clock (a before/after comparison)
        IMPORT_STARTED = t0
    if os.environ.get("SPHJAX_COMPILATION_CACHE", "1") != "0":
        sphjax.enable_compilation_cache()
    from sphjax.config import load_config
    from sphjax.driver import Driver
    from sphjax.scene import build_scene
    from sphjax.settle import settled_scene
    from sphjax.simulate import build
    t_import = time.perf_counter() - IMPORT_STARTED
    t1 = time.perf_counter()
    scene = build_scene(load_config(name, []))
    t2 = time.perf_counter()
    scene = settled_scene(scene)
    sim = build(scene)
    params, state, nbrs = sim.init()
    records = sim.init_records()
    driver = Driver(sim, params)
    driver.initial_frame(state, nbrs)
    t3 = time.perf_counter()
    chunk = min(scene.config.solver.chunk_frames, scene.n_frames)
    driver.program(state, nbrs, records, chunk)
    return {"scene": name, "particles": scene.n_particles, "dim": scene.dim, "import_s": t_import,
            "scene_s": t2 - t1, "setup_s": t3 - t2, "compile_s": driver.compile_time, "wall_s": time.perf_counter() - t0}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scenes", default=None, help="comma-separated bundled scene names (default: all scenes)")
    p.add_argument("--json", default=None)
    p.add_argument("--code", default=None,
                   help="the sphjax checkout to time (put first on PYTHONPATH; default: the installed one)")
    p.add_argument("--one", default=None, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.one:
        print(json.dumps(one(args.one)))
        return 0
    if args.scenes:
        names = args.scenes.split(",")
    else:
        from sphjax.data import bundled_configs, is_study
        names = [n for n, path in bundled_configs().items() if not is_study(path)]
    rows = []
    for name in names:
        with tempfile.TemporaryDirectory() as cache:
            env = {**os.environ, "XDG_CACHE_HOME": cache}
            if args.code:
                env["PYTHONPATH"] = os.pathsep.join([str(Path(args.code).resolve()), env.get("PYTHONPATH", "")])
            res = {}
            for label, extra in (("cold", {"SPHJAX_COMPILATION_CACHE": "0"}), ("warm0", {}), ("warm", {})):
                out = subprocess.run([sys.executable, __file__, "--one", name], env={**env, **extra},
                                     capture_output=True, text=True, cwd=ROOT)
                if out.returncode != 0:
                    print(f"{name}: failed\n{out.stderr[-2000:]}", file=sys.stderr)
                    break
                res[label] = json.loads(out.stdout.strip().splitlines()[-1])
            if "warm" not in res:
                continue
            c, w = res["cold"], res["warm"]
            rows.append({"scene": name, "particles": c["particles"], "dim": c["dim"], "cold": c, "warm": w})
            print(f"{name}: cold compile {c['compile_s']:.1f} s, set-up {c['setup_s']:.2f} s; warm: set-up "
                  f"{w['setup_s']:.2f} s, compile {w['compile_s']:.2f} s", flush=True)
    print()
    print("| scene | particles | import s | scene s | set-up s, cold | rollout compile s, cold | set-up s, warm cache "
          "| compile s, warm cache |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        c, w = r["cold"], r["warm"]
        print(f"| {r['scene']} ({r['dim']}D) | {r['particles']:,} | {w['import_s']:.2f} | {w['scene_s']:.2f} | "
              f"{c['setup_s']:.2f} | **{c['compile_s']:.1f}** | {w['setup_s']:.2f} | {w['compile_s']:.2f} |")
    print("\ncold: a fresh process with SPHJAX_COMPILATION_CACHE=0; warm: the third run on one cache folder "
          "(the second filled it).  set-up: settling, the simulation, its initial state, neighbour list, the "
          "rates at t = 0 and the first frame record; compile: the rollout chunk of solver.chunk_frames frames.")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
