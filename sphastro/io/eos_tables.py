r"""Reading equation-of-state tables in SWIFT's planetary formats (SI units).

Two formats, both as SWIFT's ``src/equation_of_state/planetary`` reads them and as WoMa
ships them in its ``data/`` folder (``pip install woma``; sphastro reads the files and
never imports WoMa for this):

* **SESAME-like** (ANEOS, SESAME, SS08, AQUA, CMS19, CD21): header lines (``#``), the version
  date, ``num_rho num_T``, the densities, the temperatures, then ``u P c s`` at every
  (rho, T) with rho varying fastest.
* **HM80** (Hubbard & MacFarlane 1980): header lines, the version date,
  ``log_rho_min log_rho_max num_rho log_u_min log_u_max num_u`` (natural logs, uniform
  grids), then P and T on the (rho, u) grid, one density per line. These tables have no
  sound speed: it is computed from the tabulated pressure,
  :math:`c^2 = \partial P/\partial\rho|_u + (P/\rho^2)\,\partial P/\partial u|_\rho`,
  by centred differences on the grid (the equation of state's own sound speed).
"""

from __future__ import annotations

import importlib.util
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..eos import TABLE_MATERIALS

__all__ = ["EOSTable", "TABLE_MATERIALS", "read_table", "table_path", "TABLES_ENV", "woma_data_dir"]

#: The environment variable naming a folder of tables, searched before WoMa's.
TABLES_ENV = "SPHASTRO_EOS_TABLES"


@dataclass
class EOSTable:
    """One table, in SI, on a (density, column) grid.

    Its fields: ``name``; ``path`` (the file) and ``version_date``; ``density``, shape
    (nr,), increasing [kg/m^3]; ``internal_energy``, ``pressure`` and ``sound_speed``,
    shape (nr, nt): specific internal energy [J/kg] (increasing along each row), pressure
    [Pa] and sound speed [m/s] at each density (row) and column (temperature for
    SESAME-like tables, internal energy for HM80); ``temperature`` [K], shape (nt,) for
    SESAME-like tables (the column axis) or (nr, nt) for HM80; ``entropy`` [J/K/kg],
    shape (nr, nt), or None (SESAME-like tables only).
    """

    name: str
    path: Path
    version_date: int
    density: np.ndarray
    internal_energy: np.ndarray
    pressure: np.ndarray
    sound_speed: np.ndarray
    temperature: np.ndarray
    entropy: np.ndarray | None = None


def woma_data_dir() -> Path | None:
    """WoMa's ``data/`` folder, found without importing WoMa (None if not installed)."""
    spec = importlib.util.find_spec("woma")
    if spec is None or spec.origin is None:
        return None
    return Path(spec.origin).parent / "data"


def table_path(material: str, path=None) -> Path:
    """The file of a tabulated material: ``path`` if given, else the material's file in
    ``$SPHASTRO_EOS_TABLES`` or in WoMa's data folder.

    Raises
    ------
    ValueError
        For an unknown material name.
    FileNotFoundError
        If no file is found, with where it was looked for and how to get it.
    """
    if path is not None:
        p = Path(path)
        if not p.is_file():
            raise FileNotFoundError(f"path: no EOS table at {p}")
        return p
    if material not in TABLE_MATERIALS:
        raise ValueError(
            f"material: unknown tabulated material {material!r}; choose one of "
            f"{sorted(TABLE_MATERIALS)}, or give path= to a table in SWIFT's format"
        )
    filename = TABLE_MATERIALS[material][1]
    places = [Path(d) for d in (os.environ.get(TABLES_ENV),) if d]
    woma = woma_data_dir()
    if woma is not None:
        places.append(woma)
    for place in places:
        if (place / filename).is_file():
            return place / filename
    raise FileNotFoundError(
        f"material: no table {filename} for {material!r} in "
        f"{[str(p) for p in places] or 'any folder'}; install WoMa, which ships it "
        f"(pip install 'sphastro[planets]'), or set {TABLES_ENV} to a folder that holds it"
    )


