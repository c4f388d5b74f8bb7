"""Reading a row of views from a folder and writing the dense row back (OpenImageIO).

Naming schemes recognised (files are put in view order numerically, never lexically):

* HCI ``input_CamNNN.ext`` (NNN = 9 * row + col), with ``parameters.cfg`` beside them;
* Stanford ``out_YY_XX_<y>_<x>_.ext`` (one row YY of the gantry grid);
* any name with a number in it (``0001.png``, ``2067_05_01.png``, ``view_3.exr``): the last
  run of digits is the view index.

Output mirrors the input: the same scheme and numbering base, and the same file format
and bit depth.  Each image is written under a temporary name and renamed when complete.
PFM (a common format for disparity maps) is read and written here, not by OpenImageIO: its
rows are stored bottom to top, and OpenImageIO's row order for it changed between releases
(its ``pnm:pfmflip`` attribute of 2024: an earlier install here returned the file's order,
3.2.3 returns top to bottom), so the same file read two ways on two installs; its writer
also flips each chunk of a tall float image on its own (OpenImageIO issue 5471).
"""

from __future__ import annotations

import configparser
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Union

import numpy as np

if TYPE_CHECKING:
    from .hdf5 import H5View

ViewSource = Union[Path, "H5View"]  # an image file, or a view of an HDF5 light field

