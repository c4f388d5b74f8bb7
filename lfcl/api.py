"""The Python API: reconstruct the dense row of views from a few captured ones.

``reconstruct`` takes views as an array (n, H, W) (grey) or (n, H, W, C) (channels last;
``channel_axis`` says where else they are) and returns the (n - 1) * rate + 1 views of the
dense row in the input's dtype and layout, with the captured views unchanged.  Image rows go
through :class:`lfcl.pipeline.RowPass` in blocks (each block is b * C EPIs) so host memory
stays bounded by ``memory_budget`` whatever the image size.  Every option is an
:class:`lfcl.options.Options` field; the preset (``quality``) fills in what is not given.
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

from .disparity import DEFAULT_MATCHER, estimate_disparity
from .epi import EPIPlan, plan_epis
from .options import Options
from .pipeline import RowPass, from_float, run_blocks, to_float
from .presets import preset
from .reference import SolverOptions
from .shearlets import FrameSpectra, frame_spectra
from .solvers import make_solver

__all__ = ["reconstruct", "reconstruct_with_info", "Reconstruction", "prepare_views", "plan_spectra", "solver_options",
           "build_row_pass", "guide_maps", "warn_unrectified"]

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
    settings: Options | None = None  # every option, the preset's choices filled in


def prepare_views(views: Any, channel_axis: int | None = -1) -> np.ndarray:
    """Validate the input views and return them as (n, H, W, C).

    (n, H, W) is grey; (n, H, W, C) has its channels on ``channel_axis`` (an axis of the 4-D
    array other than the first, the views)."""
    arr = np.asarray(views)
    if arr.ndim == 4 and channel_axis is not None:
        axis = channel_axis % 4
        if axis == 0:
            raise ValueError("channel_axis cannot be 0: the first axis holds the views")
        arr = np.moveaxis(arr, axis, -1)
    elif arr.ndim == 3:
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


def _restore_layout(out: np.ndarray, ndim: int, channel_axis: int | None) -> np.ndarray:
    """(m, H, W, C) back to the caller's layout: grey stays grey, channels where they were."""
    if ndim == 3:
        return out[..., 0]
    if channel_axis is not None and channel_axis % 4 != 3:
        return np.moveaxis(out, -1, channel_axis % 4)
    return out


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


def plan_spectra(plan: EPIPlan, frame: str | None = "authors", density: float = 2.0, dual: str = "stabilised"
                 ) -> FrameSpectra | list[FrameSpectra]:
    """The frame's spectra at the plan's EPI size: the authors' construction (``dual``
    "stabilised" or as published, "authors") or lfcl's tight frame fitted to the plan's
    disparity range (:mod:`lfcl.tightframe`, ``density`` directions per px at the finest
    scale); "ensemble": both, as a list (the row pass combines their solves, :func:`lfcl.pipeline.ensemble_choice`)."""
    shape = (plan.epi_height, plan.epi_width)
    if frame == "ensemble":
        first = plan_spectra(plan, "authors", density, dual)
        second = plan_spectra(plan, "tight", density, dual)
        assert isinstance(first, FrameSpectra) and isinstance(second, FrameSpectra)
        return [first, second]
    if frame in (None, "authors"):
        return frame_spectra(plan.scales, shape, dual == "stabilised")
    if frame == "tight":
        from .tightframe import directions_per_scale, tight_frame_spectra

        drange = plan.dmax - plan.dmin
        slope = min(1.0, max(drange / plan.dense_step, 1.0 / plan.dense_step))
        dirs = tuple(directions_per_scale(plan.scales, max(drange, 1.0), density))
        return tight_frame_spectra(plan.scales, shape, slope, dirs)
    raise ValueError(f"frame must be 'authors' or 'tight', got {frame!r}")


def frame_channels(spectra: FrameSpectra | list[FrameSpectra]) -> int:
    """Channels of a frame (of an ensemble: of all its frames together)."""
    return sum(s.channels for s in spectra) if isinstance(spectra, list) else spectra.channels


def solver_options(settings: Options) -> SolverOptions:
    """The solver's part of the (resolved) settings."""
    assert settings.iterations is not None and settings.lambda_max is not None and settings.lambda_min is not None
    return SolverOptions(method=settings.method, iterations=int(settings.iterations), lambda_max=settings.lambda_max,
                         lambda_min=settings.lambda_min, schedule=settings.schedule, tolerance=settings.tolerance,
                         init=settings.init)


