"""Disparity guidance: a depth-image-based render of every dense row as the solver's first
estimate and as confidence-weighted soft data.

The plain solve starts from interpolation along the pre-sheared EPI and must rebuild every
line from the captured rows alone; at large disparity it converges slowly and stays below
depth-based rendering (DIBR).  A guided solve starts from the DIBR render of every dense
row (:func:`lfcl.baselines.warp_pair`, per-view disparity maps estimated or given) and
keeps pulling each pixel toward it in the data step with a weight that says how far the
render can be trusted:

* where both neighbouring inputs see the pixel and agree once warped (photo-consistency),
  ``exp(-(|a - b| / sigma)^2)`` (the mean absolute difference over the colour channels);
* where only one input sees it (a disocclusion, or a nearer surface in one view),
  ``single``; but ``edge`` where the other input's view of it falls outside its image
  (content entering the frame at the EPI's ends, where nothing is occluded);
* where neither does (a hole filled from the background), 0.

Where the maps' disparity is small, each pixel of the render also weighs the inputs taken
unshifted (their plain blend) against the warped ones, by which hypothesis makes the two
inputs agree (:func:`unshifted_weight`, ``GuideOptions.unshifted``): wrong maps on little
texture and detail that does not move with the scene (a lenslet camera's) then cost less.
Where the inputs' leave-one-out says it pays, the render also mixes in the next input on each
side where it sees the same surface and agrees (``GuideOptions.outer``,
:func:`lfcl.baselines.add_outer_views`), which averages the cameras' noise over four views.

So the sparse prior repairs holes, occlusion edges and depth errors, where the render is
not photo-consistent, and leaves what the render got right.  The output views mix the two
again: the render with weight ``keep`` x confidence, but at least ``keep_floor`` where both
inputs see the pixel (there the render's blend of two views and the solve are two estimates
with partly independent errors, and their mean beats the solve alone on 9 of the 11 cases of
``bench/tradeoff.py``; README "What the guide changes"), and optionally
(``small_change``, :func:`change_weight`) more where the solve changes the render by little.
Starting from the render alone, with no soft data, does not work: with low thresholds the iteration converges to the
frame's linear (band-limited) interpolation and forgets the render (Tower x2, 8 rows: the
render 39.5 dB, 10 iterations later 30.9 dB; measured, README).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from .baselines import (
    INTERPOLATIONS,
    add_outer_views,
    choose_interpolation,
    choose_outer,
    median_pair_difference,
    warp_pair,
)
from .checks import check_number
from .disparity import DEFAULT_MATCHER, MATCHERS

__all__ = ["GuideOptions", "DenseRender", "render_dense", "consistency_sigma", "noise_level",
           "resolve_render", "light_field_guide", "unshifted_weight", "change_weight", "OUTER_CHOICES"]


# The unshifted hypothesis (GuideOptions.unshifted, README "The unshifted hypothesis"): its
# disparity limit in px between inputs (from the renders of ``python bench/unshifted.py`` and
# the disparity sweep, ``python bench/slopes.py``: a wider limit gains on real bands but lets
# blends in where the maps are nearly right and the inputs disagree unshifted, which costs a
# sharp, finely textured layer at 2.33 px between inputs 3-4 dB), the softmin's temperature
# as a share of the photo-consistency scale, and the costs' window along the row.
UNSHIFTED_LIMIT = 2.0
UNSHIFTED_TEMPERATURE = 0.5
UNSHIFTED_RADIUS = 2  # the costs are averaged over 2 r + 1 px along the row
# the outer views' photometric spread (lfcl.baselines.mix_outer_views) in photo-consistency
# scales: with the adaptive scale (4 x the median difference of two aligned inputs) this is
# DIBR's OUTER_SPREAD, 8 x that median (README "The outer views")
OUTER_SPREAD_SIGMAS = 2.0
OUTER_CHOICES = ("auto", "on", "off")


@dataclass(frozen=True)
class GuideOptions:
    """How much the solver trusts the render (defaults measured, README "Guidance")."""

    sigma: float = 0.005  # photo-consistency scale, fraction of the data range; with ``adaptive`` a floor
    adaptive: float = 4.0  # if > 0: sigma = max(sigma, adaptive * median |a - b| over the pixels both inputs see)
    single: float = 0.0  # weight of pixels only one input sees (a disocclusion, or a nearer surface in one view)
    # weight of pixels only one input sees because the other's view of them is outside its
    # image (content entering the frame at an EPI's ends: no occlusion to doubt; README "Guidance")
    edge: float = 1.0
    strength: float = 1.0  # overall factor on the weights
    keep: float = 1.0  # output = keep c render + (1 - keep c) solved on the synthesised views
    keep_floor: float = 0.5  # c in that mix is at least this where both inputs see the pixel
    # the render's weight in that mix rises toward 1 where the solve changes the render by less
    # than about this share of the EPI's range (change_weight: the sparse prior's small
    # changes are mostly its own noise, its repairs of holes and edges large); 0: off
    small_change: float = 0.0
    # the solve's change to the render is sheared back onto the unsheared render, so the render
    # never takes the EPI shear's two fractional shifts (False: the solved EPI is sheared back
    # whole, as before 2026-12-21; README "Guidance")
    residual: bool = True
    refine_maps: bool = False  # sub-pixel refinement of the estimated maps (lfcl.disparity.refine_disparity)
    # the estimated maps' matcher (lfcl.disparity.MATCHERS): "two-sided-halfshift", the hybrid
    # sub-pixel fit with its bias cancelled; "two-sided" reproduces lfcl's maps before 2026-12-24,
    # "two-sided-parabola" those before 2026-12-22's hybrid fit
    matcher: str = DEFAULT_MATCHER
    # the render's row sampler: cubic | lanczos3 | lanczos6 | auto (chosen once per light field from the
    # inputs, lfcl.baselines.choose_interpolation; README "The render's interpolation")
    interpolation: str = "auto"
    # the unshifted hypothesis: where the render's disparity is at most this many px between
    # inputs, a pixel takes the inputs' linear blend as far as the two inputs agree better
    # unshifted than warped through the maps (0: never; README "The unshifted hypothesis")
    unshifted: float = UNSHIFTED_LIMIT
    # the outer views: the render also mixes in the next input on each side where it sees the
    # same surface and agrees (lfcl.baselines.add_outer_views): on | off | auto (on where a
    # leave-one-out on the inputs says they predict the inputs better, once per light field;
    # README "The outer views")
    outer: str = "auto"

    def __post_init__(self):
        if self.interpolation not in ("auto",) + INTERPOLATIONS:
            raise ValueError(f"GuideOptions.interpolation must be auto or one of {', '.join(INTERPOLATIONS)}, "
                             f"got {self.interpolation!r}")
        if self.matcher not in MATCHERS:
            raise ValueError(f"GuideOptions.matcher must be one of {', '.join(MATCHERS)}, got {self.matcher!r}")
        if self.outer not in OUTER_CHOICES:
            raise ValueError(f"GuideOptions.outer must be one of {', '.join(OUTER_CHOICES)}, got {self.outer!r}")
        for name in ("sigma", "adaptive", "strength", "unshifted"):
            check_number(f"GuideOptions.{name}", getattr(self, name), minimum=0)
        for name in ("single", "edge", "keep", "keep_floor", "small_change"):
            check_number(f"GuideOptions.{name}", getattr(self, name), minimum=0, maximum=1)

    def with_render(self, interpolation: str, outer: bool) -> GuideOptions:
        """These options with the ``"auto"`` sampler and outer-view choice replaced by the
        ones given (chosen for a light field or a grid); fields already set stay."""
        return replace(self, interpolation=interpolation if self.interpolation == "auto" else self.interpolation,
                       outer=("on" if outer else "off") if self.outer == "auto" else self.outer)


class DenseRender(NamedTuple):
    """The render of every dense row: ``values`` ((n - 1) D + 1, H, W, C), ``confidence``
    ((n - 1) D + 1, H, W) in [0, 1] (the solver's data weight; 1 on the inputs' rows) and
    ``both``: the pixels both neighbouring inputs see (blended, not one view or a hole)."""

    values: np.ndarray
    confidence: np.ndarray
    both: np.ndarray

    def keep_weight(self, options: GuideOptions) -> np.ndarray:
        """The render's weight in the output views: ``keep`` x confidence, at least
        ``keep_floor`` where both inputs see the pixel (1 on the inputs' rows)."""
        floor = np.where(self.both, np.float32(options.keep_floor), np.float32(0.0))
        return np.clip(options.keep * np.maximum(self.confidence, floor), 0.0, 1.0).astype(np.float32)


def change_weight(change: np.ndarray, span: np.ndarray | float, small_change: float) -> np.ndarray:
    """The render's least weight in the output where the solve changes it by ``change``:
    ``exp(-(|change| / (small_change span))^2)``, 1 where the solve leaves the render and
    falling to 0 where it changes it by several ``small_change`` of the EPI's range ``span``
    (``GuideOptions.small_change``; 0: no weight)."""
    if small_change <= 0:
        return np.zeros(np.shape(change), dtype=np.float32)
    return np.exp(-np.square(np.abs(change) / (small_change * np.asarray(span)))).astype(np.float32)


def noise_level(floats: np.ndarray) -> float:
    """Robust estimate of the pixel noise (standard deviation, in the data's units) from the
    horizontal second differences of the views (median absolute deviation, Gaussian-scaled)."""
    d = floats[:, :, 2:] - 2 * floats[:, :, 1:-1] + floats[:, :, :-2]
    if d.size == 0:
        return 0.0
    return float(np.median(np.abs(d)) / 0.6745 / np.sqrt(6.0))


def resolve_render(options: GuideOptions, floats: np.ndarray, maps: np.ndarray) -> GuideOptions:
    """``options`` with an ``"auto"`` sampler replaced by the one these views and maps choose
    (:func:`lfcl.baselines.choose_interpolation`), then an ``"auto"`` outer-view choice by
    theirs with that sampler (:func:`lfcl.baselines.choose_outer`); unchanged otherwise.
    Called once for the whole light field, so that bands solved apart (and Dask workers)
    render alike."""
    interpolation = choose_interpolation(floats, maps) if options.interpolation == "auto" else options.interpolation
    outer = options.outer == "auto" and choose_outer(floats, maps, interpolation)
    return options.with_render(interpolation, outer)


def light_field_guide(options: GuideOptions, floats: np.ndarray, maps: np.ndarray,
                      scale: float | np.ndarray = 1.0) -> tuple[GuideOptions, float]:
    """What every band of a light field's guided solve shares, from its views and maps (or a
    sample of their rows): the options with the render's sampler and outer views resolved
    (:func:`resolve_render`), and the photo-consistency scale
    (:func:`consistency_sigma`)."""
    options = resolve_render(options, floats, maps)
    return options, consistency_sigma(floats, maps, options, scale)


def _inverse_scale(scale: float | np.ndarray, channels: int) -> np.ndarray:
    per_channel = np.broadcast_to(np.asarray(scale, dtype=np.float64), (channels,))
    return (1.0 / np.where(per_channel > 0, per_channel, 1.0)).astype(np.float32)


def consistency_sigma(floats: np.ndarray, maps: np.ndarray, options: GuideOptions = GuideOptions(),
                      scale: float | np.ndarray = 1.0, max_rows: int = 64) -> float:
    """The photo-consistency scale for a whole light field: ``sigma``, or with ``adaptive``
    at least ``adaptive`` x the median difference of the two warped inputs where both see the
    pixel, half-way between inputs, on up to ``max_rows`` image rows spread over the image
    (one figure for every band, so bands solved apart agree)."""
    if options.adaptive <= 0:
        return max(options.sigma, 1e-12)
    if options.interpolation == "auto":
        options = replace(options, interpolation=choose_interpolation(floats, maps))
    typical = median_pair_difference(floats, maps, options.interpolation, _inverse_scale(scale, floats.shape[-1]),
                                     max_rows)
    return max(options.sigma, options.adaptive * typical, 1e-12)


def _row_mean(x: np.ndarray, radius: int) -> np.ndarray:
    """Mean over 2 radius + 1 px along each image row (the last axis), edge-replicated: along
    rows only, so that bands of rows rendered apart agree."""
    k = 2 * radius + 1
    padded = np.pad(x, [(0, 0)] * (x.ndim - 1) + [(radius + 1, radius)], mode="edge")
    sums = padded.cumsum(axis=-1)
    return (sums[..., k:] - sums[..., :-k]) / k


def unshifted_weight(warped_cost: np.ndarray, unshifted_cost: np.ndarray, disparity: np.ndarray,
                     both: np.ndarray, temperature: float, limit: float) -> np.ndarray:
    """Per pixel, how much of the inputs' unshifted blend the render takes: a softmin of the
    two hypotheses' costs w and u (the two inputs' mean absolute difference over 5 px of the
    row, warped through the maps and unshifted), ``1 / (1 + exp(-(w^2 - u^2) / temperature^2))``,
    where both inputs see the pixel and its disparity is at most ``limit`` px between inputs;
    0 elsewhere.

    Where the maps are right, warping makes the inputs agree and the blend gets ~0; where the
    inputs agree better as they are (noisy or wrong maps on little texture, a lenslet camera's
    shared detail, content that does not move), the blend is the better estimate.  The
    limit keeps the blend out where the scene moves, where it ghosts.
    """
    warped = _row_mean(warped_cost, UNSHIFTED_RADIUS)
    unshifted = _row_mean(unshifted_cost, UNSHIFTED_RADIUS)
    z = np.clip((warped**2 - unshifted**2) / max(temperature, 1e-12) ** 2, -50.0, 50.0)
    weight = 1.0 / (1.0 + np.exp(-z))
    return np.where(both & (np.abs(disparity) <= limit), weight, 0.0)


def render_dense(floats: np.ndarray, maps: np.ndarray, dense_step: int, options: GuideOptions = GuideOptions(),
                 scale: float | np.ndarray = 1.0, sigma: float | None = None) -> DenseRender:
    """DIBR render, confidence and the pixels both inputs see, for every dense row between the inputs.

    floats: (n, H, W, C) views; maps: (n, H, W) disparity in px between consecutive inputs;
    ``scale``: the data range, one per channel or for all (the channels' differences are
    measured relative to it, so HDR channels of any magnitude weigh alike); ``sigma``: the
    photo-consistency scale (default :func:`consistency_sigma` of these rows); an ``"auto"``
    interpolation or outer-view choice is made from these rows (the library resolves them once
    for the light field first, :func:`resolve_render`).  Returns a
    :class:`DenseRender`: values float32 (the inputs on rows 0, D, 2D, ...), confidence float32.
    """
    n, h, w, c = floats.shape
    dense = (n - 1) * dense_step + 1
    values = np.empty((dense, h, w, c), np.float32)
    inverse_scale = _inverse_scale(scale, c)
    options = resolve_render(options, floats, maps)
    if sigma is None:
        sigma = consistency_sigma(floats, maps, options, scale)
    differences = np.zeros((dense, h, w), np.float32)
    kind = np.zeros((dense, h, w), np.int8)  # 2: both inputs see the pixel, 1: one does, 0: a hole
    beyond = np.zeros((dense, h, w), bool)  # one sees it, the other's view of it is outside its image
    if options.unshifted > 0:  # the two inputs' difference unshifted: one per gap, whatever the row in it
        unshifted_costs = (np.abs(np.diff(floats, axis=0)) * inverse_scale).mean(axis=-1)
    for r in range(dense):
        i, k = divmod(r, dense_step)
        if k == 0:
            values[r] = floats[i]
            continue
        t = k / dense_step
        pair = warp_pair(floats, maps, i, t, interpolation=options.interpolation)
        image, mix, disparity = pair.blend()
        differences[r] = (np.abs(pair.a - pair.b) * inverse_scale).mean(axis=-1)
        if options.unshifted > 0:
            weight = unshifted_weight(differences[r], unshifted_costs[i], disparity, mix,
                                      UNSHIFTED_TEMPERATURE * sigma, options.unshifted)[..., None]
            image = (1 - weight) * image + weight * ((1 - t) * floats[i] + t * floats[i + 1])
        if options.outer == "on":  # after the unshifted hypothesis: they join the two-view hypothesis it chose
            image = add_outer_views(floats, maps, i, t, image, mix, disparity, options.interpolation,
                                    OUTER_SPREAD_SIGMAS * sigma, inverse_scale)
        values[r] = image
        kind[r] = np.where(mix, 2, np.where(pair.va | pair.vb, 1, 0))
        beyond[r] = pair.beyond_frame()
    inner = kind == 2
    agree = np.exp(-((differences / sigma) ** 2))
    one_view = np.where(beyond, options.edge, options.single)
    confidence = options.strength * np.where(inner, agree, np.where(kind == 1, one_view, 0.0))
    confidence[::dense_step] = 1.0
    inner[::dense_step] = True
    return DenseRender(values, np.clip(confidence, 0.0, 1.0).astype(np.float32), inner)
