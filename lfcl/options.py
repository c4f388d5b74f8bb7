"""Every knob of a reconstruction, validated in one place (the API, the CLI and the manifest
use this), and the names of their choices (the CLI takes its ``choices`` from here).

``None`` for ``iterations``, ``lambda_max``, ``lambda_min``, ``shear``, ``frame``, ``frame_fit`` and
``window_max_work`` means "from the preset" (:mod:`lfcl.presets`); :func:`lfcl.api.resolve_plan`
fills them in once the frame is known.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from .checks import check_number
from .epi import SHEAR_METHODS as SHEARS
from .guide import GuideOptions

__all__ = [
    "Options", "METHODS", "PRECISIONS", "SCHEDULES", "INITS", "SHEARS", "FFT_SIZES", "FRAMES", "FRAME_FITS",
    "FRAME_WINDOW", "DUALS", "GUIDES",
]

METHODS = ("dore", "iht")
PRECISIONS = ("float32", "float64")
SCHEDULES = ("linear", "exponential")
INITS = ("interp", "lowpass")
FFT_SIZES = ("smooth", "pow2")
FRAMES = ("authors", "tight", "ensemble")
FRAME_FITS = ("scene", "band", "window")  # one frame for the scene's range, one per band of rows (lfcl.bandframes),
# or per window along x within each band (lfcl.windowframes)
# px: frame_fit="window": the width a window's core aims at; 64 (the least a 32 px margin allows,
# lfcl.windowframes.window_cores) since 2026-12-23: on the bands that are cut, finer windows fit
# their frames closer (python bench/tradeoff.py --rows 32 --points "balanced,balanced window 64";
# README "Frames fitted to windows along x")
FRAME_WINDOW = 64
DUALS = ("stabilised", "authors")
GUIDES = ("dibr", "none")


def _choice(name: str, value: Any, choices: tuple) -> None:
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(str, choices))}, got {value!r}")


@dataclass(frozen=True)
class Options:
    """How to reconstruct (defaults: the ``balanced`` preset)."""

    quality: str = "balanced"  # preset: fast | balanced | best (lfcl.presets)
    method: str = "dore"
    iterations: int | None = None  # None: from the preset
    precision: str = "float32"
    lambda_max: float | None = None  # first threshold level; None: from the preset
    lambda_min: float | None = None  # last threshold level; None: from the preset
    schedule: str = "linear"
    tolerance: float = 0.0  # early stop (0: never)
    init: str = "interp"  # first estimate of an unguided solve
    shear: str | None = None  # pre/post-shear interpolation; None: from the preset
    fft_size: str = "smooth"
    scales: int | None = None  # frame scales J; None: the smallest the range needs
    dense_step: int | None = None  # dense rows per gap D; None: the smallest the range needs
    min_height: int | None = None  # force a taller EPI (the published pipeline's 256)
    rows_per_block: int | None = None
    memory_budget: float = 512e6  # bytes of host memory for the EPIs of one block
    dual: str = "stabilised"  # authors' frame: stabilised dual, or "authors" as published
    frame: str | None = None  # authors | tight | ensemble (both: pipeline.ensemble_choice); None: the preset's
    frame_density: float = 2.0  # tight frame: directions per px of disparity at the finest scale
    frame_fit: str | None = None  # "band": each band of rows the smallest frame its maps need (guided); "window":
    # also each window along x of a band, where that saves a scale; None: from the preset
    frame_window: int = FRAME_WINDOW  # px: the core width of a window (frame_fit="window")
    # frame_fit="window": a band is cut into windows only where their work is at most this share of the band's
    window_max_work: float | None = None  # None: from the preset
    luma_only: bool = False
    lenslet: bool = False  # views from a lenslet camera: restore the detail neighbouring views share (lfcl.lenslet)
    guide: str | None = None  # "dibr": disparity-guided solve; None / "none": plain; preset decides if None
    guide_options: GuideOptions = field(default_factory=GuideOptions)

    def __post_init__(self):
        from .presets import QUALITIES

        _choice("quality", self.quality, QUALITIES)
        _choice("method", self.method, METHODS)
        _choice("precision", self.precision, PRECISIONS)
        _choice("schedule", self.schedule, SCHEDULES)
        _choice("init", self.init, INITS)
        if self.shear is not None:
            _choice("shear", self.shear, SHEARS)
        _choice("fft_size", self.fft_size, FFT_SIZES)
        _choice("dual", self.dual, DUALS)
        if self.frame is not None:
            _choice("frame", self.frame, FRAMES)
        if self.frame_fit is not None:
            _choice("frame_fit", self.frame_fit, FRAME_FITS)
        if self.guide is not None:
            _choice("guide", self.guide, GUIDES)
        check_number("iterations", self.iterations, minimum=1, integer=True, optional=True)
        check_number("lambda_max", self.lambda_max, above=0, optional=True)
        check_number("lambda_min", self.lambda_min, above=0, optional=True)
        check_number("tolerance", self.tolerance, minimum=0)
        check_number("scales", self.scales, minimum=1, integer=True, optional=True)
        check_number("dense_step", self.dense_step, minimum=1, integer=True, optional=True)
        check_number("min_height", self.min_height, minimum=1, integer=True, optional=True)
        check_number("rows_per_block", self.rows_per_block, minimum=1, integer=True, optional=True)
        check_number("memory_budget", self.memory_budget, above=0)
        check_number("frame_density", self.frame_density, above=0)
        check_number("frame_window", self.frame_window, minimum=16, integer=True)
        check_number("window_max_work", self.window_max_work, minimum=0, optional=True)
        for name in ("luma_only", "lenslet"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be True or False, got {getattr(self, name)!r}")
        if not isinstance(self.guide_options, GuideOptions):
            raise ValueError("guide_options must be a lfcl.guide.GuideOptions, "
                             f"got {type(self.guide_options).__name__}")

    def replace(self, **changes) -> Options:
        return dataclasses.replace(self, **changes)

    @property
    def guided(self) -> bool:
        return self.guide == "dibr"

    def describe(self) -> dict:
        """The options as plain values (for the manifest)."""
        d = dataclasses.asdict(self)
        return d
