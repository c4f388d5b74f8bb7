"""A tight directional frame for EPIs, designed in the frequency domain at the EPI size.

Why another frame.  The authors' construction (:mod:`lfcl.shearlets`) is built on a
kSize x kSize grid and zero-padded to the EPI, covers slopes 0 .. 1 px per dense row
whatever the scene's range, and samples directions at 2^j + 1 shears per scale, so with
D = 2^J its finest directions are whole pixels of disparity between inputs.  Here every
channel is a product of smooth windows evaluated directly on the EPI's FFT grid:

* a radial band: Meyer-type profiles P_m(r) (1 up to b 2^m, a C^3 cosine taper to 0 at
  b 2^(m+1)), band j = sqrt(P_j^2 - P_(j-1)^2), the finest band reaching Nyquist; the
  low-pass channel is P_0;
* a direction within the band: windows V(N_j s / sigma - k), k = 0 .. N_j, of the slope
  s = omega_t / omega_x, with V^2 summing to 1 (the same cosine taper), so the wedge is
  exactly the scene's range 0 .. sigma px per dense row (sigma = range / D), not 0 .. 1.

The frame is tight on the wedge (sum over channels of |psi|^2 = 1 there, falling smoothly
to 0 one direction beyond each edge), so synthesis is analysis: no dual to compute or
stabilise, nothing to cache on disk (the spectra take milliseconds to evaluate), and the
number of directions per scale is a free parameter (``density``): N_j = ceil(density x
range x 2^(j - J)), i.e. 1 / density px of disparity between directions at the finest scale.

Spectra are real and even (functions of |omega| and of the slope), as the engine's pair
transform requires.  Channel order: finest scale last before the low-pass, which is last
(as in the authors' frame).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .shearlets import FrameSpectra, kernel_size

__all__ = ["tight_frame_spectra", "directions_per_scale"]

#: centre of the finest band's lower transition, cycles per pixel (the authors' half-band split)
_FINEST = 0.25


def _smooth_step(x: np.ndarray) -> np.ndarray:
    """Meyer's auxiliary function: 0 below 0, 1 above 1, C^3 in between."""
    x = np.clip(x, 0.0, 1.0)
    return x**4 * (35 - 84 * x + 70 * x**2 - 20 * x**3)


def _profile(x: np.ndarray) -> np.ndarray:
    """1 for |x| <= 1, cos(pi/2 step(|x| - 1)) to 0 at |x| = 2."""
    return np.cos(0.5 * np.pi * _smooth_step(np.abs(x) - 1.0))


def _bump(x: np.ndarray) -> np.ndarray:
    """Window on [-1, 1] whose integer translates have squares summing to 1."""
    return np.where(np.abs(x) < 1, np.cos(0.5 * np.pi * _smooth_step(np.abs(x))), 0.0)


def directions_per_scale(scales: int, disparity_range: float, density: float) -> list[int]:
    """Direction intervals N_j of scale j = 1 .. J (N_j + 1 channels each)."""
    return [max(1, math.ceil(density * max(disparity_range, 1e-9) * 2.0 ** (j - scales) - 1e-9))
            for j in range(1, scales + 1)]


@functools.lru_cache(maxsize=8)
def tight_frame_spectra(scales: int, shape: tuple[int, int], slope: float, directions: tuple[int, ...]
                        ) -> FrameSpectra:
    """Spectra (K, H, W // 2 + 1) of the tight frame at an EPI size.

    slope: the wedge's upper edge sigma, px per dense row (0 < sigma <= 1); directions: N_j
    for j = 1 .. J (:func:`directions_per_scale`).  Thresholds scale like the authors'
    frame (w_k kSize / sqrt(H W), w_k the l2 norm of channel k's spatial kernel), so the
    solver's schedule means the same for both.
    """
    if len(directions) != scales:
        raise ValueError(f"need {scales} direction counts, got {len(directions)}")
    if not 0 < slope <= 1 + 1e-9:
        raise ValueError(f"the wedge's slope must be in (0, 1] px per dense row, got {slope}")
    h, w = int(shape[0]), int(shape[1])
    v = np.fft.fftfreq(h)[:, None]  # cycles per dense row
    u = np.fft.rfftfreq(w)[None, :]  # cycles per pixel, >= 0
    r = np.sqrt(u * u + v * v)
    # P_(J-1) falls from 1 at 2/3 _FINEST to 0 at 4/3 _FINEST: the finest band is centred like the authors'
    base = (2.0 / 3.0) * _FINEST * 2.0 ** (1 - scales)
    levels = [_profile(r / (base * 2.0**m)) for m in range(scales)]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(u > 0, v / np.where(u > 0, u, 1.0), np.inf) / slope  # slope in units of the wedge
    channels = []
    for j in range(1, scales + 1):
        upper = levels[j] if j < scales else 1.0
        band = np.sqrt(np.clip(upper**2 - levels[j - 1] ** 2, 0.0, None))
        n = directions[j - 1]
        x = np.where(np.isfinite(s), s * n, -10.0)
        for k in range(n + 1):
            channels.append(band * _bump(x - k))
    channels.append(np.broadcast_to(levels[0], (h, u.shape[1])))
    dec = np.ascontiguousarray(np.array(channels, dtype=np.float64))
    if w % 2 == 0:
        # the Nyquist column stands for u = +1/2 and -1/2 at once, where a direction's window
        # sees the slopes v / u and -v / u: a real even filter needs it symmetric in v (the
        # engine's pair transform relies on that: without it EPI 2p leaked into 2p + 1).
        # The RMS of the two keeps the frame tight (sum of squares 1 where both were 1).
        nyquist = dec[:, :, -1]
        dec[:, :, -1] = np.sqrt(0.5 * (nyquist**2 + nyquist[:, (-np.arange(h)) % h] ** 2))
    # l2 norm of each spatial kernel: the full plane's energy (the half spectrum counted twice
    # except the columns that are their own mirror) over H W
    weights = np.full(u.shape[1], 2.0)
    weights[0] = 1.0
    if w % 2 == 0:
        weights[-1] = 1.0
    norms = np.sqrt((dec**2 * weights).sum(axis=(1, 2)) / (h * w))
    scale = norms * kernel_size(scales) / np.sqrt(h * w)
    for a in (dec, scale):
        a.setflags(write=False)
    name = f"tight-s{slope:.6g}-n{'/'.join(map(str, directions))}"
    return FrameSpectra(scales, (h, w), dec, dec, scale, True, name)
