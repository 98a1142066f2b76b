r"""A scene exported to SWIFT (Schaller et al. 2024): initial conditions, parameters and
the configure line, and SWIFT's outputs read back.

:func:`export_swift` writes, into one directory:

``NAME.hdf5``
    SWIFT initial conditions: ``PartType0`` with ``Coordinates``, ``Velocities``,
    ``Masses``, ``InternalEnergy``, ``SmoothingLength``, ``ParticleIDs`` and
    ``MaterialIDs`` (SWIFT's input names), the ``Header`` and ``Units`` groups, in the
    scene's code units (``InternalUnitSystem`` of the parameter file is the same system,
    so SWIFT converts nothing).
    They are written with h5py, with SWIFT's unit attributes on every dataset, rather
    than by ``swiftsimio.Writer``: that writer has no ``MaterialIDs`` (which SWIFT's
    planetary scheme requires) and swiftsimio is a test dependency only. swiftsimio
    reads them (tested).
``NAME.yml``
    The SWIFT parameter file: units, end time, snapshot and statistics times, the SPH
    resolution, CFL, viscosity, ``h_max``, gravity softening, opening criterion and time
    step, and the equation of state.
``configure.txt``
    The ``./configure`` line the scene needs (hydro scheme, equation of state, kernel,
    adiabatic index, dimension) and the command that runs it.
``sphastro_export.json``
    What SWIFT's snapshots cannot say and :func:`read_swift_run` needs to put them back
    in the scene's frame: the shift into SWIFT's box, the id offset, the scene's name,
    units, kernel and parameters.

The conversions, each exact for what the two codes share:

*Smoothing length.* SWIFT's :math:`h_S` is the kernel's standard width: its support is
:math:`H = \gamma_K h_S` (``kernel_gamma``, 1.825742 for the cubic spline in 3D).
sphastro's :math:`h` has support :math:`\kappa h` (:math:`\kappa = 2` for the cubic
spline), so :math:`h_S = \kappa h / \gamma_K`, the resolution
:math:`\eta_S = \kappa \eta / \gamma_K` and ``h_max`` likewise; both codes then hold the
same neighbours.

*Courant condition.* SWIFT steps :math:`\Delta t = 2\,C_S\, H / v_{sig}`; sphastro
:math:`\Delta t = C\, h / v_{sig}` with the same signal velocity
(:math:`c_i + c_j - 3 w_{ij}`), so :math:`C_S = C / (2\kappa)`.

*Softening.* SWIFT softens all gas with one Plummer-equivalent length
:math:`\epsilon_S` and a kernel of support :math:`2.8\,\epsilon_S`. sphastro's kernel
softening at :math:`\epsilon_i = \min(h_i, \epsilon_{max})` has support
:math:`\kappa\,\epsilon_i`; the export gives SWIFT the support of sphastro's at the
median smoothing length of the initial conditions, :math:`\epsilon_S = \kappa
\min(\tilde h, \epsilon_{max}) / 2.8` (a fixed softening converts the same way). For
the default collision this is close to the 0.05 R_J of SWIFT's own parameter file for
it. Denser gas (a planet's core) is softer in SWIFT
and sparser gas harder than in sphastro: this differs, and the comparison shows by how
much.

*Gravity step.* SWIFT's :math:`\Delta t = \sqrt{2\eta\,\epsilon_S/|\mathbf{a}|}`;
sphastro's :math:`C_a\sqrt{h/|\mathbf{a}|}`: ``eta`` is set to :math:`C_a^2/2`, the two
agreeing where :math:`\epsilon_S = h`.

*Opening criterion.* SWIFT's FMM with its adaptive criterion (``epsilon_fmm``, 1e-3 by
default, as in SWIFT's own parameter file for the collision, and as sphastro's collision
``force_accuracy``, which bounds its own error estimate) and ``theta_cr`` set to the
scene's opening angle (with sphastro's relative criterion, its largest angle), at most
:data:`SWIFT_THETA_CR_MAX`. SWIFT refuses ``theta_cr`` >= 1, where its expansion does
not converge; with the adaptive criterion, ``theta_cr`` sets only its first, geometric
step and the sizes of its task tree.

*Viscosity.* SWIFT's planetary scheme has a constant :math:`\alpha` with the Balsara
switch; the export gives it sphastro's :math:`\alpha_{max}` (sphastro's
``ArtificialViscosity(switch="none", balsara=True)`` is that viscosity). It has no
artificial conductivity.

*Box.* SWIFT needs every particle in :math:`[0, L)`. Periodic axes keep their box and are
shifted to start at 0; open axes get a cube ``box_size`` (default 40 times the particles'
largest extent), centred on the particles' bounding box. Particles that leave an open
box are removed by SWIFT.
"""

