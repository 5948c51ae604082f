"""The ensemble comparison of ``sphjax compare``: per-member measures of two variants of a
scene (with and without a structure), their means and spreads, whether the difference is
significant, the report in plain words, ``comparison.nc`` and the comparison figure.

A free-surface impact is chaotic: round-off alone moves a peak by a few per cent.  So each
variant is run as an ensemble of members whose initial lattices are jittered (a normal
offset of ``jitter`` spacings per particle and axis, a seed per member), and a change is
called significant when Welch's t-test on the members' values gives p < 0.05.  The change
is reported as the relative change of the means with its standard error (propagated from
both ensembles' standard errors of the mean).
"""
from __future__ import annotations

import math

import numpy as np

#: measure key -> (label, units, what it is the load of)
SIGNIFICANCE = 0.05


def without(conf, structure: str):
    """The scene config ``conf`` without its solid ``structure`` (the comparison's second
    variant): the solid removed, and from the impulse record's parts (its loads are recorded
    with it only)."""
    from sphjax.config import parse_config
    raw = conf.model_dump(mode="json")
    raw["solids"] = [s for s in raw["solids"] if s["name"] != structure]
    parts = (raw.get("impulse") or {}).get("parts")
    if isinstance(parts, list):
        raw["impulse"]["parts"] = [p for p in parts if p != structure]
    return parse_config(raw)


def member_measures(scene, result, shore: str) -> dict:
    """The measures of one finished run (host floats), keyed ``<part>:<measure>`` for the loads
    of each recorded part, plus ``run_up``, ``inundation_limit`` and the onshore maxima when the
    scene has the inundation record.  Loads are normal loads into the part (2D: per m)."""
    from sphjax.observers.impulse import part_loads
    out = {}
    for name, d in part_loads(scene, result.records).items():
        if name == "other":
            continue
        for key in ("dynamic_impulse", "peak_dynamic_force", "peak_dynamic_force_time", "onshore_impulse",
                    "peak_onshore_force", "peak_pressure", "impulse", "peak_force"):
            if key in d:
                out[f"{name}:{key}"] = d[key]
    inu = result.observations.get("inundation")
    if inu:
        from sphjax.observers.inundation import limits
        lim = limits(scene, inu)
        out["run_up"] = lim["run_up"]
        if scene.dim == 2:
            out["inundation_limit"] = lim["inundation_limit"]
        else:
            out["inundation_limit"] = float(np.nanmax(lim["inundation_limit"]))
        for k in ("max_depth", "max_speed", "max_flux"):
            out[f"onshore_{k}"] = lim[k]
    out.update(body_measures(scene, result.frames))
    return out


#: a rigid body's measures in the comparison's table (keys ``body:<name>:<measure>``), in order
#: (the time of its peak contact force is in comparison.nc, not in the table: a relative change
#: of a time means nothing)
BODY_MEASURES = ("peak_contact_force", "peak_fluid_force", "final_x", "displacement")

#: a body's peak contact force from one part (a domain face, a solid, a coast, another body):
#: ``body:<name>:peak_contact_force_from_<part>``; in the table after the body's total, where
#: it is not zero in every member
FROM = "peak_contact_force_from_"


def body_measures(scene, frames) -> dict:
    """Each rigid body's outcome (the bodies effect): the largest contact force over every
    step (on the solids, the other bodies and the domain's faces) and its time, the same
    peak from each part it can touch (``peak_contact_force_from_<part>``: a face, a solid, a
    coast, another body), the largest force of the water on it (frames), where it ended
    along x (landward +x: where it stranded) and its net displacement (first frame to last);
    {} for a scene without bodies."""
    if "body_origin" not in frames:
        return {}
    x = np.asarray(frames["body_origin"], float)               # (T, R, D)
    f = np.asarray(frames["body_force"], float)
    by_part = "body_peak_part_contact_force" in frames
    if by_part:
        from sphjax.bodies.mjcf import contact_parts
        parts, peaks = contact_parts(scene), np.asarray(frames["body_peak_part_contact_force"], float)[-1]
    out = {}
    for k, body in enumerate(scene.config.bodies):
        key = f"body:{body.name}:"
        out[key + "peak_contact_force"] = float(np.asarray(frames["body_peak_contact_force"])[-1, k])
        out[key + "peak_contact_force_time"] = float(np.asarray(frames["body_peak_contact_time"])[-1, k])
        if by_part:
            out.update({f"{key}{FROM}{part}": float(peaks[k, j]) for j, part in enumerate(parts) if part != body.name})
        out[key + "peak_fluid_force"] = float(np.linalg.norm(f[:, k], axis=1).max())
        out[key + "final_x"] = float(x[-1, k, 0])
        out[key + "displacement"] = float(np.linalg.norm(x[-1, k] - x[0, k]))
    return out


