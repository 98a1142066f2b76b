"""Astropy tables written as ECSV, atomically (temporary name, then rename)."""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

import astropy.units as u
import numpy as np
from astropy.io.misc import yaml
from astropy.table import Table

#: What marks the temporaries of :func:`atomic_path`: ``.NAME.sphastro-XXXXXXXX.tmp``.
TEMP_MARK = ".sphastro-"


def remove_temporaries(directory: str | os.PathLike) -> list[Path]:
    """Remove the temporaries that :func:`atomic_path` leaves when a process is killed
    while writing (``.NAME.sphastro-XXXXXXXX.tmp``, hidden, beside ``NAME``): a resumed
    run calls this for its directories. Only files of that form are touched.

    Returns
    -------
    list of Path
        The files removed.
    """
    directory = Path(directory)
    removed = []
    if directory.is_dir():
        for tmp in sorted(directory.glob(f".*{TEMP_MARK}*.tmp")):
            if tmp.is_file():
                tmp.unlink()
                removed.append(tmp)
    return removed


@contextmanager
def atomic_path(path: str | os.PathLike):
    """Yield a temporary path beside ``path``; rename it onto ``path`` only on success.

    A crash (or exception) while writing leaves any earlier file at ``path`` untouched and
    no half-written file behind.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}{TEMP_MARK}", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        # mkstemp creates the file 0600; give it the permissions a plain open() would.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _jsonable(obj):
    """Metadata as types ECSV's YAML header holds: Python numbers, strings, lists, dicts
    and astropy Quantities (numpy scalars and arrays become Python numbers and lists)."""
    if isinstance(obj, u.Quantity):
        return obj
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    return obj


def write_table(table: Table, path: str | os.PathLike) -> Path:
    """Write ``table`` (with its units and meta) to ECSV at ``path``, atomically."""
    path = Path(path)
    out = table.copy(copy_data=False)
    out.meta = _jsonable(dict(table.meta))
    yaml.dump(out.meta)  # fail here, before touching the file, if meta is not serialisable
    with atomic_path(path) as tmp:
        out.write(tmp, format="ascii.ecsv", overwrite=True)
    return path
