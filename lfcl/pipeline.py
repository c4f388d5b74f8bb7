"""The row pass: blocks of image rows -> EPIs -> solver -> dense views, one block in flight.

A :class:`RowPass` is fixed by the EPI plan, the frame spectra, the solver and the
options; it turns a band of image rows of the input views (and of their disparity maps, for
a guided solve) into the same band of every output view.  Bands are independent (an EPI is
one image row), so the caller chooses their order and source: the in-memory API walks the
image top to bottom (:func:`run_blocks`), the streaming and distributed paths feed bands read
from files.  While the solver works on one block (a device queue or NumPy in a worker
thread), the host prepares the next one and finishes the previous one.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from .epi import EPIPlan, sample_rows
from .guide import DenseRender, GuideOptions, change_weight, render_dense
from .lenslet import add_shared_detail
from .shearlets import FrameSpectra

__all__ = ["RowPass", "Block", "run_blocks", "ensemble_choice", "ensemble_details", "render_stray", "stray_fires",
           "ENSEMBLE_STRAY", "ENSEMBLE_STRAY_WEIGHT", "to_float", "from_float", "RGB_TO_YCC", "YCC_TO_RGB"]

# BT.601 full-range luma/chroma (an orthogonal-enough basis that Y carries most of the detail)
RGB_TO_YCC = np.array([[0.299, 0.587, 0.114], [-0.168736, -0.331264, 0.5], [0.5, -0.418688, -0.081312]],
                      dtype=np.float32)
YCC_TO_RGB = np.linalg.inv(RGB_TO_YCC.astype(np.float64)).astype(np.float32)


def to_float(views: np.ndarray) -> np.ndarray:
    """Pixels as float32: integers scaled to [0, 1] by their type's peak, floats as they are."""
    if views.dtype.kind in "ui":
        return views.astype(np.float32) / np.float32(np.iinfo(views.dtype).max)
    return views.astype(np.float32)


def from_float(x: np.ndarray, dtype: np.dtype) -> np.ndarray:
    """The inverse of :func:`to_float`, rounded and clipped for integer types."""
    if dtype.kind in "ui":
        info = np.iinfo(dtype)
        return np.clip(np.rint(x * np.float64(info.max)), info.min, info.max).astype(dtype)
    return x.astype(dtype)


@dataclass
class Block:
    """A band of image rows on its way through the solver."""

    y0: int
    y1: int
    rows: np.ndarray  # the inputs' rows as EPIs' known rows, (b c, n, W), float32
    lo: np.ndarray  # per-EPI normalisation (b c, 1, 1)
    hi: np.ndarray
    span: np.ndarray
    data: np.ndarray  # normalised, pre-sheared, padded EPIs (b c, H, W)
    guidance: tuple[np.ndarray, np.ndarray] | None = None  # (values, weights) EPIs
    # (views, the render's weight or None) of the output views, unsheared
    render: tuple[np.ndarray, np.ndarray | None] | None = None


