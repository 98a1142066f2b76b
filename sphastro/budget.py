"""Memory estimates up front: refuse a run that cannot fit before allocating anything.

A run's memory grows linearly with its particle count: the particle arrays, neighbour
lists (about 100 entries a particle in 3D, with the search margin, a little more than
2 bytes each) and the gravity tree.
``benchmarks/memory.py`` measures the slope (the peak resident memory of a short run at
two sizes; stored in ``docs/data/bench_memory.ecsv``), and ``benchmarks/scaling.py``
that of the collision between 2 x 10^4 and 10^6 particles
(``docs/data/bench_scaling.ecsv``); :data:`BYTES_PER_PARTICLE` is the larger slope with
a margin of 1.5 (neighbour counts vary with the scene, and a run keeps snapshots and
diagnostics beside it). A builder asks :func:`check_memory` for the count it is about to
allocate, and a run that would need more than the memory this machine has available
(``MemAvailable`` on Linux, else the physical memory) is refused with both numbers:
without the check, ``n_particles = 10**8`` was killed by the kernel after minutes of
swapping, and ``10**12`` failed with numpy's "Unable to allocate 10.8 TiB".
"""

from __future__ import annotations

import os
import platform

__all__ = [
    "BYTES_PER_PARTICLE",
    "MMAP_THRESHOLD",
    "available_memory",
    "estimate",
    "check_memory",
    "return_freed_memory",
]

#: Bytes per particle by kind of run: 1.5 x the slopes measured (289 B for the 1D tube;
#: in 3D 671 B for the planet of ``benchmarks/memory.py`` and 707 B for the collision
#: of ``benchmarks/scaling.py`` between 2 x 10^4 and 10^5, both with hydro and
#: self-gravity; 2026-12-25, packed lists, folded time-step limits), rounded up to 10 B.
BYTES_PER_PARTICLE = {"hydro_1d": 440, "hydro_3d": 1_070}
#: Interpreter, numpy, Numba and the compiled kernels (the measured intercept, ~210 MB).
FIXED_BYTES = 250e6


def available_memory() -> float:
    """Bytes of memory available to a new run: ``MemAvailable`` from ``/proc/meminfo``
    where there is one (Linux), else the physical memory (``os.sysconf``), else inf."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return float("inf")


def estimate(n_particles: float, kind: str) -> float:
    """Estimated peak memory in bytes: ``FIXED_BYTES + n * BYTES_PER_PARTICLE[kind]``."""
    return FIXED_BYTES + float(n_particles) * BYTES_PER_PARTICLE[kind]


def _size(n_bytes: float) -> str:
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if n_bytes >= scale:
            return f"{n_bytes / scale:.3g} {unit}"
    return f"{n_bytes / 1e6:.2g} MB"


def check_memory(
    n_particles: float,
    kind: str,
    what: str,
    available: float | None = None,
    advice: str = "use fewer particles",
) -> None:
    """Refuse a run of ``n_particles`` whose memory estimate exceeds what is available.

    Parameters
    ----------
    n_particles : float
        The particle count about to be allocated (a float: it may be astronomically
        large, as from a huge ``t_end`` in the shock tube).
    kind : {"hydro_1d", "hydro_3d"}
        Which measured cost applies.
    what : str
        The argument(s) that set the count, named in the message.
    available : float, optional
        Bytes available (default: :func:`available_memory`).
    advice : str
        What to change, ending the message.

    Raises
    ------
    MemoryError
        Naming ``what``, the count, the estimate and the memory available.
    """
    need = estimate(n_particles, kind)
    have = available_memory() if available is None else float(available)
    if need > have:
        count = f"{n_particles:,.0f}" if n_particles < 1e15 else f"{n_particles:.3g}"
        raise MemoryError(
            f"{what}: {count} particles would need about {_size(need)} of memory "
            f"({BYTES_PER_PARTICLE[kind]:,} bytes a particle, measured), and "
            f"{_size(have)} is available; {advice}"
        )


#: Bytes from which glibc's malloc maps each allocation on its own (``mmap``), so that
#: freeing it gives the memory back to the system (see :func:`return_freed_memory`).
MMAP_THRESHOLD = 1 << 20
#: glibc's default trim threshold: a free top of the heap larger than this goes back.
TRIM_THRESHOLD = 128 << 10
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # mallopt's parameters (glibc's malloc.h)
_threshold_set = None


def return_freed_memory(threshold: int = MMAP_THRESHOLD) -> bool:
    """Have glibc's malloc give freed arrays of ``threshold`` bytes or more back to the
    system: ``mallopt(M_MMAP_THRESHOLD, threshold)`` and
    ``mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD)``, then ``malloc_trim(0)``, once per
    process.

    By default glibc raises its ``mmap`` threshold to the size of each mapped block that
    is freed, up to 32 MB. After the first neighbour build has freed its buffers, every
    array under 32 MB (at 10^6 particles, each per-particle field: 8-24 MB) is taken from
    the heap, and the heap goes back to the system only from its top: what a build, a
    tree or a Verlet test frees stays resident, and a run's memory creeps up step by
    step though the arrays it holds do not grow (each raise of the mmap threshold also
    doubles it into the trim threshold, up to 64 MB, which this puts back to glibc's
    default; the trim returns what the heap holds free by then). With the threshold
    fixed, arrays of ``threshold`` bytes and more cost a ``mmap`` and page faults each, a
    small share of the loops that fill them. The docs' "Accuracy and cost" page has the
    peak memory and the time of the collision at 10^5 and 10^6 particles with it.

    :class:`~sphastro.Simulation` calls this when it is built. It sets a process-wide
    policy of the C library, which is why it is kept to these two settings, and only
    where the C library is glibc's; elsewhere it does nothing. Settings of your own win:
    where the environment sets ``MALLOC_MMAP_THRESHOLD_``, ``MALLOC_TRIM_THRESHOLD_``
    or glibc's malloc tunables (``GLIBC_TUNABLES`` naming ``glibc.malloc``), it leaves
    malloc alone.

    Returns
    -------
    bool
        Whether the threshold is now set (False where the C library is not glibc's, it
        refused the setting, or the environment sets malloc's own).
    """
    global _threshold_set
    if _threshold_set is not None:
        return _threshold_set
    _threshold_set = False
    own = ("MALLOC_MMAP_THRESHOLD_" in os.environ or "MALLOC_TRIM_THRESHOLD_" in os.environ
           or "glibc.malloc" in os.environ.get("GLIBC_TUNABLES", ""))  # fmt: skip
    if not own and platform.system() == "Linux" and platform.libc_ver()[0] == "glibc":
        import ctypes

        try:
            libc = ctypes.CDLL(None)
            mallopt, malloc_trim = libc.mallopt, libc.malloc_trim
        except (OSError, AttributeError):
            return False
        mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
        mallopt.restype = ctypes.c_int
        malloc_trim.argtypes = (ctypes.c_size_t,)
        _threshold_set = bool(mallopt(_M_MMAP_THRESHOLD, int(threshold))) and bool(
            mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD)
        )
        malloc_trim(0)
    return _threshold_set
