r"""The neighbour lists' packed form: 16-bit offsets from the row's own particle.

A row ``i`` of the CSR lists (``words[start[i]:start[i + 1]]``) holds each neighbour
``j`` as its offset :math:`d = j - i` in 16-bit words:

* one word, :math:`d` itself, where :math:`|d| \le` :data:`NEAR`;
* two words otherwise: :math:`d = 2^{16} h + l` with :math:`0 \le l < 2^{16}`, the first
  word :math:`-2^{15} + 2^{11} + h` (below :math:`-`:data:`NEAR`, which tells the two
  kinds apart; :math:`-2^{11} \le h < 2^{11}`), the second :math:`l` (its 16 bits).

Particles sorted along the Morton curve (``Simulation(sort=True)``, the default in 2D
and 3D) have most of their neighbours within a few thousand places, so a neighbour takes
little more than one word, against the 4 bytes of a 32-bit index (the lists are the
largest share of a run's memory; ``benchmarks/scaling.py`` measures the words a
neighbour in the collision, see the docs' theory of the neighbour search). Offsets reach
:math:`\pm 2^{27}`, so the lists hold up to :data:`MAX_PARTICLES` particles. Rows keep
the order in which they were gathered; reading a row is a sequential decode,
:func:`next_neighbour`:

.. code-block:: python

    p, end = start[i], start[i + 1]
    while p < end:
        j, p = next_neighbour(words, p, i)

This module imports only numpy and numba.
"""

import numpy as np
from numba import njit

#: The dtype of the packed lists' words.
WORD = np.int16
#: The largest offset ``|j - i|`` held in one word.
NEAR = 28_671
#: Offsets of two words are below 2^27 in size: the most particles packed lists hold.
MAX_PARTICLES = 1 << 27
_FAR_BASE = -(1 << 15) + (1 << 11)  # the first word of a two-word offset, less its h


@njit(cache=True, inline="always")
def neighbour_words(i, j):
    """The number of words (1 or 2) that neighbour ``j`` takes in row ``i``."""
    d = np.int64(j) - np.int64(i)
    return 1 if -NEAR <= d <= NEAR else 2


@njit(cache=True, inline="always")
def put_neighbour(words, p, i, j):
    """Write neighbour ``j`` of row ``i`` at ``words[p]`` (one or two words, see the
    module notes); return the position after it."""
    d = np.int64(j) - np.int64(i)
    if -NEAR <= d <= NEAR:
        words[p] = d
        return p + 1
    low = d & 0xFFFF
    words[p] = _FAR_BASE + (d >> 16)
    words[p + 1] = low - 0x10000 if low >= 0x8000 else low
    return p + 2


@njit(cache=True, inline="always")
def next_neighbour(words, p, i):
    """The neighbour of row ``i`` stored at ``words[p]``, and the position of the next."""
    w = np.int64(words[p])
    if w >= -NEAR:
        return i + w, p + 1
    return i + ((w - _FAR_BASE) << 16) + (np.int64(words[p + 1]) & 0xFFFF), p + 2


@njit(cache=True)
def row_lengths(start, words):
    """The number of neighbours (self included) in each row."""
    n = start.size - 1
    out = np.zeros(n, dtype=np.int64)
    for i in range(n):
        p = start[i]
        end = start[i + 1]
        k = 0
        while p < end:
            p += 1 if words[p] >= -NEAR else 2
            k += 1
        out[i] = k
    return out


@njit(cache=True)
def _unpack(start, words, lengths):
    n = start.size - 1
    offsets = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        offsets[i + 1] = offsets[i] + lengths[i]
    index = np.empty(offsets[n], dtype=np.int32)
    for i in range(n):
        p = start[i]
        end = start[i + 1]
        k = offsets[i]
        while p < end:
            j, p = next_neighbour(words, p, i)
            index[k] = j
            k += 1
    return offsets, index


def unpack_lists(start, words):
    """Plain CSR lists ``(offsets, index)`` (int64, int32) of packed ones: the neighbours
    of ``i`` are ``index[offsets[i]:offsets[i + 1]]``, in the packed rows' order. For
    tests and analysis; a run holds only the packed lists."""
    return _unpack(start, words, row_lengths(start, words))


@njit(cache=True)
def _pack(offsets, index, start, words):
    n = offsets.size - 1
    for i in range(n):
        p = start[i]
        for k in range(offsets[i], offsets[i + 1]):
            p = put_neighbour(words, p, i, index[k])


@njit(cache=True)
def _packed_lengths(offsets, index):
    n = offsets.size - 1
    start = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        w = 0
        for k in range(offsets[i], offsets[i + 1]):
            w += neighbour_words(i, index[k])
        start[i + 1] = start[i] + w
    return start


def pack_lists(offsets, index):
    """Packed lists ``(start, words)`` of plain CSR ones (the inverse of
    :func:`unpack_lists`; e.g. for a checkpoint written with 32-bit lists)."""
    n = offsets.size - 1
    if n > MAX_PARTICLES:
        raise ValueError(f"neighbour lists: at most {MAX_PARTICLES:,} particles; got {n:,}")
    start = _packed_lengths(offsets, index)
    words = np.empty(start[n], dtype=WORD)
    _pack(offsets, index, start, words)
    return start, words
