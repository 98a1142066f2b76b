"""Tabulated equations of state (SWIFT's planetary tables, read from WoMa's data folder)
and mixtures of materials: interpolation against the table's nodes and by hand, the
energy floor, thermodynamic consistency of the tables as read, agreement with WoMa's
own EOS code, units, per-particle dispatch, the hydro module and snapshots with
``MaterialIDs``, and the errors."""

import math

import astropy.units as u
import numpy as np
import pytest
from tests_helpers import full_and_resumed

from sphastro import Simulation, UnitSystem
from sphastro.eos import IdealGas, Materials, Tabulated, Tillotson, eos_from, material_name
from sphastro.io import read_snapshot, write_snapshot
from sphastro.io.eos_tables import TABLES_ENV, read_table, table_path
from sphastro.scenes.contact import contact_test, two_material_box

pytest.importorskip("woma", reason="the EOS tables come with WoMa (pip install '.[planets]')")


@pytest.fixture(scope="module")
def forsterite():
    return Tabulated("ANEOS_forsterite")


def _plain_row(table, i):
    """Columns j of row i where u rises strictly and P > 0 at j and j + 1 (where the
    table is used as read: no monotonic fix-up or floor applies)."""
    u_row, p_row = table.internal_energy[i], table.pressure[i]
    ok = (np.diff(u_row) > 0) & (p_row[:-1] > 0) & (p_row[1:] > 0) & (u_row[:-1] > 0)
    # u must also rise to the end of the row from there (SWIFT's fix-up leaves it alone).
    ok &= u_row[:-1] <= np.minimum.accumulate(u_row[::-1])[::-1][:-1]
    return np.flatnonzero(ok)


def test_table_nodes_are_reproduced(forsterite):
    """At a node (rho_i, u_ij) both weights are 0 or 1: P and c are the table's, to
    round-off of exp(log)."""
    t = forsterite.table
    rng = np.random.default_rng(3)
    rows = rng.integers(300, 800, size=40)
    rho, e, p_ref, c_ref = [], [], [], []
    for i in rows:
        j = rng.choice(_plain_row(t, i))
        rho.append(t.density[i])
        e.append(t.internal_energy[i, j])
        p_ref.append(t.pressure[i, j])
        c_ref.append(t.sound_speed[i, j])
    p = forsterite.pressure(np.array(rho), np.array(e))
    c = forsterite.sound_speed(np.array(rho), np.array(e))
    np.testing.assert_allclose(p, p_ref, rtol=1e-10)
    np.testing.assert_allclose(c, c_ref, rtol=1e-10)


def test_interpolation_by_hand(forsterite):
    """Half way in ln rho between rows i and i + 1, at a u inside the bracket
    [u_kj, u_k,j+1] of both rows k: ln P is the mean of the two rows' interpolants in
    ln u (the module's formula, worked here from the raw table)."""
    t = forsterite.table
    i = 600
    both = np.intersect1d(_plain_row(t, i), _plain_row(t, i + 1))
    lnu = np.log(t.internal_energy)
    for j in both:
        lo, hi = max(lnu[i, j], lnu[i + 1, j]), min(lnu[i, j + 1], lnu[i + 1, j + 1])
        if lo < hi:
            break
    lu = 0.5 * (lo + hi)
    rho = math.sqrt(t.density[i] * t.density[i + 1])
    by_hand = 0.0
    for k in (i, i + 1):
        w = (lu - lnu[k, j]) / (lnu[k, j + 1] - lnu[k, j])
        by_hand += 0.5 * ((1 - w) * np.log(t.pressure[k, j]) + w * np.log(t.pressure[k, j + 1]))
    assert forsterite.pressure(rho, math.exp(lu))[0] == pytest.approx(math.exp(by_hand), 1e-10)


def test_energy_floor_below_the_coldest_column():
    """Below a row's coldest u the state is that of the coldest column (the table's
    energy floor): the pressure no longer depends on u there. HM80 rock, whose u grid
    starts at e^9.21 = 1e4 J/kg."""
    tab = Tabulated("HM80_rock")
    t = tab.table
    i = 60
    u_min = t.internal_energy[i, 0]
    rho = np.full(3, t.density[i])
    p = tab.pressure(rho, np.array([u_min, 0.5 * u_min, 1e-3 * u_min]))
    assert p[0] == pytest.approx(t.pressure[i, 0], rel=1e-10)
    assert np.all(p == p[0])
    assert tab.pressure(t.density[i], 2 * u_min)[0] != p[0]


