"""Input and output: tables (ECSV), HDF5 snapshots in SWIFT's layout, checkpoints, atomic
file writes, and scenes exported to SWIFT and its runs read back."""

from .checkpoint import read_checkpoint, write_checkpoint
from .snapshots import Snapshot, read_snapshot, snapshot_fields, write_snapshot
from .swift import SwiftExport, export_swift, read_swift_run, swift_configuration
from .tables import atomic_path, write_table

__all__ = [
    "write_table",
    "atomic_path",
    "write_snapshot",
    "read_snapshot",
    "Snapshot",
    "snapshot_fields",
    "write_checkpoint",
    "read_checkpoint",
    "export_swift",
    "read_swift_run",
    "swift_configuration",
    "SwiftExport",
]
