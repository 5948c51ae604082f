"""A design study's optimisation loop: the objective (impulse part, material and penalty
terms) and its gradient (reverse mode or central differences), an optax chain that slides
along the budget, takes the optimiser's step and projects onto the constraints, with
``design.nc`` and a resume state written after every iteration."""
from __future__ import annotations

import functools
import json
import os
import tempfile
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import optax

from sphjax.design.constraints import (Coordinates, constraint_values, penalty, project, project_updates,
                                       slide_along_budget)
from sphjax.design.gradients import central_difference_fn
from sphjax.design.io import design_dataset, write_best
from sphjax.design.loss import loss_fn
from sphjax.design.problem import Study, material, members_mesh_of
from sphjax.driver import Reallocating
from sphjax.errors import ConfigError
from sphjax.parallel import replicated
from sphjax.post.io import write_netcdf
from sphjax.state import Status
from sphjax.xla import jit as sim_jit


def _takes_learning_rate(fn) -> bool:
    import inspect
    try:
        return callable(fn) and "learning_rate" in inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return False


def make_optimizer(conf):
    """An optax optimiser by name (any ``optax.<name>(learning_rate, **options)``), with the
    global-norm clip of ``optimizer.clip``."""
    import difflib
    import inspect
    make = getattr(optax, conf.name, None) if not conf.name.startswith("_") else None
    try:
        params = inspect.signature(make).parameters if callable(make) else {}
    except (TypeError, ValueError):
        params = {}
    if "learning_rate" not in params:
        names = [n for n in dir(optax) if not n.startswith("_") and _takes_learning_rate(getattr(optax, n))]
        near = difflib.get_close_matches(conf.name, names, n=3)
        raise ConfigError(f"optimizer.name: optax has no optimiser {conf.name!r}"
                          + (f" (did you mean {', '.join(near)}?)" if near else " (e.g. adam, sgd, lbfgs)"))
    takes_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
    unknown = [k for k in conf.options if k not in params or k == "learning_rate"] if not takes_any else []
    if unknown:
        allowed = [k for k in params if k != "learning_rate"]
        raise ConfigError(f"optimizer.options: optax.{conf.name} has no option {', '.join(map(repr, unknown))} "
                          f"(its options: {', '.join(allowed) or 'none'})")
    try:
        opt = make(learning_rate=conf.learning_rate, **conf.options)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"optimizer.options: optax.{conf.name} refused {conf.options}: {e}") from None
    if conf.clip:
        opt = optax.chain(optax.clip_by_global_norm(conf.clip), opt)
    return opt


def design_optimizer(study: Study, coords: Coordinates, params0) -> optax.GradientTransformation:
    """The study's optax chain in the optimiser's coordinates: slide along the budget while
    it binds (``constraints.slide``), the optimiser, then the step to the feasible set."""
    conf = study.config
    parts = []
    c = conf.constraints
    if c.method == "projection" and c.budget is not None and c.slide and study.scene.walls:
        parts.append(slide_along_budget(study, coords, params0))
    parts.append(make_optimizer(conf.optimizer))
    parts.append(project_updates(study, coords, params0))
    return optax.chain(*parts)


class _Objective:
    """The study's objective and its gradient, compiled for one neighbour head-room."""

    def __init__(self, study: Study, params0, capacity: float):
        conf, scene = study.config, study.scene
        sm = conf.smoothing
        self.study, self.params0 = study, params0
        name = conf.structure
        # parallel.members_axis: the ensemble members, or the finite-difference points, over the devices
        mesh = members_mesh_of(conf)
        if sm.gradient != "finite_difference" and sm.members == 1:
            mesh = None         # one rollout: nothing to spread (every device would repeat it)
        fd_mesh = mesh if sm.gradient == "finite_difference" and spread_points(conf, params0, mesh) else None
        self.loss = loss_fn(scene, conf.loss.kind, conf.loss.part, structure=name, members=sm.members,
                            sigma=sm.sigma if sm.members > 1 else 0.0, seed=sm.seed, capacity_factor=capacity,
                            with_status=True, truncate=sm.truncate, mesh=None if fd_mesh else mesh)
        # every output on every device: each process of a jax.distributed study reads them all
        jit = sim_jit if mesh is None else functools.partial(sim_jit, out_shardings=replicated(mesh))

        def impulse_term(v):
            return self.loss(params0.with_solid(name, v))

        def other_term(v):
            params = params0.with_solid(name, v)
            mat = material(scene, params, name) if scene.walls else jnp.zeros(())
            part_mat = conf.loss.material_weight * mat
            part_pen = penalty(scene, conf, params) if conf.constraints.method == "penalty" else jnp.zeros(())
            return part_mat + part_pen, (part_mat, part_pen, mat)

        def terms(v):
            """The impulse term (its value and gradient, un-normalised: the study divides
            them by the initial design's impulse, which iteration 0 measures) and the
            material and penalty terms.  smoothing.gradient = finite_difference: central
            differences of the (ensemble) impulse, exact gradients of the other terms."""
            if sm.gradient == "finite_difference":
                fd = central_difference_fn(impulse_term,
                                           {k: sm.step * (np.asarray(b.upper, float) - np.asarray(b.lower, float))
                                            for k, b in conf.variables.items()},
                                           {k: b.lower for k, b in conf.variables.items()},
                                           {k: b.upper for k, b in conf.variables.items()},
                                           valid=lambda aux: aux == 0, batch=sm.batch, mesh=fd_mesh)
                imp, _, g_imp, statuses = fd(v)
                # an overflow at any point re-allocates and repeats the whole evaluation; a
                # perturbed design whose rollout went bad otherwise (a blow-up, e.g. a gap
                # between two solids too narrow for the walls) is left out of its component's
                # difference (one-sided from the centre); a bad centre stops the study
                overflow = jnp.any(statuses == Status.NEIGHBOUR_OVERFLOW)
                status = jnp.where(overflow, np.int32(Status.NEIGHBOUR_OVERFLOW), statuses[0])
                fd_status = statuses[1:]
            else:
                (imp, status), g_imp = jax.value_and_grad(impulse_term, has_aux=True)(v)
                fd_status = jnp.zeros((0,), jnp.int32)
            (other, (part_mat, part_pen, mat)), g_other = jax.value_and_grad(other_term, has_aux=True)(v)
            return (imp, status, fd_status, g_imp), (other, part_mat, part_pen, mat, g_other)

        # a fresh closure each time: jax caches traces by function, and the trace holds the
        # neighbour buffers of the loss it was made with
        self.terms = jit(lambda v: terms(v))


