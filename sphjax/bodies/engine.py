"""The coupling of the fluid step with MuJoCo MJX, the rigid-body engine.

Per step (:meth:`sphjax.simulate.Simulation.step_fn`): the bodies advance one dt in MJX
under their weight, their contacts and the fluid's force and torque from the previous
evaluation (:meth:`RigidBodies.advance`); their new poses go into ``Params.moving``
(:meth:`RigidBodies.poses`), where the walls read them; after the rate evaluation the
fluid's new force and torque on each body are the reaction of its wall terms
(:meth:`RigidBodies.reaction`).  The bodies' state is ``ParticleState.bodies``.

Coordinates: 3D scenes are MuJoCo's own (z up when gravity is along -z).  A 2D scene's
plane (x, y) is MuJoCo's (x, z); a body moves in the plane (slide joints along x and z, a
hinge about -y, so that a positive angle turns x towards y); its mass, inertia, forces and
torques are per metre of depth (its MuJoCo geom is only as deep as it is wide: the depth
matters to its contacts only).

Why MJX: it is MuJoCo's own JAX port (pure, jittable, vmappable functions of a model and a
state), with plane, box, sphere, capsule, convex-mesh and height-field contacts (cylinders
are written as prisms: MJX has no cylinder-box contact); Brax's generalized pipeline runs
on it.  One body costs ~20 microseconds a step on this project's 2-core CPU
(docs/bodies.md).  Its constraint solver takes NEWTON_ITERATIONS Newton iterations, unrolled
(:func:`engine_step`): MJX's own ``iterations > 1`` runs them in a ``while_loop``, which reverse
mode cannot differentiate, and one alone let simultaneous contacts of different bodies disturb
each other's forces.
"""
from __future__ import annotations

import contextlib
import dataclasses
import io

import jax
import jax.numpy as jnp
import numpy as np

from sphjax.effects.walls.geometry import minimum_image

#: the engine's largest step, s: a fluid step longer than this is taken in equal substeps
#: (measured: a box and a cylinder dropped on a floor and a block came to rest at 0.2 ms steps
#: and kept bouncing at 1 ms, with the one-iteration solver; tests/test_bodies.py)
ENGINE_DT_MAX = 2.5e-4


def substeps(scene) -> int:
    """How many engine steps make one fluid step of ``scene`` (dt / ENGINE_DT_MAX, rounded up)."""
    return max(1, int(np.ceil(scene.dt / ENGINE_DT_MAX - 1e-9)))


#: Newton iterations and line-search steps of MJX's constraint solver (see the module docstring):
#: MJX runs one per call (``iterations 1``), :func:`engine_step` calls it NEWTON_ITERATIONS
#: times (measured: with one, a box landing beside a box that lands harder, or one with a
#: stiffer contact, got a peak contact force 39 % or 2.2x too high; tests/test_bodies.py)
SOLVER_ITERATIONS = 1
NEWTON_ITERATIONS = 3
LINE_SEARCH_ITERATIONS = 4
#: the coast's height field takes every HFIELD_EVERY-th column of its SDF grid: MJX collides
#: a body with a patch of the field as wide as the body, prism by prism, every step
HFIELD_EVERY = 1


def _mjx():
    """MuJoCo and MJX, imported when a scene has bodies (MJX prints two lines about its
    optional Warp backend on import; they are swallowed)."""
    with contextlib.redirect_stdout(io.StringIO()):
        import mujoco
        from mujoco import mjx
    return mujoco, mjx


def _to_mj(v, dim):
    """A scene vector (D,) as MuJoCo's (3,): 2D (x, y) -> (x, 0, y)."""
    v = [float(a) for a in v]
    return v if dim == 3 else [v[0], 0.0, v[1]]


