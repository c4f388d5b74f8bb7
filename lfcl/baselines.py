"""Baselines that lfcl is compared against.

* ``blend``: distance-weighted linear blending of the two nearest input views (no
  geometry at all; strong when the disparity between inputs is small).
"""

from __future__ import annotations

import numpy as np

__all__ = ["blend"]


def blend(views: np.ndarray, rate: int) -> np.ndarray:
    """Linear blending of the two nearest inputs: (n, ...) -> ((n - 1) * rate + 1, ...)."""
    views = np.asarray(views)
    n = views.shape[0]
    m = (n - 1) * rate + 1
    out = np.empty((m,) + views.shape[1:], dtype=views.dtype)
    floats = views.astype(np.float64)
    for k in range(m):
        i, r = divmod(k, rate)
        if r == 0:
            out[k] = views[i]
            continue
        t = r / rate
        v = (1 - t) * floats[i] + t * floats[i + 1]
        out[k] = np.rint(v) if views.dtype.kind in "ui" else v
    return out
