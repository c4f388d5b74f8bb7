"""Baselines that lfcl is compared against (the comparison of the ICIP 2015 paper).

* ``blend``: distance-weighted linear blending of the two nearest input views (no
  geometry at all; strong when the disparity between inputs is small).
* ``dibr``: depth-image-based rendering: the disparity maps of the two nearest inputs are
  forward-warped to the novel view (nearest pixel, z-ordered: the larger disparity, the
  nearer surface, wins), each input is then sampled through its warped map (sub-pixel, so
  small shifts are not rounded away: Keys cubic, Lanczos-3, or ``"auto"``: whichever of the
  two predicts the inputs better, :func:`choose_interpolation`), the two are blended by
  distance where both see the same surface (the nearer wins otherwise), and the holes left
  by disocclusion are filled from the background side of the row.  With ground-truth disparity it
  is the strongest geometric baseline; with estimated disparity it shows what depth errors
  cost.

Disparities are in px between consecutive *input* views, HCI sign: content at x in view i
is at x - d in view i + 1.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from .disparity import DEFAULT_MATCHER, disparity_maps
from .epi import sample_rows

__all__ = ["blend", "dibr", "blend_grid", "dibr_grid", "warp_pair", "warp_view", "WarpedPair", "forward_warp",
           "fill_holes", "INTERPOLATIONS", "choose_interpolation", "interpolation_errors", "choose_render_for",
           "SamplerEvidence", "OuterEvidence", "outer_view_errors", "outer_test_weight", "choose_outer",
           "add_outer_views", "mix_outer_views", "median_pair_difference", "OUTER_SPREAD"]

# the render's row samplers (lfcl.epi.sample_rows).  Lanczos-3 keeps more fine texture at
# fractional shifts and is 0.01-0.32 dB stronger on the clean scenes of bench/tradeoff.py;
# Keys cubic smooths a little and is 0.07-0.11 dB stronger on the Lytro scene; Lanczos-6
# shifts a texture that the maps follow exactly 8-10 dB more faithfully (the disparity
# sweep) but rings on real scenes' map errors, 0.01-0.27 dB below Lanczos-3 on 11 of the 13
# cases (README "The render's interpolation"), so "auto" asks the inputs (choose_interpolation)
INTERPOLATIONS = ("cubic", "lanczos3", "lanczos6")
REFERENCE_SAMPLER = "lanczos3"  # what the render takes unless the inputs show another kernel clearly better


def _dense_row(views: np.ndarray, rate: int, between) -> np.ndarray:
    """((n - 1) * rate + 1, ...) views in the dtype of ``views``: the inputs copied, the view
    at fraction t between inputs i and i + 1 from ``between(i, t)`` (float64)."""
    n = views.shape[0]
    out = np.empty(((n - 1) * rate + 1,) + views.shape[1:], dtype=views.dtype)
    for k in range(len(out)):
        i, r = divmod(k, rate)
        if r == 0:
            out[k] = views[i]
            continue
        v = between(i, r / rate)
        if views.dtype.kind in "ui":
            info = np.iinfo(views.dtype)
            v = np.clip(np.rint(v), info.min, info.max)
        out[k] = v
    return out


def blend(views: np.ndarray, rate: int) -> np.ndarray:
    """Linear blending of the two nearest inputs: (n, ...) -> ((n - 1) * rate + 1, ...)."""
    views = np.asarray(views)
    floats = views.astype(np.float64)
    return _dense_row(views, rate, lambda i, t: (1 - t) * floats[i] + t * floats[i + 1])


def forward_warp(values: np.ndarray, disparity: np.ndarray, shift: float):
    """Splat ``values`` (H, W[, C]) to the view ``shift`` input spacings away.

    A pixel at x lands on round(x - shift * d(x)); where several land on one pixel the
    largest disparity (the nearest surface) wins.  Returns (warped, warped disparity,
    valid mask); pixels nothing landed on are holes (valid False).
    """
    h, w = disparity.shape
    x = np.arange(w)[None, :]
    target_x = np.rint(x - shift * disparity).astype(np.int64)
    inside = (target_x >= 0) & (target_x < w)
    rows = np.broadcast_to(np.arange(h)[:, None], (h, w))
    flat_target = (rows * w + target_x)[inside]
    flat_source = (rows * w + x)[inside]
    d_src = disparity[inside]
    # z-order: sort by target, then disparity; the last entry per target is the nearest
    order = np.lexsort((d_src, flat_target))
    flat_target, flat_source = flat_target[order], flat_source[order]
    last = np.ones(flat_target.size, dtype=bool)
    last[:-1] = flat_target[1:] != flat_target[:-1]
    tgt, src = flat_target[last], flat_source[last]
    flat_values = values.reshape(h * w, -1)
    warped = np.zeros_like(flat_values)
    warped[tgt] = flat_values[src]
    warped_d = np.full(h * w, -np.inf, dtype=np.float64)
    warped_d[tgt] = disparity.reshape(-1)[src]
    valid = np.zeros(h * w, dtype=bool)
    valid[tgt] = True
    return warped.reshape(values.shape), warped_d.reshape(h, w), valid.reshape(h, w)


def _nearest_valid(valid: np.ndarray, from_left: bool) -> np.ndarray:
    """Per pixel, the column of the nearest valid pixel on its left (or right) in its row; -1 if none."""
    h, w = valid.shape
    idx = np.where(valid, np.arange(w)[None, :], -1 if from_left else w)
    if from_left:
        out = np.maximum.accumulate(idx, axis=1)
    else:
        out = np.minimum.accumulate(idx[:, ::-1], axis=1)[:, ::-1]
        out = np.where(out == w, -1, out)
    return out


def _valid_neighbours(valid: np.ndarray, disparity: np.ndarray):
    """Per pixel, the columns of the nearest valid pixels on its left and right (-1 if none)
    and their disparities (meaningless where the column is -1)."""
    left = _nearest_valid(valid, True)
    right = _nearest_valid(valid, False)
    rows = np.arange(valid.shape[0])[:, None]
    return left, right, disparity[rows, np.maximum(left, 0)], disparity[rows, np.maximum(right, 0)]


def fill_holes(image: np.ndarray, disparity: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Fill holes from the valid neighbour on the row whose disparity is smaller (the
    background, which is what a disocclusion uncovers); rows with no valid pixel stay 0."""
    left, right, d_left, d_right = _valid_neighbours(valid, disparity)
    d_left = np.where(left >= 0, d_left, np.inf)
    d_right = np.where(right >= 0, d_right, np.inf)
    pick = np.where(d_left <= d_right, left, right)
    pick = np.where(pick < 0, np.maximum(left, right), pick)
    out = image.copy()
    holes = ~valid & (pick >= 0)
    yy, xx = np.nonzero(holes)
    out[yy, xx] = image[yy, pick[yy, xx]]
    return out


