"""The EPI shearlet frame of Vagharshakyan, Bregovic and Gotchev, built in NumPy float64.

The construction follows the authors' ``shearlets.m`` (itself after ShearLab 3D): a 9-tap
maximally flat QMF gives the 1-D band-passes of each scale, a McClellan-transformed fan
filter is squeezed per scale with a Lanczos-3 upsampler and sheared row by row on an
upsampled grid.  Only the shears covering slopes in [-1, 0] (disparity 0..1 px per dense
row, content moving toward smaller x) are kept, plus the low-pass channel.

Public entry points:

* :func:`build_frame` -> :class:`Frame` with real spatial analysis (``dec``) and synthesis
  (``rec``) kernels of shape (K, kSize, kSize), centred at ``[kSize // 2, kSize // 2]``.
* :func:`frame_spectra` -> their real-FFT spectra for an EPI of size H x W (the kernels are
  zero-padded centred and circularly shifted so their centre sits at [0, 0]); cached in
  memory and on disk.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from .cache import BoundedMemo, disk_cache, register_clear

__all__ = ["Frame", "FrameSpectra", "build_frame", "frame_spectra", "kernel_size", "MAX_SCALES"]

MAX_SCALES = 6
_FRAME_VERSION = 3  # bump when the construction changes: invalidates disk caches

#: ShearLab's default 1-D QMF: the 9-tap maximally flat low-pass (MATLAB
#: ``design(fdesign.lowpass('N,F3db', 8, 0.5), 'maxflat')``).
MAXFLAT_QMF = np.array(
    [
        0.0104933261758410,
        -0.0263483047033631,
        -0.0517766952966370,
        0.276348304703363,
        0.582566738241592,
        0.276348304703363,
        -0.0517766952966370,
        -0.0263483047033631,
        0.0104933261758410,
    ]
)

_EPS = np.finfo(np.float64).eps  # MATLAB's eps, used by the authors as a guard


def kernel_size(scales: int) -> int:
    """Spatial kernel size of a J-scale frame: 2^(J+3) - 1 (J = 3 -> 63)."""
    return 2 ** (scales + 3) - 1


@dataclass(frozen=True)
class Frame:
    """A J-scale EPI shearlet frame as real spatial kernels.

    ``dec[k]`` analyses, ``rec[k]`` synthesises; both (K, kSize, kSize) float64 with the
    kernel centre at ``[kSize // 2, kSize // 2]``; axis 0 is the view axis t, axis 1 is x.
    ``weights[k]`` is the l2 norm of ``dec[k]`` (the authors' RMS weight), used to scale the
    thresholds.  Channels: scale 1 shears first (k = -2^j .. 0), the low-pass last.
    """

    scales: int
    dec: np.ndarray
    rec: np.ndarray
    weights: np.ndarray

    @property
    def size(self) -> int:
        return self.dec.shape[-1]

    @property
    def channels(self) -> int:
        return self.dec.shape[0]


def _matlab_round(x: np.ndarray) -> np.ndarray:
    """MATLAB's round: half away from zero (numpy rounds half to even)."""
    return np.sign(x) * np.floor(np.abs(x) + 0.5)


def _conv_same(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """MATLAB ``conv(u, v, 'same')``: the central part of the full convolution."""
    full = np.convolve(u, v)
    start = len(v) // 2
    return full[start : start + len(u)]


def _lanczos3(x: np.ndarray) -> np.ndarray:
    """The authors' Lanczos-3 window, including their eps guard at x = 0."""
    return (np.abs(x) < 3) * (np.sin(np.pi * x) * np.sin(np.pi * x / 3) + _EPS) / (
        np.pi**2 * x**2 / 3 + _EPS
    )


def _lanczos_taps(factor: int) -> np.ndarray:
    """Normalised Lanczos-3 interpolation filter for an upsampling factor."""
    taps = _lanczos3(np.arange(-3 * factor, 3 * factor + 1) / factor)
    return taps / taps.sum()


def _upsample_qmf(x: np.ndarray, lowpass: np.ndarray) -> np.ndarray:
    """Next coarser QMF level: insert zeros, convolve with the low-pass (``upsample.m``)."""
    up = np.zeros(2 * len(x) - 1)
    up[::2] = x
    return np.convolve(up, lowpass)


def _mcclellan(b: np.ndarray) -> np.ndarray:
    """McClellan transform of a symmetric odd-length 1-D filter with t = [0 1 0; 1 0 1; 0 1 0]/4.

    H(w1, w2) = sum_n a_n T_n(F(w1, w2)), with F the response of t and T_n the Chebyshev
    polynomials, evaluated as 2-D convolutions (equal to MATLAB's ``ftrans2``).
    """
    n = (len(b) - 1) // 2
    centre = b[n]
    a = np.concatenate([[centre], 2 * b[n + 1 :]])
    t = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 1.0], [0.0, 1.0, 0.0]]) / 4
    size = 2 * n + 1

    def embed(p: np.ndarray) -> np.ndarray:
        out = np.zeros((size, size))
        o = (size - p.shape[0]) // 2
        out[o : o + p.shape[0], o : o + p.shape[1]] = p
        return out

    def conv2(x: np.ndarray, k: np.ndarray) -> np.ndarray:
        out = np.zeros((x.shape[0] + 2, x.shape[1] + 2))
        for i in range(3):
            for j in range(3):
                if k[i, j] != 0:
                    out[i : i + x.shape[0], j : j + x.shape[1]] += k[i, j] * x
        return out

    p_prev = np.ones((1, 1))
    p_cur = t.copy()
    h = a[0] * embed(p_prev) + a[1] * embed(p_cur)
    for k in range(2, n + 1):
        p_next = 2 * conv2(p_cur, t)
        o = (p_next.shape[0] - p_prev.shape[0]) // 2
        p_next[o : o + p_prev.shape[0], o : o + p_prev.shape[1]] -= p_prev
        h += a[k] * embed(p_next)
        p_prev, p_cur = p_cur, p_next
    return h