@dataclasses.dataclass(frozen=True)
class BodyLayout:
    """Where one body's degrees of freedom sit in MJX's qpos and qvel.

    ``translation``: (scene axis, qpos index, qvel index) of each free slide; ``rotation``:
    the hinge's (qpos, qvel) index in 2D, the ball joint's first qpos (quaternion w, x, y,
    z) and qvel (angular velocity in the body frame) index in 3D, or None when held.
    ``pivot``: a hinged body's pivot (D,) in the scene frame (None without a hinge); ``axis``:
    a 3D hinge's unit axis (then ``rotation`` is its angle's index)."""
    name: str
    wall: int
    mj_body: int
    origin: tuple
    translation: tuple
    rotation: tuple | None
    pivot: tuple | None = None
    axis: tuple | None = None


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
        return f'<geom name="{solid.name}" type="box" pos="{_v(_to_mj(p["center"], dim))}" size="{size}"/>'
    if shape.type == "sphere":      # a disc in 2D: a sphere meets the bodies in their plane alike
        return f'<geom name="{solid.name}" type="sphere" pos="{_v(_to_mj(p["center"], dim))}" size="{shape.radius!r}"/>'
    if shape.type == "cylinder":    # a rectangle in 2D
        c = _to_mj(p["center"], dim)
        if dim == 2:
            return f'<geom name="{solid.name}" type="box" pos="{_v(c)}" size="{_v([shape.radius, 0.5, shape.half_height])}"/>'
        return (f'<geom name="{solid.name}" type="mesh" mesh="{solid.name}.prism" pos="{_v(c)}"/>',
                _prism_mesh(f"{solid.name}.prism", shape.radius, shape.half_height))
    if shape.type == "capsule":
        return (f'<geom name="{solid.name}" type="capsule" fromto="{_v(_to_mj(p["a"], dim))} {_v(_to_mj(p["b"], dim))}" '
                f'size="{shape.radius!r}"/>')
    if shape.type == "halfspace":   # the solid lies below the plane: its free side is along the normal
        return (f'<geom name="{solid.name}" type="plane" size="0 0 1" pos="{_v(_to_mj(p["point"], dim))}" '
                f'zaxis="{_v(_to_mj(p["normal"], dim))}"/>')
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


def _model_xml(scene) -> tuple[str, list, list, list]:
    """The MJCF of a scene's bodies and what they can touch (the domain's faces, the fixed
    solids, the coast as a height field), each body's degrees of freedom in joint order, the
    solids left without contact, and each height field's (name, data)."""
    conf, dim = scene.config, scene.dim
    g = _to_mj(scene.gravity, dim)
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
            lines.append(f'<geom type="plane" size="0 0 1" pos="{_v(_to_mj(point, dim))}" zaxis="{_v(_to_mj(normal, dim))}"/>')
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
        lines.append(f'<body name="{b.name}" pos="{_v(_to_mj(c, dim))}">')
        free = b.dofs(dim)
        axes = ("x", "y") if dim == 2 else ("x", "y", "z")
        mine = []
        for k, name in enumerate(axes):
            if name in free:
                a = _to_mj([1.0 if j == k else 0.0 for j in range(dim)], dim)
                lines.append(f'<joint name="{b.name}.{name}" type="slide" axis="{_v(a)}"/>')
                mine.append(("slide", k))
        if b.hinge is not None:        # about the pivot (body frame = scene frame at the start)
            at = _v(_to_mj(np.asarray(b.hinge.point, float) - c, dim))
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
            weight += soft
        if shape.type == "box":
            # in 2D the box's depth only matters to its contacts (its mass and inertia are
            # given per metre): as deep as it is wide, so that MJX's height-field collision
            # (a patch of the field as wide as the geom's bounding sphere) stays small
            hs = np.asarray(shape.params()["half_size"], float)
            size = _v([hs[0], max(hs), hs[1]]) if dim == 2 else _v(hs)
            lines.append(f'<geom name="{b.name}" type="box" size="{size}" {weight}/>')
        elif shape.type == "sphere":   # a disc in 2D: a sphere has its contacts in the plane
            lines.append(f'<geom name="{b.name}" type="sphere" size="{shape.radius!r}" {weight}/>')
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
                         f'pos="{_v(_to_mj(np.asarray(m.fairlead, float) - c, dim))}"/>')
        lines.append("</body>")
        dofs.append(mine)
    tendons = []
    for b in conf.bodies:
        for j, m in enumerate(b.moorings):
            name = f"{b.name}.mooring.{j}"
            lines.append(f'<site name="{name}.anchor" pos="{_v(_to_mj(m.anchor, dim))}"/>')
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