def fill_cracks(disparity: np.ndarray, valid: np.ndarray, max_gap: int = 2, tolerance: float = 1.0):
    """Close the cracks of a forward-warped disparity map: holes of at most ``max_gap`` px
    between two valid pixels whose disparities differ by at most ``tolerance`` px (one
    surface, stretched, or target pixels that rounding skipped: at t = 1/2 an integer
    disparity lands every pixel on x - 1/2, half of them on one target), filled with the
    linear interpolation of the two.  A disocclusion (a jump of disparity across the hole)
    stays a hole.  Returns (disparity, valid), new arrays."""
    left, right, d_left, d_right = _valid_neighbours(valid, disparity)
    gap = right - left - 1
    crack = ~valid & (left >= 0) & (right >= 0) & (gap <= max_gap)
    crack &= np.abs(d_left - d_right) <= tolerance
    x = np.arange(valid.shape[1])[None, :]
    frac = (x - left) / np.maximum(right - left, 1)
    filled = np.where(crack, (1 - frac) * d_left + frac * d_right, disparity)
    return filled, valid | crack


def _sample_rows(image: np.ndarray, x: np.ndarray, interpolation: str = "cubic") -> np.ndarray:
    """image (H, W[, C]) sampled at real column positions x (H, W), clamped to the image,
    with lfcl's own row sampler (``interpolation``: one of INTERPOLATIONS; linear
    interpolation blurs fine texture by up to 1.5 dB)."""
    x = np.clip(x, 0, image.shape[1] - 1)
    if image.ndim == 3:  # channels last -> the sampler's (..., rows, columns)
        return np.moveaxis(sample_rows(np.moveaxis(image, -1, 0), x, interpolation), 0, -1)
    return sample_rows(image, x, interpolation)


