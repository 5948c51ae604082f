"""Froude similitude: quantities of a model at length scale s (model / prototype, e.g. 1/500)
in prototype units.  Lengths scale as s, times and speeds as s^(1/2), pressures as s, forces
as s^3 (per metre of span: s^2) and impulses as s^(7/2) (per metre: s^(5/2)); the fluid's
density and gravity are the same in both."""
from __future__ import annotations

#: quantity -> exponent k of the model/prototype ratio s^k, by dimension (2: per metre of span)
EXPONENTS = {
    "length": {2: 1.0, 3: 1.0}, "time": {2: 0.5, 3: 0.5}, "speed": {2: 0.5, 3: 0.5},
    "pressure": {2: 1.0, 3: 1.0}, "force": {2: 2.0, 3: 3.0}, "impulse": {2: 2.5, 3: 3.5},
    "flux": {2: 2.0, 3: 2.0},          # h u^2, m^3/s^2
}

#: prototype units of each quantity (forces in kN, impulses in kN s, pressures in kPa)
UNITS = {"length": ("m", 1.0), "time": ("s", 1.0), "speed": ("m/s", 1.0), "pressure": ("kPa", 1e-3),
         "force": ("kN", 1e-3), "impulse": ("kN s", 1e-3), "flux": ("m^3/s^2", 1.0)}


def scale_of(conf) -> float | None:
    """The scene's Froude scale (``coast.froude_scale``), or None."""
    coast = getattr(conf, "coast", None)
    return None if coast is None or coast.froude_scale is None else float(coast.froude_scale)


def to_prototype(value: float, quantity: str, dim: int, scale: float) -> float:
    """``value`` (SI, model) of ``quantity`` in prototype units (:data:`UNITS`)."""
    return value / scale ** EXPONENTS[quantity][dim] * UNITS[quantity][1]


def unit(quantity: str, dim: int) -> str:
    u = UNITS[quantity][0]
    return u + ("/m" if dim == 2 and quantity in ("force", "impulse") else "")


def summary(scene, records: dict, inundation: dict | None = None) -> str:
    """Lines of prototype quantities for a Froude-scaled scene ('' if it is not one)."""
    s = scale_of(scene.config)
    if s is None:
        return ""
    from sphjax.observers.impulse import part_loads
    dim = scene.dim
    p = lambda v, q: f"{to_prototype(v, q, dim, s):.4g} {unit(q, dim)}"
    lines = [f"prototype        Froude scale 1:{1 / s:.4g} (lengths x{1 / s:.4g}, times x{s ** -0.5:.4g})"]
    for name, d in part_loads(scene, records).items() if records else ():
        if name == "other" or "dynamic_impulse" not in d or d["impulse"] == 0:
            continue
        lines.append(f"  {name:<14} dynamic impulse {p(d['dynamic_impulse'], 'impulse')}, peak dynamic force "
                     f"{p(d['peak_dynamic_force'], 'force')} at t = {p(d['peak_dynamic_force_time'], 'time')}, "
                     f"peak pressure {p(d['peak_pressure'], 'pressure')}")
    if inundation:
        from sphjax.observers.inundation import limits
        import numpy as np
        lim = limits(scene, inundation)
        li = lim["inundation_limit"] if dim == 2 else float(np.nanmax(lim["inundation_limit"]))
        lines.append(f"  run-up {p(lim['run_up'], 'length')} at t = {p(lim['run_up_time'], 'time')}; inundation "
                     f"limit x = {p(li, 'length')}; onshore depth {p(lim['max_depth'], 'length')}, speed "
                     f"{p(lim['max_speed'], 'speed')}, h u^2 {p(lim['max_flux'], 'flux')}")
    return "\n".join(lines)
