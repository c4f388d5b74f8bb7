"""Baselines: linear blending and depth-image-based rendering (DIBR)."""

import numpy as np
import pytest

from lfcl.baselines import INTERPOLATIONS, blend, choose_interpolation, dibr, fill_holes, forward_warp
from lfcl.disparity import disparity_maps, propagate_disparity
from lfcl.metrics import psnr
from lfcl.synthetic import layer_views, make_scene


def test_blend_midpoint_is_the_mean():
    views = np.stack([np.zeros((2, 3)), np.full((2, 3), 4.0)])
    out = blend(views, 2)
    assert out.shape == (3, 2, 3)
    np.testing.assert_allclose(out[1], 2.0)


def test_forward_warp_keeps_the_nearer_surface():
    values = np.array([[10.0, 20.0, 30.0, 40.0]])
    # pixel 1 (d = 0) stays at 1; pixel 2 (d = 1) moves to 1 and is nearer: it wins
    disparity = np.array([[0.0, 0.0, 1.0, 0.0]])
    warped, wd, valid = forward_warp(values, disparity, 1.0)
    assert warped[0, 1] == 30.0 and wd[0, 1] == 1.0
    assert not valid[0, 2]  # the hole pixel 2 left behind
    filled = fill_holes(warped, wd, valid)
    assert filled[0, 2] == 40.0  # from the background side (d = 0 at both, right neighbour)


def test_fill_holes_prefers_background():
    image = np.array([[1.0, 0.0, 9.0]])
    disparity = np.array([[5.0, -np.inf, 0.0]])  # left is near, right is far
    valid = np.array([[True, False, True]])
    assert fill_holes(image, disparity, valid)[0, 1] == 9.0


def test_dibr_with_true_disparity_reproduces_a_plane():
    scene = make_scene(height=16, width=96, disparities=(1.5,), seed=1)
    truth = scene.views(np.arange(5) / 2.0)  # rate 2: inputs at 0, 1, 2
    inputs = truth[::2]
    maps = np.full(inputs.shape[:3], 1.5)
    out = dibr(inputs, 2, maps)
    assert out.shape == truth.shape
    inner = slice(4, -4)
    # nearest-pixel splatting of a 0.75 px shift: about half a pixel of error on a smooth texture
    assert psnr(out[1][:, inner], truth[1][:, inner], peak=1.0) > 30
    assert psnr(out[1][:, inner], truth[1][:, inner], peak=1.0) > psnr(blend(inputs, 2)[1][:, inner],
                                                                        truth[1][:, inner], peak=1.0)


def test_dibr_checks_the_map_shape():
    with pytest.raises(ValueError, match="disparities must have shape"):
        dibr(np.zeros((2, 4, 4)), 2, np.zeros((2, 4, 5)))


def test_estimated_maps_find_a_plane():
    scene = make_scene(height=32, width=128, disparities=(2.0,), seed=2)
    views = scene.views(np.arange(3))
    maps = disparity_maps(views, max_disparity=6)
    assert maps.shape == (3, 32, 128)
    assert abs(np.median(maps) - 2.0) < 0.25
    assert abs(np.median(maps[-1]) - 2.0) < 0.25  # the last view, matched leftwards


def test_propagated_constant_map_stays_constant():
    center = np.full((4, 20), 1.0)
    maps = propagate_disparity(center, 1, 3)
    assert maps.shape == (3, 4, 20)
    np.testing.assert_allclose(maps, 1.0)


