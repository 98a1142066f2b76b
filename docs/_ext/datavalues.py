"""Numbers in the docs read from the data that measured them, when the docs build.

A page writes ``{{ expression }}`` where a measured number goes; before the page is
parsed, each is replaced by the text of ``expression`` evaluated with:

- ``data``: every table of ``docs/data/*.ecsv`` by file stem (``data["bench_sod"]``), as
  an astropy :class:`~astropy.table.QTable` (its meta holds machine, date and command);
- ``row(name, **match)``: the one row of table ``name`` whose columns equal ``match``
  (an error if none or several match); a tuple or list in ``match`` means "any of these"
  (``N=(250, 1000, 8000)``);
- ``col(name, column, **match)``: that column over the matching rows, in table order (a
  numpy array);
- ``e(x, d=1)``, ``f(x, d=1)``, ``g(x, d=2)``: ``x`` as ``2.2e-3``, ``0.7`` or with ``d``
  significant digits;
- ``span(values, fmt=f)``: ``"lo-hi"`` of the values, each formatted by ``fmt``;
- ``join(values, fmt=e, sep=" / ")``: the values, each formatted by ``fmt``, joined by
  ``sep`` (``7.7e-3 / 2.2e-3 / 5.0e-4``);
- ``pct(x, d=0)``: ``x`` as a percentage (0.23 -> ``23%``);
- ``np``, and ``u`` and ``const`` (:mod:`astropy.units`, :mod:`astropy.constants`) for
  numbers computed from physical constants; ``sphastro``, and ``solve`` (the exact
  Riemann solver, :func:`sphastro.reference.riemann.solve`) for values computed from
  exact solutions rather than measured;
- ``docnumbers`` (``docs/_ext/docnumbers.py``): quick, deterministic measurements run
  when the docs build (each once per build, cached).

An expression that fails stops the build with the page and the expression named, so a
number can neither silently go stale nor be typed by hand. The tables are read once.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

__all__ = ["setup", "render"]

_EXPR = re.compile(r"\{\{(.+?)\}\}", re.DOTALL)


def _quantity_value(x):
    return getattr(x, "value", x)


def e(x, d: int = 1) -> str:
    """``2.2e-3`` (``d`` digits after the point; no padding of the exponent)."""
    mant, exp = f"{float(_quantity_value(x)):.{d}e}".split("e")
    return f"{mant}e{int(exp)}"


def f(x, d: int = 1) -> str:
    return f"{float(_quantity_value(x)):.{d}f}"


def g(x, d: int = 2) -> str:
    return f"{float(_quantity_value(x)):.{d}g}"


def pct(x, d: int = 0) -> str:
    return f"{100 * float(_quantity_value(x)):.{d}f}%"


def span(values, fmt=f) -> str:
    values = np.asarray(_quantity_value(values), dtype=float)
    return f"{fmt(values.min())}-{fmt(values.max())}"


def join(values, fmt=e, sep: str = " / ") -> str:
    return sep.join(fmt(x) for x in np.atleast_1d(_quantity_value(values)))


class _Data:
    def __init__(self, directory: Path):
        self.directory = directory
        self._tables = {}

    def __getitem__(self, name: str):
        if name not in self._tables:
            from astropy.table import QTable

            path = self.directory / f"{name}.ecsv"
            if not path.is_file():
                raise KeyError(f"no table {path}")
            self._tables[name] = QTable.read(path)
        return self._tables[name]

    def names(self) -> list[str]:
        """The stems of every table in the data folder."""
        return sorted(p.stem for p in self.directory.glob("*.ecsv"))

    def select(self, name: str, match: dict):
        table = self[name]
        keep = np.ones(len(table), dtype=bool)
        for key, value in match.items():
            column = np.asarray(table[key])
            if isinstance(value, (tuple, list)):
                keep &= np.isin(column, value)
            else:
                keep &= column == value
        return table[keep]


def namespace(directory: Path) -> dict:
    import astropy.constants as const
    import astropy.units as u

    data = _Data(directory)

    def row(name, **match):
        rows = data.select(name, match)
        if len(rows) != 1:
            raise ValueError(f"{name}: {len(rows)} rows match {match}, expected one")
        return rows[0]

    def col(name, column, **match):
        return np.asarray(_quantity_value(data.select(name, match)[column]))

    import docnumbers

    import sphastro
    from sphastro.reference.riemann import solve

    return {"data": data, "row": row, "col": col, "e": e, "f": f, "g": g, "pct": pct,
            "span": span, "join": join, "np": np, "u": u, "const": const,
            "sphastro": sphastro, "solve": solve, "docnumbers": docnumbers}  # fmt: skip


def render(text: str, ns: dict, where: str = "") -> str:
    """``text`` with every ``{{ expression }}`` replaced by its value."""

    def value(match):
        expression = " ".join(match.group(1).split())
        try:
            return str(eval(expression, ns))  # noqa: S307 -- the docs' own expressions
        except Exception as exc:
            raise RuntimeError(f"{where}: {{{{ {expression} }}}}: {exc}") from exc

    return _EXPR.sub(value, text)


def setup(app):
    directory = Path(app.srcdir) / "data"
    ns = namespace(directory)

    def source_read(app, docname, source):
        if "{{" in source[0]:
            source[0] = render(source[0], ns, docname)

    app.connect("source-read", source_read)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
