"""Frames fitted to windows along x within each band of rows (``frame_fit="window"``).

A band's range (:mod:`lfcl.bandframes`) is still the union of everything the band sees, and
one deep object in a corner (Tower: the tower at the left, a flat background) sets the
frame of the whole band.  Here a band is cut into windows along x: cores of about
``WINDOW`` px that tile the width, each solved on its core plus ``margin`` px either side
(its own EPIs, cropped from the band's), and blended across each seam with linear weights
over the middle half of the overlap, so each window's own border (where its EPIs end) is
never used.  A window gets the smallest frame the 1st-99th percentile of its maps needs
where that saves a scale against the band's frame, and the band's range otherwise (a window's
own range with the same scales only lost, as it did for bands).  Neighbouring windows of one
J are merged (fewer margins to solve), and a band is cut only where its windows cost less
work (:func:`work`) than the band solved whole; otherwise, and where no window saves a
scale, it is solved whole, as with ``frame_fit="band"``: the same result.

Measured against the band frame on the shared scenes in the README ("Frames fitted to
windows along x")."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .bandframes import BandFrames, band_range
from .epi import EPIPlan
from .options import FRAME_WINDOW, Options
from .presets import WINDOW_MAX_WORK

__all__ = ["WINDOW", "MARGIN", "window_cores", "extent", "seam_weights", "window_margin", "work", "Windows",
            "WindowFrames", "WindowedPass"]

WINDOW = FRAME_WINDOW  # px: the width a window's core aims at (cores tile the image width in equal parts)
MARGIN = 32  # px: the least a window reaches past its core on each side
# A band is cut into windows only where their work (:func:`work`) is at most this fraction of
# the band's.  The model counts pixels; a window's small EPIs cost more per pixel (Amethyst x2: a
# 64 x 256 window 1.2 s, the 64 x 864 band 2.4 s, same batch and J) and each new EPI size builds
# its programs once.  Forced on the cases modelled at 0.45-0.91 (32-row bands, balanced), windows
# gave -0.02 .. +0.03 dB in 0.43-1.20x the band's time with PoCL's cache warm, 0.95-1.24x on a
# first run; Tower's, at 0.21-0.29, gained 0.12-0.81 dB and ran 1.9-4x faster (README, "Frames
# fitted to windows along x").  Lytro x2 (0.57), already below blending, would lose 0.02 dB more.
# (Measured with 128 px cores; with 64 px, the default since 2026-12-23, the same cases are cut and
# no other: python bench/tradeoff.py --rows 32 --points "balanced,balanced window 64".  Forced at
# 64 px, Lytro x2 / x4 and Amethyst x4 lose 0.007-0.014 dB and Amethyst x8, at 0.57-0.97, gains
# 0.10 dB in 0.68x the time: bench/results/windows_forced64.json.  Six more bands forced on
# 2026-12-24, bench/results/windows_forced64_more.json: -0.038 .. +0.023 dB in 0.40-1.20x the time;
# over the ten, +0.000 dB on average, and no rule on J or the ratio picks the gains.)  So a higher
# threshold buys time, not quality: Options.window_max_work (--window-max-work) leaves that to the user.
MAX_WORK = WINDOW_MAX_WORK["balanced"]  # where no threshold is given; the presets' own: lfcl.presets.WINDOW_MAX_WORK
KEEP = 8  # row passes kept (bands' and windows' together): a band's windows have several plans


def window_margin(scene: tuple[float, float], margin: int = MARGIN) -> int:
    """The overlap on each side of a core: ``margin``, or twice the scene's largest disparity
    between inputs where that is more (a point that far from the seam may leave the window
    between neighbouring inputs)."""
    return max(int(margin), 2 * math.ceil(max(abs(scene[0]), abs(scene[1]))))


def window_cores(width: int, window: int = WINDOW, margin: int = MARGIN) -> list[tuple[int, int]]:
    """Cores a:b of nearly equal width, about ``window`` px, that tile 0:width; one when the
    width holds fewer than two cores wider than the overlap (2 ``margin``)."""
    count = max(1, round(width / window))
    while count > 1 and width / count < 2 * margin:
        count -= 1
    edges = np.linspace(0, width, count + 1).round().astype(int).tolist()
    return list(zip(edges[:-1], edges[1:]))


def extent(a: int, b: int, width: int, margin: int) -> tuple[int, int]:
    """The columns a window with core a:b is solved on: the core and ``margin`` px either side."""
    return max(0, a - margin), min(width, b + margin)


def seam_weights(layout: Sequence[tuple[int, int, int, int]], margin: int) -> list[np.ndarray]:
    """Each window's blending weights over its x0:x1: 1 on its core away from the seams,
    linear across each seam over ``margin`` px centred on it; the windows' weights sum to 1 at
    every column."""
    half = margin / 2
    centres = np.arange(layout[0][0], layout[-1][3]) + 0.5
    weights = []
    for i, (x0, a, b, x1) in enumerate(layout):
        w = np.ones_like(centres)
        if i > 0:
            w = np.minimum(w, np.clip((centres - (a - half)) / margin, 0.0, 1.0))
        if i < len(layout) - 1:
            w = np.minimum(w, np.clip(((b + half) - centres) / margin, 0.0, 1.0))
        outside = (centres < x0) | (centres >= x1)
        assert not np.any(w[outside] > 0), "a window's weight reaches past its extent"
        weights.append(w[x0 - layout[0][0] : x1 - layout[0][0]].astype(np.float32))
    return weights


def work(plan: EPIPlan, settings: Options) -> float:
    """A solve's work, up to a common factor: iterations x frame channels x EPI pixels (the
    transforms' log factor ignored), to weigh a band's windows against the band."""
    from .shearlets import build_frame

    return float(settings.iterations or 1) * build_frame(plan.scales).dec.shape[0] * plan.epi_height * plan.epi_width


@dataclass(frozen=True)
class Windows:
    """A band's windows and the (plan, settings) of each: what a worker needs to build the
    band's :class:`WindowedPass`."""

    layout: tuple[tuple[int, int, int, int], ...]
    margin: int
    members: tuple[tuple[EPIPlan, Options], ...]