def test_sub_pixel_refinement_removes_pixel_locking():
    """The parabola through SAD costs pulls fractional disparities toward whole pixels
    (0.13-0.17 px here); the equiangular fit halves that (0.08-0.09 px), and so does the
    hybrid fit, which takes the equiangular offset where the best cost is well above 0; the
    default (the hybrid fit's bias cancelled by a half-shifted match) and the Gauss-Newton
    refinement recover them (one broadband layer, exact sub-pixel shifts)."""
    rng = np.random.default_rng(0)
    f = rng.uniform(0.01, 0.45, 40)
    ph = rng.uniform(0, 2 * np.pi, 40)
    x = np.arange(160)
    for d in (1.2, 2.33, 2.67):
        views = np.stack([0.5 + 0.02 * np.cos(2 * np.pi * f[:, None] * (x + i * d) + ph[:, None]).sum(0)
                          for i in range(3)])[:, None].repeat(8, axis=1)
        parabola = disparity_maps(views, max_disparity=6, matcher="two-sided-parabola")
        equiangular = disparity_maps(views, max_disparity=6, matcher="two-sided-equiangular")
        hybrid = disparity_maps(views, max_disparity=6, matcher="two-sided")
        default = disparity_maps(views, max_disparity=6)
        refined = disparity_maps(views, max_disparity=6, refine=True, matcher="two-sided")
        inner = (slice(None), slice(None), slice(12, -12))
        locked = abs(np.median(parabola[inner]) - d)
        assert locked > 0.1  # locked toward the nearest whole pixel
        assert abs(np.median(equiangular[inner]) - d) < 0.65 * locked  # 0.078-0.087 px against 0.130-0.169
        assert abs(np.median(hybrid[inner]) - d) < 0.65 * locked
        assert abs(np.median(default[inner]) - d) < 0.25 * locked
        assert abs(np.median(refined[inner]) - d) < 0.02  # no bias left
        assert np.median(np.abs(refined[inner] - d)) < 0.4 * np.median(np.abs(parabola[inner] - d))


def test_the_hybrid_fit_keeps_the_parabola_on_an_exact_whole_pixel_match():
    """Where the best whole shift matches exactly (cost 0) the two sides' costs still differ
    with the texture, and the equiangular fit's offset 0.5 (c0 - c2) / max(c0, c2) is larger
    than the parabola's 0.5 (c0 - c2) / (c0 + c2): why the disparity sweep's whole-pixel points
    lost 4-8 dB through its maps.  The hybrid fit takes the parabola's offset there."""
    rng = np.random.default_rng(1)
    texture = rng.random(400)
    views = np.stack([texture[40 - 2 * i: 360 - 2 * i] for i in range(3)])[:, None].repeat(8, axis=1)
    inner = (slice(None), slice(None), slice(12, -12))
    errors = {m: np.abs(disparity_maps(views, max_disparity=6, matcher=m)[inner] + 2.0).mean()  # HCI sign: -2
              for m in ("two-sided", "two-sided-parabola", "two-sided-equiangular", "two-sided-halfshift")}
    assert errors["two-sided-equiangular"] > 1.4 * errors["two-sided-parabola"], errors  # 0.031 against 0.017 px
    assert errors["two-sided"] < 1.05 * errors["two-sided-parabola"], errors  # the same to 1e-8 px here
    # the bias cancellation leaves an exact match alone (its half-shifted twin is the inexact one)
    assert errors["two-sided-halfshift"] < 1.05 * errors["two-sided"], errors


def test_the_half_shifted_match_cancels_the_sub_pixel_bias():
    """A sub-pixel fit's bias repeats every pixel and changes sign every half pixel, so the
    mean of the estimate and that of the same match with the neighbours shifted by half a
    pixel (``two-sided-halfshift``, Shimizu and Okutomi 2001) cancels most of it: on one
    broadband layer at fractional disparities (0 ... 3 px in sixths) the hybrid fit's median
    error is up to 0.066 px, the cancelled one's up to 0.012; whole-pixel layers stay exact."""
    errors = {"two-sided": [], "two-sided-halfshift": []}
    for d in np.arange(0, 3.01, 1 / 6):
        views = layer_views(float(d), 3, 1, "broadband", rows=16, width=160)
        for m in errors:
            errors[m].append(np.median(disparity_maps(views, max_disparity=6, matcher=m)[1][:, 20:-20]) - d)
    hybrid, cancelled = (np.abs(errors[m]) for m in errors)
    assert hybrid.max() > 0.05, hybrid  # 0.066
    assert cancelled.max() < 0.3 * hybrid.max(), cancelled  # 0.012
    assert cancelled[::6].max() < 1e-6  # the whole-pixel layers (0, 1, 2, 3 px)


