"""Real light fields from ../shared/data on small bands of image rows (skipped without them)."""

import numpy as np
import pytest

import lfcl
from lfcl.baselines import blend
from lfcl.disparity import estimate_disparity
from lfcl.io import hci_disparity_range, read_folder
from lfcl.metrics import psnr


def _band(shared, scene, rows):
    return read_folder(shared("data", scene)).loaded()[:, rows]


def _score(views, truth, rate):
    return np.mean([psnr(views[k], truth[k]) for k in range(len(truth)) if k % rate])


@pytest.fixture(scope="module")
def backend():
    return None  # the default: OpenCL where a device exists, else NumPy


def test_backgammon_x2_small_disparity_does_not_lose_to_blending(backend, shared):
    full = _band(shared, "hci_backgammon_row4", slice(200, 208))
    truth = full[:9]
    inputs = truth[::2]
    # ground-truth range of the centre view, -1.55 .. 0.53 px per view step, times the rate
    out = lfcl.reconstruct(inputs, 2, disparity=(-3.1, 1.06), backend=backend)
    assert _score(out, truth, 2) > _score(blend(inputs, 2), truth, 2) - 0.5


def test_tower_x2_large_disparity_beats_blending_by_3db(backend, shared):
    folder = shared("data", "hci_tower_row4")
    full = _band(shared, "hci_tower_row4", slice(300, 304))
    dmin, dmax = hci_disparity_range(folder)
    out = lfcl.reconstruct(full[::2], 2, disparity=(2 * dmin, 2 * dmax), backend=backend)
    assert _score(out, full, 2) > _score(blend(full[::2], 2), full, 2) + 3.0


def test_disparity_estimate_covers_the_ground_truth_range(shared):
    folder = shared("data", "hci_backgammon_row4")
    views = read_folder(folder).views
    lo, hi = estimate_disparity(views[::2])
    # ground truth between views 2 apart: -3.1 .. 1.06 px; the estimate must cover the bulk
    assert lo <= -2.9 and hi >= 0.9 and hi - lo < 7


def test_backgammons_true_map_reads_the_right_way_up(shared):
    # the PFM stores its bottom row first; read_image returns the top row first on every
    # OpenImageIO release (lfcl reads PFM itself): warping Cam041 onto Cam040 through the map
    # matches Cam040 (39.8 dB measured; upside down, 30.8)
    from lfcl.epi import sample_rows
    from lfcl.io import read_image

    folder = shared("data", "hci_backgammon_row4")
    gt = read_image(folder / "gt_disp_lowres_Cam040.pfm")[:, :, 0].astype(np.float64)
    row = read_folder(folder)
    views = row.loaded().astype(np.float64)
    centre = [f.name for f in row.files].index("input_Cam040.png")
    x = np.arange(gt.shape[1])[None, :]
    core = np.s_[20:-20, 20:-20]
    for disparity, lowest, highest in ((gt, 38.0, 99.0), (gt[::-1], 0.0, 33.0)):
        warped = np.moveaxis(sample_rows(np.moveaxis(views[centre + 1], -1, 0), x - disparity, "cubic"), 0, -1)
        mse = np.mean((warped[core] - views[centre][core]) ** 2)
        assert lowest < 10 * np.log10(255.0**2 / mse) < highest
