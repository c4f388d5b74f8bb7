"""Reconstruction jobs on folders: a row of views streamed through the row pass in bands,
with bounded memory, a resumable work store and, optionally, Dask workers.

:func:`run_row` is what ``lfcl reconstruct`` does for one row of views: plan from the range
(given, or estimated on a sample of rows read in one forward pass), then for every band of
image rows not finished yet (``resume``): read it (with context rows for the disparity
maps of a guided solve), solve it (here, or on a Dask worker: :mod:`lfcl.distributed`),
put its rows of every output view in the work store; finally write every output image
from the store (:mod:`lfcl.stream`).  The in-memory :func:`lfcl.reconstruct` is the same
row pass over arrays.
"""

from __future__ import annotations

import math
import shutil
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .api import (
    _parse_disparity,
    build_row_pass,
    check_luma_only,
    fitted_frames,
    frame_channels,
    plan_spectra,
    resolve_plan,
    solver_options,
)
from .epi import EPIPlan
from .io import ViewSource
from .options import Options
from .pipeline import RowPass, from_float, run_blocks, to_float
from .solvers import make_solver
from .stream import (
    WORK_DIR,
    BandReader,
    RollingReader,
    StoreColumns,
    WorkStore,
    band_rows,
    bands,
    current_rss_bytes,
    default_memory,
    peak_rss_bytes,
    sample_columns,
    sample_rows,
    write_from_store,
)

__all__ = ["RowJob", "GridJob", "run_row", "run_pass", "run_grid", "grid_sampler", "MAP_CONTEXT"]

MAP_CONTEXT = 8  # image rows above and below a band for the disparity matcher's windows


@dataclass
class RowJob:
    """What a row job did, for the manifest and the summary line."""

    plan: EPIPlan
    settings: Options
    disparity: tuple[float, float]
    disparity_source: str
    quality: str | None
    backend: str
    device: str
    rows_per_band: int
    bands: int
    bands_resumed: int
    seconds: float
    peak_rss: int
    memory_budget: int
    details: dict = field(default_factory=dict)


def run_row(files: Sequence[ViewSource], out_dir: Path, names: Sequence[str], rate: int, *, disparity=None,
            disparity_source: str = "given", backend: str | None = None, device: Any = None,
            memory: int | None = None, resume: bool = False, progress: bool = False, client=None,
            options: dict | None = None, key: dict | None = None, window: tuple[slice, slice] | None = None) -> RowJob:
    """Reconstruct the row of views in ``files`` into ``out_dir/names`` (see the module docstring).

    ``client``: a ``distributed.Client`` to solve the bands on (None: here).  ``key``:
    what identifies this job for ``resume`` (the CLI passes the input and its arguments).
    ``memory``: bytes the whole process may hold (None: :func:`lfcl.stream.default_memory`,
    a quarter of the available memory and at most 8 GB, as the CLI without ``--memory``).
    """
    from tqdm import tqdm

    job, store = run_pass(lambda: BandReader(files, window), out_dir / WORK_DIR, rate, disparity=disparity,
                          disparity_source=disparity_source, backend=backend, device=device, memory=memory,
                          resume=resume, progress=progress, client=client, options=options, key=key)
    wbar = tqdm(total=len(names), unit="view", desc="writing", file=sys.stderr, disable=not progress, leave=False)
    try:
        write_from_store(store, names, out_dir, progress=wbar)
    finally:
        wbar.close()
    store.remove()
    job.seconds = time.perf_counter() - job.details.pop("_start")
    job.peak_rss = peak_rss_bytes()
    return job


