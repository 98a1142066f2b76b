"""Shared test helpers: particle distributions with analytic properties."""

import numpy as np


def _mass_quantiles(n):
    """Stratified enclosed-mass fractions (k + 1/2)/n: the radial profile is sampled
    without Poisson noise (random radii scatter W by 0.4% at N = 1e4, stratified ones by
    0.01%), so a 1% test measures the gravity, not the luck of the draw."""
    return (np.arange(n) + 0.5) / n


def plummer_sphere(n, seed=0, a=1.0):
    """A Plummer sphere of scale radius a: M(<r)/M = r^3 / (r^2 + a^2)^(3/2)."""
    rng = np.random.default_rng(seed)
    r = a / np.sqrt(_mass_quantiles(n) ** (-2 / 3) - 1)
    return r[:, None] * _directions(rng, n)


def uniform_sphere(n, seed=0, radius=1.0):
    rng = np.random.default_rng(seed)
    r = radius * _mass_quantiles(n) ** (1 / 3)
    return r[:, None] * _directions(rng, n)


def _directions(rng, n):
    c = rng.uniform(-1, 1, n)
    phi = rng.uniform(0, 2 * np.pi, n)
    s = np.sqrt(1 - c * c)
    return np.stack([s * np.cos(phi), s * np.sin(phi), c], axis=1)