class RowPass:
    """Bands of input rows -> bands of the dense row of views (see the module docstring).

    ``solver`` has ``solve(data, spectra, guide) -> solved``; ``chroma_solver`` (luma-only
    mode) solves the Cb / Cr EPIs.  ``data_range`` (per channel) scales the guide's photo-consistency.
    ``lenslet``: the views come from a lenslet camera; the finished views get back the fine detail
    that neighbouring views share (:mod:`lfcl.lenslet`).
    """

    def __init__(self, plan: EPIPlan, spectra: FrameSpectra | list[FrameSpectra], solver, *, channels: int,
                 guide: GuideOptions | None,
                 luma_only: bool = False, chroma_solver=None, data_range: float | np.ndarray = 1.0,
                 sigma: float | None = None, lenslet: bool = False):
        self.plan = plan
        self.spectra = spectra
        self.solver = solver
        self.chroma_solver = chroma_solver
        self.channels = channels
        self.guide = guide
        self.luma_only = luma_only
        self.lenslet = lenslet
        self.data_range = data_range
        self.sigma = sigma  # the guide's photo-consistency scale for every band (guide.consistency_sigma)
        self.pre = plan.pre_shear_positions()
        self.post = plan.post_shear_positions()
        self.dense_pos = plan.dense_shear_positions()
        self.ensemble_blocks = 0  # blocks solved with several frames
        self.ensemble_strayed = 0  # of them, those where a later frame strayed (ensemble_choice)

    def for_band(self, maps: np.ndarray | None) -> RowPass:
        """The row pass for a band: this one (see :class:`lfcl.bandframes.BandFrames` for frames
        fitted to each band)."""
        return self

    # -- host side --------------------------------------------------------------------------
    def prepare(self, y0: int, y1: int, floats: np.ndarray, maps: np.ndarray | None = None) -> Block:
        """Rows y0:y1 of the float views (n, y1 - y0, W, C) (and their maps (n, y1 - y0, W))
        -> normalised, pre-sheared, padded EPIs (b c of them) and, guided, their guidance."""
        plan, c = self.plan, self.channels
        n, b, w = floats.shape[0], y1 - y0, plan.width
        if self.luma_only:  # solve in Y Cb Cr: Y with the full iterations, Cb and Cr with a fifth
            floats = floats @ RGB_TO_YCC.T
        rows = floats.transpose(1, 3, 0, 2).reshape(b * c, n, w)
        sheared = sample_rows(rows, self.pre, plan.shear)
        lo = sheared.min(axis=(1, 2))[:, None, None]
        hi = sheared.max(axis=(1, 2))[:, None, None]
        span = np.where(hi > lo, hi - lo, 1.0).astype(np.float32)
        data = np.zeros((len(rows), plan.epi_height, plan.epi_width), dtype=np.float32)
        data[:, plan.known_rows] = (sheared - lo) / span
        block = Block(y0, y1, rows, lo, hi, span, data)
        if self.guide is None:
            return block
        if maps is None:
            raise ValueError("a guided row pass needs the disparity maps of the band")
        render = render_dense(floats, maps, plan.dense_step, self.guide, self.data_range, self.sigma)
        values, conf = render.values, render.confidence
        nd = plan.dense_rows
        vrows = values.transpose(1, 3, 0, 2).reshape(b * c, nd, w)
        crows = np.repeat(conf.transpose(1, 0, 2)[:, None], c, axis=1).reshape(b * c, nd, w)
        gv = np.empty_like(data)
        gw = np.zeros_like(data)
        band = slice(plan.top, plan.top + nd)
        gv[:, band] = (sample_rows(vrows, self.dense_pos, plan.shear) - lo) / span
        gw[:, band] = sample_rows(crows, self.dense_pos, "linear")
        gv[:, : plan.top] = gv[:, plan.top : plan.top + 1]  # padding rows: the nearest dense row
        gv[:, plan.top + nd :] = gv[:, plan.top + nd - 1 : plan.top + nd]
        block.guidance = (gv, gw)
        if self.guide.keep > 0 or self.guide.residual or self.guide.small_change > 0:
            # the render of the output views, unsheared, and its weight in them (DenseRender.keep_weight)
            views = DenseRender(*(a[plan.output_rows] for a in render))
            block.render = (views.values, views.keep_weight(self.guide) if self.guide.keep > 0 else None)
        return block

    def finish(self, block: Block, solved: np.ndarray) -> np.ndarray:
        """Solved EPIs -> the band of every output view, float (views, b, W, C); the inputs'
        rows are the inputs' own (the caller pastes the captured views back in their dtype)."""
        plan, c = self.plan, self.channels
        b = block.y1 - block.y0
        dense = solved[:, plan.top + plan.output_rows].astype(np.float32) * block.span + block.lo
        render = block.render if self.guide is not None else None
        # GuideOptions.residual: only the solve's change to the render is sheared back, so the
        # render itself never goes through the pre- and post-shear's two fractional shifts
        sheared = block.guidance if render is not None and self.guide is not None and self.guide.residual else None
        if sheared is not None:
            dense -= sheared[0][:, plan.top + plan.output_rows] * block.span + block.lo
        result = sample_rows(dense, self.post, plan.shear)
        if render is not None:  # (b c, views, W) like result
            values, weight = render
            values = values.transpose(1, 3, 0, 2).reshape(result.shape)
            if sheared is not None:
                result += values
            small = self.guide.small_change if self.guide is not None else 0.0
            if weight is not None or small > 0:
                keep = (np.repeat(weight.transpose(1, 0, 2)[:, None], c, axis=1).reshape(result.shape)
                        if weight is not None else np.zeros_like(result))
                if small > 0:  # GuideOptions.small_change: the solve's small changes dropped
                    keep = np.maximum(keep, change_weight(result - values, block.span, small))
                result = keep * values + (1 - keep) * result
        if self.lenslet:
            result = add_shared_detail(result, block.rows, plan.rate)
        np.clip(result, block.lo, block.hi, out=result)
        result[:, :: plan.rate] = block.rows
        result = result.reshape(b, c, plan.output_views, plan.width).transpose(2, 0, 3, 1)
        if self.luma_only:
            result = result @ YCC_TO_RGB.T
        return result

    # -- device side (runs in the worker thread) --------------------------------------------
    def solve(self, block: Block) -> np.ndarray:
        """The solved EPIs; with several frames (an ensemble) the mean of their solves (the
        solves' errors are partly independent, and every later step is linear but the clip),
        or, guided, weighted toward the first frame's where another strays from the render
        (:func:`ensemble_choice`)."""
        members = self.spectra if isinstance(self.spectra, list) else [self.spectra]
        solved = [self._solve_with(spectra, block) for spectra in members]
        if len(solved) == 1:
            return solved[0]
        strayed = block.guidance is not None and stray_fires([render_stray(s, block.guidance, self.plan)
                                                              for s in solved])
        self.ensemble_blocks += 1
        self.ensemble_strayed += strayed
        return ensemble_choice(solved, strayed)

    def details(self) -> dict:
        """For the manifest: how many blocks an ensemble solved, and in how many the rule fired."""
        return ensemble_details(self.ensemble_blocks, self.ensemble_strayed)

    def _solve_with(self, spectra: FrameSpectra, block: Block) -> np.ndarray:
        if self.chroma_solver is None:
            return self.solver.solve(block.data, spectra, block.guidance)
        solved = np.empty_like(block.data)  # EPIs ordered (row, channel): Y, Cb, Cr, Y, ...
        luma = np.zeros(len(block.data), dtype=bool)
        luma[:: self.channels] = True
        for sel, which in ((luma, self.solver), (~luma, self.chroma_solver)):
            g = None if block.guidance is None else tuple(np.ascontiguousarray(a[sel]) for a in block.guidance)
            solved[sel] = which.solve(np.ascontiguousarray(block.data[sel]), spectra, g)
        return solved