def resolve_plan(n: int, width: int, rate: int, drange: tuple[float, float], settings: Options, guided: bool,
                 min_width: int | None = None) -> tuple[EPIPlan, Options, str | None]:
    """The EPI plan for the range, and the settings with the preset's choices filled in
    (iterations, first and last threshold, shear, frame, frame fit and the windows' work threshold; guide "dibr"
    or "none").  The third value is the
    preset that set the iterations (None when they were given)."""
    plan = plan_epis(n, width, rate, drange[0], drange[1], scales=settings.scales, dense_step=settings.dense_step,
                     fft_size=settings.fft_size, min_height=settings.min_height, min_width=min_width,
                     shear=settings.shear or "lanczos6")
    explicit = settings.iterations is not None
    chosen = preset(settings.quality, settings.method, plan.scales, guided)
    settings = settings.replace(
        guide="dibr" if guided else "none",
        iterations=settings.iterations if explicit else chosen.iterations,
        lambda_max=settings.lambda_max if settings.lambda_max is not None else chosen.lambda_max,
        shear=plan.shear,
        frame=settings.frame or chosen.frame,
        frame_fit=settings.frame_fit or chosen.frame_fit,
        lambda_min=settings.lambda_min if settings.lambda_min is not None else chosen.lambda_min,
        window_max_work=settings.window_max_work if settings.window_max_work is not None else chosen.window_max_work,
    )
    return plan, settings, (None if explicit else settings.quality)


