"""Fig. 4a–d: dispersal of rigid filaments at gamma = 0.7, 0.96, 1.4 and the Eq. 5 fit.

Quick mode uses 10000 filaments per gamma (the paper: 1e6), which shows the shapes but leaves
the far tails noisy; the full mode runs 1e6 per gamma (~6 min each on 2 idle cores, see
``docs/accuracy.md``, section "dispersal").
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from chaosfil.dispersal import angular_mass, coarsen, dispersal, fit_levy_walk, isotropy
from chaosfil.plots import figure, save
from chaosfil.reproduce.report import Row, Section

GAMMAS = (0.7, 0.96, 1.4)
TIMES = (250.0, 500.0)
#: Sectors for the angular-mass test: bins beyond R_MIN (W), +- 11.25 degrees.
R_MIN = 10.0


def _extent(ds, q: float = 0.995) -> float:
    """Half-width (W) of the square holding a fraction ``q`` of the last snapshot."""
    c = ds["counts"].isel(time=-1).values
    r = np.maximum(np.abs(ds["x"].values)[:, None], np.abs(ds["y"].values)[None, :])
    order = np.argsort(r.ravel())
    cum = np.cumsum(c.ravel()[order])
    return float(r.ravel()[order][np.searchsorted(cum, q * cum[-1])]) + 1.0


def _panels(results: dict, out: Path, factor: int) -> str:
    fig, axes = figure(ncols=len(GAMMAS))
    for ax, (g, ds) in zip(axes[0], results.items(), strict=True):
        ds = coarsen(ds, factor)
        d = ds["density"].isel(time=-1).values.T
        lim = _extent(ds)
        e = ds["x_edges"].values
        with np.errstate(divide="ignore"):
            im = ax.pcolormesh(e, e, np.log10(np.where(d > 0, d, np.nan)), cmap="viridis",
                               shading="flat")
        ax.set(xlim=(-lim, lim), ylim=(-lim, lim), aspect="equal", xlabel="$x/W$",
               ylabel="$y/W$", title=f"$\\gamma$ = {g}, t = {TIMES[-1]:g} ({factor} W bins)")
        fig.colorbar(im, ax=ax, label="log$_{10}$ P (1/W$^2$)", shrink=0.8)
    return save(fig, out / "fig4abc_dispersal.png")


def _profile_plot(fit, out: Path) -> str:
    fig, axes = figure()
    ax = axes[0, 0]
    d = fit["d1"].values
    for t, colour in zip(fit.time.values, ("tab:blue", "tab:red"), strict=True):
        p = fit["density"].sel(time=t).values
        m = fit["model"].sel(time=t).values
        ax.semilogy(np.r_[-d[::-1], d], np.r_[p[::-1], p], ".", color=colour, ms=3,
                    label=f"t = {t:g}")
        ok = m > 0
        ax.semilogy(np.r_[-d[ok][::-1], d[ok]], np.r_[m[ok][::-1], m[ok]], "-", color=colour,
                    lw=1, label=f"Eq. 5, $\\beta$={float(fit.beta.sel(time=t)):.2f}")
    far = d[(fit["density"] > 0).any("time").values].max() * 1.1
    ax.set(xlim=(-far, far), xlabel="$d_1/W$", ylabel="P on the diagonal (1/W$^2$)",
           title="$\\gamma$ = 0.7 along $\\hat d_1$")
    ax.legend(fontsize=7)
    return save(fig, out / "fig4d_diagonal.png")


def make(out: Path, quick: bool) -> Section:
    """Dispersal histograms for the three gammas, the Eq. 5 fit and the shape numbers."""
    n = 10_000 if quick else 10**6
    results = {g: dispersal(g, n=n, times=TIMES, progress=not quick) for g in GAMMAS}
    figs = [_panels(results, out, 4 if quick else 1)]
    fit = fit_levy_walk(results[0.7])
    figs.append(_profile_plot(fit, out))
    rows = []
    for g, paper in ((0.7, "4 branches along the diagonals"),
                     (0.96, "8 branches (diagonals and axes)"), (1.4, "isotropic")):
        am = angular_mass(results[g], r_min=R_MIN).isel(time=-1)
        rows.append(Row(f"angular mass beyond {R_MIN:g} W, gamma={g} (isotropic = 1)", paper,
                        f"diagonals {float(am.diagonal):.2f}, axes {float(am.axes):.2f}, "
                        f"between {float(am.between):.2f}",
                        f"{int(am.n_far)} of {n} filaments beyond {R_MIN:g} W"))
    iso = isotropy(results[1.4])
    last = iso.isel(time=-1)
    rows.append(Row("gamma=1.4 isotropy: z of <x2>-<y2>, z of <xy>", "isotropic Gaussian",
                    f"{float(last.z_aniso):.1f}, {float(last.z_xy):.1f}", "|z| < 3 expected"))
    rows.append(Row("gamma=1.4 kurtosis <r^4>/<r^2>^2", "Gaussian: 2",
                    f"{float(last.kurtosis):.2f}", ""))
    rows.append(Row("gamma=1.4 <r^2>(500)/<r^2>(250)", "variance ∝ t: 2",
                    f"{float(last.var_ratio):.2f} ± {float(last.var_ratio_se):.2f}",
                    "error treats the two times as independent (an overestimate)"))
    b = fit.beta.values
    rows.append(Row("gamma=0.7 Eq. 5 fit: beta (t=250, 500)", "Lévy walk, 0 < beta < 2",
                    f"{b[0]:.2f}, {b[1]:.2f}", "Poisson MLE on diagonal counts"))
    s = fit.sigma.values
    rows.append(Row("gamma=0.7 sigma(500)/sigma(250)", "sigma ∝ t^(1/beta)",
                    f"{s[1] / s[0]:.2f} (2^(1/beta) = {2 ** (1 / b.mean()):.2f})", ""))
    rows.append(Row("gamma=0.7 front speed c (W per L/U0)", "average filament speed",
                    ", ".join(f"{v:.3f}" for v in fit.c.values),
                    f"deviance/dof {', '.join(f'{v:.1f}' for v in fit.deviance_per_dof.values)}"))
    cost = sum(ds.attrs["wall_seconds"] for ds in results.values())
    text = (f"PDF P(x, y, t) of {n} rigid filaments per gamma started in the unit cell at "
            f"the origin (paper: 1e6), log colour scale, axes in W; closed-form field, tol "
            f"{results[0.7].attrs['tol']:g} (converged: docs/accuracy.md). Integration "
            f"{cost:.0f} s in total.")
    return Section("Fig. 4: dispersal patterns and the Lévy-walk fit (Eq. 5)", figs, rows, text)
