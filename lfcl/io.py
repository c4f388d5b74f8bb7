"""Reading a row of views from a folder and writing the dense row back (OpenImageIO).

Naming schemes recognised (files are put in view order numerically, never lexically):

* HCI ``input_CamNNN.ext`` (NNN = 9 * row + col), with ``parameters.cfg`` beside them;
* Stanford ``out_YY_XX_<y>_<x>_.ext`` (one row YY of the gantry grid);
* any name with a number in it (``0001.png``, ``2067_05_01.png``, ``view_3.exr``): the last
  run of digits is the view index.

Output mirrors the input: the same scheme and numbering base, and the same file format
and bit depth.  Each image is written under a temporary name and renamed when complete.
"""

from __future__ import annotations

import configparser
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = [
    "InputError",
    "ViewFolder",
    "read_folder",
    "read_image",
    "write_image",
    "hci_disparity_range",
    "output_names",
]

IMAGE_EXTENSIONS = {
    ".png", ".tif", ".tiff", ".exr", ".jpg", ".jpeg", ".bmp", ".ppm", ".pgm", ".pfm", ".hdr", ".dpx", ".tga",
}

_STANFORD = re.compile(r"^out_(\d+)_(\d+)_(-?[\d.]+)_(-?[\d.]+)_?$")
_LAST_NUMBER = re.compile(r"^(.*?)(\d+)(\D*)$")


class InputError(ValueError):
    """A user-facing problem with the input (bad file, folder, parameter)."""


def _oiio():
    import OpenImageIO as oiio

    return oiio


def read_image(path: str | os.PathLike) -> np.ndarray:
    """Read an image in its own pixel type: (H, W, C) uint8, uint16, float16 or float32."""
    oiio = _oiio()
    path = str(path)
    inp = oiio.ImageInput.open(path)
    if inp is None:
        raise InputError(f"{path}: cannot read as an image ({oiio.geterror() or 'unknown error'})")
    try:
        spec = inp.spec()
        fmt = spec.format.basetype
        if fmt == oiio.UINT8:
            want = "uint8"
        elif fmt == oiio.UINT16:
            want = "uint16"
        elif fmt == oiio.HALF:
            want = "half"
        else:
            want = "float"
        pixels = inp.read_image(0, 0, 0, spec.nchannels, want)
        if pixels is None:
            raise InputError(f"{path}: failed to decode ({inp.geterror()})")
    finally:
        inp.close()
    pixels = np.asarray(pixels)
    if pixels.ndim == 2:
        pixels = pixels[:, :, None]
    return pixels


def write_image(path: str | os.PathLike, pixels: np.ndarray) -> None:
    """Write (H, W[, C]) pixels in their dtype, atomically (temporary name, then rename)."""
    oiio = _oiio()
    path = Path(path)
    pixels = np.ascontiguousarray(pixels)
    if pixels.ndim == 2:
        pixels = pixels[:, :, None]
    h, w, c = pixels.shape
    types = {np.dtype(np.uint8): oiio.UINT8, np.dtype(np.uint16): oiio.UINT16,
             np.dtype(np.float16): oiio.HALF, np.dtype(np.float32): oiio.FLOAT}
    if pixels.dtype not in types:
        pixels = pixels.astype(np.float32)
    tmp = path.with_name(f".{path.stem}.partial{path.suffix}")
    spec = oiio.ImageSpec(w, h, c, types[pixels.dtype])
    out = oiio.ImageOutput.create(str(tmp))
    if out is None:
        raise InputError(f"{path}: no writer for this format ({oiio.geterror()})")
    try:
        if not out.open(str(tmp), spec):
            raise InputError(f"{path}: cannot open for writing ({out.geterror()})")
        ok = out.write_image(pixels)
        out.close()
        if not ok:
            raise InputError(f"{path}: write failed ({out.geterror()})")
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


@dataclass
class ViewFolder:
    """A row of views read from a folder, in view order."""

    path: Path
    files: list[Path]
    scheme: str  # "hci", "stanford" or "numbered"
    indices: list[int]
    views: np.ndarray | None = None  # (n, H, W, C) in the files' dtype
    stanford_coords: list[tuple[float, float]] = field(default_factory=list)
    stanford_row: int = 0
    prefix: str = ""
    suffix: str = ""
    digits: int = 4

    @property
    def extension(self) -> str:
        return self.files[0].suffix

    def loaded(self) -> np.ndarray:
        """The views, read by ``read_folder(..., load=True)``."""
        if self.views is None:
            raise ValueError(f"{self.path}: views not loaded (read_folder(..., load=True))")
        return self.views


def _classify(files: Sequence[Path]):
    stems = [f.stem for f in files]
    stanford = [_STANFORD.match(s) for s in stems]
    if all(m is not None for m in stanford):
        groups = [m.groups() for m in stanford if m is not None]
        rows = sorted({int(g[0]) for g in groups})
        if len(rows) > 1:
            raise InputError(
                f"{files[0].parent}: Stanford views from {len(rows)} grid rows ({rows[0]}..{rows[-1]});"
                " lfcl reconstructs one row at a time: put one row's files in a folder"
            )
        return "stanford", [int(g[1]) for g in groups], groups
    found = [_LAST_NUMBER.match(s) for s in stems]
    matches = [m for m in found if m is not None]
    if len(matches) == len(found):
        prefixes = {m.group(1) for m in matches}
        suffixes = {m.group(3) for m in matches}
        if len(prefixes) == 1 and len(suffixes) == 1:
            scheme = "hci" if matches[0].group(1) == "input_Cam" else "numbered"
            return scheme, [int(m.group(2)) for m in matches], matches
    return "sorted", list(range(len(files))), None


