"""The MJCF (MuJoCo's XML model) of a scene's bodies and of what they can touch.

:func:`model_xml` writes one ``<mujoco>`` model per scene: the domain's faces as planes, the
fixed solids the engine has contacts for (boxes, spheres, cylinders as prisms, capsules,
planes), the coast's ground as a height field, and each body with its joints (slides along
its free axes, a hinge or a ball joint), its inertia, its contact softness and its mooring
lines as pull-only tendons.  Coordinates as in :mod:`sphjax.bodies.engine`: a 2D scene's
plane (x, y) is MuJoCo's (x, z).
"""
from __future__ import annotations

import numpy as np

#: the engine's largest step, s: a fluid step longer than this is taken in equal substeps
#: (measured: a box and a cylinder dropped on a floor and a block came to rest at 0.2 ms steps
#: and kept bouncing at 1 ms, with the one-iteration solver; tests/test_bodies.py)
ENGINE_DT_MAX = 2.5e-4


def substeps(scene) -> int:
    """How many engine steps make one fluid step of ``scene`` (dt / ENGINE_DT_MAX, rounded up)."""
    return max(1, int(np.ceil(scene.dt / ENGINE_DT_MAX - 1e-9)))


#: MJX's constraint solver: one Newton iteration per call (``iterations 1``; the engine's
#: :func:`sphjax.bodies.engine.engine_step` calls it NEWTON_ITERATIONS times) and its
#: line-search steps
SOLVER_ITERATIONS = 1
LINE_SEARCH_ITERATIONS = 4
#: the coast's height field takes every HFIELD_EVERY-th column of its SDF grid: MJX collides
#: a body with a patch of the field as wide as the body, prism by prism, every step
HFIELD_EVERY = 1



def to_mj(v, dim):
    """A scene vector (D,) as MuJoCo's (3,): 2D (x, y) -> (x, 0, y)."""
    v = [float(a) for a in v]
    return v if dim == 3 else [v[0], 0.0, v[1]]


def _v(v) -> str:
    return " ".join(repr(float(a)) for a in v)


def _solid_geom(solid, dim) -> str | None:
    """The MJCF geom of a fixed solid the bodies can touch, or None for a shape the engine
    has no contact for (a mound, a crest profile: they still meet the bodies through the
    water).  2D solids are 1 m deep like the bodies."""
    shape, p = solid.shape, solid.shape.params()
    if shape.type in ("box", "rounded_box"):       # a rounded box's contacts: its box
        hs = np.asarray(p["half_size"], float)
        size = _v([hs[0], 0.5, hs[1]]) if dim == 2 else _v(hs)
        return f'<geom name="{solid.name}" type="box" pos="{_v(to_mj(p["center"], dim))}" size="{size}"/>'
    if shape.type == "sphere":      # a disc in 2D: a sphere meets the bodies in their plane alike
        return f'<geom name="{solid.name}" type="sphere" pos="{_v(to_mj(p["center"], dim))}" size="{shape.radius!r}"/>'
    if shape.type == "cylinder":    # a rectangle in 2D
        c = to_mj(p["center"], dim)
        if dim == 2:
            return f'<geom name="{solid.name}" type="box" pos="{_v(c)}" size="{_v([shape.radius, 0.5, shape.half_height])}"/>'
        return (f'<geom name="{solid.name}" type="mesh" mesh="{solid.name}.prism" pos="{_v(c)}"/>',
                _prism_mesh(f"{solid.name}.prism", shape.radius, shape.half_height))
    if shape.type == "capsule":
        return (f'<geom name="{solid.name}" type="capsule" fromto="{_v(to_mj(p["a"], dim))} {_v(to_mj(p["b"], dim))}" '
                f'size="{shape.radius!r}"/>')
    if shape.type == "halfspace":   # the solid lies below the plane: its free side is along the normal
        return (f'<geom name="{solid.name}" type="plane" size="0 0 1" pos="{_v(to_mj(p["point"], dim))}" '
                f'zaxis="{_v(to_mj(p["normal"], dim))}"/>')
    return None


