"""Command line: ``sphjax run``, ``compare``, ``optimize``, ``plot``, ``export``, ``bench`` and ``list``.

A CONFIG is a YAML file or the name of a bundled scene or design study (``sphjax list``)."""
from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

import yaml

from sphjax.argtypes import positive_int


def _out_dir(args, conf) -> Path:
    if args.out is not None:
        return Path(args.out) if args.out.strip() else args.out
    if conf.output.dir:
        return Path(conf.output.dir)
    return Path("runs") / conf.name


def _config_text(conf) -> str:
    return yaml.safe_dump(conf.model_dump(mode="json"), sort_keys=False)


def _differences(a: dict, b: dict, path: str = "") -> list[str]:
    """Key paths where two raw configs differ."""
    out = []
    for k in sorted(set(a) | set(b)):
        p = f"{path}.{k}" if path else str(k)
        x, y = a.get(k), b.get(k)
        if isinstance(x, dict) and isinstance(y, dict):
            out += _differences(x, y, p)
        elif x != y:
            out.append(p)
    return out


def cmd_run(args) -> int:
    from sphjax.config import ConfigError, load_config, parse_config, read_yaml
    from sphjax.rundir import RunFolder, check_out
    from sphjax.scene import build_scene

    import time
    t_cmd = time.perf_counter()
    try:
        conf = load_config(args.config, args.set)
        out = check_out(args.resume if args.resume else _out_dir(args, conf), force=args.force,
                        resume=bool(args.resume))
        folder = RunFolder(out, every=args.checkpoint_every)
        if args.resume:
            if not folder.has_checkpoint():
                raise ConfigError(f"--resume {str(out)!r}: nothing to resume (no checkpoint.npz: the run is "
                                  "finished, or it stopped before its first frame)")
            saved = parse_config(read_yaml(out / "config.yaml"), source=str(out / "config.yaml"))
            diff = _differences(saved.model_dump(mode="json"), conf.model_dump(mode="json"))
            if diff:
                raise ConfigError(f"--resume {str(out)!r}: {args.config} (with --set) differs from the run's "
                                  f"config.yaml at {', '.join(diff[:5])}; resume with the run's own config")
        scene = build_scene(conf, max_nodes=_max_nodes(args))
        check_size(scene, args)
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    for note in scene.notes:
        print(note)
    print(f"scene {scene.name}: {scene.n_particles} particles, dt = {scene.dt:.4g} s, "
          f"{scene.n_frames} frames x {scene.steps_per_frame} steps -> {out}")
    if not args.resume:
        folder.create(_config_text(conf))
    from sphjax._clock import IMPORT_STARTED
    timing = {"import": t_cmd - IMPORT_STARTED, "scene": time.perf_counter() - t_cmd, "started": IMPORT_STARTED}
    result, code = _run_into(scene, folder, progress=not args.no_progress, resume=bool(args.resume),
                             command=args.config, timing=timing)
    if code == 130:
        return code
    print(result.summary())
    print(f"wrote {out / 'result.nc'}" + (f" and {out / 'impulse.nc'}" if result.records else ""))
    return code


#: the largest run `sphjax run` starts without --allow-large (overridable: --max-particles, --max-steps)
MAX_PARTICLES = 20_000_000
MAX_STEPS = 10_000_000
BYTES_PER_PARTICLE = {2: 2_000, 3: 12_000}      # host + device memory of a run, measured order of magnitude


def _max_nodes(args) -> int | None:
    """The lattice-node limit of scene building: 10 x the particle limit (None with --allow-large)."""
    if getattr(args, "allow_large", False):
        return None
    return 10 * (getattr(args, "max_particles", None) or MAX_PARTICLES)


