"""Previews people look at first: a sweep through the dense row or grid (an animated GIF) and
an EPI picture (the input rows, the reconstruction and, with ground truth, the truth and the
error), written beside the views from an lfcl output folder and listed in its manifest.

Views are read one at a time and shrunk on the way (a box filter to at most ``width`` px), so
a preview of a long row or a big grid needs little memory.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

__all__ = ["write_previews", "sweep_order", "epi_rows"]


def _shrink(image: np.ndarray, width: int) -> np.ndarray:
    """Box-filter down by the integer factor that brings the width to at most ``width``."""
    factor = max(1, math.ceil(image.shape[1] / width))
    if factor == 1:
        return image
    h, w = image.shape[0] // factor * factor, image.shape[1] // factor * factor
    a = image[:h, :w].astype(np.float32)
    return a.reshape(h // factor, factor, w // factor, factor, -1).mean(axis=(1, 3))


def _to_uint8(image: np.ndarray, peak: float) -> np.ndarray:
    if image.ndim == 2:
        image = image[..., None]
    if image.shape[-1] == 1:
        image = np.repeat(image, 3, axis=-1)
    return np.clip(np.rint(image[..., :3] * (255.0 / peak)), 0, 255).astype(np.uint8)


def sweep_order(manifest: dict) -> list[int]:
    """Indices into the manifest's views: along the row and back, or for a grid a circle of
    camera positions around its centre (nearest views), so the parallax is seen both ways."""
    views = manifest["views"]
    if "grid" not in manifest:
        forward = list(range(len(views)))
        return forward + forward[-2:0:-1]
    rows, cols = manifest["grid"]["output_shape"]
    radius_y, radius_x = (rows - 1) / 2, (cols - 1) / 2
    steps = max(12, 2 * (rows + cols))
    order: list[int] = []
    for k in range(steps):
        angle = 2 * math.pi * k / steps
        i = int(round(radius_y + radius_y * math.sin(angle)))
        j = int(round(radius_x + radius_x * math.cos(angle)))
        index = i * cols + j
        if not order or order[-1] != index:
            order.append(index)
    return order


def epi_rows(files: list[Path], row: int) -> np.ndarray:
    """One image row of every view: the EPI (views, W, C), in the files' own pixel values."""
    from .io import read_image

    return np.stack([read_image(f)[row] for f in files])


def write_previews(out_dir: Path, truth_dir: Path | None = None, *, width: int = 480, fps: int = 12) -> dict:
    """Write OUT/preview.gif and OUT/epi.png for an lfcl output folder; list them in its
    manifest.  ``truth_dir``: a folder of the full row of views (adds the truth and the error)."""
    import OpenImageIO as oiio

    from .io import read_folder, read_image, write_image
    from .metrics import peak_value

    manifest_path = out_dir / "manifest.json"
    manifest = json.loads(manifest_path.read_text())
    files = [out_dir / v["file"] for v in manifest["views"]]
    first = read_image(files[0])
    peak = peak_value(first.dtype) if first.dtype.kind in "ui" else max(float(first.max()), 1e-6)

    frames = [_to_uint8(_shrink(read_image(files[k]), width), peak) for k in sweep_order(manifest)]
    gif = out_dir / "preview.gif"
    tmp = out_dir / ".preview.partial.gif"
    h, w = frames[0].shape[:2]
    spec = oiio.ImageSpec(w, h, 3, oiio.UINT8)
    spec.attribute("FramesPerSecond", oiio.TypeDesc("rational"), (fps, 1))
    spec.attribute("gif:LoopCount", 0)
    output = oiio.ImageOutput.create(str(tmp))
    if output is None or not output.open(str(tmp), [spec] * len(frames)):
        raise OSError(f"{gif}: cannot write an animated GIF ({oiio.geterror()})")
    for k, frame in enumerate(frames):
        if k and not output.open(str(tmp), spec, "AppendSubimage"):
            raise OSError(f"{gif}: {output.geterror()}")
        output.write_image(np.ascontiguousarray(frame))
    output.close()
    tmp.replace(gif)

    # the EPI of the middle image row (of a grid: the middle row of views)
    if "grid" in manifest:
        rows, cols = manifest["grid"]["output_shape"]
        middle = rows // 2
        chosen = [files[middle * cols + j] for j in range(cols)]
        captured = [manifest["views"][middle * cols + j]["captured"] for j in range(cols)]
    else:
        chosen, captured = files, [v["captured"] for v in manifest["views"]]
    row = first.shape[0] // 2
    rec = epi_rows(chosen, row).astype(np.float64)
    stretch = max(1, min(8, 240 // max(1, len(chosen))))
    panels = []
    inputs = np.zeros_like(rec)
    inputs[np.array(captured)] = rec[np.array(captured)]
    panels.append(inputs)
    panels.append(rec)
    if truth_dir is not None and "grid" not in manifest:
        every = int(manifest.get("every", 1))
        truth = read_folder(truth_dir, load=False)
        y0 = manifest.get("rows", [0, None])[0] or 0
        x0, x1 = manifest.get("cols", [0, None])
        picks, sel = [], []
        for k, v in enumerate(manifest["views"]):
            pos = v["position"] * every
            if abs(pos - round(pos)) < 1e-9 and round(pos) < len(truth.files):
                picks.append(truth.files[int(round(pos))])
                sel.append(k)
        if len(sel) == len(chosen):
            gt = np.stack([read_image(f)[y0 + row, x0:x1] for f in picks]).astype(np.float64)
            panels.append(gt)
            panels.append(np.clip(4 * np.abs(rec - gt), 0, peak))  # the error, 4x
    gap = np.zeros((2,) + rec.shape[1:])
    picture = np.concatenate([p for panel in panels for p in (np.repeat(panel, stretch, axis=0), gap)][:-1])
    epi = out_dir / "epi.png"
    write_image(epi, _to_uint8(_shrink(picture, 2 * width), peak))

    manifest["preview"] = {"sweep": gif.name, "epi": epi.name,
                           "epi_panels": ["input rows", "reconstruction"] + (["truth", "error x4"] if len(panels) > 2
                                                                              else []),
                           "epi_image_row": row}
    tmp_manifest = out_dir / ".manifest.json.partial"
    tmp_manifest.write_text(json.dumps(manifest, indent=2, default=float))
    tmp_manifest.replace(manifest_path)
    return manifest["preview"]
