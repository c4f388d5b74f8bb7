"""Test session setup: caches inside the checkout's ignored build folder, shared data paths."""

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BUILD = ROOT / "build"
# before pyopencl/PoCL are imported anywhere: keep PoCL's kernel cache and lfcl's frame cache here
os.environ.setdefault("POCL_CACHE_DIR", str(BUILD / "pocl-cache"))
os.environ.setdefault("LFCL_CACHE_DIR", str(BUILD / "lfcl-cache"))
SHARED = Path(os.environ.get("LFCL_SHARED", ROOT.parent / "shared"))


def shared_path(*parts) -> Path:
    path = SHARED.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"shared data not available: {path}")
    return path


@pytest.fixture(scope="session")
def shared():
    return shared_path


@pytest.fixture(scope="session")
def cl_queue():
    """A queue on the test OpenCL device (PYOPENCL_TEST / PYOPENCL_CTX / default); skip without one."""
    try:
        from lfcl.device import get_queue
        spec = os.environ.get("PYOPENCL_TEST") or None
        return get_queue(spec)
    except Exception as exc:  # no platform in this environment
        pytest.skip(f"no OpenCL device: {exc}")
