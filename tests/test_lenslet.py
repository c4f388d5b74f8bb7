"""Lenslet cameras: the fine detail neighbouring views share at the same pixel."""

import json

import numpy as np
import pytest

import lfcl
from lfcl.baselines import blend, dibr
from lfcl.cli import main
from lfcl.disparity import disparity_maps
from lfcl.grid import reconstruct_grid
from lfcl.io import read_folder, write_image
from lfcl.lenslet import DETAIL_WEIGHT, add_shared_detail, add_shared_detail_to_views, smooth_x
from lfcl.metrics import psnr
from lfcl.options import Options
from lfcl.synthetic import make_scene


def _left_out(views, truth, rate, peak=1.0):
    return np.mean([psnr(views[k], truth[k], peak) for k in range(len(truth)) if k % rate])


def _noisy_row(shared_noise: bool, rate=2, n=4, height=8, width=96, seed=3, amount=0.02):
    """A synthetic row of views (smooth layered scene at 1 and 2 px per view) with sensor noise:
    like a lenslet camera's (``shared_noise``: view u holds noise fields u and u + 1, as if
    demosaicing mixed the adjacent sensor pixels that become adjacent views) or a camera
    array's (independent per view)."""
    scene = make_scene(height=height, width=width, disparities=(1.0, 2.0), channels=1, seed=seed,
                       max_frequency=0.05)
    views = (n - 1) * rate + 1
    clean = scene.views(np.arange(views, dtype=float))[..., 0]
    rng = np.random.default_rng(seed)
    if shared_noise:
        noise = rng.normal(0, amount, (views + 1, height, width))
        truth = clean + (noise[:-1] + noise[1:]) / np.sqrt(2)
    else:
        truth = clean + rng.normal(0, amount, clean.shape)
    maps = np.stack([scene.disparity_map(p) for p in range(0, views, rate)]) * rate
    return truth.astype(np.float32), maps


def test_smoothing_keeps_constants_and_removes_the_finest_detail():
    flat = np.full((2, 40), 0.3, np.float32)
    np.testing.assert_allclose(smooth_x(flat), flat, atol=1e-6)
    # the finest detail (Nyquist, amplitude 0.5) keeps the sampled Gaussian's response there, twice the
    # continuous one (its two aliased lobes meet): 2 exp(-(pi sigma)^2 / 2) = 0.18 at 0.7 px
    alternating = np.tile([0.0, 1.0], 20).astype(np.float32)[None]
    expected = 2 * np.exp(-(np.pi * 0.7) ** 2 / 2)
    assert np.ptp(smooth_x(alternating, 0.7)[:, 4:-4]) == pytest.approx(expected, rel=0.05)


def test_views_next_to_an_input_take_its_detail_the_others_do_not_change():
    rng = np.random.default_rng(0)
    rate, n, w = 4, 3, 64
    inputs = rng.uniform(0, 1, (2, n, w)).astype(np.float32)
    views = np.repeat(smooth_x(inputs, 3.0), rate, axis=1)[:, : (n - 1) * rate + 1]  # detail-free
    out = add_shared_detail(views, inputs, rate)
    np.testing.assert_array_equal(out[:, ::rate], views[:, ::rate])  # the inputs' rows
    np.testing.assert_array_equal(out[:, 2], views[:, 2])  # two views from either input
    detail = inputs[:, 0] - smooth_x(inputs[:, 0])
    added = out[:, 1] - views[:, 1]
    own = views[:, 1] - smooth_x(views[:, 1])
    np.testing.assert_allclose(added, DETAIL_WEIGHT[1] * (detail - own), atol=1e-5)
    # at rate 2 the view between two inputs takes the mean of both
    out2 = add_shared_detail(views[:, :5], inputs[:, :3], 2)
    mean_detail = (inputs[:, :2] - smooth_x(inputs[:, :2])).mean(axis=1)
    own2 = views[:, 1] - smooth_x(views[:, 1])
    np.testing.assert_allclose(out2[:, 1] - views[:, 1], DETAIL_WEIGHT[2] * (mean_detail - own2), atol=1e-5)
    np.testing.assert_array_equal(add_shared_detail(inputs, inputs, 1), inputs)
    with pytest.raises(ValueError, match="rows"):
        add_shared_detail(views[:, :4], inputs, rate)
    # whole views (m, H, W, C): the same step along each row of each channel
    whole = np.moveaxis(np.stack([views, views[::-1]], axis=-1), 0, 1)  # (m, 2, W, C) with H = 2 rows
    whole_in = np.moveaxis(np.stack([inputs, inputs[::-1]], axis=-1), 0, 1)
    expected = np.moveaxis(np.stack([out, add_shared_detail(views[::-1], inputs[::-1], rate)], axis=-1), 0, 1)
    np.testing.assert_allclose(add_shared_detail_to_views(whole, whole_in, rate), expected, atol=1e-6)
    assert add_shared_detail_to_views(whole * 255, whole_in * 255, rate, np.uint8).dtype == np.uint8