def check_size(scene, args) -> None:
    """Refuse a run too large for this machine before anything is allocated: more particles or
    steps than the limits (``--max-particles``, ``--max-steps``), or more memory than is free;
    ``--allow-large`` lifts all three."""
    from sphjax.errors import ConfigError
    if getattr(args, "allow_large", False):
        return
    n, steps = scene.n_particles, scene.n_frames * scene.steps_per_frame
    max_n = getattr(args, "max_particles", None) or MAX_PARTICLES
    max_steps = getattr(args, "max_steps", None) or MAX_STEPS
    if n > max_n:
        raise ConfigError(f"particles.spacing = {scene.spacing:g} m gives {n:,} particles, above the limit "
                          f"{max_n:,} (--max-particles N or --allow-large to run it anyway)")
    if steps > max_steps:
        conf = scene.config
        why = ""
        if "viscosity.laminar" in conf.effects and conf.material.viscosity > 0:
            from sphjax.integrate import VISCOUS_MAX
            viscous = VISCOUS_MAX * scene.smoothing_length ** 2 / conf.material.viscosity
            if viscous <= scene.dt_limit * (1 + 1e-9):
                why = (f", set by the viscous limit {VISCOUS_MAX:g} h^2 / nu of material.viscosity = "
                       f"{conf.material.viscosity:g} m^2/s")
        raise ConfigError(f"{steps:,} steps (dt = {scene.dt:.3g} s{why}, to solver.t_end = {conf.solver.t_end:g} s) "
                          f"is above the limit {max_steps:,} (--max-steps N or --allow-large to run it anyway)")
    need = n * BYTES_PER_PARTICLE[scene.dim]
    free = _free_memory()
    if free is not None and need > free:
        raise ConfigError(f"{n:,} particles need about {need / 2**30:.1f} GiB, more than the {free / 2**30:.1f} GiB "
                          "free (--allow-large to run it anyway)")


def _free_memory() -> int | None:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


def cmd_plot(args) -> int:
    from sphjax.config import ConfigError
    from sphjax.post.plot import animate, impulse_heatmap, inundation_map, snapshot
    try:
        if args.field == "inundation":
            out = inundation_map(args.run_dir, args.out)
            print(f"wrote {out}")
            return 0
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


def cmd_export(args) -> int:
    from sphjax.config import ConfigError
    from sphjax.post.vtk import export_vtk
    try:
        fields = None if args.fields is None else args.fields.split(",")
        done = export_vtk(args.run_dir, args.out, force=args.force, every=args.every, fields=fields)
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    for note in done.notes:
        print(note)
    bodies = f", {len(done.bodies)} body surface series" if done.bodies else ""
    print(f"wrote {done.pvd} ({len(done.frames)} frames) and {len(done.solids)} solid surface(s){bodies} "
          f"in {done.folder}")
    return 0