def run_pass(open_source, store_root: Path, rate: int, *, disparity=None, disparity_source: str = "given",
             backend: str | None = None, device: Any = None, memory: int | None = None, resume: bool = False,
             progress: bool = False, client=None, options: dict | None = None, key: dict | None = None,
             label: str = "lfcl") -> tuple[RowJob, WorkStore]:
    """One row pass: the views of ``open_source()`` (a :class:`BandReader` or
    :class:`StoreColumns`, opened anew for each forward read) in bands through the row pass,
    into a work store at ``store_root`` (returned; the caller writes images from it)."""
    from tqdm import tqdm

    start = time.perf_counter()
    memory = default_memory() if memory is None else memory
    settings = Options(**(options or {}))
    with open_source() as probe:
        h, w, c, dtype, n = probe.height, probe.width, probe.channels, probe.dtype, len(probe.files)
    check_luma_only(settings, c)
    drange = _parse_disparity(disparity)
    guided = settings.guide != "none"
    sample = sample_rows(open_source()) if drange is None or guided else None
    if drange is None:
        from .disparity import estimate_disparity

        assert sample is not None
        drange = estimate_disparity(sample)
        disparity_source = "estimated from the input views"
    requested = settings
    plan, settings, quality = resolve_plan(n, w, rate, drange, settings, guided)
    spectra = plan_spectra(plan, settings.frame, settings.frame_density, settings.dual)
    solver_opts = solver_options(settings)
    solver = make_solver(backend, device, plan, solver_opts, settings.precision) if client is None else None
    search = _search(drange)
    data_range = sigma = None
    norm: tuple[Any, Any] = (0.0, 1.0)
    if guided and sample is not None:
        from .guide import light_field_guide

        floats, norm, sample_maps = _sample_maps(sample, drange, settings)
        data_range = np.ptp(floats, axis=(0, 1, 2))
        # the render's sampler and the consistency scale, once for the light field (every band and worker alike)
        guide_options, sigma = light_field_guide(settings.guide_options, floats, sample_maps, data_range)
        settings = settings.replace(guide_options=guide_options)
        requested = requested.replace(guide_options=guide_options)
        del floats
    del sample

    fitted = settings.frame_fit in ("band", "window") and guided  # the scene's plan is then not solved with
    if solver is not None and hasattr(solver, "prepare") and not fitted:
        solver.prepare(spectra, guided)  # programs, filters and workspace now: they count against the budget
    planes = (solver.arrays_per_epi if solver is not None else 12) + 3
    stored = WorkStore.stored_rows(store_root) if resume else None
    rows = settings.rows_per_block or stored or band_rows(
        memory, n_in=n, n_out=max(plan.output_views, plan.dense_rows if guided else 0), width=w, channels=c,
        epi_pixels=plan.epi_height * plan.epi_width, planes_per_epi=planes, height=h, itemsize=dtype.itemsize,
        in_use=current_rss_bytes())
    all_bands = list(bands(h, rows))
    store_key = dict(key or {}, rows=rows, height=h, width=w, channels=c, dtype=dtype.str, views=plan.output_views,
                     disparity=list(drange), settings=settings.describe())
    store = WorkStore(store_root, plan.output_views, h, w, c, dtype, store_key)
    done = store.open(resume)
    todo = [b for b in all_bands if tuple(b) not in done]
    bar = tqdm(total=len(all_bands), initial=len(all_bands) - len(todo), unit="band", desc=label, file=sys.stderr,
               disable=not progress, leave=False)
    source = open_source()
    rolling = RollingReader(source)
    native: dict = {}  # (y0, y1) -> the inputs' rows in their dtype, pasted back bit-exact

    def load(y0: int, y1: int):
        context = MAP_CONTEXT if guided else 0
        block = rolling.get(y0 - context, y1 + context)
        top = y0 - max(0, y0 - context)
        rows_native = np.array(block[:, top : top + (y1 - y0)])
        native[(y0, y1)] = rows_native
        maps = None
        if guided:
            maps = _maps(to_float(np.array(block)), search, settings, norm)[:, top : top + (y1 - y0)]
        return to_float(rows_native), maps

    def save(y0: int, y1: int, band: np.ndarray) -> None:
        out = from_float(band, dtype)
        out[::rate] = native.pop((y0, y1))
        store.write_band(y0, y1, out)
        done.add((y0, y1))
        store.mark_done(done)
        bar.update(1)

    def build(plan_: EPIPlan, settings_: Options, solver_=None) -> RowPass:
        return build_row_pass(plan_, settings_, channels=c, guided=guided, data_range=data_range, sigma=sigma,
                              backend=backend, device=device, solver=solver_)

    row_pass: Any = None
    if client is None:
        row_pass = build_row_pass(plan, settings, channels=c, guided=guided, data_range=data_range, sigma=sigma,
                                  backend=backend, device=device, solver=solver, spectra=spectra)
    frames = None
    if fitted:
        frames = fitted_frames(drange, (plan, settings), n, w, rate, requested, guided, build, row_pass)
    details: dict = {"frame_channels": frame_channels(spectra), "_start": start}
    try:
        if todo:
            if client is None:
                details["solve_wait_seconds"] = round(run_blocks(frames or row_pass, todo, load, save), 3)
                details.update(solver.details() if solver is not None else {})
            else:
                from .distributed import solve_bands

                details.update(solve_bands(client, todo, load, save, plan=plan, settings=settings, channels=c,
                                           data_range=data_range, sigma=sigma, backend=backend, frames=frames))
            if frames is not None:
                details.update(frames.details())
    finally:
        source.close()
        bar.close()
    backend_name = solver.name if solver is not None else "dask"
    device_name = solver.device_name if solver is not None else details.get("device", "dask workers")
    job = RowJob(plan, settings, drange, disparity_source, quality, backend_name, device_name, rows,
                 len(all_bands), len(all_bands) - len(todo), time.perf_counter() - start, peak_rss_bytes(), memory,
                 details)
    return job, store