@dataclasses.dataclass(frozen=True, eq=False)
class RigidBodies:
    """MJX's model of a scene's bodies and the functions the step calls (module docstring).

    Attributes:
      scene: the scene.  model: the ``mujoco.MjModel`` (host); ``mjx_model`` and
        ``data0`` its MJX model and initial data.  layouts: one :class:`BodyLayout` per
        body, in the order of ``scene.config.bodies``.  untouched: the fixed solids the
        bodies have no contact with (mounds and crest profiles; the coast is not in the
        engine either): the bodies meet them through the water only.  moorings: (body
        name, line index in its ``moorings``, MuJoCo tendon id) of every mooring line.
    """

    scene: object
    model: object
    mjx_model: object
    data0: object
    layouts: tuple
    untouched: tuple = ()
    moorings: tuple = ()

    @property
    def names(self) -> tuple:
        return tuple(b.name for b in self.layouts)

    @property
    def walls(self) -> tuple:
        """The bodies' indices in ``scene.walls``."""
        return tuple(b.wall for b in self.layouts)

    @property
    def torque_size(self) -> int:
        return 1 if self.scene.dim == 2 else 3

    # ------------------------------------------------------------ state
    def init_state(self, dtype) -> dict:
        """The bodies' state at t = 0: MJX's ``qpos``, ``qvel`` and ``qacc_warmstart`` (its
        solver's starting point, the last step's accelerations); the fluid's ``force``
        (R, D), N, and ``torque`` (R, 1 | 3), N m, on each body (zero until the first
        evaluation); the engine's ``contact_force`` (R, D), N, on each body in the last step
        (contacts with the other bodies, the solids and the domain's faces, along its free
        translations), and the largest contact force so far, ``peak_contact_force`` (R,) N,
        with the time of the step it came in, ``peak_contact_time`` (R,) s; with mooring lines,
        each line's ``mooring_tension`` (M,) N in the last step and its running peak
        ``peak_mooring_tension`` (M,) with its time ``peak_mooring_time`` (M,) s."""
        qpos = np.asarray(self.model.qpos0, dtype).copy()
        qvel = np.zeros(self.model.nv, dtype)
        for lay, b in zip(self.layouts, self.scene.config.bodies):
            v = b.velocity or [0.0] * self.scene.dim
            for ax, _, iv in lay.translation:
                qvel[iv] = v[ax]
            if lay.rotation is not None:
                w = b.angular_velocity
                if self.scene.dim == 2:
                    qvel[lay.rotation[1]] = float(w)
                elif lay.axis is not None:                  # a 3D hinge: the spin about its axis
                    qvel[lay.rotation[1]] = float(np.dot(w, lay.axis)) if isinstance(w, list) else 0.0
                else:
                    qvel[lay.rotation[1]:lay.rotation[1] + 3] = w if isinstance(w, list) else [0.0, 0.0, 0.0]
        r = len(self.layouts)
        out = {"qpos": qpos, "qvel": qvel, "force": np.zeros((r, self.scene.dim), dtype),
               "torque": np.zeros((r, self.torque_size), dtype),
               "qacc_warmstart": np.zeros(self.model.nv, dtype),
               "contact_force": np.zeros((r, self.scene.dim), dtype),
               "peak_contact_force": np.zeros((r,), dtype), "peak_contact_time": np.zeros((r,), dtype)}
        if self.moorings:      # the pretension at the start: k x stretch (the lines at rest)
            start = np.array([b.moorings[j].stiffness * max(0.0, float(np.linalg.norm(np.subtract(
                b.moorings[j].fairlead, b.moorings[j].anchor))) - mooring_length(b.moorings[j]))
                for b in self.scene.config.bodies for j in range(len(b.moorings))], dtype)
            out.update({"mooring_tension": start, "peak_mooring_tension": start.copy(),
                        "peak_mooring_time": np.zeros((len(start),), dtype)})
        return out

    def poses(self, bodies: dict) -> dict:
        """Each body's pose, name -> {``origin`` c (D,) m, ``rotation`` R (D, D) (columns: the
        body's axes in the scene frame), ``velocity`` v (D,) m/s, ``angular_velocity`` omega
        ((1,) in 2D, (3,) in 3D, rad/s, in the scene frame)}, and in 2D the ``angle`` (rad,
        counter-clockwise, not wrapped)."""
        qpos, qvel = bodies["qpos"], bodies["qvel"]
        dim, dtype = self.scene.dim, qpos.dtype
        out = {}
        for lay in self.layouts:
            origin = jnp.asarray(lay.origin, dtype)
            vel = jnp.zeros((dim,), dtype)
            for ax, iq, iv in lay.translation:
                origin = origin.at[ax].add(qpos[iq])
                vel = vel.at[ax].set(qvel[iv])
            if dim == 2:
                angle = qpos[lay.rotation[0]] if lay.rotation else jnp.zeros((), dtype)
                omega = qvel[lay.rotation[1]][None] if lay.rotation else jnp.zeros((1,), dtype)
                c, s = jnp.cos(angle), jnp.sin(angle)
                rot = jnp.stack([jnp.stack([c, -s]), jnp.stack([s, c])])
            elif lay.axis is not None:                  # a 3D hinge: its angle about a fixed axis
                iq, iv = lay.rotation
                a = jnp.asarray(lay.axis, dtype)
                rot = axis_angle_matrix(a, qpos[iq])
                omega = a * qvel[iv]
            elif lay.rotation:
                iq, iv = lay.rotation
                rot = quaternion_matrix(qpos[iq:iq + 4])
                omega = rot @ qvel[iv:iv + 3]
            else:
                rot, omega = jnp.eye(3, dtype=dtype), jnp.zeros((3,), dtype)
            if lay.pivot is not None:                   # turning about the pivot, not the origin
                pivot = jnp.asarray(lay.pivot, dtype)
                arm = rot @ (jnp.asarray(lay.origin, dtype) - pivot)           # pivot -> origin
                origin = pivot + arm
                vel = (omega[0] * jnp.stack([-arm[1], arm[0]]) if dim == 2 else jnp.cross(omega, arm))
            out[lay.name] = {"origin": origin, "rotation": rot, "velocity": vel, "angular_velocity": omega}
            if dim == 2:   # the hinge's angle, continuous through full turns
                out[lay.name]["angle"] = angle
        return out

    # ------------------------------------------------------------ the step
    def advance(self, bodies: dict, time) -> dict:
        """The bodies one dt on, the step from ``time`` (s): MJX's step under gravity,
        contacts and the stored fluid ``force`` and ``torque`` (applied at each body's centre
        of mass); the contact forces of the step and their running peaks."""
        if self.model.nv == 0:       # every body held (free: []): nothing moves (MJX cannot step no DoFs)
            return bodies
        dim = self.scene.dim
        dtype = bodies["qpos"].dtype
        f, t = bodies["force"], bodies["torque"]
        xfrc = jnp.zeros((self.model.nbody, 6), self.data0.qpos.dtype)
        for k, lay in enumerate(self.layouts):
            if dim == 2:
                row = jnp.stack([f[k, 0], 0.0 * f[k, 0], f[k, 1], 0.0 * t[k, 0], -t[k, 0], 0.0 * t[k, 0]])
            else:
                row = jnp.concatenate([f[k], t[k]])
            xfrc = xfrc.at[lay.mj_body].set(row.astype(xfrc.dtype))
        _, mjx = _mjx()
        d = self.data0.replace(qpos=bodies["qpos"].astype(xfrc.dtype), qvel=bodies["qvel"].astype(xfrc.dtype),
                               qacc_warmstart=bodies["qacc_warmstart"].astype(xfrc.dtype), xfrc_applied=xfrc)

        def contact_of(d):
            return jnp.stack([jnp.zeros((dim,), dtype).at[jnp.asarray([ax for ax, _, _ in lay.translation], int)].set(
                d.qfrc_constraint[jnp.asarray([iv for _, _, iv in lay.translation], int)].astype(dtype))
                if lay.translation else jnp.zeros((dim,), dtype) for lay in self.layouts])

        ids = jnp.asarray([t for _, _, t in self.moorings], int)

        def tension_of(d):       # the lines' tension in the step just taken (at its start's pose)
            if not self.moorings:
                return jnp.zeros((0,), dtype)
            from mujoco.mjx._src import passive
            return -passive.cable(self.mjx_model, d)[0][ids].astype(dtype)

        n = substeps(self.scene)
        if n == 1:
            d = engine_step(self.mjx_model, d)
            contact = contact_of(d)
            size = jnp.sqrt(jnp.sum(contact * contact, axis=1))
            tension = peak_tension = tension_of(d)
        else:         # the water's force held over the substeps; the contact force their mean, its peak their largest
            def sub(c, _):
                d = engine_step(self.mjx_model, c)
                f = contact_of(d)
                return d, (f, jnp.sqrt(jnp.sum(f * f, axis=1)), tension_of(d))
            d, (forces, sizes, tensions) = jax.lax.scan(sub, d, None, length=n)
            contact, size = jnp.mean(forces, axis=0), jnp.max(sizes, axis=0)
            tension, peak_tension = jnp.mean(tensions, axis=0), jnp.max(tensions, axis=0)
        higher = size > bodies["peak_contact_force"]
        out = {**bodies, "qpos": d.qpos.astype(dtype), "qvel": d.qvel.astype(dtype), "contact_force": contact,
               "qacc_warmstart": d.qacc_warmstart.astype(dtype),
               "peak_contact_force": jnp.where(higher, size, bodies["peak_contact_force"]),
               "peak_contact_time": jnp.where(higher, jnp.asarray(time, dtype), bodies["peak_contact_time"])}
        if self.moorings:
            taut = peak_tension > bodies["peak_mooring_tension"]
            out.update({"mooring_tension": tension,
                        "peak_mooring_tension": jnp.where(taut, peak_tension, bodies["peak_mooring_tension"]),
                        "peak_mooring_time": jnp.where(taut, jnp.asarray(time, dtype), bodies["peak_mooring_time"])})
        return out

    def reaction(self, params, aux, position, mass) -> dict:
        """The fluid's ``force`` (R, D), N, and ``torque`` (R, 1 | 3), N m, about each body's
        origin: minus the wall terms each particle feels from the body, its share of the
        walls' unsplit term (given, like the impulse record does, to each particle's nearest
        wall), acting where the particle's normal meets the body's surface."""
        walls = self.walls
        d, n = aux.walls
        acc = aux.wall_body_acceleration(walls)                                # (N, R, D)
        nearest = jnp.argmin(d, axis=1)
        own = (nearest[:, None] == jnp.asarray(walls)[None, :]).astype(acc.dtype)
        acc = acc + own[..., None] * aux.wall_unsplit_acceleration[:, None, :]
        f = -mass[:, None, None] * acc                                         # (N, R, D) on the bodies
        idx = jnp.asarray(walls)
        contact = position[:, None, :] - d[:, idx, None] * n[:, idx]
        origin = jnp.stack([params.moving[name]["origin"].astype(position.dtype) for name in self.names])
        r = minimum_image(self.scene, contact - origin[None])
        if self.scene.dim == 2:
            torque = jnp.sum(r[..., 0] * f[..., 1] - r[..., 1] * f[..., 0], axis=0)[:, None]
        else:
            torque = jnp.sum(jnp.cross(r, f), axis=0)
        return {"force": jnp.sum(f, axis=0), "torque": torque}

    # ------------------------------------------------------------ outputs
    def frame_record(self, bodies: dict) -> dict:
        """The bodies' part of a frame: ``body_origin`` and ``body_velocity`` (R, D),
        ``body_rotation`` (R, D, D), ``body_angular_velocity`` (R, 1 | 3), and the fluid's
        ``body_force`` (R, D) and ``body_torque`` (R, 1 | 3) on them; the engine's
        ``body_contact_force`` (R, D) of the last step and the running peak
        ``body_peak_contact_force`` (R,) with its time ``body_peak_contact_time`` (R,); with
        mooring lines, ``mooring_tension`` (M,) and the running ``mooring_peak_tension`` (M,)
        with its time ``mooring_peak_time`` (M,)."""
        poses = self.poses(bodies)
        stack = lambda k: jnp.stack([poses[n][k] for n in self.names])
        return {"body_origin": stack("origin"), "body_velocity": stack("velocity"),
                "body_rotation": stack("rotation"), "body_angular_velocity": stack("angular_velocity"),
                **({"body_angle": stack("angle")} if self.scene.dim == 2 else {}),
                "body_force": bodies["force"], "body_torque": bodies["torque"],
                "body_contact_force": bodies["contact_force"], "body_peak_contact_force": bodies["peak_contact_force"],
                "body_peak_contact_time": bodies["peak_contact_time"],
                **({"mooring_tension": bodies["mooring_tension"],
                    "mooring_peak_tension": bodies["peak_mooring_tension"],
                    "mooring_peak_time": bodies["peak_mooring_time"]} if self.moorings else {})}

    def momentum(self, bodies: dict):
        """Each body's linear momentum (R, D), kg m/s (per metre of depth in 2D)."""
        mass = jnp.asarray(self.model.body_mass, bodies["qvel"].dtype)
        poses = self.poses(bodies)
        return jnp.stack([mass[lay.mj_body] * poses[lay.name]["velocity"] for lay in self.layouts])

    def masses(self) -> np.ndarray:
        """Each body's mass (R,), kg (per metre of depth in 2D), as MuJoCo computed it."""
        return np.asarray([self.model.body_mass[lay.mj_body] for lay in self.layouts])


