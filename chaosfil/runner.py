"""``chaosfil.run``: turn a :class:`~chaosfil.scene.Scene` into an ``xarray.Dataset``.

Each observable is one function of the scene; :func:`run` calls exactly those the scene
observes (samples are taken once and shared by the observables that need them), so nothing is
built or integrated that the scene does not call for.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import xarray as xr

from chaosfil import rigid
from chaosfil.flows import CellularFlow
from chaosfil.results import cell_index, provenance
from chaosfil.scene import Scene

__all__ = ["run", "sample_trajectories"]


def _coords(n: int, times: np.ndarray) -> dict[str, Any]:
    return {
        "member": ("member", np.arange(n), {"long_name": "ensemble member"}),
        "time": ("time", times, {"units": "L/U0", "long_name": "time"}),
    }


def sample_trajectories(scene: Scene, progress: bool = False) -> xr.Dataset:
    """The sampled trajectories of ``scene``: ``x, y, theta`` with dims ``(member, time)``.

    ``x, y`` are the centre of mass (units L), ``theta`` the orientation, unwrapped in time
    (rad); ``cell_x, cell_y`` index the unit cell (side 2W, cell 0 = ``[-W, W)``) of a
    :class:`CellularFlow`; ``status`` says per member whether integration succeeded.
    """
    times = rigid.sample_times(scene.t_end, scene.dt_sample)
    z0 = scene.initial_states()
    if scene.is_rigid:
        res = rigid.integrate(scene.flow, z0, times, scene.tol, method=scene.filament.method,
                              n_nodes=scene.filament.n_nodes, progress=progress)
        st = res["states"]
        ds = xr.Dataset(
            {
                "x": (("member", "time"), st[..., 0], {"units": "L", "long_name": "CoM x"}),
                "y": (("member", "time"), st[..., 1], {"units": "L", "long_name": "CoM y"}),
                "theta": (("member", "time"), st[..., 2],
                          {"units": "rad", "long_name": "orientation (unwrapped)"}),
                "status": ("member", res["status"], {"long_name": "integration outcome"}),
            },
            coords=_coords(z0.shape[0], times),
            attrs={"method": res["method"], "n_nodes": res["n_nodes"], "steps": res["steps"]},
        )
    else:
        from chaosfil.flexible import simulate
        from chaosfil.flexible.simulate import STATUS_NAMES

        ds = simulate(scene.flow, scene.filament, z0, scene.t_end, scene.dt_sample,
                      progress=progress)
        # one status convention for every filament: a string per member (the solver's flag
        # code is kept as status_code)
        code = ds.status.values.astype(int)
        ds = ds.rename(status="status_code")
        ds["status"] = ("member", np.array(STATUS_NAMES)[code],
                        {"long_name": "integration outcome"})
    if isinstance(scene.flow, CellularFlow):
        for c in ("x", "y"):
            ds[f"cell_{c}"] = (("member", "time"), cell_index(ds[c].values, scene.flow.W),
                               {"long_name": f"unit-cell index along {c} (cell side 2W)"})
    return ds


def _msd(scene: Scene, samples: xr.Dataset) -> xr.Dataset:
    from chaosfil.transport import msd

    return msd(samples, **scene.options.get("msd", {}))


def _poincare(scene: Scene, samples: xr.Dataset | None) -> xr.Dataset:
    from chaosfil.chaos import poincare_section

    ds = poincare_section(scene, **scene.options.get("poincare", {}))
    # in a scene's result the crossing variables are prefixed so that they cannot clash with the
    # trajectory's x, y, theta (poincare_section itself keeps the plain names); the per-member
    # status goes on the scene's member dim
    names = {v: f"section_{v}" for v in ds.data_vars if not v.startswith("section_")}
    names.update(member="crossing_member", member_status="section_status")
    ds = ds.rename(names).rename_dims(section_member="member")
    return ds.assign_coords(member=np.arange(ds.sizes["member"]))


def _lyapunov(scene: Scene, samples: xr.Dataset | None) -> xr.Dataset:
    from chaosfil.chaos import lyapunov_dataset

    return lyapunov_dataset(scene, **scene.options.get("lyapunov", {}))


#: Observables that need the sampled trajectories.
_NEEDS_SAMPLES = ("trajectory", "msd")
_DERIVED: dict[str, Callable[[Scene, Any], xr.Dataset]] = {
    "msd": _msd, "poincare": _poincare, "lyapunov": _lyapunov,
}


def run(scene: Scene, progress: bool = False) -> xr.Dataset:
    """Simulate ``scene`` and compute its observables.

    Returns
    -------
    xarray.Dataset
        With ``"trajectory"``: variables ``x, y, theta, status`` (and ``cell_x, cell_y`` for the
        cellular flow) on dims ``(member, time)``; other observables add their own variables and
        dims (see ``docs/scenes.md``). ``attrs`` hold the scene as TOML (``scene``), the
        tolerance, the model (method, nodes) and package versions.

    Raises
    ------
    ValueError
        Before anything is allocated, when what the run would store does not fit in memory
        (:meth:`Scene.check_memory`).
    """
    if not isinstance(scene, Scene):
        raise ValueError(f"run expects a chaosfil.Scene, got {type(scene).__name__}")
    scene.check_memory()
    samples = (sample_trajectories(scene, progress)
               if any(o in scene.observe for o in _NEEDS_SAMPLES) else None)
    parts = []
    if "trajectory" in scene.observe:
        parts.append(samples)
    for name in scene.observe:
        if name in _DERIVED:
            parts.append(_DERIVED[name](scene, samples))
    ds = xr.merge(parts, combine_attrs="drop_conflicts") if len(parts) > 1 else parts[0]
    ds.attrs.update(provenance())
    ds.attrs.update({"scene": scene.to_toml(), "tol": scene.tol,
                     "observe": ",".join(scene.observe)})
    return ds