def test_only_the_hybrid_matchers_take_the_hybrid_fit(monkeypatch):
    """The pair matcher, the parabola-fit matcher and the range estimate keep the parabola
    (their stored figures stay reproducible): moving the hybrid fit's threshold moves the
    default maps and the uncancelled hybrid's only."""
    import lfcl.disparity as disparity

    scene = make_scene(height=24, width=128, disparities=(1.3, 2.6), seed=3)
    views = scene.views(np.arange(4))
    before = {m: disparity_maps(views, max_disparity=6, matcher=m) for m in disparity.MATCHERS}
    ranges = disparity.estimate_disparity(views)
    monkeypatch.setattr(disparity, "HYBRID_EXACT", 1.0)
    for m in disparity.MATCHERS:
        after = disparity_maps(views, max_disparity=6, matcher=m)
        if m in ("two-sided", "two-sided-halfshift"):  # both take the hybrid fit
            assert np.abs(after - before[m]).max() > 1e-3
        else:
            np.testing.assert_array_equal(after, before[m])
    assert disparity.estimate_disparity(views) == ranges


def test_dibr_closes_the_cracks_of_an_integer_disparity_at_half_way():
    """At t = 1/2 every pixel of a plane with disparity 1 lands on x - 1/2, and rounding puts
    pairs of them on one target: before cracks were closed, every other novel pixel was a
    hole in both warped maps and copied from its neighbour (a one-pixel smear)."""
    rng = np.random.default_rng(4)
    texture = np.convolve(rng.random(160), np.ones(5) / 5, "same")[10:150]  # smooth: interpolation agrees
    x = np.arange(120)
    # view i at x + 20 - i: content at x in view 0 is at x + 1 in view 1, disparity -1 (HCI sign)
    views = np.stack([np.interp(x + 20 - i, np.arange(140), texture) for i in (0, 0.5, 1)])[:, None, :]
    views = np.repeat(views, 3, axis=1)
    maps = -np.ones((2, 3, 120))
    out = dibr(views[::2], 2, maps)
    interior = slice(8, -8)
    new = np.abs(out[1] - views[1])[:, interior].mean()  # the sampler's (cubic) interpolation error
    floats = views[::2].astype(np.float64)
    from lfcl.baselines import warp_pair

    smeared = warp_pair(floats, maps, 0, 0.5, close_cracks=False).blend()[0]
    old = np.abs(smeared - views[1])[:, interior].mean()
    assert new < 0.3 * old  # measured: 0.0059 against 0.026


def test_fill_cracks_leaves_disocclusions_open():
    from lfcl.baselines import fill_cracks

    d = np.array([[2.0, 2.0, -np.inf, 2.2, 5.0, -np.inf, -np.inf, 0.0, 0.0]])
    valid = np.isfinite(d)
    filled, ok = fill_cracks(d, valid)
    assert ok[0, 2] and abs(filled[0, 2] - 2.1) < 1e-12  # a crack inside one surface
    assert not ok[0, 5] and not ok[0, 6]  # a jump of 5 px across the hole: a disocclusion


def _row(noise=0.0, n=5, rate=2, seed=4):
    scene = make_scene(height=16, width=128, disparities=(0.4, 1.7), seed=seed)  # fractional: whole px hide the kernel
    truth = scene.views(np.arange((n - 1) * rate + 1) / rate)
    maps = np.stack([scene.disparity_map(p) for p in np.arange(n) * 1.0])
    noisy = truth + np.random.default_rng(seed).normal(0, noise, truth.shape) if noise else truth
    return truth, noisy[::rate], maps


def test_the_render_samples_a_clean_texture_with_lanczos_and_noisy_inputs_with_cubic():
    """Leave-one-out on the inputs picks the sampler that renders the left-out views better:
    with exact maps Lanczos-6 keeps a clean texture's fine detail at fractional shifts best
    (its leave-one-out error 2 % below Lanczos-3's), Keys cubic smooths independent noise
    (sigma 0.02 and 0.05 of the range)."""
    for noise, expected in ((0.0, "lanczos6"), (0.02, "cubic"), (0.05, "cubic")):
        truth, inputs, maps = _row(noise)
        assert choose_interpolation(inputs, maps) == expected
        scores = {k: np.mean([psnr(v, t, 1.0) for v, t in zip(dibr(inputs, 2, maps, k)[1::2], truth[1::2])])
                  for k in INTERPOLATIONS}
        assert scores[expected] == max(scores.values())
        np.testing.assert_array_equal(dibr(inputs, 2, maps, "auto"), dibr(inputs, 2, maps, expected))


