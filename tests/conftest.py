"""Test session setup: caches inside the checkout's ignored build folder, the OpenCL test
devices the pyopencl way, shared data paths, and fixtures used by several modules.

OpenCL devices: ``PYOPENCL_TEST`` (pyopencl's syntax, e.g. ``0:0,1;nvidia``) selects the test
devices, all of them when unset.  Every test that takes ``cl_queue`` runs once per device
(pyopencl's ``pytest_generate_tests_for_pyopencl`` convention); tests that go through
``lfcl.reconstruct`` or the CLI without naming a device run on the first test device
(``PYOPENCL_CTX`` is set to it for the session), never on whatever else the machine has.
"""

import os
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
BUILD = ROOT / "build"
# before pyopencl/PoCL are imported anywhere: keep PoCL's kernel cache and lfcl's frame cache here
os.environ.setdefault("POCL_CACHE_DIR", str(BUILD / "pocl-cache"))
os.environ.setdefault("LFCL_CACHE_DIR", str(BUILD / "lfcl-cache"))
SHARED = Path(os.environ.get("LFCL_SHARED", ROOT.parent / "shared"))


def _test_devices():
    """[(index string 'p:d', cl.Device)] of the configured test devices ([] without OpenCL)."""
    try:
        import pyopencl as cl
        from pyopencl.tools import get_test_platforms_and_devices

        platforms = cl.get_platforms()
        out = []
        for platform, devices in get_test_platforms_and_devices():
            pi = [p.int_ptr for p in platforms].index(platform.int_ptr)
            all_devices = [d.int_ptr for d in platform.get_devices()]
            out += [(f"{pi}:{all_devices.index(d.int_ptr)}", d) for d in devices]
        return out
    except Exception:
        return []


def _working(devices):
    """Without ``PYOPENCL_TEST``, the devices that run lfcl's test kernel (a PoCL whose LLVM
    predates the CPU is passed over, as lfcl's default selection does); with it, all named."""
    if os.environ.get("PYOPENCL_TEST"):
        return devices, []
    from lfcl.device import device_problem

    problems = [(index, device_problem(device)) for index, device in devices]
    return ([d for d, (_, problem) in zip(devices, problems) if problem is None],
            [f"{index}: {problem}" for index, problem in problems if problem is not None])


TEST_DEVICES, PASSED_OVER = _working(_test_devices())
if TEST_DEVICES:
    os.environ["PYOPENCL_CTX"] = TEST_DEVICES[0][0]


def pytest_report_header(config):
    lines = [f"OpenCL test devices: {', '.join(f'{i} {d.name.strip()}' for i, d in TEST_DEVICES) or 'none'}"]
    return lines + [f"passed over (set PYOPENCL_TEST to test it anyway): {p}" for p in PASSED_OVER]


def pytest_generate_tests(metafunc):
    if "cl_queue" in metafunc.fixturenames:
        ids = [f"{index}:{device.name.strip()[:24]}" for index, device in TEST_DEVICES] or ["no-device"]
        metafunc.parametrize("cl_queue", [d for _, d in TEST_DEVICES] or [None], ids=ids, indirect=True,
                             scope="session")


@pytest.fixture(scope="session")
def cl_queue(request):
    """A queue on one test device (one per device, programs built once per session); skip without one."""
    if request.param is None:
        pytest.skip("no OpenCL device")
    from lfcl.device import get_queue

    return get_queue(request.param)


def shared_path(*parts) -> Path:
    path = SHARED.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"shared data not available: {path}")
    return path


@pytest.fixture(scope="session")
def shared():
    """shared("data", "scene") -> the path under ../shared, or a clean skip without it."""
    return shared_path


@pytest.fixture(scope="session")
def epi_problem():
    from lfcl.epi import plan_epis, sample_rows
    from lfcl.shearlets import frame_spectra
    from lfcl.synthetic import make_scene

    """Pre-sheared EPIs of a 3-layer synthetic scene (disparities 0..3 px between inputs, D = 4)."""
    scene = make_scene(height=6, width=96, disparities=(0.0, 1.5, 3.0), channels=1, seed=2)
    rate = 4
    truth_views = scene.views(np.arange(0, 4 + 1e-9, 1 / rate))  # dense row, 17 views
    plan = plan_epis(5, 96, rate, 0.0, 3.0)
    assert plan.dense_step == 4
    rows = truth_views[:, :, :, 0].transpose(1, 0, 2)  # (H, views, W): one EPI per image row
    dense = sample_rows(rows, np.repeat(plan.pre_shear_positions()[:1], len(truth_views), 0))
    truth = np.zeros((rows.shape[0], plan.epi_height, plan.epi_width), np.float32)
    truth[:, plan.top : plan.top + plan.dense_rows] = dense
    mask = plan.mask()
    data = truth * mask
    spectra = frame_spectra(plan.scales, (plan.epi_height, plan.epi_width))
    centre = plan.epi_width // 2
    sl = (slice(None), slice(plan.top, plan.top + plan.dense_rows), slice(centre - 40, centre + 40))
    return data, mask, spectra, truth, plan, sl
