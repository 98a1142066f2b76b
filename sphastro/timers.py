"""Wall-time and call counters, per physics module and per task (what ran, what it cost)."""

from __future__ import annotations

import time


class _Span:
    """Context manager that adds its wall time and one call to a name (no generator, so it
    costs well under a microsecond on the per-step path)."""

    __slots__ = ("timers", "name", "t0")

    def __init__(self, timers: Timers, name: str):
        self.timers, self.name = timers, name

    def __enter__(self):
        self.t0 = time.perf_counter()
        return self

    def __exit__(self, *exc):
        t = self.timers
        t.seconds[self.name] = t.seconds.get(self.name, 0.0) + time.perf_counter() - self.t0
        t.calls[self.name] = t.calls.get(self.name, 0) + 1
        return False


class Timers:
    """Accumulates call counts and wall seconds under names like ``"hydro"`` or
    ``"hydro/neighbour_search"``; use as ``with timers("hydro"): ...``."""

    def __init__(self):
        self.calls: dict[str, int] = {}
        self.seconds: dict[str, float] = {}

    def __call__(self, name: str) -> _Span:
        return _Span(self, name)

    def as_dict(self) -> dict[str, dict]:
        """``{name: {"calls": n, "wall_time": Quantity in s}}``, sorted by name."""
        import astropy.units as u

        return {
            k: {"calls": self.calls[k], "wall_time": round(self.seconds[k], 6) * u.s}
            for k in sorted(self.calls)
        }

    def state(self) -> dict:
        """Counters for a checkpoint."""
        names = sorted(self.calls)
        return {"names": names, "calls": [self.calls[k] for k in names],
                "seconds": [self.seconds[k] for k in names]}  # fmt: skip

    def load_state(self, state: dict) -> None:
        self.calls = dict(zip(state["names"], (int(c) for c in state["calls"]), strict=True))
        self.seconds = dict(zip(state["names"], (float(s) for s in state["seconds"]), strict=True))
