"""NumPy reference solver: sparse EPI inpainting by iterative hard thresholding.

Solves, for a batch of EPIs with known-row mask M and data g = M y (y normalised to [0, 1]),

    f_{n+1} = S* T_{lambda_n} S (f_n + alpha M (g - f_n))

with S the shearlet analysis (all channels, low-pass included), T hard thresholding at
tau_k = lambda_n * w_k * kSize / sqrt(H W) and S* the synthesis, whose sum over channels is
taken in the frequency domain.  ``method="dore"`` adds the double over-relaxation of Gao et
al. (JSTSP 2017); ``method="iht"`` is the plain ICIP 2015 iteration.

Everything uses real FFTs (the filter spectra are real and even, so coefficient planes are
real) and streams over the channels: memory per EPI is O(H W) whatever K is.  This module
is the numerical reference the OpenCL engine is tested against, so it stays plain.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .shearlets import FrameSpectra

__all__ = ["SolverOptions", "threshold_levels", "solve", "guided_data", "DORE_EPS"]

#: Guard added to the DORE denominators (Gao's solver divides without one; an all-known or
#: converged EPI would give 0 / 0).
DORE_EPS = 1e-6


@dataclass(frozen=True)
class SolverOptions:
    """Parameters of the sparse-inpainting iteration (defaults: Gao's DORE-30)."""

    method: str = "dore"
    iterations: int = 30
    lambda_max: float = 2.0
    lambda_min: float = 0.02
    schedule: str = "linear"
    alpha: float | None = None  # relaxation of the data step; None: 2 (DORE) or 1 (IHT)
    tolerance: float = 0.0  # stop early when the relative change of f stays below this (0: never), see StopRule
    init: str = "interp"  # first estimate: "interp" (along t) or "lowpass" (Gao's)

    def __post_init__(self):
        if self.method not in ("dore", "iht"):
            raise ValueError(f"method must be 'dore' or 'iht', got {self.method!r}")
        if self.schedule not in ("linear", "exponential"):
            raise ValueError(f"schedule must be 'linear' or 'exponential', got {self.schedule!r}")
        if int(self.iterations) < 1:
            raise ValueError(f"iterations must be >= 1, got {self.iterations}")
        if not (self.lambda_max > 0 and self.lambda_min > 0):
            raise ValueError("threshold levels lambda_max and lambda_min must be positive")
        if self.init not in ("interp", "lowpass"):
            raise ValueError(f"init must be 'interp' or 'lowpass', got {self.init!r}")

    @property
    def relaxation(self) -> float:
        if self.alpha is not None:
            return float(self.alpha)
        return 2.0 if self.method == "dore" else 1.0


def threshold_levels(options: SolverOptions) -> np.ndarray:
    """The threshold level lambda of each iteration (float64)."""
    n = int(options.iterations)
    if options.schedule == "linear":
        return np.linspace(options.lambda_max, options.lambda_min, n)
    return np.geomspace(options.lambda_max, options.lambda_min, n)


def interpolated_start(g: np.ndarray, known_rows: np.ndarray) -> np.ndarray:
    """First estimate: linear interpolation along t between the known rows, and the nearest
    known row beyond the first and last (in the pre-sheared EPI: along disparity dmin).

    Gao's solver starts from the low-pass part of the data, in which the EPI lines end
    abruptly at the first and last view; the gaps next to the ends then come out ~3x worse
    than the inner ones.  Starting from the interpolation removes most of that end effect
    (a static texture: 0.012 -> 0.009 mean error at the ends; Lytro 2067 x2: +0.6 dB).
    """
    rows = np.asarray(known_rows)
    if len(rows) == 1:
        return np.repeat(g[:, rows[:1]], g.shape[-2], axis=1)
    t = np.arange(g.shape[-2])
    upper = np.clip(np.searchsorted(rows, t, side="right"), 1, len(rows) - 1)
    a, b = rows[upper - 1], rows[upper]
    w = np.clip((t - a) / (b - a), 0.0, 1.0).astype(g.dtype)[None, :, None]
    return (1 - w) * g[:, a] + w * g[:, b]


class StopRule:
    """The optional early stop: the relative change ||f_new - f|| / ||f_new|| of every EPI
    below ``tolerance`` for ``patience`` consecutive iterations, checked only in the second
    half of the threshold schedule.

    Why not from the start: while the threshold is still high the estimate hardly moves
    (nearly every coefficient is cut), so a plain "change below tolerance" rule stopped
    Backgammon x4 after a few iterations at 28 dB instead of 37.9 (bench/tradeoff.py).
    """

    patience = 3

    def __init__(self, tolerance: float, iterations: int):
        self.tolerance = float(tolerance)
        self.first = int(iterations) // 2
        self.below = 0

    @property
    def active(self) -> bool:
        return self.tolerance > 0

    def wants_change(self, i: int) -> bool:
        """Whether iteration i's change needs computing (saves a reduction otherwise)."""
        return self.active and i >= self.first

    def update(self, i: int, change: np.ndarray) -> bool:
        """Record iteration i's per-EPI change; True when the solve should stop."""
        if not self.wants_change(i):
            return False
        self.below = self.below + 1 if bool(np.all(change < self.tolerance)) else 0
        return self.below >= self.patience


def _dtypes(precision: str):
    if precision == "float32":
        return np.float32, np.complex64
    if precision == "float64":
        return np.float64, np.complex128
    raise ValueError(f"precision must be 'float32' or 'float64', got {precision!r}")


def _batch_dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per-EPI inner product over the last two axes, accumulated in float64."""
    return np.einsum("bij,bij->b", a, b, dtype=np.float64)


class _Transform:
    """Shearlet analysis -> thresholding -> synthesis at one EPI size, streaming over channels.

    ``fft`` is any module-like object with ``rfft2(x)`` and ``irfft2(X, s=)`` (numpy.fft by
    default; the benchmarks pass scipy.fft or pyFFTW's numpy interface).
    """

    def __init__(self, spectra: FrameSpectra, precision: str, fft=None):
        real, _ = _dtypes(precision)
        self.shape = spectra.shape
        self.dec = spectra.dec.astype(real)
        self.rec = spectra.rec.astype(real)
        self.scale = spectra.thresholds_scale
        self.real = real
        self.fft = fft if fft is not None else np.fft

    def _rfft(self, x):
        return self.fft.rfft2(x)

    def _irfft(self, x):
        return self.fft.irfft2(x, s=self.shape).astype(self.real, copy=False)

    def lowpass(self, x: np.ndarray) -> np.ndarray:
        """Analysis and synthesis with the low-pass channel only."""
        return self._irfft(self._rfft(x) * (self.dec[-1] * self.rec[-1]))

    def threshold_step(self, x: np.ndarray, level: float) -> np.ndarray:
        spectrum = self._rfft(x)
        acc = np.zeros_like(spectrum)
        for k in range(self.dec.shape[0]):
            coeffs = self._irfft(spectrum * self.dec[k])
            tau = self.real(level * self.scale[k])
            coeffs[np.abs(coeffs) <= tau] = 0
            acc += self._rfft(coeffs) * self.rec[k]
        return self._irfft(acc)


def solve(
    data: np.ndarray,
    mask: np.ndarray,
    spectra: FrameSpectra,
    options: SolverOptions = SolverOptions(),
    *,
    precision: str = "float32",
    callback: Callable[[int, np.ndarray], None] | None = None,
    fft=None,
    guide: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """Inpaint a batch of EPIs.

    data: (B, H, W) with the known pixels set and the others 0; mask: (H, W) or (B, H, W),
    1 where known.  Returns the reconstruction (B, H, W) in ``precision``.
    ``callback(i, f)`` is called after each iteration (used by tests and benchmarks);
    ``fft`` replaces numpy.fft (see :class:`_Transform`).
    ``guide=(values, weights)``, both (B, H, W): a render of every pixel (e.g. DIBR, see
    :mod:`lfcl.guide`) that is the first estimate and, where ``weights`` > 0, a soft
    observation: the data step pulls unknown pixels toward ``values`` with that weight
    (known pixels keep weight 1 and their data).  The DORE step sizes use the known pixels only.
    """
    real, _ = _dtypes(precision)
    g = np.asarray(data, dtype=real)
    if g.ndim == 2:
        g = g[None]
    if g.shape[-2:] != tuple(spectra.shape):
        raise ValueError(f"EPI shape {g.shape[-2:]} does not match the spectra {spectra.shape}")
    m = np.broadcast_to(np.asarray(mask, dtype=real), g.shape)
    g = g * m
    transform = _Transform(spectra, precision, fft)
    alpha = real(options.relaxation)
    levels = threshold_levels(options)
    weight, target = m, g  # the data step's per-pixel weight and target
    if guide is not None:
        weight, target = guided_data(g, m, guide[0], guide[1])

    if guide is not None:
        f = target.copy()
    elif options.init == "lowpass":
        f = transform.lowpass(g)
    else:
        known = np.nonzero(np.asarray(mask).reshape(-1, *g.shape[-2:])[0, :, 0])[0]
        f = interpolated_start(g, known)
    f_prev1 = f.copy()
    f_prev2 = f.copy()
    stop = StopRule(options.tolerance, len(levels))
    for i, level in enumerate(levels):
        x = f + alpha * weight * (target - f)
        f_hat = transform.threshold_step(x, level)
        if options.method == "dore":
            f_new = _dore(f_hat, f_prev1, f_prev2, g, m)
            f_prev2, f_prev1 = f_prev1, f
        else:
            f_new = f_hat
        converged = False
        if stop.wants_change(i):
            change = np.sqrt(_batch_dot(f_new - f, f_new - f) / np.maximum(_batch_dot(f_new, f_new), 1e-30))
            converged = stop.update(i, change)
        f = f_new
        if callback is not None:
            callback(i, f)
        if converged:
            break
    return f


def guided_data(g: np.ndarray, m: np.ndarray, values: np.ndarray, weights: np.ndarray):
    """(weight, target) planes of the guided data step: known pixels weight 1 and their
    data, the others the guide's weight (clipped to [0, 1]) and value."""
    real = g.dtype
    values = np.asarray(values, dtype=real)
    w = np.clip(np.asarray(weights, dtype=real), 0, 1)
    if values.shape != g.shape or w.shape != g.shape:
        raise ValueError(f"guide planes {values.shape}, {w.shape} do not match the EPIs {g.shape}")
    weight = m + (1 - m) * w
    target = m * g + (1 - m) * values
    return weight.astype(real), target.astype(real)


def _relaxation_step(f_a: np.ndarray, f_b: np.ndarray, g: np.ndarray, m: np.ndarray) -> np.ndarray:
    """f_a + beta (f_a - f_b), beta = <M(g - f_a), f_a - f_b> / ||M(f_a - f_b)||^2 in [0, 1]."""
    diff = f_a - f_b
    masked = m * diff
    num = _batch_dot(m * (g - f_a), diff)
    den = _batch_dot(masked, masked) + DORE_EPS
    beta = np.clip(num / den, 0.0, 1.0).astype(f_a.dtype)
    return f_a + beta[:, None, None] * diff


def _dore(f_hat, f_prev1, f_prev2, g, m):
    """Double over-relaxation (Qiu and Dogandzic, as in Gao's solver)."""
    f_tilde = _relaxation_step(f_hat, f_prev1, g, m)
    return _relaxation_step(f_tilde, f_prev2, g, m)
