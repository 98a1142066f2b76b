"""Memory estimates up front: refuse a run that cannot fit before allocating anything.

A run's memory grows linearly with its particle count: the particle arrays, neighbour
lists (about 100 entries a particle in 3D, with the search margin) and the gravity tree.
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

__all__ = ["BYTES_PER_PARTICLE", "available_memory", "estimate", "check_memory"]

#: Bytes per particle by kind of run: 1.5 x the slopes measured (497 B for the 1D tube;
#: in 3D 949 B for the planet of ``benchmarks/memory.py`` and 1.49 kB for the collision
#: of ``benchmarks/scaling.py`` between 2 x 10^4 and 10^5, both with hydro and
#: self-gravity; 2026-12-22, search margin 0.15).
BYTES_PER_PARTICLE = {"hydro_1d": 750, "hydro_3d": 2_240}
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