@dataclass
class WindowBlock:
    """A band on its way through the solver as one block per window."""

    y0: int
    y1: int
    blocks: list


class WindowedPass:
    """A band's row pass as windows: each window's own row pass on its columns, the finished
    windows blended across the seams (:func:`seam_weights`)."""

    def __init__(self, windows: Windows, passes: Sequence[Any]):
        self.windows = windows
        self.passes = list(passes)
        self.weights = seam_weights(windows.layout, windows.margin)

    def prepare(self, y0: int, y1: int, floats: np.ndarray, maps: np.ndarray | None = None) -> WindowBlock:
        blocks = [row_pass.prepare(y0, y1, floats[:, :, x0:x1], None if maps is None else maps[:, :, x0:x1])
                  for row_pass, (x0, _, _, x1) in zip(self.passes, self.windows.layout)]
        return WindowBlock(y0, y1, blocks)

    def solve(self, block: WindowBlock) -> list[np.ndarray]:
        return [row_pass.solve(b) for row_pass, b in zip(self.passes, block.blocks)]

    def finish(self, block: WindowBlock, solved: list[np.ndarray]) -> np.ndarray:
        out = None
        for row_pass, b, s, w, (x0, _, _, x1) in zip(self.passes, block.blocks, solved, self.weights,
                                                     self.windows.layout):
            views = row_pass.finish(b, s)  # (views, rows, x1 - x0, C)
            if out is None:
                out = np.zeros(views.shape[:2] + (self.windows.layout[-1][3],) + views.shape[3:], dtype=np.float32)
            out[:, :, x0:x1] += w[None, None, :, None] * views
        assert out is not None
        return out


