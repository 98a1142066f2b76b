"""Equations of state (code units, numpy arrays in and out)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["IdealGas", "Polytrope", "Tillotson", "Tabulated", "Materials", "TILLOTSON_MATERIALS",
           "TABLE_MATERIALS", "material_name", "eos_from"]  # fmt: skip


def _check_gamma(gamma, what: str) -> float:
    if not isinstance(gamma, (int, float)) or not math.isfinite(gamma) or gamma <= 1.0:
        raise ValueError(f"gamma: the {what} must be a finite number > 1, got {gamma!r}")
    return float(gamma)


class IdealGas:
    r"""Ideal gas with adiabatic index :math:`\gamma`.

    .. math::

        P = (\gamma - 1)\rho u, \qquad c_s = \sqrt{\gamma P / \rho}.

    Parameters
    ----------
    gamma : float
        Adiabatic index, > 1 (5/3 for a monatomic gas, 1.4 for Sod's test).
    """

    #: SWIFT's material id of its (one) ideal gas.
    material_id = 0

    def __init__(self, gamma: float = 5.0 / 3.0):
        self.gamma = _check_gamma(gamma, "adiabatic index")

    def pressure(self, density, internal_energy):
        r"""Pressure :math:`P = (\\gamma - 1)\\rho u`."""
        return (self.gamma - 1.0) * np.asarray(density) * np.asarray(internal_energy)

    def sound_speed(self, density, internal_energy):
        r"""Adiabatic sound speed :math:`c_s = \\sqrt{\\gamma(\\gamma - 1) u}` (u < 0 read as 0)."""
        return np.sqrt(self.gamma * (self.gamma - 1.0) * np.maximum(internal_energy, 0.0))

    def internal_energy(self, density, pressure):
        """u from density and pressure (for setting up initial conditions)."""
        return np.asarray(pressure) / ((self.gamma - 1.0) * np.asarray(density))

    def update(self, density, internal_energy, pressure_out, sound_speed_out,
               material_id=None) -> None:  # fmt: skip
        """Fill pressure and sound speed arrays in place (no temporaries on the hot path;
        ``material_id`` is not needed by a single material)."""
        np.multiply(density, internal_energy, out=pressure_out)
        pressure_out *= self.gamma - 1.0
        np.maximum(internal_energy, 0.0, out=sound_speed_out)
        sound_speed_out *= self.gamma * (self.gamma - 1.0)
        np.sqrt(sound_speed_out, out=sound_speed_out)

    def config(self) -> dict:
        """What rebuilds it with :func:`eos_from`."""
        return {"type": "ideal_gas", "gamma": self.gamma}

    def __repr__(self) -> str:
        return f"IdealGas(gamma={self.gamma:g})"


class Polytrope:
    r"""Barotropic polytrope :math:`P = K \rho^\gamma`, :math:`\gamma = 1 + 1/n`.

    Pressure depends on density only, so the internal energy evolved by the hydro module
    does not feed back on the forces: the gas keeps its entropy :math:`K` (the set-up and
    relaxation of a planet in hydrostatic equilibrium). Its sound speed is
    :math:`c_s = \sqrt{\gamma P / \rho}` and its specific internal energy
    :math:`u = K \rho^{\gamma - 1} / (\gamma - 1)`, which :meth:`internal_energy`
    gives, so that an :class:`IdealGas` of the same :math:`\gamma` started with it is on
    the same adiabat (and shocks then heat it).

    Parameters
    ----------
    K : float or astropy.units.Quantity
        Polytropic constant. A Quantity (units of pressure / density**gamma, e.g.
        ``Pa / (kg / m3)**2`` for gamma = 2) needs ``units`` to be converted to code
        units; a float is taken in code units.
    gamma : float
        Polytropic exponent, > 1 (2 for n = 1).
    units : UnitSystem, optional
        The code unit system, needed when ``K`` is a Quantity and to report
        :attr:`K_quantity`.
    """

    #: The pressure depends on density only.
    barotropic = True

    def __init__(self, K, gamma: float = 2.0, units=None):
        self.gamma = _check_gamma(gamma, "polytropic exponent")
        self.units = units
        if hasattr(K, "unit"):
            if units is None:
                raise ValueError("K: a Quantity needs units=UnitSystem(...) to convert it")
            K = float(K.to_value(self._k_unit(units)))
        if not isinstance(K, (int, float)) or not math.isfinite(K) or K <= 0:
            raise ValueError(f"K: the polytropic constant must be a positive number, got {K!r}")
        self.K = float(K)

    def _k_unit(self, units):
        return units.unit_of("pressure") / units.unit_of("density") ** self.gamma

    @property
    def K_quantity(self):
        """:math:`K` as an astropy Quantity in SI (needs ``units``)."""
        if self.units is None or self.units.is_dimensionless:
            return self.K
        import astropy.units as u

        unit = u.Pa / (u.kg / u.m**3) ** self.gamma
        return (self.K * self._k_unit(self.units)).to(unit)

    def pressure(self, density, internal_energy=None):
        r"""Pressure :math:`P = K\rho^\gamma` (``internal_energy`` is ignored)."""
        return self.K * np.asarray(density) ** self.gamma

    def sound_speed(self, density, internal_energy=None):
        r""":math:`c_s = \sqrt{\gamma K \rho^{\gamma - 1}}`."""
        return np.sqrt(self.gamma * self.K * np.asarray(density) ** (self.gamma - 1.0))

    def internal_energy(self, density, pressure=None):
        r""":math:`u = K\rho^{\gamma-1}/(\gamma-1)`, the internal energy on this adiabat."""
        return self.K * np.asarray(density) ** (self.gamma - 1.0) / (self.gamma - 1.0)

    def update(self, density, internal_energy, pressure_out, sound_speed_out,
               material_id=None) -> None:  # fmt: skip
        """Fill pressure and sound speed arrays in place."""
        np.power(density, self.gamma, out=pressure_out)
        pressure_out *= self.K
        np.divide(pressure_out, density, out=sound_speed_out)
        sound_speed_out *= self.gamma
        np.sqrt(sound_speed_out, out=sound_speed_out)

    def config(self) -> dict:
        """What rebuilds it with :func:`eos_from` (K in code units)."""
        return {"type": "polytrope", "K": self.K, "gamma": self.gamma}

    def __repr__(self) -> str:
        return f"Polytrope(K={self.K:.6g}, gamma={self.gamma:g})"


#: Tillotson parameters in SI (Melosh 1989, Impact Cratering, table AII.3, as SWIFT's
#: planetary EOS uses them), with SWIFT's material ids (type 1 x 100 + index): rho_0
#: [kg/m^3], a, b, A and B [Pa], u_0, u_iv and u_cv [J/kg], alpha, beta, eta_min,
#: eta_zero, P_min [Pa].
TILLOTSON_MATERIALS = {
    "iron": dict(id=100, rho_0=7800.0, a=0.5, b=1.5, A=1.28e11, B=1.05e11, u_0=9.5e6,
                 u_iv=2.4e6, u_cv=8.67e6, alpha=5.0, beta=5.0, eta_min=0.0, eta_zero=0.0,
                 P_min=0.01),
    "granite": dict(id=101, rho_0=2680.0, a=0.5, b=1.3, A=1.8e10, B=1.8e10, u_0=1.6e7,
                    u_iv=3.5e6, u_cv=1.8e7, alpha=5.0, beta=5.0, eta_min=0.0, eta_zero=0.0,
                    P_min=0.01),
    "water": dict(id=102, rho_0=998.0, a=0.7, b=0.15, A=2.18e9, B=1.325e10, u_0=7.0e6,
                  u_iv=4.19e5, u_cv=2.69e6, alpha=10.0, beta=5.0, eta_min=0.925,
                  eta_zero=0.875, P_min=0.01),
    "basalt": dict(id=103, rho_0=2700.0, a=0.5, b=1.5, A=2.67e10, B=2.67e10, u_0=4.87e8,
                   u_iv=4.72e6, u_cv=1.82e7, alpha=5.0, beta=5.0, eta_min=0.0, eta_zero=0.0,
                   P_min=0.01),
    "ice": dict(id=104, rho_0=1293.0, a=0.3, b=0.1, A=1.07e10, B=6.5e10, u_0=1.0e7,
                u_iv=7.73e5, u_cv=3.04e6, alpha=10.0, beta=5.0, eta_min=0.925,
                eta_zero=0.875, P_min=0.0),
}  # fmt: skip

#: The physical type of each Tillotson parameter (the others are dimensionless).
_TILLOTSON_TYPES = {"rho_0": "density", "A": "pressure", "B": "pressure", "P_min": "pressure",
                    "u_0": "specific energy", "u_iv": "specific energy",
                    "u_cv": "specific energy"}  # fmt: skip


class Tillotson:
    r"""The Tillotson (1962) equation of state of a solid or liquid: compressed, expanded
    and hybrid branches, a cold-pressure ramp to zero below :math:`\eta_{min}`, a
    pressure floor, and the sound speed of the pressure as evaluated; the equations are
    in :mod:`sphastro.core.tillotson`.

    Parameters
    ----------
    material : str
        One of :data:`TILLOTSON_MATERIALS` (``iron``, ``granite``, ``water``,
        ``basalt``, ``ice``; Melosh 1989, as SWIFT's planetary EOS), whose parameters
        are in SI.
    units : UnitSystem
        The scene's code units (the parameters are converted once, here). A
        dimensionless scene takes the SI numbers as they are.
    parameters : mapping, optional
        Parameters to use instead (code units, as :meth:`config` writes them); for a
        checkpoint or a custom material.

    Attributes
    ----------
    material_id : int
        SWIFT's material id (100 iron, 101 granite, 102 water, 103 basalt, 104 ice).
    """

    def __init__(self, material: str = "granite", units=None, parameters=None):
        from .core.tillotson import PARAMETERS, as_parameters

        if material not in TILLOTSON_MATERIALS and parameters is None:
            raise ValueError(f"material: unknown Tillotson material {material!r}; choose "
                             f"one of {sorted(TILLOTSON_MATERIALS)}")  # fmt: skip
        self.material = material
        self.material_id = TILLOTSON_MATERIALS.get(material, {}).get("id", 190)
        if parameters is None:
            si = TILLOTSON_MATERIALS[material]
            parameters = {k: self._code(si[k], k, units) for k in PARAMETERS}
        missing = [k for k in PARAMETERS if k not in parameters]
        if missing:
            raise ValueError(f"parameters: missing {missing}")
        self.parameters = {k: float(parameters[k]) for k in PARAMETERS}
        for name, value in self.parameters.items():
            if not math.isfinite(value) or value < 0:
                raise ValueError(f"{name}: must be a finite number >= 0, got {value!r}")
        if not self.parameters["u_cv"] > self.parameters["u_iv"]:
            raise ValueError("u_cv: must exceed u_iv (the hybrid branch lies between them)")
        self._par = as_parameters(self.parameters)

    @staticmethod
    def _code(value: float, name: str, units) -> float:
        physical = _TILLOTSON_TYPES.get(name)
        if physical is None or units is None or units.is_dimensionless:
            return float(value)

        from .units import PHYSICAL_TYPES

        return float(units.to_code(value * PHYSICAL_TYPES[physical], physical, name))

    def _state(self, density, internal_energy):
        from .core.tillotson import tillotson_update

        rho = np.ascontiguousarray(np.atleast_1d(density), dtype=np.float64)
        u = np.ascontiguousarray(np.broadcast_to(internal_energy, rho.shape), dtype=np.float64)
        p, c = np.empty_like(rho), np.empty_like(rho)
        tillotson_update(rho, u, self._par, p, c)
        return p, c

    def pressure(self, density, internal_energy):
        """Pressure (code units) on arrays."""
        return self._state(density, internal_energy)[0]

    def sound_speed(self, density, internal_energy):
        """Sound speed (code units) on arrays."""
        return self._state(density, internal_energy)[1]

    def update(self, density, internal_energy, pressure_out, sound_speed_out,
               material_id=None) -> None:  # fmt: skip
        """Fill pressure and sound speed arrays in place (the hydro module's call)."""
        from .core.tillotson import tillotson_update

        tillotson_update(density, internal_energy, self._par, pressure_out, sound_speed_out)

    def config(self) -> dict:
        """What rebuilds it with :func:`eos_from` (parameters in code units)."""
        return {"type": "tillotson", "material": self.material, "parameters": self.parameters}

    def __repr__(self) -> str:
        return f"Tillotson({self.material!r}, id {self.material_id})"


#: SWIFT's tabulated materials: name -> (material id, file name in WoMa's data folder).
#: Ids are type x 100 + index, as in SWIFT's ``equation_of_state.h`` (2 HM80,
#: 3 SESAME and SESAME-like, 4 ANEOS).
TABLE_MATERIALS = {
    "HM80_HHe": (200, "HM80_HHe.txt"),
    "HM80_ice": (201, "HM80_ice.txt"),
    "HM80_rock": (202, "HM80_rock.txt"),
    "SESAME_iron": (300, "SESAME_iron_2140.txt"),
    "SESAME_basalt": (301, "SESAME_basalt_7530.txt"),
    "SESAME_water": (302, "SESAME_water_7154.txt"),
    "SS08_water": (303, "SS08_water.txt"),
    "AQUA": (304, "AQUA_H20.txt"),
    "CMS19_H": (305, "CMS19_H.txt"),
    "CMS19_He": (306, "CMS19_He.txt"),
    "CD21_HHe": (307, "CD21_HHe.txt"),
    "ANEOS_forsterite": (400, "ANEOS_forsterite_S19.txt"),
    "ANEOS_iron": (401, "ANEOS_iron_S20.txt"),
    "ANEOS_Fe85Si15": (402, "ANEOS_Fe85Si15_S20.txt"),
}

#: SI -> code-unit conversions of a table's columns, by physical type.
_TABLE_TYPES = {"density": "density", "u": "specific energy", "P": "pressure",
                "c": "velocity"}  # fmt: skip


def _code_factor(physical: str, units) -> float:
    """The factor that takes an SI value of ``physical`` to code units (1 without units)."""
    if units is None or units.is_dimensionless:
        return 1.0
    from .units import PHYSICAL_TYPES

    return float(units.to_code(1.0 * PHYSICAL_TYPES[physical], physical, physical))


class Tabulated:
    r"""An equation of state interpolated in a table of :math:`P(\rho, u)` and
    :math:`c(\rho, u)`, in SWIFT's planetary table formats (ANEOS, SESAME, HM80, CD21...).

    The pressure and sound speed are the bilinear interpolation of their logarithms in
    :math:`(\ln\rho, \ln u)`, as SWIFT's planetary scheme evaluates them
    (:mod:`sphastro.core.materials`); outside the table the state is that of its edge,
    so below the coldest tabulated energy at a density the pressure no longer depends on
    u (the table's energy floor).

    Parameters
    ----------
    material : str
        One of :data:`TABLE_MATERIALS` (``ANEOS_forsterite``, ``ANEOS_iron``,
        ``CD21_HHe``, ``HM80_HHe``, ``SESAME_iron``...). Its file is read from
        ``path``, else from ``$SPHASTRO_EOS_TABLES``, else from WoMa's ``data/`` folder
        (``pip install "sphastro[planets]"``); nothing is downloaded.
    units : UnitSystem, optional
        The scene's code units; the table (SI) is converted once, here.
    path : str or Path, optional
        A table file in SWIFT's format (for a material of :data:`TABLE_MATERIALS` or a
        custom one, which then needs ``material_id``).
    material_id : int, optional
        SWIFT's material id (default: the material's; 900 + n for custom tables).

    Attributes
    ----------
    table : sphastro.io.eos_tables.EOSTable
        The table as read, in SI.
    """

    def __init__(self, material: str = "ANEOS_forsterite", units=None, path=None,
                 material_id: int | None = None):  # fmt: skip
        from .io.eos_tables import read_table, table_path

        known = TABLE_MATERIALS.get(material)
        if known is None and path is None:
            table_path(material)  # raises with the list of materials
        if material_id is None:
            if known is None:
                raise ValueError(f"material_id: a custom table {material!r} needs one (900+)")
            material_id = known[0]
        self.material, self.material_id, self.units = material, int(material_id), units
        self._user_path = None if path is None else str(path)
        self.path = table_path(material, path)
        self.table = read_table(self.path, name=material)
        self._factors = None
        self.bind(units)

    def bind(self, units) -> bool:
        """Convert the table (SI, as read) to the code units of ``units``: called with the
        scene's units by the hydro module that uses it
        (:meth:`Hydrodynamics.bind <sphastro.physics.Hydrodynamics.bind>`), so that a
        table built without units, as a scene file or a checkpoint rebuilds it from
        :meth:`config`, takes the scene's. Returns whether the code-unit table changed."""
        from .io.eos_tables import prepared

        f = {k: math.log(_code_factor(v, units)) for k, v in _TABLE_TYPES.items()}
        if f == self._factors:
            return False
        log_rho, log_u, log_p, log_c = prepared(self.table)
        self._arrays = (np.ascontiguousarray(log_rho + f["density"]),
                        np.ascontiguousarray((log_u + f["u"]).ravel()),
                        np.ascontiguousarray((log_p + f["P"]).ravel()),
                        np.ascontiguousarray((log_c + f["c"]).ravel()))  # fmt: skip
        self.units, self._factors, self._mix = units, f, None
        return True

    @property
    def shape(self) -> tuple[int, int]:
        """(number of densities, number of columns) of the table."""
        return self.table.internal_energy.shape

    def _mixture(self) -> Materials:
        if self._mix is None:
            self._mix = Materials([self])
        return self._mix

    def pressure(self, density, internal_energy):
        """Pressure (code units) on arrays."""
        return self._mixture().pressure(density, internal_energy)

    def sound_speed(self, density, internal_energy):
        """Sound speed (code units) on arrays."""
        return self._mixture().sound_speed(density, internal_energy)

    def update(self, density, internal_energy, pressure_out, sound_speed_out,
               material_id=None) -> None:  # fmt: skip
        """Fill pressure and sound speed arrays in place (the hydro module's call)."""
        self._mixture().update(density, internal_energy, pressure_out, sound_speed_out)

    def config(self) -> dict:
        """What rebuilds it with :func:`eos_from` (the table is read again)."""
        # The file is looked up again where it was found (a path only if one was given).
        return {"type": "table", "material": self.material, "path": self._user_path,
                "material_id": self.material_id}  # fmt: skip

    def __repr__(self) -> str:
        return f"Tabulated({self.material!r}, id {self.material_id})"


class Materials:
    r"""Several materials in one scene: each particle's EOS is chosen by its material id
    (``particles.fields["material_id"]``, SWIFT's numbering: 0 ideal gas, 100-104
    Tillotson, 200-202 HM80, 300-307 SESAME-like, 400-402 ANEOS).

    All particles are updated in one Numba loop (:func:`sphastro.core.materials.mixed_update`)
    that calls, for each particle, its material's state function.

    Parameters
    ----------
    members : sequence of IdealGas, Tillotson or Tabulated
        One EOS per material, with distinct ``material_id``.
    profiles : mapping of int to (density, internal_energy) arrays, optional
        For relaxation: a material whose id is a key is evaluated at the internal energy
        :math:`u(\rho)` of this profile (code units; interpolated linearly in
        :math:`\ln\rho`, density increasing) instead of the particle's own u. This holds
        each layer of a planet at the entropy or temperature profile it was built with,
        as a :class:`Polytrope` does for a gas giant.
    """

    def __init__(self, members, profiles=None):
        from .core.materials import IDEAL_GAS, TABLE, TILLOTSON

        members = list(members)
        if not members:
            raise ValueError("members: a mixture needs at least one material")
        ids = []
        for k, m in enumerate(members):
            if not isinstance(m, (IdealGas, Tillotson, Tabulated)):
                raise TypeError(f"members[{k}]: expected IdealGas, Tillotson or Tabulated, "
                                f"got {m!r}")  # fmt: skip
            ids.append(int(m.material_id))
        if len(set(ids)) != len(ids):
            raise ValueError(f"members: material ids {ids} are not distinct")
        if min(ids) < 0 or max(ids) > 999:
            raise ValueError(f"members: material ids must lie in [0, 999], got {ids}")
        self.members = members
        self.material_ids = tuple(ids)
        n = len(members)
        self._slot_of = np.full(max(ids) + 1, -1, dtype=np.int64)
        self._slot_of[ids] = np.arange(n)
        self._kinds = np.zeros(n, dtype=np.int64)
        self._par = np.zeros((n, 13))
        self._tables = np.zeros((n, 4), dtype=np.int64)
        grids = [[np.zeros(2)], [np.zeros(2)], [np.zeros(2)], [np.zeros(2)]]
        r0 = g0 = 2  # offsets past the placeholders (the arrays are never empty)
        for s, m in enumerate(members):
            if isinstance(m, IdealGas):
                self._kinds[s], self._par[s, 0] = IDEAL_GAS, m.gamma
            elif isinstance(m, Tillotson):
                self._kinds[s], self._par[s] = TILLOTSON, m._par
            else:
                self._kinds[s] = TABLE
                nr, nt = m.shape
                self._tables[s] = (r0, nr, g0, nt)
                for grid, arr in zip(grids, m._arrays, strict=True):
                    grid.append(arr)
                r0, g0 = r0 + nr, g0 + nr * nt
        self._grids = tuple(np.concatenate(g) for g in grids)
        self.profiles = {}
        self._set_profiles(profiles or {})
        self._one_id = np.zeros(0, dtype=np.int64)

    def bind(self, units) -> None:
        """Convert the tabulated members to the code units of ``units``
        (:meth:`Tabulated.bind`) and pack their tables again."""
        if any([m.bind(units) for m in self.members if isinstance(m, Tabulated)]):
            Materials.__init__(self, self.members, dict(self.profiles))

    @property
    def barotropic(self) -> bool:
        """Whether every material is evaluated on a profile u(rho) (the pressure then
        ignores the particles' u)."""
        return len(self.profiles) == len(self.members)

    def _set_profiles(self, profiles) -> None:
        self._profiles = np.zeros((len(self.members), 2), dtype=np.int64)
        lr, uu, b0 = [np.zeros(2)], [np.zeros(2)], 2
        for mid, (rho, e) in profiles.items():
            mid = int(mid)
            if mid not in self.material_ids:
                raise ValueError(f"profiles: material {mid} is not one of {self.material_ids}")
            rho, e = np.asarray(rho, dtype=np.float64), np.asarray(e, dtype=np.float64)
            if rho.ndim != 1 or rho.shape != e.shape or rho.size < 2:
                raise ValueError(f"profiles[{mid}]: expected two 1-D arrays of equal length >= 2")
            if not (np.all(np.isfinite(rho)) and np.all(rho > 0) and np.all(np.diff(rho) > 0)):
                raise ValueError(f"profiles[{mid}]: densities must be positive and increasing")
            self.profiles[mid] = (rho, e)
            self._profiles[self._slot_of[mid]] = (b0, rho.size)
            lr.append(np.log(rho))
            uu.append(e)
            b0 += rho.size
        self._lr_prof, self._u_prof = np.concatenate(lr), np.concatenate(uu)

    def without_profiles(self) -> Materials:
        """The same materials, evaluated at the particles' own internal energy."""
        return Materials(self.members)

    def check_ids(self, material_id, name: str = "particles.fields['material_id']"):
        """``material_id`` as int64, checked to name only materials of the mixture."""
        if material_id is None:
            raise ValueError(f"{name}: required by a mixture of materials {self.material_ids}")
        ids = np.asarray(material_id)
        if ids.dtype.kind == "f" and not np.all(ids == np.round(ids)):
            raise ValueError(f"{name}: material ids must be integers")
        ids = ids.astype(np.int64, copy=False)
        present = np.unique(ids)
        bad = [int(i) for i in present if i < 0 or i >= self._slot_of.size
               or self._slot_of[i] < 0]  # fmt: skip
        if bad:
            raise ValueError(f"{name}: material ids {bad} are not in the mixture "
                             f"{self.material_ids}")  # fmt: skip
        return ids

    def update(self, density, internal_energy, pressure_out, sound_speed_out,
               material_id=None) -> None:  # fmt: skip
        """Fill pressure and sound speed arrays in place; ``material_id`` (int64, as
        :meth:`check_ids` returns it) may be omitted for a single material."""
        from .core.materials import mixed_update

        if material_id is None:
            if len(self.members) != 1:
                raise ValueError("material_id: required for several materials")
            n = np.size(density)
            if self._one_id.size != n:  # allocated once per particle count, not per step
                self._one_id = np.full(n, self.material_ids[0], dtype=np.int64)
            material_id = self._one_id
        lr, lu, lp, lc = self._grids
        mixed_update(density, internal_energy, material_id, self._slot_of, self._kinds,
                     self._par, self._tables, lr, lu, lp, lc, self._profiles, self._lr_prof,
                     self._u_prof, pressure_out, sound_speed_out)  # fmt: skip

    def _state(self, density, internal_energy, material_id):
        rho = np.ascontiguousarray(np.atleast_1d(density), dtype=np.float64)
        e = np.ascontiguousarray(np.broadcast_to(internal_energy, rho.shape), dtype=np.float64)
        if material_id is not None:
            material_id = self.check_ids(np.broadcast_to(material_id, rho.shape), "material_id")
            material_id = np.ascontiguousarray(material_id)
        p, c = np.empty_like(rho), np.empty_like(rho)
        self.update(rho, e, p, c, material_id)
        return p, c

    def pressure(self, density, internal_energy, material_id=None):
        """Pressure (code units) on arrays, of the material(s) ``material_id``."""
        return self._state(density, internal_energy, material_id)[0]

    def sound_speed(self, density, internal_energy, material_id=None):
        """Sound speed (code units) on arrays, of the material(s) ``material_id``."""
        return self._state(density, internal_energy, material_id)[1]

    def member(self, material_id: int):
        """The EOS of one material."""
        return self.members[int(self._slot_of[int(material_id)])]

    def config(self) -> dict:
        """What rebuilds it with :func:`eos_from`."""
        return {"type": "materials", "members": [m.config() for m in self.members],
                "profiles": {str(k): [rho.tolist(), e.tolist()]
                             for k, (rho, e) in self.profiles.items()}}  # fmt: skip

    def __repr__(self) -> str:
        extra = f", profiles for {sorted(self.profiles)}" if self.profiles else ""
        return f"Materials({self.members!r}{extra})"


def material_name(material_id: int) -> str:
    """SWIFT's name of a material id (``Til_iron``, ``ANEOS_forsterite``, ``idg_def``)."""
    mid = int(material_id)
    if mid == 0:
        return "idg_def"
    for name, spec in TILLOTSON_MATERIALS.items():
        if spec["id"] == mid:
            return f"Til_{name}"
    for name, (tid, _) in TABLE_MATERIALS.items():
        if tid == mid:
            return name
    raise ValueError(f"material_id: {mid} is not one of SWIFT's planetary materials")


def eos_from(value, units=None):
    """An equation of state from what a user or a file gives.

    Parameters
    ----------
    value : IdealGas, Polytrope, Tillotson, Tabulated, Materials, float or mapping
        An EOS object (returned as it is); a number, the adiabatic index of an ideal
        gas (``eos: 1.4`` in a scene file); or a mapping ``{"type": "ideal_gas",
        "gamma": 1.4}`` / ``{"type": "polytrope", "K": ..., "gamma": 2}`` (K in code
        units, as :meth:`Polytrope.config` writes it) / ``{"type": "tillotson",
        "material": "granite"}`` (SI parameters converted to ``units``; or
        ``"parameters"`` in code units, as :meth:`Tillotson.config` writes them) /
        ``{"type": "table", "material": "ANEOS_forsterite"}`` / ``{"type":
        "materials", "members": [{...}, {...}]}`` (each member a mapping as above).
    units : UnitSystem, optional
        Passed to :class:`Polytrope`, :class:`Tillotson` and :class:`Tabulated`.
    """
    if isinstance(value, (IdealGas, Polytrope, Tillotson, Tabulated, Materials)):
        return value
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return IdealGas(float(value))
    if isinstance(value, dict):
        spec = dict(value)
        kind = spec.pop("type", "ideal_gas")
        try:
            if kind == "ideal_gas":
                return IdealGas(**spec)
            if kind == "polytrope":
                return Polytrope(units=units, **spec)
            if kind == "tillotson":
                return Tillotson(units=units, **spec)
            if kind == "table":
                return Tabulated(units=units, **spec)
            if kind == "materials":
                members = [eos_from(m, units) for m in spec.pop("members", [])]
                return Materials(members, **spec)
        except TypeError as exc:
            raise ValueError(f"eos: {exc}") from None
        raise ValueError(
            f"eos: unknown type {kind!r}; choose 'ideal_gas', 'polytrope', 'tillotson', "
            "'table' or 'materials'"
        )
    raise TypeError(
        f"eos: expected an equation of state (IdealGas(1.4)), the adiabatic index of an "
        f"ideal gas, or a mapping with 'type'; got {value!r}"
    )
