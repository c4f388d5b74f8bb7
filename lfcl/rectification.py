"""Are the views rectified?  The offset across the line of cameras, measured between neighbours.

An EPI is one image row taken from every view of a row of cameras (one image column from a
column of cameras), so lfcl, like every EPI method, needs rectified views: a scene point
stays on the same image row in every view of a row.  A rig whose cameras are shifted or
rotated against each other breaks that, and no setting of the solver repairs it.

The check: neighbouring inputs are cut into square tiles on a grid over the image; each pair
of tiles is phase-correlated (Hann window, whitened cross-power spectrum with a Gaussian
low-pass of ``CUTOFF`` cycles/px, so that an interpolated shift's distorted highest
frequencies do not bias the peak), and the peak is refined to 1/100 px along each axis on the
correlation's own Fourier series.  A tile's offset across the line of cameras (vertical for a
row) is kept where its peak stands out along that axis.  A pair's figure is the largest offset
at the image's corners of a plane fitted through its tiles' offsets, weighted by the square of
each tile's peak (a tile holding two depths has a weak, biased one) and by Tukey's biweight: a
shift, a rotation and a vertical scale between two cameras, the ways a rig goes out of
rectification, are such a plane, while a tile biased by the scene is an outlier among 32.

Measured (2026-12-24, a new session, ``python bench/rectification.py --cost``,
bench/results/rectification.json): on the shared scenes at every 1st, 2nd, 4th and 8th view
the HCI renders read at most 0.11 px, the Lytro row 0.20; Stanford's Amethyst 0.27 / 0.39 /
0.54 / 0.73 px, growing with the baseline (between neighbouring cameras a vertical gradient
from about 0 at the top to -0.1 ... -0.25 px at the bottom: the rig's, not noise).  One
Backgammon view shifted by 0.1 ... 2 px reads within 0.01 px of the shift; rotated by 0.05 ...
0.5 degrees, within 1 % of the offset at its left and right edges.  Neighbouring inputs
0.25 / 0.5 / 1 px apart cost `balanced` 0.76 / 2.7 / 8.3 dB on Backgammon x4, 0.13 / 0.54 /
3.5 on Tower x2 and 0.08 / 0.50 / 3.1 on Amethyst x4 (32-row central bands), so ``LIMIT``
warns above 0.5 px, where the loss reaches 0.5 dB or more (README, "Rectified input").
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from .epi import _cubic_weights
from .io import ViewSource

__all__ = ["LIMIT", "CUTOFF", "RectificationWarning", "PairOffset", "Rectification", "tile_offsets",
           "check_rectification", "check_files"]

LIMIT = 0.5  # px: an offset at the image's corners above which lfcl warns (see above)
CUTOFF = 0.15  # cycles/px: the Gaussian low-pass on the whitened cross-power spectrum
TILE = 128  # px: square tiles (longer ones along the line held two depths more often, which biased them)
GRID = (4, 8)  # rows x columns of tiles: a sample of the image, not all of it
PAIRS = 4  # neighbouring pairs checked, spread along the line of cameras
MIN_PEAK = 0.2  # a tile's correlation peak (1 for identical tiles) below this is not used
MIN_CONTRAST = 0.5  # nor one whose peak drops by less than this fraction 3 px away across the line
MIN_SIDE = 16  # px: a view smaller than this either way is not checked
MOVING = 1.5  # px: a median offset this large is the views moving across the line (rotated views), not a rig's error


class RectificationWarning(UserWarning):
    """Neighbouring views are offset across the line of cameras: they are not rectified."""


@dataclass(frozen=True)
class PairOffset:
    """One pair of neighbouring views: the offset of the second against the first across the
    line of cameras (px, positive: its content lies further down / right)."""

    first: int
    second: int
    median: float  # over the tiles used
    edge: float  # the largest |offset| at the image's corners of a robust plane through the tiles' offsets
    tiles: int  # tiles used (of the grid's)


@dataclass(frozen=True)
class Rectification:
    """What :func:`check_rectification` found: one :class:`PairOffset` per pair checked."""

    pairs: tuple[PairOffset, ...]
    across: str  # "vertical" (a row of cameras) or "horizontal" (a column of cameras)
    limit: float = LIMIT

    @property
    def worst(self) -> PairOffset | None:
        used = [p for p in self.pairs if p.tiles]
        return max(used, key=lambda p: p.edge) if used else None

    @property
    def rectified(self) -> bool | None:
        """True / False, or None where no pair had tiles to measure (flat or tiny views)."""
        worst = self.worst
        return None if worst is None else worst.edge <= self.limit

    def describe(self) -> dict:
        worst = self.worst
        return {"rectified": self.rectified, "across": self.across, "limit_px": self.limit,
                "worst_edge_px": None if worst is None else round(worst.edge, 3),
                "pairs": [{"views": [p.first, p.second], "median_px": round(p.median, 3), "edge_px": round(p.edge, 3),
                           "tiles": p.tiles} for p in self.pairs]}

    def message(self, names: Sequence[str] | None = None) -> str:
        """One line for a warning: which views, how far apart, and what to do."""
        worst = self.worst
        if worst is None:
            return "the rectification check found no textured tiles to measure"
        a, b = (names[worst.first], names[worst.second]) if names else (f"view {worst.first}", f"view {worst.second}")
        lines = "rows" if self.across == "vertical" else "columns"
        if abs(worst.median) >= MOVING:  # the whole view moves across the line: not a rig that is slightly off
            along = "a column of cameras, or views rotated by 90 degrees (e.g. an EXIF orientation)"
            return (f"{a} and {b}: the content moves {worst.median:+.2f} px {self.across}ly between them (median "
                    f"over {worst.tiles} tiles), where rectified views do not move {self.across}ly at all: "
                    f"{along if self.across == 'vertical' else 'a row of cameras, or views rotated by 90 degrees'}? "
                    "Give the views in the orientation of the line of cameras, or rectify them first")
        return (f"{a} and {b} are up to {worst.edge:.2f} px apart {self.across}ly at the image corners (median "
                f"{worst.median:+.2f} px over {worst.tiles} tiles; the limit is {self.limit:g} px): they are not "
                f"rectified, every EPI mixes image {lines} and the result loses detail; rectify the views first")


def _gray(image: np.ndarray) -> np.ndarray:
    a = np.asarray(image, dtype=np.float64)
    if a.ndim == 3:
        a = a[..., :3] @ np.array([0.299, 0.587, 0.114]) if a.shape[-1] >= 3 else a.mean(axis=-1)
    return a


def _refine(spectrum: np.ndarray, n: int, start: int, steps: tuple[float, ...] = (0.1, 0.01)) -> float:
    """The argmax over t within 1 px of ``start`` of the correlation's Fourier series
    Re sum_u S(u) exp(2 pi i u t / n) (S collapsed onto one axis), to the last of ``steps``:
    1/10 px steps, then 1/100 px steps about the best."""
    u = np.fft.fftfreq(n) * n
    best = float(start)
    for step in steps:
        t = best + step * np.arange(-10, 11)
        values = np.real(np.exp(2j * np.pi * np.outer(t, u) / n) @ spectrum)
        best = float(t[int(np.argmax(values))])
    return best


def _sampled(image: np.ndarray, y0: int, x0: int, ty: int, tx: int, dy: float, dx: float) -> np.ndarray:
    """The ty x tx tile of ``image`` at (y0 + dy, x0 + dx), Keys-cubic interpolated, edges clamped."""
    def taps(start: int, n: int, shift: float, size: int) -> tuple[np.ndarray, np.ndarray]:
        base = int(np.floor(shift))
        index = np.clip(start + base + np.arange(n)[:, None] + np.arange(-1, 3)[None], 0, size - 1)
        return index, np.array(_cubic_weights(np.asarray(shift - base, dtype=np.float64)))  # taps -1 .. 2

    iy, wy = taps(y0, ty, dy, image.shape[0])
    ix, wx = taps(x0, tx, dx, image.shape[1])
    columns = image[:, ix[0, 0] : ix[-1, -1] + 1]  # the columns the tile reaches
    rows = np.einsum("ykx,k->yx", columns[iy], wy)  # (ty, 4, width) -> (ty, width)
    return np.einsum("ynk,k->yn", rows[:, ix - ix[0, 0]], wx)


def _spectrum(tile: np.ndarray, window: np.ndarray) -> np.ndarray:
    return np.fft.fft2((tile - tile.mean()) * window)


def _correlate(p_spectrum: np.ndarray, q: np.ndarray, window: np.ndarray, lowpass: np.ndarray):
    """(dy, dx, peak, contrast_y, contrast_x) of tile q against the tile whose :func:`_spectrum`
    is ``p_spectrum``, by phase correlation; None for a flat tile."""
    ty, tx = q.shape
    cross = np.conj(p_spectrum) * _spectrum(q, window)
    magnitude = np.abs(cross)
    if not magnitude.max() > 0:
        return None
    cross = cross / (magnitude + 1e-6 * magnitude.max()) * lowpass
    corr = np.real(np.fft.ifft2(cross))
    iy, ix = np.unravel_index(int(np.argmax(corr)), corr.shape)
    peak = float(corr[iy, ix])
    if not peak > 0:
        return None
    contrast_y = 1.0 - max(corr[(iy - 3) % ty, ix], corr[(iy + 3) % ty, ix]) / peak
    contrast_x = 1.0 - max(corr[iy, (ix - 3) % tx], corr[iy, (ix + 3) % tx]) / peak
    iy = (iy + ty // 2) % ty - ty // 2
    ix = (ix + tx // 2) % tx - tx // 2
    dy = _refine(cross @ np.exp(2j * np.pi * np.fft.fftfreq(tx) * ix), ty, iy)
    dx = _refine(np.exp(2j * np.pi * np.fft.fftfreq(ty) * dy) @ cross, tx, ix, (0.1,))  # only to align the next pass
    return dy, dx, peak, contrast_y, contrast_x


def tile_offsets(a: np.ndarray, b: np.ndarray, *, tile: tuple[int, int] = (TILE, TILE),
                 grid: tuple[int, int] = GRID, cutoff: float = CUTOFF, passes: int = 3) -> np.ndarray:
    """Phase-correlation offsets of ``b`` against ``a`` (2-D, same shape) on a grid of tiles:
    rows (y centre, x centre, dy, dx, peak, contrast_y, contrast_x), dy / dx in px (positive:
    b's content further down / right), peak 1 for identical tiles, contrast the fraction the
    peak drops 3 px away along each axis.  Each pass after the first correlates against b's
    tile resampled at the offset found so far and adds what is left: content entering and
    leaving a fixed window pulls one correlation toward 0 (a 1 px shift on 32 rows read 0.81),
    and the residual of a nearly aligned tile does not."""
    h, w = a.shape
    ty, tx = min(tile[0], h), min(tile[1], w)
    window = np.outer(np.hanning(ty), np.hanning(tx))
    fy, fx = np.fft.fftfreq(ty)[:, None], np.fft.fftfreq(tx)[None]
    lowpass = np.exp(-(fy**2 + fx**2) / cutoff**2)
    lowpass /= lowpass.mean()  # identical tiles then peak at 1
    rows = []

    for y in np.unique(np.linspace(0, h - ty, grid[0]).round().astype(int)):
        for x in np.unique(np.linspace(0, w - tx, grid[1]).round().astype(int)):
            p = _spectrum(a[y : y + ty, x : x + tx], window)
            found = _correlate(p, b[y : y + ty, x : x + tx], window, lowpass)
            if found is None:
                continue
            dy, dx, peak, contrast_y, contrast_x = found
            for _ in range(passes - 1):
                residual = _correlate(p, _sampled(b, y, x, ty, tx, dy, dx), window, lowpass)
                if residual is None:
                    break
                dy, dx = dy + residual[0], dx + residual[1]
                if abs(residual[0]) < 0.01:  # aligned: a further pass adds nothing
                    break
            rows.append((y + ty / 2, x + tx / 2, dy, dx, peak, contrast_y, contrast_x))
    return np.array(rows, dtype=np.float64).reshape(-1, 7)


def _robust_plane(y: np.ndarray, x: np.ndarray, d: np.ndarray, strength: np.ndarray,
                  iterations: int = 10) -> np.ndarray:
    """d ~ c0 + c1 x + c2 y by least squares weighted by ``strength`` and reweighted with
    Tukey's biweight (a few tiles on occlusions or repeated texture do not move it); x and y
    centred and scaled to +-1."""
    design = np.column_stack([np.ones_like(x), x, y])
    weights = np.ones_like(d)
    coef = np.zeros(3)
    for _ in range(iterations):
        w = weights * strength
        coef = np.linalg.lstsq(design * w[:, None], d * w, rcond=None)[0]
        residual = d - design @ coef
        scale = max(1.4826 * float(np.median(np.abs(residual))), 0.02)  # px: below this every tile counts
        u = residual / (4.685 * scale)
        weights = np.where(np.abs(u) < 1, (1 - u**2) ** 2, 0.0)
        if np.count_nonzero(weights) < 3:
            break
    return coef


def _pair(a: np.ndarray, b: np.ndarray, i: int, j: int, vertical: bool) -> PairOffset:
    if not vertical:  # a column of cameras: the offset across is along x; transpose and measure along y
        a, b = a.T, b.T
    h, w = a.shape
    offsets = tile_offsets(a, b) if min(h, w) >= MIN_SIDE else np.zeros((0, 7))
    used = offsets[(offsets[:, 4] >= MIN_PEAK) & (offsets[:, 5] >= MIN_CONTRAST)]
    if len(used) < 3:
        return PairOffset(i, j, 0.0, 0.0, 0)
    y, x, d = (used[:, 0] - h / 2) / (h / 2), (used[:, 1] - w / 2) / (w / 2), used[:, 2]
    c0, c1, c2 = _robust_plane(y, x, d, used[:, 4] ** 2)  # a weak peak: two depths in one tile
    corners = max(abs(c0 + sx * c1 + sy * c2) for sx in (-1, 1) for sy in (-1, 1))
    return PairOffset(i, j, float(np.median(d)), float(corners), len(used))


def _picked_pairs(n: int, pairs: int) -> list[int]:
    """First views of up to ``pairs`` neighbouring pairs spread along n views (ends and middle)."""
    return [int(i) for i in np.unique(np.linspace(0, n - 2, min(pairs, n - 1)).round().astype(int))] if n > 1 else []


def _measure(gray_of: Callable[[int], np.ndarray], n: int, across: str, pairs: int, limit: float) -> Rectification:
    """Up to ``pairs`` neighbouring pairs of the n views ``gray_of(i)`` gives, each view asked for
    once (a pair's second view is the next pair's first where they meet)."""
    if across not in ("vertical", "horizontal"):
        raise ValueError(f"across must be 'vertical' or 'horizontal', got {across!r}")
    found = []
    held: tuple[int, np.ndarray] | None = None
    for i in _picked_pairs(n, pairs):
        a = held[1] if held is not None and held[0] == i else gray_of(i)
        b = gray_of(i + 1)
        held = (i + 1, b)
        found.append(_pair(a, b, i, i + 1, across == "vertical"))
    return Rectification(tuple(found), across, limit)


def check_rectification(views: np.ndarray, *, across: str = "vertical", pairs: int = PAIRS,
                        limit: float = LIMIT) -> Rectification:
    """Measure ``views`` ((n, H, W) or (n, H, W, C), a row of cameras in order; ``across``
    "horizontal" for a column of cameras) for offsets across the line of cameras, on up to
    ``pairs`` neighbouring pairs spread along it."""
    arr = np.asarray(views)
    return _measure(lambda i: _gray(arr[i]), len(arr), across, pairs, limit)


def _read_view(file: ViewSource, window) -> np.ndarray:
    from .stream import BandReader

    with BandReader([file], window) as reader:
        return _gray(reader.read(0, reader.height)[0])


def check_files(files: Sequence[ViewSource], window=None, *, across: str = "vertical", pairs: int = PAIRS,
                limit: float = LIMIT) -> Rectification:
    """:func:`check_rectification` on image files (a row of cameras in order; ``window``: the
    (rows, cols) slices to read), reading only the views of the pairs checked, each once, and
    holding at most two."""
    return _measure(lambda i: _read_view(files[i], window), len(files), across, pairs, limit)
