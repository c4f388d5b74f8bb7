import numpy as np
import pytest

import lfcl
from lfcl.baselines import blend
from lfcl.metrics import psnr
from lfcl.synthetic import make_scene


def _scene_views(rate, n=4, disparities=(0.0, 1.5, 3.0), height=16, width=80, seed=5):
    scene = make_scene(height=height, width=width, disparities=disparities, seed=seed)
    truth = scene.views(np.arange((n - 1) * rate + 1) / rate)
    return truth[::rate], truth


def _left_out_psnr(views, truth, rate):
    return np.mean([psnr(views[k], truth[k], 1.0) for k in range(len(truth)) if k % rate])


@pytest.fixture(scope="module")
def synthetic_x4():
    inputs, truth = _scene_views(4)
    return inputs, truth


def test_reconstruct_beats_blending_with_the_right_sign_and_loses_with_the_wrong_one(synthetic_x4):
    inputs, truth = synthetic_x4
    right = lfcl.reconstruct(inputs, 4, disparity=(0.0, 3.0), backend="numpy")
    wrong = lfcl.reconstruct(inputs, 4, disparity=(-3.0, 0.0), backend="numpy")
    base = _left_out_psnr(blend(inputs, 4), truth, 4)
    good = _left_out_psnr(right, truth, 4)
    bad = _left_out_psnr(wrong, truth, 4)
    assert good > base + 2.0
    assert bad < base  # a flipped disparity sign drops quality below plain blending
    assert right.shape == truth.shape and right.dtype == np.float32


def test_captured_views_come_back_unchanged_in_the_input_dtype():
    inputs, _ = _scene_views(2, height=8, width=64)
    for dtype, peak in ((np.uint8, 255), (np.uint16, 65535)):
        arr = np.rint(inputs * peak).astype(dtype)
        out = lfcl.reconstruct(arr, 2, disparity=(0, 3), backend="numpy", iterations=5)
        assert out.dtype == dtype and out.shape == (7,) + arr.shape[1:]
        np.testing.assert_array_equal(out[::2], arr)
    grey = lfcl.reconstruct(inputs[..., 0], 2, disparity=(0, 3), backend="numpy", iterations=5)
    assert grey.shape == (7, 8, 64)  # grey stays grey
    np.testing.assert_array_equal(grey[::2], inputs[..., 0])


def test_channel_axis_keeps_the_callers_layout():
    inputs, _ = _scene_views(2, height=8, width=64)
    last = lfcl.reconstruct(inputs, 2, disparity=(0, 3), backend="numpy", iterations=3)
    first = lfcl.reconstruct(np.moveaxis(inputs, -1, 1), 2, disparity=(0, 3), backend="numpy", iterations=3,
                             channel_axis=1)
    assert first.shape == (7, 3, 8, 64)
    np.testing.assert_array_equal(np.moveaxis(first, 1, -1), last)
    with pytest.raises(ValueError, match="channel_axis cannot be 0"):
        lfcl.reconstruct(inputs, 2, disparity=(0, 3), channel_axis=0)


@pytest.mark.parametrize("option,value,message", [
    ("tolerance", -1, "tolerance must be >= 0"),
    ("iterations", 0, "iterations must be >= 1"),
    ("iterations", 2.5, "iterations must be an integer"),
    ("lambda_max", 0.0, "lambda_max must be > 0"),
    ("lambda_min", float("nan"), "lambda_min must be a finite number"),
    ("memory_budget", -5, "memory_budget must be > 0"),
    ("rows_per_block", 0, "rows_per_block must be >= 1"),
    ("frame_density", 0, "frame_density must be > 0"),
    ("quality", "ultra", "quality must be one of fast, balanced, best"),
    ("shear", "bicubic", "shear must be one of"),
    ("guide", "magic", "guide must be one of dibr, none"),
])
def test_every_option_is_validated_with_its_name(option, value, message):
    inputs, _ = _scene_views(2, height=4, width=32)
    with pytest.raises(ValueError, match=message):
        lfcl.reconstruct(inputs, 2, disparity=(0, 3), backend="numpy", **{option: value})


