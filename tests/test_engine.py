"""The OpenCL engine against the NumPy reference, on the test device (PoCL in CI).

Bounds.  float64: the two differ only by FFT round-off (~1e-15); we allow 1e-8 on the
[0, 1] scale.  float32: round-off (~1e-6) can flip a coefficient that sits at its
threshold, which changes the result locally by up to that coefficient's synthesis (seen
up to ~1e-2); the bulk agrees to 1e-4.  We require max |diff| < 0.03, the 99.9th percentile
< 2e-3, and synthesised-view PSNR within 0.02 dB.
"""

import warnings

import numpy as np
import pytest

import lfcl
from lfcl.engine import solve_on_device
from lfcl.io import read_folder
from lfcl.metrics import psnr
from lfcl.reference import SolverOptions, solve
from lfcl.synthetic import make_scene

pytest.importorskip("pyopencl")


def _precisions(queue):
    from lfcl.device import has_fp64

    return ["float32", "float64"] if has_fp64(queue.device) else ["float32"]


def _assert_matches_reference(ref, dev, precision):
    """The module docstring's bounds: float64 round-off; float32 a flipped coefficient at most."""
    diff = np.abs(ref.astype(np.float64) - dev)
    if precision == "float64":
        assert diff.max() < 1e-8
    else:
        assert diff.max() < 0.03 and np.percentile(diff, 99.9) < 2e-3


@pytest.mark.parametrize("options", [SolverOptions(iterations=20), SolverOptions(method="iht", iterations=15)],
                         ids=["dore", "iht"])
@pytest.mark.parametrize("count", [1, 3, 6])
def test_engine_reproduces_the_reference_solver(cl_queue, epi_problem, options, count):
    data, mask, spectra, truth, plan, sl = epi_problem
    data = data[:count]
    for precision in _precisions(cl_queue):
        ref = solve(data, mask, spectra, options, precision=precision)
        dev = solve_on_device(cl_queue, data, mask[:, 0], plan.known_rows, spectra, options, precision=precision)
        _assert_matches_reference(ref, dev, precision)


def _scene(rate=4):
    scene = make_scene(height=12, width=80, disparities=(0.0, 1.5, 3.0), seed=11)
    truth = scene.views(np.arange(3 * rate + 1) / rate)
    return truth[::rate], truth


def _view_psnr(views, truth, rate):
    return np.mean([psnr(views[k], truth[k], 1.0) for k in range(len(truth)) if k % rate])


def test_opencl_backend_matches_numpy_on_a_synthetic_scene(cl_queue):
    inputs, truth = _scene()
    for precision in _precisions(cl_queue):
        a = lfcl.reconstruct(inputs, 4, disparity=(0, 3), backend="numpy", precision=precision)
        b = lfcl.reconstruct(inputs, 4, disparity=(0, 3), backend="opencl", device=cl_queue, precision=precision)
        assert abs(_view_psnr(a, truth, 4) - _view_psnr(b, truth, 4)) < 0.02
        assert np.abs(a - b).max() < (1e-6 if precision == "float64" else 0.03)


def test_opencl_backend_matches_numpy_on_a_real_band(cl_queue, shared):
    full = read_folder(shared("data", "hci_backgammon_row4")).views[:, 300:304]
    inputs = full[::2]
    kw = dict(disparity=(-3.1, 1.06), iterations=15)
    a = lfcl.reconstruct(inputs, 2, backend="numpy", **kw)
    b = lfcl.reconstruct_with_info(inputs, 2, backend="opencl", device=cl_queue, **kw)
    assert b.backend == "opencl" and cl_queue.device.name.strip() in b.device
    pa = np.mean([psnr(a[k], full[k]) for k in (1, 3, 5, 7)])
    pb = np.mean([psnr(b.views[k], full[k]) for k in (1, 3, 5, 7)])
    assert abs(pa - pb) < 0.02
    assert np.abs(a.astype(int) - b.views.astype(int)).max() <= 2  # 8-bit levels


def test_device_selection_the_pyopencl_way(cl_queue, monkeypatch):
    import pyopencl as cl

    from lfcl.device import NoOpenCLError, get_queue, list_devices

    dev = cl_queue.device
    assert get_queue(cl_queue) is cl_queue
    assert get_queue(cl_queue.context).context == cl_queue.context
    assert get_queue(dev).device == dev
    assert get_queue("0:0").device.name == cl.get_platforms()[0].get_devices()[0].name
    assert get_queue(dev.name[:6].lower()).device.name == dev.name
    monkeypatch.setenv("PYOPENCL_CTX", "0:0")
    assert get_queue(None).device.name == cl.get_platforms()[0].get_devices()[0].name
    with pytest.raises(NoOpenCLError, match="no platform or device name contains it"):
        get_queue("no-such-device-xyz")
    with pytest.raises(NoOpenCLError, match="no such platform:device"):
        get_queue("9:9")
    with pytest.raises(TypeError):
        get_queue(3.5)
    text = list_devices()
    assert "compute units" in text and "fp64" in text and "GiB" in text


