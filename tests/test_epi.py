import numpy as np
import pytest

from lfcl.epi import DisparityRangeError, plan_epis, sample_rows, smooth_size
from lfcl.synthetic import make_scene


def _is_smooth(n):
    for p in (2, 3, 5):
        while n % p == 0:
            n //= p
    return n == 1


def test_smooth_size_is_the_smallest_2_3_5_number():
    for n in range(1, 1500):
        s = smooth_size(n)
        assert s >= n and _is_smooth(s)
        assert not any(_is_smooth(m) for m in range(n, s))
    assert smooth_size(1025, "pow2") == 2048
    assert smooth_size(90) == 90 and smooth_size(91) == 96


@pytest.mark.parametrize(
    "rate,dmin,dmax,step,scales",
    [(2, -3.1, 1.06, 6, 3), (2, 0.0, 0.0, 2, 1), (4, -1.0, 1.0, 4, 2), (2, -7.2, 7.0, 16, 4), (3, 0.0, 5.0, 6, 3),
     (8, -2, 2, 8, 3)],
)
def test_plan_chooses_the_smallest_dense_step_and_frame(rate, dmin, dmax, step, scales):
    plan = plan_epis(5, 100, rate, dmin, dmax)
    assert plan.dense_step == step and plan.scales == scales
    assert plan.dense_step % rate == 0
    assert plan.disparity_per_dense_row <= 1.0
    k = plan.kernel_size
    # padding: the dense block plus a kernel's support, rounded up to an FFT-friendly size
    assert plan.epi_height == smooth_size(plan.dense_rows + k - 1)
    assert plan.top + plan.dense_rows <= plan.epi_height
    span = abs(dmin) * 4
    assert plan.epi_width == smooth_size(100 + int(np.ceil(span)) + k - 1)
    # the sheared views stay inside the canvas with at least kSize - 1 columns of slack in all
    pos = plan.pre_shear_positions()
    inside = (pos >= 0) & (pos <= 99)
    cols = np.nonzero(inside.any(axis=0))[0]
    assert cols.min() >= (k - 1) // 2 - 1 and cols.max() <= plan.epi_width - (k - 1) // 2
    assert plan.epi_width - (cols.max() - cols.min() + 1) >= k - 1
    np.testing.assert_array_equal(plan.output_rows, np.arange(plan.output_views) * (step // rate))


def test_pow2_padding_and_cyclest_height():
    plan = plan_epis(5, 100, 2, -3.1, 1.06, fft_size="pow2", min_height=256)
    assert plan.epi_height == 256 and plan.epi_width == 256


def test_disparity_range_the_frames_cannot_represent_is_refused():
    with pytest.raises(DisparityRangeError, match="at most 6 scales"):
        plan_epis(5, 100, 2, -40, 40)
    with pytest.raises(DisparityRangeError, match="scales >= 3"):
        plan_epis(5, 100, 2, 0, 7, scales=2)
    with pytest.raises(DisparityRangeError, match="reversed"):
        plan_epis(5, 100, 2, 3, 1)
    with pytest.raises(ValueError, match="at least 2 views"):
        plan_epis(1, 100, 2, 0, 1)


def _row_views(disparity, n=5, width=120):
    scene = make_scene(height=4, width=width, disparities=(disparity,), channels=1, seed=3, max_frequency=0.1)
    return scene.views(np.arange(n))[:, 2, :, 0]  # (n, W): one image row of each view


@pytest.mark.parametrize("d", [2.3, -1.7, 0.4])
def test_pre_shear_aligns_a_constant_disparity_with_sub_pixel_accuracy(d):
    rows = _row_views(d)
    plan = plan_epis(5, rows.shape[1], 2, d, d)
    sheared = sample_rows(rows, plan.pre_shear_positions())
    core = slice(plan.epi_width // 2 - 30, plan.epi_width // 2 + 30)
    # every captured view shows the same content at the same canvas column: vertical EPI lines
    assert np.abs(sheared[:, core] - sheared[0, core]).max() < 0.01
    # the wrong sign does not align them
    wrong = plan_epis(5, rows.shape[1], 2, -d, -d)
    bad = sample_rows(rows, wrong.pre_shear_positions())
    assert np.abs(bad[:, core] - bad[0, core]).max() > 0.05


def test_post_shear_undoes_pre_shear_on_captured_rows():
    rows = _row_views(1.3)
    plan = plan_epis(5, rows.shape[1], 2, 1.3, 1.3)
    sheared = sample_rows(rows, plan.pre_shear_positions())
    back = sample_rows(sheared[np.arange(5).repeat(2)[: plan.output_views]], plan.post_shear_positions())
    np.testing.assert_allclose(back[::2][:, 5:-5], rows[:, 5:-5], atol=0.01)


def test_rounded_shear_zig_zags_and_cubic_does_not():
    rows = _row_views(0.5)
    cubic = plan_epis(5, rows.shape[1], 1, 0.5, 0.5, shear="cubic")
    near = plan_epis(5, rows.shape[1], 1, 0.5, 0.5, shear="nearest")
    c = sample_rows(rows, cubic.pre_shear_positions(), "cubic")
    r = sample_rows(rows, near.pre_shear_positions(), "nearest")
    core = slice(40, 80)
    assert np.abs(c[:, core] - c[0, core]).max() < 0.5 * np.abs(r[:, core] - r[0, core]).max()


def test_sample_rows_replicates_edges():
    rows = np.array([[1.0, 2.0, 3.0, 4.0, 5.0]])
    out = sample_rows(rows, np.array([[-5.0, 0.0, 2.5, 9.0]]))
    np.testing.assert_allclose(out, [[1.0, 1.0, 3.5, 5.0]])  # cubic is exact on linear data