def read_folder(path: str | os.PathLike, *, every: int = 1, load: bool = True) -> ViewFolder:
    """Read the views of a folder in view order; ``every`` keeps every k-th view."""
    folder = Path(path)
    if not folder.exists():
        raise InputError(f"{folder}: no such folder")
    if not folder.is_dir():
        raise InputError(f"{folder}: not a folder (give the folder that holds the views)")
    files = [
        f for f in folder.iterdir()
        if f.is_file() and f.suffix.lower() in IMAGE_EXTENSIONS and not f.name.startswith(".")
        and not f.stem.startswith("gt_")
    ]
    if not files:
        raise InputError(f"{folder}: no image files found (looked for {', '.join(sorted(IMAGE_EXTENSIONS))})")
    exts = {f.suffix.lower() for f in files}
    if len(exts) > 1:
        raise InputError(f"{folder}: views in several formats ({', '.join(sorted(exts))}); keep one format per folder")
    scheme, indices, groups = _classify(files)
    if scheme == "sorted":
        order = sorted(range(len(files)), key=lambda i: files[i].name)
    else:
        order = sorted(range(len(files)), key=lambda i: indices[i])
        if len({indices[i] for i in order}) != len(order):
            raise InputError(f"{folder}: two files share a view number; remove the duplicates")
    every = int(every)
    if every < 1:
        raise InputError(f"--every must be >= 1, got {every}")
    order = order[::every]
    result = ViewFolder(folder, [files[i] for i in order], scheme, [indices[i] for i in order])
    if scheme == "stanford":
        result.stanford_row = int(groups[order[0]][0])
        result.stanford_coords = [(float(groups[i][2]), float(groups[i][3])) for i in order]
        result.digits = len(groups[order[0]][1])
    elif scheme in ("hci", "numbered"):
        m = groups[order[0]]
        result.prefix, result.suffix, result.digits = m.group(1), m.group(3), len(m.group(2))
    if len(result.files) < 2:
        raise InputError(
            f"{folder}: {len(result.files)} view(s) after --every {every}; need at least 2 views in a row"
        )
    if load:
        result.views = _load_views(result.files)
    return result


def _load_views(files: Sequence[Path]) -> np.ndarray:
    images: list[np.ndarray] = []
    for f in files:
        img = read_image(f)
        if images:
            first = images[0]
            if img.shape != first.shape:
                raise InputError(
                    f"{f}: size {img.shape[1]}x{img.shape[0]} with {img.shape[2]} channel(s) differs from "
                    f"{files[0].name} ({first.shape[1]}x{first.shape[0]}, {first.shape[2]}); views must match"
                )
            if img.dtype != first.dtype:
                raise InputError(f"{f}: pixel type {img.dtype} differs from {files[0].name} ({first.dtype})")
        if img.dtype.kind == "f" and not np.all(np.isfinite(img)):
            bad = int(np.count_nonzero(~np.isfinite(img)))
            raise InputError(f"{f}: {bad} NaN/Inf pixel(s); fix or mask them before reconstruction")
        images.append(img)
    return np.stack(images)


def hci_disparity_range(folder: str | os.PathLike) -> tuple[float, float] | None:
    """(disp_min, disp_max) from an HCI ``parameters.cfg`` in the folder, if there is one."""
    cfg_path = Path(folder) / "parameters.cfg"
    if not cfg_path.is_file():
        return None
    cfg = configparser.ConfigParser()
    try:
        cfg.read(cfg_path)
        return float(cfg["meta"]["disp_min"]), float(cfg["meta"]["disp_max"])
    except (KeyError, ValueError, configparser.Error):
        return None


def output_names(folder: ViewFolder, rate: int) -> list[str]:
    """File names of the dense row, mirroring the input scheme and sorting in view order."""
    n_out = (len(folder.files) - 1) * rate + 1
    ext = folder.extension
    if folder.scheme in ("hci", "numbered"):
        base = folder.indices[0]
        digits = max(folder.digits, len(str(base + n_out - 1)))
        return [f"{folder.prefix}{base + k:0{digits}d}{folder.suffix}{ext}" for k in range(n_out)]
    if folder.scheme == "stanford":
        coords = np.array(folder.stanford_coords)
        pos = np.arange(n_out) / rate
        ys = np.interp(pos, np.arange(len(coords)), coords[:, 0])
        xs = np.interp(pos, np.arange(len(coords)), coords[:, 1])
        digits = max(folder.digits, len(str(n_out - 1)))
        return [
            f"out_{folder.stanford_row:02d}_{k:0{digits}d}_{ys[k]:.6f}_{xs[k]:.6f}_{ext}" for k in range(n_out)
        ]
    digits = max(4, len(str(n_out - 1)))
    return [f"view_{k:0{digits}d}{ext}" for k in range(n_out)]
