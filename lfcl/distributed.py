"""Many processes, GPUs and machines through Dask distributed.

Tasks are bands of image rows: the client reads a band (with the context rows of its
disparity maps), submits it, and a worker runs the row pass on it with its own device and
returns the band of every output view; the client writes it into the work store
(:mod:`lfcl.stream`), which takes bands in any order.  At most ``window`` bands are in flight
(``as_completed``), so the client's memory stays bounded whatever the light field's size.
A worker that dies mid-task is Dask's to handle: the task is retried elsewhere
(``retries``), and since a band's result depends on nothing but the band, the output is
complete and identical to a single-process run.

Workers: one thread each (a pyopencl context cannot be pickled and kernels shared in a
context are not thread-safe), processes started by spawning (no OpenCL after fork).
:class:`LfclWorker` (a ``WorkerPlugin``) gives each worker its device from its environment
(``LFCL_DEVICE``: anything ``--device`` takes; PoCL workers get ``POCL_MAX_PTHREAD_COUNT``
so N workers do not oversubscribe the cores) and builds the row pass once per plan.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .bandframes import plan_key, solver_key
from .pipeline import ensemble_details
from .windowframes import KEEP

__all__ = ["local_cluster", "connect", "LfclWorker", "solve_bands", "solve_band"]

_ROW_PASSES: dict = {}  # per worker process: plan key -> RowPass, oldest first (at most windowframes.KEEP)


def local_cluster(workers: int, *, threads_per_pocl_worker: int | None = None, device: str | None = None):
    """A ``LocalCluster`` of ``workers`` spawned processes, one thread each; PoCL gets
    cores / workers threads per worker."""
    import multiprocessing

    import dask
    from distributed import Client, LocalCluster

    cores = os.cpu_count() or 1
    threads = threads_per_pocl_worker or max(1, cores // max(1, workers))
    env = {"POCL_MAX_PTHREAD_COUNT": str(threads), "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    for name in ("POCL_CACHE_DIR", "LFCL_CACHE_DIR", "PYOPENCL_CTX"):
        if name in os.environ:
            env[name] = os.environ[name]
    if device:
        env["LFCL_DEVICE"] = device
    multiprocessing.set_start_method("spawn", force=True)
    with dask.config.set({"distributed.worker.daemon": False}):
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, env=env,
                               dashboard_address=None)
    client = Client(cluster)
    client.register_plugin(LfclWorker())
    return client


def connect(address: str):
    """A client for a running cluster (``dask scheduler`` + ``dask worker --nthreads 1 ...``)."""
    from distributed import Client

    client = Client(address)
    client.register_plugin(LfclWorker())
    return client


try:  # the plugin base class, when distributed is installed
    from distributed.diagnostics.plugin import WorkerPlugin as _WorkerPlugin
except ImportError:  # pragma: no cover - distributed is optional for the library
    _WorkerPlugin = object  # type: ignore[assignment,misc]


class LfclWorker(_WorkerPlugin):
    """Per worker: its OpenCL queue (``LFCL_DEVICE``, else lfcl's default), made once."""

    name = "lfcl"

    def setup(self, worker) -> None:
        worker.lfcl_device = os.environ.get("LFCL_DEVICE") or None
        try:
            from .device import device_label, get_queue

            queue = get_queue(worker.lfcl_device)
            worker.lfcl_device_label = device_label(queue.device)
        except Exception as exc:  # no OpenCL here: the NumPy backend is used
            worker.lfcl_device_label = f"host CPU (NumPy; no OpenCL: {exc})"


def _row_pass(plan, settings, channels: int, data_range, sigma, backend: str | None):
    """The row pass for a plan, built once per worker process (programs, spectra, solver);
    plans that differ only in their range and shears (windows of one J) share a solver."""
    key = plan_key(plan, settings) + (channels, None if data_range is None else tuple(np.ravel(data_range)), sigma,
                                      backend)
    if key not in _ROW_PASSES:
        from .api import build_row_pass

        shared = solver_key(key)
        solver = next((p.solver for k, p in _ROW_PASSES.items() if solver_key(k) == shared), None)
        while len(_ROW_PASSES) >= KEEP:  # a few plans at a time: device memory stays bounded
            _ROW_PASSES.pop(next(iter(_ROW_PASSES)))
        _ROW_PASSES[key] = build_row_pass(plan, settings, channels=channels, guided=settings.guided,
                                          data_range=data_range, sigma=sigma, backend=backend,
                                          device=os.environ.get("LFCL_DEVICE") or None, solver=solver)
    return _ROW_PASSES[key]


def solve_band(y0: int, y1: int, floats: np.ndarray, maps, plan, settings, channels: int, data_range, sigma,
               backend: str | None = None) -> tuple[int, int, np.ndarray, dict]:
    """A worker's task: the band's output views (float32) and where and how long it took;
    ``plan`` is the band's plan or its :class:`lfcl.windowframes.Windows`."""
    t0 = time.perf_counter()
    from .windowframes import WindowedPass, Windows

    row_pass: Any
    if isinstance(plan, Windows):  # frames fitted per window: one row pass per window, blended here
        row_pass = WindowedPass(plan, [_row_pass(p, s, channels, data_range, sigma, backend) for p, s in plan.members])
        device = row_pass.passes[0].solver.device_name
    else:
        row_pass = _row_pass(plan, settings, channels, data_range, sigma, backend)
        device = row_pass.solver.device_name
    members = list({id(p): p for p in getattr(row_pass, "passes", [row_pass])}.values())  # windows may share one

    def counts() -> tuple[int, int]:
        return sum(p.ensemble_blocks for p in members), sum(p.ensemble_strayed for p in members)

    before = counts()
    block = row_pass.prepare(y0, y1, floats, maps)
    band = row_pass.finish(block, row_pass.solve(block))
    after = counts()
    info = {"seconds": time.perf_counter() - t0, "pid": os.getpid(), "device": device,
            "ensemble": (after[0] - before[0], after[1] - before[1])}  # this band's, for the manifest
    return y0, y1, band.astype(np.float32), info


def solve_bands(client, todo: Sequence[tuple[int, int]], load: Callable, save: Callable, *, plan, settings,
                channels: int, data_range, sigma, window: int | None = None, retries: int = 3,
                backend: str | None = None, frames=None) -> dict[str, Any]:
    """Solve ``todo`` bands on the cluster: ``load(y0, y1)`` gives (floats, maps), ``save(y0,
    y1, band)`` takes each result as it arrives; ``frames`` (a :class:`lfcl.bandframes.BandFrames` or
    :class:`lfcl.windowframes.WindowFrames`) fits each band's plan (or windows) here, before it
    is sent.  Returns the time split (read, transfer and wait, solve on the workers, write) and
    the workers' ensemble counts (:func:`lfcl.pipeline.ensemble_details`) for the manifest."""
    from distributed import as_completed

    workers = max(1, len(client.scheduler_info().get("workers", {})))
    window = window or 2 * workers
    pending = list(todo)
    futures = as_completed()
    split: dict[str, Any] = {"read_seconds": 0.0, "write_seconds": 0.0, "worker_solve_seconds": 0.0, "bands_on": {}}
    ensemble = [0, 0]  # blocks an ensemble solved, and those where best's stray rule fired
    start = time.perf_counter()

    def submit() -> None:
        y0, y1 = pending.pop(0)
        t0 = time.perf_counter()
        floats, maps = load(y0, y1)
        split["read_seconds"] += time.perf_counter() - t0
        choice = frames.fit_band(maps) if frames is not None else (plan, settings)
        plan_, settings_ = choice if isinstance(choice, tuple) else (choice, settings)  # a band's plan, or Windows
        futures.add(client.submit(solve_band, y0, y1, floats, maps, plan_, settings_, channels, data_range, sigma,
                                  backend, retries=retries, pure=False))

    for _ in range(min(window, len(pending))):
        submit()
    for future in futures:
        y0, y1, band, info = future.result()
        future.release()
        split["worker_solve_seconds"] += info["seconds"]
        split["device"] = info["device"]
        split["bands_on"][str(info["pid"])] = split["bands_on"].get(str(info["pid"]), 0) + 1
        ensemble = [a + b for a, b in zip(ensemble, info["ensemble"])]
        t0 = time.perf_counter()
        save(y0, y1, band)
        split["write_seconds"] += time.perf_counter() - t0
        if pending:
            submit()
    split["wall_seconds"] = time.perf_counter() - start
    split["workers"] = workers
    split.update(ensemble_details(*ensemble))
    return {k: (round(v, 3) if isinstance(v, float) else v) for k, v in split.items()}
