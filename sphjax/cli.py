"""Command line: ``sphjax run``, ``compare``, ``optimize``, ``plot``, ``bench`` and ``list``.

A CONFIG is a YAML file or the name of a bundled scene or design study (``sphjax list``)."""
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
    result, code = _run_into(scene, out, progress=not args.no_progress)
    print(result.summary())
    print(f"wrote {out / 'result.nc'}" + (f" and {out / 'impulse.nc'}" if result.records else ""))
    return code


def cmd_plot(args) -> int:
    from sphjax.config import ConfigError
    from sphjax.post.plot import animate, impulse_heatmap, snapshot
    try:
        if args.field == "impulse":
            out = impulse_heatmap(args.run_dir, None, args.out)
            print(f"wrote {out}")
            return 0
        out = (animate(args.run_dir, args.field, args.out) if args.animate
               else snapshot(args.run_dir, args.field, args.time, args.out))
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {out}")
    return 0


def cmd_optimize(args) -> int:
    from sphjax import design
    from sphjax.config import ConfigError
    try:
        study = design.load_study(args.config, args.set)
        out = Path(args.out or f"runs/design_{study.path.stem}")
        if out.exists() and not (args.resume or args.force):
            raise ConfigError(f"study directory {str(out)!r} already exists; continue it with --resume, "
                              "replace it with --force or choose another with --out")
        if args.force and out.exists() and not args.resume:
            shutil.rmtree(out)
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    s = study.scene
    print(f"design study {study.path.name}: scene {s.name}, {s.n_particles} particles, "
          f"{s.n_frames * s.steps_per_frame} steps per rollout, structure {study.config.structure!r}, "
          f"variables {', '.join(study.config.variables)}, {study.config.smoothing.members} ensemble member(s), "
          f"{study.config.smoothing.gradient.replace('_', ' ')} gradient")
    try:
        summary = design.run_study(study, out, resume=args.resume, progress=not args.no_progress,
                                   iterations=args.iterations)
    except (RuntimeError, ConfigError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 3
    fig = design.comparison_figure(study, summary, out / "impulse_comparison.png")
    print(f"shore impulse: initial {summary['initial_impulse']:.5g} N s, best {summary['best_impulse']:.5g} N s "
          f"(iteration {summary['best_iteration']}, ratio {summary['ratio']:.3f})")
    print(f"best design: {summary['best_params']}")
    print(f"wrote {out / 'design.nc'}, {out / 'best_design.yaml'} and {fig}")
    return 0


def _run_into(scene, out: Path, progress: bool):
    """Run a scene into ``out`` (result.nc, impulse.nc, config.yaml, summary.txt), written into a
    temporary sibling and moved into place, so a failure leaves no partial directory."""
    from sphjax.errors import SimulationUnstable
    from sphjax.post.io import write_netcdf
    from sphjax.runner import run
    code = 0
    try:
        result = run(scene, progress=progress)
    except SimulationUnstable as e:
        print(f"error: {e}", file=sys.stderr)
        result, code = e.result, 3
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
    return result, code


def cmd_compare(args) -> int:
    """Run a scene with and without a structure and compare the shore impulse."""
    from sphjax.config import ConfigError, load_config, parse_config
    from sphjax.observers import impulse
    from sphjax.post.plot import impulse_heatmap, snapshot
    from sphjax.scene import build_scene
    try:
        conf = load_config(args.config, args.set)
        names = [s.name for s in conf.solids]
        if args.without not in names:
            raise ConfigError(f"--without {args.without!r}: the scene has no solid of that name (solids: "
                              f"{', '.join(names) or 'none'})")
        if "impulse" not in conf.effects:
            raise ConfigError(f"{args.config}: effects: the comparison needs the 'impulse' effect")
        out = Path(args.out or f"runs/compare_{conf.name}")
        if out.exists() and not args.force:
            raise ConfigError(f"run directory {str(out)!r} already exists; choose another with --out "
                              "or replace it with --force")
        raw = conf.model_dump(mode="json")
        raw["solids"] = [s for s in raw["solids"] if s["name"] != args.without]
        scenes = {"with": build_scene(conf), "without": build_scene(parse_config(raw))}
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    stats = {}
    for label, scene in scenes.items():
        for note in scene.notes:
            print(note)
        print(f"[{label} {args.without}] {scene.n_particles} particles, dt = {scene.dt:.4g} s, "
              f"{scene.n_frames * scene.steps_per_frame} steps")
        result, code = _run_into(scene, out / f"{label}_{args.without}", progress=not args.no_progress)
        print(result.summary())
        if code:
            return code
        run_dir = out / f"{label}_{args.without}"
        shore = impulse.shore_name(scene)
        impulse_heatmap(run_dir, shore)
        for field in ("pressure", "velocity", "neighbour_count"):
            snapshot(run_dir, field)
            snapshot(run_dir, field, time=float(result.frames["time"][-1]) / 2)
        k = impulse.part_index(scene, shore)
        bins = result.records["normal_impulse"][k]
        stats[label] = {"total": float(bins.sum()), "peak": float(bins.max()),
                        "peak_force": float(result.records["peak_force"][k]), "wall": result.stats["wall_time"]}
    w, wo = stats["with"], stats["without"]
    lines = [f"shore impulse on {shore!r} of {conf.name}, with and without {args.without!r}:",
             f"{'':22}{'with':>14}{'without':>14}{'ratio':>10}",
             f"{'total impulse [N s]':22}{w['total']:14.5g}{wo['total']:14.5g}{w['total'] / max(wo['total'], 1e-30):10.3f}",
             f"{'peak bin [N s]':22}{w['peak']:14.5g}{wo['peak']:14.5g}{w['peak'] / max(wo['peak'], 1e-30):10.3f}",
             f"{'peak force [N]':22}{w['peak_force']:14.5g}{wo['peak_force']:14.5g}"
             f"{w['peak_force'] / max(wo['peak_force'], 1e-30):10.3f}",
             f"{'run wall time [s]':22}{w['wall']:14.1f}{wo['wall']:14.1f}",
             f"the {args.without} removes {100 * (1 - w['total'] / max(wo['total'], 1e-30)):.1f} % of the total "
             f"and {100 * (1 - w['peak'] / max(wo['peak'], 1e-30)):.1f} % of the peak shore impulse"]
    text = "\n".join(lines)
    (out / "comparison.txt").write_text(text + "\n")
    print(text)
    print(f"wrote {out}/(with|without)_{args.without}/(result.nc, impulse.nc, *.png) and {out / 'comparison.txt'}")
    return 0


def cmd_bench(args) -> int:
    from sphjax.bench import main as bench_main
    return bench_main(args.extra)


def cmd_list(args) -> int:
    """Print the bundled scenes and design studies, a line each."""
    from sphjax.data import CONFIG_DIR, bundled_configs, describe, is_study
    configs = bundled_configs()
    width = max(len(n) for n in configs)
    for title, want in (("scenes (sphjax run NAME)", False), ("design studies (sphjax optimize NAME)", True)):
        print(title)
        for name, path in configs.items():
            if is_study(path) == want:
                print(f"  {name:<{width}}  {describe(path)}")
    print(f"(the files are in {CONFIG_DIR})")
    return 0


# the commands that keep compiled programs on disk (bench times the compiles)
CACHED_COMMANDS = ("run", "compare", "optimize")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="sphjax", description="Differentiable SPH in JAX",
        epilog="run, compare and optimize keep XLA's compiled programs in ~/.cache/sphjax/xla "
               "(sphjax.enable_compilation_cache), so a rerun skips the compiles; "
               "SPHJAX_COMPILATION_CACHE=0 turns that off.")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run", help="run a scene config")
    p.add_argument("config", help="scene YAML file, or the name of a bundled scene (sphjax list)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config value, e.g. --set solver.dt_factor=0.2 (repeatable)")
    p.add_argument("--out", help="run directory (default: output.dir or runs/<name>)")
    p.add_argument("--force", action="store_true", help="replace an existing run directory")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    p.set_defaults(func=cmd_run)
    q = sub.add_parser("plot", help="draw a field of a finished run")
    q.add_argument("run_dir")
    q.add_argument("--field", default="pressure",
                   choices=["pressure", "velocity", "density", "neighbour_count", "viscous_force", "impulse"],
                   help="a particle field, or impulse: the shore-impulse heatmap from impulse.nc")
    q.add_argument("--time", type=float, default=None, help="simulated time of the snapshot, s (default: last)")
    q.add_argument("--animate", action="store_true", help="write a GIF (or --out x.mp4) of the whole run")
    q.add_argument("--out", default=None, help="output file")
    q.set_defaults(func=cmd_plot)
    o = sub.add_parser("optimize", help="run a gradient-based breakwater design study")
    o.add_argument("config", help="design YAML file, or the name of a bundled study (sphjax list)")
    o.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a design value")
    o.add_argument("--out", help="study directory (default runs/design_<config name>)")
    o.add_argument("--resume", action="store_true", help="continue an interrupted study from its last iteration")
    o.add_argument("--force", action="store_true", help="replace an existing study directory")
    o.add_argument("--iterations", type=int, default=None, help="override the number of iterations")
    o.add_argument("--no-progress", action="store_true", help="print a line per iteration instead of a bar")
    o.set_defaults(func=cmd_optimize)
    c = sub.add_parser("compare", help="run a scene with and without a structure and compare shore impulse")
    c.add_argument("config", help="scene YAML file or bundled scene name (must list the impulse effect)")
    c.add_argument("--without", default="breakwater", help="the solid to remove for the comparison")
    c.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a config value")
    c.add_argument("--out", help="output directory (default runs/compare_<name>)")
    c.add_argument("--force", action="store_true", help="replace an existing output directory")
    c.add_argument("--no-progress", action="store_true", help="hide the progress bars")
    c.set_defaults(func=cmd_compare)
    b = sub.add_parser("bench", help="forward particle-steps per second (sphjax bench --help)")
    b.add_argument("extra", nargs=argparse.REMAINDER, help="options passed to the benchmark")
    b.set_defaults(func=cmd_bench)
    ls = sub.add_parser("list", help="the bundled scenes and design studies")
    ls.set_defaults(func=cmd_list)
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["bench"]:
        # the benchmark parses its own options (argparse.REMAINDER cannot start with one)
        from sphjax.bench import main as bench_main
        return bench_main(argv[1:])
    args = parser.parse_args(argv)
    if args.command in CACHED_COMMANDS:
        from sphjax.xla import enable_compilation_cache
        enable_compilation_cache()
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
