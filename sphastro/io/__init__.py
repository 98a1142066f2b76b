"""Input and output: tables (ECSV), atomic file writes."""

from .tables import atomic_path, write_table

__all__ = ["write_table", "atomic_path"]
