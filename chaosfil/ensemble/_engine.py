"""Running chunks (in-process or on Dask) and assembling them into one ``xarray.Dataset``."""

from __future__ import annotations

import os
import socket
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from chaosfil._progress import progress_bar
from chaosfil.ensemble._plan import Chunk, as_scene_list, plan_chunks, varying_fields
from chaosfil.ensemble._store import Store
from chaosfil.results import provenance
from chaosfil.runner import run
from chaosfil.scene import Scene

__all__ = ["run_ensemble", "open_ensemble", "compute_chunk"]

#: Ensemble aggregates (no ``member`` dim) that chunks cannot simply share; recomputed from the
#: assembled per-member variables. Any other non-member variable must agree between chunks.
_AGGREGATES: dict[str, Callable[[xr.Dataset], xr.DataArray]] = {
    "msd_mean": lambda ds: ds["msd"].mean("member", skipna=True),
    "n_members": lambda ds: ds["msd"].count("member"),
}
#: Chunk attrs that describe one computation (who, when, how long), not the result.
_RUN_ATTRS = ("chunk_pid", "chunk_host", "chunk_seconds", "created_utc")


def compute_chunk(parent: dict[str, Any], states: np.ndarray, start: int) -> xr.Dataset:
    """Run members ``start, start + 1, ...`` of the scene ``parent`` (a ``Scene.to_dict()``)
    from their explicit initial ``states (m, 3)``; ``member`` holds the global indices.

    This is the unit of work shipped to Dask workers (plain dict and array in, Dataset out).

    Notes
    -----
    Units as for :func:`chaosfil.run` (L, rad, L/U0); docs/ensembles.md ("The engine").

    Examples
    --------
    A chunk's members are the scene's members with the same global indices:

    >>> import numpy as np
    >>> import chaosfil as cf
    >>> from chaosfil.ensemble import compute_chunk
    >>> scene = cf.Scene(cf.CellularFlow(0.7), ic=cf.RandomIC(4, seed=1), t_end=2.0, dt_sample=1.0)
    >>> part = compute_chunk(scene.to_dict(), scene.initial_states()[2:4], start=2)
    >>> part.member.values.tolist(), bool(np.allclose(part.x, cf.run(scene).x[2:4]))
    ([2, 3], True)
    """
    t0 = time.perf_counter()
    scene = Scene.from_dict(parent)
    ds = run(scene.replace(ic=np.asarray(states, dtype=float)))
    ds = ds.assign_coords(
        member=("member", start + np.arange(ds.sizes["member"]), ds["member"].attrs)
    )
    ds.attrs.update(
        {
            "scene": scene.to_toml(),
            "member_start": int(start),
            "member_stop": int(start + ds.sizes["member"]),
            "chunk_pid": os.getpid(),
            "chunk_host": socket.gethostname(),
            "chunk_seconds": time.perf_counter() - t0,
        }
    )
    return ds


def _run_in_process(
    todo: list[Chunk],
    job: Callable[[Chunk], tuple[Any, ...]],
    finish: Callable[[Chunk, xr.Dataset], None],
    progress: bool,
) -> None:
    with progress_bar(len(todo), "ensemble chunks", progress) as bar:
        for c in todo:
            finish(c, compute_chunk(*job(c)))
            bar.update(1)


def _run_dask(
    todo: list[Chunk],
    job: Callable[[Chunk], tuple[Any, ...]],
    finish: Callable[[Chunk, xr.Dataset], None],
    client: Any,
    progress: bool,
    token: str,
) -> None:
    from distributed import as_completed

    futures = {}
    for c in todo:
        fut = client.submit(compute_chunk, *job(c), key=f"chaosfil-{token}-{c.name}", pure=False)
        futures[fut] = c
    desc = f"ensemble chunks on {client.scheduler.address}"
    with progress_bar(len(todo), desc, progress) as bar:
        for fut in as_completed(futures):
            finish(futures[fut], fut.result())
            fut.release()
            bar.update(1)