def test_shared_detail_lifts_dibr_and_the_reconstruction_only_where_views_share_it():
    rate = 2
    gains = {}
    for shared_noise in (True, False):
        truth, maps = _noisy_row(shared_noise, rate=rate)
        inputs = truth[::rate]
        render = dibr(inputs, rate, maps)
        detailed = add_shared_detail_to_views(render, inputs, rate)
        opts = dict(disparity=(2, 4), disparity_maps=maps, backend="numpy")
        plain = lfcl.reconstruct(inputs, rate, **opts)
        lens = lfcl.reconstruct(inputs, rate, lenslet=True, **opts)
        np.testing.assert_array_equal(lens[::rate], inputs)
        gains[shared_noise] = (_left_out(detailed, truth, rate) - _left_out(render, truth, rate),
                               _left_out(lens, truth, rate) - _left_out(plain, truth, rate))
    # measured: DIBR +1.8 / +0.6 dB, lfcl +0.5 / -0.7 dB (shared / independent noise; +1.1 / -0.3
    # before the render's outer views, which average the independent part of the noise first)
    assert gains[True][0] > 1.0 and gains[True][1] > 0.3, gains
    assert gains[True][1] > gains[False][1] + 1.0, gains


def test_lytro_x2_with_shared_detail_beats_blending_and_dibr(shared):
    """The measured reason lenslet=True exists: on the Lytro scene at rate 2 blending beats DIBR;
    with the detail neighbouring views share put back, the reconstruction beats both."""
    folder = shared("data", "lytro_2067_row05")
    full = read_folder(folder).loaded()[:, 168:184]
    inputs = full[::2]
    maps = disparity_maps(read_folder(folder).loaded()[::2, 152:200], max_disparity=5)[:, 16:32]
    views = lfcl.reconstruct(inputs, 2, disparity=(-0.5, 2.5), disparity_maps=maps, quality="fast", lenslet=True)
    score = _left_out(views, full, 2, 255.0)
    assert score > _left_out(blend(inputs, 2), full, 2, 255.0) + 0.3
    assert score > _left_out(dibr(inputs, 2, maps), full, 2, 255.0) + 0.3


def test_lenslet_is_a_flag_of_the_options_and_the_cli(tmp_path, capsys):
    with pytest.raises(ValueError, match="lenslet must be True or False"):
        Options(lenslet="yes")
    scene = make_scene(height=8, width=48, disparities=(0.0, 1.0), seed=5)
    folder = tmp_path / "row"
    folder.mkdir()
    for k in range(5):
        write_image(folder / f"{k + 1:04d}.png", np.rint(scene.render(k) * 255).astype(np.uint8))
    out = tmp_path / "dense"
    assert main(["reconstruct", str(folder), "-o", str(out), "--rate", "2", "--every", "2", "--backend", "numpy",
                 "--disparity", "0", "2", "--quality", "fast", "--lenslet"]) == 0
    capsys.readouterr()
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["parameters"]["lenslet"] is True


def test_a_grid_takes_the_shared_detail_in_both_passes():
    """A lenslet camera's views are a grid: both the row and the column pass put the detail
    back (each along its own parallax axis); the captured views stay exact."""
    scene = make_scene(height=24, width=40, disparities=(0.0, 1.0), seed=4)
    truth = scene.grid(np.arange(5) / 2, np.arange(5) / 2).astype(np.float32)  # 3 x 3 inputs at rate 2
    inputs = truth[::2, ::2]
    opts = dict(disparity=(0, 1), disparity_v=(0, 1), backend="numpy", quality="fast")
    plain = reconstruct_grid(inputs, 2, **opts)
    lens = reconstruct_grid(inputs, 2, lenslet=True, **opts)
    np.testing.assert_array_equal(lens[::2, ::2], inputs)
    changed = np.abs(lens - plain).max(axis=(2, 3, 4)) > 1e-6
    assert changed[0, 1] and changed[1, 0] and changed[1, 1]  # a row-pass, a column-pass and a centre view
