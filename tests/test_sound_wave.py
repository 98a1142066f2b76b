"""Standing sound waves: the SPH sound speed against c = sqrt(gamma P / rho)."""

import numpy as np
import pytest

from sphastro import ArtificialViscosity, Box, IdealGas, Particles, Scene, Simulation, UnitSystem
from sphastro.physics import Hydrodynamics

GAMMA = 5.0 / 3.0
AMPLITUDE = 1e-3  # linear: v/c = 1e-3
K = 2 * np.pi


def _standing_wave(x, box_size, t):
    """Start v_x = A sin(kx) in uniform gas with c = 1; return the sin(kx) projection of
    v_x at t, in units of A. Exact (linear theory): cos(c k t)."""
    v = np.zeros_like(x)
    v[:, 0] = AMPLITUDE * np.sin(K * x[:, 0])
    u0 = 1.0 / (GAMMA * (GAMMA - 1.0))
    p = Particles(x, v, masses=np.prod(box_size) / len(x), internal_energy=u0)
    # No dissipation floor: a sound wave needs none, and alpha_min would damp it.
    visc = ArtificialViscosity(alpha_min=0.0, conductivity=0.0)
    scene = Scene(p, [Hydrodynamics(IdealGas(GAMMA), viscosity=visc)], UnitSystem.dimensionless(),
                  box=Box.periodic_box(np.zeros(x.shape[1]), box_size))  # fmt: skip
    sim = Simulation(scene, progress=False).run(t)
    xs, vx = sim.particles.positions[:, 0], sim.particles.velocities[:, 0]
    return 2 * np.mean(vx * np.sin(K * xs)) / AMPLITUDE, sim


def test_1d_sound_speed_converges():
    """At a quarter period v must pass through zero. Measured: -3.4e-3 (N = 64) and
    -2e-4 (N = 256), i.e. a sound-speed error of 0.2% falling 16x for 4x the resolution;
    a sound speed off by 1% would leave 1.6e-2."""
    errs = []
    for n in (64, 256):
        x = ((np.arange(n) + 0.5) / n)[:, None]
        proj, sim = _standing_wave(x, np.ones(1), 0.25)
        errs.append(abs(proj))
        assert sim.conservation()["energy_relative_change"] < 1e-8
    assert errs[1] < 1e-3
    assert errs[1] < 0.2 * errs[0]


@pytest.mark.xfail(strict=True, reason="known: on a square lattice the 2D wave runs ~2.2% fast "
                   "at every resolution (phase at T/4: -0.039, -0.035, -0.034 for 32, 64, 128 "
                   "particles per wavelength; a cubic 3D lattice: 1.4%), unlike 1D; likely the "
                   "lattice response of the isotropic kernel to plane-wave (anisotropic) "
                   "compression, as in the 3D Sod lattice bias; not yet explained")  # fmt: skip
def test_2d_sound_speed_on_a_lattice():
    n = 32
    g = (np.arange(n) + 0.5) / n
    gy = (np.arange(n // 4) + 0.5) / n
    x = np.stack(np.meshgrid(g, gy, indexing="ij"), -1).reshape(-1, 2)
    proj, sim = _standing_wave(x, np.array([1.0, 0.25]), 0.25)
    # Planar symmetry holds to round-off even so.
    assert np.abs(sim.particles.velocities[:, 1]).max() < 1e-12
    assert abs(proj) < 1e-2
