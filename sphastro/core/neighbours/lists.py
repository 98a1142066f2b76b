"""Symmetric neighbour lists in compressed-sparse-row form, and a brute-force reference.

Particle ``i`` scans the cells of the grid (:mod:`~sphastro.core.neighbours.cells`) within
its own radius ``R_i`` (gather), and a second O(N) pass adds each pair found from one side
only to the other particle's list. The result is a compressed-sparse-row (CSR) neighbour
list: the neighbours of particle ``i`` are in ``words[start[i]:start[i + 1]]`` (``i``
itself included), packed as 16-bit offsets from ``i``
(:mod:`~sphastro.core.neighbours.packed`). The list is *symmetric* (``j`` is a neighbour
of ``i`` iff ``|x_i - x_j| < max(R_i, R_j)``), as the symmetric SPH force needs.

Both gather passes (count, fill) write only row ``i`` in iteration ``i``, so they run
in parallel without races. Binning and the symmetrisation are serial O(N) passes. The
rows are gathered block by block (:func:`neighbour_lists`), so that a build needs little
more memory than the lists it makes.

Periodic dimensions use the minimum-image convention; a periodic box must be at least
twice the largest search radius wide.

This module imports only numpy and numba.
"""

import numpy as np
from numba import njit, prange

from .._jit import serial_and_parallel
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
from .packed import MAX_PARTICLES, WORD, neighbour_words, next_neighbour, put_neighbour

