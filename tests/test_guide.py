"""Disparity guidance: the DIBR render of every dense row as start and soft data."""

import re
from dataclasses import replace

import numpy as np
import pytest

import lfcl
from lfcl.baselines import INTERPOLATIONS, choose_interpolation, dibr
from lfcl.guide import GuideOptions, noise_level, render_dense, unshifted_weight
from lfcl.metrics import psnr
from lfcl.reference import SolverOptions, guided_data, solve
from lfcl.synthetic import make_scene


def _scene(rate=4, n=3, disparities=(0.0, 3.0), height=8, width=96, seed=7):
    scene = make_scene(height=height, width=width, disparities=disparities, seed=seed)
    positions = np.arange((n - 1) * rate + 1) / rate
    truth = scene.views(positions)
    maps = np.stack([scene.disparity_map(p) for p in positions[::rate]])
    return scene, truth, maps


def _left_out(views, truth, rate):
    return np.mean([psnr(views[k], truth[k], 1.0) for k in range(len(truth)) if k % rate])


def test_render_is_the_dibr_view_and_trusts_only_what_both_inputs_agree_on():
    scene, truth, maps = _scene()
    inputs = truth[::4]
    values, conf, both = render_dense(inputs.astype(np.float64), maps, 4, GuideOptions(unshifted=0.0, outer="off"))
    np.testing.assert_allclose(values, dibr(inputs.astype(np.float64), 4, maps, "auto"), atol=1e-6)
    assert values.shape == truth.shape and conf.shape == truth.shape[:3]
    assert np.all(conf[::4] == 1) and conf.min() >= 0 and conf.max() <= 1
    # a background pixel far from the disc: both inputs see it and agree -> trusted
    mid = conf[2]
    assert np.median(mid) > 0.9
    # pixels neither input sees after warping (holes) or only one sees get no weight by default
    assert (mid < 0.1).any()
    looser = render_dense(inputs.astype(np.float64), maps, 4, GuideOptions(single=0.5)).confidence
    assert looser[2].sum() > mid.sum()
    # both inputs see most of the background, not the holes and one-view pixels beside the disc
    assert both[::4].all() and 0.5 < both[2].mean() < 1 and np.all(conf[2][~both[2]] == 0)


def test_the_render_mixes_in_the_outer_views_as_the_inputs_choose():
    from lfcl.baselines import choose_outer
    from lfcl.guide import resolve_render

    rate, n = 2, 6
    scene = make_scene(height=16, width=128, disparities=(0.0, 1.5), seed=4)
    positions = np.arange((n - 1) * rate + 1) / rate
    truth = scene.views(positions)
    maps = np.stack([scene.disparity_map(p) for p in positions[::rate]])
    inputs = truth[::rate] + np.random.default_rng(1).normal(0, 0.02, truth[::rate].shape)
    options = GuideOptions(interpolation="lanczos3", unshifted=0.0)
    assert choose_outer(inputs, maps, "lanczos3") and resolve_render(options, inputs, maps).outer == "on"
    on, off = (render_dense(inputs, maps, rate, replace(options, outer=o)) for o in ("on", "off"))
    assert _left_out(on.values, truth, rate) > _left_out(off.values, truth, rate) + 1.0
    np.testing.assert_array_equal(render_dense(inputs, maps, rate, options).values, on.values)  # auto: resolved
    # the confidence is the inner pair's agreement, whatever the outer views do
    np.testing.assert_array_equal(on.confidence, off.confidence)


def test_the_unshifted_weight_prefers_the_hypothesis_under_which_the_inputs_agree():
    w = 40
    warped = np.zeros((1, w))
    warped[0, 20:] = 1.0  # the maps make the inputs agree on the left half only
    unshifted = 1.0 - warped
    disparity = np.ones((1, w))
    disparity[0, 36:] = 3.0  # beyond the 2.5 px limit
    both = np.ones((1, w), bool)
    both[0, 30] = False  # one input only
    weight = unshifted_weight(warped, unshifted, disparity, both, temperature=0.25, limit=2.5)[0]
    np.testing.assert_allclose(weight[:14], 0.0, atol=1e-6)  # the maps are right: the render stays
    np.testing.assert_allclose(weight[26:30], 1.0, atol=1e-6)  # unshifted they agree: the blend
    # a mean along the row softens the edge
    assert np.all(np.diff(weight[14:26]) >= 0) and 0 < weight[19] < weight[20] < 1
    np.testing.assert_array_equal(weight[[30, 36, 39]], 0.0)
    assert np.all(unshifted_weight(warped, unshifted, disparity, both, 0.25, limit=0.0) == 0)


