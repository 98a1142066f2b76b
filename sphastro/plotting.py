"""Plots: shock-tube profiles, planet profiles, collision maps and energy budgets."""

from __future__ import annotations

import numpy as np


def shock_tube_figure(table, *, x_range=(-0.5, 0.5)):
    """Four panels (density, velocity, pressure, internal energy): SPH particles over the
    exact Riemann solution. ``table`` is :func:`sphastro.scenes.results_table` output."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from .reference.riemann import solve

    meta = table.meta
    run = meta.get("run", {})
    params = run.get("scene_parameters", {})
    gamma = float(meta["gamma"])
    x = np.asarray(table["x"])
    sel = (x >= x_range[0]) & (x <= x_range[1])
    xf = np.linspace(*x_range, 2000)
    ref = solve(tuple(params["left"]), tuple(params["right"]), gamma)
    rho_e, v_e, p_e = ref.sample(xf, float(meta["time"]), params.get("diaphragm", 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        u_e = np.where(rho_e > 0, p_e / ((gamma - 1.0) * rho_e), np.nan)
    fig, axes = plt.subplots(2, 2, figsize=(9, 6.5), sharex=True, layout="constrained")
    panels = [
        ("density", rho_e, r"density $\rho$"),
        ("velocity", v_e, r"velocity $v$"),
        ("pressure", p_e, r"pressure $P$"),
        ("internal_energy", u_e, r"internal energy $u$"),
    ]
    for ax, (col, exact, label) in zip(axes.flat, panels, strict=True):
        ax.plot(xf, exact, "k-", lw=1.2, label="exact")
        ax.plot(x[sel], np.asarray(table[col])[sel], ".", ms=2.5, color="C0", label="SPH")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("x")
    axes[0, 0].legend(loc="best", fontsize=8)
    fig.suptitle(
        f"t = {float(meta['time']):.3g}, N = {meta['N']}, kernel {meta['kernel']}: "
        f"L1 = {meta['L1_density']:.2e} / {meta['L1_velocity']:.2e} / {meta['L1_pressure']:.2e}"
        " (density / velocity / pressure)",
        fontsize=9,
    )
    return fig


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def planet_profile_figure(planet):
    """SPH density of a relaxed planet's particles against the Lane-Emden profile (top),
    relative error (middle) and the relaxation history (bottom)."""
    import astropy.units as u

    from .scenes.planets import PROFILE_RADIUS

    plt = _pyplot()
    p = planet.particles
    m = p.masses
    x = p.positions - (m[:, None] * p.positions).sum(0) / m.sum()
    r = np.sqrt(np.sum(x**2, axis=1))
    prof = planet.profile
    rho_unit = planet.units.unit_of("density")
    to_cgs = float((1.0 * rho_unit).to_value(u.g / u.cm**3))
    rr = np.linspace(0, 1, 400)
    fig, axes = plt.subplots(
        3, 1, figsize=(6.5, 8.5), layout="constrained", gridspec_kw={"height_ratios": [3, 1.5, 2]}
    )
    ax = axes[0]
    ax.plot(r, p.fields["density"] * to_cgs, ".", ms=1.5, alpha=0.5, label="SPH particles")
    ax.plot(
        rr,
        prof.density(rr) * to_cgs,
        "k-",
        lw=1.2,
        label=f"Lane-Emden n = {planet.polytropic_index:g}",
    )
    ax.set_ylabel(r"density [g cm$^{-3}$]")
    ax.legend(fontsize=8)
    ax.set_title(
        f"{p.n} particles, M = {planet.mass.to(u.M_jup):.3g}, R = {planet.radius.to(u.R_jup):.3g}:"
        f" RMS error (r < {PROFILE_RADIUS} R) {planet.density_error():.2%}",
        fontsize=9,
    )
    ax = axes[1]
    inner = r < 1.0
    ax.plot(
        r[inner], p.fields["density"][inner] / prof.density(r[inner]) - 1, ".", ms=1.5, alpha=0.5
    )
    ax.axvline(PROFILE_RADIUS, color="0.5", ls=":")
    ax.axhline(0, color="k", lw=0.8)
    ax.set_ylim(-0.1, 0.1)
    ax.set_xlabel(r"$r / R$")
    ax.set_ylabel(r"$\rho_\mathrm{SPH}/\rho_\mathrm{LE} - 1$")
    for a in axes[:2]:
        a.set_xlim(0, 1.05)
        a.grid(alpha=0.3)
    ax = axes[2]
    t = planet.relaxation
    if t is not None:
        ax.semilogy(t["time_dynamical"], t["density_error"], "o-", ms=3, label="RMS density error")
        ax.semilogy(
            t["time_dynamical"],
            np.maximum(t["kinetic_to_potential"], 1e-16),
            "s-",
            ms=3,
            label=r"$E_\mathrm{kin}/|E_\mathrm{pot}|$",
        )
        ax.set_xlabel(r"relaxation time [$t_\mathrm{dyn} = \sqrt{R^3/GM}$]")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    return fig


def collision_maps_figure(maps, extent, *, title: str = ""):
    """Projected density maps (log10 of g/cm^2) at several times, axes in R_jup."""
    import astropy.units as u
    from matplotlib.colors import LogNorm

    plt = _pyplot()
    ncol = 3
    nrow = int(np.ceil(len(maps) / ncol))
    fig, axes = plt.subplots(
        nrow, ncol, figsize=(3.3 * ncol, 3.2 * nrow + 0.4), layout="constrained", squeeze=False
    )
    ext = float(extent.to_value(u.R_jup))
    images = [img.to_value(u.g / u.cm**2) for _, img in maps]
    top = max(float(np.max(img)) for img in images)
    norm = LogNorm(vmin=top * 1e-4, vmax=top)
    for ax, (t, _), img in zip(axes.flat, maps, images, strict=False):
        im = ax.imshow(
            np.maximum(img, top * 1e-5),
            origin="lower",
            extent=(-ext, ext, -ext, ext),
            norm=norm,
            cmap="inferno",
        )
        ax.text(
            0.04,
            0.92,
            f"t = {t.to_value(u.h):.1f} h",
            color="w",
            transform=ax.transAxes,
            fontsize=9,
        )
        ax.set_xlabel(r"x [R$_\mathrm{J}$]")
        ax.set_ylabel(r"y [R$_\mathrm{J}$]")
    for ax in list(axes.flat)[len(maps) :]:
        ax.axis("off")
    fig.colorbar(im, ax=axes, shrink=0.8, label=r"column density [g cm$^{-2}$]")
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def energy_figure(diagnostics):
    """Energy budget against time (top) and the relative change of the total (bottom)."""
    import astropy.units as u

    plt = _pyplot()
    t = diagnostics["time"].to_value(u.h)
    fig, axes = plt.subplots(
        2,
        1,
        figsize=(7, 6),
        sharex=True,
        layout="constrained",
        gridspec_kw={"height_ratios": [3, 1.4]},
    )
    for name, style in (
        ("kinetic", "C0-"),
        ("internal", "C3-"),
        ("potential", "C2-"),
        ("total", "k-"),
    ):
        axes[0].plot(t, diagnostics[f"{name}_energy"].to_value(u.J), style, label=name)
    axes[0].set_ylabel("energy [J]")
    axes[0].legend(fontsize=8, ncol=4)
    e = diagnostics["total_energy"].to_value(u.J)
    axes[1].plot(t, (e - e[0]) / abs(e[0]), "k-")
    axes[1].set_ylabel(r"$(E - E_0)/|E_0|$")
    axes[1].set_xlabel("time [h]")
    if "bound_mass" in diagnostics.colnames:
        ax2 = axes[1].twinx()
        ax2.plot(t, diagnostics["bound_mass"].to_value(u.M_jup), "C1--")
        ax2.set_ylabel(r"largest bound mass [M$_\mathrm{J}$]", color="C1")
    for ax in axes:
        ax.grid(alpha=0.3)
    return fig


def swift_comparison_figure(table, maps):
    """sphastro beside SWIFT on one exported scene (``benchmarks/swift_compare.py``): the
    planets' separation with rebound's orbit, the energy budget of both codes, and the
    column density of each at the last snapshot. ``table`` is its ``swift_compare.ecsv``,
    ``maps`` its ``swift_compare_maps.npz`` (``sphastro``, ``swift``, ``extent_rjup``,
    ``time_h``)."""
    import astropy.units as u
    from matplotlib.colors import LogNorm

    plt = _pyplot()
    fig = plt.figure(figsize=(12, 8), layout="constrained")
    grid = fig.add_gridspec(2, 6)
    t = table["time"].to_value(u.h)
    ax = fig.add_subplot(grid[0, 0:2])
    ax.plot(t, table["separation_rebound"].to_value(u.R_jup), "k-", lw=3, alpha=0.3,
            label="rebound (point masses)")  # fmt: skip
    ax.plot(t, table["separation_sphastro"].to_value(u.R_jup), "o-", label="sphastro")
    ax.plot(t, table["separation_swift"].to_value(u.R_jup), "x--", label="SWIFT")
    ax.set_xlabel("t [h]")
    ax.set_ylabel(r"separation of the centres [R$_\mathrm{J}$]")
    ax.legend(fontsize=8)
    ax = fig.add_subplot(grid[0, 2:4])
    for key, label in (("kinetic_energy", "kinetic"), ("internal_energy", "internal"),
                       ("potential_energy", "potential")):  # fmt: skip
        (line,) = ax.plot(t, table[f"{key}_sphastro"].to_value(u.J), "o-", ms=3,
                          label=f"{label} (sphastro)")  # fmt: skip
        ax.plot(t, table[f"{key}_swift"].to_value(u.J), "x--", color=line.get_color(),
                label=f"{label} (SWIFT)")  # fmt: skip
    ax.set_xlabel("t [h]")
    ax.set_ylabel("energy [J]")
    ax.legend(fontsize=7, ncol=2)
    ax = fig.add_subplot(grid[0, 4:6])
    for name, label, style in (("sphastro", "sphastro", "o-"), ("swift", "SWIFT", "x--")):
        e = table[f"total_energy_{name}"].to_value(u.J)
        ax.plot(t, (e - e[0]) / abs(e[0]), style, label=label)
    ax.set_xlabel("t [h]")
    ax.set_ylabel(r"$(E - E_0)/|E_0|$")
    ax.legend(fontsize=8)
    ext = float(maps["extent_rjup"])
    top = max(float(np.max(maps["sphastro"])), float(np.max(maps["swift"])))
    norm = LogNorm(vmin=top * 1e-4, vmax=top)
    for k, (name, label) in enumerate((("sphastro", "sphastro"), ("swift", "SWIFT"))):
        ax = fig.add_subplot(grid[1, 3 * k : 3 * k + 3])
        im = ax.imshow(np.maximum(maps[name], top * 1e-5), origin="lower", norm=norm,
                       extent=(-ext, ext, -ext, ext), cmap="inferno")  # fmt: skip
        ax.text(0.04, 0.92, f"{label}, t = {float(maps['time_h']):.2g} h", color="w",
                transform=ax.transAxes, fontsize=9)  # fmt: skip
        ax.set_xlabel(r"x [R$_\mathrm{J}$]")
        ax.set_ylabel(r"y [R$_\mathrm{J}$]")
    fig.colorbar(im, ax=fig.axes[3:], shrink=0.8, label=r"column density [g cm$^{-2}$]")
    return fig


def save_figure(fig, path) -> None:
    """Save a figure as PNG atomically and close it."""
    from .io.tables import atomic_path

    plt = _pyplot()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)


def layered_profile_figure(planet):
    """SPH density of a relaxed layered planet's particles, coloured by material, against
    WoMa's profile (top), and the relative error (bottom)."""
    import astropy.units as u

    from .eos import material_name
    from .scenes.planets import PROFILE_RADIUS, _radii

    plt = _pyplot()
    p = planet.particles
    r = _radii(p)
    to_cgs = float((1.0 * planet.units.unit_of("density")).to_value(u.g / u.cm**3))
    prof = planet.profile
    fig, axes = plt.subplots(2, 1, figsize=(6.5, 6.5), layout="constrained",
                             gridspec_kw={"height_ratios": [3, 1.5]})  # fmt: skip
    ref = prof.density(r, planet.units)
    for k, mid in enumerate(prof.layer_ids):
        sel = p.fields["material_id"] == mid
        axes[0].plot(r[sel], p.fields["density"][sel] * to_cgs, ".", ms=1.5, alpha=0.5,
                     color=f"C{k}", label=f"SPH {material_name(mid)}")  # fmt: skip
        axes[1].plot(r[sel], p.fields["density"][sel] / ref[sel] - 1, ".", ms=1.5,
                     alpha=0.5, color=f"C{k}")  # fmt: skip
    axes[0].plot(prof.r / prof.radius, prof.rho * 1e-3, "k-", lw=1.2, label="WoMa profile")
    axes[0].set_ylabel(r"density [g cm$^{-3}$]")
    axes[0].legend(fontsize=8)
    axes[0].set_title(f"{p.n} particles, M = {planet.mass:.3g}, R = {planet.radius:.3g}: RMS "
                      f"error {planet.density_error():.2%}", fontsize=9)  # fmt: skip
    for b in prof.layer_radii[:-1] / prof.radius:
        for ax in axes:
            ax.axvline(b, color="0.5", ls="--", lw=0.8)
    axes[1].axvline(PROFILE_RADIUS, color="0.5", ls=":")
    axes[1].set(xlabel="r / R", ylabel="SPH / WoMa - 1", ylim=(-0.3, 0.3))
    return fig