# An ensemble's later frames lose weight in a block where their solve strays from the trusted
# render this many times more than the first frame's (render_stray): the first frame then takes
# ENSEMBLE_STRAY_WEIGHT of it instead of the mean's share. best's members scored apart (python
# bench/ensemble.py, README "Two frames"): the tight frame strays 0.07-1.41x the authors' frame's
# on the bands where it is the better one or the mean is best (synthetic, Backgammon, Lytro, Tower,
# one of Amethyst's), and 1.47-2.83x on the Amethyst bands where it is the worse. Where the rule
# fires the authors' frame at 0.75 gained +0.130 / +0.022 / +0.005 dB over the mean on the three
# bands it fired on (Amethyst x8 central, rows 752:784 at x8 and x4); the authors' alone gained
# +0.183 on the first but lost 0.030 / 0.009 on the others
ENSEMBLE_STRAY = 1.5
ENSEMBLE_STRAY_WEIGHT = 0.75


def render_stray(solved: np.ndarray, guidance: tuple[np.ndarray, np.ndarray], plan: EPIPlan) -> float:
    """How far a guided solve strays from the render where the render is trusted: the mean
    squared difference on the EPIs' unknown dense rows, weighted by the render's confidence."""
    values, weight = guidance
    rows = np.zeros(plan.epi_height, dtype=bool)
    rows[plan.top : plan.top + plan.dense_rows] = True
    rows[plan.known_rows] = False
    w = weight[:, rows]
    total = float(w.sum())
    return float((w * np.square(solved[:, rows] - values[:, rows])).sum()) / total if total > 0 else 0.0


def stray_fires(strays: list[float]) -> bool:
    """Whether a later frame's solve strays ENSEMBLE_STRAY times more from the render than the
    first's (``strays``: each frame's :func:`render_stray`, the first frame's first)."""
    return any(s > ENSEMBLE_STRAY * strays[0] for s in strays[1:])


def ensemble_choice(solved: list[np.ndarray], strayed: bool, stray_weight: float = ENSEMBLE_STRAY_WEIGHT
                    ) -> np.ndarray:
    """One block's solve from its frames' solves (the first is the reference frame): the mean,
    or where another strayed from the render (:func:`stray_fires`) the first weighted
    ``stray_weight`` against the mean of the others (1: the first alone)."""
    if len(solved) == 1:
        return solved[0]
    if strayed:
        if stray_weight >= 1.0:
            return solved[0]
        others = sum(solved[2:], solved[1].copy()) / (len(solved) - 1)
        return stray_weight * solved[0] + (1.0 - stray_weight) * others
    return sum(solved[1:], solved[0].copy()) / len(solved)


def ensemble_details(blocks: int, strayed: int) -> dict:
    """The manifest's ensemble counts (nothing where no block was solved with several frames)."""
    return {"ensemble_blocks": blocks, "ensemble_blocks_strayed": strayed} if blocks else {}


def run_blocks(row_pass: Any, bands: Iterable[tuple[int, int]], load: Callable[[int, int], tuple],
               store: Callable[[int, int, np.ndarray], None]) -> float:
    """Solve every band (y0, y1): ``load(y0, y1)`` gives (floats, maps) for it, ``store(y0, y1,
    views)`` takes the finished band; ``row_pass`` is a :class:`RowPass` or anything whose
    ``for_band(maps)`` gives one.  One block is solved in a worker thread while this thread
    prepares the next and finishes the previous one.  Returns the seconds spent waiting on solves."""
    waited = 0.0
    with ThreadPoolExecutor(max_workers=1) as pool:
        pending = None
        for band in list(bands) + [None]:
            job = None
            if band is not None:
                floats, maps = load(*band)
                chosen = row_pass.for_band(maps)
                job = (chosen, chosen.prepare(band[0], band[1], floats, maps))
            if pending is not None:
                (done_pass, done), future = pending
                t0 = time.perf_counter()
                solved = future.result()
                waited += time.perf_counter() - t0
                pending = (job, pool.submit(job[0].solve, job[1])) if job is not None else None
                job = None
                store(done.y0, done.y1, done_pass.finish(done, solved))
            if job is not None:
                pending = (job, pool.submit(job[0].solve, job[1]))
    return waited
