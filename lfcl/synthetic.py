"""Synthetic layered Lambertian scenes with occlusions and exact ground truth.

A scene is a stack of fronto-parallel layers, back to front.  Layer l has a band-limited
texture (a sum of random sinusoids, so it can be evaluated exactly at any sub-pixel shift)
and a disparity d_l in px per unit of view position (HCI sign: the view at position p shows
the layer's content shifted by -p d_l).  Every layer but the back one covers only a disc
with an anti-aliased edge, so nearer layers occlude farther ones and uncover them as the
view moves.  ``render(p)`` gives the exact view at any position p (0 = first view);
``render(p, v)`` the view of a grid at column position p and row position v (content
moves toward smaller y as v grows, the same disparity both ways: a square camera grid).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["LayeredScene", "make_scene", "layer_views"]


@dataclass
class _Layer:
    disparity: float
    freqs: np.ndarray  # (k, 2) cycles/px along (y, x)
    phases: np.ndarray  # (k, C)
    amps: np.ndarray  # (k, C)
    offset: np.ndarray  # (C,)
    centre: tuple[float, float] | None  # disc centre (y, x) at view 0, None = fills the view
    radius: float


class LayeredScene:
    """A layered scene; ``render(position)`` returns (H, W, C) float32 in [0, 1]."""

    def __init__(self, height: int, width: int, layers: list[_Layer], channels: int):
        self.height, self.width, self.channels = height, width, channels
        self.layers = layers

    @property
    def disparity_range(self) -> tuple[float, float]:
        d = [layer.disparity for layer in self.layers]
        return min(d), max(d)

    def _texture(self, layer: _Layer, y: np.ndarray, x: np.ndarray) -> np.ndarray:
        out = np.broadcast_to(layer.offset, y.shape + (self.channels,)).copy()
        for (fy, fx), ph, am in zip(layer.freqs, layer.phases, layer.amps):
            arg = 2 * np.pi * (fy * y + fx * x)
            out += am * np.sin(arg[..., None] + ph)
        # a smooth squashing into (0.05, 0.95): no clipping kinks, so sub-pixel shifts stay exact
        return 0.5 + 0.45 * np.tanh((out - 0.5) / 0.45)

    def render(self, position: float, position_v: float = 0.0) -> np.ndarray:
        y, x = np.mgrid[0 : self.height, 0 : self.width].astype(np.float64)
        image = np.zeros((self.height, self.width, self.channels))
        for layer in self.layers:
            xs = x + position * layer.disparity  # content at x in view 0 is at x - p d
            ys = y + position_v * layer.disparity  # and at y - v d in grid row v
            colour = self._texture(layer, ys, xs)
            if layer.centre is None:
                image = colour
                continue
            cy, cx = layer.centre
            dist = np.sqrt((ys - cy) ** 2 + (xs - cx) ** 2)
            alpha = np.clip(layer.radius - dist + 0.5, 0.0, 1.0)[..., None]
            image = alpha * colour + (1 - alpha) * image
        return image.astype(np.float32)

    def grid(self, rows, cols) -> np.ndarray:
        """Views at row positions ``rows`` and column positions ``cols``: (r, c, H, W, C)."""
        return np.stack([np.stack([self.render(p, v) for p in cols]) for v in rows])

    def disparity_map(self, position: float) -> np.ndarray:
        """Ground-truth disparity (H, W) of the view at ``position``: the disparity of the
        nearest layer that covers each pixel (alpha above one half)."""
        y, x = np.mgrid[0 : self.height, 0 : self.width].astype(np.float64)
        out = np.zeros((self.height, self.width))
        for layer in self.layers:
            if layer.centre is None:
                out[:] = layer.disparity
                continue
            cy, cx = layer.centre
            xs = x + position * layer.disparity
            covered = layer.radius - np.sqrt((y - cy) ** 2 + (xs - cx) ** 2) + 0.5 > 0.5
            out[covered] = layer.disparity
        return out

    def views(self, positions) -> np.ndarray:
        """Views at the given positions, stacked: (n, H, W, C) float32."""
        return np.stack([self.render(p) for p in positions])


def make_scene(
    height: int = 32,
    width: int = 96,
    disparities=(0.0, 1.5, 3.0),
    *,
    channels: int = 3,
    seed: int = 0,
    max_frequency: float = 0.2,
    components: int = 12,
) -> LayeredScene:
    """A random layered scene; ``disparities`` back to front, in px per view step."""
    rng = np.random.default_rng(seed)
    layers = []
    for i, d in enumerate(disparities):
        freqs = rng.uniform(-max_frequency, max_frequency, size=(components, 2))
        freqs[:, 1] = np.abs(freqs[:, 1]) + 0.01
        phases = rng.uniform(0, 2 * np.pi, size=(components, channels))
        amps = rng.uniform(0.02, 0.5 / components ** 0.5, size=(components, channels))
        offset = rng.uniform(0.3, 0.7, size=channels)
        if i == 0:
            centre, radius = None, 0.0
        else:
            radius = rng.uniform(0.18, 0.3) * min(height, width) * (1.6 if height < width / 2 else 1.0)
            centre = (rng.uniform(0.3, 0.7) * height, rng.uniform(0.25, 0.75) * width)
        layers.append(_Layer(float(d), freqs, phases, amps, offset, centre, radius))
    return LayeredScene(height, width, layers, channels)


def layer_views(disparity: float, n: int, rate: int, kind: str = "natural", rows: int = 8, width: int = 160,
                seed: int = 0) -> np.ndarray:
    """The dense row ((n - 1) rate + 1, rows, width) in [0, 1] of one unoccluded fronto-parallel
    layer at ``disparity`` px between inputs (views 0, rate, 2 rate ... are the inputs), each
    image row its own texture: a sum of 40 sinusoids up to 0.45 cycles/px, "broadband" (flat)
    or "natural" (amplitude ~ 1/f), exactly shiftable (bench/slopes.py, tests)."""
    rng = np.random.default_rng(seed)
    pos = np.arange((n - 1) * rate + 1) / rate
    x = np.arange(width)[None, :]
    out = np.zeros((len(pos), rows, width))
    for r in range(rows):
        f = rng.uniform(0.01, 0.45, 40)
        a = rng.uniform(0.5, 1.0, 40) * (0.05 / f if kind == "natural" else 1.0)
        a /= np.sqrt((a**2).sum() / 2) * 4  # standard deviation 1/8: mostly within [0.1, 0.9]
        ph = rng.uniform(0, 2 * np.pi, 40)
        for k, p in enumerate(pos):
            out[k, r] = 0.5 + (a[:, None] * np.cos(2 * np.pi * f[:, None] * (x + p * disparity) + ph[:, None])).sum(0)
    return out.astype(np.float32)
