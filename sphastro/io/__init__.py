"""Input and output: tables (ECSV), HDF5 snapshots in SWIFT's layout, atomic file writes."""

from .snapshots import SNAPSHOT_FIELDS, Snapshot, read_snapshot, write_snapshot
from .tables import atomic_path, write_table

__all__ = [
    "write_table",
    "atomic_path",
    "write_snapshot",
    "read_snapshot",
    "Snapshot",
    "SNAPSHOT_FIELDS",
]