def describe(key: str, dim: int) -> tuple[str, str]:
    """(words, units) of a measure key."""
    per = "/m" if dim == 2 else ""
    if key == "run_up":
        return "maximum run-up above still water", "m"
    if key == "inundation_limit":
        return "inundation limit (most landward wetted x)", "m"
    if key.startswith("onshore_max_"):
        what = {"depth": ("largest onshore depth", "m"), "speed": ("largest onshore flow speed", "m/s"),
                "flux": ("largest onshore momentum flux h u^2", "m^3/s^2")}[key.rsplit("_", 1)[-1]]
        return what
    if key.startswith("body:"):
        name, m = key[len("body:"):].rsplit(":", 1)
        if m.startswith(FROM):
            return f"peak contact force of body {name} from {m[len(FROM):]}", f"N{per}"
        return {"peak_contact_force": (f"peak contact force of body {name} (solids, bodies, domain)", f"N{per}"),
                "peak_contact_force_time": (f"time of the peak contact force of body {name}", "s"),
                "peak_fluid_force": (f"peak force of the water on body {name}", f"N{per}"),
                "final_x": (f"final position of body {name} along x", "m"),
                "displacement": (f"net displacement of body {name}", "m")}[m]
    part, m = key.split(":")
    words = {"dynamic_impulse": (f"dynamic impulse on {part}", f"N s{per}"),
             "peak_dynamic_force": (f"peak dynamic force on {part}", f"N{per}"),
             "peak_dynamic_force_time": (f"time of the peak dynamic force on {part}", "s"),
             "onshore_impulse": (f"impulse on {part} above still water", f"N s{per}"),
             "peak_onshore_force": (f"peak force on {part} above still water", f"N{per}"),
             "peak_pressure": (f"peak pressure on {part}", "Pa"),
             "impulse": (f"total impulse on {part} (still water's load included)", f"N s{per}"),
             "peak_force": (f"peak total force on {part}", f"N{per}")}[m]
    return words


