"""OpenCL programs: kernel sources shipped as package data, specialised with ``-D`` defines,
built once per context (:func:`lfcl.cache.context_cached`), and only when a plan uses them.

Every constant shared between the host and the kernels is defined here and passed as a
define: the transpose tiles (``TILE``, ``BLOCK``), the reduction work-group (``WG``) and the
twiddles of the composite radix-12 / radix-15 butterflies and the generated larger ones
(in float64, :func:`radix_defines`).  A Stockham pass is its own small program per (radix,
direction, load mode, store mode): a cold build of the old all-variants ``fft.cl`` compiled
151 kernels per precision (11.4 s on a cold PoCL cache) where a plan uses a handful.

PoCL keeps built binaries in ``POCL_CACHE_DIR`` across runs, keyed by source and options.
"""

from __future__ import annotations

from importlib import resources

import numpy as np

from .butterflies import GENERATED_RADICES, HAND_WRITTEN, butterfly_defines
from .cache import context_cached

__all__ = [
    "TILE", "BLOCK", "REDUCTION_WG", "kernel_source", "get_program", "get_kernel", "stockham_kernel",
    "stockham_kernels",
    "radix_defines", "real_dtype", "complex_dtype", "LOAD_MODES", "STORE_MODES", "LAYOUTS",
]

TILE = 16  # side of the local-memory transpose tile (GPUs)
BLOCK = 32  # side of the plain-copy transpose block (CPUs)
REDUCTION_WG = 64  # work-group of the DORE reductions (a power of two)

LOAD_MODES = ("PLAIN", "THRESHOLD", "FILTER")
STORE_MODES = ("PLAIN", "FILTER", "ACCUMULATE")
#: how a pass walks memory (kernels/fft.cl): down columns of (N, C) planes, or along the
#: contiguous lines of (C, N) planes (no transpose for the axis that is contiguous), with
#: neighbouring work-items on neighbouring butterflies (LINES) or, where Ns is at least a
#: vector, on neighbouring k of one group (LINESK); LINES1: the LINES pass with Ns = 1
LAYOUTS = ("COLS", "LINES", "LINESK", "LINES1")
RADICES = HAND_WRITTEN + GENERATED_RADICES


def real_dtype(dtype) -> np.dtype:
    dtype = np.dtype(dtype)
    return np.dtype(np.float64) if dtype in (np.float64, np.complex128) else np.dtype(np.float32)


def complex_dtype(dtype) -> np.dtype:
    return np.dtype(np.complex128) if real_dtype(dtype) == np.float64 else np.dtype(np.complex64)


def kernel_source(name: str) -> str:
    """The text of a kernel file shipped in the package (``kernels/NAME``), each
    ``#include "other.cl"`` replaced by that file once (so PoCL's cache sees all of it)."""
    return _expand(name, set())


def _expand(name: str, seen: set) -> str:
    if name in seen:
        return ""
    seen.add(name)
    text = resources.files("lfcl.kernels").joinpath(name).read_text()
    lines = []
    for line in text.splitlines():
        stripped = line.strip()
        if stripped.startswith("#include") and stripped.endswith('.cl"'):
            lines.append(_expand(stripped.split('"')[1], seen))
        else:
            lines.append(line)
    return "\n".join(lines)