def surface_heights(grid) -> np.ndarray:
    """The ground's elevation (m) over each column of a coast's sampled SDF (its last axis
    is up): the highest crossing from inside (negative) to outside, linear between nodes;
    a column with no solid takes the grid's bottom.  (nx,) in 2D, (nx, ny) in 3D."""
    v = np.asarray(grid.values, float)
    nz = v.shape[-1]
    z0, dz = float(grid.origin[-1]), float(grid.spacing[-1])
    inside = v < 0
    # the last inside node of each column, counted from the top
    top = nz - 1 - np.argmax(inside[..., ::-1], axis=-1)
    has = inside.any(axis=-1)
    k = np.clip(top, 0, nz - 2)
    lo = np.take_along_axis(v, k[..., None], axis=-1)[..., 0]
    hi = np.take_along_axis(v, (k + 1)[..., None], axis=-1)[..., 0]
    frac = np.where(hi > lo, -lo / np.where(hi > lo, hi - lo, 1.0), 0.0)
    z = z0 + dz * (k + np.clip(frac, 0.0, 1.0))
    full = top >= nz - 1                        # solid to the top of the grid
    z = np.where(full, z0 + dz * (nz - 1), z)
    return np.where(has, z, z0)


def _hfield(name: str, grid, dim, every: int = 1) -> tuple[str, str, np.ndarray]:
    """The MJCF asset and geom of a coast as a height field, and its data (nrow x ncol,
    normalised to [0, 1]), from every ``every``-th column of the coast's grid (the last
    column kept); a 2D coast is 1 m deep like the bodies."""
    z = surface_heights(grid)
    n = z.shape[0]
    cols = np.arange(0, n, every)
    ncol = len(cols)
    if dim == 2:
        x = float(grid.origin[0]) + float(grid.spacing[0]) * np.arange(n)
        xs = np.linspace(x[0], x[-1], ncol)
        z2 = np.stack([np.interp(xs, x, z)] * 2)     # rows along y, columns along x
        sx = (x[-1] - x[0]) / max(ncol - 1, 1)
    else:
        rows = np.arange(0, z.shape[1], every)
        z2 = z[np.ix_(cols, rows)].T
        sx = float(grid.spacing[0]) * every
    base = float(grid.origin[-1])
    top = max(float(z2.max()), base + 1e-6)
    span = top - base
    nrow, ncol = z2.shape
    rx = 0.5 * sx * (ncol - 1)
    ry = 0.5 if dim == 2 else 0.5 * float(grid.spacing[1]) * every * (nrow - 1)
    cx = float(grid.origin[0]) + rx
    cy = 0.0 if dim == 2 else float(grid.origin[1]) + ry
    asset = f'<hfield name="{name}" nrow="{nrow}" ncol="{ncol}" size="{_v([rx, ry, span, 0.1 * span + 1e-3])}"/>'
    geom = f'<geom name="{name}" type="hfield" hfield="{name}" pos="{_v([cx, cy, base])}"/>'
    return asset, geom, ((z2 - base) / span).astype(np.float32)


#: sides of the prism that stands for a cylinder in the engine (MJX has no cylinder contacts
#: with boxes or height fields; it has them for convex meshes)
PRISM_SIDES = 24


def _prism_mesh(name: str, radius: float, half_height: float) -> str:
    """The MJCF asset of a convex prism of PRISM_SIDES sides with a vertical cylinder's
    cross-section area (its corners 0.6 % outside the radius, its flats 0.5 % inside)."""
    a = np.linspace(0.0, 2.0 * np.pi, PRISM_SIDES, endpoint=False)
    rr = radius * np.sqrt(2.0 * np.pi / (PRISM_SIDES * np.sin(2.0 * np.pi / PRISM_SIDES)))
    verts = [[rr * np.cos(t), rr * np.sin(t), z] for z in (-half_height, half_height) for t in a]
    return f'<mesh name="{name}" vertex="{_v(np.asarray(verts).reshape(-1))}"/>'


def _inertial_cylinder(body) -> str:
    """A 3D cylinder body's exact mass and inertia (its engine shape is a prism)."""
    r, hh = body.shape.radius, body.shape.half_height
    mass = body.mass if body.mass is not None else body.density * np.pi * r * r * 2.0 * hh
    ixx = mass * (3.0 * r * r + (2.0 * hh) ** 2) / 12.0
    izz = 0.5 * mass * r * r
    return f'<inertial pos="0 0 0" mass="{mass!r}" diaginertia="{ixx!r} {ixx!r} {izz!r}"/>'


#: most vertices of a mesh body's convex hull in the engine (MJX's convex-mesh contacts cost
#: grows with them)
MESH_HULL_VERTICES = 64


def _body_mesh(name: str, mesh, origin) -> str:
    """The MJCF asset of a mesh body's triangles about its origin (MuJoCo collides their
    convex hull, of at most MESH_HULL_VERTICES vertices)."""
    verts = np.asarray(mesh.vertices, float) - np.asarray(origin, float)
    return (f'<mesh name="{name}" vertex="{_v(verts.reshape(-1))}" '
            f'face="{" ".join(str(int(i)) for i in np.asarray(mesh.faces).reshape(-1))}" '
            f'maxhullvert="{MESH_HULL_VERTICES}"/>')


