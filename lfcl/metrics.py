"""Quality metrics for synthesised views: PSNR (RGB, stated peak), SSIM, MAE.

PSNR follows the ICME 2018 DSLF challenge: per view, over all colour channels, with peak
255 for 8-bit data, 65535 for 16-bit and 1.0 for float.  SSIM is Wang et al. (2004) with an
11 x 11 Gaussian window (sigma 1.5; narrower on bands under 11 rows), computed per channel on the grey range of the
peak and
averaged.
"""

from __future__ import annotations

import numpy as np

__all__ = ["peak_value", "psnr", "ssim", "mae"]


def peak_value(dtype) -> float:
    """The PSNR peak for a pixel type: 255 (uint8), 65535 (uint16), 1.0 (float)."""
    dtype = np.dtype(dtype)
    if dtype.kind in "ui":
        return float(np.iinfo(dtype).max)
    return 1.0


def _crop(x: np.ndarray, border: int) -> np.ndarray:
    return x[border : x.shape[0] - border, border : x.shape[1] - border] if border else x


def psnr(estimate: np.ndarray, truth: np.ndarray, peak: float | None = None, border: int = 0) -> float:
    """PSNR in dB of one view (H, W[, C]) over all channels; inf when identical."""
    peak = peak_value(truth.dtype) if peak is None else peak
    a = _crop(np.asarray(estimate, dtype=np.float64), border)
    b = _crop(np.asarray(truth, dtype=np.float64), border)
    if a.shape != b.shape:
        raise ValueError(f"shape mismatch {a.shape} vs {b.shape}")
    mse = np.mean((a - b) ** 2)
    return float("inf") if mse == 0 else float(10 * np.log10(peak**2 / mse))


def mae(estimate: np.ndarray, truth: np.ndarray, border: int = 0) -> float:
    """Mean absolute error in pixel units."""
    a = _crop(np.asarray(estimate, dtype=np.float64), border)
    b = _crop(np.asarray(truth, dtype=np.float64), border)
    return float(np.mean(np.abs(a - b)))


def _gaussian_filter(x: np.ndarray, sigma: float = 1.5, radius: int = 5) -> np.ndarray:
    t = np.arange(-radius, radius + 1)
    k = np.exp(-0.5 * (t / sigma) ** 2)
    k /= k.sum()
    # valid-mode separable convolution along the two image axes
    y = sum(k[i] * x[i : x.shape[0] - 2 * radius + i] for i in range(len(k)))
    return sum(k[i] * y[:, i : y.shape[1] - 2 * radius + i] for i in range(len(k)))


def ssim(estimate: np.ndarray, truth: np.ndarray, peak: float | None = None, border: int = 0) -> float:
    """Mean SSIM over the view and its channels."""
    peak = peak_value(truth.dtype) if peak is None else peak
    a = _crop(np.asarray(estimate, dtype=np.float64), border) / peak
    b = _crop(np.asarray(truth, dtype=np.float64), border) / peak
    if a.ndim == 2:
        a, b = a[..., None], b[..., None]
    # the standard 11 x 11 window; narrower (same sigma / radius ratio) on thin bands of rows
    radius = min(5, (min(a.shape[:2]) - 1) // 2)
    if radius < 1:
        raise ValueError(f"SSIM needs views of at least 3 x 3 pixels, got {a.shape[:2]}")
    sigma = 1.5 * radius / 5
    c1, c2 = 0.01**2, 0.03**2

    def filt(x):
        return _gaussian_filter(x, sigma, radius)

    mu_a, mu_b = filt(a), filt(b)
    saa = filt(a * a) - mu_a**2
    sbb = filt(b * b) - mu_b**2
    sab = filt(a * b) - mu_a * mu_b
    s = ((2 * mu_a * mu_b + c1) * (2 * sab + c2)) / ((mu_a**2 + mu_b**2 + c1) * (saa + sbb + c2))
    return float(s.mean())
