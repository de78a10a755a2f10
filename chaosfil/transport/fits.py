"""Maximum-likelihood fits of step-length distributions and Akaike model selection.

:func:`fit_step_lengths` fits the candidate models of Hu et al., Eq. (S11) (see
:mod:`chaosfil.transport.models`) by maximum likelihood on ``l >= l_min`` (``<= l_max``), and
ranks them by AICc and Akaike weights (Burnham & Anderson 2002); :class:`StepLengthFit` holds
the result, a text table and the C(l) plot of Fig. 2a.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import xarray as xr

from chaosfil._validate import choice, describe, finite_array, positive_float, positive_int
from chaosfil.results import index_coord, result_attrs, status_variables
from chaosfil.transport import _stats
from chaosfil.transport.gof import GOF_LEVEL, bootstrap_ks, model_ks, rng_for
from chaosfil.transport.models import FAMILIES, WRW, Model, get_model

__all__ = [
    "fit_step_lengths",
    "StepLengthFit",
    "MIN_STEPS",
    "WRW_TIERS",
    "DEGENERATE_TOL",
    "GOF_CHOICES",
    "default_models",
    "GOF_LEVEL",
    "MODEL_ALIASES",
    "L_MAX_SOURCES",
]

#: Fewest step lengths (inside the support) that we fit: asymptotic SEs and AICc need n >> k.
MIN_STEPS = 10
#: A WRW tier whose maximised log-likelihood exceeds the exponential's by less than this, or
#: lies within this of a lower weighted tier's, adds nothing to that simpler model.
DEGENERATE_TOL = 1e-3
#: Values of ``gof`` (:func:`fit_step_lengths`): which candidates get a bootstrap p-value.
GOF_CHOICES = (False, True, "best", "all")
#: WRW tiers that ``"wrw"`` expands to. ``J = 0`` is left out: it is identical to
#: ``exponential`` and would split that model's Akaike weight in two (ask for "wrw_J0").
WRW_TIERS = tuple(range(1, 9))
#: Short names accepted in ``models`` (Table S3 of Hu et al. writes TPL and TE).
MODEL_ALIASES = {"tpl": "truncated_power_law", "te": "truncated_exponential"}
#: Values of :attr:`StepLengthFit.l_max_source`.
L_MAX_SOURCES = ("given", "sample maximum", "none")


def default_models(truncated: bool) -> tuple[str, ...]:
    """Candidates used by default: the paper's simulation set (power law, exponential, WRW)
    for an unbounded domain, its experiment set (truncated power law and exponential) when
    ``l_max`` is given."""
    if truncated:
        return ("truncated_power_law", "truncated_exponential")
    return ("power_law", "exponential", "wrw")


def _expand(models: Iterable[str]) -> list[str]:
    if isinstance(models, str):
        models = [models]
    out: list[str] = []
    for m in models:
        m = MODEL_ALIASES.get(m, m) if isinstance(m, str) else m
        names = [f"wrw_J{j}" for j in WRW_TIERS] if m == "wrw" else [m]
        for nm in names:
            get_model(nm)  # validates the name
            if nm not in out:
                out.append(nm)
    if not out:
        raise ValueError("models must name at least one model")
    return out


@dataclass(frozen=True, eq=False)
class StepLengthFit:
    """Result of :func:`fit_step_lengths`.

    Attributes
    ----------
    best
        Family of the best candidate (lowest AICc): one of ``power_law``,
        ``truncated_power_law``, ``exponential``, ``truncated_exponential``, ``wrw``.
    best_candidate
        The best candidate itself (``wrw_J3`` rather than ``wrw``).
    weights
        Akaike weight of every candidate (``wrw_J1``..``wrw_J8`` separately) except the
        degenerate ones; sums to 1.
    degenerate
        WRW tiers collapsed onto a simpler candidate: a log-likelihood gain below
        :data:`DEGENERATE_TOL` over the exponential, or a log-likelihood within it of a lower
        weighted tier's; they are left out of ``weights`` (their ``params``, ``loglik``,
        ``aicc`` are still reported).
    family_weights
        Weights summed per family (``wrw`` = sum over its tiers).
    params
        Candidate name -> ``{param: value, param_se: standard error}``: ``beta`` for power
        laws, ``b`` for exponentials, ``q``, ``b``, ``J`` for ``wrw_J{J}``. Key ``wrw`` is the
        best WRW tier (if any was fitted).
    loglik, aic, aicc, k
        Per candidate: maximised log-likelihood, AIC, AICc, number of estimated parameters
        (for a truncated model ``k = 2`` when ``l_max`` is the sample maximum: the rate and
        ``l_max``; ``k = 1`` when ``l_max`` was given; see :func:`fit_step_lengths`).
    n, n_excluded
        Step lengths fitted, and those left out (below ``l_min``; above a given ``l_max`` only
        with ``above_l_max="exclude"``).
    l_min, l_max
        Support used (``l_max = inf`` when no truncated model was fitted and none was given).
    l_max_source
        Where ``l_max`` comes from: ``"given"`` (the caller's, e.g. the largest step a bounded
        domain admits), ``"sample maximum"`` (estimated: the largest step fitted, which is
        the maximum-likelihood estimate of the upper truncation) or ``"none"`` (unbounded).
    data
        The sorted step lengths fitted.
    criterion
        ``"AICc"``: the criterion the weights come from.
    ks
        Candidate -> Kolmogorov-Smirnov distance ``sup_l |F_n(l) - F(l)|`` between the data
        and the fitted model (every candidate, also without ``gof``).
    p_value
        Candidate -> parametric-bootstrap p-value of ``ks`` (Clauset, Shalizi & Newman 2009,
        Sec. 4.1); NaN where not computed (``gof=False``; with ``gof=True`` only each
        family's best candidate, with ``gof="best"`` only the best; degenerate WRW tiers
        never). Standard error ``sqrt(p (1 - p) / n_boot)``.
    n_boot
        Bootstrap replicates per p-value asked for (0 without ``gof``).
    n_boot_used
        Candidate -> replicates that entered its p-value (``n_boot`` minus failed refits, or
        fewer with ``gof_stop``).
    gof_stop
        Whether the bootstrap stopped early once the verdict was settled.
    seed
        Seed of the bootstrap (``None``: fresh entropy), see :func:`fit_step_lengths`.
    gof_failed
        Candidate -> replicates whose refit did not converge (left out of its p-value).
    best_fits
        ``p_value[best_candidate] >= GOF_LEVEL`` (0.1, as Clauset et al.): ``False`` flags a
        best model that does not fit the data; ``None`` without ``gof``.

    Examples
    --------
    >>> from chaosfil.transport import fit_step_lengths, sample_step_lengths
    >>> l = sample_step_lengths("exponential", 1000, l_min=1.0, rng=2, b=0.5)
    >>> fit = fit_step_lengths(l, l_min=1.0, models=["power_law", "exponential"])
    >>> fit.best, fit.n, fit.criterion, round(sum(fit.weights.values()), 12)
    ('exponential', 1000, 'AICc', 1.0)
    >>> fit.dataset.weight.sel(candidate="exponential").item() == fit.weights["exponential"]
    True
    """

    best: str
    best_candidate: str
    weights: dict[str, float]
    family_weights: dict[str, float]
    params: dict[str, dict[str, float]]
    loglik: dict[str, float]
    aic: dict[str, float]
    aicc: dict[str, float]
    k: dict[str, int]
    n: int
    n_excluded: int
    l_min: float
    l_max: float
    data: np.ndarray = field(repr=False)
    theta: dict[str, np.ndarray] = field(repr=False)
    degenerate: tuple[str, ...] = ()
    criterion: str = "AICc"
    ks: dict[str, float] = field(default_factory=dict)
    p_value: dict[str, float] = field(default_factory=dict)
    n_boot: int = 0
    gof_failed: dict[str, int] = field(default_factory=dict)
    best_fits: bool | None = None
    n_boot_used: dict[str, int] = field(default_factory=dict)
    gof_stop: bool = False
    l_max_source: str = "none"
    seed: int | None = 0

    def ccdf(self, name: str, l: Any) -> np.ndarray:
        """Fitted ``C(l) = P(L >= l)`` of candidate ``name`` (``wrw`` = best tier) at ``l``."""
        key = self._key(name)
        return get_model(key).ccdf(
            np.asarray(l, dtype=float), self.theta[key], self.l_min, self.l_max
        )

    def _key(self, name: str) -> str:
        if name == "wrw" and "wrw" in self.params:
            return f"wrw_J{int(self.params['wrw']['J'])}"
        if name not in self.theta:
            raise ValueError(f"no fitted model {name!r}; fitted: {sorted(self.theta)}")
        return name

    def rows(self) -> list[dict[str, Any]]:
        """One dict per candidate, sorted by AICc: model, k, params, loglik, aic, aicc,
        delta_aicc, weight, ks, p_value."""
        best = min(self.aicc.values())
        names = sorted(self.aicc, key=self.aicc.get)
        nan = float("nan")
        return [
            {
                "model": m,
                "k": self.k[m],
                "params": self.params[m],
                "loglik": self.loglik[m],
                "aic": self.aic[m],
                "aicc": self.aicc[m],
                "delta_aicc": self.aicc[m] - best,
                "weight": self.weights.get(m, nan),
                "ks": self.ks.get(m, nan),
                "p_value": self.p_value.get(m, nan),
            }
            for m in names
        ]

    @property
    def dataset(self) -> xr.Dataset:
        """This fit as a Dataset on dim ``candidate`` (sorted by AICc).

        Variables: ``status``/``status_reason`` (``"ok"``: a fit that cannot be made raises),
        ``family``, ``k``, ``loglik``, ``aic``, ``aicc``, ``delta_aicc``, ``weight`` (NaN for
        a degenerate tier), ``degenerate``, ``ks``, ``p_value`` (NaN where not computed),
        ``n_boot_used``, ``gof_failed``, the parameters ``beta``, ``q``, ``J`` (1) and ``b``
        (1/length) with their standard errors ``*_se`` (NaN where a candidate has no such
        parameter); ``data`` (length) on ``step``: the sorted step lengths fitted. attrs: the
        provenance of :func:`chaosfil.results.result_attrs`, ``best``, ``best_candidate``,
        ``criterion``, ``n``, ``n_excluded``, ``l_min``, ``l_max`` (length), ``l_max_source``,
        ``n_boot``, ``gof_stop``, ``seed`` (``"none"`` for fresh entropy), ``best_fits`` (1, 0,
        or -1 without ``gof``).
        """
        rows = self.rows()
        names = [r["model"] for r in rows]
        one, nan = {"units": "1"}, float("nan")

        def per(key: str, attrs: dict[str, str], dtype: Any = float) -> tuple:
            return ("candidate", np.array([r[key] for r in rows], dtype=dtype), attrs)

        def par(key: str) -> np.ndarray:
            return np.array([float(self.params[m].get(key, nan)) for m in names])

        rate = {"units": "1/length"}
        return xr.Dataset(
            {
                **status_variables(["ok"] * len(names), dim="candidate"),
                "family": (
                    "candidate",
                    np.array([get_model(m).family for m in names], dtype=str),
                    {"long_name": "model family"},
                ),
                "k": per("k", {**one, "long_name": "parameters estimated"}, np.int64),
                "loglik": per("loglik", {**one, "long_name": "maximised log-likelihood"}),
                "aic": per("aic", {**one, "long_name": "AIC"}),
                "aicc": per("aicc", {**one, "long_name": "AICc"}),
                "delta_aicc": per("delta_aicc", {**one, "long_name": "AICc minus the lowest"}),
                "weight": per("weight", {**one, "long_name": "Akaike weight (AICc)"}),
                "degenerate": (
                    "candidate",
                    np.array([m in self.degenerate for m in names]),
                    {"long_name": "WRW tier collapsed onto a simpler candidate"},
                ),
                "ks": per("ks", {**one, "long_name": "Kolmogorov-Smirnov distance to the fit"}),
                "p_value": per("p_value", {**one, "long_name": "bootstrap p-value of ks"}),
                "n_boot_used": (
                    "candidate",
                    np.array([self.n_boot_used.get(m, 0) for m in names], dtype=np.int64),
                    {**one, "long_name": "bootstrap refits in the p-value"},
                ),
                "gof_failed": (
                    "candidate",
                    np.array([self.gof_failed.get(m, 0) for m in names], dtype=np.int64),
                    {**one, "long_name": "bootstrap refits not converged"},
                ),
                "beta": ("candidate", par("beta"), {**one, "long_name": "power-law exponent"}),
                "beta_se": ("candidate", par("beta_se"), {**one, "long_name": "SE of beta"}),
                "q": ("candidate", par("q"), {**one, "long_name": "WRW weight ratio q"}),
                "q_se": ("candidate", par("q_se"), {**one, "long_name": "SE of q"}),
                "b": ("candidate", par("b"), {**rate, "long_name": "exponential rate b"}),
                "b_se": ("candidate", par("b_se"), {**rate, "long_name": "SE of b"}),
                "J": ("candidate", par("J"), {**one, "long_name": "WRW tiers J"}),
                "data": (
                    "step",
                    self.data,
                    {"units": "length", "long_name": "step lengths fitted, sorted"},
                ),
            },
            coords={
                "candidate": ("candidate", names, {"long_name": "candidate model"}),
                "step": index_coord("step", n=self.data.size, long_name="step (sorted)"),
            },
            attrs=result_attrs(
                method="maximum likelihood, AICc weights (Burnham & Anderson 2002)",
                best=self.best,
                best_candidate=self.best_candidate,
                criterion=self.criterion,
                n=self.n,
                n_excluded=self.n_excluded,
                l_min=self.l_min,
                l_max=self.l_max,
                l_max_source=self.l_max_source,
                n_boot=self.n_boot,
                gof_stop=self.gof_stop,
                seed="none" if self.seed is None else self.seed,
                best_fits=-1 if self.best_fits is None else int(self.best_fits),
            ),
        )

    def table(self) -> str:
        """A plain-text table of :meth:`rows`."""

        def fmt(p: dict[str, float]) -> str:
            parts = [
                f"{k}={p[k]:.4g}±{p[k + '_se']:.2g}"
                for k in ("beta", "q", "b")
                if k in p and np.isfinite(p[k])
            ]
            return ", ".join(parts + ([f"J={int(p['J'])}"] if "J" in p else []))

        def pv(p: float) -> str:
            return "—" if not np.isfinite(p) else f"{p:.3f}"

        head = (
            f"{'model':<22} {'k':>2} {'parameters (± SE)':<36} {'lnL':>12} {'AICc':>12} "
            f"{'dAICc':>9} {'weight':>7} {'KS':>7} {'p':>6}"
        )
        used = set(self.n_boot_used.values()) or {0}
        refits = (
            f"{min(used)}-{max(used)} (early stop, at most {self.n_boot})"
            if self.gof_stop
            else f"{self.n_boot}"
        )
        gof = f"; KS p-values from {refits} parametric-bootstrap refits" if self.n_boot else ""
        src = "" if self.l_max_source == "none" else f", l_max = {self.l_max_source}"
        lines = [
            f"n = {self.n} steps in [{self.l_min:g}, {self.l_max:g}]{src} "
            f"({self.n_excluded} excluded); weights from {self.criterion}{gof}",
            head,
            "-" * len(head),
        ]
        for r in self.rows():
            lines.append(
                f"{r['model']:<22} {r['k']:>2} {fmt(r['params']):<36} "
                f"{r['loglik']:>12.3f} {r['aicc']:>12.3f} {r['delta_aicc']:>9.3f} "
                f"{r['weight']:>7.3f} {r['ks']:>7.4f} {pv(r['p_value']):>6}"
            )
        if self.degenerate:
            lines.append(
                f"weight nan: {', '.join(self.degenerate)} collapsed onto the "
                f"exponential or a lower tier (no likelihood gain) and are not weighted"
            )
        if self.best_fits is not None:
            p = self.p_value[self.best_candidate]
            lines.append(
                f"best {self.best_candidate}: p = {p:.3f} "
                + (
                    f">= {GOF_LEVEL:g}, not ruled out"
                    if self.best_fits
                    else f"< {GOF_LEVEL:g}: the best model does NOT fit the data "
                    f"(Clauset et al. 2009)"
                )
            )
        failed = {m: f for m, f in self.gof_failed.items() if f}
        if failed:
            lines.append(
                "refits not converged (left out of p): "
                + ", ".join(f"{m} {f}" for m, f in failed.items())
            )
        return "\n".join(lines)

    def __repr__(self) -> str:
        fits = "" if self.best_fits is None else f", best_fits={self.best_fits}"
        return (
            f"StepLengthFit(best={self.best!r}, best_candidate={self.best_candidate!r}, "
            f"weight={self.weights[self.best_candidate]:.3f}, n={self.n}{fits})"
        )


def _param_dict(model: Model, theta: np.ndarray, se: np.ndarray) -> dict[str, float]:
    if isinstance(model, WRW):
        q_se = np.nan if model.J == 0 else float(se[0])
        return {
            "q": float(theta[0]),
            "q_se": q_se,
            "b": float(theta[1]),
            "b_se": float(se[-1]),
            "J": model.J,
        }
    name = model.param_names[0]
    return {name: float(theta[0]), f"{name}_se": float(se[0])}


def fit_step_lengths(
    l: Any,
    l_min: float,
    l_max: float | None = None,
    models: Iterable[str] | None = None,
    *,
    gof: bool | str = False,
    n_boot: int = 1000,
    seed: int | None = 0,
    gof_stop: bool = False,
    above_l_max: str = "error",
) -> StepLengthFit:
    """Fit step-length distributions by maximum likelihood and rank them by Akaike weights.

    Parameters
    ----------
    l
        Step lengths (1-D, finite; length units, ``L`` for chaosfil), e.g. from
        :func:`step_lengths`. Values below ``l_min`` are excluded: the fit is conditional on
        the support, as in Clauset, Shalizi & Newman (2009). Values above a given ``l_max``
        are refused (see ``above_l_max``).
    l_min
        Lower bound of every model (``> 0``, length units); the paper uses the turning-point
        threshold.
    l_max
        Upper truncation of the truncated models: the largest admissible step, in
        ``(l_min, inf)`` (length units), e.g. the diagonal of a bounded block of vortices,
        ``sqrt(nx^2 + ny^2) W`` (``W = 1/gamma`` in units of ``L``). Default (None): the
        sample maximum ``max(l)`` -- the maximum-likelihood estimate of the truncation,
        counted as an estimated parameter in AICc (see Notes) -- if a truncated model is
        requested, else unbounded. :attr:`StepLengthFit.l_max_source` records which.
    models
        Candidate names: ``power_law``, ``truncated_power_law`` (alias ``tpl``),
        ``exponential``, ``truncated_exponential`` (alias ``te``), ``wrw`` (= tiers
        ``wrw_J1``..``wrw_J8``) or ``wrw_J{J}``. Default: ``("power_law", "exponential",
        "wrw")`` (simulations) when ``l_max`` is None, ``("truncated_power_law",
        "truncated_exponential")`` (bounded experiments, Table S3) when it is given; pass
        ``models=("tpl", "te")`` for TPL vs TE with ``l_max`` the sample maximum.
    gof
        Absolute goodness of fit by parametric bootstrap (see Notes): ``False`` (default, KS
        distances only), ``True`` (p-values for each family's best candidate, i.e. every model
        that :func:`chaosfil.plots.step_length_ccdf` draws and the best one), ``"best"`` (the
        lowest-AICc candidate only: all that a verdict on the best model needs, at a third of
        the cost) or ``"all"`` (every weighted candidate, each WRW tier separately).
    n_boot
        Bootstrap replicates per p-value (default 1000: standard error of ``p`` at most 0.016).
    seed
        Seed of the bootstrap (default 0, reproducible); each candidate draws from its own
        child stream, so its p-value does not depend on the other candidates.
    gof_stop
        Stop a candidate's bootstrap once the verdict ``p < 0.1`` is settled: replicates in
        batches of 25 until the 99 % Clopper-Pearson interval of ``p`` excludes 0.1, at most
        ``n_boot`` (``n_boot_used`` records how many). A model far from the data (the usual
        case for simulation-size samples) is ruled out after 75 refits instead of ``n_boot``;
        ``p`` itself is then only as precise as its interval.
    above_l_max
        What to do with steps above a given ``l_max``: ``"error"`` (default: a step longer
        than the largest admissible one means a wrong ``l_max`` or wrong units) or
        ``"exclude"`` (leave them out, counted in ``n_excluded``; fits a window
        ``[l_min, l_max]`` of the data, the behaviour before this option existed).

    Returns
    -------
    StepLengthFit
        ``best``, ``weights``, ``params``, ``table()``, ``plot()``, ...

    Raises
    ------
    ValueError
        ``l_min <= 0``; ``l_max <= l_min``; steps above a given ``l_max`` (with
        ``above_l_max="error"``); non-finite or non-1-D ``l``; fewer than :data:`MIN_STEPS`
        steps inside the support; all steps equal; unknown model name; ``gof`` not one of
        ``False, True, "all"``; ``n_boot < 1``.

    Notes
    -----
    MLEs: closed form for ``power_law`` (``beta = n / sum ln(l/l_min)``, Clauset et al. 2009,
    Eq. 3.1) and ``exponential`` (``b = 1/mean(l - l_min)``); the truncated models solve their
    score equation (``E[z] = mean(z)``, monotone in the rate) by Brent's method; each WRW tier
    maximises its likelihood over ``(ln(q-1), ln b)`` (box ``|ln(q-1)| <= 15``, every rate
    ``b^(j+1)`` in ``e^[-40, 40]``) by BFGS with the analytic gradient on a quantile subsample,
    started from the best point of a coarse grid and from the previous tier's optimum, then by
    projected Newton steps in ``(1/q, ln b)`` on all data (the likelihood flattens in
    ``ln(q-1)`` towards both ends of the box, where BFGS can stop early; the bootstrap refits
    use the same Newton). Standard errors come from the observed Fisher information (numerical
    Hessian of the log-likelihood at the MLE).

    The conventions behind the fits (the truncated models of Eq. S11, how ``l_min`` and
    ``l_max`` are counted in ``k``, degenerate WRW tiers, AICc weights, the bootstrap
    goodness of fit) are docs/transport.md, "Step-length fits: the conventions".

    References
    ----------
    Clauset, Shalizi & Newman, SIAM Rev. 51, 661 (2009), doi:10.1137/070710111.
    Burnham & Anderson, *Model Selection and Multimodel Inference*, 2nd ed., Springer (2002).
    Arnold, J. Wildl. Manage. 74, 1175 (2010), doi:10.2193/2009-367 (uninformative
    parameters). Edwards et al., Nature 449, 1044 (2007). Raichlen et al., PNAS 111, 728
    (2014) (truncated power law of movement steps). Hu, Chu, Shelley & Zhang, Eq. (S11),
    Table S3.

    Examples
    --------
    Draws from the power law of Eq. (S11) are attributed to it, and ``beta`` is recovered:

    >>> from chaosfil.transport import fit_step_lengths, sample_step_lengths
    >>> l = sample_step_lengths("power_law", 2000, l_min=1.0, rng=0, beta=2.5)
    >>> fit = fit_step_lengths(l, l_min=1.0, models=["power_law", "exponential"])
    >>> fit.best, round(fit.weights["power_law"], 6)
    ('power_law', 1.0)
    >>> abs(fit.params["power_law"]["beta"] - 2.5) < 3 * fit.params["power_law"]["beta_se"]
    True
    """
    data = finite_array("l", l, ndim=1)
    l_min = positive_float("l_min", l_min)
    names = _expand(default_models(l_max is not None) if models is None else models)
    truncated = any(get_model(m).truncated for m in names)
    above_l_max = choice("above_l_max", above_l_max, ("error", "exclude"))
    if l_max is not None:
        l_max = _check_l_max(l_max, l_min)
        if above_l_max == "error":
            _refuse_above(data, l_max)
    inside = data[(data >= l_min) & (data <= (np.inf if l_max is None else l_max))]
    if inside.size < MIN_STEPS:
        raise ValueError(
            f"need at least {MIN_STEPS} step lengths in [l_min, l_max] to fit, got "
            f"{inside.size} (of {data.size})"
        )
    _check_gof(gof)
    n_boot = positive_int("n_boot", n_boot)
    source = "given" if l_max is not None else ("sample maximum" if truncated else "none")
    if l_max is None:
        l_max = float(inside.max()) if truncated else np.inf
    from_sample = source == "sample maximum"
    if np.all(inside == inside[0]):
        raise ValueError("all step lengths are equal; no distribution can be fitted")
    x = np.sort(inside)
    n = x.size
    theta, params, ll, a, ac, k = {}, {}, {}, {}, {}, {}
    warm = None
    for name in names:
        m = get_model(name)
        th = m.mle(x, l_min, l_max, start=warm) if isinstance(m, WRW) else m.mle(x, l_min, l_max)
        if isinstance(m, WRW) and m.J > 0:
            warm = th
        phi = m.to_free(th, l_min, l_max)

        def loglik_free(p, m=m):
            return m.loglik(x, m.from_free(p, l_min, l_max), l_min, l_max)

        grad = None
        if m.loglik_grad_free(x[:1], phi, l_min, l_max) is not None:

            def grad(p, m=m):
                return m.loglik_grad_free(x, p, l_min, l_max)

        se = _stats.standard_errors(loglik_free, phi, m.dtheta_dphi(phi, l_min, l_max), grad)
        theta[name], params[name] = th, _param_dict(m, th, se)
        kk = m.k + (1 if from_sample and m.truncated else 0)  # l_max estimated: counted
        ll[name], k[name] = m.loglik(x, th, l_min, l_max), kk
        a[name], ac[name] = _stats.aic(ll[name], kk), _stats.aicc(ll[name], kk, n)
    degenerate = _degenerate_tiers(ll)
    weights = _stats.akaike_weights({nm: v for nm, v in ac.items() if nm not in degenerate})
    fam = {
        f: sum(weights.get(nm, 0.0) for nm in names if get_model(nm).family == f)
        for f in FAMILIES
        if any(get_model(nm).family == f for nm in names)
    }
    best_c = max(weights, key=weights.get)
    tiers = [nm for nm in names if get_model(nm).family == "wrw"]
    if tiers:
        params["wrw"] = dict(params[min(tiers, key=ac.get)])
    ks = {nm: model_ks(get_model(nm), x, theta[nm], l_min, float(l_max)) for nm in names}
    p_value = {nm: float("nan") for nm in names}
    failed: dict[str, int] = {}
    used: dict[str, int] = {}
    best_fits = None
    if gof:
        for nm in _gof_candidates(gof, weights):
            d, failed[nm] = bootstrap_ks(
                get_model(nm),
                theta[nm],
                n,
                l_min,
                float(l_max),
                n_boot,
                rng_for(seed, nm),
                stop_above=ks[nm] if gof_stop else None,
                l_max_from_sample=from_sample,
            )
            p_value[nm] = float(np.mean(d >= ks[nm])) if d.size else float("nan")
            used[nm] = int(d.size)
        pb = p_value[best_c]
        best_fits = bool(pb >= GOF_LEVEL) if np.isfinite(pb) else None  # None: no refit converged
    return StepLengthFit(
        best=get_model(best_c).family,
        best_candidate=best_c,
        weights=weights,
        family_weights=fam,
        params=params,
        loglik=ll,
        aic=a,
        aicc=ac,
        k=k,
        n=n,
        n_excluded=int(data.size - n),
        l_min=l_min,
        l_max=float(l_max),
        data=x,
        theta=theta,
        degenerate=degenerate,
        ks=ks,
        p_value=p_value,
        n_boot=n_boot if gof else 0,
        gof_failed=failed,
        best_fits=best_fits,
        n_boot_used=used,
        gof_stop=bool(gof and gof_stop),
        l_max_source=source,
        seed=None if seed is None else int(seed),
    )


def _degenerate_tiers(ll: dict[str, float]) -> tuple[str, ...]:
    """The WRW tiers of ``ll`` (candidate -> maximised ``ln L``) that collapse onto a simpler
    candidate (Arnold 2010: the simpler model with an uninformative extension): a gain below
    :data:`DEGENERATE_TOL` over the exponential (``q`` at its bound, tier 0 only), or an
    ``ln L`` within it of a lower tier that is weighted (``q`` so large that the tiers above
    that one carry no weight)."""
    tiers = sorted((m for m in ll if get_model(m).family == "wrw"), key=lambda m: get_model(m).J)
    kept: list[float] = []
    out = []
    for m in tiers:
        onto_exp = "exponential" in ll and ll[m] - ll["exponential"] < DEGENERATE_TOL
        if onto_exp or any(abs(ll[m] - v) < DEGENERATE_TOL for v in kept):
            out.append(m)
        else:
            kept.append(ll[m])
    return tuple(out)


def _check_gof(gof: Any) -> None:
    """``ValueError`` unless ``gof`` is one of :data:`GOF_CHOICES`."""
    if gof not in GOF_CHOICES:
        raise ValueError(f"gof must be False, True, 'best' or 'all', got {gof!r}")


def _gof_candidates(gof: bool | str, weights: dict[str, float]) -> list[str]:
    """The candidates that ``gof`` (:func:`fit_step_lengths`) gives a bootstrap p-value, from
    the Akaike ``weights`` of the weighted candidates: none for ``False``, every one for
    ``"all"``, each family's highest-weighted one for ``True``, the highest for ``"best"``."""
    if not gof:
        return []
    if gof == "all":
        return list(weights)
    if gof == "best":
        return [max(weights, key=weights.get)]
    return [
        max(c, key=weights.get)
        for f in FAMILIES
        if (c := [nm for nm in weights if get_model(nm).family == f])
    ]


def _refuse_above(data: np.ndarray, l_max: float) -> None:
    """``ValueError`` when a step of ``data`` exceeds the given ``l_max`` (``above_l_max="error"``
    of :func:`fit_step_lengths`)."""
    above = data > l_max
    if np.any(above):
        raise ValueError(
            f"l (step lengths) must be <= l_max = {l_max:.10g} (the largest admissible "
            f"step); {int(above.sum())} of {data.size} exceed it, the largest "
            f"{float(data.max()):.10g}. Check l_max and the length units, pass "
            f"l_max=None to use the sample maximum, or above_l_max='exclude' to leave "
            f"them out"
        )


def _check_l_max(l_max: Any, l_min: float) -> float:
    """``l_max`` as a float in ``(l_min, inf)``, else ``ValueError`` naming it, the range and
    the value received."""
    ok = isinstance(l_max, int | float | np.integer | np.floating) and not isinstance(
        l_max, bool | np.bool_
    )
    if not ok or not np.isfinite(l_max) or not l_max > l_min:
        raise ValueError(
            f"l_max must be > l_min, i.e. a finite number in ({l_min:.10g}, inf), "
            f"got {describe(l_max)}"
        )
    return float(l_max)