__all__ = [
    "InputError",
    "ViewFolder",
    "read_folder",
    "read_image",
    "read_pfm",
    "write_image",
    "hci_disparity_range",
    "output_names",
    "GridFolder",
    "grid_shape",
    "read_grid",
    "grid_output_names",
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


_PFM_HEADER = re.compile(rb"(P[Ff])\s+(\d+)\s+(\d+)\s+([-+0-9.eE]+)\s")


def read_pfm(path: str | os.PathLike) -> np.ndarray:
    """A PFM file as (H, W, C) float32, top row first (the file stores the bottom row first;
    a negative scale marks little-endian data): the same array on every install."""
    data = Path(path).read_bytes()
    m = _PFM_HEADER.match(data[:256])
    if m is None:
        raise InputError(f"{path}: not a PFM file (it must start with 'PF' or 'Pf', width, height and scale)")
    channels = 3 if m.group(1) == b"PF" else 1
    w, h, scale = int(m.group(2)), int(m.group(3)), float(m.group(4))
    count = w * h * channels
    raster = np.frombuffer(data, dtype="<f4" if scale < 0 else ">f4", count=min(count, (len(data) - m.end()) // 4),
                           offset=m.end())
    if raster.size < count:
        raise InputError(f"{path}: PFM data truncated ({raster.size} of {count} values for {w} x {h} x {channels})")
    return np.ascontiguousarray(raster.reshape(h, w, channels)[::-1], dtype=np.float32)


def _write_pfm(path: Path, pixels: np.ndarray) -> None:
    h, w, c = pixels.shape
    if c not in (1, 3):
        raise InputError(f"{path}: PFM holds 1 or 3 channels, not {c}; write .exr or .tif instead")
    with open(path, "wb") as f:
        f.write(f"{'PF' if c == 3 else 'Pf'}\n{w} {h}\n-1.0\n".encode("ascii"))
        f.write(np.ascontiguousarray(pixels[::-1], dtype="<f4").tobytes())


def read_image(path: str | os.PathLike | H5View) -> np.ndarray:
    """Read an image in its own pixel type: (H, W, C) uint8, uint16, float16 or float32
    (PFM: :func:`read_pfm`, top row first; a view of an HDF5 light field: :mod:`lfcl.hdf5`)."""
    from .hdf5 import H5View, read_view

    if isinstance(path, H5View):
        return read_view(path)
    if Path(path).suffix.lower() == ".pfm":
        return read_pfm(path)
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
    """Write (H, W[, C]) pixels in their dtype, atomically (temporary name, then rename);
    PFM as float32, bottom row first, as the format defines."""
    path = Path(path)
    pixels = np.ascontiguousarray(pixels)
    if pixels.ndim == 2:
        pixels = pixels[:, :, None]
    tmp = path.with_name(f".{path.stem}.partial{path.suffix}")
    try:
        if path.suffix.lower() == ".pfm":
            _write_pfm(tmp, pixels)
        else:
            _write_oiio(path, tmp, pixels)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def _write_oiio(path: Path, tmp: Path, pixels: np.ndarray) -> None:
    """``pixels`` (H, W, C) to ``tmp`` with OpenImageIO, in their dtype (else float32); errors name ``path``."""
    oiio = _oiio()
    h, w, c = pixels.shape
    types = {np.dtype(np.uint8): oiio.UINT8, np.dtype(np.uint16): oiio.UINT16,
             np.dtype(np.float16): oiio.HALF, np.dtype(np.float32): oiio.FLOAT}
    if pixels.dtype not in types:
        pixels = pixels.astype(np.float32)
    spec = oiio.ImageSpec(w, h, c, types[pixels.dtype])
    out = oiio.ImageOutput.create(str(tmp))
    if out is None:
        raise InputError(f"{path}: no writer for this format ({oiio.geterror()})")
    if not out.open(str(tmp), spec):
        raise InputError(f"{path}: cannot open for writing ({out.geterror()})")
    ok = out.write_image(pixels)
    out.close()
    if not ok:
        raise InputError(f"{path}: write failed ({out.geterror()})")


@dataclass
class ViewFolder:
    """A row of views read from a folder, in view order."""

    path: Path
    files: list[ViewSource]
    scheme: str  # "hci", "stanford" or "numbered"
    indices: list[int]
    views: np.ndarray | None = None  # (n, H, W, C) in the files' dtype
    stanford_coords: list[tuple[float, float]] = field(default_factory=list)
    stanford_row: int = 0
    prefix: str = ""
    suffix: str = ""
    digits: int = 4
    output_extension: str = ""  # where the outputs' format differs from the inputs' (HDF5 in, images out)

    @property
    def extension(self) -> str:
        return self.output_extension or self.files[0].suffix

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


def read_folder(path: str | os.PathLike, *, every: int = 1, load: bool = True, axes: str | None = None) -> ViewFolder:
    """Read the views of a folder in view order; ``every`` keeps every k-th view.  An HDF5
    light field (``FILE.h5``, ``FILE.h5::DATASET``; ``axes``: :mod:`lfcl.hdf5`) holding a row
    of views is read the same way."""
    from .hdf5 import is_hdf5

    if is_hdf5(path):
        return _read_h5_row(path, every, load, axes)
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


def _read_h5_row(path, every: int, load: bool, axes: str | None) -> ViewFolder:
    from .hdf5 import open_light_field

    lf = open_light_field(path, axes)
    rows, cols = lf.grid
    if rows > 1:
        raise InputError(f"{path}: a {rows} x {cols} grid of views, not a row; reconstruct it as a grid "
                         f"(or give --h5-axes with one view axis u)")
    every = int(every)
    if every < 1:
        raise InputError(f"--every must be >= 1, got {every}")
    picked = list(range(cols))[::every]
    if len(picked) < 2:
        raise InputError(f"{path}: {len(picked)} view(s) after --every {every}; need at least 2 views in a row")
    result = ViewFolder(lf.path, [lf.view(0, j) for j in picked], "numbered", [j + 1 for j in picked],
                        prefix=f"{lf.path.stem}_", digits=max(4, len(str(cols))),
                        output_extension=lf.output_extension)
    if load:
        result.views = _load_views(result.files)
    return result


def _load_views(files: Sequence[ViewSource]) -> np.ndarray:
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


def _hci_config(folder: str | os.PathLike, section: str, keys: tuple[str, str], kind: type) -> tuple | None:
    """Two values of a section of an HCI ``parameters.cfg`` in the folder (None if absent or unreadable)."""
    cfg_path = Path(folder) / "parameters.cfg"
    if not cfg_path.is_file():
        return None
    cfg = configparser.ConfigParser()
    try:
        cfg.read(cfg_path)
        return kind(cfg[section][keys[0]]), kind(cfg[section][keys[1]])
    except (KeyError, ValueError, configparser.Error):
        return None


def hci_disparity_range(folder: str | os.PathLike) -> tuple[float, float] | None:
    """(disp_min, disp_max) from an HCI ``parameters.cfg`` in the folder, if there is one."""
    return _hci_config(folder, "meta", ("disp_min", "disp_max"), float)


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


# ---------------------------------------------------------------------------------------------
# grids of views (full parallax)


@dataclass
class GridFolder:
    """A grid of views read from a folder: files[row][col], row-major, top row first."""

    path: Path
    files: list[list[ViewSource]]
    scheme: str  # "hci", "stanford" or "numbered"
    full_shape: tuple[int, int]  # the folder's whole grid, before ``every``
    every: tuple[int, int]
    views: np.ndarray | None = None  # (r, c, H, W, C)
    stanford_coords: np.ndarray | None = None  # (r, c, 2): the (y, x) of each file's name
    prefix: str = ""
    suffix: str = ""
    digits: int = 3
    base_index: int = 0
    output_extension: str = ""  # where the outputs' format differs from the inputs' (HDF5 in, images out)

    @property
    def shape(self) -> tuple[int, int]:
        return len(self.files), len(self.files[0])

    @property
    def extension(self) -> str:
        return self.output_extension or self.files[0][0].suffix

    def loaded(self) -> np.ndarray:
        if self.views is None:
            raise ValueError(f"{self.path}: views not loaded (read_grid(..., load=True))")
        return self.views


def _image_files(folder: Path) -> list[Path]:
    return [f for f in folder.iterdir() if f.is_file() and f.suffix.lower() in IMAGE_EXTENSIONS
            and not f.name.startswith(".") and not f.stem.startswith("gt_")]


def _hci_grid_shape(folder: Path) -> tuple[int, int] | None:
    return _hci_config(folder, "extrinsics", ("num_cams_y", "num_cams_x"), int)


def grid_shape(path: str | os.PathLike, grid: tuple[int, int] | None = None,
               axes: str | None = None) -> tuple[int, int] | None:
    """(rows, cols) if the folder holds a whole grid of views (HCI with ``parameters.cfg``
    giving num_cams_y x num_cams_x files, Stanford names from several grid rows, or any
    numbered files with ``grid`` given; an HDF5 light field with two view axes), else None
    (a row of views)."""
    from .hdf5 import is_hdf5, open_light_field

    if is_hdf5(path):
        shape = open_light_field(path, axes).grid
        return shape if shape[0] > 1 else None
    folder = Path(path)
    if not folder.is_dir():
        return None
    files = _image_files(folder)
    if grid is not None:
        return grid
    stems = [f.stem for f in files]
    if files and all(_STANFORD.match(s) for s in stems):
        rows = {int(_STANFORD.match(s).group(1)) for s in stems}  # type: ignore[union-attr]
        cols = {int(_STANFORD.match(s).group(2)) for s in stems}  # type: ignore[union-attr]
        if len(rows) > 1 and len(rows) * len(cols) == len(files):
            return len(rows), len(cols)
        return None
    hci = _hci_grid_shape(folder)
    hci_names = all(s.startswith("input_Cam") for s in stems)
    if hci is not None and hci[0] > 1 and hci[0] * hci[1] == len(files) and hci_names:
        return hci
    return None


def read_grid(path: str | os.PathLike, *, every: tuple[int, int] = (1, 1), grid: tuple[int, int] | None = None,
              load: bool = True, axes: str | None = None) -> GridFolder:
    """Read a grid of views: HCI ``input_CamNNN`` (NNN = cols * row + col), Stanford
    ``out_YY_XX_...``, numbered files (row-major) with ``grid=(rows, cols)``, or an HDF5 light
    field (:mod:`lfcl.hdf5`, ``axes``); ``every`` keeps every k-th view along each direction
    (vertical, horizontal)."""
    from .hdf5 import is_hdf5

    if is_hdf5(path):
        return _read_h5_grid(path, every, load, axes)
    folder = Path(path)
    if not folder.is_dir():
        raise InputError(f"{folder}: no such folder")
    shape = grid_shape(folder, grid)
    if shape is None:
        raise InputError(f"{folder}: not a grid of views (HCI with parameters.cfg, Stanford out_YY_XX_*, or give "
                         "--grid ROWSxCOLS for numbered files)")
    rows, cols = shape
    ey, ex = (int(every[0]), int(every[1]))
    if ey < 1 or ex < 1:
        raise InputError(f"--every must be >= 1 both ways, got {ey}x{ex}")
    files = _image_files(folder)
    if len(files) != rows * cols:
        raise InputError(f"{folder}: {len(files)} image files, a {rows} x {cols} grid needs {rows * cols}")
    stems = [f.stem for f in files]
    coords = None
    result = GridFolder(folder, [], "numbered", (rows, cols), (ey, ex))
    if all(_STANFORD.match(s) for s in stems):
        result.scheme = "stanford"
        table: dict = {}
        for f in files:
            g = _STANFORD.match(f.stem).groups()  # type: ignore[union-attr]
            table[(int(g[0]), int(g[1]))] = (f, float(g[2]), float(g[3]))
        rkeys = sorted({k[0] for k in table})
        ckeys = sorted({k[1] for k in table})
        grid_files = [[table[(rk, ck)][0] for ck in ckeys] for rk in rkeys]
        coords = np.array([[table[(rk, ck)][1:] for ck in ckeys] for rk in rkeys])
        result.digits = len(_STANFORD.match(files[0].stem).group(2))  # type: ignore[union-attr]
    else:
        _, indices, matches = _classify(files)
        if matches is None:
            raise InputError(f"{folder}: file names carry no view numbers; name them 0001.png ... row-major")
        order = sorted(range(len(files)), key=lambda i: indices[i])
        if len({indices[i] for i in order}) != len(order):
            raise InputError(f"{folder}: two files share a view number; remove the duplicates")
        flat = [files[i] for i in order]
        grid_files = [flat[i * cols : (i + 1) * cols] for i in range(rows)]
        m = matches[order[0]]
        result.scheme = "hci" if m.group(1) == "input_Cam" else "numbered"
        result.prefix, result.suffix, result.digits = m.group(1), m.group(3), len(m.group(2))
        result.base_index = indices[order[0]]
    result.files = [row[::ex] for row in grid_files[::ey]]
    if coords is not None:
        result.stanford_coords = coords[::ey, ::ex]
    if min(result.shape) < 1:
        raise InputError(f"{folder}: no views left after --every {ey}x{ex}")
    if load:
        flat_views = _load_views([f for row in result.files for f in row])
        result.views = flat_views.reshape(result.shape + flat_views.shape[1:])
    return result


def _read_h5_grid(path, every: tuple[int, int], load: bool, axes: str | None) -> GridFolder:
    from .hdf5 import open_light_field

    lf = open_light_field(path, axes)
    rows, cols = lf.grid
    ey, ex = (int(every[0]), int(every[1]))
    if ey < 1 or ex < 1:
        raise InputError(f"--every must be >= 1 both ways, got {ey}x{ex}")
    files: list[list[ViewSource]] = [[lf.view(i, j) for j in range(cols)[::ex]] for i in range(rows)[::ey]]
    result = GridFolder(lf.path, files, "numbered", (rows, cols), (ey, ex), prefix=f"{lf.path.stem}_",
                        digits=max(3, len(str(rows * cols))), output_extension=lf.output_extension)
    if load:
        flat_views = _load_views([f for row in result.files for f in row])
        result.views = flat_views.reshape(result.shape + flat_views.shape[1:])
    return result


def grid_output_names(folder: GridFolder, rates: tuple[int, int]) -> list[list[str]]:
    """File names of the dense grid: HCI numbering of the dense grid, Stanford coordinates
    interpolated bilinearly, or row-major numbers, in the input's format."""
    ry, rx = rates
    r, c = folder.shape
    rows, cols = (r - 1) * ry + 1, (c - 1) * rx + 1
    ext = folder.extension
    if folder.scheme == "stanford" and folder.stanford_coords is not None:
        coords = folder.stanford_coords
        yr = np.arange(rows) / ry
        xc = np.arange(cols) / rx
        out = []
        for i in range(rows):
            line = []
            for j in range(cols):
                y = _bilinear(coords[..., 0], yr[i], xc[j])
                x = _bilinear(coords[..., 1], yr[i], xc[j])
                line.append(f"out_{i:02d}_{j:02d}_{y:.6f}_{x:.6f}_{ext}")
            out.append(line)
        return out
    digits = max(folder.digits, len(str(rows * cols - 1)))
    base = folder.base_index
    return [[f"{folder.prefix}{base + i * cols + j:0{digits}d}{folder.suffix}{ext}" for j in range(cols)]
            for i in range(rows)]


def _bilinear(values: np.ndarray, y: float, x: float) -> float:
    r, c = values.shape
    i0, j0 = min(int(np.floor(y)), r - 1), min(int(np.floor(x)), c - 1)
    i1, j1 = min(i0 + 1, r - 1), min(j0 + 1, c - 1)
    fy, fx = y - i0, x - j0
    top = values[i0, j0] * (1 - fx) + values[i0, j1] * fx
    bottom = values[i1, j0] * (1 - fx) + values[i1, j1] * fx
    return float(top * (1 - fy) + bottom * fy)
