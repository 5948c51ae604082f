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

from sphjax.bodies.mjcf import contact_parts, model_xml, mooring_length, substeps
from sphjax.effects.walls.geometry import minimum_image

#: Newton iterations of MJX's constraint solver that :func:`engine_step` unrolls (see the module
#: docstring; measured: with one, a box landing beside a box that lands harder, or one with a
#: stiffer contact, got a peak contact force 39 % or 2.2x too high; tests/test_bodies.py)
NEWTON_ITERATIONS = 3


def _mjx():
    """MuJoCo and MJX, imported when a scene has bodies (MJX prints two lines about its
    optional Warp backend on import; they are swallowed)."""
    with contextlib.redirect_stdout(io.StringIO()):
        import mujoco
        from mujoco import mjx
    return mujoco, mjx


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
      parts: (name, MuJoCo geom ids) of what the contact forces are booked against
        (:func:`sphjax.bodies.mjcf.contact_parts`); contact_decode: for each of MJX's
        contacts, the constraint rows of its normal force (padded with the row count, which
        reads 0) and of its two tangential ones (plus and minus) in MuJoCo's pyramidal
        friction cone, the only cone the build accepts (:meth:`part_forces`).
    """

    scene: object
    model: object
    mjx_model: object
    data0: object
    layouts: tuple
    untouched: tuple = ()
    moorings: tuple = ()
    parts: tuple = ()
    contact_decode: tuple | None = None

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
        (contacts with the other bodies, the solids, the coast and the domain's faces, in every
        direction: a hinged body's and a held direction's too), and the largest contact force
        so far, ``peak_contact_force`` (R,) N,
        with the time of the step it came in, ``peak_contact_time`` (R,) s; with mooring lines,
        each line's ``mooring_tension`` (M,) N in the last step and its running peak
        ``peak_mooring_tension`` (M,) with its time ``peak_mooring_time`` (M,) s; the contact
        force on each body from each of :attr:`parts` in the last step, ``part_contact_force``
        (R, P, D) N (they sum to ``contact_force``), the largest so far,
        ``peak_part_contact_force`` (R, P) N, and its time ``peak_part_contact_time`` (R, P) s."""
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
               "peak_contact_force": np.zeros((r,), dtype), "peak_contact_time": np.zeros((r,), dtype),
               "part_contact_force": np.zeros((r, len(self.parts), self.scene.dim), dtype),
               "peak_part_contact_force": np.zeros((r, len(self.parts)), dtype),
               "peak_part_contact_time": np.zeros((r, len(self.parts)), dtype)}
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

        def parts_of(d):         # (R, P, D) each part's contact force on each body, (R, P) its size,
            f = self.part_forces(d, dtype)         # (R, D) the body's total, (R,) its size
            total = jnp.sum(f, axis=1)
            return f, jnp.sqrt(jnp.sum(f * f, axis=-1)), total, jnp.sqrt(jnp.sum(total * total, axis=-1))

        ids = jnp.asarray([t for _, _, t in self.moorings], int)

        def tension_of(d):       # the lines' tension in the step just taken (at its start's pose)
            if not self.moorings:
                return jnp.zeros((0,), dtype)
            from mujoco.mjx._src import passive
            return -passive.cable(self.mjx_model, d)[0][ids].astype(dtype)

        n = substeps(self.scene)
        if n == 1:
            d = engine_step(self.mjx_model, d)
            part, part_size, contact, size = parts_of(d)
            tension = peak_tension = tension_of(d)
        else:         # the water's force held over the substeps; the contact force their mean, its peak their largest
            def sub(c, _):
                d = engine_step(self.mjx_model, c)
                return d, (*parts_of(d), tension_of(d))
            d, (parts, part_sizes, forces, sizes, tensions) = jax.lax.scan(sub, d, None, length=n)
            contact, size = jnp.mean(forces, axis=0), jnp.max(sizes, axis=0)
            part, part_size = jnp.mean(parts, axis=0), jnp.max(part_sizes, axis=0)
            tension, peak_tension = jnp.mean(tensions, axis=0), jnp.max(tensions, axis=0)
        higher = size > bodies["peak_contact_force"]
        out = {**bodies, "qpos": d.qpos.astype(dtype), "qvel": d.qvel.astype(dtype), "contact_force": contact,
               "qacc_warmstart": d.qacc_warmstart.astype(dtype),
               "peak_contact_force": jnp.where(higher, size, bodies["peak_contact_force"]),
               "peak_contact_time": jnp.where(higher, jnp.asarray(time, dtype), bodies["peak_contact_time"])}
        out["part_contact_force"] = part
        higher = part_size > bodies["peak_part_contact_force"]
        out["peak_part_contact_force"] = jnp.where(higher, part_size, bodies["peak_part_contact_force"])
        out["peak_part_contact_time"] = jnp.where(higher, jnp.asarray(time, dtype), bodies["peak_part_contact_time"])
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

    def part_forces(self, d, dtype):
        """The contact force (R, P, D), N, on each body from each of :attr:`parts` in MJX's
        data ``d`` after a step, from each contact's own force: MuJoCo's pyramid decoded
        (normal sum f, tangent i mu_i (f_2i - f_2i+1), as ``mj_contactForce``) in the contact
        frame, turned to world axes, on geom2 and its opposite on geom1; every direction,
        whatever the body's free degrees of freedom (a hinged body's too)."""
        r, dim = len(self.layouts), self.scene.dim
        dec = self.contact_decode
        if not self.parts or dec is None:
            return jnp.zeros((r, len(self.parts), dim), dtype)
        normal, plus, minus = dec
        impl = d._impl
        con = impl.contact
        f = jnp.concatenate([impl.efc_force, jnp.zeros((1,), impl.efc_force.dtype)])     # the pad row: 0
        fn = jnp.sum(f[normal], axis=1)                                                  # (C,)
        ft = (f[plus] - f[minus]) * con.friction[:, :2]                                  # (C, 2)
        local = jnp.concatenate([fn[:, None], ft], axis=1)                              # (C, 3)
        world = jnp.einsum("ck,ckj->cj", local, con.frame)                              # (C, 3) on geom2
        g1, g2 = con.geom1, con.geom2
        on1 = jnp.stack([jnp.isin(g1, np.asarray(g)) for _, g in self.parts]).astype(world.dtype)   # (P, C)
        on2 = jnp.stack([jnp.isin(g2, np.asarray(g)) for _, g in self.parts]).astype(world.dtype)
        index = {name: j for j, (name, _) in enumerate(self.parts)}
        own = np.asarray([index[lay.name] for lay in self.layouts])
        # on body k from part p: the contacts with k's geom2 and p's geom1, less those the other way
        w = on2[own][:, None, :] * on1[None] - on1[own][:, None, :] * on2[None]         # (R, P, C)
        out = jnp.einsum("rpc,cj->rpj", w, world)
        return (out[..., jnp.asarray([0, 2])] if dim == 2 else out).astype(dtype)

    # ------------------------------------------------------------ outputs
    def frame_record(self, bodies: dict) -> dict:
        """The bodies' part of a frame: ``body_origin`` and ``body_velocity`` (R, D),
        ``body_rotation`` (R, D, D), ``body_angular_velocity`` (R, 1 | 3), and the fluid's
        ``body_force`` (R, D) and ``body_torque`` (R, 1 | 3) on them; the engine's
        ``body_contact_force`` (R, D) of the last step and the running peak
        ``body_peak_contact_force`` (R,) with its time ``body_peak_contact_time`` (R,); with
        mooring lines, ``mooring_tension`` (M,) and the running ``mooring_peak_tension`` (M,)
        with its time ``mooring_peak_time`` (M,); the running peak of each part's contact
        force on each body, ``body_peak_part_contact_force`` (R, P), with its time
        ``body_peak_part_contact_time`` (R, P), and its last step's ``body_part_contact_force``
        (R, P, D) (parts: :attr:`parts`)."""
        poses = self.poses(bodies)
        stack = lambda k: jnp.stack([poses[n][k] for n in self.names])
        return {"body_origin": stack("origin"), "body_velocity": stack("velocity"),
                "body_rotation": stack("rotation"), "body_angular_velocity": stack("angular_velocity"),
                **({"body_angle": stack("angle")} if self.scene.dim == 2 else {}),
                "body_force": bodies["force"], "body_torque": bodies["torque"],
                "body_contact_force": bodies["contact_force"], "body_peak_contact_force": bodies["peak_contact_force"],
                "body_peak_contact_time": bodies["peak_contact_time"],
                "body_part_contact_force": bodies["part_contact_force"],
                "body_peak_part_contact_force": bodies["peak_part_contact_force"],
                "body_peak_part_contact_time": bodies["peak_part_contact_time"],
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
    xml, dofs, untouched, fields = model_xml(scene)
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
    # what the contact forces are booked against: every geom of the world or of a body, by name
    parts = tuple((name, (int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)),))
                  for name in contact_parts(scene))
    mjx_model = mjx.put_model(model)
    data0 = mjx.make_data(mjx_model)
    contact = data0._impl.contact
    nefc = int(data0._impl.efc_force.shape[0])
    if model.opt.cone != mujoco.mjtCone.mjCONE_PYRAMIDAL:
        # the part forces decode the pyramid's rows (RigidBodies.part_forces); the MJCF writer
        # keeps MuJoCo's default cone, so this guards a change to it
        raise ValueError("bodies: the contact forces by part decode MuJoCo's pyramidal friction cone only; "
                         "the model's option cone is elliptic")
    dims = np.asarray(contact.dim)
    ncon, width = len(dims), max([2 * (int(c) - 1) for c in dims] + [1])
    normal, plus, minus = np.full((ncon, width), nefc), np.full((ncon, 2), nefc), np.full((ncon, 2), nefc)
    for c, (start, condim) in enumerate(zip(np.asarray(contact.efc_address), dims)):
        if condim == 1:
            normal[c, 0] = start
        else:
            normal[c, :2 * (condim - 1)] = np.arange(start, start + 2 * (condim - 1))
            plus[c], minus[c] = (start, start + 2), (start + 1, start + 3)
    decode = (normal, plus, minus) if ncon else None
    return RigidBodies(scene=scene, model=model, mjx_model=mjx_model, data0=data0,
                       layouts=tuple(layouts), untouched=tuple(untouched), moorings=moorings,
                       parts=parts, contact_decode=decode)
