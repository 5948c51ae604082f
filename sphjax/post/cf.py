"""The CF-1.8 vocabulary of sphjax's netCDF files: global attributes, the time axis, status
flags, vertical axes.  A leaf module (no sphjax imports but the version), so that every writer
(post.io, observers.impulse, design.io, the experiments) can use it without an import cycle."""
from __future__ import annotations

import datetime
import shlex
import sys
from pathlib import Path

import numpy as np

from sphjax.version import __version__

CONVENTIONS = "CF-1.8"

# The simulated time is the time since the start of the run: it has no calendar date, so
# every time coordinate sphjax writes has units "s" (UDUNITS seconds), standard_name "time"
# and axis "T".  CF §4.4 asks a time coordinate for "<unit> since <epoch>", and the CF
# checker reports its two findings on that (§3.1 and §4.4); an invented epoch ("seconds since
# 2000-01-01") would claim a date the run never had, and xarray would then decode the axis
# to calendar dates for every reader.  This is the one CF deviation, and the tests allow
# exactly it (tests/test_cf.py).
TIME_ATTRS = {"units": "s", "standard_name": "time", "axis": "T", "long_name": "simulated time",
              "comment": "seconds since the start of the simulation (t = 0 is the initial state); no calendar date"}

# the bits of sphjax.state.Status as CF flag_masks / flag_meanings (one word each)
STATUS_BITS = ((1, "non_finite_value"), (2, "neighbour_list_overflow"), (4, "particle_outside_domain"),
               (8, "cfl_condition_violated"), (16, "particle_inside_solid"))


def status_attrs(long_name: str = "status bitmask (0 = ok)") -> dict:
    """CF flag attributes of a :class:`sphjax.state.Status` bitmask (an int32 variable)."""
    return {"long_name": long_name, "flag_masks": np.array([b for b, _ in STATUS_BITS], np.int32),
            "flag_meanings": " ".join(m for _, m in STATUS_BITS)}


def cf_attrs(title: str, source: str, command: str | None = None, **extra) -> dict:
    """The global attributes CF §2.6 asks for: Conventions, title, history, source.

    Args:
      title: what the file holds.
      source: how the data were made (CF: the model and its version).
      command: the command that made the file, for ``history``; default: this process's
        command line (``sphjax run scene.yaml --out run`` from the CLI).
      extra: further global attributes (e.g. ``references``, ``comment``).
    """
    if command is None:
        command = shlex.join([Path(sys.argv[0]).name, *sys.argv[1:]]) if sys.argv and sys.argv[0] else "python"
    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    return {"Conventions": CONVENTIONS, "title": title,
            "history": f"created {now} by sphjax {__version__}: {command}",
            "source": f"sphjax {__version__}: {source}", **extra}


def grid_axis_attrs(scene, axis: int) -> dict:
    """CF ``axis: Z`` and ``positive: up`` for a coordinate along the scene's spatial axis
    ``axis`` (0, 1[, 2]) when it is the vertical: the last axis, with gravity along minus it.
    {} otherwise: for the horizontal axes (local Cartesian metres; CF readers, the checker
    among them, take ``axis: X``/``Y`` for longitude/latitude) and where no axis is known to
    be vertical (no gravity, or a tilted one)."""
    g = np.asarray(scene.gravity, float)
    if axis == scene.dim - 1 and g.size and g[-1] < 0 and np.allclose(g[:-1], 0.0):
        return {"axis": "Z", "positive": "up"}
    return {}