def radix_defines(radix: int) -> str:
    """What a radix's butterfly needs before the kernel source: for the hand-written composite
    radix-12 and radix-15 butterflies (R = 3 x R/3), ``#define TW<R>_<e>_RE / _IM`` = cos /
    sin(2 pi e / R) for the exponents e = k1 n2 (k1 = 1 .. R/3 - 1, n2 = 1, 2) in float64 with
    17 significant digits; for a generated radix (:mod:`lfcl.butterflies`) its ``REP`` and
    ``BF`` macros."""
    if radix in GENERATED_RADICES:
        return butterfly_defines(radix)
    if radix not in (12, 15):
        return ""
    exponents = sorted({k1 * n2 for k1 in range(1, radix // 3) for n2 in (1, 2)})
    lines = []
    for e in exponents:
        angle = 2.0 * np.pi * e / radix
        lines.append(f"#define TW{radix}_{e}_RE {float(np.cos(angle))!r}")
        lines.append(f"#define TW{radix}_{e}_IM {float(np.sin(angle))!r}")
    return "\n".join(lines) + "\n"


@context_cached(maxsize=256)
def get_program(context, name: str, real: str, defines: tuple = (), prefix: str = ""):
    """Build a program from ``kernels/NAME``: ``-DREAL=float|double`` (``-DUSE_FP64`` for
    double), the ``defines`` (``("WG=64", ...)``) and ``prefix``, source put first for what is
    too long for ``-D`` (the fused FFT's stage list, composite twiddles).  ``real`` is a dtype
    string ("<f4" / "<f8")."""
    import pyopencl as cl

    double = np.dtype(real) == np.float64
    options = [f"-DREAL={'double' if double else 'float'}"] + [f"-D{d}" for d in defines]
    if double:
        options.append("-DUSE_FP64")
    return cl.Program(context, prefix + kernel_source(name)).build(options=options)


@context_cached(maxsize=512)
def _kernel(context, name: str, real: str, kernel: str, defines: tuple, prefix: str):
    import pyopencl as cl

    return cl.Kernel(get_program(context, name, real, defines, prefix), kernel)


def get_kernel(context, name: str, dtype, kernel: str, defines: tuple = (), prefix: str = ""):
    """A ``cl.Kernel`` from ``kernels/NAME``, created once per context, precision and defines
    (looking a kernel up by attribute costs ~100 us per call on PoCL)."""
    return _kernel(context, name, real_dtype(dtype).str, kernel, tuple(defines), prefix)


def _check_variant(radix: int, load: str, store: str, layout: str) -> None:
    if radix not in RADICES or load not in LOAD_MODES or store not in STORE_MODES or layout not in LAYOUTS:
        raise ValueError(f"no Stockham pass for radix {radix}, load {load}, store {store}, layout {layout}")


def stockham_kernels(context, dtype, variants) -> dict:
    """Kernels for a set of Stockham variants (radix, inverse, load, store, layout), built as ONE
    program (``VARIANTS`` list): one PoCL build per plan instead of one per variant (0.2-0.8 s
    each on a cold cache, measured: 14 programs took 4.9 s in the demo)."""
    return _stockham_kernels(context, real_dtype(dtype).str, tuple(sorted(set(variants))))


@context_cached(maxsize=64)
def _stockham_kernels(context, real: str, variants: tuple) -> dict:
    import pyopencl as cl

    entries = []
    for radix, inverse, load, store, layout in variants:
        _check_variant(radix, load, store, layout)
        name = f"{radix}_{'inv' if inverse else 'fwd'}_{load}_{store}_{layout}"
        entries.append((name, radix, inverse, load, store, layout))
    prefix = "".join(radix_defines(r) for r in sorted({v[0] for v in variants}))
    prefix += "#define VARIANTS " + " ".join(f"V({r}, {'inv' if i else 'fwd'}, {lm}, {sm}, {lay})"
                                             for _, r, i, lm, sm, lay in entries) + "\n"
    program = get_program(context, "fft.cl", real, (), prefix)
    return {tuple(entry[1:]): cl.Kernel(program, f"stockham_{entry[0]}") for entry in entries}


def stockham_kernel(context, dtype, radix: int, inverse: bool, load: str = "PLAIN", store: str = "PLAIN",
                    layout: str = "COLS"):
    """The Stockham pass of one radix, direction, fusion pair and layout (``kernels/fft.cl``), alone."""
    _check_variant(radix, load, store, layout)
    defines = (f"RADIX={radix}", f"SIGN={1 if inverse else -1}", f"LM={load}", f"SM={store}", f"LAYOUT={layout}")
    return get_kernel(context, "fft.cl", dtype, "stockham", defines, radix_defines(radix))