def run_ensemble(
    scenes: Scene | Sequence[Scene],
    store: str | Path | None = None,
    chunk_size: int = 256,
    client: Any = None,
    progress: bool = True,
    lazy: bool = False,
) -> xr.Dataset:
    """Run the members of one scene, or of a sweep of scenes, in chunks with checkpoints.

    Parameters
    ----------
    scenes
        A :class:`~chaosfil.scene.Scene` or a non-empty list of them (see :func:`sweep`).
    store
        Directory of the checkpointed store (created if absent). A store holding finished
        chunks of the same scenes and ``chunk_size`` is resumed: only missing chunks run. A
        store made for other scenes is refused (``ValueError``). ``None``: no checkpoints.
    chunk_size
        Members per chunk (>= 1). Chunk ``j`` of a scene holds members
        ``[j chunk_size, (j+1) chunk_size)``, with initial states sliced from the parent
        scene's :meth:`~Scene.initial_states`, so results do not depend on the number of
        workers or on the order chunks finish. Multiples of 8 fill the SIMD batches.
    client
        ``None``: chunks run one after another in this process (each already uses both cores:
        the rigid integrator and the flexible solver run members on a 2-thread pool). A
        ``dask.distributed.Client``: chunks are submitted as tasks and written to the store
        by this process as they finish (workers need no shared file system).
    progress
        A tqdm bar over chunks (for Dask, over finished tasks; the Dask dashboard at
        ``client.dashboard_link`` shows the cluster).
    lazy
        Assemble with ``xarray.open_mfdataset`` (dask arrays) instead of loading everything;
        needs ``store``.

    Returns
    -------
    xarray.Dataset
        The variables of :func:`chaosfil.run` concatenated along ``member`` (global indices);
        for a list of scenes, a leading ``scene`` dim with coords ``scene`` (index),
        ``scene_toml`` and one coord per scalar field that varies (e.g. ``gamma``). attrs:
        ``scene`` (TOML, single scene), ``chunk_size``, ``n_chunks``, ``steps`` and versions.

    Notes
    -----
    Units as for :func:`chaosfil.run` (L, rad, L/U0); the store layout and resumption rules are
    docs/ensembles.md.

    Examples
    --------
    Two gammas, six members each, in chunks of four, checkpointed in a store:

    >>> import os, tempfile
    >>> import chaosfil as cf
    >>> base = cf.Scene(cf.CellularFlow(0.7), ic=cf.RandomIC(6, seed=1), t_end=3.0,
    ...                 dt_sample=1.0, tol=1e-8)
    >>> store = os.path.join(tempfile.mkdtemp(), "store")
    >>> ds = cf.run_ensemble(cf.sweep(base, gamma=[0.7, 1.4]), store, chunk_size=4, progress=False)
    >>> ds.x.dims, ds.x.shape, ds.gamma.values.tolist()
    (('scene', 'member', 'time'), (2, 6, 4), [0.7, 1.4])
    >>> again = cf.run_ensemble(cf.sweep(base, gamma=[0.7, 1.4]), store, chunk_size=4,
    ...                         progress=False)          # resumes: nothing left to compute
    >>> bool((again.x == ds.x).all())
    True
    """
    scene_list, is_sweep = as_scene_list(scenes)
    chunks = plan_chunks(scene_list, chunk_size)
    if lazy and store is None:
        raise ValueError("lazy=True needs a store (the chunks are opened from its files)")
    st = Store(store, scene_list, chunk_size, chunks, is_sweep) if store is not None else None
    todo = st.pending() if st is not None else chunks
    parents = [s.to_dict() for s in scene_list]
    states: dict[int, np.ndarray] = {}
    memory: dict[str, xr.Dataset] = {}

    def job(c: Chunk) -> tuple[dict[str, Any], np.ndarray, int]:
        if c.scene not in states:
            states[c.scene] = scene_list[c.scene].initial_states()
        if st is not None:
            st.log("start", c, where="dask" if client is not None else "process")
        return parents[c.scene], states[c.scene][c.start : c.stop], c.start

    def finish(c: Chunk, ds: xr.Dataset) -> None:
        if st is None:
            memory[c.name] = ds
            return
        st.write(c, ds)
        st.log("done", c, seconds=ds.attrs.get("chunk_seconds"), computed_by=ds.attrs["chunk_pid"])

    if todo:
        if client is None:
            _run_in_process(todo, job, finish, progress)
        else:
            import hashlib

            token = hashlib.sha1("".join(s.to_toml() for s in scene_list).encode()).hexdigest()
            _run_dask(todo, job, finish, client, progress, token[:12])
    if st is not None:
        return open_ensemble(st.path, lazy=lazy, sweep=is_sweep)
    return _assemble(
        scene_list, chunks, lambda c: memory[c.name], is_sweep, {"chunk_size": int(chunk_size)}
    )


# ----------------------------------------------------------------------------- assembly
def _member_part(ds: xr.Dataset) -> xr.Dataset:
    """The per-member variables of a chunk (the rest is recomputed or checked)."""
    drop = [v for v in ds.data_vars if "member" not in ds[v].dims]
    return ds.drop_vars(drop)


def _combine_scene(parts: list[xr.Dataset], lazy_paths: list[Path] | None) -> xr.Dataset:
    first = parts[0]
    if lazy_paths is not None:
        ds = xr.open_mfdataset(
            lazy_paths,
            combine="nested",
            concat_dim="member",
            data_vars="minimal",
            coords="minimal",
            compat="override",
            preprocess=_member_part,
            combine_attrs="override",
        )
    else:
        ds = xr.concat(
            [_member_part(p) for p in parts],
            dim="member",
            data_vars="minimal",
            coords="minimal",
            compat="override",
            combine_attrs="override",
        )
    for v in first.data_vars:
        if "member" in first[v].dims:
            continue
        if v in _AGGREGATES:
            ds[v] = _AGGREGATES[v](ds)
            ds[v].attrs.update(first[v].attrs)
        elif all(p[v].equals(first[v]) for p in parts[1:]):
            ds[v] = first[v]
        else:
            raise ValueError(
                f"variable {v!r} has no member dim and differs between chunks; "
                "add it to chaosfil.ensemble._engine._AGGREGATES"
            )
    attrs = {
        k: v
        for k, v in first.attrs.items()
        if k not in _RUN_ATTRS and k not in ("member_start", "member_stop")
    }
    if "steps" in first.attrs:
        attrs["steps"] = int(sum(int(p.attrs.get("steps", 0)) for p in parts))
    attrs["chunk_seconds_total"] = float(
        sum(float(p.attrs.get("chunk_seconds", 0.0)) for p in parts)
    )
    ds.attrs = attrs
    return ds


