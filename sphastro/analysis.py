r"""Diagnostics of a finished run from its snapshots: sphastro's own or SWIFT's.

:func:`analyse_snapshots` computes, per snapshot, the columns of
:class:`~sphastro.outputs.Diagnostics` (energies, momentum, angular momentum, bound
mass) and, for a collision, the separation of the two planets:

.. math::

    E_{kin} = \tfrac12 \sum_i m_i v_i^2, \quad E_{int} = \sum_i m_i u_i, \quad
    E_{pot} = \tfrac12 \sum_i m_i \phi_i,

with :math:`\phi_i` the potential the code wrote (SWIFT's and sphastro's snapshots both
have ``Potentials``; each code's own softening), and projected density maps.
:func:`analyse` does it for a directory and writes the same ``diagnostics.ecsv``,
``maps.hdf5``, ``energy.png`` and ``maps.png`` as ``sphastro collide``
(``sphastro analyse DIR``).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import astropy.units as u
import h5py
import numpy as np
from astropy.table import QTable

from .diagnostics import angular_momentum, bound_remnant, centre_of_mass, projected_density

__all__ = ["Analysis", "analyse_snapshots", "analyse", "find_snapshots"]

_PHYSICAL = {"time": "time", "kinetic_energy": "energy", "internal_energy": "energy",
             "potential_energy": "energy", "total_energy": "energy", "momentum": "momentum",
             "angular_momentum": "angular momentum", "bound_mass": "mass",
             "separation": "length"}  # fmt: skip


@dataclass
class Analysis:
    """What :func:`analyse_snapshots` returns.

    Attributes
    ----------
    diagnostics : QTable
        One row per snapshot.
    maps : list of (time Quantity, 2D Quantity)
        Projected density maps.
    extent : Quantity
        Half-width of the maps.
    """

    diagnostics: QTable
    maps: list = field(default_factory=list)
    extent: u.Quantity | None = None


def _n_target(snap) -> int | None:
    """The collision's target particle count (ids below it), from the snapshot's
    parameters (sphastro's ``n_target``, or an export's metadata)."""
    par = snap.parameters
    if "sphastro_export" in par:
        value = json.loads(par["sphastro_export"]).get("parameters", {}).get("n_target")
        return None if value is None else int(value)
    for key in ("scene_parameters:n_target", "n_target"):
        if key in par:
            return int(float(par[key]))
    return None


def analyse_snapshots(snapshots, *, n_maps: int = 6, map_extent=4.0, pixels: int = 200,
                      n_target: int | None = None) -> Analysis:  # fmt: skip
    """Diagnostics of a run from its snapshots (see the module notes).

    Parameters
    ----------
    snapshots : list of Snapshot
        From :func:`sphastro.io.read_snapshot` or :func:`sphastro.io.read_swift_run`, in
        time order, with one unit system.
    n_maps : int
        Projected density maps at that many snapshots, evenly spread (0: none).
    map_extent : Quantity or float
        Half-width of the maps: a length, or a multiple of the code unit of length (a
        collision's target radius).
    pixels : int
    n_target : int, optional
        Particles with ids below it are the target and the rest the impactor (a
        ``separation`` column); read from the snapshots' parameters if omitted.

    Returns
    -------
    Analysis
    """
    snapshots = list(snapshots)
    if not snapshots:
        raise ValueError("snapshots: none given")
    units = snapshots[0].units
    G = units.G
    if n_target is None:
        n_target = _n_target(snapshots[0])
    rows = []
    for snap in snapshots:
        p = snap.to_particles()
        t = snap.time
        row = {"time": float(units.to_code(t, "time", "time")) if isinstance(t, u.Quantity)
               else float(t)}  # fmt: skip
        v2 = np.sum(p.velocities**2, axis=1)
        pot = p.fields.get("potential")
        row["kinetic_energy"] = 0.5 * float(np.sum(p.masses * v2))
        row["internal_energy"] = float(np.sum(p.masses * p.internal_energy))
        row["potential_energy"] = 0.5 * float(np.sum(p.masses * pot)) if pot is not None else 0.0
        row["total_energy"] = (
            row["kinetic_energy"] + row["internal_energy"] + row["potential_energy"]
        )
        row["momentum"] = float(np.linalg.norm(p.momentum()))
        if p.dim == 3:
            row["angular_momentum"] = float(np.linalg.norm(angular_momentum(p)))
            row["bound_mass"] = bound_remnant(p, G, pot).mass
            if n_target is not None and 0 < n_target < p.n:
                target = p.ids < n_target
                row["separation"] = float(np.linalg.norm(
                    centre_of_mass(p, ~target)[0] - centre_of_mass(p, target)[0]))  # fmt: skip
        rows.append(row)
    table = QTable()
    for name in rows[0]:
        values = np.array([r.get(name, np.nan) for r in rows], dtype=float)
        table[name] = units.from_code_display(values, _PHYSICAL[name])
    e = np.array([r["total_energy"] for r in rows])
    if e[0] != 0:
        table.meta["energy_relative_change"] = float(np.max(np.abs(e - e[0])) / abs(e[0]))
    if "angular_momentum" in rows[0] and rows[0]["angular_momentum"] > 0:
        ang = np.array([r["angular_momentum"] for r in rows])
        table.meta["angular_momentum_relative_change"] = float(
            np.max(np.abs(ang - ang[0])) / ang[0])  # fmt: skip
    codes = sorted({_code_of(s) for s in snapshots})
    table.meta["code"] = ", ".join(codes)
    table.meta["snapshots"] = [str(s.path) for s in snapshots if s.path is not None]
    maps, extent = _maps(snapshots, n_maps, map_extent, pixels)
    return Analysis(table, maps, extent)


def _code_of(snap) -> str:
    if snap.path is not None and h5py.is_hdf5(snap.path):
        with h5py.File(snap.path, "r") as f:
            code = f["Header"].attrs.get("Code", b"unknown")
        return code.decode() if isinstance(code, bytes) else str(code)
    return "unknown"


def _maps(snapshots, n_maps: int, map_extent, pixels: int):
    if not n_maps or snapshots[0].dim != 3:
        return [], None
    units = snapshots[0].units
    if isinstance(map_extent, u.Quantity):
        ext = float(units.to_code(map_extent, "length", "map_extent"))
    else:
        ext = float(map_extent)
    if not (np.isfinite(ext) and ext > 0):
        raise ValueError(f"map_extent: must be > 0, got {map_extent!r}")
    # evenly spread, always ending with the last snapshot
    count = min(n_maps, len(snapshots))
    picks = np.unique(np.round(np.linspace(len(snapshots) - 1, 0, count)[::-1]).astype(int))
    kernel = _kernel_id(snapshots[0])
    maps = []
    for k in picks:
        p = snapshots[k].to_particles()
        img = projected_density(p, extent=ext, pixels=pixels, kernel_id=kernel)
        time = snapshots[k].time
        if isinstance(time, u.Quantity):
            time = units.from_code_display(units.to_code(time, "time", "time"), "time")
        maps.append((time, units.from_code_display(img, "surface density")))
    return maps, units.from_code_display(ext, "length")


def _kernel_id(snap) -> int:
    """The SPH kernel of the run (sphastro's id): from an export's metadata, else cubic."""
    from .core.kernels import KERNEL_IDS

    par = snap.parameters
    if "sphastro_export" in par:
        return KERNEL_IDS.get(json.loads(par["sphastro_export"]).get("kernel"), 0)
    return KERNEL_IDS.get(par.get("module_parameters:hydro:kernel", "'cubic'").strip("'\""), 0)


def find_snapshots(directory: str | os.PathLike) -> list:
    """The snapshots of a run directory, read and sorted by time: a SWIFT export's
    (``snapshots/`` beside ``sphastro_export.json``, put back in the scene's frame), or
    sphastro's ``snapshot_NNNN.hdf5``, or any directory of SWIFT snapshots."""
    from .io.snapshots import read_snapshot
    from .io.swift import EXPORT_FILE, read_swift_run

    directory = Path(directory)
    if not directory.is_dir():
        raise FileNotFoundError(f"directory: {directory} is not a directory")
    if (directory / EXPORT_FILE).is_file() or (directory / "snapshots").is_dir():
        return read_swift_run(directory)
    ours = sorted(directory.glob("snapshot_*.hdf5"))
    if ours:
        snaps = [read_snapshot(f) for f in ours]
        return sorted(snaps, key=lambda s: float(s.time.value if isinstance(s.time, u.Quantity)
                                                 else s.time))  # fmt: skip
    return read_swift_run(directory)


def analyse(directory: str | os.PathLike, output: str | os.PathLike | None = None, *,
            figures: bool = True, **options) -> Analysis:  # fmt: skip
    """:func:`analyse_snapshots` of a directory's snapshots (:func:`find_snapshots`),
    written to ``output`` (default: ``directory``) as ``diagnostics.ecsv``,
    ``maps.hdf5`` and, with ``figures``, ``energy.png`` and ``maps.png``.

    Parameters
    ----------
    directory : path
    output : path, optional
    figures : bool
    **options
        Passed to :func:`analyse_snapshots`.
    """
    from .io import write_table
    from .outputs import write_maps
    from .plotting import collision_maps_figure, energy_figure, save_figure

    result = analyse_snapshots(find_snapshots(directory), **options)
    out = Path(directory if output is None else output)
    out.mkdir(parents=True, exist_ok=True)
    write_table(result.diagnostics, out / "diagnostics.ecsv")
    if result.maps:
        write_maps(out / "maps.hdf5", result.maps, result.extent)
    if figures:
        save_figure(energy_figure(result.diagnostics), out / "energy.png")
        if result.maps:
            title = f"{result.diagnostics.meta['code']}: {directory}"
            save_figure(collision_maps_figure(result.maps, result.extent, title=title),
                        out / "maps.png")  # fmt: skip
    return result
