"""Make the bundled 3D coast sphjax/data/bay_coast.stl: a bay with a sloping beach between
two headlands, 2.4 m (x, cross-shore) by 1.2 m (y, alongshore), as a watertight solid.

Ground height z(x, y), m (the still-water level of configs/tsunami_coast_3d.yaml is 0.1 m):
  * a flat bed at z = 0 offshore, x < 1.1 m;
  * a plane beach of slope 1:6 from the toe at x = 1.1 m (shoreline at 1.7 m) to z = 0.22 m
    at the back, x = 2.4 m;
  * two headlands along the sides (y < 0.25 m and y > 0.95 m), ridges 0.2 m high (above the
    water) from x = 0.9 m onshore, blended into the bed over 0.1 m in x and y, so the bay's
    mouth is 0.7 m wide at x ~ 1 m.
The solid runs from z = -0.05 m (its base) up to the ground; the top surface is a grid of
0.05 m cells, closed by side walls and a flat base.

Usage:  python experiments/make_bay_coast.py [--out sphjax/data/bay_coast.stl]
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import trimesh

ROOT = Path(__file__).resolve().parents[1]
LX, LY, BASE, CELL = 2.4, 1.2, -0.05, 0.05


def smoothstep(u):
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def ground(x, y):
    """Ground height z(x, y) in m."""
    beach = np.clip((x - 1.1) / 6.0, 0.0, None)
    side = np.maximum(smoothstep((0.25 - y) / 0.1 + 1.0), smoothstep((y - 0.95) / 0.1 + 1.0))
    head = 0.2 * side * smoothstep((x - 0.9) / 0.1 + 1.0)
    return np.maximum(beach, head)


def heightfield_solid(xs, ys, z, base):
    """Watertight solid between the surface z[i, j] over (xs[i], ys[j]) and a flat base."""
    nx, ny = z.shape
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    top = np.stack([gx.ravel(), gy.ravel(), z.ravel()], -1)
    bottom = top.copy()
    bottom[:, 2] = base
    verts = np.concatenate([top, bottom])
    idx = np.arange(nx * ny).reshape(nx, ny)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    faces = [np.stack([a, b, c], -1), np.stack([a, c, d], -1)]                       # top, facing +z
    off = nx * ny
    faces += [np.stack([a + off, c + off, b + off], -1), np.stack([a + off, d + off, c + off], -1)]  # base, -z
    ring = np.concatenate([idx[:, 0], idx[-1, 1:], idx[-2::-1, -1], idx[0, -2:0:-1]])   # boundary loop
    p, q = ring, np.roll(ring, -1)
    faces += [np.stack([p, p + off, q], -1), np.stack([q, p + off, q + off], -1)]
    mesh = trimesh.Trimesh(verts, np.concatenate(faces), process=True)
    trimesh.repair.fix_normals(mesh)
    return mesh


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "sphjax" / "data" / "bay_coast.stl"))
    args = ap.parse_args(argv)
    xs = np.linspace(0.0, LX, int(round(LX / CELL)) + 1)
    ys = np.linspace(0.0, LY, int(round(LY / CELL)) + 1)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    mesh = heightfield_solid(xs, ys, ground(gx, gy), BASE)
    assert mesh.is_watertight and mesh.volume > 0, "the coast solid must be watertight"
    mesh.export(args.out)
    print(f"wrote {args.out}: {len(mesh.faces)} triangles, bounds {mesh.bounds.tolist()}, "
          f"volume {mesh.volume:.4f} m^3")


if __name__ == "__main__":
    main()