def spread_points(conf, params0, mesh) -> bool:
    """Whether a finite-difference study spreads its 2 P + 1 points over the devices (True)
    or each point's ensemble members (False): whichever repeats fewer rollouts to fill the
    devices' shares (a share is padded with copies of its last entry), the members on a
    tie.  E.g. 7 points x 2 members on 2 devices: the members (7 rollouts on each device;
    the points would pad 7 to 8, 16 rollouts for 14)."""
    if mesh is None or mesh.size == 1:
        return False
    n, m = mesh.size, conf.smoothing.members
    points = 2 * sum(int(np.size(params0.solids[conf.structure][k])) for k in conf.variables) + 1
    padded_members = points * (-(-m // n) * n) if m > 1 else points * n    # one member is not spread
    padded_points = -(-points // n) * n * m
    return padded_points < padded_members


def _overflowed(status) -> bool:
    return int(status) == Status.NEIGHBOUR_OVERFLOW


def run_study(study: Study, out: Path, resume: bool = False, progress: bool = True, iterations: int | None = None,
              log=print, capacity_factor: float | None = None, write: bool = True) -> dict:
    """Run (or resume) a design study into ``out``: design.nc, best_design.yaml,
    state.npz (for --resume), summary.json.  Returns the summary dict.
    ``capacity_factor``: the neighbour buffers' first head-room (default 1.3 x the
    scene's); an overflow re-allocates them 1.5x larger and repeats the evaluation.
    ``write``: False runs the same study and writes nothing (the processes other than the
    first of a ``jax.distributed`` study; ``resume`` still reads ``out``)."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    conf, scene = study.config, study.scene
    name = conf.structure
    out = Path(out)
    if write:
        out.mkdir(parents=True, exist_ok=True)
    params0 = scene.initial_params()
    if conf.constraints.method == "projection":      # start from a feasible design
        params0 = project(scene, conf, params0)
    objective = Reallocating(lambda cap: _Objective(study, params0, cap),
                             capacity_factor or scene.config.neighbours.capacity_factor * 1.3, log=log)
    vars_ = {k: params0.solids[name][k] for k in conf.variables}
    coords = Coordinates.of(conf, vars_)
    opt = design_optimizer(study, coords, params0)
    u = coords.to_u(vars_)
    opt_state = opt.init(u)
    n_iter = iterations or conf.iterations
    history, start = [], 0
    state_file = out / "state.npz"
    if resume:
        if not state_file.is_file():
            raise ConfigError(f"--resume: no {state_file} to resume from")
        saved = np.load(state_file, allow_pickle=False)
        history = json.loads(str(saved["history"]))
        leaves, treedef = jax.tree.flatten(opt_state)
        opt_state = jax.tree.unflatten(treedef, [jnp.asarray(saved[f"opt_{i}"]) for i in range(len(leaves))])
        vars_ = {k: jnp.asarray(saved[f"var_{k}"], params0.solids[name][k].dtype) for k in conf.variables}
        u = coords.to_u(vars_)
        start = len(history)
        log(f"resuming {out} at iteration {start}")

    impulse0 = history[0]["impulse"] if history else None     # None: iteration 0 measures it
    cols = [TextColumn("iter {task.completed}/{task.total}"), BarColumn(),
            TextColumn("loss {task.fields[loss]:.5g}  |g| {task.fields[gnorm]:.3g}  {task.fields[sec]:.1f} s/iter"),
            TimeRemainingColumn()]
    with Progress(*cols, disable=not progress) as bar:
        task = bar.add_task("design", total=n_iter, completed=start, loss=float("nan"), gnorm=float("nan"), sec=0.0)
        for it in range(start, n_iter):
            t0 = time.perf_counter()
            (imp, status, fd_status, g_imp), (other, p_mat, p_pen, mat, g_other) = objective.run(
                lambda fn: jax.block_until_ready(fn.terms(vars_)), lambda r: _overflowed(r[0][1]))
            if impulse0 is None:
                impulse0 = float(imp)
                log(f"initial design: shore impulse {impulse0:.5g} N s (iteration 0, "
                    f"{time.perf_counter() - t0:.1f} s incl. compile)")
            # the loss: the impulse over the initial design's (loss.normalise), plus the
            # material and penalty terms
            ref = max(abs(impulse0), 1e-12) if conf.loss.normalise else 1.0
            p_imp = imp / jnp.asarray(ref, imp.dtype)
            loss = p_imp + other
            grad = jax.tree.map(lambda a, b: a / jnp.asarray(ref, a.dtype) + b, g_imp, g_other)
            gnorm = float(optax.tree.norm(grad))
            params = params0.with_solid(name, vars_)
            cons = {k: float(v) for k, v in constraint_values(scene, conf, params).items()}
            rec = {"loss": float(loss), "impulse": float(imp), "status": int(status),
                   "parts": {"impulse": float(p_imp), "material": float(p_mat), "penalty": float(p_pen)},
                   "material": float(mat), "grad_norm": gnorm,
                   "params": {k: np.asarray(v).tolist() for k, v in vars_.items()},
                   "grad": {k: np.asarray(g).tolist() for k, g in grad.items()},
                   "constraints": cons}
            dropped = [int(c) for c in np.asarray(fd_status) if int(c)]
            if dropped:
                rec["fd_dropped"] = len(dropped)
                log(f"iteration {it}: {len(dropped)} of {np.asarray(fd_status).size} finite-difference points "
                    f"went bad ({Status.describe(int(np.bitwise_or.reduce(dropped)))}); their components "
                    f"use one-sided differences")
            if int(status) or not np.isfinite(gnorm):
                if not history:      # nothing to keep, and no impulse to normalise a resumed study by
                    raise RuntimeError(f"the initial design's rollout is not clean ({Status.describe(int(status))}, "
                                       f"|g| = {gnorm:g}); no iteration was recorded")
                rec["wall_time"] = time.perf_counter() - t0
                history.append(rec)
                if write:
                    _save(out, history, conf, vars_, opt_state, scene)
                raise RuntimeError(f"iteration {it}: the rollout went bad ({Status.describe(int(status))}, "
                                   f"|g| = {gnorm:g}); design.nc keeps the iterations up to it")
            upd, opt_state = opt.update(coords.gradient(grad), opt_state, u)
            u = optax.apply_updates(u, upd)
            rec["wall_time"] = time.perf_counter() - t0
            history.append(rec)
            vars_ = coords.to_v(u)
            if write:
                _save(out, history, conf, vars_, opt_state, scene)
            bar.update(task, completed=it + 1, loss=float(loss), gnorm=gnorm, sec=rec["wall_time"])
            if not progress:
                log(f"iter {it:3d}  loss {float(loss):.5g}  impulse {float(imp):.5g} N s  |g| {gnorm:.3g}  "
                    f"{rec['wall_time']:.1f} s")
    best = min(range(len(history)), key=lambda i: history[i]["loss"])
    best_vars = {k: np.asarray(history[best]["params"][k]) for k in conf.variables}
    if write:
        write_best(study, out, best_vars)
    summary = {"iterations": len(history), "initial_impulse": history[0]["impulse"],
               "best_iteration": best, "best_impulse": history[best]["impulse"],
               "ratio": history[best]["impulse"] / history[0]["impulse"] if history[0]["impulse"] else float("nan"),
               "best_params": {k: v.tolist() for k, v in best_vars.items()}}
    if write:
        (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def _save(out, history, conf, vars_, opt_state, scene=None):
    """design.nc and the resume state, each written atomically."""
    write_netcdf(design_dataset(history, conf, scene), out / "design.nc")
    leaves = jax.tree.leaves(opt_state)
    arrays = {f"opt_{i}": np.asarray(a) for i, a in enumerate(leaves)}
    arrays.update({f"var_{k}": np.asarray(v) for k, v in vars_.items()})
    fd, tmp = tempfile.mkstemp(suffix=".npz", dir=out)
    os.close(fd)
    try:
        np.savez(tmp, history=np.asarray(json.dumps(history)), **arrays)
        os.replace(tmp, out / "state.npz")
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
