"""The cell grid of the neighbour search: binning, the cell side, the cells a cube overlaps.

Particles are binned into cubic cells (:func:`build_cells`): a dense grid (a counting
sort) or, when a dense one would have many more cells than particles, a sparse one
(particles sorted by flat cell key, :func:`grid_is_sparse`). The cell side is about the
median search radius (:func:`choose_cell_size`). The inline helpers find the cells that
the cube of half-width ``R`` around a particle overlaps, as rows along z (wrapped on
periodic axes), for the gather of :mod:`~sphastro.core.neighbours.lists` and the boxes of
:mod:`~sphastro.core.neighbours.verlet`.

This module imports only numpy and numba.
"""

import numpy as np
from numba import njit

#: Cells per axis at most (so a flat cell key fits in 63 bits).
MAX_CELLS_PER_AXIS = 1 << 20
#: A sparse grid keeps the offsets of its columns of cells along z (one per cell in x and
#: y) where there are at most this many columns per particle (plus 64): then no sparse
#: grid holds more than a dense one may (:func:`grid_is_sparse`: ~4 cells a particle).
COLUMNS_PER_PARTICLE = 4


@njit(cache=True)
def build_cells(x, lo, size, periodic, cell_size, sparse):
    """Bin particles into cells: a dense grid (counting sort) or, when the grid would be
    much larger than the number of particles (a compact cluster plus distant particles),
    a sparse one (particles sorted by flat cell key, cells found by binary search within
    their column of cells).

    Parameters
    ----------
    x : (N, d) float64 array
        Positions.
    lo, size : (d,) float64 arrays
        Lower corner and extent of the box (for non-periodic dimensions, the bounding box of
        the particles).
    periodic : (d,) bool array
    cell_size : float
        Smallest cell side (the box is cut into ``floor(size / cell_size)`` cells).
    sparse : bool
        Use the sparse grid.

    Returns
    -------
    ncell : (3,) int64 array
        Number of cells along each axis (1 for unused axes).
    cell_start : int64 array
        CSR offsets into ``order``: for each cell (``ncell_total + 1``) on a dense grid;
        on a sparse one, for each column of cells along z (``ncell[0] * ncell[1] + 1``;
        empty where there are more than :data:`COLUMNS_PER_PARTICLE` columns a
        particle).
    order : (N,) int32 array
        Particle indices sorted by cell.
    keys : (N,) int64 array
        Sorted flat cell keys of ``order`` (empty when dense).

    Notes
    -----
    A particle's cell is not stored: :func:`_cell_coords` computes it again from its
    position where it is needed (the particle's own cell, once per gathered row), with
    the same arithmetic, so the same cell. Stored, the coordinates were 24 bytes a
    particle per grid, and a build holds two grids.
    """
    n, dim = x.shape
    ncell = np.ones(3, dtype=np.int64)
    for k in range(dim):
        nk = int(np.floor(size[k] / cell_size))
        ncell[k] = min(max(nk, 1), MAX_CELLS_PER_AXIS)
    csize = cell_sides(size, ncell)
    flat = np.empty(n, dtype=np.int64)
    for i in range(n):
        c0, c1, c2 = _cell_coords(i, x, lo, csize, ncell, periodic)
        flat[i] = (c0 * ncell[1] + c1) * ncell[2] + c2
    if sparse:
        order = np.argsort(flat, kind="mergesort")
        keys = flat[order]
        ncol = ncell[0] * ncell[1]
        cols = np.empty(0, dtype=np.int64)
        if ncol <= COLUMNS_PER_PARTICLE * n + 64:
            cols = np.zeros(ncol + 1, dtype=np.int64)
            for p in range(n):
                cols[keys[p] // ncell[2] + 1] += 1
            for c in range(ncol):
                cols[c + 1] += cols[c]
        return ncell, cols, order.astype(np.int32), keys
    ntot = ncell[0] * ncell[1] * ncell[2]
    counts = np.zeros(ntot + 1, dtype=np.int64)
    for i in range(n):
        counts[flat[i] + 1] += 1
    cell_start = np.cumsum(counts)
    fill = cell_start[:-1].copy()
    order = np.empty(n, dtype=np.int32)
    for i in range(n):
        order[fill[flat[i]]] = i
        fill[flat[i]] += 1
    return ncell, cell_start, order, np.empty(0, dtype=np.int64)


@njit(cache=True)
def cell_sides(size, ncell):
    """The cells' sides, ``size / ncell`` on each axis of ``size`` (``ncell`` =
    ``floor(size / cell_size)``, so the cells tile the box and are at least
    ``cell_size`` wide)."""
    dim = size.shape[0]
    csize = np.empty(dim)
    for k in range(dim):
        csize[k] = size[k] / ncell[k]
    return csize


@njit(cache=True, inline="always")
def _cell_coord(xk, lok, csk, nk, periodic_k):
    """The cell along one axis of a particle at ``xk``: wrapped on a periodic axis,
    clamped into the grid on an open one."""
    c = int(np.floor((xk - lok) / csk))
    if periodic_k:
        return c % nk
    return min(max(c, 0), nk - 1)


@njit(cache=True, inline="always")
def _cell_coords(i, x, lo, csize, ncell, periodic):
    """The cell ``(c0, c1, c2)`` of particle ``i`` in the grid of :func:`build_cells`
    (0 on unused axes)."""
    dim = x.shape[1]
    c0 = _cell_coord(x[i, 0], lo[0], csize[0], ncell[0], periodic[0])
    c1 = _cell_coord(x[i, 1], lo[1], csize[1], ncell[1], periodic[1]) if dim > 1 else 0
    c2 = _cell_coord(x[i, 2], lo[2], csize[2], ncell[2], periodic[2]) if dim > 2 else 0
    return c0, c1, c2


@njit(cache=True, inline="always")
def _row_segment(seg, cz_lo, cz_hi, nz, lz):
    """Part ``seg`` of the z cells ``cz_lo..cz_hi`` of a row (0: below the grid, 1: in
    it, 2: above it; the outer two wrapped on a periodic axis, empty on an open one):
    first and last cell, and the shift to add to x_i - x_j. Empty when first > last."""
    if seg == 0:
        return cz_lo + nz, min(cz_hi, -1) + nz, lz
    if seg == 1:
        return max(cz_lo, 0), min(cz_hi, nz - 1), 0.0
    return max(cz_lo, nz) - nz, cz_hi - nz, -lz


@njit(cache=True, inline="always")
def _row_bounds(cx, cy, c0, c1, ncell, cell_start, keys):
    """Range of ``order`` holding the cells ``(cx, cy, c0..c1)``: consecutive flat keys,
    so one contiguous range (dense: two offsets; sparse: two binary searches for the
    whole row instead of two per cell, within the column's keys where the grid has its
    columns' offsets, else within all keys). The columns' offsets cut a late state of
    the default collision's build (sparse grids, debris) by about a tenth, 1 thread."""
    f0 = (cx * ncell[1] + cy) * ncell[2] + c0
    f1 = f0 + (c1 - c0)
    if keys.size == 0:
        return cell_start[f0], cell_start[f1 + 1]
    if cell_start.size == 0:
        return np.searchsorted(keys, f0, side="left"), np.searchsorted(keys, f1, side="right")
    col = cx * ncell[1] + cy
    a = cell_start[col]
    b = cell_start[col + 1]
    if a == b:
        return a, a
    column = keys[a:b]
    return (a + np.searchsorted(column, f0, side="left"),
            a + np.searchsorted(column, f1, side="right"))  # fmt: skip


@njit(cache=True, inline="always")
def _axis_range(xk, ri, lok, csk, ck, nk, periodic_k):
    """Cells to visit along one axis, as offsets ``lo..hi`` from cell ``ck``: those that
    the interval ``[x - R, x + R]`` overlaps (not a fixed reach ``ceil(R / cell)``, which
    for R just above the cell side scans 5 cells per axis instead of 3). Also whether the
    interval covers the whole (periodic) axis, in which case every cell is visited once
    and separations need the minimum-image test per pair."""
    t = (xk - lok) / csk
    rc = int(np.floor(t))
    a = int(np.floor(t - ri / csk)) - rc
    b = int(np.floor(t + ri / csk)) - rc
    if periodic_k:
        if b - a + 1 >= nk:
            return -ck, nk - 1 - ck, True
        return a, b, False
    # On an open axis ck is rc clamped to the grid, and the visited range is clamped too
    # (a superset of the cells the interval overlaps).
    return max(min(a, 0), -ck), min(max(b, 0), nk - 1 - ck), False


@njit(cache=True, inline="always")
def _cube_ranges(i, x, ri, lo, csize, cell, ncell, periodic):
    """:func:`_axis_range` on each axis for the cube of half-width ``ri`` around particle
    ``i``, whose cell is ``cell`` (:func:`_cell_coords`; unused axes: the single cell 0)."""
    dim = x.shape[1]
    ax, bx, fx = _axis_range(x[i, 0], ri, lo[0], csize[0], cell[0], ncell[0], periodic[0])
    ay, by, fy = (0, 0, False)
    az, bz, fz = (0, 0, False)
    if dim > 1:
        ay, by, fy = _axis_range(x[i, 1], ri, lo[1], csize[1], cell[1], ncell[1], periodic[1])
    if dim > 2:
        az, bz, fz = _axis_range(x[i, 2], ri, lo[2], csize[2], cell[2], ncell[2], periodic[2])
    return ax, bx, fx, ay, by, fy, az, bz, fz


@njit(cache=True, inline="always")
def _wrap_cell(cc, nk, length):
    """Wrapped cell index and the shift to add to x_i - x_j for particles in it."""
    if cc < 0:
        return cc + nk, length
    if cc >= nk:
        return cc - nk, -length
    return cc, 0.0


def choose_cell_size(radius, size) -> tuple[float, bool]:
    """Cell side and grid kind.

    The side is the median search radius, but at least a quarter of the 90th percentile
    (so 90% of the particles scan at most 9 cells per axis). Percentiles, not the
    maximum: a few distant particles with huge smoothing lengths must not make the cells
    so large that a dense cluster falls into a handful of them (O(N^2)). The grid is
    sparse (sorted cell keys) when a dense one would have more than ~4 cells per
    particle, as for a compact cluster in a large bounding box. (Where the percentile's
    floor makes the cells coarse for most particles, the neighbour lists' build gathers
    their rows on a second, finer grid: see :func:`sphastro.core.neighbours.neighbour_lists`.)
    """
    cs = max(float(np.median(radius)), 0.25 * float(np.percentile(radius, 90)))
    return cs, grid_is_sparse(radius.size, size, cs)


def grid_is_sparse(n, size, cell_size) -> bool:
    """Whether a grid of ``cell_size`` cells over ``size`` for ``n`` particles should be
    sparse: a dense one would have more than ~4 cells per particle."""
    ncells = float(np.prod(np.minimum(np.maximum(size / cell_size, 1.0), MAX_CELLS_PER_AXIS)))
    return ncells > 4 * n + 64
