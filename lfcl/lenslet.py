"""Views decoded from a lenslet (plenoptic) camera: the fine detail neighbouring views share.

A lenslet camera's views are cut from one raw image after demosaicing, which mixes adjacent
sensor pixels; adjacent pixels under a microlens belong to adjacent views, so views one step
apart share fine detail at the same pixel, not shifted by the scene's disparity.  A
depth-based render and the sparse solve move that detail with the scene (and blending keeps
it but blurs the scene), which is why on the Lytro scene blending beat DIBR at rate 2.
Measured (``bench/lenslet.py``): predicting a view's fine detail from a neighbour's, the
least-squares weight of the neighbour's *unshifted* detail is +0.41 one view apart and +0.02
two or three views apart; on the camera-array and rendered scenes it is -0.06 .. +0.09.

Inputs two or more views apart therefore do not show it, and it cannot be detected from
them: this step is opt-in (``lenslet=True``, CLI ``--lenslet``).  It puts the shared detail
back into every output view one step from an input: the view's detail along x (its
difference from a Gaussian smoothing of ``DETAIL_SIGMA`` px) moves toward the mean detail of
its neighbouring inputs by ``DETAIL_WEIGHT`` (by the number of such inputs: with two their
own noise averages out, so more of their detail is worth taking).  Weights and sigma were
chosen on the only lenslet scene here (five bands of 32 rows, rates 2 and 4; README).
It assumes the output views are the camera's own view positions (a rate of R means R - 1
captured views were left out between inputs).
"""

from __future__ import annotations

__all__ = ["DETAIL_SIGMA", "DETAIL_WEIGHT", "smooth_x", "add_shared_detail", "add_shared_detail_to_views"]

import numpy as np

DETAIL_SIGMA = 0.7  # px along x: finer than this the detail is shared (1.0 px measured within 0.1 dB)
DETAIL_WEIGHT = {1: 0.5, 2: 0.75}  # by the number of inputs one view away (measured 0.5 / 0.75 / 1.0)


def smooth_x(a: np.ndarray, sigma: float = DETAIL_SIGMA) -> np.ndarray:
    """Gaussian smoothing along the last axis (edges mirrored), float32."""
    radius = max(1, int(np.ceil(3 * sigma)))
    taps = np.exp(-0.5 * (np.arange(-radius, radius + 1) / sigma) ** 2)
    taps = (taps / taps.sum()).astype(np.float32)
    w = a.shape[-1]
    if w == 1:
        return a.astype(np.float32, copy=True)
    src, widths = a.astype(np.float32, copy=False), [(0, 0)] * (a.ndim - 1) + [(radius, radius)]
    # mirrored about the edge pixel; "reflect" needs more columns than the radius
    padded = np.pad(src, widths, mode="reflect") if w > radius else np.pad(src, widths, mode="symmetric")
    out = np.zeros(a.shape, np.float32)
    for k, tap in enumerate(taps):
        out += tap * padded[..., k : k + w]
    return out


def add_shared_detail(views: np.ndarray, inputs: np.ndarray, rate: int, sigma: float = DETAIL_SIGMA,
                      weights: dict[int, float] | None = None) -> np.ndarray:
    """The output views with the detail their neighbouring inputs share put back.

    views: (..., (n - 1) rate + 1, W) every output view (the inputs' rows among them);
    inputs: (..., n, W) the input views' rows; x is the last axis.  Views one step from an
    input (rate >= 2) move their fine detail toward that input's (with two such inputs, at
    rate 2, toward their mean); the others are returned unchanged.
    """
    weights = DETAIL_WEIGHT if weights is None else weights
    out = np.array(views, dtype=np.float32, copy=True)
    n = inputs.shape[-2]
    if rate < 2 or n < 2:
        return out
    if out.shape[-2] != (n - 1) * rate + 1:
        raise ValueError(f"views must have (n - 1) rate + 1 = {(n - 1) * rate + 1} rows, got {out.shape[-2]}")
    inputs = inputs.astype(np.float32, copy=False)
    detail_in = inputs - smooth_x(inputs, sigma)
    for v in range(out.shape[-2]):
        i, k = divmod(v, rate)
        if k == 0:
            continue
        sources = ([i] if k == 1 else []) + ([i + 1] if rate - k == 1 else [])
        if not sources:
            continue
        shared = detail_in[..., sources, :].mean(axis=-2)
        own = out[..., v, :] - smooth_x(out[..., v, :], sigma)
        out[..., v, :] += weights[len(sources)] * (shared - own)
    return out


def add_shared_detail_to_views(views: np.ndarray, inputs: np.ndarray, rate: int, dtype=None) -> np.ndarray:
    """:func:`add_shared_detail` for whole views: views ((n - 1) rate + 1, H, W[, C]) (e.g. a
    DIBR render, unrounded) and inputs (n, H, W[, C]); returned float32, or rounded and clipped
    to an integer ``dtype``."""
    axes = (0, 2)  # the views' axis and x go last, as add_shared_detail takes them
    out = add_shared_detail(np.moveaxis(np.asarray(views, np.float32), axes, (-2, -1)),
                            np.moveaxis(np.asarray(inputs, np.float32), axes, (-2, -1)), rate)
    out = np.moveaxis(out, (-2, -1), axes)
    if dtype is not None and np.dtype(dtype).kind in "ui":
        info = np.iinfo(dtype)
        return np.clip(np.rint(out), info.min, info.max).astype(dtype)
    return out
