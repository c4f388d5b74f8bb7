"""Quality must not depend on where a disparity falls between whole pixels (bench/slopes.py)."""

import numpy as np

import lfcl
from lfcl.metrics import psnr
from lfcl.synthetic import layer_views


def _score(d, rate=4, kind="natural", **options):
    truth = layer_views(d, 3, rate, kind)
    out = lfcl.reconstruct(truth[::rate], rate, disparity=(0, rate), quality="fast", **options)
    border = rate
    return np.mean([psnr(out[k][:, border:-border], truth[k][:, border:-border], 1.0)
                    for k in range(len(truth)) if k % rate])


def test_a_fractional_disparity_is_not_worse_than_its_whole_neighbours():
    """The default (guided) solve, one layer, range 0..4 px given, fast preset: at every third
    of a pixel between 1 and 3 px, PSNR within a stated margin of the worse of the two
    whole-pixel neighbours, and above a floor.  Measured (2026-12-24, the maps' sub-pixel bias
    cancelled by a half-shifted match, the render's sampler Lanczos-6 at every point): natural
    49.2-50.6 dB between whole pixels, 51.2-54.2 at them (at most 2.0 below the worse
    neighbour; with the uncancelled hybrid fit of before 48.0-49.4, up to 3.2 below: the
    matcher's bias toward whole pixels); broadband 37.9-38.4 between, 36.1-37.5 at them (the
    hybrid fit: 36.4-38.1).  The floors are above every point with the Lanczos-3 render
    (natural 42.7-49.1, broadband 28.0-31.5) and with the uncancelled maps' natural 48.0."""
    for kind, margin, floor in (("natural", 2.5, 48.5), ("broadband", 0.5, 37.0)):
        whole = {d: _score(float(d), kind=kind) for d in (1, 2, 3)}
        for d in (1 + 1 / 3, 1 + 2 / 3, 2 + 1 / 3, 2 + 2 / 3):
            lo, hi = int(np.floor(d)), int(np.ceil(d))
            score = _score(d, kind=kind)
            assert score >= min(whole[lo], whole[hi]) - margin and score >= floor, (kind, d)


def test_a_layer_at_a_fractional_disparity_is_rendered_with_the_longer_kernel():
    """Where the maps follow a smooth layer exactly, the inputs' leave-one-out shows Lanczos-6
    shifting it more faithfully than Lanczos-3 (error 50-65 % lower), and ``auto`` takes it:
    measured 36.5 against 29.3 dB on the broadband texture at 4/3 px, 49.7 against 44.0 on
    the natural one (fast preset)."""
    from lfcl.guide import GuideOptions

    for kind in ("broadband", "natural"):
        auto = _score(4 / 3, kind=kind)
        assert auto == _score(4 / 3, kind=kind, guide_options=GuideOptions(interpolation="lanczos6"))
        assert auto > _score(4 / 3, kind=kind, guide_options=GuideOptions(interpolation="lanczos3")) + 4.0