@dataclass
class GridJob:
    rows: list[RowJob]
    columns: list[RowJob]
    rates: tuple[int, int]
    seconds: float
    peak_rss: int
    memory_budget: int


def run_grid(files: Sequence[Sequence[ViewSource]], out_dir: Path, names: Sequence[Sequence[str]],
             rates: tuple[int, int], *, disparity=None, disparity_v=None, backend: str | None = None,
             device: Any = None, memory: int | None = None, resume: bool = False, progress: bool = False, client=None,
             options: dict | None = None, key: dict | None = None,
             window: tuple[slice, slice] | None = None, order: str = "rows") -> GridJob:
    """A grid of views, streamed: every captured row through the row pass into a work store,
    then every column of the dense rows (read from those stores as transposed bands) into a
    second one, then the images (rows first: TPAMI 2018 Fig. 6a; ``order="columns"``: the
    captured columns first, copied into stores and read transposed, then every dense row).
    Memory is bounded as for a row; each pass resumes on its own.  ``memory``: as for
    :func:`run_row`, one value for every pass."""

    start = time.perf_counter()
    memory = default_memory() if memory is None else memory
    ry, rx = rates
    settings = Options(**(options or {}))
    guide = settings.guide_options
    if settings.guide != "none" and "auto" in (guide.interpolation, guide.outer):  # one render for all passes
        interpolation, outer = grid_sampler(files, window, rates, disparity, disparity_v, settings)
        guide = guide.with_render(interpolation, outer)
        options = dict(options or {}, guide_options=guide)
    work = out_dir / WORK_DIR
    if order not in ("rows", "columns"):
        raise ValueError(f"a streamed grid runs order 'rows' or 'columns', got {order!r}")
    if order == "columns" and ry > 1 and rx > 1:  # with one rate of 1 the two orders are the same passes
        return _columns_first(files, out_dir, names, rates, disparity, disparity_v, start,
                              dict(backend=backend, device=device, memory=memory, resume=resume, progress=progress,
                                   client=client, options=options), key, window)
    r = len(files)
    row_jobs, row_stores = [], []
    for i in range(r):
        if rx > 1:
            job, store = run_pass(lambda i=i: BandReader(files[i], window), work / f"row_{i:03d}", rx,
                                  disparity=disparity, backend=backend, device=device, memory=memory, resume=resume,
                                  progress=progress, client=client, options=options,
                                  key=dict(key or {}, pass_=f"row {i}"), label=f"row {i + 1}/{r}")
            row_jobs.append(job)
        else:  # no horizontal interpolation: the captured row itself
            store = _copy_to_store(files[i], work / f"row_{i:03d}", window, resume)
        row_stores.append(store)
    cols = row_stores[0].views
    col_jobs, col_stores = [], []
    for j in range(cols):
        job, store = run_pass(lambda j=j: StoreColumns([(s, j) for s in row_stores]), work / f"col_{j:03d}", ry,
                              disparity=disparity_v, backend=backend, device=device, memory=memory, resume=resume,
                              progress=progress, client=client, options=options,
                              key=dict(key or {}, pass_=f"column {j}"), label=f"column {j + 1}/{cols}")
        col_jobs.append(job)
        col_stores.append(store)
    _write_grid(out_dir, [(store, [names[i][j] for i in range(len(names))]) for j, store in enumerate(col_stores)],
                True, row_stores + col_stores, progress)
    return GridJob(row_jobs, col_jobs, rates, time.perf_counter() - start, peak_rss_bytes(), memory)


def _write_grid(out_dir: Path, outputs: list[tuple[WorkStore, list[str]]], transposed: bool,
                stores: list[WorkStore], progress: bool) -> None:
    """Every output image from the last pass's stores (``transposed``: a column pass's), then
    every work store removed."""
    from tqdm import tqdm

    total = sum(len(names) for _, names in outputs)
    wbar = tqdm(total=total, unit="view", desc="writing", file=sys.stderr, disable=not progress, leave=False)
    try:
        for store, names in outputs:
            write_from_store(store, names, out_dir, progress=wbar, transposed=transposed)
    finally:
        wbar.close()
    for s in stores:
        s.remove()
    shutil.rmtree(out_dir / WORK_DIR, ignore_errors=True)