#: The dtype of the particle indices of a build's gather buffers (the lists and the
#: one-sided pairs set aside are packed: :mod:`~sphastro.core.neighbours.packed`).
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
            out, asym, write):  # fmt: skip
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
    cell = _cell_coords(i, x, lo, csize, ncell, periodic)
    ax0, bx0, fx, ay0, by0, fy, az0, bz0, fz = _cube_ranges(i, x, ri, lo, csize, cell, ncell,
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
    # Rows and their z ranges trimmed to the sphere (not the cube) of radius R_i: a row
    # whose column is farther than R_i in x-y is skipped, and the others scan only the
    # z cells that the chord through the column's nearest corner reaches (measured on a
    # captured build of the 2 x 10^4 collision, serial: the counting pass 131 -> 98 ms).
    # The lists are the same, in the same order. Where a particle lies outside its
    # (clamped) cell, or an axis is covered whole, nothing is trimmed on that axis. The
    # relative margin on R^2 (1e-8) absorbs the rounding of the cell bounds, up to
    # MAX_CELLS_PER_AXIS cells.
    rr2 = ri2 * (1.0 + 1e-8)
    trim_x = _in_own_cell(x0, lo[0], csize[0], cell[0]) and not fx
    trim_y = dim > 1 and _in_own_cell(y0, lo[1], csize[1], cell[1]) and not fy
    trim_z = dim > 2 and _in_own_cell(z0, lo[2], csize[2], cell[2]) and not fz
    cz0 = cell[2]
    tz = (z0 - lo[2]) / csize[2] if dim > 2 else 0.0
    for a in range(ax0, bx0 + 1):
        cx, sx = _wrap_cell(cell[0] + a, ncell[0], lx)
        dxm = _gap(x0, lo[0] + (cell[0] + a) * csize[0], csize[0]) if trim_x else 0.0
        for b in range(ay0, by0 + 1):
            cy, sy = _wrap_cell(cell[1] + b, ncell[1], ly)
            dym = _gap(y0, lo[1] + (cell[1] + b) * csize[1], csize[1]) if trim_y else 0.0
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
                    count += r2 < ri2
    return count


@njit(cache=True, inline="always")
def _gather_in(i, x, radius, lo, size, periodic, fine, grid, wide, split, split_wide, out, asym,
               write):  # fmt: skip
    """:func:`_gather` on a grid for row ``i``: ``fine`` where ``R_i <= split``, ``wide``
    where ``R_i > split_wide``, else ``grid`` (see :func:`neighbour_lists`)."""
    if radius[i] <= split:
        ncell, cell_start, order, keys, xs, rs, csize = fine
    elif radius[i] <= split_wide:
        ncell, cell_start, order, keys, xs, rs, csize = grid
    else:
        ncell, cell_start, order, keys, xs, rs, csize = wide
    return _gather(i, x, radius, xs, rs, lo, size, periodic, ncell, csize, cell_start, keys,
                   order, out, asym, write)  # fmt: skip


@njit(cache=True)
def _csr_rows(lengths):
    """CSR offsets for rows of these lengths, and the (unfilled) index and flag arrays."""
    n = lengths.size
    offsets = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        offsets[i + 1] = offsets[i] + lengths[i]
    return (offsets, np.empty(offsets[n], dtype=INDEX),
            np.empty(offsets[n], dtype=np.bool_))  # fmt: skip


def _prepare_impl(x, radius, lo, size, periodic, cell_size, sparse):
    """The cell grid, and the positions and radii in cell order (see :func:`_gather`)."""
    ncell, cell_start, order, keys = build_cells(x, lo, size, periodic, cell_size, sparse)
    xs = np.empty_like(x)
    rs = np.empty_like(radius)
    for p in prange(x.shape[0]):
        xs[p] = x[order[p]]
        rs[p] = radius[order[p]]
    return ncell, cell_start, order, keys, xs, rs, cell_sides(size, ncell)


def _count_impl(x, radius, lo, size, periodic, fine, grid, wide, split, split_wide):
    """The length of each gather list (a first build, without a guess of them), in the
    guess's dtype (int32, so that both kinds of build run one compiled gather)."""
    n = x.shape[0]
    counts = np.empty(n, dtype=INDEX)
    dummy = np.empty(0, dtype=INDEX)
    dummy_b = np.empty(0, dtype=np.bool_)
    for i in prange(n):
        counts[i] = _gather_in(i, x, radius, lo, size, periodic, fine, grid, wide, split,
                               split_wide, dummy, dummy_b, False)  # fmt: skip
    return counts


def _gather_rows_impl(x, radius, lo, size, periodic, fine, grid, wide, split, split_wide, a, b,
                      room, counts):  # fmt: skip
    """Gather rows ``a..b-1`` into a buffer with ``room[i]`` entries for row ``i``; set
    their exact ``counts``. Return the buffer's offsets, entries and one-sided flags."""
    gstart, gindex, asym = _csr_rows(room[a:b])
    for r in prange(b - a):
        i = a + r
        p, q = gstart[r], gstart[r + 1]
        counts[i] = _gather_in(i, x, radius, lo, size, periodic, fine, grid, wide, split,
                               split_wide, gindex[p:q], asym[p:q], True)  # fmt: skip
    return gstart, gindex, asym


def _redo_rows_impl(x, radius, lo, size, periodic, fine, grid, wide, split, split_wide, a, b,
                    counts, gstart, gindex):  # fmt: skip
    """The rows ``a..b-1`` longer than their room gathered again, into a buffer of their
    exact lengths (``redo``: their rows within the block; ``at``: their offsets in
    ``again``, ``flags`` its one-sided flags), and the packed length in words of every
    row of the block (:mod:`~sphastro.core.neighbours.packed`)."""
    m = b - a
    over = np.zeros(m, dtype=np.bool_)
    for r in range(m):
        over[r] = counts[a + r] > gstart[r + 1] - gstart[r]
    redo = np.flatnonzero(over)
    at = np.zeros(redo.size + 1, dtype=np.int64)
    for t in range(redo.size):
        at[t + 1] = at[t] + counts[a + redo[t]]
    again = np.empty(at[redo.size], dtype=INDEX)
    flags = np.empty(at[redo.size], dtype=np.bool_)
    for t in prange(redo.size):
        i = a + redo[t]
        _gather_in(i, x, radius, lo, size, periodic, fine, grid, wide, split, split_wide,
                   again[at[t]:at[t + 1]], flags[at[t]:at[t + 1]], True)  # fmt: skip
    words = np.zeros(m, dtype=np.int64)
    for r in prange(m):
        i = a + r
        w = 0
        if over[r]:
            continue
        for p in range(gstart[r], gstart[r] + counts[i]):
            w += neighbour_words(i, gindex[p])
        words[r] = w
    for t in prange(redo.size):
        i = a + redo[t]
        w = 0
        for p in range(at[t], at[t + 1]):
            w += neighbour_words(i, again[p])
        words[redo[t]] = w
    return words, redo, at, again, flags


def _store_rows_impl(a, b, counts, gstart, gindex, asym, redo, at, again, flags, words,
                     index, offset):  # fmt: skip
    """Pack rows ``a..b-1`` into ``index`` from ``offset`` on, ``words[r]`` words for
    row ``a + r``: from the gather buffer the rows that fit their room, from ``again``
    the others (see :func:`_redo_rows_impl`). Return the one-sided pairs ``(i, j)`` of
    these rows (``j`` must list ``i`` too), in row order, packed like the lists: their
    ``j`` as offsets from ``i`` (``side``, see :mod:`~sphastro.core.neighbours.packed`)
    and the words each row's take (``n_side``; the ``i`` follow from the row)."""
    m = b - a
    row_at = np.empty(m + 1, dtype=np.int64)  # where each row goes in index
    row_at[0] = offset
    for r in range(m):
        row_at[r + 1] = row_at[r] + words[r]
    src = np.empty(m, dtype=np.int64)  # each row's place in again, or -1: the buffer
    src[:] = -1
    for t in range(redo.size):
        src[redo[t]] = t
    n_side = np.zeros(m, dtype=INDEX)
    for r in prange(m):
        i = a + r
        o = row_at[r]
        k = 0
        t = src[r]
        if t < 0:
            for p in range(gstart[r], gstart[r] + counts[i]):
                o = put_neighbour(index, o, i, gindex[p])
                if asym[p]:
                    k += neighbour_words(i, gindex[p])
        else:
            for p in range(at[t], at[t + 1]):
                o = put_neighbour(index, o, i, again[p])
                if flags[p]:
                    k += neighbour_words(i, again[p])
        n_side[r] = k
    side_at = np.zeros(m + 1, dtype=np.int64)
    for r in range(m):
        side_at[r + 1] = side_at[r] + n_side[r]
    side = np.empty(side_at[m], dtype=WORD)
    for r in prange(m):
        i = a + r
        k = side_at[r]
        t = src[r]
        if t < 0:
            for p in range(gstart[r], gstart[r] + counts[i]):
                if asym[p]:
                    k = put_neighbour(side, k, i, gindex[p])
        else:
            for p in range(at[t], at[t + 1]):
                if flags[p]:
                    k = put_neighbour(side, k, i, again[p])
    return n_side, side


@njit(cache=True)
def _count_sides(a, n_side, side, extra):
    """Add to ``extra[j]`` the words that row ``j`` must append for the one-sided pairs
    ``(i, j)`` of rows ``a, a + 1, ...`` (packed, ``n_side[r]`` words for row ``a + r``;
    see :func:`_store_rows_impl`)."""
    k = 0
    for r in range(n_side.size):
        i = a + r
        end = k + n_side[r]
        while k < end:
            j, k = next_neighbour(side, k, i)
            extra[j] += neighbour_words(j, i)


@njit(cache=True)
def _spread_rows(index, words, start, n_gathered):
    """Move the gather rows (packed back to back, ``n_gathered`` words, ``words[i]`` for
    row ``i``) to ``start``. Every row moves towards the back (``start`` counts the pairs
    to append too), so the move runs in place from the last row. ``words`` then holds
    where each row's appended pairs go (no second array of N positions)."""
    n = words.size
    end = n_gathered  # where the gather rows end now
    for i in range(n - 1, -1, -1):
        end -= words[i]
        o = start[i]
        if o != end:
            for p in range(words[i] - 1, -1, -1):
                index[o + p] = index[end + p]
    for i in range(n):
        words[i] += start[i]


@njit(cache=True)
def _append_sides(index, fill, a, n_side, side):
    """Append to each row ``j`` the ``i`` of its one-sided pairs ``(i, j)`` (those of rows
    ``a, a + 1, ...``, as :func:`_count_sides` reads them)."""
    k = 0
    for r in range(n_side.size):
        i = a + r
        end = k + n_side[r]
        while k < end:
            j, k = next_neighbour(side, k, i)
            fill[j] = put_neighbour(index, fill[j], j, i)


_prepare = serial_and_parallel(_prepare_impl)
_count = serial_and_parallel(_count_impl)
_gather_rows = serial_and_parallel(_gather_rows_impl)
_redo_rows = serial_and_parallel(_redo_rows_impl)
_store_rows = serial_and_parallel(_store_rows_impl)

#: The number of row blocks a build gathers one after another (fewer for small N, see
#: :func:`neighbour_lists`).
BLOCKS = 16
#: Build a second grid, of cells of the median radius, for the rows of small radius
#: where the cells of :func:`~sphastro.core.neighbours.choose_cell_size` exceed
#: ``FINE_RATIO`` times the median radius (see :func:`neighbour_lists`).
FINE_GRID = True
FINE_RATIO = 1.2
#: Build a third grid, of cells ``WIDE_RATIO`` times as wide as the main grid's, for the
#: rows of radius above ``WIDE_SPLIT`` times its cells, where more than a fraction
#: ``WIDE_ROWS`` of the rows have one (debris with large h around a remnant; see
#: :func:`neighbour_lists`).
WIDE_GRID = True
WIDE_RATIO = 4.0
WIDE_SPLIT = 6.0
WIDE_ROWS = 0.01


def _build(x, radius, lo, size, periodic, cell_size, sparse, room, parallel, blocks):
    """The symmetric lists, built block of rows by block of rows (see
    :func:`neighbour_lists`)."""
    k = int(parallel)
    n = x.shape[0]
    grid = _prepare[k](x, radius, lo, size, periodic, cell_size, sparse)
    fine, split = grid, -np.inf  # (without a fine grid, no row goes to it)
    fine_size = float(np.median(radius))
    if FINE_GRID and fine_size * FINE_RATIO < cell_size:
        fine = _prepare[k](x, radius, lo, size, periodic, fine_size,
                           grid_is_sparse(n, size, fine_size))  # fmt: skip
        split = 2.0 * fine_size
    wide, split_wide = grid, np.inf
    wide_size = WIDE_RATIO * cell_size
    if WIDE_GRID and np.count_nonzero(radius > WIDE_SPLIT * cell_size) > WIDE_ROWS * n:
        wide = _prepare[k](x, radius, lo, size, periodic, wide_size,
                           grid_is_sparse(n, size, wide_size))  # fmt: skip
        split_wide = WIDE_SPLIT * cell_size
    if room is None:
        room = _count[k](x, radius, lo, size, periodic, fine, grid, wide, split, split_wide)
    counts = np.empty(n, dtype=np.int64)
    # Owned by numpy (not by Numba), so that it can grow and shrink in place: realloc,
    # which for arrays this large moves pages rather than copying them.
    index = np.empty(0, dtype=WORD)
    n_blocks = max(1, min(BLOCKS, n // 4096)) if blocks is None else max(1, int(blocks))
    cuts = np.searchsorted(np.cumsum(room), np.arange(1, n_blocks) * (room.sum() / n_blocks))
    edges = np.unique(np.concatenate(([0], cuts, [n])))
    sides = []
    extra = np.zeros(n, dtype=np.int64)  # words of one-sided pairs to append to each row
    for a, b in zip(edges[:-1], edges[1:], strict=False):
        a, b = int(a), int(b)
        gstart, gindex, asym = _gather_rows[k](x, radius, lo, size, periodic, fine, grid, wide,
                                               split, split_wide, a, b, room, counts)  # fmt: skip
        words, redo, at, again, flags = _redo_rows[k](x, radius, lo, size, periodic, fine, grid,
                                                      wide, split, split_wide, a, b, counts,
                                                      gstart, gindex)  # fmt: skip
        offset = index.size
        index.resize(offset + int(words.sum()), refcheck=False)
        n_side, side = _store_rows[k](a, b, counts, gstart, gindex, asym, redo, at, again,
                                      flags, words, index, offset)  # fmt: skip
        del gstart, gindex, asym, again, flags
        counts[a:b] = words  # from here on, each row's length in words
        _count_sides(a, n_side, side, extra)
        sides.append((a, n_side, side))
    del grid, fine, wide
    # Each block's one-sided pairs are appended from their own arrays: concatenated,
    # they would be held twice at the build's peak (the lists' final size).
    n_gathered = index.size
    extra += counts
    start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(extra, out=start[1:])
    del extra
    index.resize(int(start[n]), refcheck=False)
    _spread_rows(index, counts, start, n_gathered)
    fill = counts  # (now where each row's one-sided pairs go)
    for a, n_side, side in sides:
        _append_sides(index, fill, a, n_side, side)
    return start, index


def neighbour_lists(x, radius, lo, size, periodic, *, parallel=True, room=None, blocks=None):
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
        the lists are rebuilt every few steps; their lengths in words, which are at
        least the neighbours, serve). Then a single pass over the pairs fills the lists
        (only those longer than guessed are gathered twice); without it, the pairs are
        counted in one pass and stored in a second. The result is the same.
    blocks : int, optional
        How many blocks of rows to gather one after another (see the notes): by default
        :data:`BLOCKS`, or one per 4096 particles where there are fewer. The result is
        the same.

    Returns
    -------
    start : (N + 1,) int64 array
    words : (start[-1],) int16 array
        Packed CSR neighbour lists, each including the particle itself: row ``i`` is
        ``words[start[i]:start[i + 1]]``, each neighbour as its offset from ``i`` in one
        or two words (:mod:`~sphastro.core.neighbours.packed`; ``unpack_lists`` gives
        the plain form).

    Notes
    -----
    The gather of row ``i`` finds the ``j`` within ``R_i`` on any grid. Where the grid
    of :func:`~sphastro.core.neighbours.choose_cell_size` has cells more than
    :data:`FINE_RATIO` times the median radius (its floor, a quarter of the 90th
    percentile, set by debris with large h around a remnant), the rows with ``R_i`` up to
    twice the median are gathered on a second grid of cells of the median radius, where
    they scan fewer candidates (builds captured from the default collision, serial: 98-102
    ms against 104-114 ms at 10 h, 94-104 ms against 131-135 ms at 20 h); the lists hold
    the same pairs, in another order within those rows. It costs memory while the build
    runs: its positions, radii and order, 36 bytes a particle (and 8 of keys on a sparse
    grid; the cell coordinates are not stored, see
    :func:`~sphastro.core.neighbours.build_cells`).

    Where more than :data:`WIDE_ROWS` of the rows have ``R_i`` above :data:`WIDE_SPLIT`
    times the grid's cells (ejecta far out, whose h grows as they thin), those rows are
    gathered on a third grid, of cells :data:`WIDE_RATIO` times as wide: on the first
    grid each scanned dozens to hundreds of rows of cells, mostly empty, or past
    ``N / 32`` rows all the particles (a captured build at 11 h of the default collision,
    serial: 26% of the rows above twice the median, 710 scanning every particle). The
    lists hold the same pairs; the third grid costs what the second does while the
    build runs.

    The rows are gathered in :data:`BLOCKS` blocks of about equal room, one after
    another: a block's rows go into a buffer with their guessed room, then at their exact
    lengths onto the end of ``index``, which grows by that much (numpy's realloc). The
    one-sided pairs (``|x_i - x_j| < R_i`` but not ``< R_j``) are set aside block by
    block, and a last pass moves the rows to their final places, from the back, and
    appends each block's pairs from its own arrays (not one concatenation of them, which
    would hold them twice). At the peak a build holds the exact lists and one block's
    buffer, where one buffer for all rows (with the guess's margin) and its flags held
    1.6 times the lists. A block's rows are packed as they are put in place
    (:mod:`~sphastro.core.neighbours.packed`): the buffer holds 32-bit indices, the lists
    16-bit offsets, one word for most neighbours, two for far ones in memory; the
    one-sided pairs set aside are packed the same way, as offsets from their row.
    """
    if x.shape[0] > MAX_PARTICLES:
        raise ValueError(f"neighbour search: packed lists hold at most {MAX_PARTICLES:,} "
                         f"particles; got {x.shape[0]:,}")  # fmt: skip
    rmax = float(radius.max())
    if np.any(periodic & (size < 2.0 * rmax)):
        raise ValueError(
            "neighbour search: a periodic box must be at least twice the largest search "
            f"radius ({rmax:g}) wide; got box size {size}"
        )
    cell_size, sparse = choose_cell_size(radius, size)
    if room is None or len(room) != x.shape[0]:
        room = None
    else:
        # A margin over the guess: lists grow as the gas compresses (held in int32, 4
        # bytes a particle while the build runs).
        room = ((np.asarray(room, dtype=np.int64) * 5) // 4 + 8).astype(np.int32)
    return _build(x, radius, lo, size, periodic, cell_size, sparse, room, parallel, blocks)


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