def build_row_pass(plan: EPIPlan, settings: Options, *, channels: int, guided: bool, data_range, sigma,
                   backend: str | None, device: Any, solver=None, spectra=None) -> RowPass:
    """The row pass for a resolved plan and settings: its solver (``solver`` if given), a
    chroma solver in luma-only mode, the frame's spectra (``spectra`` if given).  One place
    for the in-memory API, the streamed jobs, frames fitted per band and Dask workers."""
    opts = solver_options(settings)
    solver = solver or make_solver(backend, device, plan, opts, settings.precision)
    chroma_solver = None
    if settings.luma_only:  # chroma: a fifth of the iterations (interpolation alone lost 7 dB on Backgammon x2)
        chroma = dataclasses.replace(opts, iterations=max(3, opts.iterations // 5))
        chroma_solver = make_solver(backend, device, plan, chroma, settings.precision)
    if spectra is None:
        spectra = plan_spectra(plan, settings.frame, settings.frame_density, settings.dual)
    return RowPass(plan, spectra, solver, channels=channels, guide=settings.guide_options if guided else None,
                   luma_only=settings.luma_only, chroma_solver=chroma_solver,
                   data_range=data_range if data_range is not None else 1.0, sigma=sigma, lenslet=settings.lenslet)


def fitted_frames(drange: tuple[float, float], scene_plan: tuple[EPIPlan, Options], n: int, width: int, rate: int,
                  requested: Options, guided: bool, build, scene_pass=None):
    """The chooser of each band's row pass for ``frame_fit`` "band" (:class:`lfcl.bandframes.BandFrames`)
    or "window" (:class:`lfcl.windowframes.WindowFrames`); ``requested``: the caller's settings
    before the preset filled them in (each band's or window's own J picks its preset values);
    ``build(plan, settings, solver=None)`` makes a row pass (with ``solver`` if one is shared)."""
    from .bandframes import BandFrames

    def fit(r: tuple[float, float]) -> tuple[EPIPlan, Options]:
        plan, settings, _ = resolve_plan(n, width, rate, r, requested, guided)
        return plan, settings

    bands = BandFrames(drange, scene_plan, fit, build, scene_pass=scene_pass)
    if scene_plan[1].frame_fit != "window":
        return bands
    from .shearlets import kernel_size
    from .windowframes import WindowFrames

    reach = math.ceil(max(abs(drange[0]), abs(drange[1])) * (n - 1))  # the widest shear of a window in the scene

    def fit_window(r: tuple[float, float], w: int) -> tuple[EPIPlan, Options]:
        """A window's plan, its EPIs as wide as any window of its J needs (windows of one J and width share
        their EPI size, so spectra and a solver: bandframes.solver_key)."""
        plan, settings, _ = resolve_plan(n, w, rate, r, requested, guided)
        plan, settings, _ = resolve_plan(n, w, rate, r, requested, guided,
                                         min_width=w + reach + kernel_size(plan.scales) - 1)
        return plan, settings

    return WindowFrames(bands, width, fit_window, window=scene_plan[1].frame_window,
                        max_work=scene_plan[1].window_max_work)


def check_luma_only(settings: Options, channels: int) -> None:
    if settings.luma_only and channels != 3:
        raise ValueError(f"luma_only needs RGB views (3 channels), got {channels}")


def _rows_per_block(plan: EPIPlan, channels: int, budget_bytes: float, arrays_per_epi: int) -> int:
    per_epi = plan.epi_height * plan.epi_width * 4 * arrays_per_epi
    return max(1, int(budget_bytes // (per_epi * channels)))


def _disparity_maps(arr: np.ndarray, drange: tuple[float, float], given: Any, refine: bool,
                    matcher: str) -> np.ndarray:
    """The maps given (checked), or the ones estimated with ``matcher`` (each caller passes its
    GuideOptions' ``refine_maps`` and ``matcher``, so none falls back to a default)."""
    n, h, w, _ = arr.shape
    if given is not None:
        maps = np.asarray(given, dtype=np.float32)
        if maps.shape != (n, h, w):
            raise ValueError(f"disparity_maps must have shape {(n, h, w)} (one map per view), got {maps.shape}")
        if not np.all(np.isfinite(maps)):
            raise ValueError("disparity_maps contain NaN/Inf")
        return maps

    from .disparity import disparity_maps  # here: reconstruct's parameter of that name shadows it

    search = int(math.ceil(max(abs(drange[0]), abs(drange[1])))) + 2
    # each channel on its own range, so HDR channels of any magnitude count alike
    floats = to_float(arr)
    lo = floats.min(axis=(0, 1, 2))
    span = floats.max(axis=(0, 1, 2)) - lo
    return disparity_maps((floats - lo) / np.where(span > 0, span, 1.0), max_disparity=search,
                          refine=refine, matcher=matcher).astype(np.float32)


def guide_maps(views: Any, disparity: tuple[float, float], refine: bool = False,
               channel_axis: int | None = -1, matcher: str = DEFAULT_MATCHER) -> np.ndarray:
    """The per-view disparity maps (n, H, W) the guided solve estimates when none are given
    (px between consecutive inputs; ``disparity`` bounds the search), e.g. to render DIBR
    from the same maps lfcl uses."""
    arr = prepare_views(views, channel_axis)
    return _disparity_maps(arr, (float(disparity[0]), float(disparity[1])), None, refine, matcher)


def reconstruct_with_info(
    views: Any,
    rate: int,
    *,
    disparity: DisparityArg = None,
    backend: str | None = None,
    device: Any = None,
    progress: bool = False,
    disparity_maps: np.ndarray | None = None,
    channel_axis: int | None = -1,
    check_rectified: bool = True,
    **options: Any,
) -> Reconstruction:
    """Like :func:`reconstruct` but also returns the plan, disparity, device and timing."""
    start = time.perf_counter()
    ndim = np.ndim(views)
    arr = prepare_views(views, channel_axis)
    if isinstance(rate, bool) or not isinstance(rate, (int, np.integer)) or rate < 1:
        raise ValueError(f"rate must be an integer >= 1, got {rate!r}")
    rate = int(rate)
    settings = Options(**options)
    rectification = warn_unrectified(arr) if check_rectified and rate > 1 else None
    drange = _parse_disparity(disparity)
    source = "given"
    if drange is None:
        drange = estimate_disparity(arr)
        source = "estimated"
    n, h, w, c = arr.shape
    guided = settings.guide != "none" or disparity_maps is not None
    requested = settings
    plan, settings, quality = resolve_plan(n, w, rate, drange, settings, guided)
    check_luma_only(settings, c)
    options_ = solver_options(settings)
    solver = make_solver(backend, device, plan, options_, settings.precision)
    if rate == 1:
        return Reconstruction(_restore_layout(arr.copy(), ndim, channel_axis), plan, drange, source, options_, quality,
                              settings.precision, solver.name, solver.device_name, time.perf_counter() - start,
                              settings=settings)

    spectra = plan_spectra(plan, settings.frame, settings.frame_density, settings.dual)
    floats = to_float(arr)
    guide = settings.guide_options
    maps = _disparity_maps(arr, drange, disparity_maps, guide.refine_maps, guide.matcher) if guided else None
    data_range = np.ptp(floats, axis=(0, 1, 2))
    sigma = None
    if maps is not None:
        from .guide import light_field_guide

        # the render's sampler and the consistency scale, once for the light field (every band renders alike)
        guide_options, sigma = light_field_guide(settings.guide_options, floats, maps, data_range)
        settings = settings.replace(guide_options=guide_options)
        requested = requested.replace(guide_options=guide_options)

    def build(plan_: EPIPlan, settings_: Options, solver_=None) -> RowPass:
        return build_row_pass(plan_, settings_, channels=c, guided=guided, data_range=data_range, sigma=sigma,
                              backend=backend, device=device, solver=solver_)

    row_pass: Any = build_row_pass(plan, settings, channels=c, guided=guided, data_range=data_range, sigma=sigma,
                                   backend=backend, device=device, solver=solver, spectra=spectra)
    if settings.frame_fit in ("band", "window") and guided:
        row_pass = fitted_frames(drange, (plan, settings), n, w, rate, requested, guided, build, row_pass)
    out = np.empty((plan.output_views, h, w, c), dtype=arr.dtype)
    block_rows = settings.rows_per_block or _rows_per_block(plan, c, settings.memory_budget, solver.arrays_per_epi)
    block_rows = max(1, min(block_rows, h))
    bar = _progress_bar(h, progress, f"lfcl {solver.name}")

    def load(y0: int, y1: int):
        return floats[:, y0:y1], None if maps is None else maps[:, y0:y1]

    def store(y0: int, y1: int, band: np.ndarray) -> None:
        out[:, y0:y1] = from_float(band, arr.dtype)
        out[::rate, y0:y1] = arr[:, y0:y1]  # captured views bit-exact
        bar.update(y1 - y0)

    try:
        waited = run_blocks(row_pass, ((y0, min(h, y0 + block_rows)) for y0 in range(0, h, block_rows)), load, store)
    finally:
        bar.close()
    details = {"solve_wait_seconds": round(waited, 3), "rows_per_block": block_rows,
               "frame_channels": frame_channels(spectra), "guided": guided}
    if rectification is not None:
        details["rectification"] = rectification.describe()
    if hasattr(row_pass, "details"):
        details.update(row_pass.details())
    details.update(solver.details())
    return Reconstruction(_restore_layout(out, ndim, channel_axis), plan, drange, source, options_, quality,
                          settings.precision, solver.name, solver.device_name, time.perf_counter() - start, details,
                          settings)


def reconstruct(
    views: Any,
    rate: int,
    *,
    disparity: DisparityArg = None,
    backend: str | None = None,
    device: Any = None,
    progress: bool = False,
    disparity_maps: np.ndarray | None = None,
    channel_axis: int | None = -1,
    check_rectified: bool = True,
    **options: Any,
) -> np.ndarray:
    """Synthesise the dense row of views between captured ones.

    views: (n, H, W) grey or (n, H, W, C) views (channels on ``channel_axis``, default last)
    of n >= 2 rectified, equally spaced views of one row, left camera first.  rate: output
    views per input gap (R - 1 new views per gap).  disparity: (dmin, dmax) in px between
    consecutive input views, HCI sign (positive = content moves toward smaller x as the view
    index grows); estimated when None.  backend: "numpy" (reference) or "opencl" (default
    when an OpenCL device exists).  device: anything :func:`lfcl.device.get_queue` accepts
    (None, "cpu" / "gpu", "0:1", a name, Device, Context, CommandQueue).
    disparity_maps: per-view disparity (n, H, W) for the guided solve (e.g. ground truth);
    estimated when None.  check_rectified: measure neighbouring views' vertical offset first
    (:mod:`lfcl.rectification`) and warn (:class:`lfcl.rectification.RectificationWarning`)
    where they are not rectified.

    Options (:class:`lfcl.options.Options`): quality "fast" | "balanced" (default) | "best"
    (:mod:`lfcl.presets`, measured); guide "dibr" (default: the disparity-guided solve,
    :mod:`lfcl.guide`) or "none" (the published, unguided solve); iterations, method
    ("dore" | "iht"), precision, lambda_max, lambda_min, schedule, tolerance, init, shear,
    fft_size, scales, dense_step, min_height, rows_per_block, memory_budget, dual, frame,
    frame_density, luma_only, lenslet (views from a lenslet camera such as a Lytro: restore the
    fine detail neighbouring views share, :mod:`lfcl.lenslet`), guide_options.

    Returns the (n - 1) * rate + 1 views in the input's dtype and layout; captured views unchanged.
    """
    return reconstruct_with_info(views, rate, disparity=disparity, backend=backend, device=device, progress=progress,
                                 disparity_maps=disparity_maps, channel_axis=channel_axis,
                                 check_rectified=check_rectified, **options).views


def warn_unrectified(views: np.ndarray, across: str = "vertical", names: Sequence[str] | None = None):
    """:func:`lfcl.rectification.check_rectification` on ``views``, with a
    :class:`~lfcl.rectification.RectificationWarning` where they are not rectified; returns
    what it found."""
    import warnings

    from .rectification import RectificationWarning, check_rectification

    found = check_rectification(views, across=across)
    if found.rectified is False:
        warnings.warn(found.message(names), RectificationWarning, stacklevel=3)
    return found


def _progress_bar(total: int, enabled: bool, desc: str):
    from tqdm import tqdm

    return tqdm(total=total, unit="row", desc=desc, file=sys.stderr, disable=not enabled, leave=False)
