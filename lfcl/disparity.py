"""Estimating the disparity range of a row of views (px between consecutive views).

HCI sign: positive disparity d means content at x in view i appears at x - d in view i + 1.
The estimate is robust rather than exact: a window-based sub-pixel matcher (sum of absolute
differences over a box, parabola fit around the best integer shift) on textured pixels of
a few neighbouring pairs that pass a left-right consistency check and agree with the match two views
apart (2 d), whose low and high percentiles, widened by a margin, give the
range.  The frame only needs the range to be covered, so erring wide costs a little speed,
erring narrow costs quality.

The per-pixel maps of the guide and of DIBR (:func:`disparity_maps`) match each view against
both neighbours at once (README "The disparity maps"); the one-sided pair matcher before
2026-12-22 stays available to reproduce earlier figures.
"""

from __future__ import annotations

import numpy as np

from .epi import _lanczos_weights

__all__ = ["estimate_disparity", "match_disparity", "disparity_maps", "propagate_disparity", "MATCHERS"]


def _box(x: np.ndarray, radius: int) -> np.ndarray:
    """Box sum over (2r+1)^2 windows along the last two axes, edge-replicated."""
    k = 2 * radius + 1
    p = np.pad(x, [(0, 0)] * (x.ndim - 2) + [(radius + 1, radius), (radius + 1, radius)], mode="edge")
    c = p.cumsum(-1).cumsum(-2)
    return c[..., k:, k:] - c[..., :-k, k:] - c[..., k:, :-k] + c[..., :-k, :-k]


def _gray(views: np.ndarray) -> np.ndarray:
    v = np.asarray(views, dtype=np.float32)
    if v.ndim == 4:
        v = v.mean(axis=-1)
    lo, hi = float(v.min()), float(v.max())
    return (v - lo) / (hi - lo) if hi > lo else np.zeros_like(v)


def match_disparity(a: np.ndarray, b: np.ndarray, search: int, radius: int = 4):
    """Per-pixel sub-pixel disparity from view a to the next view b and a confidence mask.

    a(x) ~ b(x - d).  Returns (disparity, confident), both (H, W): confident where the pixel
    is textured (:func:`_textured`) and its best shift is not at the search bound.
    """
    shifts = np.arange(-search, search + 1)
    # the parabola: the pair matcher and the range estimate keep the fit they were measured with
    disparity, interior = _subpixel_minimum(_shift_costs(a, b, 1, shifts, radius), shifts, "parabola")
    return disparity, interior & _textured(a, radius, search)


def _consistent(d_ab: np.ndarray, d_ba: np.ndarray, tol: float = 1.0) -> np.ndarray:
    """Left-right check: the match a -> b lands on a pixel of b that matches back."""
    h, w = d_ab.shape
    x = np.arange(w)[None, :]
    target = np.clip(np.rint(x - d_ab).astype(int), 0, w - 1)
    back = np.take_along_axis(d_ba, target, axis=1)
    return np.abs(d_ab + back) < tol


