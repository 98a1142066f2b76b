"""Equations of state (code units, numpy arrays in and out)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["IdealGas", "Polytrope", "eos_from"]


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


def eos_from(value, units=None):
    """An equation of state from what a user or a file gives.

    Parameters
    ----------
    value : IdealGas, Polytrope, float or mapping
        An EOS object (returned as it is); a number, the adiabatic index of an ideal
        gas (``eos: 1.4`` in a scene file); or a mapping ``{"type": "ideal_gas",
        "gamma": 1.4}`` / ``{"type": "polytrope", "K": ..., "gamma": 2}`` (K in code
        units, as :meth:`Polytrope.config` writes it).
    units : UnitSystem, optional
        Passed to :class:`Polytrope`.
    """
    if isinstance(value, (IdealGas, Polytrope)):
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
        except TypeError as exc:
            raise ValueError(f"eos: {exc}") from None
        raise ValueError(f"eos: unknown type {kind!r}; choose 'ideal_gas' or 'polytrope'")
    raise TypeError(
        f"eos: expected an equation of state (IdealGas(1.4)), the adiabatic index of an "
        f"ideal gas, or a mapping with 'type'; got {value!r}"
    )