def change(a: np.ndarray, b: np.ndarray) -> dict:
    """Relative change of mean(a) over mean(b), with its standard error and Welch's p-value
    (NaN where it cannot be told: one member, or a zero reference)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    ma, mb = a.mean(), b.mean()
    sa = a.std(ddof=1) if a.size > 1 else float("nan")
    sb = b.std(ddof=1) if b.size > 1 else float("nan")
    if abs(mb) < 1e-12 * max(abs(ma), 1e-300) or mb == 0:
        return {"mean_a": ma, "mean_b": mb, "sd_a": sa, "sd_b": sb, "change": float("nan"), "se": float("nan"),
                "p": float("nan"), "diff": ma - mb, "diff_se": float("nan")}
    r = ma / mb
    se = abs(r) * math.sqrt((sa**2 / a.size) / ma**2 + (sb**2 / b.size) / mb**2) if (a.size > 1 and b.size > 1
                                                                                       and ma != 0) else float("nan")
    diff = ma - mb
    diff_se = math.sqrt(sa**2 / a.size + sb**2 / b.size) if (a.size > 1 and b.size > 1) else float("nan")
    p = float("nan")
    if a.size > 1 and b.size > 1:
        if sa == 0 and sb == 0:
            p = 0.0 if ma != mb else 1.0
        else:
            from scipy.stats import ttest_ind
            p = float(ttest_ind(a, b, equal_var=False).pvalue)
    return {"mean_a": ma, "mean_b": mb, "sd_a": sa, "sd_b": sb, "change": r - 1.0, "se": se, "p": p,
            "diff": diff, "diff_se": diff_se}


#: measures that are positions: their change is a distance, not a ratio
POSITIONS = ("inundation_limit",)


def is_position(key: str) -> bool:
    """Whether a measure is a position along x (its change: a distance landward or seaward)."""
    return key in POSITIONS or (key.startswith("body:") and key.endswith(":final_x"))


def _tail(c: dict, n_a: int, n_b: int) -> str:
    members = f"{n_a} members each" if n_a == n_b else f"{n_a} and {n_b} members"
    if np.isfinite(c["p"]):
        return f"({members}; {'significant' if c['p'] < SIGNIFICANCE else 'not significant'}, p = {c['p']:.2g})"
    return "(one member each: no spread, so its significance is unknown; use --members 4)"


def sentence(structure: str, words: str, c: dict, n_a: int, n_b: int, position: bool = False) -> str:
    """One plain line: "the breakwater cuts the <measure> by 41 % ± 4 % (4 members each;
    significant, p = 0.002)"; for a position (``position``), the distance it moves landward
    (+x) or seaward."""
    if position:
        way = "landward" if c["diff"] > 0 else "seaward"
        err = f" ± {abs(c['diff_se']) * 100:.2g} cm" if np.isfinite(c["diff_se"]) else ""
        return (f"the {structure} moves the {words} {abs(c['diff']) * 100:.2g} cm{err} {way} "
                f"{_tail(c, n_a, n_b)}")
    if not np.isfinite(c["change"]):
        return f"the {words}: {c['mean_a']:.4g} with the {structure}, {c['mean_b']:.4g} without (no relative change: zero without)"
    pct = 100 * abs(c["change"])
    verb = "cuts" if c["change"] < 0 else "raises"
    if pct < 0.05:
        verb, pct = "leaves", 0.0
    err = f" ± {100 * c['se']:.2g} %" if np.isfinite(c["se"]) else ""
    tail = _tail(c, n_a, n_b)
    if verb == "leaves":
        return f"the {structure} leaves the {words} unchanged {tail}"
    return f"the {structure} {verb} the {words} by {pct:.1f} %{err} {tail}"


#: the measures the report puts first, in order (each for the shore part where a part is named)
HEADLINE = ("onshore_impulse", "dynamic_impulse", "peak_dynamic_force", "peak_onshore_force")


def report(structure: str, labels: tuple, members: dict, dim: int, shore: str) -> tuple[str, list[dict]]:
    """The comparison text and one row per measure shared by both variants.

    Args:
      structure: the structure the variants differ by.  labels: (with, without) keys of
        ``members``.  members: label -> list of per-member measure dicts.
    """
    a_lab, b_lab = labels
    keys = [k for k in members[a_lab][0] if k in members[b_lab][0]]
    order = ([f"{shore}:{m}" for m in HEADLINE if f"{shore}:{m}" in keys]
             + [k for k in ("run_up", "inundation_limit", "onshore_max_depth", "onshore_max_speed", "onshore_max_flux")
                if k in keys]
             + [k for k in keys if not k.startswith(f"{shore}:") and not k.startswith("body:") and ":" in k
                and k.split(":")[1] in HEADLINE]
             + [k for m in BODY_MEASURES for k in keys if k.startswith("body:") and k.endswith(f":{m}")])
    # each body's contact force by part, after its total, where some member touched the part
    touched = [k for k in keys if k.startswith("body:") and k.rsplit(":", 1)[1].startswith(FROM)
               and any(m[k] != 0.0 for lab in labels for m in members[lab])]
    at = next((i for i, k in enumerate(order) if k.endswith(":peak_contact_force")), len(order))
    order[at + 1:at + 1] = touched
    rows = []
    n_a, n_b = len(members[a_lab]), len(members[b_lab])
    for k in order:
        a = np.array([m[k] for m in members[a_lab]])
        b = np.array([m[k] for m in members[b_lab]])
        words, units = describe(k, dim)
        c = change(a, b)
        rows.append({"key": k, "words": words, "units": units, **c,
                     "sentence": sentence(structure, words, c, n_a, n_b, position=is_position(k))})
    width = max(len(r["words"]) + len(r["units"]) for r in rows) + 4 if rows else 30
    lines = [f"{'measure [units]':<{width}}{'with':>22}{'without':>22}{'change':>18}{'p':>8}"]
    pm = lambda m, s: f"{m:.4g} ± {s:.2g}" if np.isfinite(s) else f"{m:.4g}"
    for r in rows:
        ch = f"{100 * r['change']:+.1f} %" + (f" ± {100 * r['se']:.2g}" if np.isfinite(r["se"]) else "")
        if is_position(r["key"]):
            ch = f"{100 * r['diff']:+.2g} cm" + (f" ± {100 * r['diff_se']:.2g}" if np.isfinite(r["diff_se"]) else "")
            r = {**r, "change": 0.0}
        lines.append(f"{r['words'] + ' [' + r['units'] + ']':<{width}}{pm(r['mean_a'], r['sd_a']):>22}"
                     f"{pm(r['mean_b'], r['sd_b']):>22}{ch if np.isfinite(r['change']) else 'n/a':>18}"
                     f"{r['p']:>8.2g}")
    lines.append("(mean ± standard deviation over the members; change = with / without - 1 ± its standard error "
                 f"(positions: with - without); p: Welch's t-test, significant below {SIGNIFICANCE:g})")
    only = [k for k in members[a_lab][0] if k.startswith(f"{structure}:")
            and k.split(":")[1] in ("dynamic_impulse", "peak_dynamic_force", "peak_pressure")]
    hits = [k for k in members[a_lab][0] if k.startswith("body:") and k.endswith(f":{FROM}{structure}")]
    if only or hits:
        lines.append(f"loads on the {structure} itself (with it only): " + "; ".join(
            [f"{describe(k, dim)[0].replace(' on ' + structure, '')} {np.mean([m[k] for m in members[a_lab]]):.4g} "
             f"{describe(k, dim)[1]}" for k in only]
            + [f"peak contact force of body {k.split(':')[1]} on it "
               f"{pm(np.mean(v := [m[k] for m in members[a_lab]]), np.std(v, ddof=1) if len(v) > 1 else np.nan)} "
               f"{describe(k, dim)[1]}" for k in hits]))
    lines.append("")
    lines += [r["sentence"] for r in [r for r in rows if not r["key"].startswith("body:")][:6]]
    lines += [r["sentence"] for r in rows if r["key"].startswith("body:")
              and r["key"].rsplit(":", 1)[1] in ("peak_contact_force", "final_x")]
    return "\n".join(lines), rows


def dataset(structure: str, labels: tuple, members: dict, rows: list, dim: int, jitter: float, seeds: list,
            bins: dict | None = None, command: str | None = None):
    """``comparison.nc``: each measure per (variant, member), the report's numbers per measure,
    and (``bins``) each member's dynamic normal impulse per shore bin."""
    import xarray as xr

    from sphjax.post.cf import cf_attrs
    n = max(len(v) for v in members.values())
    ds = xr.Dataset(coords={"variant": ("variant", list(labels)), "member": ("member", np.arange(n))})
    ds["variant"].attrs["long_name"] = f"scene variant: with or without the {structure}"
    ds["member"].attrs["long_name"] = "ensemble member (its lattice jittered with seed = seed0 + member)"
    keys = sorted({k for v in members.values() for m in v for k in m})
    for k in keys:
        arr = np.full((len(labels), n), np.nan)
        for i, lab in enumerate(labels):
            for j, m in enumerate(members[lab]):
                arr[i, j] = m.get(k, np.nan)
        words, units = describe(k, dim)
        ds[k.replace(":", "__")] = xr.Variable(("variant", "member"), arr, {"units": units, "long_name": words})
    if rows:
        ds.coords["measure"] = ("measure", [r["key"].replace(":", "__") for r in rows])
        for name, long in (("mean_a", "mean with"), ("mean_b", "mean without"), ("sd_a", "standard deviation with"),
                           ("sd_b", "standard deviation without"), ("change", "relative change (with / without - 1)"),
                           ("se", "standard error of the relative change"), ("diff", "difference (with - without)"),
                           ("diff_se", "standard error of the difference"), ("p", "Welch's t-test p-value")):
            ds[f"report_{name}"] = xr.Variable(("measure",), np.array([r[name] for r in rows], float),
                                               {"long_name": long, "units": "1"})
    if bins:
        first = next(iter(bins.values()))
        ds.coords["shore_bin"] = ("shore_bin", first[0], {"units": "m", "long_name": "shore bin centre along x"})
        data = np.full((len(labels), n, len(first[0])), np.nan)
        for i, lab in enumerate(labels):
            if lab in bins:
                for j, row in enumerate(bins[lab][1]):
                    data[i, j] = row
        ds["shore_dynamic_normal_impulse"] = xr.Variable(("variant", "member", "shore_bin"), data, {
            "units": "N s m-1" if dim == 2 else "N s", "long_name": "dynamic normal impulse per shore bin"})
    ds.attrs.update(cf_attrs(f"sphjax comparison: with and without {structure}",
                             "ensembles of jittered weakly compressible SPH runs", command=command))
    ds.attrs["jitter_spacings"] = jitter
    ds.attrs["seeds"] = ", ".join(str(s) for s in seeds)
    ds.attrs["report"] = "\n".join(r["sentence"] for r in rows)
    return ds