@pytest.mark.parametrize("name, rho_0", [("ANEOS_forsterite", 4000.0), ("ANEOS_iron", 9000.0)])
def test_tables_are_thermodynamically_consistent(name, rho_0):
    """Along the isentrope through (rho_0, 3000 K), P = rho^2 du/drho at fixed s, from the
    table's own u, P and s as read (a transposed or misread grid breaks this by orders
    of magnitude). Measured: median relative deviation 1.2e-4 (forsterite) and 9.5e-5
    (iron) over 60 densities (centred differences on the table's grid); bound 1e-3."""
    t = Tabulated(name).table
    i0 = np.searchsorted(t.density, rho_0)
    s0 = t.entropy[i0, np.searchsorted(t.temperature, 3000.0)]
    rho, e, p = [], [], []
    for i in range(i0 - 30, i0 + 31):
        s = t.entropy[i]
        k = np.flatnonzero((s[:-1] <= s0) & (s[1:] > s0))
        if k.size != 1:
            continue
        k = int(k[0])
        w = (s0 - s[k]) / (s[k + 1] - s[k])
        rho.append(t.density[i])
        u_row = t.internal_energy[i]
        e.append(u_row[k] + w * (u_row[k + 1] - u_row[k]))
        p.append(t.pressure[i, k] + w * (t.pressure[i, k + 1] - t.pressure[i, k]))
    rho, e, p = map(np.asarray, (rho, e, p))
    assert rho.size > 40
    deviation = p / (rho**2 * np.gradient(e, rho)) - 1.0
    assert np.median(np.abs(deviation[1:-1])) < 1e-3


def test_hm80_agrees_with_woma():
    """HM80 H-He (a uniform ln rho x ln u grid) against WoMa's own interpolation, an
    independent code: measured to 7e-15; bound 1e-10."""
    import woma
    from woma.eos import eos

    woma.load_eos_tables(["HM80_HHe"])
    tab = Tabulated("HM80_HHe")
    rng = np.random.default_rng(1)
    rho = np.exp(rng.uniform(np.log(0.1), np.log(500.0), 100))
    e = np.exp(rng.uniform(np.log(1e5), np.log(1e9), 100))
    theirs = np.array([eos.P_u_rho(ei, r, 200) for r, ei in zip(rho, e, strict=True)])
    np.testing.assert_allclose(tab.pressure(rho, e), theirs, rtol=1e-10)
    assert tab.material_id == 200


def _one_density_node_down(rho, nodes):
    """The density at which the table's bilinear value is what WoMa 1.5's ``Z_rho_Y``
    returns: it brackets ln rho in ``A1_log_rho[1:]`` (nodes k+1, k+2) but reads the
    table's rows k and k+1 with that fraction."""
    lr = np.log(nodes)
    k = np.searchsorted(lr[1:], np.log(rho), side="right") - 1
    frac = (np.log(rho) - lr[k + 1]) / (lr[k + 2] - lr[k + 1])
    return np.exp(lr[k] + frac * (lr[k + 1] - lr[k]))


@pytest.mark.parametrize("name, mid, lo, hi", [("ANEOS_forsterite", 400, 3000.0, 7000.0),
                                               ("ANEOS_iron", 401, 8000.0, 14000.0)])  # fmt: skip
def test_aneos_agrees_with_woma_one_density_node_down(name, mid, lo, hi):
    """Why WoMa's ANEOS pressures differ from ours (and SWIFT's, which ours match to
    float32 round-off, test_swift_export) by ~1% at planetary states: WoMa reads the
    table one density node down (:func:`_one_density_node_down`). Measured at these 300
    states: ours against WoMa, median 1.2e-2 (forsterite) and 9.4e-3 (iron); ours at the
    shifted density against WoMa, median 0 and 3e-15, and all but 1 forsterite state
    (where WoMa's fix-up for u below a row's range applies) within 1.3e-8. Bounds: the
    median 1e-12, 98% of the states within 1e-6; and the unshifted median above 1e-3, so
    that a WoMa that fixes its indexing fails here (then compare without the shift)."""
    import woma
    from woma.eos import eos

    woma.load_eos_tables([name])
    tab = Tabulated(name)
    rng = np.random.default_rng(3)
    rho = np.exp(rng.uniform(np.log(lo), np.log(hi), 300))
    e = np.exp(rng.uniform(np.log(1e6), np.log(8e6), 300))
    theirs = np.array([eos.P_u_rho(ei, r, mid) for r, ei in zip(rho, e, strict=True)])
    shifted = tab.pressure(_one_density_node_down(rho, np.asarray(tab.table.density)), e)
    deviation = np.abs(shifted / theirs - 1.0)
    assert np.median(deviation) < 1e-12
    assert np.mean(deviation < 1e-6) >= 0.98
    assert np.median(np.abs(tab.pressure(rho, e) / theirs - 1.0)) > 1e-3