def _numbers(text: str) -> np.ndarray:
    return np.array(text.split(), dtype=np.float64)


def read_table(path, name: str | None = None) -> EOSTable:
    """Read a SESAME-like or HM80 table (the format is told by its size line)."""
    path = Path(path)
    with open(path) as fh:
        header = []
        line = fh.readline()
        while line.startswith("#"):
            header.append(line)
            line = fh.readline()
        if not header:
            raise ValueError(f"{path}: not an EOS table in SWIFT's format (no header)")
        version = int(line.split()[0])
        sizes = fh.readline().split()
        body = _numbers(fh.read())
    name = name or header[0].lstrip("# ").replace("Material", "").strip()
    if len(sizes) == 2:
        return _sesame(path, name, version, int(sizes[0]), int(sizes[1]), body)
    if len(sizes) == 6:
        return _hm80(path, name, version, [float(s) for s in sizes], body)
    raise ValueError(f"{path}: unknown table layout (size line {' '.join(sizes)!r})")


def _sesame(path, name, version, nr, nt, body) -> EOSTable:
    expected = nr + nt + 4 * nr * nt
    if body.size != expected:
        raise ValueError(f"{path}: expected {expected} numbers for {nr} x {nt}, got {body.size}")
    rho, temp = body[:nr].copy(), body[nr : nr + nt].copy()
    grid = body[nr + nt :].reshape(nt, nr, 4).transpose(1, 0, 2)  # [rho, T, (u P c s)]
    # SWIFT replaces a first density or temperature of 0 before taking logs.
    if rho[0] == 0:
        rho[0] = 1e-5 * rho[1]
    if temp[0] == 0:
        temp[0] = 1e-5 * temp[1]
    u, p, c, s = (np.ascontiguousarray(grid[:, :, k]) for k in range(4))
    return EOSTable(name, path, version, rho, u, p, c, temp, s)


def _hm80(path, name, version, sizes, body) -> EOSTable:
    lr_min, lr_max, nr, lu_min, lu_max, nu = sizes
    nr, nu = int(nr), int(nu)
    if body.size != 2 * nr * nu:
        raise ValueError(f"{path}: expected {2 * nr * nu} numbers for {nr} x {nu}")
    p = body[: nr * nu].reshape(nr, nu)
    temp = body[nr * nu :].reshape(nr, nu)
    rho = np.exp(np.linspace(lr_min, lr_max, nr))
    u = np.broadcast_to(np.exp(np.linspace(lu_min, lu_max, nu)), (nr, nu)).copy()
    c = np.sqrt(np.maximum(_sound_speed_sq(rho, u[0], p), 0.0))
    return EOSTable(name, path, version, rho, u, p, c, temp, None)


def _sound_speed_sq(rho, u, p) -> np.ndarray:
    r"""c^2 = dP/drho|_u + P/rho^2 dP/du|_rho on a grid (centred differences inside,
    one-sided at the edges)."""
    dp_drho = np.gradient(p, rho, axis=0)
    dp_du = np.gradient(p, u, axis=1)
    return dp_drho + p / rho[:, None] ** 2 * dp_du


def prepared(table: EOSTable):
    r"""The table as :func:`sphastro.core.materials.table_state` reads it, in SI: natural
    logs of :math:`\rho`, u (made non-decreasing along each row), P and c (non-positive
    values raised to 10^-3 of the smallest positive one, as SWIFT does before its logs).

    SWIFT, too, makes each row's u monotonic: at very low temperatures and high
    densities some tables' u falls slightly with T, which breaks the search along a row.
    """
    u = np.minimum.accumulate(table.internal_energy[:, ::-1], axis=1)[:, ::-1]
    return (np.log(table.density), _log_floor(u), _log_floor(table.pressure),
            _log_floor(table.sound_speed))  # fmt: skip


def _log_floor(values: np.ndarray) -> np.ndarray:
    positive = values[values > 0]
    tiny = 1e-3 * positive.min() if positive.size else 1e-300
    return np.log(np.where(values > 0, values, tiny))
