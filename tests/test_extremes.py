"""Numerical stability at the extremes (default backend: OpenCL on PoCL where available)."""

import numpy as np
import pytest

import lfcl
from lfcl.epi import DisparityRangeError
from lfcl.io import read_folder, write_image
from lfcl.reference import SolverOptions, solve
from lfcl.synthetic import make_scene


def _views(height=4, width=48, n=3, disparities=(0.0, 1.0), seed=4):
    return make_scene(height=height, width=width, disparities=disparities, seed=seed).views(np.arange(n))


@pytest.mark.parametrize("value,dtype", [(0, np.uint8), (255, np.uint8), (65535, np.uint16), (0.0, np.float32),
                                         (0.37, np.float32)])
def test_constant_zero_and_saturated_inputs_stay_put(value, dtype):
    views = np.full((3, 4, 40, 3), value, dtype=dtype)
    out = lfcl.reconstruct(views, 4, disparity=(-1, 1))
    assert out.dtype == dtype
    np.testing.assert_array_equal(out, np.full((9, 4, 40, 3), value, dtype=dtype))


def test_hdr_float_range_1e_minus6_to_1e6_is_scale_invariant(tmp_path):
    base = _views()
    # per-channel scales from 1e-6 to 1e6: each EPI is normalised by its own min/max
    hdr = (base * np.array([1e-6, 1.0, 1e6], np.float32)).astype(np.float32)
    for k, v in enumerate(hdr):
        write_image(tmp_path / f"{k:04d}.exr", v)
    read = read_folder(tmp_path).views
    np.testing.assert_array_equal(read, hdr)
    out = lfcl.reconstruct(read, 2, disparity=(0, 1))
    ref = lfcl.reconstruct(base, 2, disparity=(0, 1))
    assert np.all(np.isfinite(out))
    # equal up to float32 round-off of the normalisation, which can flip a coefficient sitting
    # at its threshold (the same bound as OpenCL vs NumPy in float32, test_engine.py)
    for c, s in enumerate((1e-6, 1.0, 1e6)):
        diff = np.abs(out[..., c] / s - ref[..., c])
        assert diff.max() < 0.03 and np.median(diff) < 1e-4


def test_one_pixel_high_and_4096_wide_views():
    scene = make_scene(height=1, width=4096, disparities=(0.0, 1.0), seed=4)
    views = scene.views([0, 1])
    out = lfcl.reconstruct(views, 2, disparity=(0, 1))
    assert out.shape == (3, 1, 4096, 3) and np.all(np.isfinite(out))
    np.testing.assert_array_equal(out[::2], views)
    assert np.abs(out[1] - scene.render(0.5)).mean() < 0.05  # 2 views, 1 row: little to go on, but sane


@pytest.fixture
def release_frames():
    """Forget the frames, filters and programs a test built, once it is done: the J = 6 frame at
    576 x 625 and its device copy keep about 1.1 GB in this process otherwise (measured: RSS 1237
    MB after the solve, 104 MB after lfcl.clear_caches()), which the rest of the suite carried."""
    yield
    lfcl.clear_caches()


@pytest.mark.slow  # builds the J = 6 frame (about 20 s on a cold cache)
def test_zero_disparity_exact_limit_and_beyond(release_frames):
    views = _views(height=1, width=64, n=2, disparities=(0.0,))
    out0 = lfcl.reconstruct_with_info(views, 2, disparity=(0, 0))
    assert out0.plan.dense_step == 2 and out0.plan.scales == 1
    # a static scene from only 2 one-row views: the view in between is the same picture,
    # up to the end effect of a 3-row EPI (~4 % mean; blending is exact here)
    assert np.abs(out0.views[1] - views[0]).mean() < 0.05
    # exactly the largest range the frames represent: 64 px between views (J = 6)
    limit = lfcl.reconstruct_with_info(views, 2, disparity=(-32, 32), iterations=2)
    assert limit.plan.scales == 6 and limit.plan.dense_step == 64
    assert np.all(np.isfinite(limit.views))
    with pytest.raises(DisparityRangeError, match="at most 6 scales"):
        lfcl.reconstruct(views, 2, disparity=(-32, 32.5))
    # a too-small explicit frame is refused rather than silently aliased
    with pytest.raises(DisparityRangeError, match="scales >= 3"):
        lfcl.reconstruct(views, 2, disparity=(0, 7), scales=2)


def test_two_views_and_rate_one():
    views = _views(n=2)
    out = lfcl.reconstruct(views, 8, disparity=(0, 1))
    assert out.shape[0] == 9
    np.testing.assert_array_equal(lfcl.reconstruct(views, 1, disparity=(0, 1)), views)


def _stability_problem():
    from lfcl.epi import plan_epis, sample_rows
    from lfcl.shearlets import frame_spectra

    views = _views(height=1, width=40, n=3, disparities=(0.0, 2.0))[..., :1]
    plan = plan_epis(3, 40, 2, 0, 2)
    data = np.zeros((2, plan.epi_height, plan.epi_width), np.float32)
    data[:, plan.known_rows] = sample_rows(views[:, 0, :, 0][None], plan.pre_shear_positions())
    return data, plan, frame_spectra(plan.scales, (plan.epi_height, plan.epi_width))


def _assert_bounded(worst):
    assert len(worst) == 1000
    assert np.all(np.isfinite(worst)) and max(worst) < 3.0


def test_a_thousand_dore_iterations_stay_bounded():
    """No divergence: the iterate itself (not the clipped output) stays within a small factor
    of the data range for 1000 iterations down to the lowest thresholds, no NaN."""
    data, plan, spectra = _stability_problem()
    worst = []
    solve(data, plan.mask(), spectra, SolverOptions(iterations=1000),
          callback=lambda i, f: worst.append(float(np.abs(f).max())))
    _assert_bounded(worst)


def test_a_thousand_dore_iterations_stay_bounded_on_the_device(cl_queue):
    from lfcl.engine import solve_on_device

    data, plan, spectra = _stability_problem()
    worst = []
    solve_on_device(cl_queue, data, plan.mask()[:, 0], plan.known_rows, spectra, SolverOptions(iterations=1000),
                    callback=lambda i, f: worst.append(float(np.abs(f).max())))
    _assert_bounded(worst)