def figure(ds, structure: str, shore: str, path, dim: int, plan=None):
    """With and without on the same scale, and their difference: in 2D the mean dynamic
    impulse per shore bin along x with the members' spread; in 3D plan-view maps (``plan``:
    (x, y) centres of the bins)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    data = ds["shore_dynamic_normal_impulse"].values            # (variant, member, bin)
    labels = [str(v) for v in ds["variant"].values]
    mean = np.nanmean(data, axis=1)
    units = ds["shore_dynamic_normal_impulse"].attrs["units"].replace(" m-1", "/m")
    if dim == 2 or plan is None:
        x = ds["shore_bin"].values
        fig, (ax, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, constrained_layout=True)
        for i, (lab, col) in enumerate(zip(labels, ("#1f77b4", "#d62728"))):
            lo, hi = np.nanmin(data[i], axis=0), np.nanmax(data[i], axis=0)
            ax.fill_between(x, lo, hi, color=col, alpha=0.25, step="mid", lw=0)
            ax.step(x, mean[i], where="mid", color=col, label=f"{lab.replace('_', ' ')} (mean; band: members' range)")
        ax.axhline(0, color="k", lw=0.5)
        ax.set_ylabel(f"dynamic normal impulse\nper bin [{units}]")
        ax.legend(fontsize=8)
        ax.set_title(f"dynamic impulse on {shore}: with and without the {structure}")
        diff = data[0] - data[1]                    # member by member (common seeds)
        ax2.step(x, mean[0] - mean[1], where="mid", color="k")
        if data.shape[1] > 1:
            ax2.fill_between(x, np.nanmin(diff, axis=0), np.nanmax(diff, axis=0), color="k", alpha=0.2, step="mid", lw=0)
        ax2.axhline(0, color="k", lw=0.5)
        ax2.set_ylabel(f"with - without\n[{units}]")
        ax2.set_xlabel("x [m]")
    else:
        xs, ys = plan
        fig, axes = plt.subplots(1, 3, figsize=(14, 4.2), constrained_layout=True)
        vmax = np.nanmax(np.abs(mean))
        for ax, i in zip(axes[:2], range(2)):
            m = ax.pcolormesh(xs, ys, mean[i].reshape(len(xs), len(ys)).T, cmap="RdBu_r", vmin=-vmax, vmax=vmax,
                              shading="nearest")
            ax.set_title(f"{labels[i].replace('_', ' ')} (mean)")
            ax.set_aspect("equal")
        fig.colorbar(m, ax=axes[:2], label=f"dynamic normal impulse per bin [{units}]")
        d = (mean[0] - mean[1]).reshape(len(xs), len(ys)).T
        dm = np.nanmax(np.abs(d))
        m2 = axes[2].pcolormesh(xs, ys, d, cmap="PuOr_r", vmin=-dm, vmax=dm, shading="nearest")
        axes[2].set_title("with - without")
        axes[2].set_aspect("equal")
        fig.colorbar(m2, ax=axes[2], label=f"[{units}]")
        for ax in axes:
            ax.set_xlabel("x [m]")
        axes[0].set_ylabel("y [m]")
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
