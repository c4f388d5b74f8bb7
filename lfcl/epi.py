"""From a row of views to padded, pre-sheared EPIs and back.

Geometry (METHOD sections 1-2).  View i of n is placed on dense row i * D of an EPI with
(n - 1) D + 1 dense rows; D, the number of dense rows per gap between captured views, is
the smallest multiple of the rate R that makes the sheared disparity at most 1 px per
dense row.  Each captured view is pre-sheared by i * dmin (content at x moves to
x + i * dmin) so that every disparity lies in [0, drange]; the frame then only needs to
cover [0, 1] px per dense row.  After the solve, dense row r is post-sheared by
-r * dmin / D and the captured views are pasted back unchanged.

Sub-pixel shears use cubic (Keys, a = -1/2) interpolation with edge replication; the EPI
is zero-padded in t (unknown rows) and edge-replicated in x to sizes of the form
2^a 3^b 5^c, large enough that circular convolution with the frame does not wrap.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .shearlets import MAX_SCALES, kernel_size

__all__ = [
    "EPIPlan",
    "plan_epis",
    "smooth_size",
    "sample_rows",
    "DisparityRangeError",
]

SHEAR_METHODS = ("lanczos6", "lanczos4", "lanczos3", "cubic", "linear", "nearest")


class DisparityRangeError(ValueError):
    """The disparity range cannot be represented with the allowed frames."""


def smooth_size(n: int, kind: str = "smooth") -> int:
    """Smallest FFT-friendly size >= n: 2^a 3^b 5^c ("smooth") or a power of two ("pow2")."""
    n = max(int(n), 1)
    if kind == "pow2":
        return 1 << (n - 1).bit_length()
    if kind != "smooth":
        raise ValueError(f"fft size kind must be 'smooth' or 'pow2', got {kind!r}")
    best = 1 << (n - 1).bit_length()
    p5 = 1
    while p5 < best:
        p35 = p5
        while p35 < best:
            m = p35
            while m < n:
                m *= 2
            best = min(best, m)
            p35 *= 3
        p5 *= 5
    return best


@dataclass(frozen=True)
class EPIPlan:
    """Everything fixed by the scene's geometry: frame, dense spacing, padded EPI size, shears."""

    n_views: int
    width: int
    rate: int
    dmin: float
    dmax: float
    dense_step: int  # D: dense rows per gap between captured views
    scales: int  # J
    epi_height: int  # H of the padded EPI (FFT size along t)
    epi_width: int  # W of the padded EPI (FFT size along x)
    top: int  # padded row index of dense row 0
    left: float  # canvas x of image x = 0 in the unsheared view 0
    shear: str = "cubic"

    @property
    def kernel_size(self) -> int:
        return kernel_size(self.scales)

    @property
    def dense_rows(self) -> int:
        return (self.n_views - 1) * self.dense_step + 1

    @property
    def output_views(self) -> int:
        return (self.n_views - 1) * self.rate + 1

    @property
    def output_rows(self) -> np.ndarray:
        """Dense row index of each output view."""
        return np.arange(self.output_views) * (self.dense_step // self.rate)

    @property
    def known_rows(self) -> np.ndarray:
        """Padded row index of each captured view."""
        return self.top + np.arange(self.n_views) * self.dense_step

    @property
    def disparity_per_dense_row(self) -> float:
        return (self.dmax - self.dmin) / self.dense_step

    def mask(self, dtype=np.float32) -> np.ndarray:
        """Known-pixel mask of the padded EPI, (H, W)."""
        m = np.zeros((self.epi_height, self.epi_width), dtype=dtype)
        m[self.known_rows] = 1
        return m

    def pre_shear_positions(self) -> np.ndarray:
        """(n, W_epi) source x in view i for every canvas column: u - left - i * dmin."""
        u = np.arange(self.epi_width, dtype=np.float64)
        i = np.arange(self.n_views, dtype=np.float64)[:, None]
        return u[None, :] - self.left - i * self.dmin

    def dense_shear_positions(self) -> np.ndarray:
        """(dense rows, W_epi) source x in dense row r for every canvas column: u - left - r dmin / D
        (the pre-shear of a render of every dense row, e.g. a guide)."""
        u = np.arange(self.epi_width, dtype=np.float64)
        r = np.arange(self.dense_rows, dtype=np.float64)[:, None]
        return u[None, :] - self.left - r * self.dmin / self.dense_step

    def post_shear_positions(self) -> np.ndarray:
        """(M, width) canvas column for every output pixel x: x + left + r * dmin / D."""
        x = np.arange(self.width, dtype=np.float64)
        r = self.output_rows.astype(np.float64)[:, None]
        return x[None, :] + self.left + r * self.dmin / self.dense_step

    def describe(self) -> dict:
        d = asdict(self)
        d.update(kernel_size=self.kernel_size, dense_rows=self.dense_rows)
        return d


def plan_epis(
    n_views: int,
    width: int,
    rate: int,
    dmin: float,
    dmax: float,
    *,
    scales: int | None = None,
    dense_step: int | None = None,
    fft_size: str = "smooth",
    min_height: int | None = None,
    min_width: int | None = None,
    shear: str = "cubic",
) -> EPIPlan:
    """Choose the smallest frame, dense spacing and padded EPI size the scene needs.

    dmin, dmax: disparity range in px between consecutive captured views (HCI sign).
    ``scales`` / ``dense_step`` override the automatic choice (checked for validity);
    ``min_height`` forces a taller EPI (CycleST pads to 256 rows), ``min_width`` a wider one
    (windows along x of one J share one EPI size: :mod:`lfcl.windowframes`).
    """
    if int(n_views) < 2:
        raise ValueError(f"need at least 2 views, got {n_views}")
    if int(rate) != rate or rate < 1:
        raise ValueError(f"rate must be an integer >= 1, got {rate!r}")
    if not (math.isfinite(dmin) and math.isfinite(dmax)):
        raise DisparityRangeError(f"disparity range must be finite, got {dmin} .. {dmax}")
    if dmax < dmin:
        raise DisparityRangeError(
            f"disparity range is reversed: dmin {dmin} > dmax {dmax}; pass DMIN DMAX with DMIN <= DMAX"
        )
    if shear not in SHEAR_METHODS:
        raise ValueError(f"shear must be one of {SHEAR_METHODS}, got {shear!r}")
    rate = int(rate)
    drange = dmax - dmin
    limit_step = 2**MAX_SCALES
    if dense_step is None:
        dense_step = rate * max(1, math.ceil(drange / rate - 1e-9))
    else:
        dense_step = int(dense_step)
        if dense_step % rate:
            raise ValueError(f"dense_step {dense_step} must be a multiple of the rate {rate}")
        if drange > dense_step * (1 + 1e-9):
            raise DisparityRangeError(
                f"disparity range {drange:.3g} px between views needs at least {math.ceil(drange)}"
                f" dense rows per gap; dense_step {dense_step} gives more than 1 px per dense row"
            )
    need_scales = max(1, math.ceil(math.log2(dense_step) - 1e-9))
    if need_scales > MAX_SCALES:
        raise DisparityRangeError(
            f"disparity range {drange:.3g} px between input views needs {dense_step} dense rows per "
            f"gap and {need_scales} frame scales; at most {MAX_SCALES} scales ({limit_step} px) are "
            "supported: use more input views or downsample the images"
        )
    if scales is None:
        scales = need_scales
    elif not 1 <= scales <= MAX_SCALES:
        raise ValueError(f"scales must be in 1..{MAX_SCALES}, got {scales}")
    elif 2**scales < dense_step:
        raise DisparityRangeError(
            f"a {scales}-scale frame covers at most {2**scales} dense rows per gap but the disparity"
            f" range {drange:.3g} px at rate {rate} needs {dense_step}: use scales >= {need_scales}"
        )
    ksize = kernel_size(scales)
    dense_rows = (n_views - 1) * dense_step + 1
    height = max(dense_rows + ksize - 1, min_height or 0)
    epi_height = smooth_size(height, fft_size)
    top = (epi_height - dense_rows) // 2
    span = abs(dmin) * (n_views - 1)
    needed = max(width + math.ceil(span) + ksize - 1, min_width or 0)
    epi_width = smooth_size(needed, fft_size)
    # centre the union of the sheared views in the canvas
    lo = min(0.0, (n_views - 1) * dmin)
    hi = width + max(0.0, (n_views - 1) * dmin)
    left = math.floor((epi_width - (hi - lo)) / 2) - lo
    return EPIPlan(
        n_views=int(n_views),
        width=int(width),
        rate=rate,
        dmin=float(dmin),
        dmax=float(dmax),
        dense_step=dense_step,
        scales=int(scales),
        epi_height=epi_height,
        epi_width=epi_width,
        top=top,
        left=float(left),
        shear=shear,
    )


def _cubic_weights(t: np.ndarray) -> list[np.ndarray]:
    """Keys cubic convolution weights (a = -1/2) for taps at -1, 0, 1, 2 from the floor."""
    t2, t3 = t * t, t * t * t
    return [
        -0.5 * t3 + t2 - 0.5 * t,
        1.5 * t3 - 2.5 * t2 + 1.0,
        -1.5 * t3 + 2.0 * t2 + 0.5 * t,
        0.5 * t3 - 0.5 * t2,
    ]


def _lanczos_weights(t: np.ndarray, a: int) -> tuple[tuple[int, ...], list[np.ndarray]]:
    """Lanczos-a (windowed sinc) weights for taps -a + 1 .. a from the floor, normalised to sum 1."""
    taps = tuple(range(-a + 1, a + 1))
    weights = [np.sinc(t - k) * np.sinc((t - k) / a) for k in taps]
    total = sum(weights)
    return taps, [w / total for w in weights]


def sample_rows(rows: np.ndarray, positions: np.ndarray, method: str = "cubic") -> np.ndarray:
    """Resample rows at fractional positions with edge replication.

    rows: (..., n, W_in); positions: (n, W_out) source coordinates for row i.
    Returns (..., n, W_out) in the dtype of ``rows``.
    """
    n, w_in = rows.shape[-2:]
    if positions.shape[0] != n:
        raise ValueError(f"{positions.shape[0]} position rows for {n} data rows")
    row_idx = np.arange(n)[:, None]
    if method == "nearest":
        # MATLAB-style rounding (half away from zero), as in the published pipeline
        idx = np.clip(np.sign(positions) * np.floor(np.abs(positions) + 0.5), 0, w_in - 1).astype(np.intp)
        return rows[..., row_idx, idx]
    base = np.floor(positions)
    frac = (positions - base).astype(rows.dtype)
    base = base.astype(np.intp)
    if method == "linear":
        i0 = np.clip(base, 0, w_in - 1)
        i1 = np.clip(base + 1, 0, w_in - 1)
        return rows[..., row_idx, i0] * (1 - frac) + rows[..., row_idx, i1] * frac
    if method.startswith("lanczos"):
        taps, weights = _lanczos_weights(frac, int(method[len("lanczos"):]))
    elif method == "cubic":
        taps, weights = (-1, 0, 1, 2), _cubic_weights(frac)
    else:
        raise ValueError(f"unknown interpolation {method!r}")
    out = rows[..., row_idx, np.clip(base + taps[0], 0, w_in - 1)] * weights[0]
    for tap, weight in zip(taps[1:], weights[1:]):
        out += rows[..., row_idx, np.clip(base + tap, 0, w_in - 1)] * weight
    return out