def test_inputs_that_cannot_tell_leave_the_render_to_lanczos3_unless_they_are_one_translated_surface():
    """With whole-pixel disparities every kernel renders the inputs from each other alike (no
    evidence: no pixel counts), yet the views between are fractional shifts.  Where the
    inputs are exact translations of each other (one layer, no occlusion) those views are
    fractional translations of it, which Lanczos-6 interpolates best; where occlusions make
    the inputs differ (a layered scene), Lanczos-3, which keeps the detail Keys cubic loses
    and rings less at the edges; with two inputs there is no leave-one-out at all."""
    from lfcl.baselines import interpolation_errors
    from lfcl.synthetic import layer_views

    truth = layer_views(2.0, 3, 4, "broadband")[..., None]
    inputs, maps = truth[::4], np.full((3, *truth.shape[1:3]), 2.0)
    evidence = interpolation_errors(inputs, maps)
    assert evidence.pixels == 0 and evidence.sampled > 0 and evidence.exact_translation()
    assert evidence.choice() == "lanczos6"
    scores = {k: np.mean([psnr(v[:, 8:-8], t[:, 8:-8], 1.0) for v, t in zip(dibr(inputs, 4, maps, k), truth)
                          if not np.array_equal(v, t)]) for k in INTERPOLATIONS}
    assert scores["lanczos6"] > scores["lanczos3"] + 3.0 and scores["lanczos3"] > scores["cubic"] + 1.0
    scene = make_scene(height=16, width=128, disparities=(0.0, 2.0), seed=4)  # whole pixels, occluded
    layered, maps = scene.views(np.arange(3) * 1.0), np.stack([scene.disparity_map(p) for p in range(3)])
    evidence = interpolation_errors(layered, maps)
    assert evidence.pixels == 0 and not evidence.exact_translation() and evidence.choice() == "lanczos3"
    truth, inputs, maps = _row(n=2)
    assert choose_interpolation(inputs, maps) == "lanczos3"
    with pytest.raises(ValueError, match="interpolation must be one of cubic, lanczos3, lanczos6, got 'sinc'"):
        dibr(inputs, 2, maps, "sinc")


def test_another_kernel_needs_a_clear_margin_and_enough_fractional_pixels():
    from lfcl.baselines import CUBIC_MARGIN, INFORMATIVE, LANCZOS6_MARGIN, SamplerEvidence

    def choice(cubic, lanczos6=1.1, pixels=100, sampled=100):
        return SamplerEvidence({"cubic": cubic, "lanczos3": 1.0, "lanczos6": lanczos6}, pixels, sampled).choice()

    assert choice(1 - 2 * CUBIC_MARGIN) == "cubic"
    assert choice(1 - CUBIC_MARGIN / 2) == "lanczos3"  # within the two-gap test's bias toward smoothing
    assert choice(1.2) == "lanczos3"
    assert choice(1.2, lanczos6=1 - 2 * LANCZOS6_MARGIN) == "lanczos6"
    assert choice(1.2, lanczos6=1 - LANCZOS6_MARGIN / 2) == "lanczos3"  # the longer kernel rings on map errors
    assert choice(0.9, lanczos6=0.8) == "lanczos6" and choice(0.8, lanczos6=0.9) == "cubic"  # both clear: the lower
    assert choice(0.5, pixels=int(INFORMATIVE * 100) - 1) == "lanczos3"  # too few pixels tell the kernels apart
    assert choice(1.2, lanczos6=0.5, pixels=int(INFORMATIVE * 100) - 1) == "lanczos3"
    # another margin (bench/sampler.py scores them on held-out cases): 0.5 % lower is cubic at 0.4 %
    evidence = SamplerEvidence({"cubic": 0.995, "lanczos3": 1.0, "lanczos6": 1.0}, 100, 100)
    assert (evidence.choice(), evidence.choice(0.004), evidence.choice(0.0)) == ("lanczos3", "cubic", "cubic")
    total = (SamplerEvidence({"cubic": 0.5, "lanczos3": 1.0, "lanczos6": 1.0}, 50, 100)
             + SamplerEvidence({"cubic": 0.0, "lanczos3": 0.0, "lanczos6": 0.0}, 0, 100))
    assert (total.pixels, total.sampled, total.choice()) == (50, 200, "cubic")


def _noisy_row(noise: float, map_error: float = 0.0, n: int = 6, rate: int = 2):
    scene = make_scene(height=16, width=128, disparities=(0.0, 1.5), seed=4)
    positions = np.arange((n - 1) * rate + 1) / rate
    truth = scene.views(positions)
    maps = np.stack([scene.disparity_map(p) for p in positions[::rate]]) + map_error
    inputs = truth[::rate] + np.random.default_rng(1).normal(0, noise, truth[::rate].shape)
    return truth, inputs, maps


