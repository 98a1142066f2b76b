"""Scene builders: initial conditions plus the physics modules they call for."""

from .collision import collision, escape_velocity
from .diffusion import DecayFit, measure_decay, mode_amplitude, shear_wave, temperature_wave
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
    "collision",
    "escape_velocity",
    "shear_wave",
    "temperature_wave",
    "mode_amplitude",
    "measure_decay",
    "DecayFit",
]