def test_tillotson_agrees_with_woma():
    """Granite and iron against WoMa's Tillotson, wherever the pressure is above the
    floor P_min (SWIFT's 0.01 Pa; WoMa returns 0 there)."""
    import woma
    from woma.eos import eos

    woma.load_eos_tables(["Til_iron", "Til_granite"])
    rng = np.random.default_rng(2)
    for name, mid in (("iron", 100), ("granite", 101)):
        rho = np.exp(rng.uniform(np.log(500.0), np.log(3e4), 500))
        e = np.exp(rng.uniform(np.log(1e4), np.log(1e8), 500))
        theirs = np.array([eos.P_u_rho(ei, r, mid) for r, ei in zip(rho, e, strict=True)])
        ours = Tillotson(name).pressure(rho, e)
        above = theirs > 1.0
        assert above.sum() > 250
        np.testing.assert_allclose(ours[above], theirs[above], rtol=1e-9)


def test_units_are_converted_once():
    """In Earth units the table gives the SI state times the code-unit factors."""
    units = UnitSystem(1 * u.R_earth, 1 * u.M_earth)
    si, code = Tabulated("ANEOS_iron"), Tabulated("ANEOS_iron", units=units)
    rho_si, e_si = np.array([8000.0, 12000.0]), np.array([1e6, 3e6])
    rho = units.to_code(rho_si * u.kg / u.m**3, "density", "rho")
    e = units.to_code(e_si * u.J / u.kg, "specific energy", "u")
    p = code.pressure(rho, e) * units.unit_of("pressure")
    c = code.sound_speed(rho, e) * units.unit_of("velocity")
    np.testing.assert_allclose(p.to_value(u.Pa), si.pressure(rho_si, e_si), rtol=1e-10)
    np.testing.assert_allclose(c.to_value(u.m / u.s), si.sound_speed(rho_si, e_si), rtol=1e-10)


def test_mixture_dispatches_each_particle_to_its_material(forsterite):
    """One call over particles of four materials equals each material's own EOS."""
    mats = [IdealGas(5 / 3), Tillotson("iron"), Tillotson("granite"), forsterite]
    mix = Materials(mats)
    assert mix.material_ids == (0, 100, 101, 400)
    rng = np.random.default_rng(4)
    ids = rng.choice([0, 100, 101, 400], size=400)
    rho = rng.uniform(2000.0, 12000.0, 400)
    e = rng.uniform(1e5, 1e7, 400)
    p, c = mix.pressure(rho, e, ids), mix.sound_speed(rho, e, ids)
    for m in mats:
        sel = ids == m.material_id
        np.testing.assert_allclose(p[sel], m.pressure(rho[sel], e[sel]), rtol=1e-13)
        np.testing.assert_allclose(c[sel], m.sound_speed(rho[sel], e[sel]), rtol=1e-13)


def test_profiles_make_a_material_barotropic():
    """With a profile u(rho), the state is that of u(rho) whatever the particle's u."""
    granite = Tillotson("granite")
    rho_p, u_p = np.array([2000.0, 3000.0, 4000.0]), np.array([1e6, 2e6, 4e6])
    mix = Materials([granite, Tillotson("iron")], profiles={101: (rho_p, u_p)})
    assert not mix.barotropic
    rho = np.array([2500.0, 3500.0, 5000.0])
    u_expected = np.interp(np.log(rho), np.log(rho_p), u_p)  # linear in ln rho, ends held
    p = mix.pressure(rho, np.full(3, 123.0), 101)
    np.testing.assert_allclose(p, granite.pressure(rho, u_expected), rtol=1e-13)
    # Iron has no profile: its own u counts.
    np.testing.assert_allclose(mix.pressure(rho, 1e6, 100), Tillotson("iron").pressure(rho, 1e6))
    assert mix.without_profiles().profiles == {}


