"""OpenCL device selection, the pyopencl way.

``get_queue(device)`` accepts None (honour ``PYOPENCL_CTX``, else the first GPU, else a CPU
device, passing over any that cannot run a test kernel), a string (an index pair ``"0:1"``
like ``PYOPENCL_CTX``, a device type ``"cpu"``, ``"gpu"`` or ``"accelerator"`` (``"gpu:1"``:
the second GPU), or a case-insensitive substring of the platform or device name), a
``cl.Device``, a ``cl.Context`` or a ``cl.CommandQueue``.
It never prompts.

Queues: lfcl makes one context and queue per device it is asked for by name, index or type
and keeps it (a bounded set: one per device; :func:`lfcl.clear_caches` drops them), so the
programs and plans built for it stay valid between calls.  For a context the caller passes,
lfcl makes a queue and keeps no reference to it or to the context (programs and plans are
cached per context with weak keys, :mod:`lfcl.cache`), so dropping the context frees it.
"""

from __future__ import annotations

import os
import re
import warnings
from typing import Any

from .cache import register_clear

__all__ = ["get_queue", "list_devices", "NoOpenCLError", "device_label", "has_fp64", "check_device", "device_problem",
           "DeviceCheckError"]

_INSTALL_HINT = (
    "no OpenCL platform found. Install one: 'pip install \"pyopencl[pocl]\"' brings PoCL, a CPU "
    "device (Linux x86_64 only; it pairs only with the pyopencl wheel). For a GPU install its vendor driver; if a "
    "driver is installed but not found, check OCL_ICD_VENDORS / /etc/OpenCL/vendors (PLATFORM_NOT_FOUND_KHR "
    "means the ICD loader found no platform). Or use --backend numpy."
)


def _install_hint() -> str:
    vendors = os.environ.get("OCL_ICD_VENDORS")
    if vendors:
        return (_INSTALL_HINT + f" OCL_ICD_VENDORS is set ({vendors}): it replaces /etc/OpenCL/vendors and hides "
                "the PoCL that comes with pyopencl's wheel; unset it to use PoCL.")
    return _INSTALL_HINT


class NoOpenCLError(RuntimeError):
    """No usable OpenCL platform or device."""


class DeviceCheckError(NoOpenCLError):
    """OpenCL devices exist but cannot run a test kernel (a setup the user can fix)."""


DEVICE_TYPES = ("cpu", "gpu", "accelerator")

_DEVICE_QUEUES: dict = {}  # device int_ptr -> queue on a context of lfcl's own
register_clear(_DEVICE_QUEUES.clear)


def _cl():
    import pyopencl as cl

    return cl


def _platforms():
    cl = _cl()
    try:
        platforms = cl.get_platforms()
    except cl.Error as exc:  # PLATFORM_NOT_FOUND_KHR
        raise NoOpenCLError(_install_hint()) from exc
    if not platforms:
        raise NoOpenCLError(_install_hint())
    return platforms


def _all_devices():
    out = []
    for pi, p in enumerate(_platforms()):
        try:
            devices = p.get_devices()
        except _cl().Error:
            devices = []
        for di, d in enumerate(devices):
            out.append((pi, di, p, d))
    return out


