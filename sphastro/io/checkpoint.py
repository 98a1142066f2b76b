"""Checkpoints: the complete state of a run in one file, written atomically.

A checkpoint is a pickle of a dictionary that holds the :class:`~sphastro.Simulation`
object itself (particles, derivatives, time, step count, every module's internal state
such as the hydro module's Verlet lists, timers) and whatever the driving loop needs to
carry on (for :func:`sphastro.runs.run_collision`: its rows, maps and next output). The
jitted kernels are module-level functions, which pickle by reference, so a checkpoint
restores a run that continues bit-for-bit as if it had never stopped.

Pickle runs code on load: read checkpoints only from runs you trust (your own).
"""

from __future__ import annotations

import os
import pickle
from pathlib import Path

from .tables import atomic_path

__all__ = ["write_checkpoint", "read_checkpoint", "CHECKPOINT_FORMAT"]

#: Format tag and version stored in every checkpoint; a reader refuses any other.
CHECKPOINT_FORMAT = ("sphastro-checkpoint", 1)


def write_checkpoint(path: str | os.PathLike, kind: str, state: dict) -> Path:
    """Write ``state`` (a dict of picklable objects) to ``path``, atomically.

    Parameters
    ----------
    path : path
        Destination; an earlier checkpoint there is replaced only once the new one is
        complete, so a crash while writing leaves the earlier one intact.
    kind : str
        What the checkpoint is of (``"simulation"``, ``"collision"``); checked on read.
    state : dict

    Returns
    -------
    Path
    """
    path = Path(path)
    payload = {"format": CHECKPOINT_FORMAT, "kind": kind, "state": state}
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            pickle.dump(payload, f, protocol=pickle.HIGHEST_PROTOCOL)
            f.flush()
            os.fsync(f.fileno())
    return path


def read_checkpoint(path: str | os.PathLike, kind: str) -> dict:
    """Read a checkpoint written by :func:`write_checkpoint`.

    Parameters
    ----------
    path : path
    kind : str
        The kind expected.

    Returns
    -------
    dict
        The ``state`` that was written.

    Raises
    ------
    FileNotFoundError
        If there is no file at ``path``.
    ValueError
        If the file is not a complete sphastro checkpoint of this ``kind`` and version
        (truncated, corrupt, or something else).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such checkpoint")
    try:
        with open(path, "rb") as f:
            payload = pickle.load(f)
    except Exception as exc:  # unpickling a damaged file can raise almost anything
        raise ValueError(
            f"{path}: corrupt or not a sphastro checkpoint ({type(exc).__name__}: {exc})"
        ) from None
    fmt = payload.get("format") if isinstance(payload, dict) else None
    if not (isinstance(fmt, tuple) and len(fmt) == 2 and fmt[0] == CHECKPOINT_FORMAT[0]):
        raise ValueError(f"{path}: not a sphastro checkpoint")
    if fmt != CHECKPOINT_FORMAT:
        raise ValueError(
            f"{path}: checkpoint format {fmt[1]}, this sphastro reads format {CHECKPOINT_FORMAT[1]}"
        )
    if payload.get("kind") != kind:
        raise ValueError(f"{path}: a {payload.get('kind')!r} checkpoint, expected {kind!r}")
    return payload["state"]
