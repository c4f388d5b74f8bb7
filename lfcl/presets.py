"""Quality presets: what a reconstruction does by default, from the measured trade-off.

Two regimes, both measured with ``bench/tradeoff.py`` (README "Presets"):

* **guided** (the default, :mod:`lfcl.guide`): the solve starts from a depth-based render
  of every dense row and keeps pulling toward it where the two inputs agree.  The sparse
  prior then only repairs what the render got wrong, so few iterations are needed and
  more hardly help (32-row bands: 20 iterations are within 0.1 dB of 40 on every case);
  the threshold schedule starts at 0.5 instead of 2 (a start this good is not rebuilt from
  scratch) and ends at 0.1 instead of 0.02 (its smallest coefficients are mostly noise).
* **plain** (``guide="none"``, the published method): iterations by the frame's scales J,
  more at large disparity, as the previous trade-off measured.

Both use Lanczos-6 shears: a pre-shear and a post-shear with Keys cubic interpolation cost
a sharp render up to 1.7 dB (Tower x2), and the plain solve 0 to 0.3 dB (six cases), measured.
"""

from __future__ import annotations

__all__ = ["QUALITIES", "DEFAULT_QUALITY", "LAMBDA_MIN", "WINDOW_MAX_WORK", "preset_iterations", "Preset", "preset"]

from dataclasses import dataclass

DEFAULT_QUALITY = "balanced"

# plain solve: DORE iterations by frame scales J: (J <= 2, J = 3, J >= 4)
_PLAIN_ITERATIONS = {
    "fast": (3, 10, 15),
    "balanced": (10, 30, 50),
    "best": (20, 100, 150),
}
# guided solve: DORE iterations by frame scales J: (J <= 2, J = 3, J >= 4); at J <= 2 five
# iterations were within 0.1 dB of twenty on every case (so "balanced" takes five there: with eight it
# was 1.08-1.09x slower than the unguided default it replaced on two J <= 2 cases; five: +0.01..+0.07 dB
# there, -0.01 / -0.05 on Backgammon x2 / x4, whose bands get J = 2 frames), at
# J >= 4 twenty gained 0.85-2.9 dB over five and forty were no better than twenty (32-row bands,
# README); "best" spends its time on a second frame instead (the mean of two solves, twice the work)
_GUIDED_ITERATIONS = {
    "fast": (3, 5, 5),
    "balanced": (5, 15, 20),
    "best": (16, 20, 20),
}
QUALITIES = tuple(_PLAIN_ITERATIONS)

# the last threshold level of the schedule (the first is Preset.lambda_max), the same for every
# preset: (plain, guided). Guided, 0.1 since 2026-12-24 (0.02 before): the solve stops before the smallest
# coefficients, most of them the render's noise, come back. At the same iterations, on the 13
# central bands balanced -0.002 .. +0.166 dB (+0.036 on average), fast -0.015 .. +0.134, best
# -0.004 .. +0.144; on 13 held-out bands balanced -0.008 .. +0.097 (python bench/tradeoff.py --rows
# 32 --points "balanced,balanced lambda_min 0.1"; bench/keep.py --lambda-min; README "The threshold
# schedule's last level"). 0.2 gained more on Tower and the synthetic scene but lost 0.05 on
# Backgammon x4; a small synthetic scene with exact maps loses 0.1 at 0.1 (tests/test_guide.py).
LAMBDA_MIN = (0.02, 0.1)
# frame_fit="window": a band is cut into windows only where their work is at most this share of
# the band's (lfcl.windowframes.MAX_WORK says why 0.4); per preset. For balanced, up to 1 buys time,
# not quality: forced on ten bands of 0.45-0.97, -0.04 .. +0.10 dB, +0.00 on average, in 0.4-1.2x
# the time (python bench/keep.py --mixes 0.5/0 --max-work 1). For fast (five iterations or fewer:
# a smaller frame converges further in them) 1 gained +0.06 dB on average on ten bands (-0.03 ..
# +0.36) in 0.5-1.15x the time (python bench/tradeoff.py --rows 32 --points "fast,fast windows
# forced"; bench/keep.py --quality fast --max-work 1; README "Frames fitted to windows along x")
WINDOW_MAX_WORK = {"fast": 1.0, "balanced": 0.4, "best": 0.4}

# plain IHT needs about 3x the iterations of DORE for the same PSNR (Gao's defaults: 100 vs 30)
_IHT_FACTOR = 3


@dataclass(frozen=True)
class Preset:
    iterations: int
    lambda_max: float
    shear: str
    guided: bool
    frame: str = "authors"
    frame_fit: str = "scene"
    lambda_min: float = LAMBDA_MIN[0]
    window_max_work: float = WINDOW_MAX_WORK["balanced"]


def preset_iterations(quality: str, method: str, scales: int, guided: bool = False) -> int:
    """Iterations for a preset, solver method, frame size J and regime."""
    if quality not in _PLAIN_ITERATIONS:
        raise ValueError(f"quality must be one of {', '.join(QUALITIES)}, got {quality!r}")
    small, mid, large = (_GUIDED_ITERATIONS if guided else _PLAIN_ITERATIONS)[quality]
    n = small if scales <= 2 else mid if scales == 3 else large
    return n * (_IHT_FACTOR if method == "iht" else 1)


def preset(quality: str, method: str, scales: int, guided: bool) -> Preset:
    """The preset's iterations, first threshold level, shear interpolation, frame ("best"
    guided: the mean of the solves with the authors' frame and lfcl's tight frame, or the
    authors' weighted 3:1 where the tight frame's solve strays from the render,
    :func:`lfcl.pipeline.ensemble_choice`) and frame
    fit (every guided preset: each band of rows the smallest frame its own maps need, measured
    against the scene's frame on the 11 cases of bench/tradeoff.py, README: for "fast" on the
    five cases where a band saves a scale -0.07 .. +1.78 dB and 4-20x faster; and each window
    along x where that cuts the band's work to 0.4 or less: only Tower's bands of the 11 cases,
    README "Frames fitted to windows along x")."""
    frame = "ensemble" if guided and quality == "best" else "authors"
    fit = "window" if guided else "scene"  # the unguided solve has no maps per band
    return Preset(preset_iterations(quality, method, scales, guided), 0.5 if guided else 2.0,
                  "lanczos6", guided, frame, fit, LAMBDA_MIN[guided], WINDOW_MAX_WORK[quality])
