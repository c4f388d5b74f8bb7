"""Batched 2-D FFTs on OpenCL devices with lfcl's own Stockham kernels (``kernels/fft.cl``).

Sizes 2^a 3^b 5^c along each axis, float32 everywhere and float64 where the device has it.
A transform along the row axis of a (batch, N, C) array is a sequence of Stockham passes
(radix-8/4/2/12/15/5/3 on GPUs; on CPUs the fewest passes of radix up to 16, generated
composites included: :data:`CPU_MAX_RADIX`) in which neighbouring work-items handle
neighbouring (contiguous) columns;
the axis that is contiguous in memory goes through a transpose first (32 x 32 blocks of
plain copies on CPUs, a local-memory tile on GPUs), and spectra stay in that transposed
(W, H) layout inside the solver.

Complex data are planar (real plane, then imaginary plane, per batch element), so a batch
of 2P real EPIs *is* P complex arrays: one complex transform does two real ones, with no
packing pass, and real even filters apply to the pair as they would to each EPI.

Plans (programs, kernels, twiddle tables) are built once per (context, size, dtype) and
cached.  The public helpers mirror NumPy on pyopencl arrays (interleaved complex, as
``pyopencl.array`` stores it):

* ``rfft2(x)`` : real (..., H, W) -> complex (..., H, W // 2 + 1), unnormalised forward;
* ``irfft2(X, shape)`` : the inverse, scaled 1 / (H W);
* ``fft2(z)``, ``ifft2(Z)`` : complex to complex (inverse scaled 1 / (H W)).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np

from .cache import context_cached
from .programs import (
    BLOCK,
    RADICES,
    TILE,
    complex_dtype,
    get_kernel,
    radix_defines,
    real_dtype,
    stockham_kernel,
    stockham_kernels,
)

__all__ = ["factorize", "AxisFFT", "PairFFT2D", "SPATIAL_LAYOUTS", "ColumnSupport", "column_ranges",
           "rfft2", "irfft2", "fft2", "ifft2", "pair_plan", "axis_plan", "line_factorize"]


def _cl():
    import pyopencl as cl

    return cl


def factorize(n: int, max_radix: int | None = None) -> list[int]:
    """Radices for a length: as many 8s as the power of two allows, then 4 or 2, then 15s,
    5s and 3s, with a 4 and a 3 merged into one radix-12 pass and each 5 with a 3 into a
    radix-15 pass (one memory pass fewer each: on PoCL 96 = 8 x 12 ran 20 % faster than
    8 x 4 x 3, 600 = 8 x 15 x 5 15 % faster than 8 x 5 x 5 x 3; 15 before 5 matters).

    ``max_radix`` (None or 0: the above): instead, the fewest passes with radices up to it,
    generated composite butterflies included (:mod:`lfcl.butterflies`; 256 = 16 x 16, 1350 =
    45 x 30 at 64), the most even split among those, larger radices first."""
    if n < 1:
        raise ValueError(f"FFT length must be >= 1, got {n}")
    if n == 1:
        return [1]
    if max_radix:
        return list(_fewest_passes(n, max_radix))
    m, twos = n, 0
    while m % 2 == 0:
        m //= 2
        twos += 1
    counts = {}
    for p in (5, 3):
        counts[p] = 0
        while m % p == 0:
            m //= p
            counts[p] += 1
    if m != 1:
        raise ValueError(f"FFT length {n} is not of the form 2^a 3^b 5^c")
    out = [8] * (twos // 3)
    rest = {0: [], 1: [2], 2: [4]}[twos % 3]
    if rest == [4] and counts[3]:
        rest = [12]
        counts[3] -= 1
    fifteens = min(counts[5], counts[3])
    return out + rest + [15] * fifteens + [5] * (counts[5] - fifteens) + [3] * (counts[3] - fifteens)


@functools.lru_cache(maxsize=256)
def _fewest_passes(n: int, max_radix: int, extra: tuple[int, ...] = ()) -> tuple[int, ...]:
    allowed = [r for r in RADICES if 1 < r <= max_radix or r in extra]

    @functools.cache
    def best(m: int) -> tuple[int, int, tuple[int, ...]] | None:
        if m == 1:
            return (0, 0, ())
        found = None
        for r in allowed:
            if m % r == 0:
                rest = best(m // r)
                if rest is not None:
                    cand = (rest[0] + 1, max(rest[1], r), tuple(sorted(rest[2] + (r,), reverse=True)))
                    found = cand if found is None or cand[:2] < found[:2] else found
        return found

    result = best(n)
    if result is None:
        raise ValueError(f"FFT length {n} is not of the form 2^a 3^b 5^c")
    return result[2]


#: CPUs plan the fewest Stockham passes of radix up to 16 (generated 16, 10, 6, ... butterflies):
#: measured on PoCL side by side (bench/solver.py --radix-limit 16, eight configurations) 0.80-0.97x
#: the classic factorisation's time per solver iteration on seven, 1.07x on one; 32 and 64 spill
#: registers and were 1.5-3.6x slower (bench/fft.py --radices).  GPUs keep the classic one (0).
CPU_MAX_RADIX = 16


#: LINES passes with Ns at least this run as LINESK (kernels/fft.cl): work-items along k,
#: whose loads are then contiguous vectors; below it a group has too few k to fill one
LINESK_MIN_NS = 8


#: radices a CPU line plan may use after its first 8 beyond max_radix (line_factorize)
LINES_EXTRA_RADICES = (32,)


def line_factorize(n: int, max_radix: int | None = None) -> list[int]:
    """Radices for a transform along contiguous lines (layout LINES, its pass with Ns = 1
    last): with CPU plans (``max_radix`` > 0), 8 first where 8 divides N, then the fewest
    passes of radix up to max_radix or in LINES_EXTRA_RADICES (32); otherwise :func:`factorize`.

    Why: a LINES1 pass (Ns = 1) loads with a stride of its radix, which LLVM turns into wide
    loads and shuffles for a stride of 8 but into gathers for 10 and 16 (seen in PoCL 3.1's
    code; 12 and 15 ran as slowly), and a pass with 1 < Ns < 8 is a gathering LINES pass.
    After an 8 every pass has Ns >= 8 (LINESK, contiguous loads), where radix 32 ran faster
    than 16 x 2 (256: 8 x 32 0.72-0.80x the time of 8 x 16 x 2; CPU_MAX_RADIX was measured
    with plans whose pass at Ns = 1 had the large radix).  Not 18 ... 30: with the threshold
    load (the forward transform's first pass) their LINESK passes were not vectorised, 6-9x
    their plain twins' time (radix 32 and those up to 16: 0.9-1.9x); Tower x4's 160 = 8 x 20
    made a band 1.25x slower.  Measured on PoCL 3.1 (Zen 5, 2026-12-24, 8 pairs,
    plain loads, forward / inverse): 256 = 8 x 32 took 0.61-0.70x the time of 16 x 16,
    192 = 8 x 8 x 3 0.60-0.66x of 16 x 12, 128 = 8 x 16 0.61-0.65x of 16 x 8, 96 = 8 x 12
    0.60-0.62x of 12 x 8; 512 = 8 x 8 x 8 is unchanged."""
    if max_radix and n % 8 == 0 and n > 8:
        return [8] + list(_fewest_passes(n // 8, max_radix, LINES_EXTRA_RADICES))
    return factorize(n, max_radix)


def pass_layout(layout: str, ns: int) -> str:
    """The kernel layout of one pass: a LINES transform's passes with Ns >= LINESK_MIN_NS
    run as LINESK, its pass with Ns = 1 as LINES1 (Ns known when compiled: its loads are
    affine in the work-item and its twiddles, all 1, are skipped)."""
    if layout != "LINES":
        return layout
    return "LINESK" if ns >= LINESK_MIN_NS else "LINES1" if ns == 1 else layout


@functools.lru_cache(maxsize=1024)  # called per pass and launch on the solver's hot path
def largest_divisor(c: int, limit: int = 256) -> int | None:
    """Largest divisor of c not above limit (work-group sides: a launch's global size must be
    a multiple of its local size).

    256 rather than 64: on PoCL, 256x640 transforms ran 30 % faster, other sizes alike."""
    for d in range(min(c, limit), 0, -1):
        if c % d == 0:
            return d
    return None




class AxisFFT:
    """Complex FFT of length N along the row axis of planar (batch, N, C) arrays."""

    def __init__(self, context, n: int, dtype, max_radix: int | None = None, lines: bool = False):
        cl = _cl()
        self.n = int(n)
        self.real = real_dtype(dtype)
        # lines: planned for the LINES layout (line_factorize); it runs in either layout
        self.radices = line_factorize(self.n, max_radix) if lines else factorize(self.n, max_radix)
        self.context = context
        # twiddles in float64 on the host: tw[(t - 1) Ns + k + offset] = exp(-2 pi i t k / (Ns R))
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
        table = np.concatenate(tables + [np.ones(1)])  # sum of (R - 1) Ns over the passes = N - 1
        assert table.size == self.n
        # planar, real parts then imaginary parts (tw[w], tw[N + w]): the LINES passes load
        # a vector of neighbouring k, contiguous only in this layout
        table = np.concatenate([table.real, table.imag]).astype(self.real)
        self.twiddles = cl.Buffer(context, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR, hostbuf=table)
        self._dummy = cl.Buffer(context, cl.mem_flags.READ_ONLY, 16)

    def ordered_passes(self, layout: str) -> list[tuple[int, int, int]]:
        """(radix, Ns, twiddle offset) in the order a transform of this layout runs them:
        LINES passes are the transposed (decimation-in-frequency) passes, in reverse order."""
        return self.passes if layout == "COLS" else self.passes[::-1]

    def variants(self, inverse: bool, loads: Sequence[str] = ("PLAIN",), stores: Sequence[str] = ("PLAIN",),
                 layout: str = "COLS"):
        """The (radix, inverse, load, store, layout) kernels a transform uses: ``loads`` on its
        first pass, ``stores`` on its last (every other pass plain)."""
        last = len(self.passes) - 1
        out = set()
        for i, (r, ns, _) in enumerate(self.ordered_passes(layout)):
            for lm in loads if i == 0 else ("PLAIN",):
                for sm in stores if i == last else ("PLAIN",):
                    out.add((r, inverse, lm, sm, pass_layout(layout, ns)))
        return out

    def run(self, queue, src, a, b, batch: int, columns: int, inverse: bool = False, *,
            tau: float | None = None, load_filter=None, final=None, store_filter=None,
            accumulate: bool = False, kernels: dict | None = None, ranges=None, layout: str = "COLS"):
        """Transform src through a and b (ping-pong; b may be src); returns the result buffer.

        Fusions: ``tau`` thresholds the first load, ``load_filter=(buf, offset)`` multiplies
        it by a real filter plane; ``final`` receives the last pass's output, multiplied by
        ``store_filter=(buf, offset)`` and stored, or added when ``accumulate``.  Each
        combination is its own compiled kernel; ``kernels`` (from :func:`stockham_kernels`)
        are used where they have it, the others built on their own.  ``ranges``: transform
        only these ``(start, count)`` column ranges (the others are neither read nor written).
        ``layout="LINES"``: the arrays are (batch, columns, N), transformed along their
        contiguous lines (``columns`` is then the number of lines).
        """
        limit = min(256, queue.device.max_work_group_size)
        launches = [(np.int32(start), count) for start, count in (ranges if ranges is not None else ((0, columns),))]
        real = self.real.type
        cur_in, targets = src, (a, b)
        last = len(self.passes) - 1
        for i, (r, ns, off) in enumerate(self.ordered_passes(layout)):
            lmode, lbuf, loff = "PLAIN", self._dummy, 0
            if i == 0 and tau is not None:
                lmode = "THRESHOLD"
            elif i == 0 and load_filter is not None:
                lmode, (lbuf, loff) = "FILTER", load_filter
            smode, sbuf, soff = "PLAIN", self._dummy, 0
            dst = targets[i % 2]
            if i == last and final is not None:
                dst = final
                if store_filter is not None:
                    smode = "ACCUMULATE" if accumulate else "FILTER"
                    sbuf, soff = store_filter
            variant = (r, inverse, lmode, smode, pass_layout(layout, ns))
            kernel = kernels.get(variant) if kernels else None
            if kernel is None:
                kernel = stockham_kernel(self.context, self.real, *variant)
            butterflies = self.n // r
            for start, count in launches:
                local: tuple[int, int, int] | None
                if variant[4] == "LINESK":  # work-items (k, line x group, transform)
                    across = largest_divisor(ns, min(64, limit)) or 1
                    rows = count * (butterflies // ns)
                    local = (across, largest_divisor(rows, max(1, limit // across)) or 1, 1)
                    shape = (ns, rows, batch)
                elif layout == "LINES":
                    # work-groups of up to 64 butterflies (PoCL vectorises along them) times
                    # as many lines as fill the limit
                    across = largest_divisor(butterflies, min(64, limit)) or 1
                    local = (across, largest_divisor(count, max(1, limit // across)) or 1, 1)
                    shape = (butterflies, count, batch)
                else:
                    # a narrow range gets several butterflies per work-group: PoCL's cost per
                    # group is fixed, a group of 16 x 1 work-items is mostly overhead
                    width = largest_divisor(count, limit)
                    local = (width, largest_divisor(butterflies, max(1, limit // width)) or 1, 1) if width else None
                    shape = (count, butterflies, batch)
                kernel(
                    queue, shape, local, cur_in, dst, self.twiddles,
                    np.int32(self.n), np.int32(columns), start, np.int32(ns), np.int32(off), real(tau or 0.0),
                    lbuf, np.int64(loff), sbuf, np.int64(soff),
                )
            cur_in = dst
        return cur_in


@context_cached(maxsize=64)
def axis_plan(context, n: int, dtype, max_radix: int | None = None, lines: bool = False) -> AxisFFT:
    """Cached :class:`AxisFFT` per (context, length, precision, radix limit, line plan)."""
    return AxisFFT(context, n, dtype, max_radix, lines)


class FusedAxisFFT:
    """All radix stages of a length-N column FFT in one kernel (``kernels/fft_fused.cl``).

    A work-group holds ``tc`` columns x N of both planes in local memory; the store can
    transpose, so a 2-D transform is two kernels instead of one per stage plus a transpose.
    One program per (fusion modes, transposed store), built on first use.
    """

    def __init__(self, context, n: int, dtype, tc: int):
        self.context = context
        self.n, self.tc = int(n), int(tc)
        self.real = real_dtype(dtype)
        self.stockham = axis_plan(context, n, dtype)  # shares its radices and twiddle table
        radices = self.stockham.radices
        self.g = max(self.n // r for r in radices)
        stages, bufs = [], ("bufA", "bufB")
        for i, (r, ns, off) in enumerate(self.stockham.passes):
            stages.append(f"STAGE({r}, {ns}, {off}, {bufs[i % 2]}, {bufs[(i + 1) % 2]}, S)")
        self._defines = (f"N={self.n}", f"TC={self.tc}", f"G={self.g}", f"NG={self.n // self.g}",
                         f"FINAL={bufs[len(stages) % 2]}")
        self._stages = " ".join(stages)
        self._kernels: dict[tuple, object] = {}

    def _kernel(self, inverse, lmode, smode, transpose_out):
        key = (inverse, lmode, smode, transpose_out)
        if key not in self._kernels:
            defines = self._defines + (f"LM={lmode}", f"SM={smode}", f"TRANSPOSE_OUT={int(transpose_out)}")
            prefix = "".join(radix_defines(r) for r in set(self.stockham.radices))
            self._kernels[key] = get_kernel(self.context, "fft_fused.cl", self.real,
                                            "fused_inv" if inverse else "fused_fwd", defines,
                                            prefix + f"#define STAGES(S) {self._stages}\n")
        return self._kernels[key]

    def run(self, queue, src, dst, batch: int, columns: int, inverse: bool = False, *, tau=None,
            load_filter=None, store_filter=None, accumulate=False, transpose_out=False):
        """src (batch, N, C) planar -> dst, (batch, C, N) if transpose_out; src is kept."""
        lmode = "THRESHOLD" if tau is not None else ("FILTER" if load_filter is not None else "PLAIN")
        smode = "PLAIN" if store_filter is None else ("ACCUMULATE" if accumulate else "FILTER")
        dummy = self.stockham._dummy
        lbuf, loff = load_filter if load_filter is not None else (dummy, 0)
        sbuf, soff = store_filter if store_filter is not None else (dummy, 0)
        groups = -(-columns // self.tc)
        self._kernel(inverse, lmode, smode, transpose_out)(
            queue, (groups * self.tc, self.g, batch), (self.tc, self.g, 1), src, dst, self.stockham.twiddles,
            np.int32(columns), self.real.type(tau or 0.0), lbuf, np.int64(loff), sbuf, np.int64(soff),
        )
        return dst


def fused_tile(device, n: int, itemsize: int) -> int | None:
    """Columns per work-group for a fused length-n FFT on this device, or None (use passes).

    Measured on PoCL's CPU device, the fused kernel is 2-5x slower than the Stockham
    passes (its barriers split every stage into a separate work-item loop over a 1-4k
    work-item group), so the per-device choice is: CPUs use passes, GPUs (on-chip local
    memory) use the fused kernel wherever a tile of columns fits.
    """
    cl = _cl()
    g = max(n // r for r in factorize(n))
    is_cpu = bool(device.type & cl.device_type.CPU)
    tc = 16 if is_cpu else 8
    while tc >= 1:
        fits = 4 * n * tc * itemsize <= device.local_mem_size - (0 if is_cpu else 1024)
        if fits and tc * g <= device.max_work_group_size:
            return tc
        tc //= 2
    return None


def prefers_fused(device) -> bool:
    """Whether the fused one-kernel-per-axis FFT is the default on this device (GPUs)."""
    return not bool(device.type & _cl().device_type.CPU)


@context_cached(maxsize=64)
def fused_plan(context, n: int, dtype) -> FusedAxisFFT | None:
    """Cached :class:`FusedAxisFFT` for the context's device, or None where no tile fits."""
    tc = fused_tile(context.devices[0], n, real_dtype(dtype).itemsize)
    return FusedAxisFFT(context, n, dtype, tc) if tc else None


def transpose_planes(queue, context, dtype, src, dst, planes: int, rows: int, cols: int, *,
                     row_ranges=None, col_ranges=None):
    """Real planes (planes, rows, cols) -> (planes, cols, rows).

    GPUs: a local-memory tile (coalesced reads and writes); CPUs: 32 x 32 blocks of plain
    copies (PoCL runs these 1.5-3x faster than the tile, see ``transpose_block``).
    ``row_ranges`` / ``col_ranges``: (start, count) ranges of source rows / columns to
    transpose, the rest of ``dst`` left as it is (pruned transforms; starts multiples of 16)."""
    tiled = prefers_fused(queue.device)
    kernel = get_kernel(context, "transpose.cl", dtype, "transpose" if tiled else "transpose_block",
                        (f"TILE={TILE}",))
    side = TILE if tiled else BLOCK
    while side * side > queue.device.max_work_group_size:
        side //= 2
    # launches as (axis, start, count) over the (rows, cols) of the source
    if row_ranges is not None:
        spans = [(start, count, 0, cols) for start, count in row_ranges]
    elif col_ranges is not None:
        spans = [(0, rows, start, count) for start, count in col_ranges]
    else:
        spans = [(0, rows, 0, cols)]
    for r0, nr, c0, nc in spans:
        if tiled:  # work-items (c, r): a range's count is rounded up to whole tiles, bounds-checked
            kernel(queue, (-(-nc // side) * side, -(-nr // side) * side, planes), (side, side, 1), src, dst,
                   np.int32(rows), np.int32(cols), global_offset=(c0, r0, 0))
        else:  # work-items (r, c); a group may not reach past the range (its neighbours are not valid)
            lr = (largest_divisor(nr, side) or 1) if row_ranges is not None else side
            lc = (largest_divisor(nc, side) or 1) if col_ranges is not None else side
            kernel(queue, (-(-nr // lr) * lr, -(-nc // lc) * lc, planes), (lr, lc, 1), src, dst,
                   np.int32(rows), np.int32(cols), global_offset=(r0, c0, 0))


def zero_ranges(queue, context, dtype, buf, planes: int, rows: int, cols: int, ranges, axis: int = 0) -> None:
    """Set the rows (``axis=0``) or columns (``axis=1``) in ``ranges`` ((start, count)) of real
    planes (planes, rows, cols) to zero."""
    kernel = get_kernel(context, "transpose.cl", dtype, "zero_block", (f"TILE={TILE}",))
    for start, count in ranges:
        if axis == 0:
            kernel(queue, (cols, count, planes), None, buf, np.int32(rows), np.int32(cols),
                   global_offset=(0, start, 0))
        else:
            kernel(queue, (count, rows, planes), None, buf, np.int32(rows), np.int32(cols),
                   global_offset=(start, 0, 0))


#: granularity of pruned column ranges: whole blocks of 16 columns keep PoCL's work-groups
#: wide enough to vectorise (a range of 3 columns would run as work-groups of 1 or 3)
PRUNE_ALIGN = 16
#: prune a filter's transform only where it keeps at most this fraction of the columns
#: (each range is a launch of its own; near-full supports gain nothing)
PRUNE_MAX_FRACTION = 0.75


class ColumnSupport:
    """The columns of the transposed spectrum layout (W, H) where a filter is nonzero.

    A channel's filter vanishes exactly outside a wedge of omega_t for lfcl's tight frame
    (:mod:`lfcl.tightframe`), so the along-x transforms of the other columns see zeros
    (inverse: the filtered load) or feed zeros (forward: the filtered store) and are
    skipped: same output, fewer transforms.  ``ranges`` are the (start, count) launches,
    rounded out to whole blocks of PRUNE_ALIGN columns, ``skipped`` the rest of the
    ``total`` columns."""

    def __init__(self, ranges: tuple[tuple[int, int], ...], total: int):
        self.ranges = tuple((int(a), int(n)) for a, n in ranges)
        self.total = int(total)
        edges = [0] + [x for a, n in self.ranges for x in (a, a + n)] + [self.total]
        self.skipped = tuple((a, b - a) for a, b in zip(edges[::2], edges[1::2]) if b > a)

    @property
    def columns(self) -> int:
        return sum(count for _, count in self.ranges)


def column_ranges(nonzero: np.ndarray, align: int = PRUNE_ALIGN) -> tuple[tuple[int, int], ...]:
    """(start, count) ranges covering the True entries of a 1-D mask, each range rounded out
    to multiples of ``align`` (clipped to the mask's length) and merged where they touch."""
    n = nonzero.size
    ranges: list[list[int]] = []
    for i in np.flatnonzero(nonzero).tolist():
        lo, hi = (i // align) * align, min(n, (i // align + 1) * align)
        if ranges and lo <= ranges[-1][1]:
            ranges[-1][1] = max(ranges[-1][1], hi)
        else:
            ranges.append([lo, hi])
    return tuple((lo, hi - lo) for lo, hi in ranges)


#: where the planes of a pair transform's spatial side lie: "HW" (rows of W contiguous
#: samples, as the EPIs come) or "WH" (t contiguous: the solver's layout on the Stockham
#: passes, so neither direction needs a transpose)
SPATIAL_LAYOUTS = ("HW", "WH")


class PairFFT2D:
    """2-D complex transforms of planar (P, 2, H, W) arrays = pairs of real (H, W) EPIs.

    forward: (P, 2, H, W) -> spectrum in transposed layout (P, 2, W, H), unnormalised;
    inverse: transposed spectrum -> (P, 2, H, W), unnormalised (a factor H W; callers fold
    1 / (H W) into their filters).  Filters are real planes (W, H) in the spectrum layout.

    ``spatial="WH"``: the spatial planes are (P, 2, W, H) too, so the transform along t runs
    on contiguous lines (LINES passes) and the one along x down columns, with no transpose
    either way: two memory passes fewer per 2-D transform than "HW", which transposes
    between the axes (on PoCL, 8 pairs of 256 x 640: 1.4-1.5 ms against 2.6-2.8 ms for the
    transform along t and its transpose; 512 x 512: 2.8 against 5.4; ``python bench/solver.py
    --transposing`` times the whole solver both ways).  Passes only, on GPUs too (not the fused path).
    """

    def __init__(self, context, shape: Sequence[int], dtype, fused: bool | None = None,
                 max_radix: int | None = None, spatial: str = "HW"):
        if spatial not in SPATIAL_LAYOUTS:
            raise ValueError(f"spatial layout must be one of {SPATIAL_LAYOUTS}, got {spatial!r}")
        self.context = context
        self.spatial = spatial
        self.h, self.w = int(shape[0]), int(shape[1])
        self.real = real_dtype(dtype)
        if max_radix is None:  # the device's default (CPU_MAX_RADIX on CPUs)
            max_radix = 0 if prefers_fused(context.devices[0]) else CPU_MAX_RADIX
        self.max_radix = max_radix
        self.along_t = axis_plan(context, self.h, dtype, max_radix, lines=spatial == "WH")
        self.along_x = axis_plan(context, self.w, dtype, max_radix)
        # one kernel per axis where a tile of columns fits the device's local memory; by
        # default only on GPUs (see fused_tile), fused=True forces it (tests), False never
        self.fused_t: FusedAxisFFT | None = None
        self.fused_x: FusedAxisFFT | None = None
        if fused and spatial == "WH":
            raise ValueError("the fused FFT path takes spatial planes (H, W) only")
        if fused is None:  # "WH" planes always take the passes (on a GPU too: bench/fft.py)
            fused = None if prefers_fused(context.devices[0]) and spatial == "HW" else False
        if fused is not False:
            self.fused_t = fused_plan(context, self.h, dtype)
            self.fused_x = fused_plan(context, self.w, dtype)
        self.fused = self.fused_t is not None and self.fused_x is not None
        if fused and not self.fused:
            raise ValueError(f"no fused FFT tile fits the device's local memory for {self.h} x {self.w}")
        # the Stockham passes the solver drives (thresholded forward, filtered inverse,
        # accumulating last store), all in one program built now
        self.kernels: dict = {}
        if not self.fused:
            t_layout = "LINES" if spatial == "WH" else "COLS"
            variants = (self.along_t.variants(False, ("PLAIN", "THRESHOLD"), layout=t_layout)
                        | self.along_x.variants(False, stores=("PLAIN", "FILTER", "ACCUMULATE"))
                        | self.along_x.variants(True, ("PLAIN", "FILTER"))
                        | self.along_t.variants(True, layout=t_layout))
            self.kernels = stockham_kernels(context, self.real, variants)

    @property
    def plane(self) -> int:
        return self.h * self.w

    def forward(self, queue, x, work, pairs: int, *, out=None, tau=None, store_filter=None, accumulate=False,
                support: ColumnSupport | None = None):
        """x (clobbered) -> spectrum in ``out`` (or in x / work: the buffer is returned).

        ``support`` (with a ``store_filter`` zero outside it): only those spectrum columns
        are transformed along x and stored; the others of ``out`` are left as they were
        (so with ``accumulate`` they keep their sum).  The fused path ignores it."""
        if self.fused_t is not None and self.fused_x is not None:
            self.fused_t.run(queue, x, work, pairs, self.w, tau=tau, transpose_out=True)
            return self.fused_x.run(queue, work, out if out is not None else x, pairs, self.h,
                                    store_filter=store_filter, accumulate=accumulate)
        if self.spatial == "WH":
            r1 = self.along_t.run(queue, x, work, x, pairs, self.w, tau=tau, kernels=self.kernels, layout="LINES")
            other = work if r1 is x else x
            return self.along_x.run(queue, r1, other, r1, pairs, self.h, final=out, store_filter=store_filter,
                                    accumulate=accumulate, kernels=self.kernels,
                                    ranges=support.ranges if support else None)
        r1 = self.along_t.run(queue, x, work, x, pairs, self.w, tau=tau, kernels=self.kernels)
        other = work if r1 is x else x
        transpose_planes(queue, self.context, self.real, r1, other, 2 * pairs, self.h, self.w,
                         row_ranges=support.ranges if support else None)
        return self.along_x.run(queue, other, r1, other, pairs, self.h, final=out,
                                store_filter=store_filter, accumulate=accumulate, kernels=self.kernels,
                                ranges=support.ranges if support else None)

    def inverse(self, queue, spectrum, work_a, work_b, pairs: int, *, load_filter=None,
                support: ColumnSupport | None = None):
        """Spectrum (kept) -> planes in work_a or work_b (returned).

        ``support`` (with a ``load_filter`` zero outside it): only those spectrum columns
        are transformed along x, the others enter the second axis as the zeros they are."""
        if self.fused_t is not None and self.fused_x is not None:
            self.fused_x.run(queue, spectrum, work_a, pairs, self.h, inverse=True, load_filter=load_filter,
                             transpose_out=True)
            return self.fused_t.run(queue, work_a, work_b, pairs, self.w, inverse=True)
        r1 = self.along_x.run(queue, spectrum, work_a, work_b, pairs, self.h, inverse=True, load_filter=load_filter,
                              kernels=self.kernels, ranges=support.ranges if support else None)
        other = work_b if r1 is work_a else work_a
        if self.spatial == "WH":
            if support:  # the skipped columns' transforms are zero
                zero_ranges(queue, self.context, self.real, r1, 2 * pairs, self.w, self.h, support.skipped, axis=1)
            return self.along_t.run(queue, r1, other, r1, pairs, self.w, inverse=True, kernels=self.kernels,
                                    layout="LINES")
        transpose_planes(queue, self.context, self.real, r1, other, 2 * pairs, self.w, self.h,
                         col_ranges=support.ranges if support else None)
        if support:  # the skipped columns' transforms are zero
            zero_ranges(queue, self.context, self.real, other, 2 * pairs, self.h, self.w, support.skipped)
        return self.along_t.run(queue, other, r1, other, pairs, self.w, inverse=True, kernels=self.kernels)


def pair_plan(context, shape, dtype, fused: bool | None = None, max_radix: int | None = None,
              spatial: str = "HW") -> PairFFT2D:
    """Cached :class:`PairFFT2D` per (context, shape, precision, kernel choice, radix limit,
    spatial layout)."""
    return _pair_plan(context, int(shape[0]), int(shape[1]), real_dtype(dtype).str, fused, max_radix, spatial)


@context_cached(maxsize=32)
def _pair_plan(context, h: int, w: int, real: str, fused: bool | None, max_radix: int | None,
               spatial: str) -> PairFFT2D:
    return PairFFT2D(context, (h, w), real, fused, max_radix, spatial)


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


def _complex_2d(z, inverse: bool):
    import pyopencl.array as cla

    queue = z.queue
    _check_fp64(queue, z.dtype)
    cdt = complex_dtype(z.dtype)
    real = real_dtype(cdt)
    batch, h, w = _batch_shape(z.shape)
    zc = (z.astype(cdt) if z.dtype != cdt else z).reshape(batch, h, w)
    ctx = queue.context
    plan = pair_plan(ctx, (h, w), real)
    a = cla.empty(queue, (batch, 2, h, w), real)
    b = cla.empty_like(a)
    get_kernel(ctx, "fft_convert.cl", real, "deinterleave")(queue, (w, h, batch), None, zc.data, a.data)
    if inverse:  # the inverse reads the transposed layout
        transpose_planes(queue, ctx, real, a.data, b.data, 2 * batch, h, w)
        res = plan.inverse(queue, b.data, a.data, b.data, batch)
    else:
        spec = plan.forward(queue, a.data, b.data, batch)
        other = b.data if spec is a.data else a.data
        transpose_planes(queue, ctx, real, spec, other, 2 * batch, w, h)
        res = other
    out = cla.empty(queue, (batch, h, w), cdt)
    scale = 1.0 / (h * w) if inverse else 1.0
    get_kernel(ctx, "fft_convert.cl", real, "interleave")(queue, (w, h, batch), None, res, out.data, real.type(scale))
    return out.reshape(z.shape)


def fft2(z):
    """Complex 2-D FFT over the last two axes of a pyopencl array (unnormalised)."""
    return _complex_2d(z, inverse=False)


def ifft2(z):
    """Complex 2-D inverse FFT over the last two axes, scaled 1 / (H W) like numpy."""
    return _complex_2d(z, inverse=True)


def _padded_pairs(queue, x, real, batch, h, w):
    import pyopencl.array as cla

    pairs = (batch + 1) // 2
    a = cla.zeros(queue, (2 * pairs, h, w), real)
    _cl().enqueue_copy(queue, a.data, x.data, byte_count=batch * h * w * real.itemsize)
    return a, pairs


def rfft2(x):
    """Real-to-complex 2-D FFT over the last two axes: (..., H, W) -> (..., H, W // 2 + 1)."""
    import pyopencl.array as cla

    queue = x.queue
    _check_fp64(queue, x.dtype)
    batch, h, w = _batch_shape(x.shape)
    real = real_dtype(x.dtype)
    xr = (x.astype(real) if x.dtype != real else x).reshape(batch, h, w)
    ctx = queue.context
    a, pairs = _padded_pairs(queue, xr, real, batch, h, w)
    b = cla.empty_like(a)
    spec = pair_plan(ctx, (h, w), real).forward(queue, a.data, b.data, pairs)
    wr = w // 2 + 1
    out = cla.empty(queue, (2 * pairs, h, wr), complex_dtype(real))
    get_kernel(ctx, "fft_convert.cl", real, "pair_split")(queue, (wr, h, pairs), None, spec, out.data, np.int32(h),
                                                          np.int32(w))
    return out[:batch].reshape(tuple(x.shape[:-2]) + (h, wr))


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
    s = (spectrum.astype(cdt) if spectrum.dtype != cdt else spectrum).reshape(batch, h, wr)
    ctx = queue.context
    pairs = (batch + 1) // 2
    padded = cla.zeros(queue, (2 * pairs, h, wr), cdt)
    _cl().enqueue_copy(queue, padded.data, s.data, byte_count=s.nbytes)
    z = cla.empty(queue, (2 * pairs, h, w), real)
    get_kernel(ctx, "fft_convert.cl", real, "pair_join")(queue, (w, h, pairs), None, padded.data, z.data,
                                                         np.int32(h), np.int32(w))
    a = cla.empty_like(z)
    b = cla.empty_like(z)
    res = pair_plan(ctx, (h, w), real).inverse(queue, z.data, a.data, b.data, pairs)
    holder = a if res is a.data else b
    get_kernel(ctx, "fft_convert.cl", real, "scale_real")(queue, (holder.size,), None, holder.data,
                                                          real.type(1.0 / (h * w)))
    return holder[:batch].reshape(tuple(spectrum.shape[:-2]) + (h, w))
