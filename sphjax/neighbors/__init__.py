"""The LP grid: particles stored in cell order, each particle's neighbour candidates read
off contiguous runs of cells, a Verlet skin, explicit capacities and loud overflow.

How a rebuild works (all inside jit, shapes fixed by the capacities):

1. Bin the particles into a grid of cells of edge >= (cutoff + skin) / w, w =
   ``cell_divisions``, and sort them by cell index (axis 0 fastest).  With
   ``reorder`` the particle state itself is permuted into this order, so storage
   is cell-contiguous (the LP grid's locality property).
2. In sorted order the cells of one grid row (fixed cell index on axes 1..D-1) that
   lie within +-w of a particle's own cell are one contiguous index range (two on a
   periodic axis 0).  A particle's candidates are the concatenation of a few such
   ranges: for the ``half`` format only the "forward" half of the stencil (rows
   later in the cell order, and the later part of its own row), so that every
   unordered pair is found exactly once; for ``full`` the whole stencil.
3. Candidates closer than cutoff + skin are compacted into rows of the (N, K) array
   ``j``.  A particle with more than C candidates or K partners sets the overflow
   flag; the host re-allocates larger buffers and re-runs (nothing is ever dropped
   silently).

Modules: :mod:`.cells` (the cell grid and binning), :mod:`.build` (candidate ranges and
compaction, inside jit), :mod:`.capacity` (buffer sizes, on the host), :mod:`.lists` (the
stored list) and :mod:`.system` (allocation and the Verlet-skin update).
"""
from sphjax.neighbors.cells import CellGrid
from sphjax.neighbors.lists import Neighbours, pairs_all
from sphjax.neighbors.system import NeighbourSystem

__all__ = ["CellGrid", "NeighbourSystem", "Neighbours", "pairs_all"]
