"""Equations of state (code units, numpy arrays in and out)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["IdealGas"]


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
        if not isinstance(gamma, (int, float)) or not math.isfinite(gamma) or gamma <= 1.0:
            raise ValueError(
                f"gamma: the adiabatic index must be a finite number > 1, got {gamma!r}"
            )
        self.gamma = float(gamma)

    def pressure(self, density, internal_energy):
        """Pressure :math:`P = (\\gamma - 1)\\rho u`."""
        return (self.gamma - 1.0) * np.asarray(density) * np.asarray(internal_energy)

    def sound_speed(self, density, internal_energy):
        """Adiabatic sound speed :math:`c_s = \\sqrt{\\gamma(\\gamma - 1) u}` (u < 0 read as 0)."""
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

    def __repr__(self) -> str:
        return f"IdealGas(gamma={self.gamma:g})"