def test_the_unshifted_hypothesis_repairs_a_still_layer_the_maps_call_moving():
    # one still texture (disparity 0) whose maps say 2 px on a stretch of each row: there the
    # warped inputs disagree and the plain blend is the truth
    rng = np.random.default_rng(11)
    texture = rng.random((4, 80, 3))
    inputs = np.stack([texture, texture, texture])
    wrong = np.zeros(inputs.shape[:3])
    wrong[:, :, 30:50] = 2.0
    before = render_dense(inputs, wrong, 2, GuideOptions(unshifted=0.0)).values
    after = render_dense(inputs, wrong, 2).values
    inner = slice(34, 46)
    assert psnr(before[1][:, inner], texture[:, inner], 1.0) < 15
    np.testing.assert_allclose(after[1][:, inner], texture[:, inner], atol=1e-5)
    _, truth, maps = _scene(disparities=(0.0, 1.5), rate=2)
    floats = truth[::2].astype(np.float64)
    right = render_dense(floats, maps, 2).values
    plain = render_dense(floats, maps, 2, GuideOptions(unshifted=0.0)).values
    assert abs(_left_out(right, truth, 2) - _left_out(plain, truth, 2)) < 0.05
    # along rows only: a band of rows renders as those rows of the whole
    band = render_dense(floats[:, 2:5], maps[:, 2:5], 2).values
    np.testing.assert_allclose(band, right[:, 2:5], atol=1e-6)


def test_a_pixel_one_input_sees_because_the_other_sees_it_outside_its_image_is_beyond_the_frame():
    from lfcl.baselines import WarpedPair

    w = 40
    seen = np.ones((1, w), bool)
    missing_b = seen.copy()
    missing_b[0, [0, 1, 30]] = False  # input i + 1 has no pixel there: two at the left end, one inside
    disparity = np.full((1, w), 4.0)
    pair = WarpedPair(np.zeros((1, w)), np.zeros((1, w)), seen, missing_b, disparity, disparity, 0.5)
    # input i + 1 would see x at x - 2: outside its image for x < 2, inside at x = 30 (an occlusion)
    np.testing.assert_array_equal(np.flatnonzero(pair.beyond_frame()[0]), [0, 1])
    flipped = WarpedPair(np.zeros((1, w)), np.zeros((1, w)), missing_b[:, ::-1], seen, disparity, disparity, 0.5)
    np.testing.assert_array_equal(np.flatnonzero(flipped.beyond_frame()[0]), [w - 2, w - 1])


def test_content_entering_the_frame_is_trusted_as_the_one_input_that_sees_it_renders_it():
    # one fronto-parallel layer, 4 px between two inputs: half-way, the two pixels at each end
    # of the row are seen by one input only, because the other sees them outside its image
    texture = np.random.default_rng(5).random((1, 72, 3))
    inputs = np.stack([texture[:, 4:68], texture[:, 8:72]])  # content at x in view 0 is at x - 4 in view 1
    maps = np.full(inputs.shape[:3], 4.0)
    render = render_dense(inputs, maps, 2, GuideOptions(interpolation="cubic"))
    ends = [0, 1, 62, 63]
    assert not render.both[1][:, ends].any()
    np.testing.assert_array_equal(render.confidence[1][:, ends], 1.0)  # edge = 1 by default
    np.testing.assert_allclose(render.values[1][:, ends], texture[:, [6, 7, 68, 69]], atol=1e-12)
    old = render_dense(inputs, maps, 2, GuideOptions(interpolation="cubic", edge=0.0)).confidence
    np.testing.assert_array_equal(old[1][:, ends], 0.0)  # an occlusion-like one-view pixel before 2026-12-21
    np.testing.assert_array_equal(old[1][:, 2:62], render.confidence[1][:, 2:62])