def _inertial_mesh(body) -> str:
    """A mesh body's mass and inertia tensor about its centre of volume (its origin), from
    the closed mesh itself (trimesh), not from the engine's convex hull."""
    mesh = body.shape.mesh()
    mass = body.mass if body.mass is not None else body.density * float(mesh.volume)
    i = np.asarray(mesh.moment_inertia, float) * (mass / float(mesh.mass))
    full = [i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]
    return f'<inertial pos="0 0 0" mass="{mass!r}" fullinertia="{_v(full)}"/>'


def _inertial_2d(body) -> str:
    """A 2D body's mass and inertia (1 m deep; the in-plane rotation is about MuJoCo's y)."""
    shape = body.shape
    if shape.type == "box":
        w, h = (2.0 * np.asarray(shape.params()["half_size"], float)).tolist()
        area, second = w * h, (w * w + h * h) / 12.0
    else:                           # a disc
        area, second = np.pi * shape.radius ** 2, 0.5 * shape.radius ** 2
    mass = body.mass if body.mass is not None else body.density * area
    i = mass * second
    return f'<inertial pos="0 0 0" mass="{mass!r}" diaginertia="{i!r} {i!r} {i!r}"/>'


def mooring_length(m) -> float:
    """A mooring line's unstretched length, m (default: anchor to fairlead at the start)."""
    return float(m.length) if m.length is not None else float(np.linalg.norm(np.subtract(m.fairlead, m.anchor)))


