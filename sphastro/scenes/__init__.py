"""Scene builders: initial conditions plus the physics modules they call for."""

from .collision import collision, escape_velocity, planet_separation
from .diffusion import DecayFit, measure_decay, mode_amplitude, shear_wave, temperature_wave
from .impact import DISK_COLUMNS, moon_forming_impact
from .kelvin_helmholtz import kelvin_helmholtz, kh_amplitude
from .layered import LayeredPlanet, layered_planet, planet_from_woma
from .orbits import figure_eight, kepler
from .planets import Planet, planet
from .sod import exact_solution, l1_errors, results_table, shock_tube, shock_tube_3d

__all__ = [
    "shock_tube",
    "shock_tube_3d",
    "exact_solution",
    "results_table",
    "l1_errors",
    "kepler",
    "figure_eight",
    "planet",
    "Planet",
    "LayeredPlanet",
    "planet_from_woma",
    "layered_planet",
    "collision",
    "moon_forming_impact",
    "escape_velocity",
    "shear_wave",
    "kelvin_helmholtz",
    "kh_amplitude",
    "temperature_wave",
    "mode_amplitude",
    "measure_decay",
    "DecayFit",
]

#: Diagnostics columns a scene builder attaches (:attr:`sphastro.Scene.diagnostics`), by
#: name, so that a checkpoint (which stores names, not functions) can re-attach them.
DIAGNOSTIC_COLUMNS = {"separation": planet_separation, **DISK_COLUMNS}


def scene_diagnostics(scene, names) -> dict:
    """The diagnostics functions registered under ``names``."""
    unknown = [n for n in names if n not in DIAGNOSTIC_COLUMNS]
    if unknown:
        raise ValueError(f"unknown scene diagnostics {unknown}")
    return {n: DIAGNOSTIC_COLUMNS[n] for n in names}
