"""The LP grid against jax-md's cell lists, side by side: binning and a whole neighbour-list
build on the benchmark's dam breaks (the particles as a moving flow leaves them).

For each case the script times, in interleaved rounds within one process (medians):

* ``binning``: sphjax's cell binning (the sort of a packed cell key and the cell starts,
  :class:`sphjax.neighbors.cells.CellGrid`) against jax-md's ``partition.cell_list`` update
  (a hash argsort and a scatter into (cells, capacity) buffers);
* ``build``: sphjax's whole rebuild (binning, candidate ranges, compaction into half rows
  and a spill list: ``NeighbourSystem.update(force=True)``) against jax-md's
  ``partition.neighbor_list`` update in its ``Dense`` and ``OrderedSparse`` (i < j pairs)
  formats, with the same cutoff + skin and a free space (``space.free``) on the walled box.

The pair sets are checked to be the same (every pair within cutoff + skin) before timing.
jax-md is not a dependency of sphjax: ``pip install jax-md`` to run this.

    python experiments/neighbours/run.py [--cases 2d:20000,2d:80000,3d:50000] [--repeats 7]
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

OUT = Path(__file__).resolve().parent / "out"


def moved_state(dim: int, n: int, steps: int = 200):
    """The benchmark's dam break (``sphjax bench``'s scene) after ``steps`` steps of flow."""
    from sphjax.bench import scaled_scene
    from sphjax.simulate import build
    scene, _ = scaled_scene(dim, n, steps=steps)
    sim = build(scene)
    params, state, nbrs = sim.init(capacity_factor=1.5)
    state, nbrs, _ = sim.jit(sim.frame_fn)(params, state, nbrs, sim.init_records())
    return scene, sim, state, nbrs


def timed(fn, *args):
    t0 = time.perf_counter()
    jax.block_until_ready(fn(*args))
    return time.perf_counter() - t0


def case(dim: int, n: int, repeats: int) -> dict:
    from jax_md import partition, space
    scene, sim, state, nbrs = moved_state(dim, n)
    ns = sim.neighbours
    grid = ns.cells
    x = state.position
    origin = jnp.asarray(ns.origin, x.dtype)
    box = np.asarray(ns.box, float)
    xs = x - origin                                  # jax-md wants positions in [0, box)

    # binning
    def ours_binning(x):
        order = grid.order(x)
        _, key = grid.cells(x[order])
        return order, grid.starts(key)

    cl = partition.cell_list(jnp.asarray(box, x.dtype), ns.radius)
    cell = cl.allocate(xs)
    ours_bin = jax.jit(ours_binning)
    md_bin = jax.jit(lambda p: cl.update(p, cell).id_buffer)

    # whole builds
    ours_build = jax.jit(lambda st, nb: ns.update(st, nb, force=True)[1].j)
    disp, _ = space.free()
    builds = {"sphjax (half rows + spill)": (ours_build, (state, nbrs))}
    for fmt in ("Dense", "OrderedSparse"):
        nl = partition.neighbor_list(disp, jnp.asarray(box, x.dtype), ns.cutoff, dr_threshold=ns.skin,
                                     capacity_multiplier=1.25, format=getattr(partition.NeighborListFormat, fmt),
                                     disable_cell_list=False)
        allocated = nl.allocate(xs)
        # a reference far away, so that every update rebuilds (as ``force=True`` does for ours)
        stale = dataclasses.replace(allocated, reference_position=allocated.reference_position + 10.0 * float(box.max()))
        builds[f"jax-md neighbor_list ({fmt})"] = (jax.jit(lambda p, a=stale, nl=nl: nl.update(p, a).idx), (xs,))
        if fmt == "OrderedSparse":
            idx = np.asarray(nl.update(xs, allocated).idx)
            got = {(int(a), int(b)) for a, b in idx.T if a < x.shape[0] and b < x.shape[0]}
            rebuilt = dataclasses.replace(ns, reorder=False).update(state, nbrs, force=True)[1]
            ref = _pairs(ns, rebuilt)
            # the same pairs within cutoff + skin of the same positions, but for pairs at the
            # radius to float32 rounding (the two compute |x_i - x_j| from differently shifted x)
            odd = got ^ ref
            xn = np.asarray(x, float)
            r = np.array([np.linalg.norm(xn[a] - xn[b]) for a, b in odd])
            assert np.all(np.abs(r / ns.radius - 1) < 1e-5), f"pair sets differ: {len(got)} against {len(ref)}"
            print(f"  {len(ref)} pairs; {len(odd)} at the radius to round-off differ")

    fns = {"binning": {"sphjax (sorted key, cell starts)": (ours_bin, (x,)), "jax-md cell_list": (md_bin, (xs,))},
           "build": builds}
    for group in fns.values():                      # compile and warm up
        for fn, args in group.values():
            timed(fn, *args)
    times = {g: {k: [] for k in group} for g, group in fns.items()}
    for _ in range(repeats):
        for g, group in fns.items():
            for k, (fn, args) in group.items():
                times[g][k].append(timed(fn, *args))
    return {"case": f"{dim}D dam break", "particles": int(x.shape[0]),
            "median_ms": {g: {k: 1e3 * statistics.median(v) for k, v in group.items()} for g, group in times.items()}}


def _pairs(ns, nbrs):
    j, m = np.asarray(nbrs.j), np.asarray(nbrs.mask)
    out = {tuple(sorted((a, int(j[a, k])))) for a, k in zip(*np.nonzero(m))}
    si, sj, sm = (np.asarray(a) for a in (nbrs.spill_i, nbrs.spill_j, nbrs.spill_mask))
    return out | {tuple(sorted((int(a), int(b)))) for a, b in zip(si[sm], sj[sm])}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", default="2d:20000,2d:80000,3d:50000")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--json", default=str(OUT / "neighbours.json"))
    args = ap.parse_args(argv)
    from sphjax.bench import environment, parse_cases
    print(f"neighbour builds: {environment()}")
    rows = []
    for dim, n in parse_cases(args.cases):
        r = case(dim, n, args.repeats)
        rows.append(r)
        print(f"\n{r['case']}, {r['particles']} particles (median of {args.repeats}, ms):")
        for g, group in r["median_ms"].items():
            for k, v in group.items():
                print(f"  {g:8s} {k:36s} {v:9.2f}")
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps({"environment": environment(), "command": " ".join(sys.argv),
                                           "date": time.strftime("%Y-%m-%d"), "results": rows}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
