"""Neighbour search with a uniform cell list, in 1, 2 and 3 dimensions.

Particles are binned into cubic cells of side about the median search radius; particle
``i`` scans the cells within its own radius ``R_i`` (gather), and a second O(N) pass adds
each pair found from one side only to the other particle's list. The result is a
compressed-sparse-row (CSR) neighbour list: the neighbours of particle ``i`` are
``index[start[i]:start[i + 1]]`` (``i`` itself included). The list is *symmetric*
(``j`` is a neighbour of ``i`` iff ``|x_i - x_j| < max(R_i, R_j)``), as the symmetric
SPH force needs.

Both gather passes (count, fill) write only row ``i`` in iteration ``i``, so they run
in parallel without races. Binning and the symmetrisation are serial O(N) passes.

Periodic dimensions use the minimum-image convention; a periodic box must be at least
twice the largest search radius wide.

This module imports only numpy and numba.
"""

import numpy as np
from numba import njit, prange

from ._jit import serial_and_parallel

#: Cells per axis at most (so a flat cell key fits in 63 bits).
MAX_CELLS_PER_AXIS = 1 << 20


@njit(cache=True)
def build_cells(x, lo, size, periodic, cell_size, sparse):
    """Bin particles into cells: a dense grid (counting sort) or, when the grid would be
    much larger than the number of particles (a compact cluster plus distant particles),
    a sparse one (particles sorted by flat cell key, cells found by binary search).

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
    cell_start : (ncell_total + 1,) int64 array
        CSR offsets into ``order`` for each cell (empty when sparse).
    order : (N,) int64 array
        Particle indices sorted by cell.
    coords : (N, 3) int64 array
        Cell coordinates of each particle.
    keys : (N,) int64 array
        Sorted flat cell keys of ``order`` (empty when dense).
    """
    n, dim = x.shape
    ncell = np.ones(3, dtype=np.int64)
    for k in range(dim):
        nk = int(np.floor(size[k] / cell_size))
        ncell[k] = min(max(nk, 1), MAX_CELLS_PER_AXIS)
    csize = np.empty(dim)
    for k in range(dim):
        # ncell = floor(size / cell_size), so cells tile the box and are >= cell_size wide.
        csize[k] = size[k] / ncell[k]
    coords = np.zeros((n, 3), dtype=np.int64)
    for i in range(n):
        for k in range(dim):
            c = int(np.floor((x[i, k] - lo[k]) / csize[k]))
            if periodic[k]:
                c %= ncell[k]
            else:
                c = min(max(c, 0), ncell[k] - 1)
            coords[i, k] = c
    flat = np.empty(n, dtype=np.int64)
    for i in range(n):
        flat[i] = (coords[i, 0] * ncell[1] + coords[i, 1]) * ncell[2] + coords[i, 2]
    if sparse:
        order = np.argsort(flat, kind="mergesort")
        return ncell, np.empty(0, dtype=np.int64), order, coords, flat[order]
    ntot = ncell[0] * ncell[1] * ncell[2]
    counts = np.zeros(ntot + 1, dtype=np.int64)
    for i in range(n):
        counts[flat[i] + 1] += 1
    cell_start = np.cumsum(counts)
    fill = cell_start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        order[fill[flat[i]]] = i
        fill[flat[i]] += 1
    return ncell, cell_start, order, coords, np.empty(0, dtype=np.int64)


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
    whole row instead of two per cell)."""
    f0 = (cx * ncell[1] + cy) * ncell[2] + c0
    f1 = f0 + (c1 - c0)
    if keys.size == 0:
        return cell_start[f0], cell_start[f1 + 1]
    return np.searchsorted(keys, f0, side="left"), np.searchsorted(keys, f1, side="right")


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
def _cube_ranges(i, x, ri, lo, csize, coords, ncell, periodic):
    """:func:`_axis_range` on each axis for the cube of half-width ``ri`` around particle
    ``i`` (unused axes: the single cell 0)."""
    dim = x.shape[1]
    ax, bx, fx = _axis_range(x[i, 0], ri, lo[0], csize[0], coords[i, 0], ncell[0], periodic[0])
    ay, by, fy = (0, 0, False)
    az, bz, fz = (0, 0, False)
    if dim > 1:
        ay, by, fy = _axis_range(x[i, 1], ri, lo[1], csize[1], coords[i, 1], ncell[1],
                                 periodic[1])  # fmt: skip
    if dim > 2:
        az, bz, fz = _axis_range(x[i, 2], ri, lo[2], csize[2], coords[i, 2], ncell[2],
                                 periodic[2])  # fmt: skip
    return ax, bx, fx, ay, by, fy, az, bz, fz


@njit(cache=True, inline="always")
def _wrap_cell(cc, nk, length):
    """Wrapped cell index and the shift to add to x_i - x_j for particles in it."""
    if cc < 0:
        return cc + nk, length
    if cc >= nk:
        return cc - nk, -length
    return cc, 0.0


@njit(cache=True, inline="always")
def _min_image(d, length, full):
    if full:
        if d > 0.5 * length:
            return d - length
        if d < -0.5 * length:
            return d + length
    return d


@njit(cache=True, inline="always")
def pair_separation(x, i, j, size, periodic, dx):
    """Fill ``dx`` with x_i - x_j (minimum image on periodic axes); return r^2."""
    r2 = 0.0
    for k in range(x.shape[1]):
        d = x[i, k] - x[j, k]
        if periodic[k]:
            L = size[k]
            if d > 0.5 * L:
                d -= L
            elif d < -0.5 * L:
                d += L
        dx[k] = d
        r2 += d * d
    return r2


@njit(cache=True, inline="always")
def _gather(i, x, radius, xs, rs, lo, size, periodic, ncell, csize, cell_start, keys, order,
            coords, out, asym, write):  # fmt: skip
    """Count the j with |x_i - x_j| < R_i and, with ``write``, store them in ``out`` and
    flag in ``asym`` the ones with |x_i - x_j| >= R_j (i is then not in j's gather list),
    as many as ``out`` has room for. Return the count (all of them, stored or not).

    ``xs`` and ``rs`` are the positions and radii in cell order (``xs[p] = x[order[p]]``):
    a cell's particles are then contiguous in memory, which halves the cost of the scan
    against reading ``x[order[p]]`` (measured: 2 x 10^4 planet particles, serial).

    Periodic wrapping is applied per cell (a shift), not per pair, except on an axis that
    the search radius covers entirely."""
    dim = x.shape[1]
    ri = radius[i]
    ri2 = ri * ri
    ax0, bx0, fx, ay0, by0, fy, az0, bz0, fz = _cube_ranges(i, x, ri, lo, csize, coords, ncell,
                                                            periodic)  # fmt: skip
    lx = size[0]
    ly = size[1] if dim > 1 else 0.0
    lz = size[2] if dim > 2 else 0.0
    x0 = x[i, 0]
    y0 = x[i, 1] if dim > 1 else 0.0
    z0 = x[i, 2] if dim > 2 else 0.0
    count = 0
    n_rows = (bx0 - ax0 + 1) * (by0 - ay0 + 1)
    # The cells of a row along z are one contiguous range of the cell order, found with
    # two binary searches on a sparse grid (~30x a pair test) or two offsets on a dense
    # one (~2x). Past that many rows, testing every particle once is cheaper. This is
    # what keeps particles with huge h (ejecta far from a collision, an isolated particle)
    # from dominating the search: measured on a merged pair of 10^4-particle planets with
    # debris, 6 s -> 0.3 s per build (serial).
    limit = x.shape[0] // 32 if keys.size > 0 else x.shape[0] // 2
    if n_rows > limit:
        for j in range(x.shape[0]):
            d = _min_image(x0 - x[j, 0], lx, periodic[0])
            r2 = d * d
            if dim > 1:
                d = _min_image(y0 - x[j, 1], ly, periodic[1])
                r2 += d * d
            if dim > 2:
                d = _min_image(z0 - x[j, 2], lz, periodic[2])
                r2 += d * d
            if r2 < ri2:
                if write and count < out.size:
                    out[count] = j
                    asym[count] = r2 >= radius[j] * radius[j]
                count += 1
        return count
    cz_lo = coords[i, 2] + az0
    cz_hi = coords[i, 2] + bz0
    for a in range(ax0, bx0 + 1):
        cx, sx = _wrap_cell(coords[i, 0] + a, ncell[0], lx)
        for b in range(ay0, by0 + 1):
            cy, sy = _wrap_cell(coords[i, 1] + b, ncell[1], ly)
            for seg in range(3):
                c0, c1, sz = _row_segment(seg, cz_lo, cz_hi, ncell[2], lz)
                if c0 > c1:
                    continue
                p0, p1 = _row_bounds(cx, cy, c0, c1, ncell, cell_start, keys)
                for p in range(p0, p1):
                    d = _min_image(x0 - xs[p, 0] + sx, lx, fx)
                    r2 = d * d
                    if dim > 1:
                        d = _min_image(y0 - xs[p, 1] + sy, ly, fy)
                        r2 += d * d
                    if dim > 2:
                        d = _min_image(z0 - xs[p, 2] + sz, lz, fz)
                        r2 += d * d
                    if r2 < ri2:
                        if write and count < out.size:
                            out[count] = order[p]
                            asym[count] = r2 >= rs[p] * rs[p]
                        count += 1
    return count


@njit(cache=True)
def _csr_rows(lengths):
    """CSR offsets for rows of these lengths, and the (unfilled) index and flag arrays."""
    n = lengths.size
    offsets = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        offsets[i + 1] = offsets[i] + lengths[i]
    return offsets, np.empty(offsets[n], dtype=np.int64), np.empty(offsets[n], dtype=np.bool_)


def _neighbour_lists_impl(x, radius, lo, size, periodic, cell_size, sparse, room):
    n = x.shape[0]
    ncell, cell_start, order, coords, keys = build_cells(x, lo, size, periodic, cell_size, sparse)
    xs = np.empty_like(x)
    rs = np.empty_like(radius)
    for p in range(n):
        xs[p] = x[order[p]]
        rs[p] = radius[order[p]]
    csize = np.empty(x.shape[1])
    for k in range(x.shape[1]):
        csize[k] = size[k] / ncell[k]  # as in build_cells
    # Gather lists G(i) = {j : r_ij < R_i}, each i writing its own row. With a guess of
    # their lengths (``room``, e.g. the last build's), one pass over the pairs fills the
    # rows and counts them exactly; the rows that overflowed are gathered again with
    # the room they need. Without one (room of size 0): count, then fill.
    dummy = np.empty(0, dtype=np.int64)
    dummy_b = np.empty(0, dtype=np.bool_)
    counts = np.empty(n, dtype=np.int64)
    if room.size == 0:
        for i in prange(n):
            counts[i] = _gather(i, x, radius, xs, rs, lo, size, periodic, ncell, csize,
                                cell_start, keys, order, coords, dummy, dummy_b, False)  # fmt: skip
        room = counts.copy()
    gstart, gindex, asym = _csr_rows(room)
    for i in prange(n):
        a, b = gstart[i], gstart[i + 1]
        counts[i] = _gather(i, x, radius, xs, rs, lo, size, periodic, ncell, csize,
                            cell_start, keys, order, coords, gindex[a:b], asym[a:b],
                            True)  # fmt: skip
    over = np.flatnonzero(counts > room)
    if over.size > 0:
        # Move the rows to room of the exact counts, and gather the overflowed ones again.
        exact, g2, a2 = _csr_rows(counts)
        for i in prange(n):
            if counts[i] <= room[i]:
                for p in range(counts[i]):
                    g2[exact[i] + p] = gindex[gstart[i] + p]
                    a2[exact[i] + p] = asym[gstart[i] + p]
        for t in prange(over.size):
            i = over[t]
            a, b = exact[i], exact[i + 1]
            _gather(i, x, radius, xs, rs, lo, size, periodic, ncell, csize, cell_start, keys,
                    order, coords, g2[a:b], a2[a:b], True)  # fmt: skip
        gstart, gindex, asym = exact, g2, a2
    # Symmetrise: j in G(i) with r_ij >= R_j means j must also list i. Copying the rows
    # runs in parallel; only the (few) one-sided pairs are scattered serially.
    extra = np.zeros(n, dtype=np.int64)
    for i in range(n):
        for p in range(gstart[i], gstart[i] + counts[i]):
            if asym[p]:
                extra[gindex[p]] += 1
    start = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        start[i + 1] = start[i] + counts[i] + extra[i]
    index = np.empty(start[n], dtype=np.int64)
    for i in prange(n):
        a = gstart[i]
        o = start[i]
        for p in range(counts[i]):
            index[o + p] = gindex[a + p]
    fill = np.empty(n, dtype=np.int64)
    for i in range(n):
        fill[i] = start[i] + counts[i]
    for i in range(n):
        for p in range(gstart[i], gstart[i] + counts[i]):
            if asym[p]:
                j = gindex[p]
                index[fill[j]] = i
                fill[j] += 1
    return start, index


_neighbour_lists_serial, _neighbour_lists_parallel = serial_and_parallel(_neighbour_lists_impl)


def choose_cell_size(radius, size) -> tuple[float, bool]:
    """Cell side and grid kind.

    The side is the median search radius, but at least a quarter of the 90th percentile
    (so 90% of the particles scan at most 9 cells per axis). Percentiles, not the
    maximum: a few distant particles with huge smoothing lengths must not make the cells
    so large that a dense cluster falls into a handful of them (O(N^2)). The grid is
    sparse (sorted cell keys) when a dense one would have more than ~4 cells per
    particle, as for a compact cluster in a large bounding box.
    """
    cs = max(float(np.median(radius)), 0.25 * float(np.percentile(radius, 90)))
    return cs, grid_is_sparse(radius.size, size, cs)


def grid_is_sparse(n, size, cell_size) -> bool:
    """Whether a grid of ``cell_size`` cells over ``size`` for ``n`` particles should be
    sparse: a dense one would have more than ~4 cells per particle."""
    ncells = float(np.prod(np.minimum(np.maximum(size / cell_size, 1.0), MAX_CELLS_PER_AXIS)))
    return ncells > 4 * n + 64


def neighbour_lists(x, radius, lo, size, periodic, *, parallel=True, room=None):
    """Symmetric neighbour lists: ``j`` in list ``i`` iff ``|x_i - x_j| < max(R_i, R_j)``.

    Parameters
    ----------
    x : (N, d) float64 array
        Positions (code units).
    radius : (N,) float64 array
        Search radius of each particle (kernel support plus a skin).
    lo, size : (d,) float64 arrays
        Box lower corner and extent; on non-periodic axes any box containing the particles.
    periodic : (d,) bool array
    parallel : bool
        Use the threaded version.
    room : (N,) int array, optional
        A guess of the length of each particle's list (the last build's lengths, when
        the lists are rebuilt every few steps). Then a single pass over the pairs fills
        the lists (only those longer than guessed are gathered twice); without it, the
        pairs are counted in one pass and stored in a second. The result is the same.

    Returns
    -------
    start : (N + 1,) int64 array
    index : (start[-1],) int64 array
        CSR neighbour lists, each including the particle itself.
    """
    rmax = float(radius.max())
    if np.any(periodic & (size < 2.0 * rmax)):
        raise ValueError(
            "neighbour search: a periodic box must be at least twice the largest search "
            f"radius ({rmax:g}) wide; got box size {size}"
        )
    fn = _neighbour_lists_parallel if parallel else _neighbour_lists_serial
    cell_size, sparse = choose_cell_size(radius, size)
    if room is None or len(room) != x.shape[0]:
        room = np.empty(0, dtype=np.int64)
    else:
        # A margin over the guess: lists grow as the gas compresses.
        room = (np.asarray(room, dtype=np.int64) * 5) // 4 + 8
    return fn(x, radius, lo, size, periodic, cell_size, sparse, room)


def brute_force_lists(x, radius, size, periodic):
    """O(N^2) reference for tests: the same symmetric lists, built pair by pair."""
    n, dim = x.shape
    d = x[:, None, :] - x[None, :, :]
    for k in range(dim):
        if periodic[k]:
            d[..., k] -= size[k] * np.round(d[..., k] / size[k])
    r = np.sqrt((d**2).sum(-1))
    rmax = np.maximum(radius[:, None], radius[None, :])
    return [np.flatnonzero(r[i] < rmax[i]) for i in range(n)]


@njit(cache=True)
def _cell_boxes(x, d3, dn, lo, size, periodic, cell_size, sparse):
    """Bin the particles into cells of ``cell_size`` and store, per occupied cell at its
    first slot in ``order`` (dense and sparse grids alike), the component-wise bounding
    box of the displacements ``d3`` (columns 0-5: lower x y z, upper x y z) and their
    largest norm ``dn`` (column 6)."""
    n, dim = x.shape
    ncell, cell_start, order, coords, keys = build_cells(x, lo, size, periodic, cell_size, sparse)
    csize = np.empty(dim)
    for k in range(dim):
        csize[k] = size[k] / ncell[k]  # as in build_cells
    box = np.empty((n, 7))
    nxt = np.empty(n, dtype=np.int64)  # at a cell's first slot: the next cell's first slot
    p = 0
    while p < n:
        q = p + 1
        if keys.size > 0:
            while q < n and keys[q] == keys[p]:
                q += 1
        else:
            i = order[p]
            f = (coords[i, 0] * ncell[1] + coords[i, 1]) * ncell[2] + coords[i, 2]
            q = cell_start[f + 1]
        for k in range(3):
            box[p, k] = np.inf
            box[p, 3 + k] = -np.inf
        box[p, 6] = 0.0
        for t in range(p, q):
            j = order[t]
            for k in range(3):
                box[p, k] = min(box[p, k], d3[j, k])
                box[p, 3 + k] = max(box[p, 3 + k], d3[j, k])
            box[p, 6] = max(box[p, 6], dn[j])
        nxt[p] = q
        p = q
    return ncell, cell_start, keys, coords, csize, box, nxt


@njit(cache=True, inline="always")
def _cube_box(i, x, ri, lo, periodic, ncell, cell_start, keys, coords, csize, box, nxt,
              limit, out):  # fmt: skip
    """Merge into ``out`` (7 entries, as a row of ``box``) the boxes of the cells that the
    cube of half-width ``ri`` around particle ``i`` overlaps; False (nothing merged) if
    that is more than ``limit`` rows of cells along z."""
    ax, bx, _, ay, by, _, az, bz, _ = _cube_ranges(i, x, ri, lo, csize, coords, ncell, periodic)
    if (bx - ax + 1) * (by - ay + 1) > limit:
        return False
    cz_lo = coords[i, 2] + az
    cz_hi = coords[i, 2] + bz
    for a in range(ax, bx + 1):
        cx, _ = _wrap_cell(coords[i, 0] + a, ncell[0], 0.0)
        for b in range(ay, by + 1):
            cy, _ = _wrap_cell(coords[i, 1] + b, ncell[1], 0.0)
            for seg in range(3):
                c0, c1, _ = _row_segment(seg, cz_lo, cz_hi, ncell[2], 0.0)
                if c0 > c1:
                    continue
                p, p1 = _row_bounds(cx, cy, c0, c1, ncell, cell_start, keys)
                while p < p1:  # the first slot of each occupied cell of the row
                    for k in range(3):
                        out[k] = min(out[k], box[p, k])
                        out[3 + k] = max(out[3 + k], box[p, 3 + k])
                    out[6] = max(out[6], box[p, 6])
                    p = nxt[p]
    return True


def _displacement_spread_impl(x, delta, radius, lo, size, periodic, cell_size, sparse,
                              coarse, sparse_coarse, spread):  # fmt: skip
    n, dim = x.shape
    d3 = np.zeros((n, 3))
    dn = np.empty(n)
    for j in range(n):
        r2 = 0.0
        for k in range(dim):
            d3[j, k] = delta[j, k]
            r2 += delta[j, k] * delta[j, k]
        dn[j] = np.sqrt(r2)
    # Two grids: cells of about the median radius, and coarse cells for the particles
    # (debris) whose cube would cover more than 7 x 7 rows of fine cells. Past 7 x 7
    # coarse rows, the box of all particles (still a bound).
    ncell, cell_start, keys, coords, csize, box, nxt = _cell_boxes(
        x, d3, dn, lo, size, periodic, cell_size, sparse)  # fmt: skip
    ncell2, cell_start2, keys2, coords2, csize2, box2, nxt2 = _cell_boxes(
        x, d3, dn, lo, size, periodic, coarse, sparse_coarse)  # fmt: skip
    whole = np.empty(7)
    for k in range(3):
        whole[k] = np.inf
        whole[3 + k] = -np.inf
    whole[6] = 0.0
    for j in range(n):
        for k in range(3):
            whole[k] = min(whole[k], d3[j, k])
            whole[3 + k] = max(whole[3 + k], d3[j, k])
        whole[6] = max(whole[6], dn[j])
    for i in prange(n):
        out = np.empty(7)
        for k in range(3):
            out[k] = np.inf
            out[3 + k] = -np.inf
        out[6] = 0.0
        ri = radius[i]
        if not _cube_box(i, x, ri, lo, periodic, ncell, cell_start, keys, coords, csize,
                         box, nxt, 49, out):  # fmt: skip
            if not _cube_box(i, x, ri, lo, periodic, ncell2, cell_start2, keys2, coords2,
                             csize2, box2, nxt2, 49, out):  # fmt: skip
                out[:] = whole
        # Two bounds on |delta_i - delta_j|: the diagonal of the box (Galilean-relative),
        # and |delta_i| + max |delta_j| (tighter when the motions point every way).
        diag = np.sqrt((out[3] - out[0]) ** 2 + (out[4] - out[1]) ** 2 + (out[5] - out[2]) ** 2)
        spread[i] = min(diag, dn[i] + out[6])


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
    diagonal of the component-wise bounding box of the displacements :math:`\delta_j`
    and :math:`|\delta_i| + \max_j |\delta_j|`, over all particles in the cells that
    the cube :math:`|x - x_i|_\infty \le R_i` overlaps (current positions).

    This bounds :math:`|\delta_i - \delta_j|` for every ``j`` now within :math:`R_i` of
    ``i`` (``i`` itself is in its own cell), which is what a Verlet list needs (see
    :func:`sphastro.core.sph.verlet_h_limit`). It is Galilean-relative and local: a body
    moving as a whole has a spread of zero however far it moved, and fast debris
    elsewhere does not widen it. A particle whose cube covers more than 7 x 7 rows of
    cells uses a coarse grid (cells of half the 99th-percentile radius, at least two
    fine cells), and past 7 x 7 rows of those the box of all particles (still a bound).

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