def _columns_first(files, out_dir: Path, names, rates: tuple[int, int], disparity, disparity_v, start: float,
                   common: dict, key: dict | None, window) -> GridJob:
    """:func:`run_grid` with the columns first: each captured column copied into a store,
    through the column pass (read transposed), then every dense row from those results."""

    ry, rx = rates
    work = out_dir / WORK_DIR
    r, c = len(files), len(files[0])
    captured = [_copy_to_store([files[i][j] for i in range(r)], work / f"captured_col_{j:03d}", window,
                               common["resume"]) for j in range(c)]
    col_jobs, col_stores = [], []
    for j in range(c):
        job, store = run_pass(lambda j=j: StoreColumns([(captured[j], i) for i in range(r)]), work / f"col_{j:03d}", ry,
                              disparity=disparity_v, key=dict(key or {}, pass_=f"column {j}", order="columns"),
                              label=f"column {j + 1}/{c}", **common)
        col_jobs.append(job)
        col_stores.append(store)
    dense_rows = col_stores[0].views
    row_jobs, row_stores = [], []
    for i in range(dense_rows):  # a column pass's store holds transposed images: read transposed back
        job, store = run_pass(lambda i=i: StoreColumns([(s, i) for s in col_stores]), work / f"row_{i:03d}", rx,
                              disparity=disparity, key=dict(key or {}, pass_=f"row {i}", order="columns"),
                              label=f"row {i + 1}/{dense_rows}", **common)
        row_jobs.append(job)
        row_stores.append(store)
    _write_grid(out_dir, [(store, list(names[i])) for i, store in enumerate(row_stores)], False,
                captured + col_stores + row_stores, common["progress"])
    return GridJob(row_jobs, col_jobs, rates, time.perf_counter() - start, peak_rss_bytes(), common["memory"])


def _copy_to_store(files: Sequence[ViewSource], root: Path, window, resume: bool) -> WorkStore:
    """The captured views of a row into a work store as they are (a grid with no horizontal rate)."""
    with BandReader(files, window) as reader:
        store = WorkStore(root, len(files), reader.height, reader.width, reader.channels, reader.dtype,
                          {"copy": [str(f) for f in files]})
        done = store.open(resume)
        for y0, y1 in bands(reader.height, 64):
            band = reader.read(y0, y1)
            if (y0, y1) not in done:
                store.write_band(y0, y1, band)
                done.add((y0, y1))
        store.mark_done(done)
    return store


def _search(drange: tuple[float, float]) -> int:
    """The matcher's search radius for a range: whole px beyond its extremes, plus 2."""
    return int(math.ceil(max(abs(drange[0]), abs(drange[1])))) + 2


def _sample_maps(sample: np.ndarray, drange: tuple[float, float], settings: Options):
    """A sample of rows as floats, the matcher's channel scaling (lo, span) every band of the
    pass shares, and the sample's maps."""
    floats = to_float(sample)
    lo = floats.min(axis=(0, 1, 2))
    span = np.ptp(floats, axis=(0, 1, 2))
    norm = (lo, np.where(span > 0, span, 1.0))
    return floats, norm, _maps(floats, _search(drange), settings, norm)


def grid_sampler(files: Sequence[Sequence[ViewSource]], window, rates: tuple[int, int], disparity, disparity_v,
                 settings: Options) -> tuple[str, bool]:
    """The render sampler and outer-view choice of a streamed grid, one for every pass (as
    :func:`lfcl.grid.grid_render` in memory): leave-one-out on the samples of every
    captured row (when there is a horizontal rate) and every captured column (vertical),
    each range given or estimated from its sample as its pass does, errors summed."""
    from .baselines import choose_render_for
    from .disparity import estimate_disparity

    ry, rx = rates
    samples = ([(lambda i=i: sample_rows(BandReader(files[i], window)), disparity)
                for i in range(len(files)) if rx > 1 and len(files[i]) >= 3] +
               [(lambda j=j: sample_columns(BandReader([row[j] for row in files], window)), disparity_v)
                for j in range(len(files[0])) if ry > 1 and len(files) >= 3])

    def lines():
        for read, given in samples:
            sample = read()
            floats, _, maps = _sample_maps(sample, _parse_disparity(given) or estimate_disparity(sample), settings)
            yield floats, maps

    return choose_render_for(lines())


def _maps(floats: np.ndarray, search: int, settings: Options, norm) -> np.ndarray:
    """lfcl's per-view maps for the guide, each channel on its own range (``norm`` = (lo,
    span) per channel, from the sample, the same for every band)."""
    from .disparity import disparity_maps

    return disparity_maps((floats - norm[0]) / norm[1], max_disparity=search,
                          refine=settings.guide_options.refine_maps,
                          matcher=settings.guide_options.matcher).astype(np.float32)
