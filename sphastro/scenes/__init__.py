"""Scene builders: initial conditions plus the physics modules they call for."""

from .orbits import figure_eight, kepler
from .sod import exact_solution, l1_errors, results_table, shock_tube

__all__ = ["shock_tube", "exact_solution", "results_table", "l1_errors", "kepler", "figure_eight"]