from __future__ import annotations

import json
import math
import os
import shlex
from dataclasses import dataclass, field
from pathlib import Path

import astropy.units as u
import h5py
import numpy as np
import yaml

from ..eos import IdealGas, Materials, Tabulated, Tillotson, material_name
from ..fields import CORE_FIELDS
from ..particles import Box, Particles
from ..physics.hydro import MATERIAL_FIELD
from ..units import UnitSystem
from .snapshots import _dataset_attributes
from .tables import atomic_path

__all__ = [
    "SwiftExport",
    "export_swift",
    "swift_configuration",
    "read_swift_run",
    "KERNEL_GAMMA",
    "EXPORT_FILE",
]

#: SWIFT's ``kernel_gamma`` (support over standard width, ``src/kernel_hydro.h``) per
#: sphastro kernel and dimension (1, 2, 3), with SWIFT's configure name.
KERNEL_GAMMA = {
    "cubic": ("cubic-spline", (1.732051, 1.778002, 1.825742)),
    "quintic": ("quintic-spline", (2.121321, 2.158131, 2.195775)),
    "wendland2": ("wendland-C2", (1.620185, 1.897367, 1.936492)),
    "wendland4": ("wendland-C4", (None, 2.171239, 2.207940)),
    "wendland6": ("wendland-C6", (None, 2.415230, 2.449490)),
}
#: SWIFT's gravity softening kernel support in Plummer-equivalent lengths
#: (``kernel_gravity_softening_plummer_equivalent``).
SWIFT_SOFTENING_SUPPORT = 2.8
#: The adiabatic indices SWIFT is built for (``--with-adiabatic-index``).
SWIFT_GAMMAS = {5.0 / 3.0: "5/3", 7.0 / 5.0: "7/5", 4.0 / 3.0: "4/3", 2.0: "2"}
#: The largest ``theta_cr`` written: the value of SWIFT's planetary examples and of its
#: parameter file for the two-Jupiter collision (SWIFT stops at start-up on 1 or more,
#: the collision's default largest angle).
SWIFT_THETA_CR_MAX = 0.5
#: The file beside the export that records how to map SWIFT's outputs back.
EXPORT_FILE = "sphastro_export.json"
#: SWIFT's default ``epsilon_fmm`` of the adaptive opening criterion.
DEFAULT_EPSILON_FMM = 1e-3
#: Open boxes: SWIFT's cube over the particles' largest extent.
DEFAULT_BOX_FACTOR = 40.0


@dataclass
class SwiftExport:
    """What :func:`export_swift` wrote.

    Attributes
    ----------
    directory : Path
    initial_conditions, parameter_file, configure_file, metadata_file : Path
    configure : list of str
        The arguments of SWIFT's ``./configure``.
    command : list of str
        The command that runs the export from its directory (``swift`` on the PATH).
    shift : numpy.ndarray
        Added to the scene's positions (code units) to put them in SWIFT's box.
    box_size : numpy.ndarray
        SWIFT's box (code units, three axes).
    parameters : dict
        The parameter file's content.
    """

    directory: Path
    initial_conditions: Path
    parameter_file: Path
    configure_file: Path
    metadata_file: Path
    configure: list
    command: list
    shift: np.ndarray
    box_size: np.ndarray
    parameters: dict = field(default_factory=dict)


