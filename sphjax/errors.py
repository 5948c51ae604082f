"""The errors sphjax raises at its boundary: bad input, and a run that went unstable.

Inside jit, problems are data (the status bits of :class:`sphjax.state.Status`); the host
turns them into these exceptions, each naming the key, file or value at fault.
"""
from __future__ import annotations


class ConfigError(ValueError):
    """A config problem; the message names the key path, file or value at fault."""


class GeometryError(ConfigError):
    """A geometry input problem (mesh, raster, profile); the message names the file and the defect."""


class SimulationUnstable(RuntimeError):
    """A run went unstable; ``result`` holds the frames up to the last good one."""

    def __init__(self, message, result):
        super().__init__(message)
        self.result = result
