"""Symmetric neighbour lists in compressed-sparse-row form, and a brute-force reference.

Particle ``i`` scans the cells of the grid (:mod:`~sphastro.core.neighbours.cells`) within
its own radius ``R_i`` (gather), and a second O(N) pass adds each pair found from one side
only to the other particle's list. The result is a compressed-sparse-row (CSR) neighbour
list: the neighbours of particle ``i`` are ``index[start[i]:start[i + 1]]`` (``i`` itself
included). The list is *symmetric* (``j`` is a neighbour of ``i`` iff ``|x_i - x_j| <
max(R_i, R_j)``), as the symmetric SPH force needs.

Both gather passes (count, fill) write only row ``i`` in iteration ``i``, so they run
in parallel without races. Binning and the symmetrisation are serial O(N) passes.

Periodic dimensions use the minimum-image convention; a periodic box must be at least
twice the largest search radius wide.

This module imports only numpy and numba.
"""

import numpy as np
from numba import njit, prange

from .._jit import serial_and_parallel
from .cells import (
    _cube_ranges,
    _row_bounds,
    _row_segment,
    _wrap_cell,
    build_cells,
    choose_cell_size,
)

#: The dtype of the lists' particle indices: int32 holds 2^31 particles and halves the
#: lists' memory against int64 (at ~140 entries a particle they are most of a run's).
INDEX = np.int32


@njit(cache=True, inline="always")
def _min_image(d, length, full):
    if full:
        if d > 0.5 * length:
            return d - length
        if d < -0.5 * length:
            return d + length
    return d


@njit(cache=True, inline="always")
def _gap(x0, c_lo, width):
    """Distance from ``x0`` to the interval ``[c_lo, c_lo + width]`` (0 inside)."""
    if x0 < c_lo:
        return c_lo - x0
    if x0 > c_lo + width:
        return x0 - c_lo - width
    return 0.0


@njit(cache=True, inline="always")
def _in_own_cell(xk, lok, csk, ck):
    """Whether the position lies in its cell's interval (not clamped into it)."""
    return int(np.floor((xk - lok) / csk)) == ck


