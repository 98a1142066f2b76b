"""Serial and parallel Numba builds of one gather loop, from one source.

Numba's on-disk cache names entries after the Python function (module, qualified name,
line), not after the compile options, so ``njit(cache=True)(f)`` and
``njit(cache=True, parallel=True)(f)`` of the same ``f`` overwrite and load each other's
machine code: the "parallel" build then silently runs serially (measured: 106 us instead
of 44 us for the Sod density loop). Each variant therefore compiles a clone of ``f`` with
its own qualified name.
"""

import types

from numba import njit


def _clone(fn, suffix: str):
    g = types.FunctionType(
        fn.__code__, fn.__globals__, fn.__name__ + suffix, fn.__defaults__, fn.__closure__
    )
    g.__qualname__ = fn.__qualname__ + suffix
    g.__doc__ = fn.__doc__
    g.__module__ = fn.__module__
    return g


def serial_and_parallel(fn):
    """Return ``(serial, parallel)`` cached njit builds of the gather loop ``fn``."""
    serial = njit(cache=True)(_clone(fn, "_serial"))
    parallel = njit(cache=True, parallel=True)(_clone(fn, "_parallel"))
    return serial, parallel
