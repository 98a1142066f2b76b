"""The Numba core: plain functions on float64 arrays in code units. Never imports astropy."""
