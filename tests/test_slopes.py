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
    of a pixel between 1 and 3 px, PSNR within 1 dB of the worse of the two whole-pixel
    neighbours (measured: 39.8-41.5 dB between whole pixels, 38.4-45.2 at them)."""
    whole = {d: _score(float(d)) for d in (1, 2, 3)}
    for d in (1 + 1 / 3, 1 + 2 / 3, 2 + 1 / 3, 2 + 2 / 3):
        lo, hi = int(np.floor(d)), int(np.ceil(d))
        assert _score(d) >= min(whole[lo], whole[hi]) - 1.0, d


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
