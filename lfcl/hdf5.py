"""HDF5 light fields: one dataset that holds a row or a grid of views, read a band of image
rows at a time (h5py reads only the hyperslab asked for, so the light field is never held).

A light field is named ``FILE.h5`` (its one dataset of 3 to 5 dimensions, or the first of
``DATASETS`` found) or ``FILE.h5::NAME`` (the dataset NAME, groups with ``/``).  Its axes
are letters: ``v`` the grid's rows (top first), ``u`` its columns (left first, for a row of
cameras the one view axis), ``y`` and ``x`` the image's, ``c`` the channels.  Where they are
not given (``axes=``, ``--h5-axes``): 5-D ``vuyxc`` (the layout of HCI's 2013 benchmark,
``LF`` of 9 x 9 x 768 x 768 x 3), 4-D ``uyxc`` when the last axis has at most 4 entries,
else ``vuyx`` (a grey grid), 3-D ``uyx``.  Each view is an :class:`H5View`, which lfcl
takes wherever it takes an image file (:class:`lfcl.stream.BandReader`,
:func:`lfcl.io.read_image`), so rows and grids in HDF5 stream, resume and evaluate as
folders do.  The output is a folder of images named ``STEM_NNNN`` (PNG for 8 and 16 bits,
EXR for floats); h5py is optional (``pip install 'lfcl[hdf5]'``).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["EXTENSIONS", "DATASETS", "pixel_type", "image_size", "H5View", "is_hdf5", "split_name", "LightFieldH5",
           "open_light_field"]

EXTENSIONS = (".h5", ".hdf5", ".he5")
DATASETS = ("LF", "lf", "light_field", "data")  # looked for, in this order, where a file holds several
AXES = "vuyxc"
_KINDS = {np.dtype(np.uint8), np.dtype(np.uint16), np.dtype(np.float16), np.dtype(np.float32)}


def split_name(path: str | os.PathLike) -> tuple[Path, str | None]:
    """``FILE.h5::NAME`` -> (FILE.h5, NAME); a plain path -> (path, None)."""
    text = os.fspath(path)
    if "::" in text:
        file, name = text.split("::", 1)
        return Path(file), name or None
    return Path(text), None


def is_hdf5(path: str | os.PathLike) -> bool:
    """True for a name lfcl reads as an HDF5 light field (``.h5``, ``.hdf5``, ``.he5``, with
    or without ``::DATASET``)."""
    file, _ = split_name(path)
    return file.suffix.lower() in EXTENSIONS


def pixel_type(dtype) -> np.dtype:
    """The type lfcl reads a dataset's pixels as: its own, in this machine's byte order, where
    that is uint8, uint16, float16 or float32; float32 otherwise."""
    native = np.dtype(dtype).newbyteorder("=")
    return native if native in _KINDS else np.dtype(np.float32)


def image_size(axes: str, shape: tuple[int, ...]) -> tuple[int, int, int]:
    """(height, width, channels) of each view of a dataset with these axes and shape."""
    size = dict(zip(axes, shape))
    return size["y"], size["x"], size.get("c", 1)


def _h5py():
    try:
        import h5py
    except ImportError as exc:  # pragma: no cover - depends on the install
        from .io import InputError

        raise InputError(f"reading HDF5 light fields needs h5py: pip install 'lfcl[hdf5]' ({exc})") from None
    return h5py


@dataclass(frozen=True)
class H5View:
    """One view of an HDF5 light field: ``index`` along its view axes (v, u), where it has them."""

    path: Path
    dataset: str
    axes: str
    index: tuple[int, ...]

    @property
    def name(self) -> str:
        return f"{self.path.name}::{self._within}"

    @property
    def _within(self) -> str:
        return f"{self.dataset}[{', '.join(str(i) for i in self.index)}]"

    @property
    def suffix(self) -> str:
        return self.path.suffix

    def resolve(self) -> H5View:
        return replace(self, path=self.path.resolve())

    def __str__(self) -> str:
        return f"{self.path}::{self._within}"

    def selection(self, rows: slice = slice(None)) -> tuple[Any, ...]:
        """The dataset's index for this view's image rows ``rows``, in the dataset's axis order."""
        picks = dict(zip((a for a in self.axes if a in "vu"), self.index))
        return tuple(picks[a] if a in picks else rows if a == "y" else slice(None) for a in self.axes)

    def read(self, dataset, rows: slice = slice(None)) -> np.ndarray:
        """Rows of the view from an open h5py dataset: (rows, W, C) in lfcl's pixel types."""
        block = np.asarray(dataset[self.selection(rows)])
        kept = [a for a in self.axes if a not in "vu"]  # the order of the block's axes
        if "c" not in kept:
            block, kept = block[..., None], kept + ["c"]
        return np.transpose(block, [kept.index(a) for a in "yxc"]).astype(pixel_type(block.dtype))


