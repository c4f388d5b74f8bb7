"""Batched 2-D FFTs on OpenCL devices with lfcl's own Stockham kernels (``kernels/fft.cl``).

Sizes 2^a 3^b 5^c along each axis, float32 everywhere and float64 where the device has it.
A transform along the row axis of a (batch, N, C) array is a sequence of radix-8/4/2/5/3
Stockham passes in which neighbouring work-items handle neighbouring (contiguous) columns;
the axis that is contiguous in memory goes through a tiled transpose first.  Real
transforms of even width W read the real (H, W) array as complex (H, W/2), run a complex
H x W/2 transform and untangle the half spectrum in one pre/post-processing pass; odd
widths fall back to a complex transform.

Plans (program, kernels, twiddle tables) are built once per (context, size, dtype) and
cached.  The public helpers mirror NumPy on device arrays:

* ``rfft2(x)`` : real (..., H, W) -> complex (..., H, W // 2 + 1), unnormalised forward;
* ``irfft2(X, shape)`` : the inverse, scaled 1 / (H W);
* ``fft2(z)``, ``ifft2(Z)`` : complex to complex.

The solver engine uses the lower-level ``RealFFT2D`` whose spectra stay in a transposed
(W/2 + 1, H) layout, which saves two transposes per transform.
"""

from __future__ import annotations

import weakref
from importlib import resources
from typing import Optional, Sequence

import numpy as np

__all__ = ["factorize", "AxisFFT", "RealFFT2D", "rfft2", "irfft2", "fft2", "ifft2", "get_program"]

RADICES = (8, 4, 2, 5, 3)


def _cl():
    import pyopencl as cl

    return cl


