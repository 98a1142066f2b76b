"""Plots: shock-tube profiles against the exact solution."""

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
