"""The solver protocol and its backends: the NumPy reference and the OpenCL engine.

A solver inpaints a batch of EPIs of one plan: ``solve(data, spectra, guide) -> solved``
(``guide=(values, weights)`` or None, see :mod:`lfcl.guide`), and says what it ran on
(``name``, ``device_name``, ``details()``) and how much host memory a batch costs
(``arrays_per_epi`` float32 planes per EPI, for sizing blocks of rows).
"""

from __future__ import annotations

import warnings
from typing import Any, Protocol

import numpy as np

from .device import DeviceCheckError
from .epi import EPIPlan
from .reference import SolverOptions
from .shearlets import FrameSpectra

__all__ = ["Solver", "NumpySolver", "make_solver", "BACKENDS"]

BACKENDS = ("opencl", "numpy")


class Solver(Protocol):
    name: str
    device_name: str
    arrays_per_epi: int

    def solve(self, data: np.ndarray, spectra: FrameSpectra, guide=None) -> np.ndarray: ...

    def details(self) -> dict: ...


class NumpySolver:
    """The NumPy reference solver (:func:`lfcl.reference.solve`) on each block of EPIs."""

    name = "numpy"
    device_name = "host CPU (NumPy)"
    arrays_per_epi = 12

    def __init__(self, plan: EPIPlan, options: SolverOptions, precision: str):
        self.mask = plan.mask()
        self.options = options
        self.precision = precision

    def solve(self, data: np.ndarray, spectra: FrameSpectra, guide=None) -> np.ndarray:
        from .reference import solve

        return solve(data, self.mask, spectra, self.options, precision=self.precision, guide=guide)

    def details(self) -> dict:
        return {}


def make_solver(backend: str | None, device: Any, plan: EPIPlan, options: SolverOptions, precision: str) -> Solver:
    """``backend`` "opencl", "numpy" or None (OpenCL when a device exists, else NumPy)."""
    if backend is None:
        backend = "opencl" if _opencl_available(device) else "numpy"
    if backend == "numpy":
        if device is not None:
            raise ValueError("device= applies to the opencl backend; drop it or use backend='opencl'")
        return NumpySolver(plan, options, precision)
    if backend == "opencl":
        try:
            from .engine import OpenCLSolver
        except ImportError as exc:  # pragma: no cover - depends on the install
            raise ValueError(f"the opencl backend is not available: {exc}") from exc
        return OpenCLSolver(plan, options, precision, device)
    raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")


def _opencl_available(device) -> bool:
    """Whether the default (or given) device can be used; without one, NumPy is used, and where
    OpenCL devices exist but none runs a test kernel a warning says why and how to fix it."""
    try:
        from . import engine  # noqa: F401
        from .device import get_queue

        get_queue(device)
        return True
    except Exception as exc:
        if device is not None:
            raise
        if isinstance(exc, DeviceCheckError):
            warnings.warn(f"{exc}; using the NumPy backend, which is much slower", RuntimeWarning, stacklevel=3)
        return False