def _directional_filter() -> np.ndarray:
    """The fan filter: McClellan-transformed QMF modulated by (-1)^(col - ceil(ncols/2))."""
    h = _mcclellan(MAXFLAT_QMF)
    cols = np.arange(1, h.shape[1] + 1)
    return h * (-1.0) ** (cols - int(np.ceil(h.shape[1] / 2)))


def _scale_freq(x: np.ndarray, factor: int) -> np.ndarray:
    """Squeeze the frequency response of each column by ``factor`` (``scaleFreq.m``)."""
    if factor == 1:
        return x
    taps = _lanczos_taps(factor)
    n = x.shape[0]
    length = n + (n - 1) * (factor - 1) + len(taps) - 1
    y = np.zeros((length, x.shape[1]))
    idx = len(taps) // 2 + np.arange(0, factor * n, factor)
    for k in range(x.shape[1]):
        up = np.zeros(length)
        up[idx] = x[:, k]
        y[:, k] = _conv_same(up, taps)
    return y


def _crop_edges(x: np.ndarray, size: int) -> np.ndarray:
    """Centre-crop both axes to at most ``size`` (``cropedges.m``)."""
    half = size // 2
    if x.shape[0] > size:
        c = (x.shape[0] + 1) // 2 - 1
        x = x[c - half : c + half + 1, :]
    if x.shape[1] > size:
        c = (x.shape[1] + 1) // 2 - 1
        x = x[:, c - half : c + half + 1]
    return x


def _integer_shift(x: np.ndarray, shift: int) -> np.ndarray:
    """Shift a 1-D array by an integer, zero fill, same length (``integershift.m``)."""
    y = np.zeros_like(x)
    if shift >= 0:
        y[shift:] = x[: len(x) - shift]
    else:
        y[: len(x) + shift] = x[-shift:]
    return y


def _shear_row(row: np.ndarray, numers: np.ndarray, denom: int, scaling: int) -> np.ndarray:
    """Shift one row by scaling * numers / denom on a denom-times upsampled grid.

    Returns (len(numers), len(row) + 2 |scaling|) (``spreadupsample.m``).
    """
    shifts = numers * scaling
    big = _matlab_round(shifts / denom).astype(int)
    small = (shifts - big * denom).astype(int)
    out_len = len(row) + 2 * abs(scaling)
    y = np.zeros((len(numers), out_len))
    taps = _lanczos_taps(denom)
    up = np.zeros((len(row) - 1) * denom + 1 + len(taps))
    idx = len(taps) // 2 + denom // 2 + np.arange(0, len(row) * denom, denom)
    up[idx] = row
    up = _conv_same(up, taps)
    half = len(row) // 2
    centre = (out_len + 1) // 2 - 1
    for k in range(len(numers)):
        shifted = _conv_same(_integer_shift(up, small[k]), taps) * denom
        t = np.zeros(out_len)
        t[centre - half : centre + half + 1] = shifted[idx]
        y[k] = _integer_shift(t, big[k])
    return y


def _centred_fft2(x: np.ndarray) -> np.ndarray:
    """fftshift(fft2(ifftshift(x))) over the first two axes."""
    return np.fft.fftshift(np.fft.fft2(np.fft.ifftshift(x, axes=(0, 1)), axes=(0, 1)), axes=(0, 1))


