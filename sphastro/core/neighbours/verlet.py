r"""The local spread of the displacements since a neighbour build (for the Verlet test).

For each particle ``i``, :func:`displacement_spread` bounds :math:`|\delta_i - \delta_j|`
over every ``j`` now within :math:`R_i` of it, from the bounding box of the displacements
in the cells around ``i`` (a fine grid, a coarse one for particles with huge radii, or all
particles); :func:`sphastro.core.sph.verlet_h_limit` turns it into the largest h that
Verlet lists built with radii :math:`R` still cover.

This module imports only numpy and numba.
"""

import numpy as np
from numba import njit, prange

from .._jit import serial_and_parallel
from ..pairs import pair_separation
from .cells import (
    _cell_coords,
    _cube_ranges,
    _row_bounds,
    _row_segment,
    _wrap_cell,
    build_cells,
    cell_sides,
    choose_cell_size,
    grid_is_sparse,
)
from .packed import next_neighbour


@njit(cache=True)
def _cell_boxes(x, d3, dn, lo, size, periodic, cell_size, sparse):
    """Bin the particles into cells of ``cell_size`` and store, per occupied cell, the
    component-wise bounding box of the displacements ``d3`` (columns 0-5: lower x y z,
    upper x y z) and their largest norm ``dn`` (column 6). The occupied cells are
    numbered in the order of their slots in ``order`` (the particles by cell): cell
    ``c`` holds slots ``first[c]`` to ``first[c + 1] - 1``, and ``cell_of[p]`` is the
    cell of slot ``p``. Boxes per cell rather than per slot: with some 20 particles a
    cell (cells of about the median search radius) the boxes and ``first`` hold 3 bytes
    a particle and ``cell_of`` 4, where 7 floats and a link per slot held 64."""
    n = x.shape[0]
    ncell, cell_start, order, keys = build_cells(x, lo, size, periodic, cell_size, sparse)
    csize = cell_sides(size, ncell)
    cell_of = np.empty(n, dtype=np.int32)
    n_cells = 0
    p = 0
    while p < n:
        q = p + 1
        if keys.size > 0:
            while q < n and keys[q] == keys[p]:
                q += 1
        else:
            c0, c1, c2 = _cell_coords(order[p], x, lo, csize, ncell, periodic)
            q = cell_start[(c0 * ncell[1] + c1) * ncell[2] + c2 + 1]
        for t in range(p, q):
            cell_of[t] = n_cells
        n_cells += 1
        p = q
    first = np.empty(n_cells + 1, dtype=np.int64)
    first[n_cells] = n
    box = np.empty((n_cells, 7))
    for c in range(n_cells):
        for k in range(3):
            box[c, k] = np.inf
            box[c, 3 + k] = -np.inf
        box[c, 6] = 0.0
    for t in range(n - 1, -1, -1):
        c = cell_of[t]
        first[c] = t
        j = order[t]
        for k in range(3):
            box[c, k] = min(box[c, k], d3[j, k])
            box[c, 3 + k] = max(box[c, 3 + k], d3[j, k])
        box[c, 6] = max(box[c, 6], dn[j])
    return ncell, cell_start, keys, csize, box, first, cell_of, order


@njit(cache=True, inline="always")
def _cube_box(i, x, ri, lo, periodic, ncell, cell_start, keys, csize, box, first, cell_of,
              limit, out):  # fmt: skip
    """Merge into ``out`` (7 entries, as a row of ``box``) the boxes of the cells that the
    cube of half-width ``ri`` around particle ``i`` overlaps; False (nothing merged) if
    that is more than ``limit`` rows of cells along z."""
    cell = _cell_coords(i, x, lo, csize, ncell, periodic)
    ax, bx, _, ay, by, _, az, bz, _ = _cube_ranges(i, x, ri, lo, csize, cell, ncell, periodic)
    if (bx - ax + 1) * (by - ay + 1) > limit:
        return False
    _merge_cells(cell[0], cell[1], cell[2], ax, bx, ay, by, az, bz, ncell, cell_start, keys,
                 box, first, cell_of, out)  # fmt: skip
    return True


