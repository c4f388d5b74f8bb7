"""The per-view disparity maps: the two-sided matcher against the one-sided pair matcher."""

from pathlib import Path

import numpy as np
import pytest

from lfcl.baselines import dibr
from lfcl.disparity import DEFAULT_MATCHER, MATCHERS, _near_median, disparity_maps
from lfcl.metrics import psnr

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data"


def broadband_layer(disparity: float, views: int, noise: float, seed: int) -> np.ndarray:
    """One fronto-parallel layer (HCI sign), a flat spectrum to 0.45 cycles/px, 16 x 200 px,
    with Gaussian noise of standard deviation ``noise``."""
    rng = np.random.default_rng(seed)
    f, phase = rng.uniform(0.01, 0.45, 40), rng.uniform(0, 2 * np.pi, 40)
    x = np.arange(200)
    rows = np.stack([0.5 + 0.02 * np.cos(2 * np.pi * f[:, None] * (x + i * disparity) + phase[:, None]).sum(0)
                     for i in range(views)])
    out = np.repeat(rows[:, None], 16, axis=1)
    return out + rng.normal(0.0, noise, out.shape)


def test_both_neighbours_average_the_noise():
    """The inner views are matched against both neighbours at once: two independent noisy
    costs summed halve the error of one (measured 0.035 against 0.098 px)."""
    views = broadband_layer(2.0, 5, noise=0.05, seed=1)
    inner = (slice(1, 4), slice(None), slice(20, -20))
    two = np.abs(disparity_maps(views, max_disparity=6)[inner] - 2.0).mean()
    pair = np.abs(disparity_maps(views, max_disparity=6, matcher="pair")[inner] - 2.0).mean()
    assert two < 0.5 * pair


def test_a_noiseless_layer_has_no_parabola_bias_between_two_sides():
    """Summed over the two sides, the cost curve of a whole-pixel disparity is symmetric, so
    the parabola's pull toward a neighbouring shift cancels (the pair matcher's: 0.024 px)."""
    views = broadband_layer(2.0, 5, noise=0.0, seed=1)
    inner = (slice(1, 4), slice(None), slice(20, -20))
    assert np.abs(disparity_maps(views, max_disparity=6)[inner] - 2.0).mean() < 0.005


def test_an_occluding_strip_keeps_its_edges():
    """A strip 4 px nearer than the background: at each of its edges one neighbour does not
    see the background beside it, so that side's cost is dropped there, not summed in; the
    maps stay right to within a few columns of each edge in every view."""
    rng = np.random.default_rng(3)
    background, strip = rng.random(400), rng.random(400)
    views, truth = [], []
    for i in range(5):
        content = np.arange(200) + 4 * i  # the strip moves 4 px left per view: disparity +4
        on = (content >= 80) & (content < 120)
        views.append(np.where(on, strip[np.clip(content, 0, 399)], background[100:300]))
        truth.append(np.where(on, 4.0, 0.0))
    views_, truth_ = (np.repeat(np.stack(a)[:, None], 16, axis=1) for a in (views, truth))
    maps = disparity_maps(views_, max_disparity=6)
    wrong_columns = (np.abs(maps - truth_)[:, :, 20:-20] > 1).sum(axis=(1, 2)) / 16
    assert wrong_columns.max() <= 5


def test_a_layered_scene_renders_better_through_the_two_sided_maps():
    """lfcl's synthetic scene (three layers at 0, 1, 2 px per view, occluding each other),
    the presets bench's settings: DIBR through the two-sided maps against the pair matcher's,
    measured +0.21 ... +1.38 dB on seeds 3-5 at rates 2 and 4."""
    from lfcl.synthetic import make_scene

    for seed, rate in ((3, 2), (5, 4)):
        scene = make_scene(height=32, width=256, disparities=(0.0, 1.0, 2.0), seed=seed)
        truth = (np.clip(scene.views(np.arange(4 * rate + 1) / rate), 0, 1) * 255).round().astype(np.uint8)
        scores = {}
        for matcher in MATCHERS:
            out = dibr(truth[::rate], rate, disparity_maps(truth[::rate], max_disparity=6, matcher=matcher))
            scores[matcher] = np.mean([psnr(out[k], truth[k]) for k in range(len(truth)) if k % rate])
        assert scores["two-sided"] > scores["pair"] + 0.3, (seed, rate, scores)


def test_the_two_sided_maps_pass_a_view_and_its_neighbour_check_at_the_ends():
    views = broadband_layer(-1.5, 2, noise=0.0, seed=2)
    maps = disparity_maps(views, max_disparity=4)
    assert maps.shape == (2, 16, 200)
    assert abs(np.median(maps) + 1.5) < 0.1  # two views: each has one side, the last matched leftwards


