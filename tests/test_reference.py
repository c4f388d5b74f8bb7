import numpy as np
import pytest

from lfcl.reference import SolverOptions, StopRule, solve, threshold_levels


def _psnr(a, b):
    return 10 * np.log10(1.0 / np.mean((a - b) ** 2))


def _linear(data, plan):
    out = np.zeros_like(data)
    known = plan.known_rows
    for r in range(plan.dense_rows):
        t = r / plan.dense_step
        i = min(int(t), plan.n_views - 2)
        w = t - i
        out[:, plan.top + r] = (1 - w) * data[:, known[i]] + w * data[:, known[i + 1]]
    return out


def test_thresholds_follow_the_schedule():
    lin = threshold_levels(SolverOptions(iterations=5))
    np.testing.assert_allclose(lin, [2, 1.505, 1.01, 0.515, 0.02])
    exp = threshold_levels(SolverOptions(iterations=3, schedule="exponential"))
    np.testing.assert_allclose(exp, [2, 0.2, 0.02])


def test_dore_and_iht_beat_linear_interpolation(epi_problem):
    data, mask, spectra, truth, plan, sl = epi_problem
    lin = _psnr(_linear(data, plan)[sl], truth[sl])
    dore = _psnr(solve(data, mask, spectra, SolverOptions(iterations=30))[sl], truth[sl])
    iht = _psnr(solve(data, mask, spectra, SolverOptions(method="iht", iterations=100))[sl], truth[sl])
    dore10 = _psnr(solve(data, mask, spectra, SolverOptions(iterations=10))[sl], truth[sl])
    assert dore > lin + 2 and iht > lin + 0.5
    # METHOD: DORE with 10 iterations roughly matches plain IHT with 100
    assert dore10 > iht - 2.0


def test_float32_matches_float64(epi_problem):
    data, mask, spectra, truth, plan, sl = epi_problem
    f32 = solve(data, mask, spectra, SolverOptions(iterations=15), precision="float32")
    f64 = solve(data, mask, spectra, SolverOptions(iterations=15), precision="float64")
    assert f32.dtype == np.float32 and f64.dtype == np.float64
    # hard thresholding is discontinuous: a coefficient near tau can flip; the bulk agrees to 1e-4
    assert np.median(np.abs(f32 - f64)) < 1e-5
    assert np.abs(f32 - f64).max() < 1e-2


def test_known_rows_are_honoured_and_tolerance_stops_early(epi_problem):
    data, mask, spectra, truth, plan, sl = epi_problem
    count = []
    solve(data, mask, spectra, SolverOptions(iterations=200, tolerance=0.05), callback=lambda i, f: count.append(i))
    assert 100 + StopRule.patience <= len(count) < 200  # checked from the schedule's second half only
    f = solve(data, mask, spectra, SolverOptions(iterations=30))
    known = plan.known_rows
    assert np.abs(f[:, known] - data[:, known])[sl[0], :, sl[2]].max() < 0.05


def test_bad_options_are_refused():
    with pytest.raises(ValueError, match="method"):
        SolverOptions(method="fista")
    with pytest.raises(ValueError, match="iterations"):
        SolverOptions(iterations=0)


def test_stop_rule_waits_for_the_second_half_and_for_patience():
    rule = StopRule(1e-3, 20)
    tiny = np.zeros(2)
    assert not any(rule.update(i, tiny) for i in range(10))  # first half: never
    assert not rule.update(10, tiny) and not rule.update(11, tiny)
    assert rule.update(12, tiny)  # third consecutive
    rule = StopRule(1e-3, 20)
    assert not rule.update(10, tiny) and not rule.update(11, np.array([0.0, 1.0])) and not rule.update(12, tiny)
    assert not StopRule(0.0, 20).wants_change(15)


def test_zero_epis_do_not_stop_at_once(epi_problem):
    """A zero EPI never changes: the old rule stopped it after one iteration."""
    data, mask, spectra, *_ = epi_problem
    count = []
    solve(np.zeros_like(data), mask, spectra, SolverOptions(iterations=10, tolerance=0.5),
          callback=lambda i, f: count.append(i))
    assert len(count) == 5 + StopRule.patience  # iterations 5, 6, 7 are the three below tolerance
