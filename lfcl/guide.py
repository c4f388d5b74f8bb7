"""Disparity guidance: a depth-image-based render of every dense row as the solver's first
estimate and as confidence-weighted soft data.

The plain solve starts from interpolation along the pre-sheared EPI and must rebuild every
line from the captured rows alone; at large disparity it converges slowly and stays below
depth-based rendering (DIBR).  A guided solve starts from the DIBR render of every dense
row (:func:`lfcl.baselines.warp_pair`, per-view disparity maps estimated or given) and
keeps pulling each pixel toward it in the data step with a weight that says how far the
render can be trusted:

* where both neighbouring inputs see the pixel and agree once warped (photo-consistency),
  ``exp(-(|a - b| / sigma)^2)`` (the mean absolute difference over the colour channels);
* where only one input sees it (a disocclusion, or a nearer surface in one view),
  ``single``;
* where neither does (a hole filled from the background), 0.

So the sparse prior repairs holes, occlusion edges and depth errors, where the render is
not photo-consistent, and leaves what the render got right.  Starting from the render alone,
with no soft data, does not work: with low thresholds the iteration converges to the
frame's linear (band-limited) interpolation and forgets the render (Tower x2, 8 rows: the
render 39.5 dB, 10 iterations later 30.9 dB; measured, README).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .baselines import warp_pair

__all__ = ["GuideOptions", "render_dense", "noise_level"]


@dataclass(frozen=True)
class GuideOptions:
    """How much the solver trusts the render (defaults measured, README "Guidance")."""

    sigma: float = 0.02  # photo-consistency scale, fraction of the data range (at least 3x the noise)
    single: float = 0.0  # weight of pixels only one input sees
    strength: float = 1.0  # overall factor on the weights


def noise_level(floats: np.ndarray) -> float:
    """Robust estimate of the pixel noise (standard deviation, in the data's units) from the
    horizontal second differences of the views (median absolute deviation, Gaussian-scaled)."""
    d = floats[:, :, 2:] - 2 * floats[:, :, 1:-1] + floats[:, :, :-2]
    if d.size == 0:
        return 0.0
    return float(np.median(np.abs(d)) / 0.6745 / np.sqrt(6.0))


def render_dense(floats: np.ndarray, maps: np.ndarray, dense_step: int, options: GuideOptions = GuideOptions(),
                 scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """DIBR render and confidence of every dense row between the inputs.

    floats: (n, H, W, C) views; maps: (n, H, W) disparity in px between consecutive inputs;
    ``scale``: the data range (``sigma`` is relative to it).  Returns values
    ((n - 1) D + 1, H, W, C) float32 (the inputs on rows 0, D, 2D, ...) and confidence
    ((n - 1) D + 1, H, W) float32 in [0, 1] (1 on the inputs' rows).
    """
    n, h, w, c = floats.shape
    dense = (n - 1) * dense_step + 1
    values = np.empty((dense, h, w, c), np.float32)
    confidence = np.empty((dense, h, w), np.float32)
    sigma = max(options.sigma * scale, 1e-12)
    for r in range(dense):
        i, k = divmod(r, dense_step)
        if k == 0:
            values[r] = floats[i]
            confidence[r] = 1.0
            continue
        pair = warp_pair(floats, maps, i, k / dense_step)
        image, mix, _ = pair.blend()
        values[r] = image
        agree = np.exp(-((np.abs(pair.a - pair.b).mean(axis=-1) / sigma) ** 2))
        single = (pair.va | pair.vb) & ~mix
        confidence[r] = options.strength * np.where(mix, agree, np.where(single, options.single, 0.0))
    return values, np.clip(confidence, 0.0, 1.0)
