"""Scenes: what the user wants to know, from which :func:`chaosfil.run` builds a minimal model.

A :class:`Scene` names a flow, a filament, initial conditions, a time span, a tolerance and the
observables to compute. Nothing that the observables do not call for is built: no variational
equations without ``"lyapunov"``, no events without ``"poincare"``, no perturbation terms when
``eps = 0`` and the flexible solver only for a :class:`~chaosfil.flexible.Flexible` filament.

Units: lengths in L (filament length), time in L/U0, angles in radians.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from chaosfil._validate import state_array
from chaosfil.flows import CellularFlow, StreamFunction, flow_from_dict

__all__ = ["Scene", "Rigid", "RandomIC", "OBSERVABLES"]

#: Observables a scene may ask for, with what each builds.
OBSERVABLES: dict[str, str] = {
    "trajectory": "sampled CoM position and unwrapped angle every dt_sample",
    "msd": "time- and ensemble-averaged mean-square displacement from samples every dt_sample",
    "poincare": "crossings of theta = angle (mod pi) by heyoka non-terminal events",
    "lyapunov": "Lyapunov spectrum from the variational equations with QR every tau",
}

_METHODS = ("auto", "quadrature", "closed")
#: Members per random block of :class:`RandomIC`.
_IC_BLOCK = 4096


@dataclass(frozen=True)
class Rigid:
    """A rigid straight filament (Hu et al. 2022, Eqs. 3–4).

    Parameters
    ----------
    method
        ``"auto"`` (closed-form H where it applies, i.e. the unperturbed cellular flow),
        ``"quadrature"`` (Gauss–Legendre) or ``"closed"``.
    n_nodes
        Gauss–Legendre node count; ``None`` chooses it from the flow's wavenumber and ``tol``.
    """

    method: str = "auto"
    n_nodes: int | None = None

    def __post_init__(self) -> None:
        if self.method not in _METHODS:
            raise ValueError(f"filament.method must be one of {_METHODS}, got {self.method!r}")
        if self.n_nodes is not None and not (isinstance(self.n_nodes, int) and
                                             1 <= self.n_nodes <= 96):
            raise ValueError(f"filament.n_nodes must be an integer in [1, 96], got "
                             f"{self.n_nodes!r}")

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"kind": "rigid", "method": self.method}
        if self.n_nodes is not None:
            d["n_nodes"] = self.n_nodes
        return d


@dataclass(frozen=True)
class RandomIC:
    """``n`` initial states uniform in a box and in ``theta in [0, 2 pi)``.

    Parameters
    ----------
    n
        Number of members (>= 1).
    seed
        Seed: member ``i`` is row ``i mod 4096`` of the ``(4096, 3)`` uniform draws of
        ``numpy.random.default_rng([seed, i // 4096])``, so its state depends only on
        ``(seed, i)``, not on ``n`` or on how a sweep is split (and a million states take
        milliseconds).
    box
        ``(x_min, x_max, y_min, y_max)`` in units of L; ``None`` means the unit cell of a
        :class:`CellularFlow` centred at the origin, ``[-W, W]^2`` with ``W = 1/gamma``.
    """

    n: int
    seed: int = 0
    box: tuple[float, float, float, float] | None = None

    def __post_init__(self) -> None:
        if not (isinstance(self.n, int | np.integer) and self.n >= 1):
            raise ValueError(f"ic.n must be an integer >= 1, got {self.n!r}")
        if not isinstance(self.seed, int | np.integer) or self.seed < 0:
            raise ValueError(f"ic.seed must be an integer >= 0, got {self.seed!r}")
        if self.box is not None:
            b = tuple(float(v) for v in self.box)
            if len(b) != 4 or not all(map(math.isfinite, b)) or b[0] >= b[1] or b[2] >= b[3]:
                raise ValueError("ic.box must be (x_min, x_max, y_min, y_max), finite, with "
                                 f"x_min < x_max and y_min < y_max; got {self.box!r}")
            object.__setattr__(self, "box", b)

    def states(self, flow: StreamFunction, start: int = 0, stop: int | None = None) -> np.ndarray:
        """The initial states of members ``start..stop-1`` (default all ``n``), shape
        ``(stop - start, 3)``; member ``i`` depends only on ``(seed, i)``."""
        stop = self.n if stop is None else stop
        if not 0 <= start <= stop <= self.n:
            raise ValueError(f"member range must satisfy 0 <= start <= stop <= n={self.n}; got "
                             f"({start}, {stop})")
        if self.box is not None:
            x0, x1, y0, y1 = self.box
        elif isinstance(flow, CellularFlow):
            x0, x1, y0, y1 = -flow.W, flow.W, -flow.W, flow.W
        else:
            raise ValueError("ic.box is required for a flow other than CellularFlow")
        u = np.empty((stop - start, 3))
        for b in range(start // _IC_BLOCK, -(-stop // _IC_BLOCK)):
            lo, hi = max(start, b * _IC_BLOCK), min(stop, (b + 1) * _IC_BLOCK)
            draws = np.random.default_rng([int(self.seed), b]).random((_IC_BLOCK, 3))
            u[lo - start:hi - start] = draws[lo - b * _IC_BLOCK:hi - b * _IC_BLOCK]
        return np.stack([x0 + (x1 - x0) * u[:, 0], y0 + (y1 - y0) * u[:, 1],
                         2 * math.pi * u[:, 2]], axis=1)

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"kind": "random", "n": int(self.n), "seed": int(self.seed)}
        if self.box is not None:
            d["box"] = list(self.box)
        return d


def _positive(name: str, value: Any, upper: float | None = None) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v <= 0 or (upper is not None and v > upper):
        rng = f"(0, {upper:g}]" if upper is not None else "(0, inf)"
        raise ValueError(f"{name} must be finite and in {rng}, got {value!r}")
    return v


def _filament_from_dict(d: Mapping[str, Any]) -> Any:
    d = dict(d)
    kind = d.pop("kind", "rigid")
    if kind == "rigid":
        bad = set(d) - {"method", "n_nodes"}
        if bad:
            raise ValueError(f"unknown filament keys {sorted(bad)}; allowed: ['method', 'n_nodes']")
        return Rigid(**d)
    if kind == "flexible":
        from chaosfil.flexible import Flexible

        return Flexible(**d)
    raise ValueError(f"filament.kind must be 'rigid' or 'flexible', got {kind!r}")


def _ic_from_dict(d: Mapping[str, Any]) -> Any:
    d = dict(d)
    kind = d.pop("kind", "random")
    if kind == "random":
        bad = set(d) - {"n", "seed", "box"}
        if bad:
            raise ValueError(f"unknown ic keys {sorted(bad)}; allowed: ['box', 'n', 'seed']")
        return RandomIC(**{k: (tuple(v) if k == "box" else v) for k, v in d.items()})
    if kind == "states":
        bad = set(d) - {"states"}
        if bad:
            raise ValueError(f"unknown ic keys {sorted(bad)}; allowed: ['states']")
        return np.asarray(d["states"], dtype=float)
    raise ValueError(f"ic.kind must be 'random' or 'states', got {kind!r}")


@dataclass(frozen=True, eq=False)
class Scene:
    """What to simulate and what to observe.

    Parameters
    ----------
    flow
        A :class:`~chaosfil.flows.StreamFunction`, e.g. ``CellularFlow(gamma)``.
    filament
        :class:`Rigid` (default) or ``chaosfil.Flexible(eta, n)``.
    ic
        One state ``(x, y, theta)``, an ``(N, 3)`` array, or :class:`RandomIC`. x, y in units of
        L, theta in radians.
    t_end
        Final time (units L/U0, > 0).
    dt_sample
        Sampling interval of trajectories and MSD (units L/U0, in (0, t_end]); default
        ``min(0.1, t_end)``.
    tol
        Integrator tolerance, in (0, 1e-2] (heyoka: absolute while |state| < 1, relative above;
        theta is kept reduced internally so the control stays absolute).
    observe
        Names from :data:`OBSERVABLES`; default ``("trajectory",)``.
    options
        Per-observable keyword options, e.g. ``{"poincare": {"angle": 0.785}}``.
    """

    flow: StreamFunction
    filament: Any = field(default_factory=Rigid)
    ic: Any = (0.1, 0.1, math.pi / 6)
    t_end: float = 100.0
    dt_sample: float | None = None
    tol: float = 1e-10
    observe: tuple[str, ...] = ("trajectory",)
    options: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.flow, StreamFunction):
            raise ValueError(f"flow must be a chaosfil StreamFunction/CellularFlow, got "
                             f"{type(self.flow).__name__}")
        t_end = _positive("t_end", self.t_end)
        dt = min(0.1, t_end) if self.dt_sample is None else _positive("dt_sample", self.dt_sample)
        if dt > t_end:
            raise ValueError(f"dt_sample must be in (0, t_end={t_end:g}], got {dt!r}")
        tol = _positive("tol", self.tol, upper=1e-2)
        obs = (self.observe,) if isinstance(self.observe, str) else tuple(self.observe)
        unknown = [o for o in obs if o not in OBSERVABLES]
        if unknown or not obs:
            raise ValueError(f"observe must be a non-empty list from {sorted(OBSERVABLES)}, got "
                             f"{list(obs)!r}")
        bad_opts = set(self.options) - set(obs)
        if bad_opts:
            raise ValueError(f"options given for observables not observed: {sorted(bad_opts)}")
        if not isinstance(self.ic, RandomIC):
            object.__setattr__(self, "ic", state_array("ic", self.ic))
        object.__setattr__(self, "t_end", t_end)
        object.__setattr__(self, "dt_sample", dt)
        object.__setattr__(self, "tol", tol)
        object.__setattr__(self, "observe", obs)
        object.__setattr__(self, "options", {k: dict(v) for k, v in self.options.items()})

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Scene) and self.to_dict() == other.to_dict()

    __hash__ = None  # type: ignore[assignment]

    # ---------------------------------------------------------------- helpers
    def initial_states(self) -> np.ndarray:
        """The ``(N, 3)`` initial states ``(x, y, theta)`` (units L, rad)."""
        if isinstance(self.ic, RandomIC):
            return self.ic.states(self.flow)
        return np.array(self.ic, dtype=float)

    @property
    def n_members(self) -> int:
        return self.ic.n if isinstance(self.ic, RandomIC) else int(np.shape(self.ic)[0])

    @property
    def is_rigid(self) -> bool:
        return isinstance(self.filament, Rigid)

    def replace(self, **changes: Any) -> Scene:
        """A copy with some fields changed (validated again)."""
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d.update(changes)
        return Scene(**d)

    # ------------------------------------------------------------ TOML round trip
    def to_dict(self) -> dict[str, Any]:
        """A TOML/netCDF-safe nested description of the scene."""
        ic = (self.ic.to_dict() if isinstance(self.ic, RandomIC)
              else {"kind": "states", "states": np.asarray(self.ic).tolist()})
        d: dict[str, Any] = {
            "t_end": self.t_end, "dt_sample": self.dt_sample, "tol": self.tol,
            "observe": list(self.observe), "flow": self.flow.to_dict(),
            "filament": self.filament.to_dict(), "ic": ic,
        }
        if self.options:
            d["options"] = {k: dict(v) for k, v in self.options.items()}
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Scene:
        allowed = {"t_end", "dt_sample", "tol", "observe", "flow", "filament", "ic", "options"}
        unknown = set(d) - allowed
        if unknown:
            raise ValueError(f"unknown scene keys {sorted(unknown)}; allowed: {sorted(allowed)}")
        if "flow" not in d:
            raise ValueError("a scene needs a [flow] table (e.g. kind = 'cellular', gamma = 1.0)")
        kw: dict[str, Any] = {k: d[k] for k in ("t_end", "dt_sample", "tol") if k in d}
        if "observe" in d:
            kw["observe"] = tuple(d["observe"])
        kw["flow"] = flow_from_dict(d["flow"])
        if "filament" in d:
            kw["filament"] = _filament_from_dict(d["filament"])
        if "ic" in d:
            kw["ic"] = _ic_from_dict(d["ic"])
        if "options" in d:
            kw["options"] = d["options"]
        return cls(**kw)

    def to_toml(self, path: str | Path | None = None) -> str:
        """The scene as TOML text; written to ``path`` when given."""
        import tomli_w

        text = tomli_w.dumps(self.to_dict())
        if path is not None:
            Path(path).write_text(text)
        return text

    @classmethod
    def from_toml(cls, source: str | Path) -> Scene:
        """Read a scene from a TOML file path or TOML text."""
        is_path = isinstance(source, Path) or "=" not in str(source)
        text = Path(source).read_text() if is_path else str(source)
        try:
            return cls.from_dict(tomllib.loads(text))
        except tomllib.TOMLDecodeError as e:
            raise ValueError(f"scene TOML is not valid: {e}") from None