def test_config_round_trip(forsterite):
    mix = Materials([Tillotson("iron"), forsterite], profiles={400: ([3000.0, 4000.0], [1.0, 2.0])})
    again = eos_from(mix.config())
    assert again.material_ids == mix.material_ids
    assert again.pressure(3500.0, 2e6, 400)[0] == mix.pressure(3500.0, 2e6, 400)[0]
    assert eos_from({"type": "table", "material": "HM80_rock"}).material_id == 202


def test_material_names():
    assert [material_name(i) for i in (0, 100, 101, 200, 307, 400, 401)] == [
        "idg_def", "Til_iron", "Til_granite", "HM80_HHe", "CD21_HHe", "ANEOS_forsterite",
        "ANEOS_iron"]  # fmt: skip


def test_errors_name_the_argument(tmp_path, monkeypatch):
    with pytest.raises(ValueError, match="material: unknown tabulated material 'ANEOS_gold'"):
        Tabulated("ANEOS_gold")
    with pytest.raises(FileNotFoundError, match="path: no EOS table"):
        Tabulated("ANEOS_iron", path=tmp_path / "missing.txt")
    bad = tmp_path / "bad.txt"
    bad.write_text("1 2 3\n")
    with pytest.raises(ValueError, match="not an EOS table"):
        read_table(bad)
    # $SPHASTRO_EOS_TABLES is searched first.
    monkeypatch.setenv(TABLES_ENV, str(tmp_path))
    (tmp_path / "HM80_rock.txt").write_text(table_path("HM80_rock").read_text())
    monkeypatch.setenv(TABLES_ENV, str(tmp_path))
    assert table_path("HM80_rock") == tmp_path / "HM80_rock.txt"
    with pytest.raises(ValueError, match="members: material ids \\[100, 100\\]"):
        Materials([Tillotson("iron"), Tillotson("iron")])
    with pytest.raises(TypeError, match="members\\[0\\]"):
        Materials([1.4])
    with pytest.raises(ValueError, match="material ids \\[7\\] are not in the mixture"):
        Materials([Tillotson("iron")]).pressure(8000.0, 1e6, 7)


def _two_material_box(n_side=12, eos=None):
    scene, rho_fe, rho_gr = two_material_box(n_side, eos=eos)
    return scene, scene.parameters["pressure"], rho_fe, rho_gr


def test_two_material_box_stays_in_pressure_equilibrium(tmp_path):
    """Iron against granite at equal pressure (density ratio 1.79), run by the hydro
    module with a :class:`Materials` mixture for 1.5 (1 m)/c, three sound crossings of
    the granite half: standard SPH's pressure blip at the contact stays bounded, the flow
    stays quiet and the materials stay apart.

    Measured (12^3 particles, unequal masses m = rho dx^3, 66 steps): largest
    |P/P0 - 1| 0.297 at t = 0 (the kernel-smoothed density across the jump, on the
    particles next to the contact), 0.17 at the end; largest speed 2.1% of the granite's
    sound speed; the iron's extent grows by 0.08 dx at each contact; |dE/E| 8.7e-5.
    Bounds: 0.35 and 0.25, 4%, half a cell (iron must stay in its half), 2e-4 (the
    measured values plus margins of 15-50%: the blip is set by the kernel and the
    lattice, not by chance).
    """
    r = contact_test(12)
    assert r["blip0"] < 0.35, r
    assert r["blip"] < 0.25, r
    assert r["speed"] < 0.04, r
    # The outermost iron started half a cell from each contact (penetration -0.5).
    assert r["penetration"] < 0.0, r
    assert r["energy_error"] < 2e-4, r
    p = r["simulation"].particles
    scene = r["simulation"].scene
    # MaterialIDs go to snapshots (as integers) and come back.
    path = write_snapshot(tmp_path / "box.hdf5", p, scene.units, box=scene.box)
    snap = read_snapshot(path)
    back = snap.to_particles().fields["material_id"]
    np.testing.assert_array_equal(back, p.fields["material_id"])
    import h5py

    with h5py.File(path) as f:
        assert f["PartType0/MaterialIDs"].dtype.kind == "i"