def test_the_render_keeps_at_least_the_floor_where_both_inputs_see_the_pixel():
    _, truth, maps = _scene()
    render = render_dense(truth[::4].astype(np.float64), maps, 4)
    weight = render.keep_weight(GuideOptions(keep_floor=0.5))
    both, conf = render.both, render.confidence
    np.testing.assert_array_equal(weight[both], np.maximum(conf[both], 0.5))
    np.testing.assert_array_equal(weight[~both], conf[~both])  # one view or a hole: the solve decides
    assert (conf[both] < 0.5).any()  # the floor matters on this scene
    np.testing.assert_array_equal(render.keep_weight(GuideOptions(keep_floor=0.0)), conf)
    assert np.all(render.keep_weight(GuideOptions(keep=0.0)) == 0)


@pytest.mark.parametrize("field, value, message", [
    ("keep_floor", 1.5, "GuideOptions.keep_floor must be <= 1, got 1.5"),
    ("keep", -0.1, "GuideOptions.keep must be >= 0, got -0.1"),
    ("small_change", -0.1, "GuideOptions.small_change must be >= 0, got -0.1"),
    ("single", float("nan"), "GuideOptions.single must be a finite number, got nan"),
    ("edge", 2.0, "GuideOptions.edge must be <= 1, got 2.0"),
    ("sigma", -1.0, "GuideOptions.sigma must be >= 0, got -1.0"),
    ("strength", "high", "GuideOptions.strength must be a finite number, got 'high'"),
    ("interpolation", "sinc",
     "GuideOptions.interpolation must be auto or one of cubic, lanczos3, lanczos6, got 'sinc'"),
    ("outer", "yes", "GuideOptions.outer must be one of auto, on, off, got 'yes'"),
    ("matcher", "sgm",
     "GuideOptions.matcher must be one of two-sided-halfshift, two-sided, two-sided-parabola, "
     "two-sided-equiangular, pair, got 'sgm'"),
])
def test_guide_options_out_of_range_are_refused_naming_the_field(field, value, message):
    with pytest.raises(ValueError, match=f"^{re.escape(message)}$"):
        GuideOptions(**{field: value})


def test_noise_level_of_gaussian_noise():
    rng = np.random.default_rng(0)
    views = 0.5 + rng.normal(0, 0.01, size=(3, 64, 128))
    assert noise_level(views) == pytest.approx(0.01, rel=0.1)
    assert noise_level(np.zeros((2, 8, 8))) == 0.0


def test_guided_data_weights_known_rows_one_and_the_rest_by_confidence():
    g = np.zeros((1, 4, 3), np.float32)
    g[0, 1] = 0.7
    m = np.zeros((1, 4, 3), np.float32)
    m[0, 1] = 1
    values = np.full((1, 4, 3), 0.2, np.float32)
    weights = np.full((1, 4, 3), 0.5, np.float32)
    w, target = guided_data(g, m, values, weights)
    np.testing.assert_allclose(w[0, 1], 1.0)
    np.testing.assert_allclose(w[0, 0], 0.5)
    np.testing.assert_allclose(target[0, 1], 0.7)
    np.testing.assert_allclose(target[0, 2], 0.2)
    with pytest.raises(ValueError, match="do not match"):
        guided_data(g, m, values[:, :2], weights)


def test_a_zero_weight_guide_is_only_a_start():
    """With no soft data, the guided solve is the plain solve from another first estimate."""
    from lfcl.epi import plan_epis
    from lfcl.shearlets import frame_spectra

    plan = plan_epis(3, 40, 2, 0, 2)
    rng = np.random.default_rng(1)
    data = np.zeros((2, plan.epi_height, plan.epi_width))
    data[:, plan.known_rows] = rng.uniform(0, 1, (2, 3, plan.epi_width))
    spectra = frame_spectra(plan.scales, (plan.epi_height, plan.epi_width))
    start = rng.uniform(0, 1, data.shape)
    opts = SolverOptions(iterations=3)
    a = solve(data, plan.mask(), spectra, opts, precision="float64", guide=(start, np.zeros_like(start)))
    b = solve(data, plan.mask(), spectra, opts, precision="float64", guide=(start, np.ones_like(start)))
    assert not np.allclose(a, b)
    assert np.all(np.isfinite(a))