@dataclass
class WarpedPair:
    """The view at fraction t between inputs i and i + 1 as each of them sees it (DIBR).

    ``a`` / ``b``: input i / i + 1 sampled through its forward-warped disparity map; ``va`` /
    ``vb``: where that input sees the novel pixel; ``da`` / ``db``: the warped disparities."""

    a: np.ndarray
    b: np.ndarray
    va: np.ndarray
    vb: np.ndarray
    da: np.ndarray
    db: np.ndarray
    t: float

    def beyond_frame(self) -> np.ndarray:
        """The pixels one input sees and the other does not because its view of them falls
        outside its image: content entering the frame between the inputs (where the other
        input's warped map has no pixel for a reason other than an occlusion)."""
        x = np.arange(self.da.shape[-1])
        xb = x - (1 - self.t) * self.da  # where input i + 1 would see what input i sees
        xa = x + self.t * self.db
        outside_b = (xb < 0) | (xb > x[-1])
        outside_a = (xa < 0) | (xa > x[-1])
        return (self.va & ~self.vb & outside_b) | (self.vb & ~self.va & outside_a)

    def blend(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(image, both, disparity): the two blended by distance where they see the same
        surface, the nearer where they disagree by more than 1 px, holes filled from the
        background; ``both`` marks the pixels where the two views are blended."""
        va, vb, da, db, t = self.va, self.vb, self.da, self.db, self.t
        both = va & vb
        near_a = both & (da > db + 1.0)
        near_b = both & (db > da + 1.0)
        mix = both & ~near_a & ~near_b
        wa = np.where(va & ~vb | near_a, 1.0, np.where(mix, 1 - t, 0.0))
        wb = np.where(vb & ~va | near_b, 1.0, np.where(mix, t, 0.0))
        if self.a.ndim == 3:
            wa, wb = wa[..., None], wb[..., None]
        disp = np.where(va & (~vb | (da >= db)), da, db)
        return fill_holes(wa * self.a + wb * self.b, disp, va | vb), mix, disp


def warp_view(floats: np.ndarray, disparities: np.ndarray, j: int, position: float, close_cracks: bool = True,
              interpolation: str = "cubic") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Input j (float views (n, H, W[, C]), maps (n, H, W)) as seen from ``position`` (in input
    spacings, j + s for a shift s): (image, the novel view's disparity as seen from j, where j
    sees the novel pixel).  Novel x is at x + s d in view j; the map is forward-warped and
    z-ordered (:func:`forward_warp`), its cracks closed unless ``close_cracks=False``."""
    shift = position - j
    x = np.arange(floats.shape[2])[None, :].astype(np.float64)
    _, d, valid = forward_warp(disparities[j], disparities[j], shift)
    if close_cracks:  # a crack is not a disocclusion: the input sees it, sample it there
        d, valid = fill_cracks(d, valid)
    return _sample_rows(floats[j], x + shift * np.where(valid, d, 0.0), interpolation), d, valid


def warp_pair(floats: np.ndarray, disparities: np.ndarray, i: int, t: float, close_cracks: bool = True,
              interpolation: str = "cubic") -> WarpedPair:
    """Inputs i and i + 1 (float views (n, H, W[, C]), maps (n, H, W)) warped to fraction t;
    ``close_cracks=False``: the warped maps' cracks stay holes (the baseline before 2026-12);
    ``interpolation``: the row sampler, one of INTERPOLATIONS."""
    if interpolation not in INTERPOLATIONS:
        raise ValueError(f"interpolation must be one of {', '.join(INTERPOLATIONS)}, got {interpolation!r}")
    a, da, va = warp_view(floats, disparities, i, i + t, close_cracks, interpolation)
    b, db, vb = warp_view(floats, disparities, i + 1, i + t, close_cracks, interpolation)
    return WarpedPair(a, b, va, vb, da, db, t)


def mix_outer_views(floats: np.ndarray, disparities: np.ndarray, position: float, inner: tuple[int, ...],
                    outer: tuple[int, ...], image: np.ndarray, both: np.ndarray, disparity: np.ndarray,
                    interpolation: str, spread: float, inverse_scale: np.ndarray | float = 1.0,
                    outer_weight: float = 1.0) -> np.ndarray:
    """The two-view render ``image`` at ``position`` from the ``inner`` inputs (``both``, its
    ``disparity``: :meth:`WarpedPair.blend`) with the ``outer`` inputs mixed in where they see
    the same surface (their warped disparity within 1 px) and both inner inputs blend: each
    view weighs 1 / its distance (as the inner two do in the distance blend) times, for an
    outer one, ``outer_weight x exp(-(|outer - image| / spread)^2)`` (the mean absolute
    difference over the channels, times ``inverse_scale``), so an outer view that disagrees (its larger
    shift carries the maps' errors further, or it sees another surface) drops out.

    The captured views' noise and each one's own sampling error average down over four
    views; where the views are clean and the maps err, the farther views cost instead, which
    :func:`outer_view_errors` tells from the inputs (README "The outer views")."""
    flat = image.ndim == 2
    if flat:
        image = image[..., None]
    weights = np.full(both.shape, sum(1 / abs(position - i) for i in inner))
    total = weights[..., None] * image
    for j in outer:
        if not 0 <= j < len(floats):
            continue
        seen, d, valid = warp_view(floats, disparities, j, position, interpolation=interpolation)
        if flat:
            seen = seen[..., None]
        same = valid & both & (np.abs(np.where(valid, d, 0.0) - disparity) <= 1.0)
        agree = np.exp(-(((np.abs(seen - image) * inverse_scale).mean(axis=-1) / max(spread, 1e-12)) ** 2))
        w = np.where(same, outer_weight * agree / abs(position - j), 0.0)
        total = total + w[..., None] * seen
        weights = weights + w
    out = total / weights[..., None]
    return out[..., 0] if flat else out


def add_outer_views(floats: np.ndarray, disparities: np.ndarray, i: int, t: float, image: np.ndarray,
                    both: np.ndarray, disparity: np.ndarray, interpolation: str, spread: float,
                    inverse_scale: np.ndarray | float = 1.0) -> np.ndarray:
    """:func:`mix_outer_views` for the view at fraction t between inputs i and i + 1: the
    next input on each side, i - 1 and i + 2, mixed into their render."""
    return mix_outer_views(floats, disparities, i + t, (i, i + 1), (i - 1, i + 2), image, both, disparity,
                           interpolation, spread, inverse_scale)


def median_pair_difference(floats: np.ndarray, disparities: np.ndarray, interpolation: str,
                           inverse_scale: np.ndarray | float = 1.0, max_rows: int = 64) -> float:
    """The median over the pixels both inputs see of the two warped inputs' mean absolute
    difference over the channels (times ``inverse_scale``), half-way between consecutive
    inputs, on up to ``max_rows`` image rows spread over the image: how far two views that
    the maps align typically disagree (noise, sampling, the maps' errors); 0 with no such pixel."""
    floats = np.asarray(floats)  # in its own precision: the guide's scale is computed in float32
    rows = spread_rows(floats.shape[1], max_rows)
    sub, sub_maps = floats[:, rows], np.asarray(disparities)[:, rows]
    diffs = []
    for i in range(len(floats) - 1):
        pair = warp_pair(sub, sub_maps, i, 0.5, interpolation=interpolation)
        _, mix, _ = pair.blend()
        difference = np.abs(pair.a - pair.b) * inverse_scale
        diffs.append((difference.mean(axis=-1) if difference.ndim == 3 else difference)[mix])
    values = np.concatenate(diffs) if diffs else np.zeros(0)
    return float(np.median(values)) if values.size else 0.0


def spread_rows(height: int, max_rows: int) -> np.ndarray:
    """Up to ``max_rows`` image row indices spread evenly over ``height`` rows: the sample
    the light-field-wide choices (the render's sampler, the consistency scale) look at."""
    return np.unique(np.linspace(0, height - 1, min(height, max_rows)).round().astype(int))


WHOLE_PIXEL = 0.1  # px: a shift this close to a whole number samples the inputs as they are, either kernel
INFORMATIVE = 0.1  # the least share of the leave-one-out's pixels at fractional shifts for it to decide
# Keys cubic must beat Lanczos-3 by this share of the error: the leave-one-out spans two gaps, so
# its maps err more than the render's and the smoother kernel gains there more than between
# neighbours (where cubic won it by 0.1-0.3 %, Amethyst x8 and Backgammon x4, Lanczos-3 rendered
# the left-out views better; by 1.5 %, Lytro, cubic did: README)
CUBIC_MARGIN = 0.01
# Lanczos-6 must beat Lanczos-3 by this share: the two-gap test's larger map errors count
# against the longer kernel, yet on the central bands where it came within 0.22 % of
# Lanczos-3 (Backgammon x4, Amethyst x8) it rendered the left-out views 0.01-0.19 dB worse;
# where the maps are exact its error is 50-65 % lower (the disparity sweep's layer)
LANCZOS6_MARGIN = 0.01
# the outer views' photometric spread, x the median difference of two aligned inputs
# (median_pair_difference): 4 (the guide's consistency scale) to 16 rendered the left-out
# views of the shared cases alike within 0.08 dB, 8 best on most (README "The outer views")
OUTER_SPREAD = 8.0
# the leave-one-out error, as a share of the inputs' variation, below which they are one
# surface's translations (30 dB): a single layer at whole-pixel disparity with its estimated
# maps 2e-5 - 2.2e-4 (the disparity sweep), 16 layered scenes with occlusions 0.006-0.15
EXACT = 1e-3
TIE = 1e-6  # relative: leave-one-out errors this close are a tie (rounding), which keeps the two-view render


@dataclass
class SamplerEvidence:
    """What the inputs say about the render's sampler (:func:`interpolation_errors`): the
    leave-one-out squared error of each kernel summed over the pixels whose shift is
    fractional (``pixels`` of them, of ``sampled``), where the kernels differ; and, over all
    ``sampled`` pixels, Lanczos-3's squared error (``whole_error``) against the left-out
    inputs' own variation (``signal``: squared deviations from their mean), which says
    whether the inputs are exact translations of each other."""

    errors: dict[str, float]
    pixels: int
    sampled: int
    whole_error: float = 0.0
    signal: float = 0.0

    def __add__(self, other: SamplerEvidence) -> SamplerEvidence:
        return SamplerEvidence({k: self.errors[k] + other.errors[k] for k in INTERPOLATIONS},
                               self.pixels + other.pixels, self.sampled + other.sampled,
                               self.whole_error + other.whole_error, self.signal + other.signal)

    def exact_translation(self) -> bool:
        """The inputs render each other to within EXACT of their variation (30 dB): one
        unoccluded surface moving by whole pixels, every view between a fractional
        translation of it."""
        return self.signal > 0 and self.whole_error <= EXACT * self.signal

    def choice(self, margin: float = CUBIC_MARGIN, lanczos6_margin: float = LANCZOS6_MARGIN) -> str:
        """Lanczos-3 unless the inputs show another kernel rendering them better by its
        margin of Lanczos-3's error (Keys cubic: ``margin``, CUBIC_MARGIN; Lanczos-6:
        ``lanczos6_margin``; the lower error of the two where both do; ``bench/sampler.py``
        scores other margins on held-out cases).  Where the evidence is too thin (fewer than
        3 inputs, or shifts nearly all whole pixels: fewer than INFORMATIVE of them
        fractional) every kernel renders the inputs from each other alike, and a whole-pixel
        leave-one-out cannot show how a kernel renders the views between, at fractional
        shifts: there Lanczos-3, which keeps the detail Keys cubic loses (the disparity
        sweep's whole-pixel points lost ~4 dB with cubic) and rings less than Lanczos-6 at
        occlusions (16 layered scenes at whole-pixel disparities, fast preset: Lanczos-6
        -0.14 ... +0.10 dB, mean -0.02); but Lanczos-6 where the inputs are exact
        translations of each other (:meth:`exact_translation`: no occlusion, every view
        between a fractional translation, which the longer windowed sinc interpolates best:
        the sweep's whole-pixel points, 28.0 -> 36.5 dB at 1 px, D = 4, broadband)."""
        if self.pixels == 0 or self.pixels < INFORMATIVE * self.sampled:
            return "lanczos6" if self.exact_translation() else REFERENCE_SAMPLER
        reference = self.errors[REFERENCE_SAMPLER]
        margins = {"cubic": margin, "lanczos6": lanczos6_margin}
        better = [k for k, m in margins.items() if self.errors[k] < (1 - m) * reference]
        return min(better, key=lambda k: self.errors[k]) if better else REFERENCE_SAMPLER


def interpolation_errors(floats: np.ndarray, disparities: np.ndarray, max_rows: int = 64) -> SamplerEvidence:
    """Leave-one-out on these inputs for each of INTERPOLATIONS: each inner input rendered
    from its two neighbours (their maps doubled: two gaps, so each neighbour moves by the
    input's own disparity), on up to ``max_rows`` image rows spread over the image; the
    squared error summed over the pixels whose disparity is more than WHOLE_PIXEL from a whole
    number.  Evidence from several light fields adds up (``+``: a grid's rows and columns
    make one choice for all, :func:`choose_render_for`)."""
    floats = np.asarray(floats, dtype=np.float64)
    disparities = np.asarray(disparities, dtype=np.float64)
    n, h = floats.shape[:2]
    evidence = SamplerEvidence(dict.fromkeys(INTERPOLATIONS, 0.0), 0, 0)
    if n < 3:
        return evidence
    rows = spread_rows(h, max_rows)
    sub, sub_maps = floats[:, rows], disparities[:, rows]
    for i in range(1, n - 1):
        fractional = np.abs(sub_maps[i] - np.rint(sub_maps[i])) > WHOLE_PIXEL
        errors, whole = {}, 0.0
        for interpolation in INTERPOLATIONS:
            pair = warp_pair(sub[[i - 1, i + 1]], 2 * sub_maps[[i - 1, i + 1]], 0, 0.5, interpolation=interpolation)
            squared = (pair.blend()[0] - sub[i]) ** 2
            errors[interpolation] = float(squared[fractional].sum())
            if interpolation == REFERENCE_SAMPLER:
                whole = float(squared.sum())
        signal = float(((sub[i] - sub[i].mean()) ** 2).sum())
        evidence = evidence + SamplerEvidence(errors, int(fractional.sum()), fractional.size, whole, signal)
    return evidence


@dataclass
class OuterEvidence:
    """What the inputs say about the outer views (:func:`outer_view_errors`): per sampler,
    the leave-one-out squared error with the two inner views and with the outer ones mixed
    in, summed over the ``pixels`` where they differ (both inner views blend)."""

    two: dict[str, float]
    four: dict[str, float]
    pixels: int

    def __add__(self, other: OuterEvidence) -> OuterEvidence:
        return OuterEvidence({k: self.two[k] + other.two[k] for k in self.two},
                             {k: self.four[k] + other.four[k] for k in self.four}, self.pixels + other.pixels)

    def choice(self, interpolation: str) -> bool:
        """Mix the outer views in where they predict the inputs better with this sampler
        (README "The outer views"), by more than rounding (TIE); not on a tie (a scene that
        does not move: every view alike, so the two errors differ in the 12th digit) nor
        without evidence (fewer than 3 inputs, which have no outer views)."""
        return self.pixels > 0 and self.four[interpolation] < (1 - TIE) * self.two[interpolation]


def outer_test_weight(inner: int) -> float:
    """The factor on an outer view's distance weight in the leave-one-out, with ``inner`` (1
    or 2) inner views: ``inner / 3``, which gives the outer views the share of the weight
    they have in the render half-way between two inputs.  There the inner views are 1/2 away
    (weight 2 each) and each outer one 3/2 (weight 2/3), a share m / (6 + m) for m outer
    views; in the leave-one-out the inner views are 1 away and the outer ones 2, a share
    m f / 2 / (inner + m f / 2), equal for f = inner / 3, whatever m.  Unscaled (f = 1) the
    far end of 3 inputs had a third of the prediction where it has a seventh in the render,
    and its error turned the outer views down on 14 of the 67 bands of ``bench/outer.py``
    where they render better (README "The outer views")."""
    return inner / 3


def outer_view_errors(floats: np.ndarray, disparities: np.ndarray, max_rows: int = 64,
                      interpolations: tuple[str, ...] = INTERPOLATIONS) -> OuterEvidence:
    """Leave-one-out on these inputs, for each of ``interpolations``, on up to ``max_rows`` image
    rows spread over the image: each inner input i rendered from i - 1 and i + 1, and again
    with i - 2 and i + 2 mixed in (:func:`mix_outer_views`, their spread OUTER_SPREAD x
    :func:`median_pair_difference`), inputs with no outer neighbour skipped; with 3 inputs,
    which leave no inner input an outer neighbour, each end input rendered from its neighbour
    alone and with the far end mixed in.  The outer views weigh :func:`outer_test_weight`
    of their distance weight, so that they carry the share of the prediction they carry in
    the render.  Fewer than 3 inputs: no evidence.  Evidence from several light fields adds
    up (``+``)."""
    floats = np.asarray(floats, dtype=np.float64)
    disparities = np.asarray(disparities, dtype=np.float64)
    n, h = floats.shape[:2]
    evidence = OuterEvidence(dict.fromkeys(interpolations, 0.0), dict.fromkeys(interpolations, 0.0), 0)
    if n < 3:
        return evidence
    rows = spread_rows(h, max_rows)
    sub, sub_maps = floats[:, rows], disparities[:, rows]
    spreads = {k: OUTER_SPREAD * median_pair_difference(sub, sub_maps, k) for k in interpolations}
    # (the input left out, the inner inputs that render it, the outer ones mixed in)
    tests = ([(0, (1,), (2,)), (2, (1,), (0,))] if n == 3 else
             [(i, (i - 1, i + 1), (i - 2, i + 2)) for i in range(1, n - 1) if i - 2 >= 0 or i + 2 < n])
    pixels = 0
    for target, inner, outer in tests:
        for k in interpolations:
            warped = [warp_view(sub, sub_maps, j, target, interpolation=k) for j in inner]
            if len(warped) == 2:
                (a, da, va), (b, db, vb) = warped
                image, both, disparity = WarpedPair(a, b, va, vb, da, db, 0.5).blend()
            else:
                image, disparity, both = warped[0]
                disparity = np.where(both, disparity, 0.0)
            mixed = mix_outer_views(sub, sub_maps, target, inner, outer, image, both, disparity, k, spreads[k],
                                    outer_weight=outer_test_weight(len(inner)))
            evidence.two[k] += float(((image - sub[target]) ** 2)[both].sum())
            evidence.four[k] += float(((mixed - sub[target]) ** 2)[both].sum())
        pixels += int(both.sum())
    evidence.pixels = pixels
    return evidence


def choose_render_for(light_fields: Iterable[tuple[np.ndarray, np.ndarray]], max_rows: int = 64) -> tuple[str, bool]:
    """One sampler and one outer-view choice for several light fields, (views, maps) each (a
    grid's rows and columns): their :func:`interpolation_errors` and :func:`outer_view_errors`
    added up, then :meth:`SamplerEvidence.choice` and :meth:`OuterEvidence.choice`."""
    sampler = SamplerEvidence(dict.fromkeys(INTERPOLATIONS, 0.0), 0, 0)
    outer = OuterEvidence(dict.fromkeys(INTERPOLATIONS, 0.0), dict.fromkeys(INTERPOLATIONS, 0.0), 0)
    for floats, disparities in light_fields:
        sampler = sampler + interpolation_errors(floats, disparities, max_rows)
        outer = outer + outer_view_errors(floats, disparities, max_rows)
    interpolation = sampler.choice()
    return interpolation, outer.choice(interpolation)


def choose_interpolation(floats: np.ndarray, disparities: np.ndarray, max_rows: int = 64) -> str:
    """The render's row sampler for a light field, from its inputs alone
    (:func:`interpolation_errors`, :meth:`SamplerEvidence.choice`): Lanczos-3 unless Keys
    cubic or Lanczos-6 has a clearly lower leave-one-out error at fractional shifts;
    Lanczos-3 where the inputs cannot tell (fewer than 3, or whole-pixel shifts).  README
    "The render's interpolation"."""
    return interpolation_errors(floats, disparities, max_rows).choice()


def choose_outer(floats: np.ndarray, disparities: np.ndarray, interpolation: str, max_rows: int = 64) -> bool:
    """Whether the render mixes in the outer views for this light field and sampler, from its
    inputs alone (:func:`outer_view_errors` with that sampler only, :meth:`OuterEvidence.choice`)."""
    return outer_view_errors(floats, disparities, max_rows, (interpolation,)).choice(interpolation)


def dibr(views: np.ndarray, rate: int, disparities: np.ndarray, interpolation: str = "cubic",
         outer: bool | str = False, outer_spread: float = OUTER_SPREAD) -> np.ndarray:
    """Render the views between inputs from the two nearest inputs and their disparity maps.

    views: (n, H, W[, C]); disparities: (n, H, W), px between consecutive inputs;
    ``interpolation``: the row sampler, one of INTERPOLATIONS or ``"auto"``
    (:func:`choose_interpolation`); ``outer``: also mix in the next input on each side where
    it agrees (:func:`add_outer_views`, spread ``outer_spread`` x :func:`median_pair_difference`;
    the choice of ``"auto"`` is made at OUTER_SPREAD), True, False (the two-view DIBR of
    9919d92) or ``"auto"`` (:func:`choose_outer`).  Returns
    ((n - 1) * rate + 1, H, W[, C]) in the dtype of ``views`` (inputs copied).
    """
    views = np.asarray(views)
    disparities = np.asarray(disparities, dtype=np.float64)
    if disparities.shape != views.shape[:3]:
        raise ValueError(f"disparities must have shape {views.shape[:3]}, got {disparities.shape}")
    if outer not in (True, False, "auto"):
        raise ValueError(f"outer must be True, False or 'auto', got {outer!r}")
    floats = views.astype(np.float64)
    if interpolation == "auto":
        interpolation = choose_interpolation(floats, disparities)
    if outer == "auto":
        outer = choose_outer(floats, disparities, interpolation)
    spread = outer_spread * median_pair_difference(floats, disparities, interpolation) if outer else 0.0

    def between(i: int, t: float) -> np.ndarray:
        image, both, disparity = warp_pair(floats, disparities, i, t, interpolation=interpolation).blend()
        if outer:
            image = add_outer_views(floats, disparities, i, t, image, both, disparity, interpolation, spread)
        return image

    return _dense_row(views, rate, between)


def _grid_passes(views: np.ndarray, rates: tuple[int, int], row_fn) -> np.ndarray:
    """Apply a row method to every row of a (r, c, H, W[, C]) grid, then to every column of
    the result (images transposed, so vertical parallax is horizontal)."""
    ry, rx = rates
    rows = np.stack([row_fn(row, rx) for row in views]) if rx > 1 else views
    if ry == 1:
        return rows
    cols = [np.swapaxes(row_fn(np.swapaxes(rows[:, j], 1, 2), ry), 1, 2) for j in range(rows.shape[1])]
    return np.stack(cols, axis=1)


def blend_grid(views: np.ndarray, rates: tuple[int, int]) -> np.ndarray:
    """Bilinear blending in the grid (rows, then columns, of linear blending)."""
    return _grid_passes(np.asarray(views), rates, blend)


def dibr_grid(views: np.ndarray, rates: tuple[int, int], max_disparity: int | None = None,
              interpolation: str = "cubic", outer: bool | str = False, matcher: str = DEFAULT_MATCHER) -> np.ndarray:
    """DIBR rows then columns, each pass with lfcl's per-view disparity maps estimated on it
    (``matcher`` as for :func:`lfcl.disparity.disparity_maps`; ``interpolation`` and ``outer``
    as for :func:`dibr`, ``"auto"`` chosen by each pass)."""

    def row_fn(row: np.ndarray, rate: int) -> np.ndarray:
        maps = disparity_maps(row, max_disparity=max_disparity, matcher=matcher)
        return dibr(row, rate, maps, interpolation, outer)

    return _grid_passes(np.asarray(views), rates, row_fn)
