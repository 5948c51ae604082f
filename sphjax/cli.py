"""Command line: ``sphjax run CONFIG``, ``sphjax bench``."""
from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

import yaml


def _out_dir(args, conf) -> Path:
    if args.out:
        return Path(args.out)
    if conf.output.dir:
        return Path(conf.output.dir)
    return Path("runs") / conf.name


def cmd_run(args) -> int:
    from sphjax.config import ConfigError, load_config
    from sphjax.io import write_netcdf
    from sphjax.runner import SimulationUnstable, run
    from sphjax.scene import build_scene

    try:
        conf = load_config(args.config, args.set)
        out = _out_dir(args, conf)
        if out.exists() and not args.force:
            raise ConfigError(f"run directory {str(out)!r} already exists; choose another with --out "
                              "or replace it with --force")
        scene = build_scene(conf)
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    for note in scene.notes:
        print(note)
    print(f"scene {scene.name}: {scene.n_particles} particles, dt = {scene.dt:.4g} s, "
          f"{scene.n_frames} frames x {scene.steps_per_frame} steps -> {out}")
    code = 0
    try:
        result = run(scene, progress=not args.no_progress)
    except SimulationUnstable as e:
        print(f"error: {e}", file=sys.stderr)
        result, code = e.result, 3
    # write into a temporary sibling, then move into place: no partial directory on failure
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        write_netcdf(result.to_xarray(), tmp / "result.nc")
        imp = result.impulse_dataset()
        if imp is not None:
            write_netcdf(imp, tmp / "impulse.nc")
        (tmp / "config.yaml").write_text(yaml.safe_dump(scene.config.model_dump(mode="json"), sort_keys=False))
        (tmp / "summary.txt").write_text(result.summary() + "\n")
        if out.exists():
            shutil.rmtree(out)
        tmp.rename(out)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)
    print(result.summary())
    print(f"wrote {out / 'result.nc'}" + (f" and {out / 'impulse.nc'}" if result.records else ""))
    return code


def cmd_plot(args) -> int:
    from sphjax.config import ConfigError
    from sphjax.plot import animate, snapshot
    try:
        out = (animate(args.run_dir, args.field, args.out) if args.animate
               else snapshot(args.run_dir, args.field, args.time, args.out))
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {out}")
    return 0


def cmd_bench(args) -> int:
    from sphjax.bench import main as bench_main
    return bench_main(args.extra)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="sphjax", description="Differentiable SPH in JAX")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run", help="run a scene config")
    p.add_argument("config", help="scene YAML file")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config value, e.g. --set solver.dt_factor=0.2 (repeatable)")
    p.add_argument("--out", help="run directory (default: output.dir or runs/<name>)")
    p.add_argument("--force", action="store_true", help="replace an existing run directory")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    p.set_defaults(func=cmd_run)
    q = sub.add_parser("plot", help="draw a field of a finished run")
    q.add_argument("run_dir")
    q.add_argument("--field", default="pressure",
                   choices=["pressure", "velocity", "density", "neighbour_count", "viscous_force", "impulse"])
    q.add_argument("--time", type=float, default=None, help="simulated time of the snapshot, s (default: last)")
    q.add_argument("--animate", action="store_true", help="write a GIF (or --out x.mp4) of the whole run")
    q.add_argument("--out", default=None, help="output file")
    q.set_defaults(func=cmd_plot)
    b = sub.add_parser("bench", help="forward particle-steps per second (see experiments/bench.py)")
    b.add_argument("extra", nargs=argparse.REMAINDER, help="options passed to the benchmark")
    b.set_defaults(func=cmd_bench)
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["bench"]:
        # the benchmark parses its own options (argparse.REMAINDER cannot start with one)
        from sphjax.bench import main as bench_main
        return bench_main(argv[1:])
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