def _left_out_psnr(views, truth, rate=2):
    return np.mean([psnr(views[k][:, 8:-8], truth[k][:, 8:-8], peak=1.0) for k in range(len(truth)) if k % rate])


def test_outer_views_average_the_cameras_noise_and_the_inputs_say_so():
    from lfcl.baselines import choose_outer

    truth, inputs, maps = _noisy_row(noise=0.02)
    two = _left_out_psnr(dibr(inputs, 2, maps, "lanczos3"), truth)
    four = dibr(inputs, 2, maps, "lanczos3", outer=True)
    # four views' noise averages down: about 1.3 dB here (2 dB in pure noise at t = 1/2)
    assert _left_out_psnr(four, truth) > two + 1.0
    assert choose_outer(inputs, maps, "lanczos3")
    np.testing.assert_array_equal(dibr(inputs, 2, maps, "lanczos3", outer="auto"), four)


def test_outer_views_stay_out_where_clean_views_meet_wrong_maps_and_the_inputs_say_so():
    from lfcl.baselines import choose_outer

    truth, inputs, maps = _noisy_row(noise=0.0, map_error=0.3)  # every map 0.3 px off, no noise
    two = dibr(inputs, 2, maps, "lanczos3")
    # the outer views' larger shifts carry the error further: they cost (about 2 dB here) ...
    assert _left_out_psnr(dibr(inputs, 2, maps, "lanczos3", outer=True), truth) < _left_out_psnr(two, truth) - 1.0
    # ... and the leave-one-out on the inputs sees it
    assert not choose_outer(inputs, maps, "lanczos3")
    np.testing.assert_array_equal(dibr(inputs, 2, maps, "lanczos3", outer="auto"), two)


def test_three_inputs_are_asked_from_their_ends_and_two_cannot_tell():
    from lfcl.baselines import choose_outer, outer_view_errors

    _, noisy, maps = _noisy_row(noise=0.02, n=3)
    assert choose_outer(noisy, maps, "lanczos3")
    _, clean, wrong = _noisy_row(noise=0.0, map_error=0.3, n=3)
    assert not choose_outer(clean, wrong, "lanczos3")
    still = np.repeat(clean[:1], 3, axis=0)  # a scene that does not move: every view alike, a tie
    assert not choose_outer(still, np.zeros(still.shape[:3]) + 0.01, "lanczos3")
    evidence = outer_view_errors(clean[:2], wrong[:2])  # no outer view to take
    assert evidence.pixels == 0 and not evidence.choice("cubic")
    with pytest.raises(ValueError, match="outer must be True, False or 'auto', got 'yes'"):
        dibr(clean, 2, wrong, outer="yes")


def test_the_outer_views_weigh_in_the_leave_one_out_as_in_the_render():
    from lfcl.baselines import outer_test_weight, outer_view_errors

    for inner in (1, 2):  # their share half-way between inputs, m / (6 + m), whatever the m outer views
        for m in (1, 2):
            f = outer_test_weight(inner)
            assert m * f / 2 / (inner + m * f / 2) == pytest.approx(m / (6 + m))
    # 3 flat inputs, the far one brighter by delta, still maps: each end input is predicted from
    # the middle one alone (exact for input 0, off by delta for input 2) and with the far end
    delta, n_pixels = 0.01, 4 * 32
    inputs = np.full((3, 4, 32), 0.5)
    inputs[2] += delta
    evidence = outer_view_errors(inputs, np.zeros((3, 4, 32)), interpolations=("cubic",))
    # the spread is 8 x the median aligned difference, delta / 2 (half the pairs differ by delta)
    w = outer_test_weight(1) * np.exp(-((delta / (4 * delta)) ** 2)) / 2  # input 2, 2 away from input 0
    assert evidence.pixels == 2 * n_pixels
    assert evidence.two["cubic"] == pytest.approx(n_pixels * delta**2)
    # input 0 pulled toward input 2 by w / (1 + w); input 2 gets input 0's 0.5 from both sides
    assert evidence.four["cubic"] == pytest.approx(n_pixels * ((w * delta / (1 + w)) ** 2 + delta**2))
