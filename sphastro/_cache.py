"""Whether Numba's cache holds sphastro's compiled kernels yet (checked at import, before
anything compiles: some kernels are compiled when their modules are imported)."""

from __future__ import annotations

import logging
import os
from pathlib import Path

log = logging.getLogger("sphastro")

_CHECKED = False


def warn_if_cold_cache() -> bool:
    """Say so (a logged warning, once per process) when Numba's cache holds no compiled
    sphastro kernels yet, so that the first run's compilation is not mistaken for a hang.
    Returns whether the cache was cold."""
    global _CHECKED
    if _CHECKED:
        return False
    _CHECKED = True
    cache_dir = os.environ.get("NUMBA_CACHE_DIR")
    root = Path(cache_dir) if cache_dir else Path(__file__).parent
    try:
        cold = not any(root.rglob("*.nbi"))
    except OSError:
        cold = True
    if cold:
        log.warning(
            "sphastro: compiling the Numba kernels on first use (once per install, cached "
            "after; measured 44 s for 'sphastro sod' on 2 cores)"
        )
    return cold
