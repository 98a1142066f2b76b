"""Equations of state (code units, numpy arrays in and out)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["IdealGas", "Polytrope", "Tillotson", "TILLOTSON_MATERIALS", "eos_from"]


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

    def update(self, density, internal_energy, pressure_out, sound_speed_out) -> None:
        """Fill pressure and sound speed arrays in place (no temporaries on the hot path)."""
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

    def update(self, density, internal_energy, pressure_out, sound_speed_out) -> None:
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

    def update(self, density, internal_energy, pressure_out, sound_speed_out) -> None:
        """Fill pressure and sound speed arrays in place (the hydro module's call)."""
        from .core.tillotson import tillotson_update

        tillotson_update(density, internal_energy, self._par, pressure_out, sound_speed_out)

    def config(self) -> dict:
        """What rebuilds it with :func:`eos_from` (parameters in code units)."""
        return {"type": "tillotson", "material": self.material, "parameters": self.parameters}

    def __repr__(self) -> str:
        return f"Tillotson({self.material!r}, id {self.material_id})"


def eos_from(value, units=None):
    """An equation of state from what a user or a file gives.

    Parameters
    ----------
    value : IdealGas, Polytrope, Tillotson, float or mapping
        An EOS object (returned as it is); a number, the adiabatic index of an ideal
        gas (``eos: 1.4`` in a scene file); or a mapping ``{"type": "ideal_gas",
        "gamma": 1.4}`` / ``{"type": "polytrope", "K": ..., "gamma": 2}`` (K in code
        units, as :meth:`Polytrope.config` writes it) / ``{"type": "tillotson",
        "material": "granite"}`` (SI parameters converted to ``units``; or
        ``"parameters"`` in code units, as :meth:`Tillotson.config` writes them).
    units : UnitSystem, optional
        Passed to :class:`Polytrope` and :class:`Tillotson`.
    """
    if isinstance(value, (IdealGas, Polytrope, Tillotson)):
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
        except TypeError as exc:
            raise ValueError(f"eos: {exc}") from None
        raise ValueError(
            f"eos: unknown type {kind!r}; choose 'ideal_gas', 'polytrope' or 'tillotson'"
        )
    raise TypeError(
        f"eos: expected an equation of state (IdealGas(1.4)), the adiabatic index of an "
        f"ideal gas, or a mapping with 'type'; got {value!r}"
    )
