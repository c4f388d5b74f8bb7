"""Frames fitted to windows along x: the layout, the seams' weights, and the windows' own frames."""

import numpy as np
import pytest

import lfcl
import lfcl.presets
from lfcl.metrics import psnr
from lfcl.synthetic import make_scene
from lfcl.windowframes import extent, seam_weights, window_cores, window_margin


@pytest.mark.parametrize("width, window, margin", [(512, 128, 32), (437, 128, 32), (200, 64, 40), (100, 128, 32)])
def test_windows_tile_the_width_and_their_weights_sum_to_one(width, window, margin):
    cores = window_cores(width, window, margin)
    assert cores[0][0] == 0 and cores[-1][1] == width
    assert all(b == a for (_, b), (a, _) in zip(cores[:-1], cores[1:]))  # cores tile 0:width
    assert all(b - a >= 2 * margin for a, b in cores) or len(cores) == 1
    for merged in (cores, [(cores[0][0], cores[-1][1])] if len(cores) < 3 else [cores[0], (cores[1][0], cores[-1][1])]):
        layout = [(*extent(a, b, width, margin)[:1], a, b, extent(a, b, width, margin)[1]) for a, b in merged]
        total = np.zeros(width)
        for (x0, a, b, x1), w in zip(layout, seam_weights(layout, margin)):
            assert (x0, x1) == (max(0, a - margin), min(width, b + margin)) and w.shape == (x1 - x0,)
            assert w.min() >= 0
            total[x0:x1] += w
        np.testing.assert_allclose(total, 1.0, atol=1e-6)
        if len(layout) > 1:  # a window's own border (where its EPIs end) carries no weight
            (x0, _, b, x1), w = layout[0], seam_weights(layout, margin)[0]
            assert np.all(w[b + margin // 2 - x0:] == 0) and x1 - (b + margin // 2) == margin // 2


def test_one_window_when_the_width_holds_no_two_cores_and_the_margin_follows_the_disparity():
    assert len(window_cores(100, 128, 32)) == 1 and len(window_cores(120, 64, 32)) == 1
    assert window_margin((0.0, 2.0)) == 32 and window_margin((-23.2, 4.0)) == 48


def _deep_left(rate=2, n=3, height=8):
    """64 px of a deep scene (0 .. 4 px between inputs) beside 256 px of a flat one (0 .. 0.3 px)."""
    positions = np.arange((n - 1) * rate + 1) / rate
    deep = make_scene(height=height, width=64, disparities=(0.0, 2.0, 4.0), seed=4).views(positions)
    flat = make_scene(height=height, width=256, disparities=(0.0, 0.3), seed=3).views(positions)
    return np.concatenate([deep, flat], axis=2)


def _mean_psnr(views, truth, rate):
    return np.mean([psnr(views[k], truth[k], 1.0) for k in range(len(truth)) if k % rate])


# windows wherever they save a scale and no work: this small scene's windows save about 40 % of
# the work, less than the default threshold asks for
ANY_SAVING = dict(window_max_work=1.0)


def test_windows_get_the_frames_their_ranges_need_and_lose_nothing():
    truth = _deep_left()
    inputs = truth[::2]
    runs = {fit: lfcl.reconstruct_with_info(inputs, 2, disparity=(0.0, 4.0), frame_fit=fit, frame_window=64,
                                            quality="fast", **ANY_SAVING) for fit in ("band", "window")}
    details = runs["window"].details
    assert details["frame_fit"] == "window" and details["windowed_bands"] == 1 and details["window_cores"] == 5
    band_j = int(next(iter(runs["band"].details["bands_per_scales"]))[2:])
    used = {int(k[2:]): v for k, v in details["windows_per_scales"].items()}
    # the deep window keeps the band's frame, the two flat ones are merged into one with a smaller frame
    assert used == {band_j: 1, band_j - 1: 1}, used
    score = {fit: _mean_psnr(r.views, truth, 2) for fit, r in runs.items()}
    assert score["window"] > score["band"] - 0.3, score
    np.testing.assert_array_equal(runs["window"].views[::2], inputs)  # captured views bit-exact


def test_a_band_whose_windows_save_too_little_work_is_solved_whole():
    truth = _deep_left()
    inputs = truth[::2]
    threshold = lfcl.presets.WINDOW_MAX_WORK["balanced"]  # fast cuts wherever windows cost no more work
    runs = {fit: lfcl.reconstruct_with_info(inputs, 2, disparity=(0.0, 4.0), frame_fit=fit, frame_window=64,
                                            quality="fast", window_max_work=threshold) for fit in ("band", "window")}
    details = runs["window"].details
    assert details["windowed_bands"] == 0 and details["bands_kept_whole"] == 1
    assert threshold < details["window_work_ratios"][0] < 1
    np.testing.assert_array_equal(runs["window"].views, runs["band"].views)


def test_the_work_threshold_is_an_option_and_is_validated():
    """The ratio that cut the band above at 1 keeps it whole when the threshold is just under it."""
    truth = _deep_left()
    inputs = truth[::2]
    cut = lfcl.reconstruct_with_info(inputs, 2, disparity=(0.0, 4.0), frame_window=64, quality="fast", **ANY_SAVING)
    ratio = cut.details["window_work_ratios"][0]
    whole = lfcl.reconstruct_with_info(inputs, 2, disparity=(0.0, 4.0), frame_window=64, quality="fast",
                                       window_max_work=ratio - 0.01)
    assert cut.details["windowed_bands"] == 1 and whole.details["windowed_bands"] == 0
    assert whole.settings is not None and whole.settings.window_max_work == ratio - 0.01
    # fast's own threshold (1) cuts it too
    fast = lfcl.reconstruct_with_info(inputs, 2, disparity=(0.0, 4.0), frame_window=64, quality="fast")
    np.testing.assert_array_equal(fast.views, cut.views)
    with pytest.raises(ValueError, match="window_max_work"):
        lfcl.reconstruct(inputs, 2, disparity=(0, 4), window_max_work=-1)


def test_a_band_whose_windows_save_no_scale_is_solved_whole():
    truth = _deep_left()[:, :, :64]
    truth = np.concatenate([truth, truth[:, :, ::-1], truth], axis=2)  # deep everywhere
    inputs = truth[::2]
    runs = {fit: lfcl.reconstruct_with_info(inputs, 2, disparity=(0.0, 4.0), frame_fit=fit, frame_window=64,
                                            quality="fast") for fit in ("band", "window")}
    assert runs["window"].details["windowed_bands"] == 0
    np.testing.assert_array_equal(runs["window"].views, runs["band"].views)


def test_the_window_width_is_validated():
    with pytest.raises(ValueError, match="frame_window"):
        lfcl.reconstruct(np.zeros((2, 4, 64)), 2, disparity=(0, 1), frame_window=4)


def test_the_command_line_fits_frames_per_window(tmp_path):
    import json

    from lfcl.cli import main
    from lfcl.io import write_image

    truth = _deep_left()
    folder = tmp_path / "row"
    folder.mkdir()
    for k, view in enumerate(truth[::2]):
        write_image(folder / f"{k:04d}.png", np.rint(np.clip(view, 0, 1) * 255).astype(np.uint8))
    out = tmp_path / "out"
    args = ["--rate", "2", "--disparity", "0", "4", "--quality", "fast", "--quiet"]
    assert main(["reconstruct", str(folder), "-o", str(out), "--frame-fit", "window", "--frame-window", "64",
                 "--window-max-work", "1"] + args) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["parameters"]["frame_fit"] == "window" and manifest["parameters"]["frame_window"] == 64
    assert manifest["parameters"]["window_max_work"] == 1.0
    assert manifest["details"]["windowed_bands"] == 1
    assert main(["reconstruct", str(folder), "-o", str(tmp_path / "bad"), "--frame-window", "8"] + args) == 2