def _modules(scene) -> tuple:
    """The scene's hydro and self-gravity modules; any other module has no SWIFT
    counterpart in the export and is refused."""
    hydro = gravity = None
    for m in scene.physics:
        if m.name == "hydro":
            hydro = m
        elif m.name == "self_gravity":
            gravity = m
        else:
            raise ValueError(
                f"scene: physics module {m.name!r} has no SWIFT counterpart in the export "
                "(it exports hydro and self_gravity)"
            )
    if hydro is None:
        raise ValueError("scene: the SWIFT export needs a hydro module (SWIFT's gas)")
    return hydro, gravity


def _material_ids(scene, hydro) -> np.ndarray:
    """SWIFT's material id per particle: ``particles.fields["material_id"]`` where the
    scene has one (a :class:`~sphastro.eos.Materials` mixture needs it), else that of the
    hydro module's one EOS."""
    p = scene.particles
    eos = hydro.eos
    if "material_id" in p.fields:
        ids = np.asarray(p.fields["material_id"], dtype=np.int64)
    elif isinstance(eos, (IdealGas, Tillotson, Tabulated)):
        ids = np.full(p.n, eos.material_id, dtype=np.int64)
    else:
        raise ValueError(
            f"scene: equation of state {eos!r} has no SWIFT planetary counterpart "
            "(the export takes IdealGas, Tillotson, Tabulated and Materials of them)"
        )
    if scene.units.is_dimensionless and np.any(ids != 0):
        raise ValueError("scene: a dimensionless scene cannot be exported with condensed "
                         "matter (SWIFT converts its EOS parameters to the ICs' units); "
                         "give the scene a UnitSystem")  # fmt: skip
    unknown = [int(i) for i in np.unique(ids) if _swift_name(int(i)) is None]
    if unknown:
        raise ValueError(f"scene: material ids {unknown} have no SWIFT material in the export")
    return ids


def _swift_name(mid: int) -> str | None:
    """SWIFT's parameter name of a material id (None for one SWIFT does not have)."""
    try:
        return material_name(mid)
    except ValueError:
        return None


def _table_file(eos, mid: int):
    """The table file of material ``mid`` of ``eos`` (None for an analytic one)."""
    member = eos.member(mid) if isinstance(eos, Materials) else eos
    return str(Path(member.path).resolve()) if isinstance(member, Tabulated) else None


def _gamma_name(eos, ids: np.ndarray) -> str | None:
    """SWIFT's ``--with-adiabatic-index`` for an ideal gas (None without ideal gas)."""
    if not np.any(ids == 0):
        return None
    gas = eos.member(0) if isinstance(eos, Materials) else eos
    gamma = getattr(gas, "gamma", None)
    for value, name in SWIFT_GAMMAS.items():
        if gamma is not None and math.isclose(gamma, value, rel_tol=1e-12):
            return name
    raise ValueError(
        f"scene: SWIFT is built for an ideal gas of gamma in {sorted(SWIFT_GAMMAS.values())}, "
        f"the scene has gamma = {gamma}"
    )


def swift_configuration(scene) -> dict:
    """How SWIFT must be built and run for ``scene``.

    Returns
    -------
    dict
        ``configure`` (the arguments of ``./configure``), ``run`` (of ``swift``, before
        the parameter file), ``kernel_gamma``, ``kappa`` (sphastro's kernel support),
        ``material_ids`` (per particle) and the ``hydro`` and ``gravity`` modules.

    Raises
    ------
    ValueError
        If the scene has physics, an equation of state, a kernel or an adiabatic index
        that SWIFT cannot run as the export writes it (the message says which).
    """
    hydro, gravity = _modules(scene)
    if hydro.density_estimate != "summation":
        raise ValueError(
            f"scene: density_estimate={hydro.density_estimate!r} has no counterpart in "
            "SWIFT's planetary scheme, which sums the density (its REMIX scheme evolves "
            "one, with other forces); export the scene with density_estimate='summation'"
        )
    dim = scene.particles.dim
    swift_kernel, gammas = KERNEL_GAMMA[hydro.kernel]
    gamma_k = gammas[dim - 1]
    if gamma_k is None:
        raise ValueError(f"scene: SWIFT has no {dim}D {swift_kernel} kernel")
    ids = _material_ids(scene, hydro)
    configure = ["--with-hydro=planetary", "--with-equation-of-state=planetary",
                 f"--with-kernel={swift_kernel}"]  # fmt: skip
    gamma = _gamma_name(hydro.eos, ids)
    if gamma is not None:
        configure.append(f"--with-adiabatic-index={gamma}")
    if dim != 3:
        configure.append(f"--with-hydro-dimension={dim}")
    configure.append("--disable-mpi")
    run = ["--hydro"] + (["--self-gravity"] if gravity is not None else [])
    return {"configure": configure, "run": run, "kernel_gamma": gamma_k,
            "kappa": hydro.kappa, "material_ids": ids, "hydro": hydro,
            "gravity": gravity}  # fmt: skip


