"""Full parallax: a grid of views reconstructed as rows of views, then columns.

The method of TPAMI 2018 (Fig. 6a) and CycleST's ``--full_parallax``: every captured row of
the grid is reconstructed horizontally (:func:`lfcl.reconstruct`), then every column of the
now horizontally complete grid vertically.  A column is a row of views once each image is
transposed (y becomes x), so the same row pass does both; each direction has its own
disparity range.  Conventions: the grid is row-major with the top row first; a vertical
disparity d_v (px between consecutive input rows) is positive when content moves toward
smaller y as the row index grows, as the horizontal one is toward smaller x as the column
index grows (the HCI convention for both).

``order`` chooses rows-then-columns ("rows", the default, measured on HCI Tower 4-D: see the
README), columns-then-rows ("columns"), or the mean of both ("mean", twice the time).
A guided solve's render sampler and outer views (``GuideOptions.interpolation`` and
``outer``, ``"auto"``) are chosen once for the grid, from its captured rows and columns
together (:func:`grid_render`), and every pass renders with them.
"""

from __future__ import annotations

import dataclasses
import itertools
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any, Union

import numpy as np

from .api import _disparity_maps, _parse_disparity, reconstruct_with_info, warn_unrectified
from .baselines import choose_render_for
from .disparity import DEFAULT_MATCHER
from .options import Options
from .pipeline import to_float

__all__ = ["reconstruct_grid", "reconstruct_grid_with_info", "GridReconstruction", "parse_rates",
           "grid_render", "grid_column", "ORDERS"]

ORDERS = ("rows", "columns", "mean")
RateArg = Union[int, Sequence[int]]
OPTION_NAMES = {f.name for f in dataclasses.fields(Options)}


def parse_rates(rate: RateArg) -> tuple[int, int]:
    """(vertical, horizontal) rates from an int (both) or a pair."""
    if isinstance(rate, (int, np.integer)) and not isinstance(rate, bool):
        values = [int(rate), int(rate)]
    else:
        try:
            values = [int(r) for r in rate]  # type: ignore[union-attr]
        except (TypeError, ValueError):
            raise ValueError(f"rate must be an integer or (vertical, horizontal), got {rate!r}") from None
        if len(values) != 2:
            raise ValueError(f"rate must be an integer or (vertical, horizontal), got {rate!r}")
    if min(values) < 1:
        raise ValueError(f"rates must be integers >= 1, got {rate!r}")
    return values[0], values[1]


@dataclass
class GridReconstruction:
    """The dense grid and how it was made."""

    views: np.ndarray  # ((r - 1) ry + 1, (c - 1) rx + 1, H, W[, C])
    rates: tuple[int, int]
    disparity: tuple[float, float]  # horizontal, px between input columns
    disparity_v: tuple[float, float]  # vertical, px between input rows
    order: str
    seconds: float
    passes: list = field(default_factory=list)  # the Reconstruction of every row / column pass
    interpolation: str | None = None  # the guided render's sampler, one for every pass (None: unguided)
    outer: str | None = None  # the guided render's outer views, "on" or "off" for every pass (None: unguided)
    rectification: dict = field(default_factory=dict)  # "rows" / "columns": the central row's and column's check

    def positions(self) -> np.ndarray:
        """(rows, cols, 2) (row, column) of every output view in input-view units."""
        ry, rx = self.rates
        rows, cols = self.views.shape[:2]
        r, c = np.meshgrid(np.arange(rows) / ry, np.arange(cols) / rx, indexing="ij")
        return np.stack([r, c], axis=-1)


def _transposed(views: np.ndarray) -> np.ndarray:
    """Swap each image's y and x: (n, H, W, C) -> (n, W, H, C)."""
    return np.ascontiguousarray(np.swapaxes(views, 1, 2))


def grid_column(grid: np.ndarray, column: int) -> np.ndarray:
    """Column ``column`` of a (r, c, H, W, C) grid as a row of views, the images transposed:
    what the column pass reconstructs (and what benches score as a row case)."""
    return _transposed(grid[:, column])


def _estimate(views: np.ndarray) -> tuple[float, float]:
    from .disparity import estimate_disparity

    return estimate_disparity(views)


def _pass_rows(grid: np.ndarray, rate: int, disparity, records: list, kw: dict) -> np.ndarray:
    """Reconstruct every row of a (r, c, H, W, C) grid horizontally."""
    out = []
    for row in grid:
        info = reconstruct_with_info(row, rate, disparity=disparity, **kw)
        records.append(info)
        out.append(info.views)
    return np.stack(out)


def _pass_columns(grid: np.ndarray, rate: int, disparity, records: list, kw: dict) -> np.ndarray:
    """Reconstruct every column of a (r, c, H, W, C) grid vertically (images transposed)."""
    out = []
    for j in range(grid.shape[1]):
        info = reconstruct_with_info(grid_column(grid, j), rate, disparity=disparity, **kw)
        records.append(info)
        out.append(_transposed(info.views))
    return np.stack(out, axis=1)


def grid_render(lines: Iterable[tuple[np.ndarray, tuple[float, float]]], refine: bool = False,
                matcher: str = DEFAULT_MATCHER) -> tuple[str, bool]:
    """One render sampler and one outer-view choice for a whole grid, so that every pass
    renders alike: the leave-one-out errors of its captured rows and columns summed
    (:func:`lfcl.baselines.choose_render_for`).  ``lines``: (views (n, H, W, C), disparity
    range) of each captured row and each captured column (images transposed); their maps are
    the ones their passes estimate.  A pass choosing alone sees one line: on HCI Tower 4-D the
    column passes chose Keys cubic, the grid's sum Lanczos-3 (README "Full parallax")."""
    return choose_render_for((to_float(views), _disparity_maps(views, drange, None, refine, matcher))
                             for views, drange in lines if len(views) >= 3)


