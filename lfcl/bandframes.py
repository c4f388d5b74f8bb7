"""Frames fitted to each band of image rows (``frame_fit="band"``).

The scene's disparity range sets one frame for every EPI, but a band of rows usually sees a
much smaller part of it (Backgammon x4: the scene -6.6 .. +2.4 px, D = 12, J = 4; a central
32-row band -2.1 .. +1.0 px, D = 4, J = 2).  A frame for a range wider than the band's wastes
dense rows and channels and spreads the threshold over directions the band has not got.
Here each band gets the smallest frame its own disparity maps need: the 1st-99th percentile
of the guide's per-pixel maps of the band (a robust local histogram; no margin: the guide
carries what the tails hold), rounded outward to 0.1 px and kept within the scene's range.
The plan, its preset iterations (by J) and the frame follow from that range as for a scene,
but only where that saves a scale: a band whose range needs as many scales as the scene's
keeps the scene's plan (measured on 32-row bands: with the same J the band's own range lost
0.09-0.33 dB on Lytro x2 / x4 and Tower x4 and gained at most 0.06, while one scale fewer
gained -0.09..+0.92 dB and ran 2-80x faster; README "Frames fitted to each band of rows").

Only the guided solve has maps per band, so only it fits frames per band.  Row passes are
kept for the last few plans (a solver and its device buffers each).
"""

from __future__ import annotations

import dataclasses
import math
from collections import OrderedDict
from typing import Callable

import numpy as np

from .epi import EPIPlan
from .options import Options
from .pipeline import ensemble_details

__all__ = ["band_range", "plan_key", "solver_key", "BandFrames"]

PERCENTILES = (1.0, 99.0)
STEP = 0.1  # px: band ranges are rounded outward to this, so neighbouring bands share plans
KEEP = 3  # row passes kept (each holds a solver and, on a device, its buffers)


def band_range(maps: np.ndarray, scene: tuple[float, float]) -> tuple[float, float]:
    """The disparity range a band's maps need, within the scene's range (px between inputs)."""
    values = np.asarray(maps, dtype=np.float64)
    values = values[np.isfinite(values)]
    if values.size == 0:
        return scene
    lo, hi = np.percentile(values, PERCENTILES)
    lo = math.floor(lo / STEP + 1e-9) * STEP
    hi = math.ceil(hi / STEP - 1e-9) * STEP
    lo, hi = max(lo, scene[0]), min(hi, scene[1])
    if hi < lo:  # the maps lie outside the given range: keep the scene's
        return scene
    return round(lo, 6), round(hi, 6)


def plan_key(plan: EPIPlan, settings: Options) -> tuple:
    """What a row pass depends on: the plan (geometry and frame) and the resolved settings."""
    return plan, repr(settings)


def solver_key(key: tuple) -> tuple:
    """What the solver of a row pass (its :func:`plan_key`, and anything after) depends on: the
    EPI size, the known rows and the settings, not the range or the shears (those are the row
    pass's), so plans that differ only there (windows of one J) share a solver and its device
    engines (programs, filters, buffers)."""
    plan = dataclasses.replace(key[0], width=0, dmin=0.0, dmax=0.0, left=0.0, shear="")
    return (plan,) + tuple(key[1:])


class BandFrames:
    """Chooses the row pass for each band from its maps.

    ``fit(range) -> (plan, settings)`` resolves a range as for a scene; ``build(plan,
    settings, solver) -> RowPass`` makes the row pass (spectra, and its solver unless it is
    given one: a kept pass's of the same :func:`solver_key`).  Used by
    :func:`lfcl.pipeline.run_blocks` through :meth:`for_band`; Dask clients call :meth:`fit_band`
    and the workers build their own row passes.
    """

    def __init__(self, scene: tuple[float, float], scene_plan: tuple[EPIPlan, Options], fit: Callable,
                 build: Callable, scene_pass=None, keep: int = KEEP):
        self.scene = scene
        self.scene_plan = scene_plan  # (plan, settings) of the scene's range, as the caller resolved them
        self.fit = fit
        self.build = build
        self.keep = keep
        self._passes: OrderedDict = OrderedDict()
        if scene_pass is not None:  # the caller's row pass for the scene's plan, reused by bands that need it
            self._passes[plan_key(*scene_plan)] = scene_pass
        self.scales_used: dict[int, int] = {}  # J -> bands solved with it
        self._dropped = [0, 0]  # ensemble blocks and strayed ones of the row passes dropped from the cache

    def fit_band(self, maps: np.ndarray) -> tuple[EPIPlan, Options]:
        plan, settings = self.fit(band_range(maps, self.scene))
        if plan.scales >= self.scene_plan[0].scales:  # no scale saved: the scene's frame
            plan, settings = self.scene_plan
        self.scales_used[plan.scales] = self.scales_used.get(plan.scales, 0) + 1
        return plan, settings

    def for_band(self, maps: np.ndarray | None):
        if maps is None:
            raise ValueError("frames fitted per band need the band's disparity maps (the guided solve)")
        return self.for_band_plan(*self.fit_band(maps))

    def for_band_plan(self, plan: EPIPlan, settings: Options):
        """The row pass of a fitted plan (kept for the next bands that fit the same)."""
        key = plan_key(plan, settings)
        if key in self._passes:
            self._passes.move_to_end(key)
        else:
            shared = solver_key(key)
            solver = next((p.solver for k, p in self._passes.items() if solver_key(k) == shared), None)
            while len(self._passes) >= self.keep:
                dropped = self._passes.popitem(last=False)[1]
                self._dropped[0] += dropped.ensemble_blocks
                self._dropped[1] += dropped.ensemble_strayed
            self._passes[key] = self.build(plan, settings, solver)
        return self._passes[key]

    def details(self) -> dict:
        return {"frame_fit": "band", "bands_per_scales": {f"J={j}": k for j, k in sorted(self.scales_used.items())},
                **ensemble_details(self._dropped[0] + sum(p.ensemble_blocks for p in self._passes.values()),
                                   self._dropped[1] + sum(p.ensemble_strayed for p in self._passes.values()))}