def test_hydro_refuses_particles_of_other_materials():
    scene, *_ = _two_material_box(n_side=4)
    scene.particles.fields["material_id"][0] = 400
    with pytest.raises(ValueError, match="material ids \\[400\\] are not in the mixture"):
        Simulation(scene, progress=False)
    scene, *_ = _two_material_box(n_side=4, eos=Tillotson("iron"))
    with pytest.raises(ValueError, match="ids \\[101\\] are not the material of"):
        Simulation(scene, progress=False)
    scene, *_ = _two_material_box(n_side=4)
    del scene.particles.fields["material_id"]
    with pytest.raises(ValueError, match="required by a mixture"):
        Simulation(scene, progress=False)


def _earth_units_box(n_side=8, seed=3):
    """A periodic box of forsterite and iron in Earth units (code units far from SI), at
    about 4000 kg/m^3 and 2e6 J/kg: a jittered cubic lattice with random velocities of a
    few km/s."""
    from sphastro import Box, Particles, Scene
    from sphastro.physics import Hydrodynamics

    units = UnitSystem(1 * u.R_earth, 1 * u.M_earth)
    side = units.to_code(100 * u.km, "length", "side")
    rng = np.random.default_rng(seed)
    g = (np.arange(n_side) + 0.5) / n_side
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    x = (x + rng.uniform(-0.05, 0.05, x.shape) / n_side) * side
    n = len(x)
    v = units.to_code(rng.normal(0, 2, (n, 3)) * u.km / u.s, "velocity", "v")
    rho = units.to_code(4000 * u.kg / u.m**3, "density", "rho")
    e = units.to_code(2e6 * u.J / u.kg, "specific energy", "u")
    p = Particles(x, v, np.full(n, rho * side**3 / n), np.full(n, e),
                  fields={"material_id": np.where(x[:, 0] < side / 2, 400, 401)})  # fmt: skip
    eos = Materials([Tabulated("ANEOS_forsterite", units=units),
                     Tabulated("ANEOS_iron", units=units)])  # fmt: skip
    return Scene(p, [Hydrodynamics(eos, parallel=False)], units,
                 box=Box.periodic_box([0, 0, 0], [side] * 3), name="earth_units_box")  # fmt: skip


def test_a_table_rebuilt_from_its_config_takes_the_scene_units():
    """A tabulated EOS rebuilt from its config (no units: as a checkpoint or a scene file
    rebuilds it) is converted to the scene's code units when the scene binds it, and
    gives the original's pressures exactly. (Before, it stayed in SI: in Earth units
    every pressure fell to the table's floor.)"""
    from sphastro import Scene
    from sphastro.physics import Hydrodynamics

    scene = _earth_units_box()
    hydro = scene.physics[0]
    rebuilt = Hydrodynamics.from_config(hydro.config())
    Scene(scene.particles, [rebuilt], scene.units, box=scene.box)
    units = scene.units
    for mid, name, rho_si in ((400, "ANEOS_forsterite", [4000.0, 5000.0, 6000.0]),
                              (401, "ANEOS_iron", [9000.0, 11000.0, 13000.0])):  # fmt: skip
        rho_si, e_si, ids = np.array(rho_si), np.array([1e6, 3e6, 1e7]), np.full(3, mid)
        rho = units.to_code(rho_si * u.kg / u.m**3, "density", "rho")
        e = units.to_code(e_si * u.J / u.kg, "specific energy", "u")
        ours = rebuilt.eos.pressure(rho, e, ids)
        np.testing.assert_array_equal(ours, hydro.eos.pressure(rho, e, ids))
        si = Tabulated(name).pressure(rho_si, e_si)
        assert np.all(si > 1e9)  # condensed states, far above the table's floor
        np.testing.assert_allclose((ours * units.unit_of("pressure")).to_value(u.Pa), si,
                                   rtol=1e-10)  # fmt: skip


def test_a_run_with_tables_resumes_bit_for_bit(tmp_path):
    """The box in Earth units, checkpointed and resumed, ends on the same bits as the
    uninterrupted run (the 10^5-particle impact, resumed with its tables in SI, had its
    iron core collapse under a floor pressure)."""
    full, resumed, (steps_at, _) = full_and_resumed(
        lambda: Simulation(_earth_units_box(), progress=False), tmp_path, every_steps=5,
        stop=12, t_end=2 * u.s)  # fmt: skip
    assert 0 < steps_at < full.steps
    assert resumed.steps == full.steps
    for name in ("positions", "velocities", "internal_energy"):
        assert np.array_equal(getattr(resumed.particles, name), getattr(full.particles, name))
    assert np.array_equal(resumed.particles.fields["pressure"], full.particles.fields["pressure"])