def mean_of_orders(rows_first: np.ndarray, columns_first: np.ndarray, inputs: np.ndarray,
                   rates: tuple[int, int]) -> np.ndarray:
    """The mean of the two orders' dense grids in the inputs' dtype, the captured views exact."""
    mean = (rows_first.astype(np.float64) + columns_first.astype(np.float64)) / 2
    out = np.rint(mean).astype(inputs.dtype) if inputs.dtype.kind in "ui" else mean.astype(inputs.dtype)
    out[:: rates[0], :: rates[1]] = inputs
    return out


def reconstruct_grid(views: Any, rate: RateArg, **options: Any) -> np.ndarray:
    """Synthesise the dense grid between a grid of captured views.

    views: (r, c, H, W) grey or (r, c, H, W, C), row-major, top row first; rate: both ways,
    or (vertical, horizontal).  Keywords: disparity / disparity_v ((dmin, dmax) in px between
    consecutive input columns / rows; estimated when None), order ("rows", "columns",
    "mean"), check_rectified (the central row's and column's offsets measured once, a
    :class:`lfcl.rectification.RectificationWarning` where they are not rectified), and
    :func:`lfcl.reconstruct`'s options.  Returns ((r - 1) ry + 1, (c - 1) rx + 1,
    H, W[, C]) in the input's dtype, the captured views unchanged.
    """
    return reconstruct_grid_with_info(views, rate, **options).views


def reconstruct_grid_with_info(
    views: Any,
    rate: RateArg,
    *,
    disparity=None,
    disparity_v=None,
    order: str = "rows",
    progress: bool = False,
    check_rectified: bool = True,
    **options: Any,
) -> GridReconstruction:
    """Like :func:`reconstruct_grid`, returning a :class:`GridReconstruction` (the views, the
    ranges used, every pass's :class:`lfcl.Reconstruction`, the render sampler, seconds)."""
    start = time.perf_counter()
    arr = np.asarray(views)
    grey = arr.ndim == 4
    if grey:
        arr = arr[..., None]
    if arr.ndim != 5:
        raise ValueError(f"a grid of views must be (rows, cols, H, W) or (rows, cols, H, W, C), got {arr.shape}")
    if arr.shape[0] < 1 or arr.shape[1] < 1:
        raise ValueError(f"empty grid {arr.shape[:2]}")
    if order not in ORDERS:
        raise ValueError(f"order must be one of {', '.join(ORDERS)}, got {order!r}")
    ry, rx = parse_rates(rate)
    r, c = arr.shape[:2]
    if (r < 2 and ry > 1) or (c < 2 and rx > 1):
        raise ValueError(f"a {r} x {c} grid cannot be interpolated at rate {ry}x{rx}: need 2 views along each "
                         "direction with a rate above 1")
    dh = _parse_disparity(disparity) or (_estimate(arr[r // 2]) if c > 1 else (0.0, 0.0))
    dv = _parse_disparity(disparity_v) or (_estimate(grid_column(arr, c // 2)) if r > 1 else (0.0, 0.0))
    rectification = {}
    if check_rectified:  # once, on the central row and column (the passes' own checks are off)
        if rx > 1:
            rectification["rows"] = warn_unrectified(arr[r // 2]).describe()
        if ry > 1:
            rectification["columns"] = warn_unrectified(arr[:, c // 2], across="horizontal").describe()
    kw = dict(options, progress=progress, check_rectified=False)
    settings = Options(**{k: v for k, v in options.items() if k in OPTION_NAMES})  # less backend, device, ...
    chosen: tuple[str | None, str | None] = (None, None)  # the grid's sampler and outer views (None: unguided)
    if settings.guide != "none":  # a guided solve: every pass renders with the grid's one sampler and outer choice
        guide = settings.guide_options
        if "auto" in (guide.interpolation, guide.outer):
            rows = ((row, dh) for row in arr) if rx > 1 else ()
            columns = ((grid_column(arr, j), dv) for j in range(c)) if ry > 1 else ()
            interpolation, outer = grid_render(itertools.chain(rows, columns), guide.refine_maps, guide.matcher)
            guide = guide.with_render(interpolation, outer)
        kw["guide_options"] = guide
        chosen = (guide.interpolation, guide.outer)
    records: list = []

    def rows_first() -> np.ndarray:
        g = _pass_rows(arr, rx, dh, records, kw) if rx > 1 else arr
        return _pass_columns(g, ry, dv, records, kw) if ry > 1 else g

    def columns_first() -> np.ndarray:
        g = _pass_columns(arr, ry, dv, records, kw) if ry > 1 else arr
        return _pass_rows(g, rx, dh, records, kw) if rx > 1 else g

    if order == "rows":
        out = rows_first()
    elif order == "columns":
        out = columns_first()
    else:
        out = mean_of_orders(rows_first(), columns_first(), arr, (ry, rx))
    if grey:
        out = out[..., 0]
    return GridReconstruction(out, (ry, rx), dh, dv, order, time.perf_counter() - start, records, *chosen,
                              rectification)