@pytest.mark.parametrize("backend", ["numpy", None])
def test_guided_reconstruction_with_true_maps_is_not_below_dibr(backend):
    """The sparse prior repairs what the render gets wrong (holes, edges) and keeps the rest:
    39.76 dB against DIBR's 39.77 at 10 iterations from a threshold of 0.5 down to 0.02 (38.63
    without the keep floor, which was this test's known gap). This small layered scene with exact
    maps is one where the presets' last level of 0.1 (since 2026-12-24) costs: 39.63 dB (numpy;
    README "The threshold schedule's last level")."""
    rate = 4
    scene, truth, maps = _scene(rate=rate)
    inputs = truth[::rate]
    plain = lfcl.reconstruct(inputs, rate, disparity=(0, 3), backend=backend, shear="lanczos6")
    guided = lfcl.reconstruct(inputs, rate, disparity=(0, 3), backend=backend, disparity_maps=maps,
                              shear="lanczos6", iterations=10, lambda_max=0.5, lambda_min=0.02)
    render = dibr(inputs, rate, maps)
    g, p, r = (_left_out(v, truth, rate) for v in (guided, plain, render))
    assert g >= r - 0.1 and g > p


def test_disparity_maps_of_the_wrong_shape_are_refused():
    _, truth, maps = _scene()
    with pytest.raises(ValueError, match="one map per view"):
        lfcl.reconstruct(truth[::4], 4, disparity=(0, 3), disparity_maps=maps[:, :4], backend="numpy")
    with pytest.raises(ValueError, match="guide must be"):
        lfcl.reconstruct(truth[::4], 4, disparity=(0, 3), guide="magic", backend="numpy")


def test_guide_maps_are_the_maps_a_run_without_maps_estimates():
    _, truth, _ = _scene()
    inputs = truth[::4]
    maps = lfcl.api.guide_maps(inputs, (0, 3))
    assert maps.shape == inputs.shape[:3] and maps.dtype == np.float32
    given = lfcl.reconstruct(inputs, 4, disparity=(0, 3), backend="numpy", quality="fast", disparity_maps=maps)
    own = lfcl.reconstruct(inputs, 4, disparity=(0, 3), backend="numpy", quality="fast")
    np.testing.assert_array_equal(given, own)


def test_the_guide_estimates_its_maps_with_the_matcher_it_is_given():
    """GuideOptions.matcher reaches the maps a run estimates (the parabola fit: lfcl's maps
    before the hybrid fit) and changes them."""
    _, truth, _ = _scene()
    inputs = truth[::4]
    parabola = lfcl.api.guide_maps(inputs, (0, 3), matcher="two-sided-parabola")
    assert not np.array_equal(parabola, lfcl.api.guide_maps(inputs, (0, 3)))
    given = lfcl.reconstruct(inputs, 4, disparity=(0, 3), backend="numpy", quality="fast", disparity_maps=parabola)
    own = lfcl.reconstruct(inputs, 4, disparity=(0, 3), backend="numpy", quality="fast",
                           guide_options=GuideOptions(matcher="two-sided-parabola"))
    np.testing.assert_array_equal(given, own)


def test_the_render_interpolation_is_chosen_once_for_the_light_field():
    """"auto" resolves to the sampler choose_interpolation picks for the light field's inputs:
    the reconstruction (three bands) equals the one with that sampler given; the other differs."""
    rate = 2
    scene = make_scene(height=12, width=128, disparities=(0.4, 1.7), seed=4)
    truth = scene.views(np.arange(9) / rate)
    maps = np.stack([scene.disparity_map(p) for p in np.arange(5) * 1.0])
    inputs = truth[::rate]
    chosen = choose_interpolation(inputs.astype(np.float64), maps)
    other = next(k for k in INTERPOLATIONS if k != chosen)
    run = {k: lfcl.reconstruct(inputs, rate, disparity=(0.4, 1.7), disparity_maps=maps, rows_per_block=4,
                               guide_options=GuideOptions(interpolation=k), iterations=3)
           for k in ("auto", chosen, other)}
    np.testing.assert_array_equal(run["auto"], run[chosen])
    assert not np.array_equal(run["auto"], run[other])


class _KeepsTheGuide:
    """A solver that returns its guide's values: the solve changes nothing the render gave it."""

    name = "keeps-the-guide"

    def solve(self, data, spectra, guide):
        return guide[0].copy()


