"""Wall-time and call counters, per physics module and per task (what ran, what it cost)."""

from __future__ import annotations

import time
from contextlib import contextmanager


class Timers:
    """Accumulates call counts and wall seconds under names like ``"hydro"`` or
    ``"hydro/neighbour_search"``."""

    def __init__(self):
        self.calls: dict[str, int] = {}
        self.seconds: dict[str, float] = {}

    @contextmanager
    def __call__(self, name: str):
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - t0
            self.calls[name] = self.calls.get(name, 0) + 1

    def count(self, name: str) -> int:
        return self.calls.get(name, 0)

    def as_dict(self) -> dict[str, dict[str, float]]:
        return {
            k: {"calls": self.calls[k], "wall_time_s": round(self.seconds[k], 6)}
            for k in sorted(self.calls)
        }

    def load(self, data: dict) -> None:
        for k, d in data.items():
            self.calls[k] = int(d["calls"])
            self.seconds[k] = float(d["wall_time_s"])