def test_float64_on_a_device_without_it_is_refused(cl_queue, monkeypatch):
    import lfcl.engine as engine

    monkeypatch.setattr(engine, "has_fp64", lambda device: False)
    inputs, _ = _scene()
    with pytest.raises(ValueError, match="no float64 support"):
        lfcl.reconstruct(inputs, 4, disparity=(0, 3), backend="opencl", device=cl_queue, precision="float64")


def test_no_opencl_platform_gives_install_advice(monkeypatch, capsys):
    import pyopencl as cl

    import lfcl.device as device
    from lfcl.cli import main

    def no_platforms():
        raise cl.Error("clGetPlatformIDs failed: PLATFORM_NOT_FOUND_KHR")

    monkeypatch.setattr(cl, "get_platforms", no_platforms)
    monkeypatch.setattr(device, "_DEVICE_QUEUES", {})
    with pytest.raises(device.NoOpenCLError, match="pyopencl\\[pocl\\]"):
        device.get_queue(None)
    assert main(["devices"]) == 2
    err = capsys.readouterr().err
    assert "no OpenCL platform found" in err and "OCL_ICD_VENDORS" in err and "Traceback" not in err
    # the API falls back to NumPy when no device exists and none was asked for
    inputs, _ = _scene()
    info = lfcl.reconstruct_with_info(inputs, 4, disparity=(0, 3), iterations=2)
    assert info.backend == "numpy"


def test_engine_stop_rule_matches_the_reference(cl_queue, epi_problem):
    from lfcl.device import has_fp64
    from lfcl.reference import StopRule

    if not has_fp64(cl_queue.device):
        pytest.skip("the iteration counts are compared in float64")
    data, mask, spectra, truth, plan, sl = epi_problem
    options = SolverOptions(iterations=10, tolerance=0.5)
    zero = np.zeros_like(data[:2])
    count = []
    solve_on_device(cl_queue, zero, mask[:, 0], plan.known_rows, spectra, options,
                    callback=lambda i, f: count.append(i))
    assert len(count) == 5 + StopRule.patience  # not at once (a zero EPI never changes), not before half
    ref, dev = [], []
    opts = SolverOptions(iterations=200, tolerance=0.05)
    solve(data[:2], mask, spectra, opts, precision="float64", callback=lambda i, f: ref.append(i))
    solve_on_device(cl_queue, data[:2], mask[:, 0], plan.known_rows, spectra, opts, precision="float64",
                    callback=lambda i, f: dev.append(i))
    assert len(dev) == len(ref) < 200


def test_guided_engine_reproduces_the_guided_reference(cl_queue, epi_problem):
    """Per-pixel data weights (a guide) on the device: the same iteration as the reference."""
    data, mask, spectra, truth, plan, sl = epi_problem
    rng = np.random.default_rng(3)
    values = np.clip(truth + rng.normal(0, 0.05, truth.shape), 0, 1)[:3]
    weights = rng.uniform(0, 1, truth.shape)[:3]
    options = SolverOptions(iterations=12, lambda_max=0.5)
    for precision in _precisions(cl_queue):
        ref = solve(data[:3], mask, spectra, options, precision=precision, guide=(values, weights))
        dev = solve_on_device(cl_queue, data[:3], mask[:, 0], plan.known_rows, spectra, options, precision=precision,
                              guide=(values, weights))
        _assert_matches_reference(ref, dev, precision)


