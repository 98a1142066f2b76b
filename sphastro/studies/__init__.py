"""Accuracy-versus-cost studies: the code behind ``sphastro bench sod|gravity|planet|collision``.

Each study module has ``run(quick=False, ...) -> QTable`` (one row per setting, with
errors and wall times in its columns and the machine and settings in its meta),
``plot(table, path)`` and :data:`NAME`; :func:`write` saves both the table (ECSV) and the
plot (PNG). Wall times are of one run on whatever machine runs them: on a shared machine
they are noisy (the table's meta records the thread count and platform).
"""

from __future__ import annotations

import os
import platform
from pathlib import Path

import numba

__all__ = ["write", "machine_meta", "STUDIES"]

#: The studies by name, imported on demand.
STUDIES = ("sod", "gravity", "planet", "collision")


def machine_meta() -> dict:
    """Where a study ran (for its table's meta)."""
    import datetime
    import sys

    import numpy as np

    return {
        "machine": platform.platform(),
        "cores": os.cpu_count(),
        "date": datetime.date.today().isoformat(),
        "command": " ".join(
            ["sphastro" if sys.argv[0].endswith("sphastro") else sys.argv[0], *sys.argv[1:]]
        ),  # fmt: skip
        "threads": numba.get_num_threads(),
        "numba": numba.__version__,
        "numpy": np.__version__,
    }


def write(table, plot, output, name: str) -> tuple[Path, Path]:
    """Write ``table`` as ``output/name.ecsv`` and ``plot(table, path)`` as ``name.png``."""
    from ..io.tables import atomic_path, write_table

    out = Path(output)
    out.mkdir(parents=True, exist_ok=True)
    ecsv = write_table(table, out / f"{name}.ecsv")
    png = out / f"{name}.png"
    with atomic_path(png) as tmp:
        plot(table, tmp)
    return ecsv, png