@dataclass
class LightFieldH5:
    """What :func:`open_light_field` found: the dataset, its axes and the grid of views."""

    path: Path
    dataset: str
    axes: str
    shape: tuple[int, ...]
    dtype: np.dtype

    @property
    def grid(self) -> tuple[int, int]:
        """(rows, cols) of views; (1, n) for a row."""
        size = dict(zip(self.axes, self.shape))
        return size.get("v", 1), size.get("u", 1)

    @property
    def image(self) -> tuple[int, int, int]:
        return image_size(self.axes, self.shape)

    def view(self, i: int, j: int) -> H5View:
        index = tuple(i if a == "v" else j for a in self.axes if a in "vu")
        return H5View(self.path, self.dataset, self.axes, index)

    @property
    def output_extension(self) -> str:
        return ".png" if self.dtype in (np.dtype(np.uint8), np.dtype(np.uint16)) else ".exr"


def _default_axes(shape: tuple[int, ...]) -> str:
    if len(shape) == 5:
        return "vuyxc"
    if len(shape) == 4:
        return "uyxc" if shape[-1] <= 4 else "vuyx"
    if len(shape) == 3:
        return "uyx"
    raise ValueError(f"a light field dataset has 3 to 5 axes, this one {len(shape)} ({shape})")


def _check_axes(axes: str, shape: tuple[int, ...], where: str) -> str:
    from .io import InputError

    axes = axes.lower()
    if len(axes) != len(shape) or len(set(axes)) != len(axes) or set(axes) - set(AXES) or not {"y", "x"} <= set(axes) \
            or not set(axes) & {"u", "v"}:
        raise InputError(f"{where}: axes {axes!r} do not fit a dataset of shape {shape}; give one letter per axis "
                         "from v (grid rows), u (columns, or a row's views), y, x, c, e.g. --h5-axes vuyxc")
    return axes


def open_light_field(path: str | os.PathLike, axes: str | None = None) -> LightFieldH5:
    """The light field of ``FILE.h5`` or ``FILE.h5::NAME``: its dataset, axes, grid and pixel
    type, with one-line errors naming the file and the fix."""
    from .io import InputError

    file, name = split_name(path)
    if not file.is_file():
        raise InputError(f"{file}: no such file")
    h5py = _h5py()
    try:
        handle = h5py.File(file, "r")
    except OSError as exc:
        raise InputError(f"{file}: cannot read as HDF5 ({exc})") from None
    with handle:
        if name is None:
            found: list[str] = []
            handle.visititems(lambda key, item: found.append(key)
                              if isinstance(item, h5py.Dataset) and 3 <= item.ndim <= 5 else None)
            named = [d for d in DATASETS if d in found]
            if named:
                name = named[0]
            elif len(found) == 1:
                name = found[0]
            else:
                listed = ", ".join(found) or "none"
                raise InputError(f"{file}: {'no' if not found else 'several'} datasets of 3 to 5 axes ({listed}); "
                                 f"name one as {file}::NAME")
        if name not in handle or not isinstance(handle[name], h5py.Dataset):
            raise InputError(f"{file}: no dataset {name!r}; name one that holds the views as {file}::NAME")
        dataset = handle[name]
        shape, dtype = tuple(int(s) for s in dataset.shape), np.dtype(dataset.dtype).newbyteorder("=")
    where = f"{file}::{name}"
    if dtype.kind not in "uf" or (dtype.kind == "u" and dtype.itemsize > 2):
        raise InputError(f"{where}: pixel type {dtype} is not an image's (uint8, uint16 or float)")
    try:
        chosen = _check_axes(axes if axes is not None else _default_axes(shape), shape, where)
    except ValueError as exc:
        raise InputError(f"{where}: {exc}; give --h5-axes") from None
    return LightFieldH5(file, name, chosen, shape, dtype)


class _OpenFiles:
    """h5py files and datasets opened once per reader (a band reads every view of one file)."""

    def __init__(self):
        self._files: dict = {}

    def dataset(self, view: H5View):
        key = (view.path, view.dataset)
        if key not in self._files:
            handle = _h5py().File(view.path, "r")
            self._files[key] = (handle, handle[view.dataset])
        return self._files[key][1]

    def close(self) -> None:
        for handle, _ in self._files.values():
            handle.close()
        self._files = {}


def read_view(view: H5View) -> np.ndarray:
    """The whole view (H, W, C)."""
    files = _OpenFiles()
    try:
        return view.read(files.dataset(view))
    finally:
        files.close()