def engine_step(m, d):
    """One engine step: ``mjx.step`` with NEWTON_ITERATIONS of the constraint solver, unrolled
    (MJX's own ``iterations > 1`` runs them in a ``while_loop``, which reverse mode cannot
    differentiate): ``mjx.forward`` takes the first (``iterations 1``), each further
    ``mjx.solve`` one more from the last one's accelerations, then ``mjx.euler`` integrates."""
    _, mjx = _mjx()
    d = mjx.forward(m, d)
    for _ in range(NEWTON_ITERATIONS - 1):
        d = mjx.solve(m, d.replace(qacc_warmstart=d.qacc))
    return mjx.euler(m, d)


def uncontacted(conf) -> list:
    """The fixed solids of a scene the engine has no contact for (its bodies meet them through
    the water only): mounds and crest profiles."""
    return [s.name for s in conf.solids if _solid_geom(s, conf.dim) is None]


def axis_angle_matrix(a, angle):
    """Rotation matrix (3, 3) by ``angle`` (rad) about the unit axis ``a`` (3,)."""
    k = jnp.stack([jnp.stack([0.0 * a[0], -a[2], a[1]]), jnp.stack([a[2], 0.0 * a[0], -a[0]]),
                   jnp.stack([-a[1], a[0], 0.0 * a[0]])])
    return jnp.eye(3, dtype=a.dtype) + jnp.sin(angle) * k + (1.0 - jnp.cos(angle)) * (k @ k)