def test_every_matcher_default_is_the_one_name():
    """A change of default matcher is one line (DEFAULT_MATCHER), not five signatures."""
    import dataclasses
    import inspect

    import lfcl.api
    import lfcl.baselines
    import lfcl.grid
    from lfcl.guide import GuideOptions

    assert DEFAULT_MATCHER == "two-sided-halfshift"
    for fn in (disparity_maps, lfcl.api.guide_maps, lfcl.baselines.dibr_grid, lfcl.grid.grid_render):
        assert inspect.signature(fn).parameters["matcher"].default is DEFAULT_MATCHER, fn.__name__
    assert {f.name: f.default for f in dataclasses.fields(GuideOptions)}["matcher"] is DEFAULT_MATCHER


def test_an_unknown_matcher_is_refused():
    assert MATCHERS == ("two-sided-halfshift", "two-sided", "two-sided-parabola", "two-sided-equiangular", "pair")
    with pytest.raises(ValueError, match="matcher must be one of two-sided-halfshift, two-sided, two-sided-parabola, "
                                         "two-sided-equiangular, pair"):
        disparity_maps(np.zeros((2, 4, 8)), max_disparity=2, matcher="sgm")


@pytest.mark.skipif(not (SHARED / "hci_tower_row4").is_dir(), reason="needs ../shared/data")
def test_tower_at_rate_4_renders_better_through_the_two_sided_maps():
    """HCI Tower's row at rate 4 (3 inputs, +-14 px between them): one neighbour alone leaves
    many matches wrong over that search range; DIBR through the two-sided maps was 38.78 dB
    against 36.84 (measured on the presets bench's central band)."""
    from lfcl.io import read_folder

    full = read_folder(SHARED / "hci_tower_row4").loaded()
    y0 = full.shape[1] // 2 - 16
    inputs = full[::4, y0 - 24 : y0 + 56]
    truth = full[:, y0 : y0 + 32]
    scores = {}
    for matcher in MATCHERS:
        maps = disparity_maps(inputs.astype(np.float32) / 255, max_disparity=17, matcher=matcher)[:, 24:56]
        out = dibr(truth[::4], 4, maps)
        scores[matcher] = np.mean([psnr(out[k], truth[k]) for k in range(len(truth)) if k % 4])
    assert scores["two-sided"] > scores["pair"] + 1.0


def test_the_median_check_is_a_median():
    """The counting check against np.median over each window, on quarter-px values (ties at
    the tolerance, as the parabola's maps have) and at the image edges (edge-replicated)."""
    x = np.round(np.random.default_rng(5).normal(0, 1.5, (37, 23)) * 4) / 4
    got = _near_median(x, 2, 1.0, chunk=8)
    padded = np.pad(x, 2, mode="edge")
    median = np.array([[np.median(padded[y : y + 5, c : c + 5]) for c in range(23)] for y in range(37)])
    want = np.abs(x - median) < 1.0
    assert 0.2 < want.mean() < 0.9  # both outcomes occur
    np.testing.assert_array_equal(got, want)


@pytest.mark.skipif(not (SHARED / "stanford_amethyst_row00").is_dir(), reason="needs ../shared/data")
def test_isolated_matches_do_not_widen_amethyst_at_rate_8():
    """Stanford Amethyst at rate 8 (3 inputs 8 views apart): a few confident outliers in the
    middle view's two-sided map, spread by the row fill, pushed its 1st percentile from
    -7.0 to -9.8 px (a larger frame for the band) and cost DIBR 0.37 dB against the pair
    matcher; the median check keeps -7.9 px and 35.81 dB against 34.22 (measured)."""
    from lfcl.disparity import estimate_disparity
    from lfcl.io import read_folder

    full = read_folder(SHARED / "stanford_amethyst_row00").loaded()
    y0 = full.shape[1] // 2 - 16
    inputs, truth = full[:17:8], full[:17, y0 : y0 + 32]
    low, high = estimate_disparity(inputs)
    search = int(np.ceil(max(abs(low), abs(high)))) + 2
    maps = {m: disparity_maps(inputs[:, y0 - 24 : y0 + 56], max_disparity=search, matcher=m)[:, 24:56]
            for m in MATCHERS}
    assert np.percentile(maps["two-sided"], 1) > np.percentile(maps["pair"], 1) - 1.5
    scores = {}
    for matcher, m in maps.items():
        out = dibr(truth[::8], 8, m, "lanczos3")
        scores[matcher] = np.mean([psnr(out[k], truth[k]) for k in range(len(truth)) if k % 8])
    assert scores["two-sided"] > scores["pair"] + 0.5