@njit(cache=True, inline="always")
def _merge_cells(c0, c1, c2, ax, bx, ay, by, az, bz, ncell, cell_start, keys, box, first,
                 cell_of, out):  # fmt: skip
    """Merge into ``out`` the boxes of the occupied cells at offsets ``ax..bx``,
    ``ay..by``, ``az..bz`` from cell ``(c0, c1, c2)`` (wrapped where periodic)."""
    cz_lo = c2 + az
    cz_hi = c2 + bz
    for a in range(ax, bx + 1):
        cx, _ = _wrap_cell(c0 + a, ncell[0], 0.0)
        for b in range(ay, by + 1):
            cy, _ = _wrap_cell(c1 + b, ncell[1], 0.0)
            for seg in range(3):
                z0, z1, _ = _row_segment(seg, cz_lo, cz_hi, ncell[2], 0.0)
                if z0 > z1:
                    continue
                p, p1 = _row_bounds(cx, cy, z0, z1, ncell, cell_start, keys)
                while p < p1:  # the first slot of each occupied cell of the row
                    c = cell_of[p]
                    for k in range(3):
                        out[k] = min(out[k], box[c, k])
                        out[3 + k] = max(out[3 + k], box[c, 3 + k])
                    out[6] = max(out[6], box[c, 6])
                    p = first[c + 1]


@njit(cache=True, inline="always")
def _empty_box(out):
    """``out`` as the box of no displacements (to merge into)."""
    for k in range(3):
        out[k] = np.inf
        out[3 + k] = -np.inf
    out[6] = 0.0


MEMO = 8
"""Cube ranges remembered per cell by :func:`displacement_spread`: the particles of one
cell whose cubes overlap the same cells share the merged box (at most 2 ranges per axis
for radii up to a cell's side, so 8 in 3D)."""


def _displacement_spread_impl(x, delta, radius, lo, size, periodic, cell_size, sparse,
                              coarse, sparse_coarse, spread):  # fmt: skip
    n, dim = x.shape
    if dim == 3:
        d3 = delta  # (read only)
    else:
        d3 = np.zeros((n, 3))
        for j in range(n):
            for k in range(dim):
                d3[j, k] = delta[j, k]
    dn = np.empty(n)
    for j in range(n):
        r2 = 0.0
        for k in range(3):
            r2 += d3[j, k] * d3[j, k]
        dn[j] = np.sqrt(r2)
    # Two grids: cells of about the median radius, and coarse cells for the particles
    # (debris) whose cube would cover more than 7 x 7 rows of fine cells. Past 7 x 7
    # coarse rows, the box of all particles (still a bound).
    ncell, cell_start, keys, csize, box, first, cell_of, order = _cell_boxes(
        x, d3, dn, lo, size, periodic, cell_size, sparse)  # fmt: skip
    ncell2, cell_start2, keys2, csize2, box2, first2, cell_of2, _ = _cell_boxes(
        x, d3, dn, lo, size, periodic, coarse, sparse_coarse)  # fmt: skip
    whole = np.empty(7)
    _empty_box(whole)
    for c in range(box.shape[0]):
        for k in range(3):
            whole[k] = min(whole[k], box[c, k])
            whole[3 + k] = max(whole[3 + k], box[c, 3 + k])
        whole[6] = max(whole[6], box[c, 6])
    # Cell by cell (the occupied fine cells): the merged box depends only on the cell
    # and the cube's ranges of cells, so a cell's particles with the same ranges share it
    # (min and max are exact: the same box as merged per particle).
    n_cells = box.shape[0]
    for c in prange(n_cells):
        memo_key = np.empty((MEMO, 6), dtype=np.int64)
        memo_box = np.empty((MEMO, 7))
        n_memo = 0
        out = np.empty(7)
        for t in range(first[c], first[c + 1]):
            i = order[t]
            ri = radius[i]
            cell = _cell_coords(i, x, lo, csize, ncell, periodic)
            ax, bx, _, ay, by, _, az, bz, _ = _cube_ranges(i, x, ri, lo, csize, cell, ncell,
                                                           periodic)  # fmt: skip
            if (bx - ax + 1) * (by - ay + 1) <= 49:
                hit = -1
                for e in range(min(n_memo, MEMO)):
                    if (memo_key[e, 0] == ax and memo_key[e, 1] == bx and memo_key[e, 2] == ay
                            and memo_key[e, 3] == by and memo_key[e, 4] == az
                            and memo_key[e, 5] == bz):  # fmt: skip
                        hit = e
                        break
                if hit >= 0:
                    out[:] = memo_box[hit]
                else:
                    _empty_box(out)
                    _merge_cells(cell[0], cell[1], cell[2], ax, bx, ay, by, az, bz, ncell,
                                 cell_start, keys, box, first, cell_of, out)  # fmt: skip
                    e = n_memo % MEMO
                    memo_key[e, 0], memo_key[e, 1], memo_key[e, 2] = ax, bx, ay
                    memo_key[e, 3], memo_key[e, 4], memo_key[e, 5] = by, az, bz
                    memo_box[e] = out
                    n_memo += 1
            else:
                # Debris whose cube would cover more than 7 x 7 rows of fine cells: the
                # coarse grid, and past 7 x 7 of its rows, the box of all particles.
                _empty_box(out)
                if not _cube_box(i, x, ri, lo, periodic, ncell2, cell_start2, keys2, csize2,
                                 box2, first2, cell_of2, 49, out):  # fmt: skip
                    out[:] = whole
            # Two bounds on |delta_i - delta_j|: the distance from delta_i to the farthest
            # corner of the box (Galilean-relative; delta_i is in the box, so this is at
            # most its diagonal, and half of it for delta_i at the centre), and
            # |delta_i| + max |delta_j| (tighter when the motions point every way).
            far2 = 0.0
            for k in range(3):
                far2 += max(d3[i, k] - out[k], out[3 + k] - d3[i, k]) ** 2
            spread[i] = min(np.sqrt(far2), dn[i] + out[6])


