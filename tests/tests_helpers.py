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


def full_and_resumed(make, tmp_path, *, every_steps, stop, t_end=None):
    """The simulation of ``make()`` run to ``t_end`` (default: its scene's) with a
    checkpoint every ``every_steps`` steps, and a second one stopped after ``stop`` steps
    and resumed from its last checkpoint to the end: ``(full, resumed, (steps, resorts))``,
    the last the resumed simulation's step and re-sort counts as the checkpoint held them."""
    from sphastro import Simulation
    from sphastro.outputs import Checkpoints

    def run(name, max_steps=None):
        sim = make()
        sim.run(t_end, outputs=[Checkpoints(tmp_path / name, every_steps=every_steps)],
                max_steps=max_steps)  # fmt: skip
        return sim

    full = run("full.hdf5")
    run("part.hdf5", stop)
    resumed = Simulation.resume(tmp_path / "part.hdf5")
    at = (resumed.steps, resumed.resorts)
    resumed._run["max_steps"] = None  # carry on to the end this time
    resumed.run()
    return full, resumed, at
