"""The Python API: reconstruct the dense row of views from a few captured ones.

``reconstruct`` takes views as an array (n, H, W) or (n, H, W, C) and returns the
(n - 1) * rate + 1 views of the dense row in the input's dtype, with the captured views
unchanged.  Image rows are processed in blocks (each block is b * C EPIs) so memory stays
bounded whatever the image size; the solver backend ("numpy" reference or "opencl"
engine) does the sparse inpainting of each block.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Union

import numpy as np

from .epi import EPIPlan, plan_epis, sample_rows
from .presets import DEFAULT_QUALITY, QUALITIES, preset_iterations
from .reference import SolverOptions
from .shearlets import frame_spectra

__all__ = ["reconstruct", "reconstruct_with_info", "Reconstruction", "prepare_views", "METHODS"]

METHODS = ("dore", "iht")

DisparityArg = Union[None, float, Sequence[float]]


@dataclass
class Reconstruction:
    """The dense row and how it was made."""

    views: np.ndarray
    plan: EPIPlan
    disparity: tuple[float, float]
    disparity_source: str
    options: SolverOptions
    quality: str | None  # the preset that set the iterations (None: given explicitly)
    precision: str
    backend: str
    device: str
    seconds: float
    details: dict = field(default_factory=dict)


def prepare_views(views: Any) -> np.ndarray:
    """Validate the input views and return them as (n, H, W, C)."""
    arr = np.asarray(views)
    if arr.ndim == 3:
        arr = arr[..., None]
    if arr.ndim != 4:
        raise ValueError(f"views must be an array (n, H, W) or (n, H, W, C), got shape {arr.shape}")
    if arr.shape[0] < 2:
        raise ValueError(f"need at least 2 views, got {arr.shape[0]}")
    if min(arr.shape[1:3]) < 1:
        raise ValueError(f"views have an empty image size {arr.shape[1:3]}")
    if arr.dtype.kind not in "uif" or arr.dtype == np.bool_:
        raise ValueError(f"views must be numeric (uint8, uint16, float), got {arr.dtype}")
    if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(f"views contain NaN/Inf (first at view {bad[0]}, row {bad[1]}, column {bad[2]})")
    return arr


# BT.601 full-range luma/chroma (an orthogonal-enough basis that Y carries most of the detail)
_RGB_TO_YCC = np.array([[0.299, 0.587, 0.114], [-0.168736, -0.331264, 0.5], [0.5, -0.418688, -0.081312]],
                       dtype=np.float32)
_YCC_TO_RGB = np.linalg.inv(_RGB_TO_YCC.astype(np.float64)).astype(np.float32)


def _to_float(views: np.ndarray) -> np.ndarray:
    if views.dtype.kind in "ui":
        peak = np.iinfo(views.dtype).max
        return views.astype(np.float32) / np.float32(peak)
    return views.astype(np.float32)


def _from_float(x: np.ndarray, dtype: np.dtype) -> np.ndarray:
    if dtype.kind in "ui":
        info = np.iinfo(dtype)
        return np.clip(np.rint(x * np.float64(info.max)), info.min, info.max).astype(dtype)
    return x.astype(dtype)


def _parse_disparity(disparity: DisparityArg) -> tuple[float, float] | None:
    if disparity is None:
        return None
    if isinstance(disparity, (int, float, np.integer, np.floating)):
        d = float(disparity)
        return d, d
    values = [float(v) for v in disparity]
    if len(values) != 2:
        raise ValueError(f"disparity must be (dmin, dmax), got {disparity!r}")
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"disparity must be finite, got {disparity!r}")
    if values[0] > values[1]:
        raise ValueError(f"disparity (dmin, dmax) = {tuple(values)} is reversed: dmin must be <= dmax")
    return values[0], values[1]


def _rows_per_block(plan: EPIPlan, channels: int, budget_bytes: float, arrays_per_epi: int) -> int:
    per_epi = plan.epi_height * plan.epi_width * 4 * arrays_per_epi
    return max(1, int(budget_bytes // (per_epi * channels)))


def reconstruct_with_info(
    views: Any,
    rate: int,
    *,
    disparity: DisparityArg = None,
    backend: str | None = None,
    device: Any = None,
    method: str = "dore",
    quality: str = DEFAULT_QUALITY,
    iterations: int | None = None,
    precision: str = "float32",
    progress: bool = False,
    lambda_max: float = 2.0,
    lambda_min: float = 0.02,
    schedule: str = "linear",
    tolerance: float = 0.0,
    init: str = "interp",
    shear: str = "cubic",
    fft_size: str = "smooth",
    scales: int | None = None,
    dense_step: int | None = None,
    min_height: int | None = None,
    rows_per_block: int | None = None,
    memory_budget: float = 512e6,
    dual: str = "stabilised",
    luma_only: bool = False,
    guide: str | None = None,
    disparity_maps: np.ndarray | None = None,
    guide_options: Any | None = None,
) -> Reconstruction:
    """Like :func:`reconstruct` but also returns the plan, disparity, device and timing."""
    start = time.perf_counter()
    arr = prepare_views(views)
    if int(rate) != rate or rate < 1:
        raise ValueError(f"rate must be an integer >= 1, got {rate!r}")
    rate = int(rate)
    if precision not in ("float32", "float64"):
        raise ValueError(f"precision must be 'float32' or 'float64', got {precision!r}")
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if quality not in QUALITIES:
        raise ValueError(f"quality must be one of {', '.join(QUALITIES)}, got {quality!r}")
    drange = _parse_disparity(disparity)
    source = "given"
    if drange is None:
        from .disparity import estimate_disparity

        drange = estimate_disparity(arr)
        source = "estimated"
    n, h, w, c = arr.shape
    plan = plan_epis(
        n, w, rate, drange[0], drange[1], scales=scales, dense_step=dense_step, fft_size=fft_size,
        min_height=min_height, shear=shear,
    )
    preset = None if iterations is not None else quality
    options = SolverOptions(
        method=method,
        iterations=int(iterations if iterations is not None else preset_iterations(quality, method, plan.scales)),
        lambda_max=lambda_max,
        lambda_min=lambda_min,
        schedule=schedule,
        tolerance=tolerance,
        init=init,
    )
    solver = _make_solver(backend, device, plan, options, precision)
    if rate == 1:
        elapsed = time.perf_counter() - start
        return Reconstruction(arr.copy(), plan, drange, source, options, preset, precision, solver.name,
                              solver.device_name, elapsed)

    floats = _to_float(arr)
    if luma_only and c != 3:
        raise ValueError(f"luma_only needs RGB views (3 channels), got {c}")
    if luma_only:  # solve in Y Cb Cr: Y with the full iterations, Cb and Cr with a fifth
        floats = floats @ _RGB_TO_YCC.T
    if dual not in ("stabilised", "authors"):
        raise ValueError(f"dual must be 'stabilised' or 'authors', got {dual!r}")
    spectra = frame_spectra(plan.scales, (plan.epi_height, plan.epi_width), dual == "stabilised")
    pre = plan.pre_shear_positions()
    post = plan.post_shear_positions()
    if guide not in (None, "none", "dibr"):
        raise ValueError(f"guide must be 'dibr' or None, got {guide!r}")
    guided = guide == "dibr" or disparity_maps is not None
    if guided:
        from .guide import GuideOptions, render_dense

        gopts = guide_options or GuideOptions()
        if disparity_maps is None:
            from .disparity import disparity_maps as estimate_maps

            search = int(math.ceil(max(abs(drange[0]), abs(drange[1])))) + 2
            maps = estimate_maps(arr, max_disparity=search).astype(np.float32)
        else:
            maps = np.asarray(disparity_maps, dtype=np.float32)
            if maps.shape != (n, h, w):
                raise ValueError(f"disparity_maps must have shape {(n, h, w)} (one map per view), got {maps.shape}")
        data_range = float(floats.max() - floats.min()) or 1.0
        dense_pos = plan.dense_shear_positions()
    out = np.empty((plan.output_views, h, w, c), dtype=arr.dtype)
    block = rows_per_block or _rows_per_block(plan, c, memory_budget, solver.arrays_per_epi)
    block = max(1, min(block, h))
    bar = _progress_bar(h, progress, f"lfcl {solver.name}")

    def prepare(y0: int, y1: int):
        """Image rows y0:y1 -> normalised, pre-sheared, padded EPIs (b * c of them)."""
        rows = floats[:, y0:y1].transpose(1, 3, 0, 2).reshape((y1 - y0) * c, n, w)
        sheared = sample_rows(rows, pre, plan.shear)
        lo = sheared.min(axis=(1, 2))[:, None, None]
        hi = sheared.max(axis=(1, 2))[:, None, None]
        span = np.where(hi > lo, hi - lo, 1.0).astype(np.float32)
        data = np.zeros((len(rows), plan.epi_height, plan.epi_width), dtype=np.float32)
        data[:, plan.known_rows] = (sheared - lo) / span
        if not guided:
            return rows, (data, None), lo, hi, span
        values, conf = render_dense(floats[:, y0:y1], maps[:, y0:y1], plan.dense_step, gopts, data_range)
        nd = plan.dense_rows
        vrows = values.transpose(1, 3, 0, 2).reshape((y1 - y0) * c, nd, w)
        crows = np.repeat(conf.transpose(1, 0, 2)[:, None], c, axis=1).reshape((y1 - y0) * c, nd, w)
        gv = np.empty_like(data)
        gw = np.zeros_like(data)
        band = slice(plan.top, plan.top + nd)
        gv[:, band] = (sample_rows(vrows, dense_pos, plan.shear) - lo) / span
        gw[:, band] = sample_rows(crows, dense_pos, "linear")
        gv[:, : plan.top] = gv[:, plan.top : plan.top + 1]  # padding rows: the nearest dense row
        gv[:, plan.top + nd :] = gv[:, plan.top + nd - 1 : plan.top + nd]
        return rows, (data, (gv, gw)), lo, hi, span

    def finish(y0: int, y1: int, rows, lo, hi, span, solved):
        """Solved EPIs -> post-sheared output rows, captured views pasted back."""
        dense = solved[:, plan.top + plan.output_rows].astype(np.float32) * span + lo
        result = sample_rows(dense, post, plan.shear)
        np.clip(result, lo, hi, out=result)
        result[:, ::rate] = rows
        result = result.reshape(y1 - y0, c, plan.output_views, w).transpose(2, 0, 3, 1)
        if luma_only:
            result = result @ _YCC_TO_RGB.T
        out[:, y0:y1] = _from_float(result, arr.dtype)
        out[::rate, y0:y1] = arr[:, y0:y1]  # captured views bit-exact
        bar.update(y1 - y0)

    # one block in flight: the solver (device or NumPy) works on block i in a worker thread
    # while this thread finishes block i - 1 and prepares block i + 1
    from concurrent.futures import ThreadPoolExecutor

    chroma_solver = None
    if luma_only:  # chroma: a fifth of the iterations (interpolation alone lost 7 dB on Backgammon x2)
        chroma_options = dataclasses.replace(options, iterations=max(3, options.iterations // 5))
        chroma_solver = _make_solver(backend, device, plan, chroma_options, precision)

    def solve(block) -> np.ndarray:
        data, guidance = block
        if chroma_solver is None:
            return solver.solve(data, spectra, guidance)
        solved = np.empty_like(data)  # EPIs ordered (row, channel): Y, Cb, Cr, Y, ...
        luma = np.zeros(len(data), dtype=bool)
        luma[::c] = True

        for sel, which in ((luma, solver), (~luma, chroma_solver)):
            g = None if guidance is None else tuple(np.ascontiguousarray(a[sel]) for a in guidance)
            solved[sel] = which.solve(np.ascontiguousarray(data[sel]), spectra, g)
        return solved

    starts = list(range(0, h, block))
    solve_seconds = 0.0
    try:
        with ThreadPoolExecutor(max_workers=1) as pool:
            pending = None
            for y0 in starts + [None]:
                job = None
                if y0 is not None:
                    y1 = min(h, y0 + block)
                    rows, data, lo, hi, span = prepare(y0, y1)
                    job = (y0, y1, rows, lo, hi, span)
                if pending is not None:
                    (py0, py1, prows, plo, phi, pspan), future, t0 = pending
                    solved = future.result()
                    solve_seconds += time.perf_counter() - t0
                    if job is not None:  # start the next solve before post-processing this one
                        pending = (job, pool.submit(solve, data), time.perf_counter())
                        job = None
                    else:
                        pending = None
                    finish(py0, py1, prows, plo, phi, pspan, solved)
                if job is not None:
                    pending = (job, pool.submit(solve, data), time.perf_counter())
    finally:
        bar.close()
    elapsed = time.perf_counter() - start
    details = {"solve_seconds": round(solve_seconds, 3), "rows_per_block": block, "frame_channels": spectra.channels}
    details.update(solver.details())
    return Reconstruction(out, plan, drange, source, options, preset, precision, solver.name, solver.device_name,
                          elapsed, details)


def reconstruct(
    views: Any,
    rate: int,
    *,
    disparity: DisparityArg = None,
    backend: str | None = None,
    device: Any = None,
    method: str = "dore",
    quality: str = DEFAULT_QUALITY,
    iterations: int | None = None,
    precision: str = "float32",
    progress: bool = False,
    **options: Any,
) -> np.ndarray:
    """Synthesise the dense row of views between captured ones.

    views: (n, H, W) or (n, H, W, C) array of n >= 2 rectified, equally spaced views of one
    row, left camera first.  rate: output views per input gap (R - 1 new views per gap).
    disparity: (dmin, dmax) in px between consecutive input views, HCI sign (positive =
    content moves toward smaller x as the view index grows); estimated when None.
    backend: "numpy" (reference) or "opencl" (default when an OpenCL device exists).
    device: anything :func:`lfcl.device.get_queue` accepts (name, "0:1", Device, Context,
    CommandQueue).  method: "dore" (accelerated) or "iht" (plain).  quality: "fast",
    "balanced" (default) or "best": sets the iterations from the frame's number of scales
    (:mod:`lfcl.presets`, measured); ``iterations=`` overrides it.
    Further keyword options: lambda_max, lambda_min, schedule, tolerance, init, shear, fft_size,
    scales, dense_step, min_height, rows_per_block, memory_budget, dual ("stabilised" or the
    authors' unmodified "authors"), luma_only (RGB: solve luma with the full iterations and
    chroma with a fifth of them: about half the solver time).

    Returns the (n - 1) * rate + 1 views in the input's dtype; captured views unchanged.
    """
    return reconstruct_with_info(
        views, rate, disparity=disparity, backend=backend, device=device, method=method, quality=quality,
        iterations=iterations, precision=precision, progress=progress, **options,
    ).views


class _NumpySolver:
    """Runs the NumPy reference solver on each block of EPIs."""

    name = "numpy"
    device_name = "host CPU (NumPy)"
    arrays_per_epi = 12

    def __init__(self, plan: EPIPlan, options: SolverOptions, precision: str):
        self.mask = plan.mask()
        self.options = options
        self.precision = precision

    def solve(self, data: np.ndarray, spectra, guide=None) -> np.ndarray:
        from .reference import solve

        return solve(data, self.mask, spectra, self.options, precision=self.precision, guide=guide)

    def details(self) -> dict:
        return {}


def _make_solver(backend, device, plan, options, precision):
    if backend is None:
        backend = "opencl" if _opencl_available(device) else "numpy"
    if backend == "numpy":
        if device is not None:
            raise ValueError("device= applies to the opencl backend; drop it or use backend='opencl'")
        return _NumpySolver(plan, options, precision)
    if backend == "opencl":
        try:
            from .engine import OpenCLSolver
        except ImportError as exc:  # pragma: no cover - depends on the install
            raise ValueError(f"the opencl backend is not available: {exc}") from exc
        return OpenCLSolver(plan, options, precision, device)
    raise ValueError(f"backend must be 'numpy' or 'opencl', got {backend!r}")


def _opencl_available(device) -> bool:
    try:
        from . import engine  # noqa: F401
        from .device import get_queue

        get_queue(device)
        return True
    except Exception:
        if device is not None:
            raise
        return False


def _progress_bar(total: int, enabled: bool, desc: str):
    from tqdm import tqdm

    return tqdm(total=total, unit="row", desc=desc, file=sys.stderr, disable=not enabled, leave=False)