def _select(spec: str | None):
    cl = _cl()
    devices = _all_devices()
    if not devices:
        raise NoOpenCLError(_install_hint())
    if spec is None:
        # GPUs first, then the rest in platform order; a device that cannot run a test kernel
        # (a PoCL whose LLVM does not know this CPU, a driver without its linker) is passed over
        gpus = [d for *_, d in devices if d.type & cl.device_type.GPU]
        ordered = gpus + [d for *_, d in devices if not d.type & cl.device_type.GPU]
        problems: list[str] = []
        for dev in ordered:
            problem = device_problem(dev)
            if problem is None:
                if any(d.type & cl.device_type.GPU for d in ordered[: len(problems)]):
                    # a GPU the user likely wanted is not used: say so (a CPU is passed over quietly)
                    warnings.warn(f"{problems[0]}; using {dev.name.strip()!r} instead", RuntimeWarning, stacklevel=3)
                return dev
            problems.append(problem)
        raise DeviceCheckError(problems[0] if len(problems) == 1 else f"none of the {len(problems)} OpenCL "
                               f"devices runs a test kernel; the first: {problems[0]}")
    text = spec.strip()
    parts = text.split(":")
    kind = parts[0].lower()
    if kind in DEVICE_TYPES and (len(parts) == 1 or (len(parts) == 2 and parts[1].isdigit())):
        flag = getattr(cl.device_type, kind.upper())
        typed = [d for *_, d in devices if d.type & flag]
        index = int(parts[1]) if len(parts) == 2 else 0
        if index < len(typed):
            return typed[index]
        have = ", ".join(sorted({t for *_, d in devices for t in DEVICE_TYPES
                                 if d.type & getattr(cl.device_type, t.upper())}))
        raise NoOpenCLError(f"device {text!r}: {len(typed)} OpenCL device(s) of type {kind} (found: {have}); "
                            "see 'lfcl devices'")
    if all(p.isdigit() for p in parts) and 1 <= len(parts) <= 2:
        pi = int(parts[0])
        di = int(parts[1]) if len(parts) == 2 else 0
        for p_i, d_i, _, d in devices:
            if p_i == pi and d_i == di:
                return d
        raise NoOpenCLError(f"device {text!r}: no such platform:device index; see 'lfcl devices'")
    needle = text.lower()
    for _, _, p, d in devices:
        if needle in d.name.lower() or needle in p.name.lower():
            return d
    raise NoOpenCLError(f"device {text!r}: no platform or device name contains it; see 'lfcl devices'")


def get_queue(device: Any = None):
    """Return a ``cl.CommandQueue`` for the requested device (see module docstring)."""
    cl = _cl()
    if isinstance(device, cl.CommandQueue):
        return device
    if isinstance(device, cl.Context):
        return cl.CommandQueue(device)  # the caller owns the context: lfcl keeps nothing of it
    if isinstance(device, cl.Device):
        dev = device
    elif device is None or isinstance(device, str):
        spec = device if device is not None else os.environ.get("PYOPENCL_CTX") or None
        dev = _select(spec)
    else:
        raise TypeError("device must be None, a str, cl.Device, cl.Context or cl.CommandQueue, "
                        f"got {type(device).__name__}")
    if dev.int_ptr not in _DEVICE_QUEUES:
        _DEVICE_QUEUES[dev.int_ptr] = cl.CommandQueue(cl.Context([dev]))
    return _DEVICE_QUEUES[dev.int_ptr]


_SELFTEST = """
import sys
import numpy as np
import pyopencl as cl
from lfcl.device import get_queue
q = get_queue(sys.argv[1] if len(sys.argv) > 1 else None)
prg = cl.Program(q.context, "__kernel void twice(__global float *x) { int i = get_global_id(0); x[i] = 2 * x[i]; }")
prg = prg.build()
a = np.arange(64, dtype=np.float32)
buf = cl.Buffer(q.context, cl.mem_flags.READ_WRITE | cl.mem_flags.COPY_HOST_PTR, hostbuf=a)
cl.Kernel(prg, "twice")(q, (64,), None, buf)
out = np.empty_like(a)
cl.enqueue_copy(q, out, buf)
sys.exit(0 if np.array_equal(out, 2 * a) else 3)
"""
_CHECKED: set = set()


_PROBLEMS: dict = {}  # device key -> why it failed the test kernel (this process only)


def _device_key(dev) -> str:
    from . import __version__

    return f"{device_label(dev)} / lfcl {__version__}"


def _failure_hint(dev, err: str) -> str:
    pocl = "pocl" in dev.platform.name.lower() or "portable" in dev.platform.name.lower()
    if pocl and "unknown target CPU" in err:
        found = re.findall(r"PoCL [^ ]+|LLVM [^ ,]+", dev.platform.version)
        return (f"this PoCL ({', '.join(found) or dev.platform.version.strip()}) is older than the CPU: its LLVM "
                "does not know it; "
                "install a newer PoCL beside it (e.g. 'apt-get install pocl-opencl-icd' on Debian/Ubuntu), "
                "which lfcl then picks by default")
    if pocl:
        return "PoCL compiles kernels with the system's linker: install gcc and binutils (e.g. 'apt-get install gcc')"
    return "check the device's OpenCL driver"