def _build_frequency_system(scales: int):
    """Centred frequency responses (size, size, K), dual system, and RMS weights."""
    size = kernel_size(scales)
    rows = cols = size
    h = MAXFLAT_QMF
    g = -((-1.0) ** np.arange(1, len(h) + 1)) * h

    # QMF levels, finest last: each coarser level is the next finer one upsampled (upsample.m)
    qmf_low, qmf_high = [h], [g]
    for _ in range(scales - 1):
        qmf_low.insert(0, _upsample_qmf(qmf_low[0], h))
        qmf_high.insert(0, _upsample_qmf(qmf_high[0], h))

    bandpass = np.zeros((rows, cols, scales), dtype=complex)
    for j in range(scales):
        hp = qmf_high[j]
        start = (cols - len(hp)) // 2
        temp = np.zeros((rows, cols))
        temp[rows // 2, start : start + len(hp)] = hp
        bandpass[:, :, j] = _centred_fft2(temp)

    lp = qmf_low[0]
    pad = (rows - len(lp)) // 2
    lowpass = _centred_fft2(np.pad(np.outer(lp, lp), pad))

    fan = _directional_filter()
    shear_sets = []
    for j in range(1, scales + 1):
        dfup = _scale_freq(fan, 2 * 2 ** (scales - j) * 2**j)
        dfup = _scale_freq(dfup.T, 2 ** (scales - j)).T
        dfup = _crop_edges(dfup, size)
        nrows, ncols = dfup.shape
        max_shear = 2**j
        numers = np.arange(-max_shear, max_shear + 1)
        width = ncols + (nrows // 2) * 2
        sheared = np.zeros((nrows, width, 2 * max_shear + 1))
        centre = (width + 1) // 2 - 1
        for r in range(nrows):
            rowsh = _shear_row(dfup[r], numers, max_shear, r + 1 - (nrows + 1) // 2).T
            half = rowsh.shape[0] // 2
            sheared[r, centre - half : centre + half + 1, :] = rowsh
        pr = max((rows - sheared.shape[0]) // 2, 0)
        pc = max((cols - sheared.shape[1]) // 2, 0)
        sheared = np.pad(sheared, ((pr, pr), (pc, pc), (0, 0)))
        r0 = max(sheared.shape[0] - rows, 0) // 2
        c0 = max(sheared.shape[1] - cols, 0) // 2
        sheared = sheared[r0 : r0 + rows, c0 : c0 + cols, :]
        shear_sets.append(_centred_fft2(sheared))

    count = sum(2**j + 1 for j in range(1, scales + 1)) + 1
    shearlets = np.zeros((rows, cols, count), dtype=complex)
    dfw = np.zeros((rows, cols))
    k = 0
    for j in range(scales):
        filters = shear_sets[j]
        nshear = filters.shape[2]
        for s in range(nshear):
            sl = filters[:, :, s] * np.conj(bandpass[:, :, j])
            if s < (nshear + 1) // 2:
                shearlets[:, :, k] = sl
                k += 1
            if s == 0 or s == nshear - 1:
                dfw += np.abs(sl) ** 2
            else:
                dfw += np.abs(sl) ** 2 + np.abs(sl.T) ** 2
    shearlets[:, :, -1] = lowpass
    dfw += np.abs(lowpass) ** 2
    dual = shearlets / (dfw[:, :, None] + _EPS)
    rms = np.sqrt(np.sum(np.abs(shearlets) ** 2, axis=(0, 1))) / np.sqrt(rows * cols)
    return shearlets, dual, rms


def _to_spatial(freq: np.ndarray) -> np.ndarray:
    """Centred frequency response (size, size, K) -> centred real kernels (K, size, size)."""
    spatial = np.fft.fftshift(
        np.fft.ifft2(np.fft.ifftshift(freq, axes=(0, 1)), axes=(0, 1)), axes=(0, 1)
    )
    return np.ascontiguousarray(np.moveaxis(spatial.real, 2, 0))


@functools.cache  # at most MAX_SCALES entries
def build_frame(scales: int) -> Frame:
    """Build (or load from the disk cache) the J-scale EPI shearlet frame, J = 1..6."""
    if not isinstance(scales, (int, np.integer)) or not 1 <= scales <= MAX_SCALES:
        raise ValueError(f"scales must be an integer in 1..{MAX_SCALES}, got {scales!r}")
    scales = int(scales)

    def builder():
        freq, dual, rms = _build_frequency_system(scales)
        return {"dec": _to_spatial(freq), "rec": _to_spatial(dual), "weights": rms}

    # the spatial kernels are cached on disk (J = 5 / 6 take 2.7 / 27 s to build; 71 / 556 MB raw:
    # float64 does not compress, compressed files took as long to read as the spectra to compute)
    arrays = disk_cache.load_or_build(f"frame_J{scales}_v{_FRAME_VERSION}.npz", builder)
    for a in arrays.values():
        a.setflags(write=False)
    return Frame(scales, arrays["dec"], arrays["rec"], arrays["weights"])


@dataclass(frozen=True)
class FrameSpectra:
    """Real-FFT spectra of a frame at an EPI size: (K, H, W // 2 + 1), real (the kernels are even).

    ``thresholds_scale[k]`` = w_k * kSize / sqrt(H W): the factor by which the threshold
    level lambda is multiplied for channel k (Gao's normalisation for a padded EPI).
    """

    scales: int
    shape: tuple[int, int]
    dec: np.ndarray
    rec: np.ndarray
    thresholds_scale: np.ndarray
    stabilised: bool = True
    name: str = "authors"  # which construction and parameters: part of every cache key

    @property
    def channels(self) -> int:
        return self.dec.shape[0]

    @property
    def key(self) -> tuple:
        """Identifies the spectra: (name, J, H, W, stabilised)."""
        return (self.name, self.scales, tuple(self.shape), self.stabilised)


def _padded_spectra(kernels: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    h, w = shape
    k = kernels.shape[-1]
    if k > h or k > w:
        raise ValueError(f"EPI size {h}x{w} is smaller than the frame's kernels ({k}x{k})")
    canvas = np.zeros((kernels.shape[0], h, w))
    r0, c0 = h // 2 - k // 2, w // 2 - k // 2
    canvas[:, r0 : r0 + k, c0 : c0 + k] = kernels
    spectra = np.fft.rfft2(np.fft.ifftshift(canvas, axes=(1, 2)))
    return np.ascontiguousarray(spectra.real)


def stabilised_dual(dec: np.ndarray, rec: np.ndarray) -> np.ndarray:
    """Scale the synthesis spectra down where the partition sum_k dec_k rec_k exceeds 1.

    The authors' dual is exact on the kSize x kSize grid, but zero-padded to an EPI size
    its partition of unity overshoots to 1.2 - 1.35 at some frequencies (where the
    denominator of the dual was tiny).  Iterated with low thresholds, S* S then amplifies
    those frequencies geometrically and IHT / DORE diverge after a few hundred iterations
    (tests/test_extremes.py).  Capping the partition at 1 there makes S* S non-expansive
    and leaves the wedge, where it is ~1, untouched.
    """
    partition = np.einsum("khw,khw->hw", dec, rec)
    return rec * np.where(partition > 1.0, 1.0 / np.maximum(partition, 1e-30), 1.0)[None]


_SPECTRA = BoundedMemo(max_bytes=int(1.5e9))  # a J = 6 system at 576 x 625 alone is 575 MB
register_clear(_SPECTRA.clear)
register_clear(build_frame.cache_clear)


def frame_spectra(scales: int, shape: tuple[int, int], stabilised: bool = True) -> FrameSpectra:
    """Spectra of the J-scale frame zero-padded (centred) to an EPI of size H x W, float64.

    The synthesis spectra are stabilised (:func:`stabilised_dual`) unless ``stabilised`` is
    False (the authors' dual as is, for reproducing the published pipeline).  Kept in memory
    (least recently used first out, 1.5 GB in all), never on disk: computing them takes
    0.6 / 3.2 / 8.4 s for J = 4 / 5 / 6 at typical EPI sizes, reading them back raw 0.03 /
    0.25 / 0.64 s but at 55 / 226 / 575 MB a file (measured), which is what filled the old
    unbounded cache."""
    h, w = int(shape[0]), int(shape[1])

    def build() -> dict[str, np.ndarray]:
        frame = build_frame(scales)
        dec = _padded_spectra(frame.dec, (h, w))
        rec = _padded_spectra(frame.rec, (h, w))
        arrays = {"dec": dec, "rec": rec, "rec_stabilised": stabilised_dual(dec, rec)}
        for a in arrays.values():
            a.setflags(write=False)
        return arrays

    arrays = _SPECTRA.get((int(scales), h, w), build)
    frame = build_frame(scales)
    scale = frame.weights * frame.size / np.sqrt(h * w)
    rec = arrays["rec_stabilised"] if stabilised else arrays["rec"]
    return FrameSpectra(scales, (h, w), arrays["dec"], rec, scale, bool(stabilised))