def coarse_cell_size(radius, cell_size) -> float:
    """Side of :func:`displacement_spread`'s coarse grid: half the 99th-percentile
    radius, at least twice ``cell_size`` (a coarse grid as fine as the other would not
    help the particles that fall back to it)."""
    if radius.size == 0:
        return 2.0 * float(cell_size)
    return max(2.0 * float(cell_size), 0.5 * float(np.percentile(radius, 99)))


_displacement_spread_serial, _displacement_spread_parallel = serial_and_parallel(
    _displacement_spread_impl
)


def displacement_spread(x, delta, radius, lo, size, periodic, cell_size, coarse_size=None, *,
                        parallel=True):  # fmt: skip
    r"""Local spread of the displacements: for each particle ``i``, the smaller of the
    distance from :math:`\delta_i` to the farthest corner of the component-wise bounding
    box of the displacements :math:`\delta_j` and :math:`|\delta_i| + \max_j
    |\delta_j|`, over all particles in the cells that the cube :math:`|x - x_i|_\infty
    \le R_i` overlaps (current positions).

    This bounds :math:`|\delta_i - \delta_j|` for every ``j`` now within :math:`R_i` of
    ``i`` (``i`` itself is in its own cell), which is what a Verlet list needs (see
    :func:`sphastro.core.sph.verlet_h_limit`). It is Galilean-relative and local: a body
    moving as a whole has a spread of zero however far it moved, and fast debris
    elsewhere does not widen it. A particle whose cube covers more than 7 x 7 rows of
    cells uses a coarse grid (cells of half the 99th-percentile radius, at least two
    fine cells), and past 7 x 7 rows of those the box of all particles (still a bound).
    The particles of one cell whose cubes overlap the same cells share one merged box
    (up to ``MEMO`` per cell): the same spread as merging per particle, to the bit.

    Parameters
    ----------
    x : (N, d) float64 array
        Current positions.
    delta : (N, d) float64 array
        Displacements since the lists were built.
    radius : (N,) float64 array
        Search radii of the build.
    lo, size, periodic
        The search box (as for :func:`neighbour_lists`).
    cell_size : float
        Cell side of the binning (any positive value gives a valid bound; about the
        median radius gives the tightest at a small cost).
    coarse_size : float, optional
        Cell side of the coarse grid; default :func:`coarse_cell_size` of ``radius``
        (pass it when the radii are those of a build reused over many calls).
    parallel : bool

    Returns
    -------
    spread : (N,) float64 array
    """
    n = x.shape[0]
    spread = np.empty(n)
    cell_size = float(cell_size)
    coarse = coarse_cell_size(radius, cell_size) if coarse_size is None else float(coarse_size)
    sparse = grid_is_sparse(n, size, cell_size)
    sparse_coarse = grid_is_sparse(n, size, coarse)
    fn = _displacement_spread_parallel if parallel else _displacement_spread_serial
    fn(x, delta, radius, lo, size, periodic, cell_size, sparse, coarse, sparse_coarse, spread)
    return spread


