"""Step-length fits as a function of the lower bound ``l_min``.

:func:`scan_l_min` runs :func:`~chaosfil.transport.fits.fit_step_lengths` at each of a list of
``l_min`` and collects the model ranking, the Akaike weights and the goodness of fit into one
``xarray.Dataset``, so that one can see over which range of ``l_min`` a model wins and whether
it fits (Hu et al., Fig. 2a; the choice of ``l_min`` in Clauset, Shalizi & Newman 2009, Sec. 3.3).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
import xarray as xr

from chaosfil._progress import progress_bar
from chaosfil._validate import choice, finite_array, positive_int
from chaosfil.results import result_attrs
from chaosfil.transport.fits import (
    GOF_LEVEL,
    MIN_STEPS,
    StepLengthFit,
    _check_gof,
    _expand,
    _gof_candidates,
    _refuse_above,
    default_models,
    fit_step_lengths,
)
from chaosfil.transport.models import FAMILIES, get_model

__all__ = ["scan_l_min", "PARAMS"]

#: Parameters reported by :func:`scan_l_min` (NaN where a candidate has no such parameter).
PARAMS = ("beta", "b", "q")


def scan_l_min(
    l: Any,
    l_mins: Any,
    l_max: float | None = None,
    models: Iterable[str] | None = None,
    *,
    gof: bool | str = False,
    n_boot: int = 1000,
    seed: int | None = 0,
    gof_stop: bool = False,
    progress: bool = False,
    above_l_max: str = "error",
    fits: Iterable[StepLengthFit] = (),
) -> xr.Dataset:
    """Fit the step lengths ``l`` above each lower bound in ``l_mins``.

    Parameters
    ----------
    l
        Step lengths (1-D, finite; length units), as for :func:`fit_step_lengths`.
    l_mins
        Lower bounds (length units, each ``> 0``; e.g. ``np.linspace(1.0, 1.6, 13) / gamma``
        for ``l_min`` from ``W`` to ``1.6 W``).
    l_max, models, gof, n_boot, seed, gof_stop, above_l_max
        As for :func:`fit_step_lengths`, the same at every ``l_min`` (so each candidate's
        bootstrap uses the same random stream at every ``l_min``).
    progress
        Show a progress bar over the ``l_min`` values.
    fits
        Fits of these step lengths already made (:func:`fit_step_lengths`), whose rows are
        taken instead of refitting: each one's ``l_min`` must be one of ``l_mins``, fitted on
        the same steps (those of ``l`` in ``[l_min, l_max]``, out of as many) with the same
        ``l_max`` and candidates and, with ``gof``, the same ``n_boot``, ``seed`` and
        ``gof_stop`` and p-values for every candidate this ``gof`` asks for (``gof=True`` or
        ``"all"`` covers ``"best"``); its row keeps only those p-values, so it equals the row
        a refit would give.

    Returns
    -------
    xarray.Dataset
        Dims ``l_min``, ``candidate`` (e.g. ``wrw_J3``), ``family``, ``param`` (``beta, b, q``):

        * ``best``, ``best_candidate`` (l_min): lowest-AICc family and candidate (``""`` where
          fewer than :data:`~chaosfil.transport.fits.MIN_STEPS` steps lie above ``l_min``);
        * ``best_fits`` (l_min, only with ``gof``): the best candidate's p-value ``>= 0.1``;
        * ``weight`` (l_min, candidate): Akaike weight (NaN for degenerate WRW tiers);
          ``family_weight`` (l_min, family); ``degenerate`` (l_min, candidate);
        * ``loglik``, ``aicc``, ``ks``, ``p_value``, ``n_boot_used`` (l_min, candidate)
          (``p_value`` NaN where not computed, see ``gof``);
        * ``estimate``, ``estimate_se`` (l_min, candidate, param): MLEs and standard errors;
        * ``n``, ``n_excluded`` (l_min): steps fitted and left out.

        ``attrs``: ``gof``, ``n_boot``, ``seed``, ``gof_level``, ``criterion``, ``l_max``
        (``inf`` when none was given; with truncated models and no ``l_max`` each ``l_min``
        uses the sample maximum, counted in ``k``).

    Raises
    ------
    ValueError
        As :func:`fit_step_lengths`; ``l_mins`` empty or not positive; a fit of ``fits`` at
        an ``l_min`` not in ``l_mins``, or made on other steps or with other settings.

    Notes
    -----
    Lengths in the step lengths' unit; the models of supplement Eq. S11 of Hu, Chu, Shelley & Zhang,
    the choice of ``l_min`` after Clauset, Shalizi & Newman (2009); docs/transport.md.

    Examples
    --------
    >>> from chaosfil.transport import fit_step_lengths, sample_step_lengths, scan_l_min
    >>> l = sample_step_lengths("power_law", 2000, l_min=1.0, rng=0, beta=2.5)
    >>> scan = scan_l_min(l, [1.0, 2.0], models=["power_law", "exponential"])
    >>> scan.best.values.tolist(), bool((scan.n.values[1] < scan.n.values[0]))
    (['power_law', 'power_law'], True)
    >>> fit = fit_step_lengths(l, 2.0, models=["power_law", "exponential"])
    >>> again = scan_l_min(l, [1.0, 2.0], models=["power_law", "exponential"], fits=[fit])
    >>> bool(again.weight.equals(scan.weight))
    True
    """
    data = finite_array("l", l, ndim=1)
    grid = finite_array("l_mins", l_mins, ndim=(0, 1)).ravel()
    if grid.size == 0 or np.any(grid <= 0):
        raise ValueError(f"l_mins must be a non-empty list of positive lengths, got {grid}")
    _check_gof(gof)
    n_boot = positive_int("n_boot", n_boot)
    above_l_max = choice("above_l_max", above_l_max, ("error", "exclude"))
    names = _expand(default_models(l_max is not None) if models is None else models)
    fams = [f for f in FAMILIES if any(get_model(m).family == f for m in names)]
    given = _place(fits, grid)
    L, C, F, P = grid.size, len(names), len(fams), len(PARAMS)
    cols: dict[str, np.ndarray] = {
        **{k: np.full((L, C), np.nan) for k in ("weight", "loglik", "aicc", "ks", "p_value")},
        "estimate": np.full((L, C, P), np.nan),
        "estimate_se": np.full((L, C, P), np.nan),
        "family_weight": np.full((L, F), np.nan),
        "degenerate": np.zeros((L, C), dtype=bool),
        "n_boot_used": np.zeros((L, C), dtype=np.int64),
        "best": np.full(L, "", dtype=object),
        "best_candidate": np.full(L, "", dtype=object),
        "best_fits": np.zeros(L, dtype=bool),
    }
    n = np.zeros(L, dtype=np.int64)
    n_ex = np.zeros(L, dtype=np.int64)
    hi = np.inf if l_max is None else float(l_max)
    settings = {"gof": gof, "n_boot": n_boot, "seed": seed, "gof_stop": gof_stop}
    with progress_bar(L, "l_min scan", progress) as bar:
        for i, lm in enumerate(grid):
            inside = data[(data >= lm) & (data <= hi)]
            n[i], n_ex[i] = inside.size, data.size - inside.size
            fit = given.get(i)
            if fit is not None:
                _check_reuse(fit, inside, data.size, names, l_max, **settings)
                if l_max is not None and above_l_max == "error":
                    _refuse_above(data, hi)
            elif inside.size >= MIN_STEPS:
                fit = fit_step_lengths(
                    data, float(lm), l_max, names, above_l_max=above_l_max, **settings
                )
            if fit is not None:
                for k, v in _row(fit, names, fams, gof).items():
                    cols[k][i] = v
            bar.update(1)
    lc, lcc = ("l_min", "candidate"), ("l_min", "candidate", "param")
    ds = xr.Dataset(
        {
            "best": ("l_min", cols["best"].astype(str), {"long_name": "lowest-AICc family"}),
            "best_candidate": (
                "l_min",
                cols["best_candidate"].astype(str),
                {"long_name": "lowest-AICc candidate"},
            ),
            "weight": (lc, cols["weight"], {"long_name": "Akaike weight (AICc)"}),
            "family_weight": (
                ("l_min", "family"),
                cols["family_weight"],
                {"long_name": "Akaike weight summed over a family"},
            ),
            "degenerate": (
                lc,
                cols["degenerate"],
                {"long_name": "WRW tier collapsed onto a simpler candidate"},
            ),
            "loglik": (lc, cols["loglik"], {"long_name": "maximised log-likelihood"}),
            "aicc": (lc, cols["aicc"], {"long_name": "AICc"}),
            "ks": (lc, cols["ks"], {"long_name": "Kolmogorov-Smirnov distance data vs fit"}),
            "p_value": (
                lc,
                cols["p_value"],
                {"long_name": "parametric-bootstrap p-value of ks (Clauset et al. 2009)"},
            ),
            "n_boot_used": (
                lc,
                cols["n_boot_used"],
                {"long_name": "bootstrap refits behind p_value"},
            ),
            "estimate": (lcc, cols["estimate"], {"long_name": "maximum-likelihood estimate"}),
            "estimate_se": (lcc, cols["estimate_se"], {"long_name": "standard error of estimate"}),
            "n": ("l_min", n, {"long_name": "step lengths fitted"}),
            "n_excluded": ("l_min", n_ex, {"long_name": "step lengths outside the support"}),
        },
        coords={
            "l_min": ("l_min", grid, {"long_name": "lower bound of the fit", "units": "length"}),
            "candidate": ("candidate", names),
            "family": ("family", fams),
            "param": ("param", list(PARAMS)),
        },
        attrs={
            **result_attrs(),
            "gof": str(gof),
            "n_boot": int(n_boot) if gof else 0,
            "gof_stop": int(bool(gof_stop)),
            "seed": "none" if seed is None else int(seed),
            "gof_level": GOF_LEVEL,
            "criterion": "AICc",
            "l_max": hi,
        },
    )
    if gof:
        ds["best_fits"] = (
            "l_min",
            cols["best_fits"],
            {"long_name": f"best candidate's p-value >= {GOF_LEVEL:g}"},
        )
    return ds


def _place(fits: Iterable[StepLengthFit], grid: np.ndarray) -> dict[int, StepLengthFit]:
    """Index into ``grid`` -> the fit of ``fits`` at that ``l_min``."""
    out: dict[int, StepLengthFit] = {}
    for fit in fits:
        where = np.flatnonzero(grid == fit.l_min)
        if where.size == 0:
            raise ValueError(
                f"fits: each fit's l_min must be one of l_mins {grid.tolist()}, got {fit.l_min!r}"
            )
        if any(int(i) in out for i in where):
            raise ValueError(f"fits: at most one fit per l_min, got two at {fit.l_min!r}")
        out.update(dict.fromkeys((int(i) for i in where), fit))
    return out


def _check_reuse(
    fit: StepLengthFit,
    inside: np.ndarray,
    total: int,
    names: list[str],
    l_max: float | None,
    *,
    gof: bool | str,
    n_boot: int,
    seed: int | None,
    gof_stop: bool,
) -> None:
    """``ValueError`` unless ``fit`` is the fit :func:`fit_step_lengths` would make of the
    steps ``inside`` (of ``total``) with these candidates and settings, up to p-values of
    candidates this ``gof`` does not ask for."""
    at = f"fits: the fit at l_min = {fit.l_min!r}"
    if list(fit.aicc) != names:
        raise ValueError(f"{at} has candidates {list(fit.aicc)}, the scan {names}")
    if (
        fit.n != inside.size
        or fit.n + fit.n_excluded != total
        or not np.array_equal(fit.data, np.sort(inside))
    ):
        raise ValueError(
            f"{at} fitted {fit.n} of {fit.n + fit.n_excluded} steps, not the scan's "
            f"{inside.size} of {total} in [l_min, l_max]"
        )
    if (fit.l_max_source == "given") != (l_max is not None) or (
        l_max is not None and fit.l_max != float(l_max)
    ):
        raise ValueError(f"{at} has l_max = {fit.l_max!r} ({fit.l_max_source}), the scan {l_max!r}")
    if not gof:
        return
    missing = [m for m in _gof_candidates(gof, fit.weights) if m not in fit.n_boot_used]
    if missing:
        raise ValueError(f"{at} has no bootstrap p-value of {missing}, which gof={gof!r} needs")
    want = (n_boot, None if seed is None else int(seed), bool(gof_stop))
    if (fit.n_boot, fit.seed, fit.gof_stop) != want:
        raise ValueError(
            f"{at} has (n_boot, seed, gof_stop) = {(fit.n_boot, fit.seed, fit.gof_stop)}, "
            f"the scan {want}"
        )


def _row(fit: StepLengthFit, names: list[str], fams: list[str], gof: bool | str) -> dict[str, Any]:
    """One ``l_min`` row of :func:`scan_l_min` from ``fit``: its values on ``candidate``,
    ``family`` and ``param``, with p-values only of the candidates ``gof`` asks for."""
    keep = set(_gof_candidates(gof, fit.weights))
    nan = float("nan")
    return {
        "weight": [fit.weights.get(m, nan) for m in names],
        "loglik": [fit.loglik[m] for m in names],
        "aicc": [fit.aicc[m] for m in names],
        "ks": [fit.ks[m] for m in names],
        "p_value": [fit.p_value[m] if m in keep else nan for m in names],
        "n_boot_used": [fit.n_boot_used.get(m, 0) if m in keep else 0 for m in names],
        "degenerate": [m in fit.degenerate for m in names],
        "estimate": [[fit.params[m].get(p, nan) for p in PARAMS] for m in names],
        "estimate_se": [[fit.params[m].get(f"{p}_se", nan) for p in PARAMS] for m in names],
        "family_weight": [fit.family_weights[f] for f in fams],
        "best": fit.best,
        "best_candidate": fit.best_candidate,
        "best_fits": bool(fit.best_fits),
    }