@njit(cache=True, inline="always")
def _gather(i, x, radius, xs, rs, lo, size, periodic, ncell, csize, cell_start, keys, order,
            coords, out, asym, write):  # fmt: skip
    """Count the j with |x_i - x_j| < R_i and, with ``write``, store them in ``out`` and
    flag in ``asym`` the ones with |x_i - x_j| >= R_j (i is then not in j's gather list),
    as many as ``out`` has room for. Return the count (all of them, stored or not) and,
    without ``write``, how many of them are such one-sided pairs (0 with ``write``).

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
    one_sided = 0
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
                if not write:
                    one_sided += r2 >= radius[j] * radius[j]
                count += 1
        return count, one_sided
    # Rows and their z ranges trimmed to the sphere (not the cube) of radius R_i: a row
    # whose column is farther than R_i in x-y is skipped, and the others scan only the
    # z cells that the chord through the column's nearest corner reaches (measured on a
    # captured build of the 2 x 10^4 collision, serial: the counting pass 131 -> 98 ms).
    # The lists are the same, in the same order. Where a particle lies outside its
    # (clamped) cell, or an axis is covered whole, nothing is trimmed on that axis. The
    # relative margin on R^2 (1e-8) absorbs the rounding of the cell bounds, up to
    # MAX_CELLS_PER_AXIS cells.
    rr2 = ri2 * (1.0 + 1e-8)
    trim_x = _in_own_cell(x0, lo[0], csize[0], coords[i, 0]) and not fx
    trim_y = dim > 1 and _in_own_cell(y0, lo[1], csize[1], coords[i, 1]) and not fy
    trim_z = dim > 2 and _in_own_cell(z0, lo[2], csize[2], coords[i, 2]) and not fz
    cz0 = coords[i, 2]
    tz = (z0 - lo[2]) / csize[2] if dim > 2 else 0.0
    for a in range(ax0, bx0 + 1):
        cx, sx = _wrap_cell(coords[i, 0] + a, ncell[0], lx)
        dxm = _gap(x0, lo[0] + (coords[i, 0] + a) * csize[0], csize[0]) if trim_x else 0.0
        for b in range(ay0, by0 + 1):
            cy, sy = _wrap_cell(coords[i, 1] + b, ncell[1], ly)
            dym = _gap(y0, lo[1] + (coords[i, 1] + b) * csize[1], csize[1]) if trim_y else 0.0
            rem2 = rr2 - dxm * dxm - dym * dym
            if rem2 <= 0.0:
                continue
            lo_z, hi_z = az0, bz0
            if trim_z:
                rz = np.sqrt(rem2) / csize[2]
                lo_z = max(az0, int(np.floor(tz - rz)) - cz0)
                hi_z = min(bz0, int(np.floor(tz + rz)) - cz0)
            for seg in range(3):
                c0, c1, sz = _row_segment(seg, cz0 + lo_z, cz0 + hi_z, ncell[2], lz)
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
                    # Branch-free: the candidate is written at the next free slot
                    # (while there is room) and kept by advancing the count. A branch
                    # on the test, taken for ~1 candidate in 5 at random, cost a quarter
                    # of the fill pass (measured on a captured build of the 2 x 10^4
                    # collision, serial: 168 -> 124 ms).
                    if write and count < out.size:
                        out[count] = order[p]
                        asym[count] = r2 >= rs[p] * rs[p]
                    if not write:
                        one_sided += (r2 < ri2) & (r2 >= rs[p] * rs[p])
                    count += r2 < ri2
    return count, one_sided


@njit(cache=True)
def _csr_rows(lengths, tail=0):
    """CSR offsets for rows of these lengths, and the (unfilled) index and flag arrays,
    the index array with ``tail`` more entries after the rows."""
    n = lengths.size
    offsets = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        offsets[i + 1] = offsets[i] + lengths[i]
    return (offsets, np.empty(offsets[n] + tail, dtype=INDEX),
            np.empty(offsets[n], dtype=np.bool_))  # fmt: skip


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
    dummy = np.empty(0, dtype=INDEX)
    dummy_b = np.empty(0, dtype=np.bool_)
    counts = np.empty(n, dtype=np.int64)
    tail = 0
    if room.size == 0:
        one_sided = np.empty(n, dtype=np.int64)
        for i in prange(n):
            counts[i], one_sided[i] = _gather(i, x, radius, xs, rs, lo, size, periodic, ncell,
                                              csize, cell_start, keys, order, coords, dummy,
                                              dummy_b, False)  # fmt: skip
        room = counts.copy()
        # Room after the rows for the pairs the symmetrisation adds: the lists are then
        # made in the same array.
        tail = np.sum(one_sided)
    gstart, gindex, asym = _csr_rows(room, tail)
    for i in prange(n):
        a, b = gstart[i], gstart[i + 1]
        counts[i], _ = _gather(i, x, radius, xs, rs, lo, size, periodic, ncell, csize,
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
    # Symmetrise: j in G(i) with r_ij >= R_j means j must also list i.
    extra = np.zeros(n, dtype=np.int64)
    for i in range(n):
        for p in range(gstart[i], gstart[i] + counts[i]):
            if asym[p]:
                extra[gindex[p]] += 1
    start = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        start[i + 1] = start[i] + counts[i] + extra[i]
    # In place where every row moves the same way: towards the front where the rows'
    # room exceeds the one-sided pairs added (a guess of the lengths), towards the back
    # into the tail that the counting pass sized (a first build). The lists then need no
    # second array, which at the peak of a build held as much again as the gather rows
    # and set the run's peak memory (benchmarks/scaling.py at 10^5 particles: 476 -> 422
    # MB). The (few) one-sided pairs are set aside first, as the moves overwrite the rows
    # they are read from.
    forward = True  # every row moves towards the front (a guess of the lengths)
    backward = True  # every row moves towards the back (exact counts and a tail)
    for i in range(n + 1):
        forward &= start[i] <= gstart[i]
        backward &= start[i] >= gstart[i]
    if start[n] <= gindex.size and (forward or backward):
        n_asym = start[n] - np.sum(counts)
        side_i = np.empty(n_asym, dtype=INDEX)
        side_j = np.empty(n_asym, dtype=INDEX)
        k = 0
        for i in range(n):
            for p in range(gstart[i], gstart[i] + counts[i]):
                if asym[p]:
                    side_i[k] = i
                    side_j[k] = gindex[p]
                    k += 1
        # Serial: a row may move onto the old place of the next (or previous) one.
        if forward:
            for i in range(n):
                a = gstart[i]
                o = start[i]
                for p in range(counts[i]):
                    gindex[o + p] = gindex[a + p]
        else:
            for i in range(n - 1, -1, -1):
                a = gstart[i]
                o = start[i]
                for p in range(counts[i] - 1, -1, -1):
                    gindex[o + p] = gindex[a + p]
        index = gindex[: start[n]]
        fill = np.empty(n, dtype=np.int64)
        for i in range(n):
            fill[i] = start[i] + counts[i]
        for k in range(n_asym):
            j = side_j[k]
            index[fill[j]] = side_i[k]
            fill[j] += 1
        return start, index
    # Otherwise into a new array: copying the rows runs in parallel; only the one-sided
    # pairs are scattered serially.
    index = np.empty(start[n], dtype=INDEX)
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
    index : (start[-1],) int32 array
        CSR neighbour lists, each including the particle itself (:data:`INDEX`); often
        a view of the front of the gather's array (built in place, see the code).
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