def test_a_device_that_aborts_the_process_becomes_a_one_line_error(cl_queue, monkeypatch, tmp_path):
    """PoCL without a system linker aborts at the first launch: the check runs in a subprocess."""
    import lfcl.device as device

    monkeypatch.setenv("LFCL_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv("LFCL_SKIP_DEVICE_CHECK", raising=False)
    monkeypatch.setattr(device, "_CHECKED", set())
    monkeypatch.setattr(device, "_PROBLEMS", {})
    monkeypatch.setattr(device, "_SELFTEST", "import os; os.abort()")
    with pytest.raises(device.NoOpenCLError, match="failed a test kernel.*or use --backend numpy"):
        device.check_device(cl_queue)
    assert not (tmp_path / "devices-ok.json").exists()
    monkeypatch.setattr(device, "_SELFTEST", "import sys; sys.exit(0)")
    with pytest.raises(device.NoOpenCLError):  # a failure is remembered for the process
        device.check_device(cl_queue)
    monkeypatch.setattr(device, "_PROBLEMS", {})
    device.check_device(cl_queue)  # a device that passes is remembered on disk
    assert (tmp_path / "devices-ok.json").is_file()
    monkeypatch.setattr(device, "_CHECKED", set())
    monkeypatch.setattr(device, "_SELFTEST", "import os; os.abort()")
    device.check_device(cl_queue)  # ... and not tested again


class _FakeDevice:
    def __init__(self, name, kind, platform="Portable Computing Language", version="OpenCL 3.0 PoCL 3.0-rc2  Linux, "
                 "Release, RELOC, LLVM 14.0.6, SLEEF, DISTRO"):
        from types import SimpleNamespace

        import pyopencl as cl

        self.name, self.type = name, getattr(cl.device_type, kind)
        self.platform = SimpleNamespace(name=platform, version=version)


def test_the_default_device_passes_over_one_that_cannot_run_a_test_kernel(monkeypatch):
    """A PoCL whose LLVM predates the CPU fails every build: lfcl's default takes the next device."""
    import lfcl.device as device

    broken, gpu_broken, working = _FakeDevice("old pocl", "CPU"), _FakeDevice("gpu", "GPU"), _FakeDevice("new", "CPU")
    found = [(0, 0, None, broken), (1, 0, None, working), (2, 0, None, gpu_broken)]
    monkeypatch.setattr(device, "_all_devices", lambda: found)
    monkeypatch.setattr(device, "device_problem", lambda d: None if d is working else f"{d.name} failed")
    with pytest.warns(RuntimeWarning, match="gpu failed; using 'new' instead"):  # a GPU passed over is named
        assert device._select(None) is working
    found.pop()  # without the GPU, a CPU passed over is passed over quietly
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert device._select(None) is working
    found.append((2, 0, None, gpu_broken))
    assert device._select("0:0") is broken  # a device the user names is theirs: its check raises later
    monkeypatch.setattr(device, "device_problem", lambda d: f"{d.name} failed")
    with pytest.raises(device.NoOpenCLError, match="none of the 3 OpenCL devices runs a test kernel; the first: gpu"):
        device._select(None)


def test_without_a_working_device_numpy_is_used_and_a_warning_says_why(monkeypatch):
    import lfcl.device as device
    import lfcl.solvers as solvers

    def broken(device=None):
        raise device_module.DeviceCheckError("device 'x' failed a test kernel; install a newer PoCL")

    device_module = device
    monkeypatch.setattr(device, "get_queue", broken)
    with pytest.warns(RuntimeWarning, match="install a newer PoCL; using the NumPy backend"):
        assert solvers._opencl_available(None) is False
    with pytest.raises(device.DeviceCheckError):  # a device the user named: its error, no fallback
        solvers._opencl_available("cpu")


def test_a_pocl_older_than_the_cpu_is_named_with_the_fix():
    import lfcl.device as device

    hint = device._failure_hint(_FakeDevice("pthread-AMD EPYC", "CPU"), "error: unknown target CPU 'generic'")
    assert "PoCL 3.0-rc2, LLVM 14.0.6" in hint and "apt-get install pocl-opencl-icd" in hint
    assert "linker" in device._failure_hint(_FakeDevice("pthread", "CPU"), "Aborted")


def test_ocl_icd_vendors_is_named_when_no_platform_is_found(monkeypatch):
    import pyopencl as cl

    import lfcl.device as device

    def no_platforms():
        raise cl.Error("clGetPlatformIDs failed: PLATFORM_NOT_FOUND_KHR")

    monkeypatch.setattr(cl, "get_platforms", no_platforms)
    monkeypatch.setenv("OCL_ICD_VENDORS", "/nowhere")
    with pytest.raises(device.NoOpenCLError, match="OCL_ICD_VENDORS is set .*/nowhere.* hides the PoCL"):
        device.list_devices()


def _tight_problem(count=4):
    """lfcl's tight frame on an 80 x 162 EPI (range 0..3 px at rate 8): its channels vanish
    outside their wedges, so most of them have along-x transforms to prune."""
    from lfcl.api import plan_spectra
    from lfcl.epi import plan_epis

    plan = plan_epis(3, 100, 8, 0.0, 3.0)
    spectra = plan_spectra(plan, "tight")
    mask = plan.mask()
    rng = np.random.default_rng(5)
    data = rng.random((count, plan.epi_height, plan.epi_width)) * mask
    return data, mask, spectra, plan


def test_engine_reproduces_the_reference_with_the_tight_frame(cl_queue):
    """The pair transform needs real even filters: before the tight frame's Nyquist column was
    made symmetric, EPI 2p leaked into EPI 2p + 1 (0.17 on a [0, 1] scale)."""
    data, mask, spectra, plan = _tight_problem(3)
    options = SolverOptions(iterations=10)
    for precision in _precisions(cl_queue):
        ref = solve(data, mask, spectra, options, precision=precision)
        dev = solve_on_device(cl_queue, data, mask[:, 0], plan.known_rows, spectra, options, precision=precision)
        _assert_matches_reference(ref, dev, precision)


def test_pruned_transforms_reproduce_the_unpruned_path(cl_queue):
    """Skipping the along-x transforms of the columns a channel's filter zeroes changes
    nothing but the work: the skipped columns contribute exact zeros (bounds: round-off)."""
    from lfcl.engine import device_filters

    data, mask, spectra, plan = _tight_problem()
    filters = device_filters(cl_queue.context, spectra, np.float32)
    pruned = [s for s in filters.dec_support + filters.rec_support if s is not None]
    assert len(pruned) >= spectra.channels and filters.kept_fraction < 0.6  # the test prunes
    options = SolverOptions(iterations=6)
    for precision in _precisions(cl_queue):
        a = solve_on_device(cl_queue, data, mask[:, 0], plan.known_rows, spectra, options, precision=precision)
        b = solve_on_device(cl_queue, data, mask[:, 0], plan.known_rows, spectra, options, precision=precision,
                            pruned=False)
        assert np.abs(a - b).max() <= (1e-12 if precision == "float64" else 1e-6)


@pytest.mark.parametrize("spatial", ["HW", "WH"], ids=["h-w-planes", "w-h-planes"])
def test_both_device_layouts_reproduce_the_reference(cl_queue, epi_problem, spatial):
    """EPIs on the device as (H, W) planes (transposes inside the 2-D transforms: the GPU
    layout) or (W, H) (transpose-free LINES passes: the CPU default): guided, with the
    iterates the callback sees, and pruned on the tight frame."""
    data, mask, spectra, truth, plan, sl = epi_problem
    rng = np.random.default_rng(5)
    values = np.clip(truth + rng.normal(0, 0.05, truth.shape), 0, 1)[:3]
    weights = rng.uniform(0, 1, truth.shape)[:3]
    options = SolverOptions(iterations=6)
    for precision in _precisions(cl_queue):
        seen_ref: list = []
        seen_dev: list = []
        ref = solve(data[:3], mask, spectra, options, precision=precision, guide=(values, weights),
                    callback=lambda i, f, seen=seen_ref: seen.append(np.array(f)))
        dev = solve_on_device(cl_queue, data[:3], mask[:, 0], plan.known_rows, spectra, options, precision=precision,
                              guide=(values, weights), spatial=spatial,
                              callback=lambda i, f, seen=seen_dev: seen.append(f[:3]))
        _assert_matches_reference(ref, dev, precision)
        assert len(seen_dev) == len(seen_ref)
        _assert_matches_reference(seen_ref[2], seen_dev[2], precision)
    tdata, tmask, tspectra, tplan = _tight_problem(3)
    a = solve_on_device(cl_queue, tdata, tmask[:, 0], tplan.known_rows, tspectra, options, spatial=spatial)
    b = solve(tdata, tmask, tspectra, options)
    _assert_matches_reference(b, a, "float32")


def test_column_ranges_round_out_to_whole_blocks():
    from lfcl.fft import ColumnSupport, column_ranges

    mask = np.zeros(100, bool)
    mask[[3, 20, 21, 70]] = True
    ranges = column_ranges(mask, align=16)
    assert ranges == ((0, 32), (64, 16))
    support = ColumnSupport(ranges, 100)
    assert support.columns == 48 and support.skipped == ((32, 32), (80, 20))
    mask[:] = False
    mask[[0, 99]] = True  # a wedge through omega_t = 0 wraps around: two ranges, the last clipped
    assert column_ranges(mask, align=16) == ((0, 16), (96, 4))
    assert ColumnSupport(((0, 100),), 100).skipped == ()
