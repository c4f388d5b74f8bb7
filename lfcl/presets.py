"""Quality presets: how many solver iterations a scene gets, from the measured trade-off.

``bench/tradeoff.py`` found one knob that matters for time and quality alike: the number of
DORE iterations; the right number grows with the frame's number of scales J (set by the
scene's disparity range, see :mod:`lfcl.epi`).  Measured on 8-16-row bands (PoCL CPU,
README "Speed against accuracy"):

* J <= 2 (range <= 4 px between inputs; Lytro x2, synthetic x4): PSNR peaks after 5-20
  iterations and then *falls* (more iterations sharpen noise and aliasing that blending
  averages away), so even ``best`` stops at 20;
* J = 3 (up to 8 px; backgammon x2): +0.4 dB from 30 to 100 iterations;
* J >= 4 (8-64 px; backgammon x4): +2.4 dB from 30 to 100, still rising at 200.

Other knobs (float64, a larger frame, power-of-two FFTs, taller EPIs, the exponential
schedule, a lower threshold floor) cost time and did not lift PSNR in that sweep, so the
presets leave them at their defaults.  ``fast`` is at least 5x cheaper than ``best`` in
iterations at every J; ``balanced`` (the default) is what a first run should use.
"""

from __future__ import annotations

__all__ = ["QUALITIES", "DEFAULT_QUALITY", "preset_iterations"]

DEFAULT_QUALITY = "balanced"

# DORE iterations by frame scales J: (J <= 2, J = 3, J >= 4)
_DORE_ITERATIONS = {
    "fast": (3, 10, 15),
    "balanced": (10, 30, 50),
    "best": (20, 100, 150),
}
QUALITIES = tuple(_DORE_ITERATIONS)

# plain IHT needs about 3x the iterations of DORE for the same PSNR (Gao's defaults: 100 vs 30)
_IHT_FACTOR = 3


def preset_iterations(quality: str, method: str, scales: int) -> int:
    """Iterations for a preset, solver method and frame size J."""
    if quality not in _DORE_ITERATIONS:
        raise ValueError(f"quality must be one of {', '.join(QUALITIES)}, got {quality!r}")
    small, mid, large = _DORE_ITERATIONS[quality]
    n = small if scales <= 2 else mid if scales == 3 else large
    return n * (_IHT_FACTOR if method == "iht" else 1)