def model_xml(scene) -> tuple[str, list, list, list]:
    """The MJCF of a scene's bodies and what they can touch (the domain's faces, the fixed
    solids, the coast as a height field), each body's degrees of freedom in joint order, the
    solids left without contact, and each height field's (name, data)."""
    conf, dim = scene.config, scene.dim
    g = to_mj(scene.gravity, dim)
    lines = [f'<mujoco model="{conf.name}">',
             f'<option timestep="{scene.dt / substeps(scene)!r}" gravity="{_v(g)}" '
             f'iterations="{SOLVER_ITERATIONS}" ls_iterations="{LINE_SEARCH_ITERATIONS}"/>',
             "<worldbody>"]
    lower, upper = scene.lower, scene.upper
    for ax in range(dim):
        if scene.periodic[ax]:
            continue
        for value, sign in ((lower[ax], 1.0), (upper[ax], -1.0)):
            if ax == 0 and sign > 0 and scene.wavemaker is not None:
                continue            # the moving paddle is no contact of the engine's (through the water only)
            point = [0.0] * dim
            point[ax] = value
            normal = [0.0] * dim
            normal[ax] = sign
            side = "lower" if sign > 0 else "upper"        # named as the impulse record names the faces
            lines.append(f'<geom name="domain.{side}.{ax}" type="plane" size="0 0 1" pos="{_v(to_mj(point, dim))}" '
                         f'zaxis="{_v(to_mj(normal, dim))}"/>')
    untouched, meshes = [], []
    for solid in conf.solids:
        geom = _solid_geom(solid, dim)
        if geom is None:
            untouched.append(solid.name)
        elif isinstance(geom, tuple):
            lines.append(geom[0])
            meshes.append(geom[1])
        else:
            lines.append(geom)
    fields = []
    for name, grid in scene.grids.items():      # the coast: its ground as a height field
        asset, geom, data = _hfield(name, grid, dim, HFIELD_EVERY)
        lines.append(geom)
        fields.append((name, asset, data))

    dofs = []
    for b in conf.bodies:
        c = np.asarray(b.shape.params()["center"], float)
        lines.append(f'<body name="{b.name}" pos="{_v(to_mj(c, dim))}">')
        free = b.dofs(dim)
        axes = ("x", "y") if dim == 2 else ("x", "y", "z")
        mine = []
        for k, name in enumerate(axes):
            if name in free:
                a = to_mj([1.0 if j == k else 0.0 for j in range(dim)], dim)
                lines.append(f'<joint name="{b.name}.{name}" type="slide" axis="{_v(a)}"/>')
                mine.append(("slide", k))
        if b.hinge is not None:        # about the pivot (body frame = scene frame at the start)
            at = _v(to_mj(np.asarray(b.hinge.point, float) - c, dim))
            axis = "0 -1 0" if dim == 2 else _v(b.hinge.axis)
            lines.append(f'<joint name="{b.name}.rotation" type="hinge" axis="{axis}" pos="{at}"/>')
            mine.append(("hinge", None))
        elif "rotation" in free:
            if dim == 2:
                lines.append(f'<joint name="{b.name}.rotation" type="hinge" axis="0 -1 0"/>')
                mine.append(("hinge", None))
            else:
                lines.append(f'<joint name="{b.name}.rotation" type="ball"/>')
                mine.append(("ball", None))
        if dim == 2:
            lines.append(_inertial_2d(b))
            weight = 'density="0"'
        else:
            weight = f'density="{b.density!r}"' if b.density is not None else f'mass="{b.mass!r}"'
        shape = b.shape
        soft = ""
        if b.contact is not None:      # its own contact softness, used against everything of priority 0
            soft = f' solref="{b.contact.time_constant!r} {b.contact.damping_ratio!r}" priority="1"'
        if shape.type == "box":
            # in 2D the box's depth only matters to its contacts (its mass and inertia are
            # given per metre): as deep as it is wide, so that MJX's height-field collision
            # (a patch of the field as wide as the geom's bounding sphere) stays small
            hs = np.asarray(shape.params()["half_size"], float)
            size = _v([hs[0], max(hs), hs[1]]) if dim == 2 else _v(hs)
            lines.append(f'<geom name="{b.name}" type="box" size="{size}" {weight}{soft}/>')
        elif shape.type == "sphere":   # a disc in 2D: a sphere has its contacts in the plane
            lines.append(f'<geom name="{b.name}" type="sphere" size="{shape.radius!r}" {weight}{soft}/>')
        elif shape.type == "mesh":     # its convex hull in the engine, its mass and inertia the mesh's own
            lines.append(_inertial_mesh(b))
            lines.append(f'<geom name="{b.name}" type="mesh" mesh="{b.name}.mesh" density="0"{soft}/>')
            meshes.append(_body_mesh(f"{b.name}.mesh", shape.mesh(), c))
        else:                          # cylinder (3D), its axis the last coordinate like the SDF's: a prism
            lines.append(_inertial_cylinder(b))
            lines.append(f'<geom name="{b.name}" type="mesh" mesh="{b.name}.prism" density="0"{soft}/>')
            meshes.append(_prism_mesh(f"{b.name}.prism", shape.radius, shape.half_height))
        for j, m in enumerate(b.moorings):
            lines.append(f'<site name="{b.name}.mooring.{j}.fairlead" '
                         f'pos="{_v(to_mj(np.asarray(m.fairlead, float) - c, dim))}"/>')
        lines.append("</body>")
        dofs.append(mine)
    tendons = []
    for b in conf.bodies:
        for j, m in enumerate(b.moorings):
            name = f"{b.name}.mooring.{j}"
            lines.append(f'<site name="{name}.anchor" pos="{_v(to_mj(m.anchor, dim))}"/>')
            # springlength "0 L": MJX's pull-only cable, slack below L
            tendons.append(f'<spatial name="{name}" stiffness="{m.stiffness!r}" damping="{m.damping!r}" '
                           f'springlength="0 {mooring_length(m)!r}"><site site="{name}.anchor"/>'
                           f'<site site="{name}.fairlead"/></spatial>')
    if fields or meshes:
        lines.insert(2, "<asset>" + "".join(a for _, a, _ in fields) + "".join(meshes) + "</asset>")
    lines += ["</worldbody>"]
    if tendons:
        lines += ["<tendon>", *tendons, "</tendon>"]
    lines += ["</mujoco>"]
    return "\n".join(lines), dofs, untouched, [(n, d) for n, _, d in fields]


def uncontacted(conf) -> list:
    """The fixed solids of a scene the engine has no contact for (its bodies meet them through
    the water only): mounds and crest profiles."""
    return [s.name for s in conf.solids if _solid_geom(s, conf.dim) is None]


def contact_parts(scene) -> list:
    """What the engine books each body's contact forces against, by name: the domain's
    faces (``domain.lower.1``, ..., as the impulse record names them; not the wavemaker's),
    each fixed solid it has a contact for, each coast (its height field) and each body."""
    conf, dim = scene.config, scene.dim
    faces = [f"domain.{side}.{ax}" for ax in range(dim) if not scene.periodic[ax]
             for side in ("lower", "upper") if not (ax == 0 and side == "lower" and scene.wavemaker is not None)]
    return (faces + [s.name for s in conf.solids if _solid_geom(s, dim) is not None] + list(scene.grids)
            + [b.name for b in conf.bodies])
