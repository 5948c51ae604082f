"""Walls from signed-distance functions, as kernel sums over a virtual mirror lattice:
the ghost tables (:mod:`.tables`), the walls' geometry (:mod:`.geometry`), the per-body
layouts (:mod:`.bodies`), the context every effect's wall terms read (:mod:`.context`) and
the ``walls`` effect itself (:mod:`.effect`).  docs/walls.md says why this method."""
from sphjax.effects.walls.bodies import PerBody, PerCorner
from sphjax.effects.walls.context import PROJECTION_MARGIN, WallContext
from sphjax.effects.walls.effect import Walls
from sphjax.effects.walls.geometry import corner_pairs, wall_geometry, wall_velocity
from sphjax.effects.walls.tables import GhostTables, Lookup, cut_fraction, ghost_tables

__all__ = ["PROJECTION_MARGIN", "GhostTables", "Lookup", "PerBody", "PerCorner", "WallContext", "Walls",
           "corner_pairs", "cut_fraction", "ghost_tables", "wall_geometry", "wall_velocity"]
