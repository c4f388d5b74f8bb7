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
