"""The OpenCL solver engine: the reference IHT / DORE iteration, resident on the device.

Per batch of EPIs everything stays on the device for the whole solve: the data, the
iterates, the spectrum of the current estimate and the synthesis accumulator.  EPIs go in
pairs (EPI 2p is the real, 2p + 1 the imaginary part of one complex transform: the frame's
filters are real and even, so this is exact).  Per iteration and channel k the work is

    c_k = IFFT(X * dec_k)            (filter product fused into the inverse's first pass)
    S_k = FFT(T_tau_k(c_k))          (thresholding fused into the forward's first load)
    acc += S_k * rec_k               (multiply-accumulate fused into the forward's last pass)

so memory per EPI is independent of K (one accumulator spectrum, two work planes).  The
DORE inner products are work-group reductions over the known rows only, and the
relaxation, the next data step and the history update are one pointwise kernel; nothing
returns to the host until the batch is done.  Filter spectra are uploaded once per EPI size
(pre-scaled so that the unnormalised inverse transforms come out right).

Layout: on the Stockham passes (CPUs) the EPIs are (W, H) planes on the device, so neither
transform direction transposes (lfcl.fft.PairFFT2D, spatial "WH"; the pointwise kernels
take -D T_CONTIGUOUS); the fused GPU path keeps (H, W).  The host always sees (B, H, W).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .cache import context_cached
from .device import check_device, device_label, get_queue, has_fp64
from .epi import EPIPlan
from .fft import (
    PRUNE_MAX_FRACTION,
    ColumnSupport,
    PairFFT2D,
    column_ranges,
    largest_divisor,
    pair_plan,
    prefers_fused,
    transpose_planes,
)
from .programs import REDUCTION_WG, get_kernel
from .reference import DORE_EPS, SolverOptions, StopRule, guided_data, interpolated_start, threshold_levels
from .shearlets import FrameSpectra

__all__ = ["OpenCLSolver", "DeviceFilters", "device_filters", "solve_on_device"]



def _cl():
    import pyopencl as cl

    return cl


def full_spectrum(half: np.ndarray, width: int) -> np.ndarray:
    """Complete real-even half spectra (..., H, W // 2 + 1) to (..., H, W) by symmetry."""
    h = half.shape[-2]
    rest = np.arange(half.shape[-1], width)
    mirrored = half[..., (-np.arange(h)) % h, :][..., width - rest]
    return np.concatenate([half, mirrored], axis=-1)


class DeviceFilters:
    """Frame spectra on the device: full real planes in the transposed (W, H) layout, pre-scaled."""

    def __init__(self, context, spectra: FrameSpectra, dtype):
        cl = _cl()
        h, w = spectra.shape
        scale = 1.0 / (h * w)  # the unnormalised inverse's factor, folded in
        real = np.dtype(dtype)

        def upload(a: np.ndarray):
            return cl.Buffer(context, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR,
                             hostbuf=np.ascontiguousarray(a.astype(real)))

        dec_t = np.transpose(full_spectrum(spectra.dec, w), (0, 2, 1)) * scale
        rec_t = np.transpose(full_spectrum(spectra.rec, w), (0, 2, 1)) * scale
        self.channels = spectra.channels
        self.shape = (h, w)
        plane = w * h
        self.dec = upload(dec_t)
        self.rec = upload(rec_t)
        # per channel, the spectrum columns (omega_t) where its analysis / synthesis filter is
        # nonzero: the along-x transforms of the others are skipped (exact; lfcl's tight frame
        # vanishes outside its wedges, the authors' spatial kernels nowhere, so they get None)
        ranges = [column_ranges(np.any(a != 0, axis=0)) for a in (*dec_t, *rec_t)]
        supports: list[ColumnSupport | None] = [
            s if s.columns <= PRUNE_MAX_FRACTION * h else None for s in (ColumnSupport(rr, h) for rr in ranges)]
        self.dec_support = supports[: self.channels]
        self.rec_support = supports[self.channels :]
        self.lowpass = upload(dec_t[-1] * rec_t[-1] / scale)
        self.plane = plane
        self.plane_bytes = plane * real.itemsize
        self.thresholds_scale = spectra.thresholds_scale

    def dec_k(self, k: int):
        """(buffer, element offset) of channel k's analysis filter."""
        return self.dec, k * self.plane

    def rec_k(self, k: int):
        return self.rec, k * self.plane

    @property
    def kept_fraction(self) -> float:
        """Fraction of the along-x column transforms that pruning keeps (1.0: none skipped)."""
        h = self.shape[0]
        return float(np.mean([1.0 if s is None else s.columns / h for s in self.dec_support + self.rec_support]))


@context_cached(maxsize=4, key=lambda spectra, dtype: spectra.key + (np.dtype(dtype).str,))
def device_filters(context, spectra: FrameSpectra, dtype) -> DeviceFilters:
    """Upload (once per context, frame, EPI size, precision) the filter spectra; at most 4
    sets per context stay on the device (least recently used dropped)."""
    return DeviceFilters(context, spectra, dtype)


class _Workspace:
    """Device buffers for a batch of EPIs (allocated once, reused for every batch; batch even)."""

    def __init__(self, context, batch: int, shape, dtype):
        cl = _cl()
        h, w = shape
        real = np.dtype(dtype)
        plane = batch * h * w * real.itemsize
        spectrum = plane  # batch / 2 planar complex (W, H) spectra
        mf = cl.mem_flags.READ_WRITE
        self.batch = batch
        self.spectrum = cl.Buffer(context, mf, spectrum)
        self.acc = cl.Buffer(context, mf, spectrum)
        self.work = [cl.Buffer(context, mf, plane) for _ in range(2)]
        self.g = cl.Buffer(context, mf, plane)
        self.x = cl.Buffer(context, mf, plane)
        self.f = [cl.Buffer(context, mf, plane) for _ in range(4)]  # f, f1, f2, f_new (rotated)
        self.beta = cl.Buffer(context, mf, max(2 * batch * real.itemsize, 16))
        self.norms = cl.Buffer(context, mf, max(2 * batch * real.itemsize, 16))
        self.row_mask = cl.Buffer(context, mf, h * real.itemsize)
        self.weight = None  # per-pixel data weights, allocated for guided solves

    def ensure_weights(self, context):
        if self.weight is None:
            self.weight = _cl().Buffer(context, _cl().mem_flags.READ_WRITE, self.g.size)
        return self.weight


def bytes_per_epi(shape, dtype, guided: bool = False) -> int:
    """Device memory one EPI of the batch needs (without the filters): 10 planes, 11 guided."""
    h, w = shape
    return (11 if guided else 10) * h * w * np.dtype(dtype).itemsize


def solve_on_device(queue, data: np.ndarray, row_mask: np.ndarray, known_rows: np.ndarray,
                    spectra: FrameSpectra, options: SolverOptions | None = None, *,
                    precision: str = "float32", batch: int | None = None, callback=None,
                    guide=None, pruned: bool = True, spatial: str | None = None) -> np.ndarray:
    """Inpaint EPIs (B, H, W) with a per-row mask on an OpenCL queue; returns (B, H, W).
    ``guide=(values, weights)`` as in :func:`lfcl.reference.solve`; ``pruned=False`` runs
    every column transform and ``spatial`` picks the device layout ("HW" / "WH", None: the
    device's; see ``_Engine``): the same result either way, for tests and the bench."""
    engine = _Engine(queue, spectra, options or SolverOptions(), precision, row_mask, known_rows, pruned,
                     spatial=spatial)
    return engine.solve(np.asarray(data), batch=batch, callback=callback, guide=guide)


class _Engine:
    def __init__(self, queue, spectra: FrameSpectra, options: SolverOptions, precision: str,
                 row_mask: np.ndarray, known_rows: np.ndarray, pruned: bool = True, max_radix: int | None = None,
                 spatial: str | None = None):
        if precision not in ("float32", "float64"):
            raise ValueError(f"precision must be 'float32' or 'float64', got {precision!r}")
        self.queue = queue
        ctx = queue.context
        self.real = np.dtype(np.float32 if precision == "float32" else np.float64)
        if self.real == np.float64 and not has_fp64(queue.device):
            raise ValueError(f"device {queue.device.name.strip()} has no float64 support; use precision='float32'")
        h, w = spectra.shape
        self.shape = (h, w)
        self.options = options
        # on the Stockham passes (CPUs) the EPIs live on the device as (W, H) planes, t
        # contiguous: no transpose in any transform (lfcl.fft.PairFFT2D); transposed once
        # on upload and on fetch.  The fused GPU path keeps (H, W).  ``spatial="HW"`` forces
        # the transposing path (the bench's side-by-side comparison).
        if spatial is None:
            spatial = "HW" if prefers_fused(queue.device) else "WH"
        self.fft: PairFFT2D = pair_plan(ctx, (h, w), self.real, max_radix=max_radix,  # radix limit: fft.factorize
                                        spatial=spatial)
        self.transposed = self.fft.spatial == "WH"
        self.filters = device_filters(ctx, spectra, self.real)
        defines = ((f"WG={REDUCTION_WG}",) + (("ACC_DOUBLE",) if has_fp64(queue.device) else ())
                   + (("T_CONTIGUOUS",) if self.transposed else ()))
        self._defines = defines
        self.k_beta = get_kernel(ctx, "solver.cl", self.real, "dore_beta", defines)
        self.k_norms = get_kernel(ctx, "solver.cl", self.real, "change_norms", defines)
        self.row_mask = np.ascontiguousarray(row_mask, dtype=self.real).ravel()
        if self.row_mask.size != h:
            raise ValueError(f"row mask has {self.row_mask.size} rows, EPI has {h}")
        known = np.asarray(known_rows)
        steps = np.diff(known)
        if known.size < 1 or (known.size > 1 and not np.all(steps == steps[0])):
            raise ValueError("known rows must be evenly spaced")
        self.known_rows = known
        self.top = int(known[0])
        self.step = int(steps[0]) if known.size > 1 else 1
        self.known = int(known.size)
        self.levels = threshold_levels(options)
        # pruned transforms: skip the along-x transforms of spectrum columns where a channel's
        # filter is zero (same result; False runs every column, for tests and the bench)
        channels = self.filters.channels
        self.dec_support = self.filters.dec_support if pruned else [None] * channels
        self.rec_support = self.filters.rec_support if pruned else [None] * channels
        self.alpha = self.real.type(options.relaxation)
        self._workspace: _Workspace | None = None

    def _pointwise(self, name: str, guided: bool):
        """data_step / dore_update; the guided variant weighs the data step per pixel."""
        defines = self._defines + (("PIXEL_WEIGHTS",) if guided else ())
        return get_kernel(self.queue.context, "solver.cl", self.real, name, defines)

    def default_batch(self, guided: bool = False) -> int:
        dev = self.queue.device
        per = bytes_per_epi(self.shape, self.real, guided)
        cl = _cl()
        if dev.type & cl.device_type.GPU:
            budget = 0.5 * dev.global_mem_size - 2 * self.filters.plane_bytes * self.filters.channels
            return int(max(2, min(256, budget // per))) // 2 * 2
        # CPU: enough EPIs per batch to amortise kernel launches (~20 us each on PoCL), while
        # the working set stays well inside main memory bandwidth's sweet spot
        return int(max(2, min(64, (64 << 20) // per))) // 2 * 2

    def _ensure_workspace(self, batch: int) -> _Workspace:
        if self._workspace is None or self._workspace.batch < batch:
            ws = _Workspace(self.queue.context, batch, self.shape, self.real)
            _cl().enqueue_copy(self.queue, ws.row_mask, self.row_mask)
            self._workspace = ws
        return self._workspace

    def solve(self, data: np.ndarray, batch: int | None = None, callback=None, guide=None) -> np.ndarray:
        if data.ndim == 2:
            data = data[None]
            guide = None if guide is None else tuple(np.asarray(a)[None] for a in guide)
        if data.shape[1:] != self.shape:
            raise ValueError(f"EPI shape {data.shape[1:]} does not match the plan {self.shape}")
        batch = int(batch or self.default_batch(guide is not None))
        batch += batch % 2  # EPIs go in pairs
        out = np.empty(data.shape, dtype=self.real)

        def padded(a):  # an odd chunk gets an empty EPI: it stays zero
            a = np.ascontiguousarray(a, dtype=self.real)
            return np.concatenate([a, np.zeros((1,) + self.shape, self.real)]) if len(a) % 2 else a

        for s in range(0, data.shape[0], batch):
            n = len(data[s : s + batch])
            chunk_guide = None if guide is None else tuple(padded(a[s : s + batch]) for a in guide)
            self.enqueue(padded(data[s : s + batch]), callback=callback, guide=chunk_guide)
            out[s : s + n] = self.fetch(n + n % 2)[:n]
        return out

    # -- the iteration, enqueued without host round trips ------------------------------------
    def enqueue(self, chunk: np.ndarray, callback=None, guide=None) -> None:
        cl = _cl()
        q = self.queue
        b = chunk.shape[0]
        ws = self._ensure_workspace(b)
        h, w = self.shape
        fft = self.fft
        real = self.real.type
        guided = guide is not None
        # the host arrays must outlive the non-blocking uploads: keep them until fetch()
        self._uploads = [np.ascontiguousarray(chunk * self.row_mask[None, :, None], dtype=self.real)]
        if guided:  # g holds the data step's target (known rows: data; elsewhere: the guide)
            weight, target = guided_data(self._uploads[0], self.row_mask[None, :, None], guide[0], guide[1])
            self._uploads = [np.ascontiguousarray(target), np.ascontiguousarray(weight)]
            self._to_device(self._uploads[1], ws.ensure_weights(q.context), ws.work[1])
        self._to_device(self._uploads[0], ws.g, ws.work[1])
        mask_arg = ws.weight if guided else ws.row_mask
        k_data, k_update = self._pointwise("data_step", guided), self._pointwise("dore_update", guided)
        gsize = (h, w, b) if self.transposed else (w, h, b)
        # explicit work-groups along the contiguous axis: PoCL's own choice for (H, W, b) on
        # (W, H) planes ran the pointwise kernels 2x slower (bench/solver.py)
        group = min(128, q.device.max_work_group_size)
        across = largest_divisor(gsize[0], group) or 1
        lsize = (across, largest_divisor(gsize[1], max(1, group // across)) or 1, 1)
        f, f1, f2, f_new = ws.f
        pairs = b // 2
        nbytes = b * h * w * self.real.itemsize
        if guided:  # the first estimate is the guide itself (with the data on the known rows)
            res = ws.g
        elif self.options.init == "lowpass":  # f0 = low-pass(g): analysis + synthesis, low-pass channel only
            cl.enqueue_copy(q, ws.x, ws.g, byte_count=nbytes)
            fft.forward(q, ws.x, ws.work[0], pairs, out=ws.spectrum)
            res = fft.inverse(q, ws.spectrum, ws.work[0], ws.work[1], pairs, load_filter=(self.filters.lowpass, 0))
        else:
            self._uploads.append(np.ascontiguousarray(interpolated_start(self._uploads[0], self.known_rows),
                                                      dtype=self.real))
            self._to_device(self._uploads[-1], ws.work[0], ws.work[1])
            res = ws.work[0]
        for dst in (f, f1, f2):
            cl.enqueue_copy(q, dst, res, byte_count=nbytes)
        k_data(q, gsize, lsize, f, ws.g, mask_arg, ws.x, self.alpha)
        dore = self.options.method == "dore"
        if not dore:
            cl.enqueue_fill_buffer(q, ws.beta, np.zeros(1, self.real), 0, 2 * b * self.real.itemsize)
        scale = self.filters.thresholds_scale
        stop = StopRule(self.options.tolerance, len(self.levels))
        # a pruned first channel stores only its own columns: the sum then starts from zeros
        zero_acc = self.rec_support[0] is not None
        for i, level in enumerate(self.levels):
            fft.forward(q, ws.x, ws.work[0], pairs, out=ws.spectrum)
            if zero_acc:
                cl.enqueue_fill_buffer(q, ws.acc, np.zeros(1, self.real), 0, nbytes)
            for k in range(self.filters.channels):
                coeff = fft.inverse(q, ws.spectrum, ws.work[0], ws.work[1], pairs, load_filter=self.filters.dec_k(k),
                                    support=self.dec_support[k])
                other = ws.work[1] if coeff is ws.work[0] else ws.work[0]
                fft.forward(q, coeff, other, pairs, out=ws.acc, tau=float(level * scale[k]),
                            store_filter=self.filters.rec_k(k), accumulate=k > 0 or zero_acc,
                            support=self.rec_support[k])
            f_hat = fft.inverse(q, ws.acc, ws.work[0], ws.work[1], pairs)
            if dore:
                for stage in (1, 2):
                    self.k_beta(q, (b * REDUCTION_WG,), (REDUCTION_WG,), f_hat, f1, f2, ws.g, ws.beta,
                                np.int32(h), np.int32(w), np.int32(self.top), np.int32(self.step),
                                np.int32(self.known), np.int32(stage), real(DORE_EPS))
            k_update(q, gsize, lsize, f_hat, f1, f2, ws.beta, ws.g, mask_arg, f_new, ws.x, self.alpha)
            converged = False
            if stop.wants_change(i):
                self.k_norms(q, (b * REDUCTION_WG,), (REDUCTION_WG,), f_new, f, ws.norms, np.int32(h * w))
                norms = np.empty(2 * b, self.real)
                cl.enqueue_copy(q, norms, ws.norms)
                change = np.sqrt(norms[0::2] / np.maximum(norms[1::2], 1e-30))
                converged = stop.update(i, change)
            # history: f2 <- f1, f1 <- f, f <- f_new (the old f2 becomes the next target)
            f, f1, f2, f_new = f_new, f, f1, f2
            if callback is not None:
                callback(i, self._from_device(f, b, ws.work[0]))
            if converged:
                break
        self._result = f

    def _to_device(self, host: np.ndarray, dst, stage) -> None:
        """Upload (b, H, W) EPIs into ``dst`` in the engine's layout (through ``stage``)."""
        cl = _cl()
        if not self.transposed:
            cl.enqueue_copy(self.queue, dst, host, is_blocking=False)
            return
        b, h, w = host.shape
        cl.enqueue_copy(self.queue, stage, host, is_blocking=False)
        transpose_planes(self.queue, self.queue.context, self.real, stage, dst, b, h, w)

    def _from_device(self, src, b: int, stage) -> np.ndarray:
        """(b, H, W) EPIs from ``src`` in the engine's layout (through ``stage``)."""
        h, w = self.shape
        out = np.empty((b, h, w), self.real)
        if self.transposed:
            transpose_planes(self.queue, self.queue.context, self.real, src, stage, b, w, h)
            src = stage
        _cl().enqueue_copy(self.queue, out, src)
        return out

    def fetch(self, b: int) -> np.ndarray:
        ws = self._workspace
        assert ws is not None
        return self._from_device(self._result, b, ws.work[0])  # the result is one of ws.f


class OpenCLSolver:
    """The API's OpenCL backend: one engine per EPI plan, queue chosen the pyopencl way."""

    name = "opencl"
    arrays_per_epi = 12

    def __init__(self, plan: EPIPlan, options: SolverOptions, precision: str, device: Any = None):
        self.queue = get_queue(device)
        check_device(self.queue)
        self.device_name = device_label(self.queue.device)
        self.plan = plan
        self.options = options
        self.precision = precision
        if precision == "float64" and not has_fp64(self.queue.device):
            raise ValueError(f"device {self.queue.device.name.strip()} has no float64 support; use float32")
        self._engines: dict = {}  # one per frame (an ensemble solves with two)
        self._build_seconds = 0.0

    def _engine_for(self, spectra: FrameSpectra) -> _Engine:
        if spectra.key not in self._engines:
            import time

            t0 = time.perf_counter()
            mask = self.plan.mask()[:, 0]
            self._engines[spectra.key] = _Engine(self.queue, spectra, self.options, self.precision, mask,
                                                 self.plan.known_rows)
            self._build_seconds += time.perf_counter() - t0
        return self._engines[spectra.key]

    def solve(self, data: np.ndarray, spectra: FrameSpectra, guide=None) -> np.ndarray:
        return self._engine_for(spectra).solve(data, guide=guide)

    def prepare(self, spectra: FrameSpectra | list[FrameSpectra], guided: bool = False) -> None:
        """Build the programs and allocate the filters and a workspace now (so a memory
        budget can be checked before the first band; on a CPU device they are host memory);
        a list of spectra (an ensemble): each frame's."""
        for member in spectra if isinstance(spectra, list) else [spectra]:
            engine = self._engine_for(member)
            ws = engine._ensure_workspace(engine.default_batch(guided))
            if guided:
                ws.ensure_weights(self.queue.context)
        self.queue.finish()

    def details(self) -> dict:
        return {"setup_seconds": round(self._build_seconds, 3)}