def factorize(n: int) -> list[int]:
    """Radices for a length: as many 8s as the power of two allows, then 4/2, then 5s and 3s."""
    if n < 1:
        raise ValueError(f"FFT length must be >= 1, got {n}")
    out = []
    m = n
    twos = 0
    while m % 2 == 0:
        m //= 2
        twos += 1
    out += [8] * (twos // 3)
    rest = twos % 3
    if rest == 2:
        out.append(4)
    elif rest == 1:
        out.append(2)
    for p in (5, 3):
        while m % p == 0:
            m //= p
            out.append(p)
    if m != 1:
        raise ValueError(f"FFT length {n} is not of the form 2^a 3^b 5^c")
    return out


def kernel_source(name: str) -> str:
    """The text of a kernel file shipped in the package (``kernels/NAME``)."""
    return resources.files("lfcl.kernels").joinpath(name).read_text()


_PROGRAMS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def get_program(context, name: str, dtype, defines: tuple = ()) -> object:
    """Build (once per context, file, precision and defines) a program from ``kernels/NAME``.

    Specialised with ``-DREAL=float|double`` (``-DUSE_FP64`` for double) and ``defines``
    (``("WG=64", ...)``).  PoCL keeps built binaries in ``POCL_CACHE_DIR`` across runs.
    """
    cl = _cl()
    dtype = np.dtype(dtype)
    per_ctx = _PROGRAMS.setdefault(context, {})
    key = (name, dtype.str, tuple(defines))
    if key not in per_ctx:
        real = "double" if dtype in (np.float64, np.complex128) else "float"
        options = [f"-DREAL={real}"] + [f"-D{d}" for d in defines]
        if real == "double":
            options.append("-DUSE_FP64")
        per_ctx[key] = cl.Program(context, kernel_source(name)).build(options=options)
    return per_ctx[key]


_KERNEL_OBJECTS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def get_kernel(context, name: str, dtype, kernel: str, defines: tuple = ()):
    """A ``cl.Kernel`` from ``kernels/NAME``, created once per context, precision and defines."""
    per_ctx = _KERNEL_OBJECTS.setdefault(context, {})
    key = (name, np.dtype(dtype).str, kernel, tuple(defines))
    if key not in per_ctx:
        per_ctx[key] = _cl().Kernel(get_program(context, name, dtype, defines), kernel)
    return per_ctx[key]


def real_dtype(dtype) -> np.dtype:
    dtype = np.dtype(dtype)
    return np.dtype(np.float64) if dtype in (np.float64, np.complex128) else np.dtype(np.float32)


def complex_dtype(dtype) -> np.dtype:
    return np.dtype(np.complex128) if real_dtype(dtype) == np.float64 else np.dtype(np.complex64)


def _local_columns(c: int, limit: int = 64) -> Optional[int]:
    """Largest divisor of c not above limit (work-group width along the contiguous axis)."""
    for d in range(min(c, limit), 0, -1):
        if c % d == 0:
            return d
    return None


class AxisFFT:
    """Complex FFT of length N along the row axis of (batch, N, C) arrays: Stockham passes."""

    def __init__(self, context, n: int, dtype):
        cl = _cl()
        self.context = context
        self.n = int(n)
        self.real = real_dtype(dtype)
        self.complex = complex_dtype(dtype)
        self.radices = factorize(self.n) if self.n > 1 else []
        self.kernels = {}
        for r in set(self.radices):
            self.kernels[(r, False)] = get_kernel(context, "fft.cl", self.real, f"fft_r{r}_fwd")
            self.kernels[(r, True)] = get_kernel(context, "fft.cl", self.real, f"fft_r{r}_inv")
        # twiddle table in float64 on the host, cast once: tw[(t - 1) Ns + k] = exp(-2 pi i t k / (Ns R))
        tables, self.passes = [], []
        ns, offset = 1, 0
        for r in self.radices:
            t = np.arange(1, r)[:, None]
            k = np.arange(ns)[None, :]
            table = np.exp(-2j * np.pi * t * k / (ns * r)).ravel()
            self.passes.append((r, ns, offset))
            tables.append(table)
            offset += table.size
            ns *= r
        table = np.concatenate(tables) if tables else np.ones(1)
        self.twiddles = cl.Buffer(
            context, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR, hostbuf=table.astype(self.complex)
        )

    @property
    def pass_count(self) -> int:
        return len(self.radices)

    def run(self, queue, src, work, batch: int, columns: int, inverse: bool = False, tau: float = -1.0,
            wait_for=None):
        """Transform src (clobbered) using work; returns the buffer that holds the result.

        tau >= 0 hard-thresholds the real and imaginary parts of src on the first load.
        """
        if self.n == 1:
            return src  # the DFT of length 1 is the identity (thresholding not needed here)
        local = (_local_columns(columns), 1, 1)
        if local[0] is None:
            local = None
        bufs = (src, work)
        cur = 0
        real = self.real.type
        for i, (r, ns, off) in enumerate(self.passes):
            kernel = self.kernels[(r, inverse)]
            kernel(
                queue, (columns, self.n // r, batch), local, bufs[cur], bufs[1 - cur], self.twiddles,
                np.int32(self.n), np.int32(ns), np.int32(off), real(tau if i == 0 else -1.0),
                wait_for=wait_for if i == 0 else None,
            )
            cur = 1 - cur
        return bufs[cur]


_AXIS_PLANS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def axis_plan(context, n: int, dtype) -> AxisFFT:
    """Cached :class:`AxisFFT` per (context, length, precision)."""
    per_ctx = _AXIS_PLANS.setdefault(context, {})
    key = (int(n), real_dtype(dtype).str)
    if key not in per_ctx:
        per_ctx[key] = AxisFFT(context, n, dtype)
    return per_ctx[key]


class _Kernels:
    """The non-Stockham kernels of fft.cl, looked up once (lookups cost ~100 us on PoCL)."""

    def __init__(self, context, dtype):
        for name in ("transpose", "real_post", "real_pre", "real_to_complex", "complex_real_part",
                     "complex_scale", "crop_columns", "hermitian_full"):
            setattr(self, name, get_kernel(context, "fft.cl", dtype, name))


_KERNELS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def fft_kernels(context, dtype) -> _Kernels:
    per_ctx = _KERNELS.setdefault(context, {})
    key = real_dtype(dtype).str
    if key not in per_ctx:
        per_ctx[key] = _Kernels(context, dtype)
    return per_ctx[key]


TILE = 16


def transpose(queue, kernels: _Kernels, src, dst, batch: int, rows: int, cols: int):
    """(batch, rows, cols) complex -> (batch, cols, rows)."""
    gx = -(-cols // TILE) * TILE
    gy = -(-rows // TILE) * TILE
    kernels.transpose(queue, (gx, gy, batch), (TILE, TILE, 1), src, dst, np.int32(rows), np.int32(cols))


class RealFFT2D:
    """Real 2-D transforms of (batch, H, W) arrays, W even, with spectra in transposed layout.

    forward: real (batch, H, W) -> half spectrum (batch, W/2 + 1, H), unnormalised;
    inverse: half spectrum -> real, unnormalised by H * W / 2 (callers fold 1 / (H W / 2)
    into their filters).  Both can fuse a real filter (same transposed layout, given as
    ``(buffer, element_offset)``) into the spectrum side: ``inverse(..., filt=)`` multiplies
    before transforming, ``forward(..., filt=, accumulate=True)`` adds X * filt into the
    output (False: stores X * filt).
    """

    def __init__(self, context, shape: Sequence[int], dtype):
        cl = _cl()
        h, w = int(shape[0]), int(shape[1])
        if w % 2:
            raise ValueError(f"RealFFT2D needs an even width, got {w}")
        self.context, self.h, self.w, self.m = context, h, w, w // 2
        self.real, self.complex = real_dtype(dtype), complex_dtype(dtype)
        self.along_t = axis_plan(context, h, dtype)
        self.along_x = axis_plan(context, self.m, dtype)
        self.k = fft_kernels(context, dtype)
        half_tw = np.exp(-2j * np.pi * np.arange(self.m + 1) / w)
        self.half_tw = cl.Buffer(context, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR,
                                 hostbuf=half_tw.astype(self.complex))
        self._dummy = cl.Buffer(context, cl.mem_flags.READ_ONLY, 16)

    @property
    def spectrum_shape(self) -> tuple[int, int]:
        return (self.m + 1, self.h)

    @property
    def inverse_scale(self) -> float:
        """Multiply the inverse's output by this for a normalised inverse: 1 / (H * W / 2)."""
        return 1.0 / (self.h * self.m)

    def forward(self, queue, x, work, out, batch: int, tau: float = -1.0, filt=None, accumulate=False):
        """x (real, clobbered) -> out (half spectrum).  ``work`` has x's size."""
        r1 = self.along_t.run(queue, x, work, batch, self.m, inverse=False, tau=tau)
        other = work if r1 is x else x
        transpose(queue, self.k, r1, other, batch, self.h, self.m)
        r2 = self.along_x.run(queue, other, r1, batch, self.h, inverse=False)
        mode = 0 if filt is None else (1 if accumulate else 2)
        fbuf, foff = filt if filt is not None else (self._dummy, 0)
        self.k.real_post(queue, (self.h, self.m + 1, batch), None, r2, out, self.half_tw,
                         fbuf, np.int64(foff), np.int32(self.m), np.int32(self.h), np.int32(mode))

    def inverse(self, queue, spectrum, work_a, work_b, batch: int, filt=None):
        """Half spectrum (kept) -> real, in work_a or work_b: returns the one holding it."""
        mode = 1 if filt is not None else 0
        fbuf, foff = filt if filt is not None else (self._dummy, 0)
        self.k.real_pre(queue, (self.h, self.m, batch), None, spectrum, work_a, self.half_tw,
                        fbuf, np.int64(foff), np.int32(self.m), np.int32(self.h), np.int32(mode))
        r1 = self.along_x.run(queue, work_a, work_b, batch, self.h, inverse=True)
        other = work_b if r1 is work_a else work_a
        transpose(queue, self.k, r1, other, batch, self.m, self.h)
        return self.along_t.run(queue, other, r1, batch, self.m, inverse=True)


_REAL_PLANS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def real_plan(context, shape, dtype) -> RealFFT2D:
    """Cached :class:`RealFFT2D` per (context, shape, precision)."""
    per_ctx = _REAL_PLANS.setdefault(context, {})
    key = (int(shape[0]), int(shape[1]), real_dtype(dtype).str)
    if key not in per_ctx:
        per_ctx[key] = RealFFT2D(context, shape, dtype)
    return per_ctx[key]


# ---------------------------------------------------------------------------------------------
# NumPy-like helpers on pyopencl arrays


def _batch_shape(shape: Sequence[int]) -> tuple[int, int, int]:
    if len(shape) < 2:
        raise ValueError(f"need at least 2 dimensions, got shape {tuple(shape)}")
    batch = int(np.prod(shape[:-2])) if len(shape) > 2 else 1
    return batch, int(shape[-2]), int(shape[-1])


def _check_fp64(queue, dtype):
    from .device import has_fp64

    if real_dtype(dtype) == np.float64 and not has_fp64(queue.device):
        raise ValueError(f"device {queue.device.name.strip()} has no float64 support; use float32")


def _complex_2d(queue, z, batch, h, w, inverse):
    """In-order complex 2-D FFT of a contiguous (batch, h, w) complex buffer, result in a new array."""
    import pyopencl.array as cla

    ctx = queue.context
    k = fft_kernels(ctx, z.dtype)
    a = z.copy()
    b = cla.empty_like(a)
    r1 = axis_plan(ctx, h, z.dtype).run(queue, a.data, b.data, batch, w, inverse=inverse)
    other = b if r1 is a.data else a
    first = a if r1 is a.data else b
    transpose(queue, k, first.data, other.data, batch, h, w)
    r2 = axis_plan(ctx, w, z.dtype).run(queue, other.data, first.data, batch, h, inverse=inverse)
    res = other if r2 is other.data else first
    spare = first if res is other else other
    transpose(queue, k, res.data, spare.data, batch, w, h)
    return spare


def fft2(z):
    """Complex 2-D FFT over the last two axes of a pyopencl array (unnormalised)."""
    queue = z.queue
    _check_fp64(queue, z.dtype)
    batch, h, w = _batch_shape(z.shape)
    dtype = complex_dtype(z.dtype)
    zc = z.astype(dtype) if z.dtype != dtype else z
    out = _complex_2d(queue, zc.reshape(batch, h, w), batch, h, w, inverse=False)
    return out.reshape(z.shape)


def ifft2(z):
    """Complex 2-D inverse FFT over the last two axes, scaled 1 / (H W) like numpy."""
    queue = z.queue
    _check_fp64(queue, z.dtype)
    batch, h, w = _batch_shape(z.shape)
    dtype = complex_dtype(z.dtype)
    zc = z.astype(dtype) if z.dtype != dtype else z
    out = _complex_2d(queue, zc.reshape(batch, h, w), batch, h, w, inverse=True)
    k = fft_kernels(queue.context, dtype)
    k.complex_scale(queue, (out.size,), None, out.data, real_dtype(dtype).type(1.0 / (h * w)))
    return out.reshape(z.shape)


def rfft2(x):
    """Real-to-complex 2-D FFT over the last two axes: (..., H, W) -> (..., H, W // 2 + 1)."""
    import pyopencl.array as cla

    queue = x.queue
    _check_fp64(queue, x.dtype)
    batch, h, w = _batch_shape(x.shape)
    real = real_dtype(x.dtype)
    xr = x.astype(real) if x.dtype != real else x
    xr = xr.reshape(batch, h, w)
    ctx = queue.context
    k = fft_kernels(ctx, real)
    wr = w // 2 + 1
    out_shape = tuple(x.shape[:-2]) + (h, wr)
    if w % 2 == 0:
        plan = real_plan(ctx, (h, w), real)
        a = xr.copy()
        work = cla.empty_like(a)
        spec_t = cla.empty(queue, (batch, wr, h), complex_dtype(real))
        plan.forward(queue, a.data, work.data, spec_t.data, batch)
        out = cla.empty(queue, (batch, h, wr), complex_dtype(real))
        transpose(queue, k, spec_t.data, out.data, batch, wr, h)
        return out.reshape(out_shape)
    z = cla.empty(queue, (batch, h, w), complex_dtype(real))
    k.real_to_complex(queue, (xr.size,), None, xr.data, z.data)
    full = _complex_2d(queue, z, batch, h, w, inverse=False)
    out = cla.empty(queue, (batch, h, wr), complex_dtype(real))
    k.crop_columns(queue, (wr, batch * h), None, full.data, out.data, np.int32(w), np.int32(wr))
    return out.reshape(out_shape)


def irfft2(spectrum, shape: Sequence[int]):
    """Complex-to-real inverse of :func:`rfft2`: (..., H, W // 2 + 1) -> (..., H, W), scaled 1 / (H W)."""
    import pyopencl.array as cla

    queue = spectrum.queue
    _check_fp64(queue, spectrum.dtype)
    h, w = int(shape[-2]), int(shape[-1])
    batch, hs, wr = _batch_shape(spectrum.shape)
    if hs != h or wr != w // 2 + 1:
        raise ValueError(f"spectrum shape {spectrum.shape[-2:]} does not match output shape {(h, w)}")
    cdt = complex_dtype(spectrum.dtype)
    real = real_dtype(cdt)
    s = spectrum.astype(cdt) if spectrum.dtype != cdt else spectrum
    s = s.reshape(batch, h, wr)
    ctx = queue.context
    k = fft_kernels(ctx, real)
    out_shape = tuple(spectrum.shape[:-2]) + (h, w)
    if w % 2 == 0:
        plan = real_plan(ctx, (h, w), real)
        spec_t = cla.empty(queue, (batch, wr, h), cdt)
        transpose(queue, k, s.data, spec_t.data, batch, h, wr)
        a = cla.empty(queue, (batch, h, w // 2), cdt)
        b = cla.empty_like(a)
        res = plan.inverse(queue, spec_t.data, a.data, b.data, batch)
        holder = a if res is a.data else b
        out = holder.view(real).reshape(batch, h, w) * real.type(plan.inverse_scale)
        return out.reshape(out_shape)
    full = cla.empty(queue, (batch, h, w), cdt)
    k.hermitian_full(queue, (w, h, batch), None, s.data, full.data, np.int32(h), np.int32(w), np.int32(wr))
    z = _complex_2d(queue, full, batch, h, w, inverse=True)
    out = cla.empty(queue, (batch, h, w), real)
    k.complex_real_part(queue, (z.size,), None, z.data, out.data, real.type(1.0 / (h * w)))
    return out.reshape(out_shape)
