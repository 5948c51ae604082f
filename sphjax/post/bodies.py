"""The rigid bodies' lines of a run's summary, from its frames (``body_*``)."""
from __future__ import annotations

import numpy as np


def summary(scene, frames) -> str:
    """Per body: where it started and ended (m), how far it went and turned, the largest force
    of the fluid on it (frame values, N; per metre of depth in 2D) with its time, and the
    largest contact force over every step with its time."""
    t = np.asarray(frames["time"], float)
    x = np.asarray(frames["body_origin"], float)                # (T, R, D)
    f = np.asarray(frames["body_force"], float)
    rot = np.asarray(frames["body_rotation"], float)
    per = " per m" if scene.dim == 2 else ""
    lines = []
    for k, body in enumerate(scene.config.bodies):
        mag = np.linalg.norm(f[:, k], axis=1)
        j = int(np.argmax(mag))
        if scene.dim == 2:
            turn = np.degrees(float(np.asarray(frames["body_angle"])[-1, k] - np.asarray(frames["body_angle"])[0, k]))
        else:
            turn = np.degrees(np.arccos(np.clip(0.5 * (np.trace(rot[-1, k]) - 1.0), -1.0, 1.0)))
        lines.append(f"body {body.name:<11} from {np.round(x[0, k], 4).tolist()} m to {np.round(x[-1, k], 4).tolist()} m "
                     f"(moved {np.linalg.norm(x[-1, k] - x[0, k]):.4g} m, turned {turn:.3g} deg); "
                     f"largest fluid force {mag[j]:.4g} N{per} at t = {t[j]:.4g} s (frames)")
        peak = float(np.asarray(frames["body_peak_contact_force"])[-1, k])
        if peak > 0:
            lines.append(f"     {'':<11} largest contact force {peak:.4g} N{per} at t = "
                         f"{float(np.asarray(frames['body_peak_contact_time'])[-1, k]):.4g} s (every step; MuJoCo's soft "
                         f"contact of time constant {body.contact.time_constant if body.contact else 0.02:g} s with the "
                         "solids, the other bodies and the domain's faces: docs/bodies.md)")
            if "body_peak_part_contact_force" in frames:
                from sphjax.bodies.mjcf import contact_parts
                by = np.asarray(frames["body_peak_part_contact_force"], float)[-1, k]
                when = np.asarray(frames["body_peak_part_contact_time"], float)[-1, k]
                touched = [(by[j], n, when[j]) for j, n in enumerate(contact_parts(scene)) if by[j] > 0]
                lines.append(f"     {'':<11} by what it touched: " + "; ".join(
                    f"{n} {p:.4g} N{per} at t = {w:.4g} s" for p, n, w in sorted(touched, reverse=True)))
    if "mooring_peak_tension" in frames:
        peak = np.asarray(frames["mooring_peak_tension"], float)[-1]
        when = np.asarray(frames["mooring_peak_time"], float)[-1]
        lines_ = [f"{b.name}.{j}" for b in scene.config.bodies for j in range(len(b.moorings))]
        lines.append(f"{'moorings':<16} largest tension (every step): " + "; ".join(
            f"{n} {p:.4g} N{per} at t = {w:.4g} s" if p > 0 else f"{n} slack throughout"
            for n, p, w in zip(lines_, peak, when)))
    from sphjax.bodies.mjcf import uncontacted
    apart = uncontacted(scene.config)
    if apart:
        lines.append(f"     {'':<11} no contact in the engine with {', '.join(apart)}: the bodies meet "
                     f"{'it' if len(apart) == 1 else 'them'} through the water only")
    return "\n".join(lines)