def device_problem(dev) -> str | None:
    """None if the device builds and runs a tiny kernel, else a one-line error naming the fix.

    The kernel runs in a subprocess, once per device and driver: PoCL links kernels with the
    system linker, and on a machine without binutils/gcc the first launch aborts the whole
    process with no Python exception; a PoCL whose LLVM predates the CPU fails to build at all.
    A pass is remembered in the disk cache, a failure for this process."""
    import json
    import subprocess
    import sys

    from .cache import cache_dir

    key = _device_key(dev)
    if key in _CHECKED or os.environ.get("LFCL_SKIP_DEVICE_CHECK"):
        return None
    if key in _PROBLEMS:
        return _PROBLEMS[key]
    marker = cache_dir() / "devices-ok.json"
    try:
        known = set(json.loads(marker.read_text()))
    except (OSError, ValueError):
        known = set()
    if key in known:
        _CHECKED.add(key)
        return None
    platforms = _cl().get_platforms()
    pi = [p.int_ptr for p in platforms].index(dev.platform.int_ptr)
    di = [d.int_ptr for d in dev.platform.get_devices()].index(dev.int_ptr)
    try:
        proc = subprocess.run([sys.executable, "-c", _SELFTEST, f"{pi}:{di}"], capture_output=True, text=True,
                              timeout=300, env={**os.environ, "LFCL_SKIP_DEVICE_CHECK": "1"})
        code, err = proc.returncode, proc.stderr
    except subprocess.TimeoutExpired:
        code, err = -1, "timed out after 300 s"
    if code != 0:
        lines = [line.strip() for line in err.strip().splitlines() if line.strip()]
        said = [line for line in lines if line.startswith("error:")] or lines[-2:]
        detail = f": {' '.join(said)[-300:]}" if said else ""
        _PROBLEMS[key] = (f"device {dev.name.strip()!r} ({pi}:{di}) failed a test kernel (exit {code}{detail}); "
                          f"{_failure_hint(dev, err)}, or use --backend numpy")
        return _PROBLEMS[key]
    _CHECKED.add(key)
    try:
        marker.parent.mkdir(parents=True, exist_ok=True)
        tmp = marker.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps(sorted(known | {key})))
        os.replace(tmp, marker)
    except OSError:
        pass
    return None


def check_device(queue) -> None:
    """Raise a DeviceCheckError (a NoOpenCLError) naming the fix if the queue's device cannot
    run a test kernel (:func:`device_problem`)."""
    problem = device_problem(queue.device)
    if problem is not None:
        raise DeviceCheckError(problem)


def has_fp64(device) -> bool:
    """Whether the device supports double precision."""
    return bool(device.double_fp_config) or "cl_khr_fp64" in device.extensions


def device_label(device) -> str:
    """'platform / device / driver' for reports."""
    return f"{device.platform.name.strip()} / {device.name.strip()} / {device.driver_version.strip()}"


def list_devices(check: bool = False) -> str:
    """A table of the OpenCL platforms and devices, for ``lfcl devices``; with ``check``, whether
    each runs a test kernel (:func:`device_problem`)."""
    cl = _cl()
    lines = []
    for pi, p in enumerate(_platforms()):
        lines.append(f"platform {pi}: {p.name.strip()} ({p.version.strip()})")
        try:
            devices = p.get_devices()
        except cl.Error:
            devices = []
        for di, d in enumerate(devices):
            kind = "/".join(t for t in DEVICE_TYPES if d.type & getattr(cl.device_type, t.upper())) or "other"
            lines.append(
                f"  {pi}:{di}  {d.name.strip()}  [{kind}]  {d.global_mem_size / 2**30:.1f} GiB, "
                f"{d.max_compute_units} compute units, fp64 {'yes' if has_fp64(d) else 'no'}, "
                f"driver {d.driver_version.strip()}"
            )
            if check:
                problem = device_problem(d)
                lines.append("        works: yes" if problem is None else f"        works: no: {problem}")
    return "\n".join(lines)