def _time(value, scene, name: str) -> float | None:
    if value is None:
        return None
    return scene.code_time(value, name)


def _box(scene, box_size) -> tuple[np.ndarray, np.ndarray, bool]:
    """SWIFT's box (3 axes, code units), the shift into it, and whether it is periodic."""
    p, box = scene.particles, scene.box
    x = p.positions
    dim = p.dim
    if box.periodic.any() and not box.periodic.all():
        raise ValueError("scene: SWIFT's box is periodic on every axis or on none")
    size = np.ones(3)
    shift = np.zeros(dim)
    if box.periodic.all():
        size[:dim] = box.size
        shift[:] = -box.lo
        return size, shift, True
    lo, hi = x.min(axis=0), x.max(axis=0)
    extent = float((hi - lo).max()) or 1.0
    if box_size is None:
        side = DEFAULT_BOX_FACTOR * extent
    else:
        side = float(scene.units.to_code(box_size, "length", "box_size"))
        if not (np.isfinite(side) and side > extent):
            raise ValueError(
                f"box_size: must exceed the particles' extent {extent:g} (code units), "
                f"got {box_size!r}"
            )
    size[:] = side
    shift[:] = 0.5 * side - 0.5 * (lo + hi)
    return size, shift, False


def _units_section(units: UnitSystem) -> dict:
    f = units.cgs_factors()
    return {"UnitMass_in_cgs": f["mass"], "UnitLength_in_cgs": f["length"],
            "UnitVelocity_in_cgs": f["length"] / f["time"], "UnitCurrent_in_cgs": 1.0,
            "UnitTemp_in_cgs": 1.0}  # fmt: skip


def _parameters(scene, config, name: str, *, t_end, snapshot_every, statistics_every,
                periodic: bool, epsilon_fmm: float,
                acceleration_factor: float) -> dict:  # fmt: skip
    hydro, gravity = config["hydro"], config["gravity"]
    dim, ratio = scene.particles.dim, config["kappa"] / config["kernel_gamma"]
    t0 = scene.start_time_code
    par = {
        "MetaData": {"run_name": name},
        "InternalUnitSystem": _units_section(scene.units),
        "InitialConditions": {"file_name": f"{name}.hdf5", "periodic": int(periodic)},
        "TimeIntegration": {"time_begin": t0, "time_end": t_end,
                            "dt_min": 1e-10 * (t_end - t0), "dt_max": 0.1 * (t_end - t0)},
        "Snapshots": {"subdir": "snapshots", "basename": name, "time_first": t0,
                      "delta_time": snapshot_every},
        "Statistics": {"time_first": t0, "delta_time": statistics_every},
        "Restarts": {"enable": 0},
        "SPH": {
            "resolution_eta": float(hydro.eta_for(dim) * ratio),
            "delta_neighbours": 0.1,
            "CFL_condition": float(hydro.courant / (2.0 * config["kappa"])),
            "viscosity_alpha": float(hydro.viscosity.alpha_max),
            "h_tolerance": float(hydro.h_tolerance),
        },
        "EoS": {},
    }  # fmt: skip
    if hydro.h_max is not None:
        par["SPH"]["h_max"] = float(hydro.h_max * ratio)
    ids = np.unique(config["material_ids"])
    for mid in ids:
        name = material_name(int(mid))
        par["EoS"][f"planetary_use_{name}"] = 1
        table = _table_file(hydro.eos, int(mid))
        if table is not None:  # SWIFT reads the same table file (WoMa's, as sphastro)
            par["EoS"][f"planetary_{name}_table_file"] = table
    if gravity is not None:
        if gravity.from_h:  # one softening for all gas: sphastro's at the median h
            eps = float(np.median(scene.particles.smoothing_length))
            if gravity.max_softening is not None:
                eps = min(eps, float(gravity.max_softening))
            eps *= gravity.kappa / SWIFT_SOFTENING_SUPPORT
        else:
            eps = float(gravity.softening)
            if gravity.kappa > 0:  # a kernel of support kappa * eps
                eps *= gravity.kappa / SWIFT_SOFTENING_SUPPORT
        par["Gravity"] = {
            "eta": 0.5 * acceleration_factor**2,
            "MAC": "adaptive",
            "epsilon_fmm": float(epsilon_fmm),
            "theta_cr": min(float(gravity.opening_angle), SWIFT_THETA_CR_MAX),
            "max_physical_baryon_softening": eps,
            "max_physical_DM_softening": eps,
            "comoving_baryon_softening": eps,
            "comoving_DM_softening": eps,
        }
        par["Scheduler"] = {"max_top_level_cells": 16}
    return par


