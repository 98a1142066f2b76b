"""Neighbour search with a uniform cell list, in 1, 2 and 3 dimensions.

Particles are binned into cubic cells of side about the median search radius; particle
``i`` scans the cells within its own radius ``R_i`` (gather), and a second O(N) pass adds
each pair found from one side only to the other particle's list. The result is a
compressed-sparse-row (CSR) neighbour list: the neighbours of particle ``i`` are in
``words[start[i]:start[i + 1]]`` (``i`` itself included), packed as 16-bit offsets from
``i`` (:mod:`~sphastro.core.neighbours.packed`: ``next_neighbour`` reads a row,
``unpack_lists`` gives plain 32-bit rows). The list is *symmetric*
(``j`` is a neighbour of ``i`` iff ``|x_i - x_j| < max(R_i, R_j)``), as the symmetric
SPH force needs.

Both gather passes (count, fill) write only row ``i`` in iteration ``i``, so they run
in parallel without races. Binning and the symmetrisation are serial O(N) passes.

Periodic dimensions use the minimum-image convention; a periodic box must be at least
twice the largest search radius wide.

The package has one module per job:

* :mod:`~sphastro.core.neighbours.cells`: the cell grid (``build_cells``), the choice of
  its cell side (``choose_cell_size``) and kind (``grid_is_sparse``);
* :mod:`~sphastro.core.neighbours.lists`: the symmetric CSR lists (``neighbour_lists``)
  and their O(N^2) reference (``brute_force_lists``);
* :mod:`~sphastro.core.neighbours.packed`: the lists' packed form (``next_neighbour``,
  ``pack_lists``, ``unpack_lists``, ``row_lengths``);
* :mod:`~sphastro.core.neighbours.verlet`: the local spread of the displacements since a
  build (``displacement_spread``, ``coarse_cell_size``), which tells how long Verlet lists
  stay complete, and ``listed_within``, which checks a list directly.

This package imports only numpy and numba.
"""

from ..pairs import pair_separation
from .cells import MAX_CELLS_PER_AXIS, build_cells, choose_cell_size, grid_is_sparse
from .lists import brute_force_lists, neighbour_lists
from .packed import next_neighbour, pack_lists, row_lengths, unpack_lists
from .verlet import coarse_cell_size, displacement_spread, listed_within

__all__ = [
    "MAX_CELLS_PER_AXIS",
    "brute_force_lists",
    "build_cells",
    "choose_cell_size",
    "coarse_cell_size",
    "displacement_spread",
    "grid_is_sparse",
    "listed_within",
    "neighbour_lists",
    "next_neighbour",
    "pack_lists",
    "pair_separation",
    "row_lengths",
    "unpack_lists",
]