def _listed_within_impl(x, queries, reach, start, words, lo, size, periodic, cell_size, sparse,
                        out):  # fmt: skip
    dim = x.shape[1]
    ncell, cell_start, order, keys = build_cells(x, lo, size, periodic, cell_size, sparse)
    csize = cell_sides(size, ncell)
    limit = max(x.shape[0] // 2, 1)
    for q in prange(queries.size):
        i = queries[q]
        r2 = reach[q] * reach[q]
        dx = np.empty(dim)
        listed = 0
        p = start[i]
        end = start[i + 1]
        while p < end:
            j, p = next_neighbour(words, p, i)
            if pair_separation(x, i, j, size, periodic, dx) < r2:
                listed += 1
        near = 0
        cell = _cell_coords(i, x, lo, csize, ncell, periodic)
        ax, bx, _, ay, by, _, az, bz, _ = _cube_ranges(i, x, reach[q], lo, csize, cell, ncell,
                                                       periodic)  # fmt: skip
        if (bx - ax + 1) * (by - ay + 1) > limit:
            for j in range(x.shape[0]):
                if pair_separation(x, i, j, size, periodic, dx) < r2:
                    near += 1
        else:
            for a in range(ax, bx + 1):
                cx, _ = _wrap_cell(cell[0] + a, ncell[0], 0.0)
                for b in range(ay, by + 1):
                    cy, _ = _wrap_cell(cell[1] + b, ncell[1], 0.0)
                    for seg in range(3):
                        z0, z1, _ = _row_segment(seg, cell[2] + az, cell[2] + bz, ncell[2], 0.0)
                        if z0 > z1:
                            continue
                        t, t1 = _row_bounds(cx, cy, z0, z1, ncell, cell_start, keys)
                        for u in range(t, t1):
                            if pair_separation(x, i, order[u], size, periodic, dx) < r2:
                                near += 1
        out[q] = near == listed


_listed_within_serial, _listed_within_parallel = serial_and_parallel(_listed_within_impl)


def listed_within(x, queries, reach, start, words, lo, size, periodic, *, parallel=True):
    r"""Whether the neighbour list of each of ``queries`` holds every particle now within
    its ``reach``: ``out[q]`` is true when every ``j`` with :math:`|\mathbf{x}_i -
    \mathbf{x}_j| < r_q` (``i = queries[q]``, itself included; minimum image on periodic
    axes) is in row ``i`` of the packed lists ``(start, words)``.

    A direct check, not a bound: the particles within the reach are counted twice, once
    over row ``i`` and once over the cells (of about the median reach, binned at the
    current positions) that the cube of half-width :math:`r_q` overlaps, with the same
    separations; the listed ones are among them, so equal counts mean the same set. For
    the few particles that fail the bound of :func:`displacement_spread` (which is some
    2.5 times the largest relative displacement of the particles actually near, measured
    on the default collision), this keeps lists that are still complete.

    Parameters
    ----------
    x : (N, d) float64 array
        Current positions.
    queries : (Q,) int array
        The particles to check.
    reach : (Q,) float64 array
        Their reach.
    start, words
        Packed CSR lists (:mod:`~sphastro.core.neighbours.packed`).
    lo, size, periodic
        The search box (as for :func:`~sphastro.core.neighbours.neighbour_lists`).
    parallel : bool

    Returns
    -------
    out : (Q,) bool array
    """
    queries = np.ascontiguousarray(queries, dtype=np.int64)
    reach = np.ascontiguousarray(reach, dtype=np.float64)
    out = np.zeros(queries.size, dtype=np.bool_)
    if queries.size == 0:
        return out
    cell_size = max(choose_cell_size(reach, size)[0], 1e-300)
    sparse = grid_is_sparse(x.shape[0], size, cell_size)
    fn = _listed_within_parallel if parallel else _listed_within_serial
    fn(x, queries, reach, start, words, lo, size, periodic, cell_size, sparse, out)
    return out