@pytest.mark.parametrize("rate", [0, -2, 2.5, True, "4"])
def test_bad_rates_are_refused(rate):
    inputs, _ = _scene_views(2, height=4, width=32)
    with pytest.raises(ValueError, match="rate must be an integer >= 1"):
        lfcl.reconstruct(inputs, rate, disparity=(0, 3), backend="numpy")


def test_rate_one_returns_the_input():
    inputs, _ = _scene_views(2, height=8, width=64)
    out = lfcl.reconstruct(inputs, 1, disparity=(0, 3), backend="numpy")
    np.testing.assert_array_equal(out, inputs)


def test_disparity_is_estimated_when_omitted(synthetic_x4):
    inputs, truth = synthetic_x4
    result = lfcl.reconstruct_with_info(inputs, 4, backend="numpy", iterations=10)
    assert result.disparity_source == "estimated"
    lo, hi = result.disparity
    assert lo <= 0.0 + 0.3 and hi >= 3.0 - 0.3 and hi - lo < 6


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(rate=0), "rate"),
        (dict(rate=2, disparity=(3, 1)), "reversed"),
        (dict(rate=2, disparity=(-50, 50)), "at most 6 scales"),
        (dict(rate=2, precision="float16"), "precision"),
        (dict(rate=2, method="admm"), "method"),
        (dict(rate=2, backend="cuda"), "backend"),
    ],
)
def test_bad_parameters_get_clear_errors(kwargs, match):
    inputs, _ = _scene_views(2, height=8, width=64)
    with pytest.raises(ValueError, match=match):
        lfcl.reconstruct(inputs, **{"disparity": (0, 1), "backend": "numpy", **kwargs})


def test_bad_views_get_clear_errors():
    inputs, _ = _scene_views(2, height=8, width=64)
    with pytest.raises(ValueError, match="at least 2 views"):
        lfcl.reconstruct(inputs[:1], 2, disparity=(0, 1), backend="numpy")
    bad = inputs.copy()
    bad[1, 3, 4, 0] = np.nan
    with pytest.raises(ValueError, match="NaN/Inf .* view 1, row 3, column 4"):
        lfcl.reconstruct(bad, 2, disparity=(0, 1), backend="numpy")
    with pytest.raises(ValueError, match="shape"):
        lfcl.reconstruct(np.zeros((3, 4)), 2, disparity=(0, 1), backend="numpy")


def test_blocks_of_rows_give_the_same_result_as_one_block():
    inputs, _ = _scene_views(2, height=8, width=64)
    one = lfcl.reconstruct(inputs, 2, disparity=(0, 3), backend="numpy", iterations=5)
    blocks = lfcl.reconstruct(inputs, 2, disparity=(0, 3), backend="numpy", iterations=5, rows_per_block=3)
    np.testing.assert_array_equal(one, blocks)


def test_luma_only_solves_a_third_and_stays_close():
    from lfcl.synthetic import make_scene

    scene = make_scene(height=8, width=64, disparities=(0.0, 1.5), seed=7)
    truth = (np.clip(scene.views(np.arange(5) / 2), 0, 1) * 255).round().astype(np.uint8)
    inputs = truth[::2]
    full = lfcl.reconstruct(inputs, 2, disparity=(0, 3), backend="numpy", iterations=10)
    luma = lfcl.reconstruct(inputs, 2, disparity=(0, 3), backend="numpy", iterations=10, luma_only=True)
    assert luma.shape == full.shape and luma.dtype == np.uint8
    np.testing.assert_array_equal(luma[::2], inputs)  # captured views exact through the colour transform
    p_full = np.mean([psnr(full[k], truth[k]) for k in (1, 3)])
    p_luma = np.mean([psnr(luma[k], truth[k]) for k in (1, 3)])
    assert p_luma > p_full - 3.0  # chroma by interpolation: close, not equal
    assert np.abs(luma.astype(int) - full.astype(int)).max() > 0  # it did take the other path


def test_luma_only_needs_rgb():
    with pytest.raises(ValueError, match="luma_only needs RGB"):
        lfcl.reconstruct(np.zeros((3, 4, 16), np.float32), 2, disparity=(0, 1), backend="numpy", luma_only=True)