def _write_ics(path: Path, particles: Particles, units: UnitSystem, *, shift, box_size,
               h_factor: float, material_ids, time: float, id_offset: int) -> None:  # fmt: skip
    n, dim = particles.n, particles.dim
    x = np.zeros((n, 3))
    x[:, :dim] = particles.positions + shift
    v = np.zeros((n, 3))
    v[:, :dim] = particles.velocities
    per_type = np.zeros(7, dtype=np.int64)
    per_type[0] = n
    f_cgs = units.cgs_factors()
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        header = f.create_group("Header")
        for key, value in {
            "BoxSize": np.asarray(box_size, dtype=np.float64),
            "NumPart_Total": (per_type & 0xFFFFFFFF).astype(np.uint32),
            "NumPart_Total_HighWord": (per_type >> 32).astype(np.uint32),
            "NumPart_ThisFile": per_type,
            "MassTable": np.zeros(7),
            "Time": np.array([time]),
            "NumFilesPerSnapshot": np.array([1], dtype=np.int32),
            "Flag_Entropy_ICs": np.zeros(7, dtype=np.int32),
            "Dimension": np.array([dim], dtype=np.int32),
        }.items():
            header.attrs[key] = value
        group = f.create_group("Units")
        for base, attr in (("mass", "Unit mass in cgs (U_M)"),
                           ("length", "Unit length in cgs (U_L)"),
                           ("time", "Unit time in cgs (U_t)")):  # fmt: skip
            group.attrs[attr] = np.array([f_cgs[base]])
        group.attrs["Unit current in cgs (U_I)"] = np.array([1.0])
        group.attrs["Unit temperature in cgs (U_T)"] = np.array([1.0])
        gas = f.create_group("PartType0")
        columns = {
            "Coordinates": ("position", x),
            "Velocities": ("velocity", v),
            "Masses": ("mass", particles.masses),
            "InternalEnergy": ("internal_energy", particles.internal_energy),
            "SmoothingLength": ("smoothing_length", particles.smoothing_length * h_factor),
            "ParticleIDs": ("id", (particles.ids + id_offset).astype(np.uint64)),
            "MaterialIDs": (MATERIAL_FIELD, np.asarray(material_ids, dtype=np.int32)),
        }
        for name, (spec, values) in columns.items():
            spec = CORE_FIELDS[spec] if isinstance(spec, str) else spec
            dset = gas.create_dataset(name, data=values)
            # SWIFT's unit attributes, so that swiftsimio reads the ICs with units
            for key, value in _dataset_attributes(spec, f_cgs).items():
                dset.attrs[key] = value