class WindowFrames:
    """Chooses each band's row pass: the band's own (:class:`lfcl.bandframes.BandFrames`)
    where no window saves a scale, else a :class:`WindowedPass`.

    ``fit(range, width) -> (plan, settings)`` resolves a range as for a scene of that width;
    the row passes are the bands' (:meth:`BandFrames.for_band_plan`, one cache).  :meth:`fit_band`
    is what a Dask client sends (a (plan, settings) or a :class:`Windows`); :meth:`for_band`
    builds it here.
    """

    def __init__(self, bands: BandFrames, width: int, fit: Callable, *, window: int = WINDOW, margin: int = MARGIN,
                 keep: int = KEEP, max_work: float | None = None):
        self.bands = bands
        self.fit = fit
        bands.keep = max(bands.keep, keep)  # one cache of row passes for bands and windows
        self.margin = window_margin(bands.scene, margin)
        self.cores = window_cores(width, window, self.margin)
        self.windows_per_scales: dict[int, int] = {}  # J -> windows solved with it
        self.windowed_bands = 0
        self.bands_kept_whole = 0  # bands whose windows would save scales but not enough work
        self.work_ratios: list[float] = []  # windows' work / the band's, per band whose windows save a scale
        self.max_work = MAX_WORK if max_work is None else float(max_work)

    def fit_band(self, maps: np.ndarray) -> tuple[EPIPlan, Options] | Windows:
        """The band's (plan, settings), or its :class:`Windows` where windows save scales and work."""
        band_plan, band_settings = self.bands.fit_band(maps)
        if len(self.cores) < 2:
            return band_plan, band_settings
        width, margin = maps.shape[-1], self.margin

        def own(a: int, b: int) -> tuple[EPIPlan, Options] | None:
            """The plan of the window a:b's own range, or None where it saves no scale."""
            x0, x1 = extent(a, b, width, margin)
            plan, settings = self.fit(band_range(maps[:, :, x0:x1], self.bands.scene), x1 - x0)
            return (plan, settings) if plan.scales < band_plan.scales else None

        segments: list[tuple[int, int, tuple[EPIPlan, Options] | None]] = []  # neighbours of one J merged
        for a, b in self.cores:
            fitted = own(a, b)
            if segments:
                pa, _, before = segments[-1]
                if fitted is None and before is None:
                    segments[-1] = (pa, b, None)
                    continue
                if fitted is not None and before is not None and before[0].scales == fitted[0].scales:
                    merged = own(pa, b)  # the union of two ranges may need a scale more: then not merged
                    if merged is not None and merged[0].scales == fitted[0].scales:
                        segments[-1] = (pa, b, merged)
                        continue
            segments.append((a, b, fitted))
        if all(fitted is None for *_, fitted in segments):
            return band_plan, band_settings
        layout = tuple((x0, a, b, x1) for a, b, _ in segments for x0, x1 in [extent(a, b, width, margin)])
        members = tuple(fitted if fitted is not None else self.fit((band_plan.dmin, band_plan.dmax), x1 - x0)
                        for (_, _, fitted), (x0, _, _, x1) in zip(segments, layout))
        ratio = sum(work(*m) for m in members) / work(band_plan, band_settings)
        self.work_ratios.append(round(ratio, 3))
        if ratio > self.max_work:  # windows would save too little (see MAX_WORK)
            self.bands_kept_whole += 1
            return band_plan, band_settings
        for plan, _ in members:
            self.windows_per_scales[plan.scales] = self.windows_per_scales.get(plan.scales, 0) + 1
        self.windowed_bands += 1
        return Windows(layout, margin, members)

    def for_band(self, maps: np.ndarray | None):
        if maps is None:
            raise ValueError("frames fitted per window need the band's disparity maps (the guided solve)")
        choice = self.fit_band(maps)
        if not isinstance(choice, Windows):
            return self.bands.for_band_plan(*choice)
        return WindowedPass(choice, [self.bands.for_band_plan(plan, settings) for plan, settings in choice.members])

    def details(self) -> dict:
        details = self.bands.details()
        details.update(frame_fit="window", window_cores=len(self.cores), window_margin=self.margin,
                       windowed_bands=self.windowed_bands, bands_kept_whole=self.bands_kept_whole,
                       window_work_ratios=self.work_ratios,
                       windows_per_scales={f"J={j}": k for j, k in sorted(self.windows_per_scales.items())})
        return details