def estimate_disparity(
    views: np.ndarray,
    *,
    max_disparity: int | None = None,
    pairs: int = 3,
    percentiles: tuple[float, float] = (5.0, 95.0),
    margin: float = 0.5,
) -> tuple[float, float]:
    """Estimate (dmin, dmax) in px between consecutive views of a row.

    views: (n, H, W) or (n, H, W, C).  ``max_disparity`` bounds the search (default W / 8,
    at most 48 px).  The 5th-95th percentiles (plus ``margin``) rather than the extremes:
    content outside the range degrades gracefully, while a range widened by a few outliers
    costs everyone (Amethyst x4, a central band: 33.1 dB with the 1st-99th percentile range,
    35.4 dB with the 5th-95th, blending 32.5 dB).
    """
    gray = _gray(views)
    n, h, w = gray.shape
    if n < 2:
        raise ValueError("need at least 2 views to estimate disparity")
    step = max(1, h // 256)  # matching on every row is not needed for a range
    gray = gray[:, ::step]
    search = int(max_disparity) if max_disparity else int(min(48, max(4, w // 8)))
    picks = np.unique(np.linspace(0, n - 2, min(pairs, n - 1)).round().astype(int))
    samples = []
    for i in picks:
        d, ok = match_disparity(gray[i], gray[i + 1], search)
        d_back, _ = match_disparity(gray[i + 1], gray[i], search)
        ok &= _consistent(d, d_back)
        # a true disparity d between neighbours is 2 d two views apart: random matches are not
        if i + 2 < n:
            d2, ok2 = match_disparity(gray[i], gray[i + 2], 2 * search)
            ok &= ok2 & (np.abs(d2 - 2 * d) < 1.0)
        samples.append(d[ok])
    values = np.concatenate(samples) if samples else np.zeros(0)
    if values.size < 50:
        return (-margin, margin)
    lo, hi = np.percentile(values, percentiles)
    return float(np.floor((lo - margin) * 10) / 10), float(np.ceil((hi + margin) * 10) / 10)


def _fill_rows(d: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """Unconfident pixels take the smaller of the nearest confident values left and right on
    their row (the background: what a disocclusion or an untextured gap usually is); rows
    with no confident pixel take the median of the confident ones."""
    from .baselines import fill_holes

    filled = fill_holes(d, d, ok)  # the neighbour with the smaller disparity is the smaller value
    empty = ~ok.any(axis=1)
    if empty.any():
        filled[empty] = float(np.median(d[ok])) if ok.any() else 0.0
    return filled


def refine_disparity(a: np.ndarray, b: np.ndarray, d: np.ndarray, radius: int = 4, iterations: int = 3) -> np.ndarray:
    """Sub-pixel refinement of a disparity map, a(x) ~ b(x - d(x)), by Gauss-Newton steps on
    the windowed squared difference (Lucas-Kanade along x), b sampled with Lanczos-6.

    The parabola through three SAD costs is biased toward whole pixels ("pixel locking"):
    one broadband layer at 2.33 px came out at 2.18 px (measured), which a depth-based
    render of fine texture pays for dearly; refined, 2.33.
    """
    from .epi import sample_rows

    x = np.arange(a.shape[1], dtype=np.float64)[None, :]
    d = d.astype(np.float64).copy()
    eps = 0.1  # the derivative of the Lanczos interpolant (a central difference of pixels is
    for _ in range(iterations):  # 10x too small at 0.45 cycles/px, and the steps overshoot)
        pos = x - d
        warped = sample_rows(b, pos, "lanczos6")
        slope = (sample_rows(b, pos + eps, "lanczos6") - sample_rows(b, pos - eps, "lanczos6")) / (2 * eps)
        residual = a - warped  # d(a - b(x - d)) / dd = b'(x - d)
        num = _box(residual * slope, radius)
        den = _box(slope * slope, radius)
        step = np.where(den > 1e-9, -num / np.maximum(den, 1e-9), 0.0)
        d += np.clip(step, -0.5, 0.5)
    return d


# "two-sided-halfshift" (the default since 2026-12-24): the two-sided matcher with the hybrid
# sub-pixel fit, its bias cancelled by a second match against the neighbours shifted by half a
# pixel (:func:`_half_shift_cancelled`; on the disparity sweep's natural texture the worst
# point away from the exact-render peaks +0.4 ... +2.2 dB, no such point lower on either
# texture; lfcl's render on 67 real bands +0.019 dB on average, 5 below -0.05 and 11 above
# +0.05; README "The disparity maps"); "two-sided" the same without the cancellation (the
# default from 2026-12-22: the parabola where a match is near exact, the equiangular fit where
# its cost says the shift falls between whole pixels); "two-sided-parabola" and
# "two-sided-equiangular" the same matcher with one fit alone (the parabola locks fractional
# shifts toward whole pixels, the equiangular fit moves exact matches further off) and "pair"
# the one-sided matcher before it, all kept to reproduce earlier figures and as the benches'
# baselines
MATCHERS = ("two-sided-halfshift", "two-sided", "two-sided-parabola", "two-sided-equiangular", "pair")
DEFAULT_MATCHER = MATCHERS[0]  # every signature that takes a matcher defaults to this one name
# each two-sided matcher's sub-pixel fit and whether it cancels the fit's bias by a half-shifted match
TWO_SIDED_FITS = {"two-sided": ("hybrid", False), "two-sided-parabola": ("parabola", False),
                  "two-sided-equiangular": ("equiangular", False), "two-sided-halfshift": ("hybrid", True)}
# Lanczos-3 for the neighbours' half-pixel shift: on one layer of broadband / natural texture
# (0 ... 3 px in sixths) the hybrid fit's largest median bias 0.066 / 0.038 px falls to 0.012 /
# 0.011; a Lanczos-6 shift moved the disparity sweep at D = 4 / 8 by less than 0.1 dB (README
# "Quality against where a disparity falls"), for a longer ringing at real depth edges
HALF_SHIFT_LOBES = 3
# the hybrid fit's cost ratio c1 / max(c0, c2) at and above which it takes the equiangular
# offset alone (below it a linear mix toward the parabola): SAD's ideal V with the true shift
# delta px off the best whole one has ratio |delta| / (1 + |delta|), 0.2 at delta = 1/4, and
# an exact match has 0; 0.1 and 0.2 give the same bias on tests/test_baselines.py's layer,
# 0.34 (the V at delta = 1/2) a larger one (README "The disparity maps")
HYBRID_EXACT = 0.2
# the two-sided matcher trusts a match only within 1 px of the median of the raw map over a
# (2 r + 1)^2 window: a few confident outliers (0.1 % of Amethyst x8's middle view) otherwise
# become the "background" the row fill spreads (4 % of its maps beyond the pair matcher's 1st
# percentile) and widen the band frames' range (README "The disparity maps")
OUTLIER_RADIUS = 4


def _shift_costs(a: np.ndarray, b: np.ndarray, step: int, shifts: np.ndarray, radius: int) -> np.ndarray:
    """costs[k] = box sum of |b(x - step d_k) - a(x)|: view a against a neighbour b that is
    ``step`` views away (negative: to its left), edge-replicated, (len(shifts), H, W)."""
    h, w = a.shape
    pad = abs(step) * int(np.abs(shifts).max()) + 1
    padded = np.pad(b, ((0, 0), (pad, pad)), mode="edge")
    costs = np.empty((len(shifts), h, w), dtype=np.float32)
    for k, d in enumerate(shifts):
        s = step * int(d)
        costs[k] = _box(np.abs(padded[:, pad - s : pad - s + w] - a), radius)
    return costs


def _half_shifted(b: np.ndarray, direction: int, lobes: int = HALF_SHIFT_LOBES) -> np.ndarray:
    """b(x - direction / 2) along the last axis: a windowed-sinc (Lanczos) half-pixel shift,
    its taps normalised to 1, edges replicated."""
    m = np.arange(1 - lobes, lobes + 1)  # b(x - direction m) weighs in at distance m - 1/2
    _, weights = _lanczos_weights(np.asarray(0.5), lobes)  # for taps 1 - lobes .. lobes: the same m
    taps = np.array(weights, dtype=np.float32)
    w, pad = b.shape[-1], lobes + 1
    padded = np.pad(b, ((0, 0), (pad, pad)), mode="edge")
    out = np.zeros(b.shape, dtype=np.float32)
    for k, tap in zip(m, taps):
        s = direction * int(k)
        out += tap * padded[:, pad - s : pad - s + w]
    return out


def _two_sided_costs(gray: np.ndarray, i: int, shifts: np.ndarray, radius: int, half: bool = False) -> np.ndarray:
    """View i's cost volume against both neighbours: where the two sides' best shifts agree
    within 1 px, their sum (two baselines average the noise, and a false match on one side is
    rarely the other side's best too); elsewhere the side whose best cost is lower, doubled (the other
    side's view of the pixel is occluded or leaves its image). An end view has one side.
    ``half``: each neighbour shifted by half a pixel first, so that cost k is that of shift
    ``shifts[k] + 1/2`` (:func:`_half_shift_cancelled`)."""
    n = len(gray)
    sides = [_shift_costs(gray[i], _half_shifted(gray[j], j - i) if half else gray[j], j - i, shifts, radius)
             for j in (i - 1, i + 1) if 0 <= j < n]
    if len(sides) == 1:
        return sides[0]
    left, right = sides
    agree = np.abs(left.argmin(axis=0) - right.argmin(axis=0)) <= 1
    lower = left.min(axis=0) <= right.min(axis=0)
    total = left + right
    right[:, lower] = left[:, lower]
    right *= 2
    total[:, ~agree] = right[:, ~agree]
    return total


def _subpixel_minimum(costs: np.ndarray, shifts: np.ndarray, fit: str,
                      three: tuple[np.ndarray, ...] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The best shift per pixel, refined through its two neighbours' costs, and whether the
    best is inside the searched range (not at a bound).  ``fit="parabola"``: the parabola
    through the three costs; ``"equiangular"``: two lines of equal and opposite slope, the
    steeper side's, through them, the sub-pixel estimator that fits SAD's V-shaped cost
    (Shimizu and Okutomi 2005): one broadband layer 2.33 px apart comes out at 2.25 px, not
    the parabola's 2.16 (pixel locking), but where the best shift matches exactly (cost 0)
    and the two sides' costs differ it moves further off it than the parabola; ``"hybrid"``
    (the default): the parabola's offset where the best cost is 0 against the higher
    neighbour's, the equiangular one from ``HYBRID_EXACT`` of it, linearly between, so both
    cases get the better of the two (README "The disparity maps")."""
    best, inner, c0, c1, c2 = _best_three(costs) if three is None else three
    higher = np.maximum(c0, c2)

    def parabola() -> np.ndarray:
        return _vertex_offset(c0, c2, c0 - 2 * c1 + c2)

    def equiangular() -> np.ndarray:  # a V of slope higher - c1 through the three
        return _vertex_offset(c0, c2, higher - c1)

    if fit == "parabola":
        offset = parabola()
    elif fit == "equiangular":
        offset = equiangular()
    elif fit == "hybrid":  # the parabola where the match is near exact, the V where its cost says it falls between
        weight = _between_weight(c0, c1, c2)
        offset = weight * equiangular() + (1.0 - weight) * parabola()
    else:
        raise ValueError(f"fit must be parabola, equiangular or hybrid, got {fit!r}")
    return shifts[inner] + np.clip(offset, -0.5, 0.5), (best > 0) & (best < len(shifts) - 1)


def _best_three(costs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The best shift's index per pixel, that index kept off the bounds, and the costs there and on either side."""
    best = np.argmin(costs, axis=0)
    inner = np.clip(best, 1, len(costs) - 2)
    c0, c1, c2 = (np.take_along_axis(costs, (inner + k)[None], 0)[0] for k in (-1, 0, 1))
    return best, inner, c0, c1, c2


def _between_weight(c0: np.ndarray, c1: np.ndarray, c2: np.ndarray) -> np.ndarray:
    """0 where the best whole shift matches exactly (its cost 0 against the higher neighbour's),
    1 where the cost ratio says the true shift falls between whole pixels (``HYBRID_EXACT`` and
    above), linearly between: the hybrid fit's and the bias cancellation's weight."""
    return np.clip(c1 / np.maximum(np.maximum(c0, c2), 1e-12) / HYBRID_EXACT, 0.0, 1.0)


def _vertex_offset(c0: np.ndarray, c2: np.ndarray, curvature: np.ndarray) -> np.ndarray:
    """0.5 (c0 - c2) / curvature, the vertex's offset from the best shift; 0 where flat."""
    return np.where(curvature > 1e-12, 0.5 * (c0 - c2) / np.maximum(curvature, 1e-12), 0.0)


def _textured(a: np.ndarray, radius: int, search: int) -> np.ndarray:
    """Pixels worth matching: mean |dI/dx| over the window above 1 % of the grey range and
    the 25th percentile (dark, noisy backgrounds match consistently but wrongly), away from
    the image's ends by the search and the window."""
    grad = _box(np.abs(np.diff(a, axis=1, append=a[:, -1:])), radius)
    texture = grad > max(np.percentile(grad, 25), 0.01 * (2 * radius + 1) ** 2)
    margin = search + radius + 1
    texture[:, :margin] = False
    texture[:, a.shape[1] - margin :] = False
    return texture


def _reference_neighbour(i: int, n: int) -> tuple[int, float]:
    """The neighbour a view's map is checked and refined against: its right one, the last
    view's left one; and the sign that turns a match toward it into HCI disparity."""
    return (i + 1, 1.0) if i + 1 < n else (i - 1, -1.0)


def _maps_consistent(maps: np.ndarray, tol: float = 1.0) -> np.ndarray:
    """Each view's map against its right neighbour's (the last view's against its left one's)
    where its disparity lands there: the check of a match both views agree on."""
    n, _, w = maps.shape
    x = np.arange(w)[None, :]
    ok = np.empty(maps.shape, dtype=bool)
    for i in range(n):
        j, sign = _reference_neighbour(i, n)
        target = np.clip(np.rint(x - sign * maps[i]).astype(int), 0, w - 1)
        ok[i] = np.abs(maps[i] - np.take_along_axis(maps[j], target, axis=1)) < tol
    return ok


def _near_median(x: np.ndarray, radius: int, tolerance: float, chunk: int = 64) -> np.ndarray:
    """Where x (H, W) lies strictly within ``tolerance`` of its median over the (2r+1)^2
    window around it, edge-replicated.  Counted, not sorted: m < x + tol exactly when at
    least half the window (k^2 // 2 + 1 values) is below x + tol, and m > x - tol when as
    many are above x - tol; 13x faster than a partition over the window's stack on a
    1024 x 768 map, with the same result (tested against ``np.median``)."""
    h, w = x.shape
    k = 2 * radius + 1
    half = k * k // 2 + 1
    padded = np.pad(x, radius, mode="edge")
    out = np.empty(x.shape, dtype=bool)
    for y0 in range(0, h, chunk):
        y1 = min(h, y0 + chunk)
        below_hi, above_lo = x[y0:y1] + tolerance, x[y0:y1] - tolerance
        below = np.zeros(below_hi.shape, dtype=np.int16)
        above = np.zeros(below_hi.shape, dtype=np.int16)
        for dy in range(k):
            for dx in range(k):
                v = padded[y0 + dy : y1 + dy, dx : dx + w]
                below += v < below_hi
                above += v > above_lo
        out[y0:y1] = (below >= half) & (above >= half)
    return out


def _pair_maps(gray: np.ndarray, search: int, radius: int, refine: bool) -> np.ndarray:
    """The matcher before 2026-12-22: each view against its right neighbour only (the last
    against its left one, sign flipped), left-right checked by matching back."""
    n = len(gray)
    maps = np.empty(gray.shape, dtype=np.float64)
    for i in range(n):
        j, sign = _reference_neighbour(i, n)
        d, ok = match_disparity(gray[i], gray[j], search, radius)
        d_back, _ = match_disparity(gray[j], gray[i], search, radius)
        ok &= _consistent(d, d_back)
        if refine:
            refined = refine_disparity(gray[i], gray[j], d, radius)
            d = np.where(ok, np.clip(refined, d - 0.5, d + 0.5), d)  # only where the match is trusted
        maps[i] = sign * _fill_rows(d, ok)
    return maps


def _half_shift_cancelled(gray: np.ndarray, i: int, shifts: np.ndarray, radius: int, fit: str,
                          whole: np.ndarray, between: np.ndarray) -> np.ndarray:
    """View i's sub-pixel map with the fit's bias cancelled (Shimizu and Okutomi 2001): the
    same match again with the neighbours shifted by half a pixel, whose estimate (plus 1/2)
    errs the other way, since a fit's bias repeats every pixel and changes sign every half
    pixel; their mean where the two agree within 1/2 px, ``whole`` (the unshifted estimate)
    elsewhere and, by ``between`` (its :func:`_between_weight`), where the whole shift matches
    exactly (the half-shifted match is then the one that falls between pixels, and its
    estimate the one that errs).  Twice the matcher's cost-volume time."""
    half, _ = _subpixel_minimum(_two_sided_costs(gray, i, shifts, radius, half=True), shifts, fit)
    half = half + 0.5
    weight = np.where(np.abs(whole - half) <= 0.5, 0.5 * between, 0.0)
    return whole + weight * (half - whole)


def _two_sided_maps(gray: np.ndarray, search: int, radius: int, refine: bool, fit: str,
                    cancel_bias: bool = False) -> np.ndarray:
    n = len(gray)
    shifts = np.arange(-search, search + 1)
    raw = np.empty(gray.shape, dtype=np.float64)
    ok = np.empty(gray.shape, dtype=bool)
    for i in range(n):
        costs = _two_sided_costs(gray, i, shifts, radius)
        three = _best_three(costs)  # the best whole shift and its costs, for the fit and the cancellation
        raw[i], interior = _subpixel_minimum(costs, shifts, fit, three)
        if cancel_bias:
            raw[i] = _half_shift_cancelled(gray, i, shifts, radius, fit, raw[i], _between_weight(*three[2:]))
        ok[i] = interior & _textured(gray[i], radius, search)
    ok &= _maps_consistent(raw)
    for i in range(n):  # an isolated match that the row fill would spread as "background"
        ok[i] &= _near_median(raw[i], OUTLIER_RADIUS, 1.0)
    maps = np.empty_like(raw)
    for i in range(n):
        d = raw[i]
        if refine:  # a(x) ~ b(x - sign d) with b the reference neighbour
            j, sign = _reference_neighbour(i, n)
            refined = sign * refine_disparity(gray[i], gray[j], sign * d, radius)
            d = np.where(ok[i], np.clip(refined, d - 0.5, d + 0.5), d)
        maps[i] = _fill_rows(d, ok[i])
    return maps


def disparity_maps(views: np.ndarray, *, max_disparity: int | None = None, radius: int = 4,
                   refine: bool = False, matcher: str = DEFAULT_MATCHER) -> np.ndarray:
    """Per-view, per-pixel disparity (n, H, W) in px between consecutive views, for DIBR.

    ``matcher="two-sided-halfshift"`` (the default): each view is matched against both
    neighbours at once (:func:`_two_sided_costs`), the maps are checked against each other (a
    view's disparity must land on a pixel of its neighbour with the same disparity, within 1
    px) and against their local median (``OUTLIER_RADIUS``); the best whole shift is refined
    by the hybrid fit (:func:`_subpixel_minimum`), whose bias a second match against the
    neighbours shifted by half a pixel cancels (:func:`_half_shift_cancelled`).
    ``"two-sided"``: the same without the cancellation (lfcl's maps from 2026-12-22 to
    2026-12-24); ``"two-sided-parabola"`` and ``"two-sided-equiangular"``: by one fit alone
    (lfcl's maps before, and a baseline).
    Against the one-sided ``"pair"`` matcher (each view against its right neighbour, checked
    by matching back; lfcl's maps before 2026-12-22, kept to reproduce earlier figures) it
    lifts DIBR by up to 2.3 dB where one neighbour alone leaves the match ambiguous over a
    wide search (HCI Tower at rate 4, +-14 px; README "The disparity maps", ``python
    bench/maps.py``).
    Optionally (``refine``) refined to sub-pixel accuracy where trusted
    (:func:`refine_disparity`, at most 0.5 px); unconfident pixels are filled along the row
    from the background side.  A block matcher: edges are fattened by about ``radius`` px.
    """
    if matcher not in MATCHERS:
        raise ValueError(f"matcher must be one of {', '.join(MATCHERS)}, got {matcher!r}")
    gray = _gray(views)
    n, h, w = gray.shape
    if n < 2:
        raise ValueError("need at least 2 views to estimate disparity")
    search = int(max_disparity) if max_disparity else int(min(48, max(4, w // 8)))
    if matcher == "pair":
        return _pair_maps(gray, search, radius, refine)
    fit, cancel_bias = TWO_SIDED_FITS[matcher]
    return _two_sided_maps(gray, search, radius, refine, fit, cancel_bias)


def propagate_disparity(center: np.ndarray, center_index: int, n: int) -> np.ndarray:
    """Disparity maps (n, H, W) of a row of views from the map of one of them (a
    ground-truth map given for the centre view only): forward-warped, z-ordered, holes
    filled from the background."""
    from .baselines import fill_holes, forward_warp

    center = np.asarray(center, dtype=np.float64)
    maps = np.empty((n,) + center.shape)
    for i in range(n):
        shift = i - center_index
        if shift == 0:
            maps[i] = center
            continue
        warped, wd, valid = forward_warp(center, center, shift)
        maps[i] = fill_holes(warped, wd, valid)
    return maps