def _text_value(value):
    """Scene parameters as JSON-ready values (Quantities as text)."""
    if isinstance(value, u.Quantity):
        return value.to_string()
    if isinstance(value, dict):
        return {str(k): _text_value(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_text_value(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return repr(value)


def export_swift(
    scene,
    directory: str | os.PathLike,
    *,
    t_end=None,
    snapshot_every=None,
    statistics_every=None,
    box_size=None,
    epsilon_fmm: float = DEFAULT_EPSILON_FMM,
    acceleration_factor: float = 0.25,
    threads: int = 1,
    overwrite: bool = False,
) -> SwiftExport:
    """Write ``scene`` as a SWIFT run: initial conditions, parameter file, configure line
    (see the module notes for what is converted and how).

    Parameters
    ----------
    scene : Scene
        Hydrodynamics, with or without self-gravity; ideal gas (SWIFT's material 0),
        Tillotson or tabulated materials, or a :class:`~sphastro.eos.Materials` mixture
        of them (each table's file goes to the parameter file as
        ``planetary_NAME_table_file``).
    directory : path
        Created if needed; holds ``NAME.hdf5``, ``NAME.yml``, ``configure.txt`` and
        ``sphastro_export.json`` (NAME: the scene's name).
    t_end : Quantity, optional
        End time (default: the scene's).
    snapshot_every : Quantity, optional
        Time between SWIFT's snapshots (default: a tenth of the run).
    statistics_every : Quantity, optional
        Time between the lines of SWIFT's ``statistics.txt`` (default: a hundredth).
    box_size : Quantity, optional
        SWIFT's cube on open axes (default: 40 times the particles' largest extent).
    epsilon_fmm : float
        SWIFT's adaptive opening criterion (relative force accuracy).
    acceleration_factor : float
        :class:`~sphastro.Simulation`'s ``acceleration_factor``, for SWIFT's gravity
        ``eta``.
    threads : int
        Threads in the run command written to ``configure.txt``.
    overwrite : bool
        Replace an earlier export in ``directory``.

    Returns
    -------
    SwiftExport

    Raises
    ------
    ValueError
        Before anything is written, if the scene cannot be exported (physics, EOS,
        kernel, gamma), a time is not positive, or the files exist and ``overwrite`` is
        False.
    """
    from ..simulation import Scene

    if not isinstance(scene, Scene):
        raise TypeError(f"scene: expected a Scene, got {type(scene).__name__}")
    config = swift_configuration(scene)
    t0 = scene.start_time_code
    end = _time(t_end, scene, "t_end") if t_end is not None else scene.t_end_code
    if end is None or not end > t0:
        raise ValueError(f"t_end: the export needs an end time after the start, got {t_end!r}")
    snap = _time(snapshot_every, scene, "snapshot_every") or 0.1 * (end - t0)
    stats = _time(statistics_every, scene, "statistics_every") or 0.01 * (end - t0)
    for name, value in (("snapshot_every", snap), ("statistics_every", stats)):
        if not value > 0:
            raise ValueError(f"{name}: must be > 0")
    if not (np.isfinite(epsilon_fmm) and 0 < epsilon_fmm < 1):
        raise ValueError(f"epsilon_fmm: must lie in (0, 1), got {epsilon_fmm!r}")
    if int(threads) < 1:
        raise ValueError(f"threads: must be >= 1, got {threads!r}")
    p = scene.particles
    if p.smoothing_length is None:
        raise ValueError("scene: the particles need smoothing lengths (SWIFT's ICs do)")
    name = scene.name
    out = Path(directory)
    files = [out / f"{name}.hdf5", out / f"{name}.yml", out / "configure.txt", out / EXPORT_FILE]
    existing = [str(f) for f in files if f.exists()]
    if existing and not overwrite:
        raise FileExistsError(f"directory: {', '.join(existing)} exist (overwrite=True "
                              "replaces them)")  # fmt: skip
    size, shift, periodic = _box(scene, box_size)
    par = _parameters(scene, config, name, t_end=end, snapshot_every=snap,
                      statistics_every=stats, periodic=periodic, epsilon_fmm=epsilon_fmm,
                      acceleration_factor=acceleration_factor)  # fmt: skip
    id_offset = 1 if int(p.ids.min()) <= 0 else 0  # SWIFT's ids are > 0
    out.mkdir(parents=True, exist_ok=True)
    h_factor = config["kappa"] / config["kernel_gamma"]
    _write_ics(files[0], p, scene.units, shift=shift, box_size=size, h_factor=h_factor,
               material_ids=config["material_ids"], time=t0, id_offset=id_offset)  # fmt: skip
    with atomic_path(files[1]) as tmp:
        tmp.write_text(f"# SWIFT parameters of sphastro scene '{name}' (sphastro.io.export_swift)\n"
                       + yaml.safe_dump(par, sort_keys=False))  # fmt: skip
    command = ["swift", *config["run"], f"--threads={int(threads)}", files[1].name]
    with atomic_path(files[2]) as tmp:
        tmp.write_text(
            "# Build SWIFT for this scene (in SWIFT's source directory):\n"
            f"./configure {' '.join(config['configure'])}\nmake\n"
            f"# Run it (in {out}):\n{shlex.join(command)}\n"
        )
    meta = {
        "scene": name,
        "units": scene.units.cgs_factors(),
        "dimensionless": bool(scene.units.is_dimensionless),
        "dim": int(p.dim),
        "shift": shift.tolist(),
        "box_size": size.tolist(),
        "id_offset": id_offset,
        "kernel": config["hydro"].kernel,
        "kernel_gamma": config["kernel_gamma"],
        "kappa": config["kappa"],
        "start_time": t0,
        "t_end": end,
        "configure": config["configure"],
        "command": command,
        "parameters": _text_value(scene.parameters),
    }
    with atomic_path(files[3]) as tmp:
        tmp.write_text(json.dumps(meta, indent=1))
    return SwiftExport(out, *files, config["configure"], command, shift, size, par)


def _export_metadata(directory: Path) -> dict | None:
    for d in (directory, directory.parent):
        f = d / EXPORT_FILE
        if f.is_file():
            return json.loads(f.read_text())
    return None


def read_swift_run(directory: str | os.PathLike) -> list:
    """SWIFT's snapshots of an exported run, in time order, in the scene's frame.

    Parameters
    ----------
    directory : path
        The export directory (its ``snapshots/`` are read) or a directory of snapshots.
        With the ``sphastro_export.json`` of :func:`export_swift` beside them, the shift
        into SWIFT's box and the id offset are undone; without it (any SWIFT run), the
        snapshots are returned as SWIFT wrote them.

    Returns
    -------
    list of Snapshot
        As :func:`sphastro.io.read_snapshot` reads them, sorted by time; each has
        ``parameters["sphastro_export"]`` (the export's metadata as JSON text) where the
        export was found.
    """
    from .snapshots import read_snapshot

    directory = Path(directory)
    if not directory.is_dir():
        raise FileNotFoundError(f"directory: {directory} is not a directory")
    snap_dir = directory / "snapshots" if (directory / "snapshots").is_dir() else directory
    files = sorted(f for f in snap_dir.glob("*.hdf5") if h5py.is_hdf5(f))
    meta = _export_metadata(snap_dir)
    if meta is not None:
        ics = f"{meta['scene']}.hdf5"
        files = [f for f in files if f.name != ics]
    snaps = [read_snapshot(f) for f in files]
    if not snaps:
        raise FileNotFoundError(f"directory: no snapshots in {snap_dir}")
    snaps.sort(key=lambda s: float(s.units.to_code(s.time, "time", "time")
                                   if isinstance(s.time, u.Quantity) else s.time))  # fmt: skip
    if meta is not None:
        for s in snaps:
            _to_scene_frame(s, meta)
    return snaps


def _to_scene_frame(snap, meta: dict) -> None:
    """Undo the export's shift and id offset in place."""
    shift = np.asarray(meta["shift"], dtype=float)
    col = snap.table["position"]
    if isinstance(col, u.Quantity):
        snap.table["position"] = col - snap.units.from_code(shift, "length")
    else:
        snap.table["position"] = np.asarray(col) - shift
    snap.table["id"] = np.asarray(snap.table["id"]).astype(np.int64) - int(meta["id_offset"])
    snap.box = Box(np.zeros(snap.dim) - shift, snap.box.size, snap.box.periodic)
    snap.parameters["sphastro_export"] = json.dumps(meta)