def cmd_optimize(args) -> int:
    from sphjax import design
    from sphjax.config import ConfigError
    from sphjax.rundir import check_out, is_run_dir, mark
    first = True                    # the process that writes (every process runs the study)
    if args.distributed:
        from sphjax.parallel import initialize_distributed
        try:
            index, count = initialize_distributed()
        except ValueError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        first = index == 0
    say = print if first else (lambda *a, **k: None)
    try:
        if args.iterations is not None and args.iterations < 1:
            raise ConfigError(f"--iterations {args.iterations}: give at least 1")
        axis = args.members_axis or ("devices" if args.distributed else None)    # --distributed spreads
        overrides = list(args.set) + ([f"parallel.members_axis={axis}"] if axis else [])
        study = design.load_study(args.config, overrides, max_nodes=_max_nodes(args))
        design.make_optimizer(study.config.optimizer)          # a misspelt optimiser is bad input
        target = Path(args.out) if args.out is not None and args.out.strip() else (
            args.out if args.out is not None else Path(f"runs/design_{study.path.stem}"))
        if first:
            out = check_out(target, force=args.force and not args.resume,
                            resume=args.resume and Path(target).exists(), kind="study")
        else:
            out = Path(target)
        if args.resume and not (out / "state.npz").is_file():
            raise ConfigError(f"--resume: no {out / 'state.npz'} to resume from")
        check_size(study.scene, args)
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if first:
        if out.exists() and not args.resume:                 # a sphjax study folder, replaced with --force
            shutil.rmtree(out)
        out.mkdir(parents=True, exist_ok=True)
        if not is_run_dir(out):
            mark(out, "study")
    s = study.scene
    if args.distributed:
        import jax
        say(f"distributed: {jax.process_count()} processes, {jax.device_count()} devices in all; "
            "process 0 writes")
    say(f"design study {study.path.name}: scene {s.name}, {s.n_particles} particles, "
          f"{s.n_frames * s.steps_per_frame} steps per rollout, structure {study.config.structure!r}, "
          f"variables {', '.join(study.config.variables)}, {study.config.smoothing.members} ensemble member(s), "
          f"{study.config.smoothing.gradient.replace('_', ' ')} gradient")
    mesh = design.members_mesh_of(study.config)
    if mesh is not None:
        sm = study.config.smoothing
        import numpy as np

        from sphjax.design.study import spread_points
        p0 = s.initial_params()
        n_points = 2 * sum(int(np.size(p0.solids[study.config.structure][k])) for k in study.config.variables) + 1
        what = (f"{n_points} finite-difference points" if sm.gradient == "finite_difference"
                and spread_points(study.config, p0, mesh) else f"{sm.members} ensemble member(s) of each rollout")
        if sm.gradient != "finite_difference" and sm.members == 1:
            say("parallel: a pathwise gradient of one rollout has nothing to spread; it runs on one device")
        else:
            say(f"parallel: the {what} spread over {mesh.size} {mesh.devices.flat[0].platform} device(s) "
                f"(parallel.members_axis = devices)")
    try:
        summary = design.run_study(study, out, resume=args.resume, progress=first and not args.no_progress,
                                   iterations=args.iterations, write=first, log=say)
    except (RuntimeError, ConfigError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 3
    if not first:
        return 0
    fig = design.comparison_figure(study, summary, out / "impulse_comparison.png")
    print(f"shore impulse: initial {summary['initial_impulse']:.5g} N s, best {summary['best_impulse']:.5g} N s "
          f"(iteration {summary['best_iteration']}, ratio {summary['ratio']:.3f})")
    print(f"best design: {summary['best_params']}")
    print(f"wrote {out / 'design.nc'}, {out / 'best_design.yaml'} and {fig}")
    return 0


def _run_into(scene, folder, progress: bool, resume: bool = False, command: str = "CONFIG", timing: dict | None = None,
              **run_kwargs):
    """Run a scene into its :class:`~sphjax.rundir.RunFolder` (result.nc, impulse.nc, config.yaml,
    summary.txt), streaming frames and checkpoints as it goes; returns (result, exit code): 0,
    3 (unstable: the frames up to the last good one are kept), 130 (interrupted: the frames so
    far are kept and the run can be resumed).

    ``timing``: the times spent before (s: "import", "scene", and "started", the perf_counter
    the total counts from); the summary then gives the split of the whole command's time."""
    import signal
    import time

    from sphjax.errors import SimulationUnstable
    from sphjax.post.io import write_netcdf
    from sphjax.runner import run

    def to_interrupt(signum, frame):
        raise KeyboardInterrupt

    code = 0
    previous = signal.signal(signal.SIGTERM, to_interrupt)
    try:
        result = run(scene, progress=progress, folder=folder, resume=resume, **run_kwargs)
    except SimulationUnstable as e:
        print(f"error: {e}", file=sys.stderr)
        result, code = e.result, 3
    finally:
        signal.signal(signal.SIGTERM, previous)
    out = folder.path
    t_out = time.perf_counter()
    write_netcdf(result.to_xarray(), out / "result.nc")
    imp = result.impulse_dataset()
    if imp is not None:
        write_netcdf(imp, out / "impulse.nc")
    if timing is not None:
        st = result.stats
        result.stats["timing"] = {
            **{k: v for k, v in timing.items() if k != "started"},
            "setup": st.get("setup_time", 0.0), "still_water": st.get("still_water_time", 0.0),
            "compile": st["compile_time"], "stepping": st["wall_time"],
            "overflow": st.get("overflow_time", 0.0) + st.get("reallocation_time", 0.0),
            # the frames and checkpoints streamed into the folder during the run, then the files
            "output": time.perf_counter() - t_out + max(st.get("run_time", 0.0) - st["compile_time"] - st["wall_time"]
                                                        - st.get("overflow_time", 0.0) - st.get("reallocation_time", 0.0), 0.0),
            "total": time.perf_counter() - timing["started"]}
    (out / "summary.txt").write_text(result.summary() + "\n")
    if result.interrupted:
        t = float(result.frames["time"][-1])
        print(f"interrupted: the frames up to t = {t:.5g} s are in {out / 'result.nc'}; continue with "
              f"sphjax run {command} --resume {out}", file=sys.stderr)
        return result, 130
    if code == 0:
        folder.clean()
        (out / "checkpoint.npz").unlink(missing_ok=True)
    return result, code


def cmd_compare(args) -> int:
    """Run an ensemble of a scene with and without a structure and compare its loads, run-up
    and inundation (sphjax.post.compare)."""
    import numpy as np

    from sphjax.config import ConfigError, load_config
    from sphjax.observers import impulse
    from sphjax.post import compare
    from sphjax.post.io import write_netcdf
    from sphjax.post.plot import impulse_heatmap, inundation_map, snapshot
    from sphjax.rundir import RunFolder, check_out, mark
    from sphjax.runner import still_water_load
    from sphjax.scene import build_scene
    from sphjax.settle import settled_scene
    from sphjax.simulate import build
    try:
        conf = load_config(args.config, args.set)
        names = [s.name for s in conf.solids]
        if args.without not in names:
            raise ConfigError(f"--without {args.without!r}: the scene has no solid of that name (solids: "
                              f"{', '.join(names) or 'none'})")
        if "impulse" not in conf.effects:
            raise ConfigError(f"{args.config}: effects: the comparison needs the 'impulse' effect")
        if args.members < 1 or args.members > 64:
            raise ConfigError(f"--members {args.members}: give 1 to 64")
        if not (0.0 <= args.jitter <= 0.5) or (args.members > 1 and args.jitter == 0):
            raise ConfigError(f"--jitter {args.jitter:g}: give a jitter in (0, 0.5] lattice spacings for an ensemble")
        target = Path(args.out) if args.out is not None and args.out.strip() else (
            args.out if args.out is not None else Path(f"runs/compare_{conf.name}"))
        out = check_out(target, force=args.force, kind="comparison")
        labels = (f"with_{args.without}", f"without_{args.without}")
        scenes = {labels[0]: build_scene(conf, max_nodes=_max_nodes(args)),
                  labels[1]: build_scene(compare.without(conf, args.without), max_nodes=_max_nodes(args))}
        for scene in scenes.values():
            check_size(scene, args)
        shore = impulse.shore_name(scenes[labels[0]])
    except (ConfigError, KeyError) as e:
        print(f"error: {e}".replace("error: 'impulse.shore", "error: impulse.shore").rstrip("'"), file=sys.stderr)
        return 2
    if out.exists():                                     # a sphjax folder, replaced with --force
        shutil.rmtree(out)
    out.mkdir(parents=True)
    mark(out, "comparison")
    members = {}
    bins = {}
    seeds = [args.seed + k for k in range(args.members)]
    for label, scene in scenes.items():
        for note in scene.notes:
            print(note)
        scene = settled_scene(scene, progress=not args.no_progress)
        sim = build(scene)
        print(f"[{label}] {scene.n_particles} particles, dt = {scene.dt:.4g} s, up to "
              f"{scene.n_frames * scene.steps_per_frame} steps, {args.members} member(s)")
        still = still_water_load(scene, progress=not args.no_progress)
        if still is not None:
            print(f"[{label}] still-water load from a {still['duration']:g} s run at rest ({still['wall_time']:.1f} s)")
        members[label], bins[label] = [], []
        for k, seed in enumerate(seeds):
            run_dir = out / label / f"member_{k}" if args.members > 1 else out / label
            folder = RunFolder(run_dir)
            folder.create(_config_text(scene.config))
            jitter = (args.jitter, seed) if args.members > 1 else None
            result, code = _run_into(scene, folder, progress=not args.no_progress, jitter=jitter, still_water=still,
                                     sim=sim)
            print(f"[{label} member {k}] " + result.summary().replace("\n", f"\n[{label} member {k}] ")
                  if args.members > 1 else result.summary())
            if code:
                return code
            members[label].append(compare.member_measures(scene, result, shore))
            kpart = impulse.part_index(scene, shore)
            nb = impulse.layout(scene)[kpart].n_bins
            bins[label].append(np.asarray(result.records["dynamic_normal_impulse"][kpart][:nb], float))
            if k == 0:
                impulse_heatmap(run_dir, shore)
                if result.observations.get("inundation"):
                    inundation_map(run_dir)
                t_peak = float(result.records["peak_dynamic_force_time"][kpart])
                for field in ("pressure", "velocity"):
                    snapshot(run_dir, field, time=t_peak)
                snapshot(run_dir, "neighbour_count")
    text, rows = compare.report(args.without, labels, members, scenes[labels[0]].dim, shore)
    header = (f"{conf.name}: the loads on {shore!r} (the shore), with and without {args.without!r}, "
              f"{args.members} member(s) each" + (f" (lattices jittered by {args.jitter:g} dx, seeds {seeds[0]}-"
                                                  f"{seeds[-1]})" if args.members > 1 else ""))
    text = header + "\n" + text
    (out / "comparison.txt").write_text(text + "\n")
    s0 = scenes[labels[0]]
    kpart = impulse.part_index(s0, shore)
    grid = impulse.layout(s0)[kpart]
    centres = grid.centres(0)
    ds = compare.dataset(args.without, labels, members, rows, s0.dim, args.jitter if args.members > 1 else 0.0, seeds,
                         bins={lab: (centres, np.array(v)) for lab, v in bins.items()},
                         command="sphjax compare " + " ".join(sys.argv[2:]) if len(sys.argv) > 2 else None)
    write_netcdf(ds, out / "comparison.nc")
    plan = (grid.centres(0), grid.centres(1)) if len(grid.axes) == 2 else None
    fig = compare.figure(ds, args.without, shore, out / "comparison.png", s0.dim, plan=plan)
    print(text)
    print(f"wrote {out}/{labels[0]}, {out}/{labels[1]} (result.nc, impulse.nc, *.png per run), {out / 'comparison.txt'}, "
          f"{out / 'comparison.nc'} and {fig}")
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


def _size_options(p):
    p.add_argument("--max-particles", type=positive_int, default=None, metavar="N",
                   help=f"refuse scenes of more particles (default {MAX_PARTICLES:,})")
    p.add_argument("--max-steps", type=positive_int, default=None, metavar="N",
                   help=f"refuse runs of more steps (default {MAX_STEPS:,})")
    p.add_argument("--allow-large", action="store_true",
                   help="run whatever the particle count, step count and free memory")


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
    p.add_argument("--force", action="store_true", help="replace an existing run directory (one sphjax wrote)")
    p.add_argument("--resume", metavar="RUN_DIR", help="continue an interrupted run from its last checkpoint")
    p.add_argument("--checkpoint-every", type=positive_int, default=1, metavar="N",
                   help="checkpoint the run every N chunks of frames (default 1: every chunk)")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    _size_options(p)
    p.set_defaults(func=cmd_run)
    q = sub.add_parser("plot", help="draw a field of a finished run")
    q.add_argument("run_dir")
    q.add_argument("--field", default="pressure",
                   choices=["pressure", "velocity", "density", "neighbour_count", "viscous_force", "impulse",
                            "inundation"],
                   help="a particle field; impulse: the shore-impulse heatmap (dynamic where recorded); "
                        "inundation: the inundation record (depth, speed, h U^2, run-up) from impulse.nc")
    q.add_argument("--time", type=float, default=None, help="simulated time of the snapshot, s (default: last)")
    q.add_argument("--animate", action="store_true", help="write a GIF (or --out x.mp4) of the whole run")
    q.add_argument("--out", default=None, help="output file")
    q.set_defaults(func=cmd_plot)
    e = sub.add_parser("export", help="write a finished run as VTK files for ParaView")
    e.add_argument("run_dir")
    e.add_argument("--format", default="vtk", choices=["vtk"], help="output format (only vtk for now)")
    e.add_argument("--out", default=None, help="export folder (default RUN_DIR/vtk)")
    e.add_argument("--force", action="store_true", help="replace an earlier export in that folder")
    e.add_argument("--every", type=positive_int, default=1, metavar="N", help="export every N-th frame")
    e.add_argument("--fields", default=None, metavar="A,B", help="particle fields to write (default: all)")
    e.set_defaults(func=cmd_export)
    o = sub.add_parser("optimize", help="run a gradient-based breakwater design study")
    o.add_argument("config", help="design YAML file, or the name of a bundled study (sphjax list)")
    o.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a design value")
    o.add_argument("--out", help="study directory (default runs/design_<config name>)")
    o.add_argument("--resume", action="store_true", help="continue an interrupted study from its last iteration")
    o.add_argument("--force", action="store_true", help="replace an existing study directory")
    o.add_argument("--iterations", type=int, default=None, help="override the number of iterations")
    o.add_argument("--no-progress", action="store_true", help="print a line per iteration instead of a bar")
    o.add_argument("--distributed", action="store_true",
                   help="one of several processes (hosts) of one study: jax.distributed with "
                        "JAX_COORDINATOR_ADDRESS, JAX_NUM_PROCESSES and JAX_PROCESS_ID (or a detected "
                        "cluster); every process runs the study over all their devices, process 0 writes")
    o.add_argument("--members-axis", choices=["none", "devices"], default=None,
                   help="devices: spread the finite-difference points (or the ensemble members) over every "
                        "device (parallel.members_axis; on a CPU make N devices with "
                        "XLA_FLAGS=--xla_force_host_platform_device_count=N)")
    _size_options(o)
    o.set_defaults(func=cmd_optimize)
    c = sub.add_parser("compare", help="run a scene with and without a structure and compare shore impulse")
    c.add_argument("config", help="scene YAML file or bundled scene name (must list the impulse effect)")
    c.add_argument("--without", default="breakwater", help="the solid to remove for the comparison")
    c.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a config value")
    c.add_argument("--out", help="output directory (default runs/compare_<name>)")
    c.add_argument("--members", type=int, default=4, help="ensemble members per variant (default 4)")
    c.add_argument("--jitter", type=float, default=0.05,
                   help="initial-lattice jitter of the members, lattice spacings (default 0.05)")
    c.add_argument("--seed", type=int, default=0, help="seed of the first member (default 0)")
    c.add_argument("--force", action="store_true", help="replace an existing output directory")
    c.add_argument("--no-progress", action="store_true", help="hide the progress bars")
    _size_options(c)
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
    try:
        return args.func(args)
    except KeyboardInterrupt:             # before a run started (a run handles its own interrupt)
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