def _assemble(
    scenes: list[Scene],
    chunks: list[Chunk],
    get: Callable[[Chunk], xr.Dataset],
    is_sweep: bool,
    attrs: dict[str, Any],
    paths: Callable[[Chunk], Path] | None = None,
) -> xr.Dataset:
    per_scene = []
    for i in range(len(scenes)):
        mine = sorted((c for c in chunks if c.scene == i), key=lambda c: c.start)
        parts = [get(c) for c in mine]
        lazy_paths = [paths(c) for c in mine] if paths is not None else None
        per_scene.append(_combine_scene(parts, lazy_paths))
    if not is_sweep:
        ds = per_scene[0]
    else:
        ds = xr.concat(
            [p.drop_attrs() for p in per_scene], dim="scene", join="outer", combine_attrs="drop"
        )
        coords: dict[str, Any] = {
            "scene": ("scene", np.arange(len(scenes)), {"long_name": "scene index"}),
            "scene_toml": ("scene", [s.to_toml() for s in scenes], {"long_name": "scene"}),
        }
        for k, v in varying_fields(scenes).items():
            coords[k] = ("scene", v, {"long_name": f"scene field {k}"})
        ds = ds.assign_coords(coords)
        keep = {
            k: v
            for k, v in per_scene[0].attrs.items()
            if k.startswith("version_") or k in ("python", "platform")
        }
        ds.attrs = {
            **keep,
            "steps": int(sum(p.attrs.get("steps", 0) for p in per_scene)),
            "chunk_seconds_total": float(sum(p.attrs["chunk_seconds_total"] for p in per_scene)),
        }
    ds.attrs.update(attrs)
    ds.attrs["n_chunks"] = len(chunks)
    ds.attrs.setdefault("version_chaosfil", provenance()["version_chaosfil"])
    return ds


def open_ensemble(store: str | Path, lazy: bool = False, sweep: bool | None = None) -> xr.Dataset:
    """Assemble a finished store into one Dataset (as returned by :func:`run_ensemble`).

    ``sweep``: give the result a ``scene`` dim (default: as the store was created, i.e. for a
    list of scenes). ``lazy=True`` opens the chunk files with ``xarray.open_mfdataset`` (dask
    arrays, nothing loaded); otherwise everything is read into memory. Raises ``ValueError``
    naming the missing chunks if the store is not finished (resume it with
    :func:`run_ensemble`).

    Notes
    -----
    Units as for :func:`chaosfil.run` (L, rad, L/U0); docs/ensembles.md.

    Examples
    --------
    >>> import os, tempfile
    >>> import chaosfil as cf
    >>> scene = cf.Scene(cf.CellularFlow(0.7), ic=cf.RandomIC(5, seed=1), t_end=2.0, dt_sample=1.0)
    >>> store = os.path.join(tempfile.mkdtemp(), "store")
    >>> ds = cf.run_ensemble(scene, store, chunk_size=2, progress=False)
    >>> opened = cf.open_ensemble(store)
    >>> opened.x.shape, bool((opened.x == ds.x).all())
    ((5, 3), True)
    """
    import json

    path = Path(store)
    mpath = path / "manifest.json"
    if not mpath.exists():
        raise ValueError(f"store {path} has no manifest.json: not a chaosfil ensemble store")
    man = json.loads(mpath.read_text())
    scenes = [Scene.from_toml(t) for t in man["scenes"]]
    chunks = [Chunk(*c) for c in man["chunks"]]
    chunk_dir = path / "chunks"
    missing = [c.name for c in chunks if not (chunk_dir / f"{c.name}.nc").exists()]
    if missing:
        raise ValueError(
            f"store {path} is unfinished: {len(missing)} of {len(chunks)} chunks "
            f"missing (first: {missing[:3]}); resume it with run_ensemble"
        )
    from chaosfil.results import read_netcdf

    def file(c: Chunk) -> Path:
        return chunk_dir / f"{c.name}.nc"

    def get(c: Chunk) -> xr.Dataset:
        if lazy:
            return xr.open_dataset(file(c))
        return read_netcdf(file(c))

    is_sweep = bool(man.get("is_sweep", len(scenes) > 1)) if sweep is None else bool(sweep)
    return _assemble(
        scenes,
        chunks,
        get,
        is_sweep,
        {"chunk_size": man["chunk_size"], "store": str(path)},
        paths=file if lazy else None,
    )