@pytest.mark.parametrize("residual", [True, False])
def test_a_solve_that_keeps_the_render_returns_it_unresampled(residual):
    """Only the solve's change to the render is sheared back onto it (GuideOptions.residual), so
    where the solve keeps the render the output is the render, not the render after the
    EPI shear's two fractional shifts (-0.3 px per input: every row is shifted by a fraction)."""
    from lfcl.epi import plan_epis
    from lfcl.guide import GuideOptions
    from lfcl.pipeline import RowPass

    rate = 2
    scene, truth, maps = _scene(rate=rate, disparities=(-0.3, 1.7), width=128)
    inputs = truth[::rate].astype(np.float32)
    plan = plan_epis(3, 128, rate, -0.3, 1.7, shear="lanczos6")
    options = GuideOptions(keep=0.0, residual=residual, interpolation="cubic")
    row_pass = RowPass(plan, None, _KeepsTheGuide(), channels=truth.shape[-1], guide=options)
    block = row_pass.prepare(0, truth.shape[1], inputs, maps)
    views = row_pass.finish(block, row_pass.solve(block))
    render = render_dense(inputs, maps, plan.dense_step, options).values[plan.output_rows]
    b, c = truth.shape[1], truth.shape[-1]  # each EPI's output is clipped to its inputs' range
    render = np.clip(render, block.lo.reshape(b, 1, c), block.hi.reshape(b, 1, c))
    inner = slice(8, -8)  # away from the canvas ends, where the shear replicates the edge
    error = np.abs(views[1::rate, :, inner] - render[1::rate, :, inner]).max()
    if residual:
        assert error < 1e-5
    else:
        assert error > 1e-3  # the round trip through the shear is not the identity on this texture


class _ChangesTheGuide:
    """A solver that returns its guide's values plus ``change`` (a share of each EPI's range)."""

    name = "changes-the-guide"

    def __init__(self, change: float):
        self.change = change

    def solve(self, data, spectra, guide):
        return guide[0] + np.float32(self.change)


def test_change_weight_keeps_the_render_where_the_solve_changes_it_little():
    from lfcl.guide import change_weight

    span = np.array([[[2.0]]])
    w = change_weight(np.array([[[0.0, 0.1, 0.2, 1.0]]]), span, 0.1)
    np.testing.assert_allclose(w, [[[1.0, np.exp(-0.25), np.exp(-1.0), np.exp(-25.0)]]], rtol=1e-6)
    assert not change_weight(np.ones((2, 3)), 1.0, 0.0).any()  # off: no weight


@pytest.mark.parametrize("change, kept", [(0.004, True), (0.2, False)])
def test_small_changes_of_the_solve_are_dropped_and_large_ones_kept(change, kept):
    """GuideOptions.small_change: a solve that moves every pixel by 0.4 % of the EPI's range
    leaves the render (within 1e-4 of that change), one that moves it by 20 % keeps its change."""
    from lfcl.epi import plan_epis
    from lfcl.pipeline import RowPass

    rate = 2
    _, truth, maps = _scene(rate=rate, disparities=(-0.3, 1.7), width=128)
    inputs = truth[::rate].astype(np.float32)
    plan = plan_epis(3, 128, rate, -0.3, 1.7, shear="lanczos6")
    outputs = {}
    for small in (0.0, 0.05):
        options = GuideOptions(keep=0.0, small_change=small, interpolation="cubic")
        row_pass = RowPass(plan, None, _ChangesTheGuide(change), channels=truth.shape[-1], guide=options)
        block = row_pass.prepare(0, truth.shape[1], inputs, maps)
        outputs[small] = row_pass.finish(block, row_pass.solve(block))
    render = render_dense(inputs, maps, plan.dense_step, options).values[plan.output_rows]
    b, c = truth.shape[1], truth.shape[-1]  # each EPI's output is clipped to its inputs' range
    lo, hi = block.lo.reshape(1, b, 1, c), block.hi.reshape(1, b, 1, c)
    render = np.clip(render, lo, hi)
    inner = (slice(1, None, rate), slice(None), slice(8, -8))  # synthesised views, away from the canvas ends
    moved = (np.abs(outputs[0.0] - render) / (hi - lo))[inner]  # the change itself, off
    dropped = (np.abs(outputs[0.05] - render) / (hi - lo))[inner]
    whole = moved > change / 2  # where the clip to the inputs' range left the change whole
    assert whole.mean() > 0.5
    if kept:  # (1 - exp(-(0.004 / 0.05)^2)) of the change is left: 2.6e-5 of the range
        assert dropped[whole].max() < 1.01 * change * (1 - np.exp(-((change / 0.05) ** 2))) + 1e-6
    else:
        np.testing.assert_allclose(dropped[whole], moved[whole], rtol=1e-4)