def quaternion_matrix(q):
    """Rotation matrix (3, 3) of the unit quaternion q = (w, x, y, z)."""
    q = q / jnp.sqrt(jnp.sum(q * q))
    w, x, y, z = q[0], q[1], q[2], q[3]
    return jnp.stack([
        jnp.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)]),
        jnp.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)]),
        jnp.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)])])


def rigid_bodies_for(scene) -> RigidBodies | None:
    """The engine's model of a scene's bodies, or None when the scene lists none."""
    if "bodies" not in scene.effects or not scene.config.bodies:
        return None
    step = scene.dt / substeps(scene)
    for i, b in enumerate(scene.config.bodies):
        if b.contact is not None and b.contact.time_constant < 2.0 * step:
            from sphjax.errors import ConfigError
            raise ConfigError(f"bodies.{i}.contact.time_constant = {b.contact.time_constant:g} s is shorter than "
                              f"2 engine steps ({2.0 * step:.3g} s; MuJoCo would soften it to that silently): give at least that")
    mujoco, mjx = _mjx()
    xml, dofs, untouched, fields = _model_xml(scene)
    model = mujoco.MjModel.from_xml_string(xml)
    for name, data in fields:
        k = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_HFIELD, name)
        start = int(model.hfield_adr[k])
        model.hfield_data[start:start + data.size] = data.reshape(-1)
    walls = {w.name: k for k, w in enumerate(scene.walls)}
    layouts = []
    for b, mine in zip(scene.config.bodies, dofs):
        mj_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, b.name)
        translation, rotation = [], None
        for kind, ax in mine:
            name = f"{b.name}.{'rotation' if ax is None else ('x', 'y', 'z')[ax]}"
            j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            iq, iv = int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j])
            if kind == "slide":
                translation.append((ax, iq, iv))
            else:
                rotation = (iq, iv)
        pivot = axis = None
        if b.hinge is not None:
            pivot = tuple(float(v) for v in b.hinge.point)
            if scene.dim == 3:
                a = np.asarray(b.hinge.axis, float)
                axis = tuple(float(v) for v in a / np.linalg.norm(a))
        layouts.append(BodyLayout(b.name, walls[b.name], int(mj_body),
                                  tuple(float(c) for c in b.shape.params()["center"]), tuple(translation), rotation,
                                  pivot, axis))
    moorings = tuple((b.name, j, int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, f"{b.name}.mooring.{j}")))
                     for b in scene.config.bodies for j in range(len(b.moorings)))
    mjx_model = mjx.put_model(model)
    return RigidBodies(scene=scene, model=model, mjx_model=mjx_model, data0=mjx.make_data(mjx_model),
                       layouts=tuple(layouts), untouched=tuple(untouched), moorings=moorings)
