"""The Moon-forming impact (issue 17): the disk diagnostics against a ring worked by hand,
and a tiny impact run by ``sphastro impact`` that conserves energy, momentum and angular
momentum and writes the disk's columns and material ids."""

import math

import astropy.units as u
import h5py
import numpy as np
import pytest
from astropy.table import QTable

from sphastro import Particles
from sphastro.diagnostics import BoundRemnant, disk_properties


def test_disk_of_a_ring_by_hand():
    """A remnant (point mass M = 1 at rest, G = 1, radius R = 1) and 100 ring particles
    of mass 1e-4 on circular orbits at r = 3, 30% of them iron: the whole ring is disk
    (periapsis 3 > R), L_D = M_D sqrt(G M r), and the satellite is 1.9 L_D / sqrt(G M
    a_R) - 1.1 M_D with a_R = 2.9 R."""
    n = 100
    phi = np.linspace(0, 2 * np.pi, n, endpoint=False)
    x = np.zeros((n + 1, 3))
    v = np.zeros((n + 1, 3))
    x[1:, 0], x[1:, 1] = 3 * np.cos(phi), 3 * np.sin(phi)
    vc = math.sqrt(1.0 / 3.0)
    v[1:, 0], v[1:, 1] = -vc * np.sin(phi), vc * np.cos(phi)
    m = np.full(n + 1, 1e-4)
    m[0] = 1.0
    ids = np.where(np.arange(n + 1) % 10 < 3, 401, 400)
    p = Particles(x, v, m, np.ones(n + 1), np.full(n + 1, 0.1), fields={"material_id": ids})
    members = np.ones(n + 1, dtype=bool)
    # The remnant's own mass is what binds the ring (the ring's share is left out here so
    # the numbers are exact: M_b = 1).
    remnant = BoundRemnant(1.0, members, np.zeros(3), np.zeros(3), 1)
    d = disk_properties(p, 1.0, remnant, 1.0)
    m_d = n * 1e-4
    l_d = m_d * math.sqrt(3.0)
    assert d["mass"] == pytest.approx(m_d, rel=1e-12)
    assert d["angular_momentum"] == pytest.approx(l_d, rel=1e-12)
    assert d["iron_fraction"] == pytest.approx(np.mean(ids[1:] == 401), rel=1e-12)
    expected = 1.9 * l_d / math.sqrt(2.9) - 1.1 * m_d
    assert d["satellite_mass"] == pytest.approx(expected, rel=1e-12)
    # Inside R there is no disk: the same ring on circular orbits at 0.9 R is not counted.
    x[1:, :2] *= 0.3
    v[1:, :2] *= math.sqrt(3.0 / 0.9)
    inside = Particles(x, v, m, np.ones(n + 1), np.full(n + 1, 0.1),
                       fields={"material_id": ids})  # fmt: skip
    assert disk_properties(inside, 1.0, remnant, 1.0)["mass"] == 0.0


@pytest.fixture(scope="module")
def tiny_impact(tmp_path_factory):
    pytest.importorskip("woma", reason="the impact's planets need WoMa")
    from sphastro.cli import main

    out = tmp_path_factory.mktemp("impact")
    code = main(["impact", "--n-particles", "900", "--eos", "Tillotson", "--t-end", "0.5 h",
                 "--snapshot-every", "0.25 h", "--output", str(out), "-q"])  # fmt: skip
    assert code == 0
    return out


def test_tiny_impact_conserves_energy_and_momentum(tiny_impact):
    """900 particles (Tillotson iron and granite), through contact (16 min) to 30 min.
    Measured: max |dE/E| 4.8e-4, angular momentum 4.9e-5 (relative); total momentum
    1.5e-5 of the momentum scale M v_esc (the tree's gravity is not pairwise symmetric,
    so momentum is conserved to its force error, not to round-off). Bounds: 2e-3, 5e-4
    and 1e-4 (the measured values plus margins of 4-10x)."""
    d = QTable.read(tiny_impact / "diagnostics.ecsv")
    assert d.meta["energy_relative_change"] < 2e-3
    assert d.meta["angular_momentum_relative_change"] < 5e-4
    with h5py.File(sorted(tiny_impact.glob("snapshot_*.hdf5"))[0]) as f:
        mass = f["PartType0/Masses"][:].sum() * f["Units"].attrs["Unit mass in cgs (U_M)"][0]
    total = mass * u.g
    scale = (total * 9.0 * u.km / u.s).to(d["momentum"].unit)  # v_esc is 9.2 km/s
    assert np.max(d["momentum"] / scale) < 1e-4
    for name in ("disk_mass", "disk_angular_momentum", "satellite_mass"):
        assert np.all(np.isfinite(d[name].value)) and np.all(d[name].value >= 0)
    assert d["disk_mass"].unit.physical_type == "mass"
    # Contact happened: one bound remnant holds nearly all the mass at the end.
    assert d["bound_mass"][-1] > 0.9 * total


def test_tiny_impact_with_the_evolved_density(tmp_path):
    """The same tiny impact with ``--density-estimate evolved`` (relaxations and impact):
    the evolved density stays stable through contact and conserves as well. Measured:
    max |dE/E| 5.9e-4, angular momentum 2.8e-5 (standard SPH: 4.8e-4, 4.9e-5). Bounds:
    2e-3 and 5e-4, as above (the measured values plus margins of 3.4x or more)."""
    pytest.importorskip("woma", reason="the impact's planets need WoMa")
    from sphastro.cli import main

    code = main(["impact", "--n-particles", "900", "--eos", "Tillotson", "--t-end", "0.5 h",
                 "--snapshot-every", "0.5 h", "--density-estimate", "evolved", "--no-plot",
                 "--output", str(tmp_path), "-q"])  # fmt: skip
    assert code == 0
    d = QTable.read(tmp_path / "diagnostics.ecsv")
    assert d.meta["energy_relative_change"] < 2e-3
    assert d.meta["angular_momentum_relative_change"] < 5e-4
    assert np.all(np.isfinite(d["disk_mass"].value)) and np.all(d["disk_mass"].value >= 0)


def test_tiny_impact_snapshots_carry_material_ids(tiny_impact):
    snaps = sorted(tiny_impact.glob("snapshot_*.hdf5"))
    assert snaps
    with h5py.File(snaps[-1]) as f:
        ids = f["PartType0/MaterialIDs"][:]
    assert set(np.unique(ids).tolist()) == {100, 101}
    assert (tiny_impact / "maps.png").is_file()


def test_impact_refuses_bad_options(tmp_path, capsys):
    from sphastro.cli import main

    with pytest.raises(SystemExit):
        main(["impact", "--n-particles", "100", "--output", str(tmp_path / "x")])
    assert "--n-particles" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["impact", "--eos", "SESAME", "--output", str(tmp_path / "x")])
    assert not (tmp_path / "x").exists()
    from sphastro.scenes import moon_forming_impact

    with pytest.raises(ValueError, match="eos: choose one of"):
        moon_forming_impact(1000, eos="gold")
    with pytest.raises(ValueError, match="iron_fraction"):
        moon_forming_impact(1000, iron_fraction=1.2)
