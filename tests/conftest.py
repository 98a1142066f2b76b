"""Fixtures shared by the test files."""

import pytest


@pytest.fixture(scope="session")
def tiny_planet():
    """A coarse relaxed Jupiter (600 particles, density error ~6%), built once per test
    session: enough for orbits, conservation and robustness checks, which do not depend
    on the profile's resolution. Tests that change its particles copy them first
    (:meth:`Planet.scene` and :func:`sphastro.scenes.collision` do)."""
    from sphastro.scenes import planet

    return planet(n_particles=600, tolerance=0.08, progress=False)
