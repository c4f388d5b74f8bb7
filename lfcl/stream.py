"""Bounded memory, streaming and resume: a folder of views in, a folder of views out, in bands.

Nothing holds the light field.  The inputs are read as bands of image rows (OpenImageIO
scanlines, each file kept open and read forward: PNG decodes sequentially), each band goes
through the row pass (:class:`lfcl.pipeline.RowPass`, solved locally or by Dask workers), and
its rows of every output view are written into a **work store**: one file per output view
in the output folder's ``.lfcl-work/``, allocated in full before the first band (so a full
disk is found before any work, as a clean ``OSError``), written band by band at its offset.
The store is both the reorder buffer (bands may finish in any order) and the resume state:
``.lfcl-work/state.json`` lists the finished bands; ``--resume`` skips them.  Every output
image is then written from the store in increasing row order under a temporary name
(``.NAME.partial.EXT``) and renamed when complete, and the work folder is removed.  An
interrupted run (Ctrl-C, kill -9, a full disk) never leaves a half-written image under a
final name; the same command with ``--resume`` finishes it with the same result.

Memory: a band's rows of the inputs and the outputs, its EPIs and the solver's planes;
:func:`band_rows` sizes bands from a byte budget.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .io import ViewSource

__all__ = [
    "BandReader", "StoreColumns", "RollingReader", "WorkStore", "sample_rows", "sample_columns", "band_rows",
    "peak_rss_bytes", "current_rss_bytes", "write_from_store", "default_memory", "parse_memory", "WORK_DIR",
]

WORK_DIR = ".lfcl-work"


def peak_rss_bytes() -> int:
    """Peak resident memory of this process so far (Linux reports KiB)."""
    import resource

    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return int(peak if os.uname().sysname == "Darwin" else peak * 1024)


def current_rss_bytes() -> int:
    """Resident memory of this process now (Linux /proc; else the peak so far)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return peak_rss_bytes()


def default_memory() -> int:
    """A quarter of the available memory, at most 8 GB (MemAvailable, else 2 GB)."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(min(8e9, int(line.split()[1]) * 1024 / 4))
    except OSError:
        pass
    return int(2e9)


def parse_memory(text: str) -> int:
    """'2GB', '512MB', '1.5G', '800M' or a number of bytes -> bytes."""
    t = text.strip().upper().rstrip("B")
    scale = {"K": 1e3, "M": 1e6, "G": 1e9, "T": 1e12}
    try:
        value = float(t[:-1]) * scale[t[-1]] if t and t[-1] in scale else float(t)
    except ValueError:
        raise ValueError(f"--memory {text!r}: expected a size like 2GB or 512MB") from None
    if value < 16e6:
        raise ValueError(f"--memory {text!r}: at least 16MB")
    return int(value)


def band_rows(budget: int, *, n_in: int, n_out: int, width: int, channels: int, epi_pixels: int,
              planes_per_epi: int, height: int, itemsize: int = 1, in_use: int = 0) -> int:
    """Image rows per band so that the process stays within ``budget`` bytes.

    ``in_use``: what the process holds already (the interpreter, the libraries, the frame
    spectra, the device's filters and workspace: measured after they were made).  Per image
    row: the inputs and outputs as float32 and in their own dtype, two bands at a time (one
    solved while the next is prepared), the EPIs (``channels`` of ``epi_pixels`` each) times
    the host planes per EPI, and the guide's render.  Raises when not even one row fits."""
    per_row = 2 * ((n_in + 2 * n_out) * width * channels * (4 + itemsize) + channels * epi_pixels * 4 * planes_per_epi)
    free = 0.9 * budget - in_use
    if free < per_row:
        raise ValueError(f"--memory {budget / 1e6:.0f}MB is too little: lfcl holds {in_use / 1e6:.0f} MB before the "
                         f"first band and a row needs {per_row / 1e6:.1f} MB more; give at least "
                         f"{(in_use + 8 * per_row) / 0.9 / 1e6:.0f}MB")
    return int(max(1, min(height, free // per_row)))


class BandReader:
    """Bands of image rows of a list of image files, each file read forward and kept open;
    ``window=(rows, cols)`` (slices) reads only that part of the images.  An entry may be a
    view of an HDF5 light field (:class:`lfcl.hdf5.H5View`): its rows are read from the
    dataset's hyperslab."""

    def __init__(self, files: Sequence[ViewSource], window: tuple[slice, slice] | None = None):
        import OpenImageIO as oiio

        from .hdf5 import H5View, _OpenFiles, image_size, pixel_type

        self.files = list(files)
        self._inputs: list = []
        self._h5 = _OpenFiles()
        self.spec = None
        sizes = []
        kinds = {oiio.UINT8: np.uint8, oiio.UINT16: np.uint16, oiio.HALF: np.float16}
        for f in self.files:
            if isinstance(f, H5View):
                dataset = self._h5.dataset(f)
                self._inputs.append(dataset)
                sizes.append((*image_size(f.axes, dataset.shape), pixel_type(dataset.dtype)))
                continue
            inp = oiio.ImageInput.open(str(f))
            if inp is None:
                self.close()
                raise OSError(f"{f}: cannot read as an image ({oiio.geterror() or 'unknown error'})")
            self._inputs.append(inp)
            spec = inp.spec()
            sizes.append((spec.height, spec.width, spec.nchannels,
                          np.dtype(kinds.get(spec.format.basetype, np.float32))))
        self.height, self.width, self.channels, self.dtype = sizes[0]
        self._format = {np.dtype(np.uint8): "uint8", np.dtype(np.uint16): "uint16",
                        np.dtype(np.float16): "half"}.get(self.dtype, "float")
        for f, (h, w, c, _) in zip(self.files, sizes):
            if (h, w, c) != (self.height, self.width, self.channels):
                self.close()
                raise OSError(f"{f}: size {w}x{h} with {c} channel(s) differs from "
                              f"{self.files[0].name} ({self.width}x{self.height}, {self.channels}); views must match")
        self.full_height, self.full_width = self.height, self.width
        rows, cols = window or (slice(0, self.height), slice(0, self.width))
        self._oy, self._cols = rows.start or 0, cols
        self.height = (rows.stop or self.height) - self._oy
        self.width = len(range(*cols.indices(self.full_width)))

    def read(self, y0: int, y1: int) -> np.ndarray:
        """Rows y0:y1 (of the window) of every file: (n, y1 - y0, W, C) in the files' dtype
        (forward reads)."""
        from .hdf5 import H5View

        out = np.empty((len(self.files), y1 - y0, self.width, self.channels), self.dtype)
        for k, (f, inp) in enumerate(zip(self.files, self._inputs)):
            if isinstance(f, H5View):
                band = f.read(inp, slice(y0 + self._oy, y1 + self._oy))[:, self._cols]
            else:
                band = inp.read_scanlines(0, 0, y0 + self._oy, y1 + self._oy, 0, 0, self.channels, self._format)
                if band is None:
                    raise OSError(f"{f}: failed to decode rows {y0}..{y1} ({inp.geterror()})")
                band = np.asarray(band).reshape(y1 - y0, self.full_width, self.channels)[:, self._cols]
            if band.dtype.kind == "f" and not np.all(np.isfinite(band)):
                raise OSError(f"{f}: NaN/Inf pixel(s) in rows {y0}..{y1}; fix or mask them before reconstruction")
            out[k] = band
        return out

    def close(self) -> None:
        from .hdf5 import H5View

        for f, inp in zip(self.files, self._inputs):
            if not isinstance(f, H5View):
                inp.close()
        self._inputs = []
        self._h5.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


@dataclass
class WorkStore:
    """One preallocated raw file per output view, (H, W, C) in the output dtype, written by
    bands at their offset; ``state.json`` lists the finished bands (the resume state)."""

    root: Path
    views: int
    height: int
    width: int
    channels: int
    dtype: np.dtype
    key: dict  # what the stored bands were computed with: a resume must match it

    @property
    def row_bytes(self) -> int:
        return self.width * self.channels * np.dtype(self.dtype).itemsize

    @staticmethod
    def stored_rows(root: Path) -> int | None:
        """The band height an interrupted run in ``root`` used (its bands are what resumes)."""
        try:
            return int(json.loads((root / "state.json").read_text())["key"]["rows"])
        except (OSError, ValueError, KeyError, TypeError):
            return None

    def path(self, k: int) -> Path:
        return self.root / f"view_{k:05d}.raw"

    @property
    def state_path(self) -> Path:
        return self.root / "state.json"

    def open(self, resume: bool) -> set[tuple[int, int]]:
        """Create (or, resuming, reopen) the store; returns the bands already finished."""
        if resume and self.state_path.is_file():
            state = json.loads(self.state_path.read_text())
            if state.get("key") != json.loads(json.dumps(self.key, default=float)):
                raise ValueError(f"{self.root.parent}: --resume with other settings than the interrupted run "
                                 "(input, rate, options); run without --resume to start again")
            if all(self.path(k).is_file() and self.path(k).stat().st_size == self.height * self.row_bytes
                   for k in range(self.views)):
                return {(int(b[0]), int(b[1])) for b in state["done"]}
        if self.root.exists():
            shutil.rmtree(self.root)
        self.root.mkdir(parents=True)
        size = self.height * self.row_bytes
        try:
            for k in range(self.views):
                fd = os.open(self.path(k), os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
                try:
                    _allocate(fd, size)
                finally:
                    os.close(fd)
            self._write_state(set())
        except OSError:
            self.remove()  # nothing was done yet: leave nothing behind
            raise
        return set()

    def write_band(self, y0: int, y1: int, band: np.ndarray) -> None:
        """band (views, y1 - y0, W, C) in the store's dtype."""
        band = np.ascontiguousarray(band, dtype=self.dtype)
        for k in range(self.views):
            fd = os.open(self.path(k), os.O_WRONLY)
            try:
                data = band[k].tobytes()
                offset = y0 * self.row_bytes
                while data:
                    written = os.pwrite(fd, data, offset)
                    data, offset = data[written:], offset + written
                os.fsync(fd)
            finally:
                os.close(fd)

    def mark_done(self, done: set[tuple[int, int]]) -> None:
        self._write_state(done)

    def _write_state(self, done: set[tuple[int, int]]) -> None:
        tmp = self.root / ".state.json.tmp"
        tmp.write_text(json.dumps({"key": self.key, "done": sorted(done)}, default=float))
        os.replace(tmp, self.state_path)

    def view(self, k: int) -> np.memmap:
        """View k as a read-only memory map (reads never fault on a full disk)."""
        return np.memmap(self.path(k), dtype=self.dtype, mode="r", shape=(self.height, self.width, self.channels))

    def remove(self) -> None:
        shutil.rmtree(self.root, ignore_errors=True)


def _allocate(fd: int, size: int) -> None:
    """Reserve the bytes now, so a full disk fails here and not in the middle of the run."""
    if size == 0:
        return
    try:
        os.posix_fallocate(fd, 0, size)
    except AttributeError:  # pragma: no cover - not on macOS
        os.ftruncate(fd, size)
    except OSError as exc:
        if exc.errno in (errno.EOPNOTSUPP, errno.EINVAL):  # a file system without fallocate
            os.ftruncate(fd, size)
        else:
            raise


def bands(height: int, rows: int) -> Iterator[tuple[int, int]]:
    for y0 in range(0, height, rows):
        yield y0, min(height, y0 + rows)


def _ensure_space(folder: Path, needed: int, what: Path) -> None:
    """Refuse to start a file the disk cannot hold (OpenImageIO's PNG writer reports success
    on a full disk and leaves a truncated file: measured on a 1.2 MB tmpfs)."""
    try:
        st = os.statvfs(folder)
    except (OSError, AttributeError):  # pragma: no cover - not on this platform
        return
    if st.f_bavail * st.f_frsize < needed:
        raise OSError(errno.ENOSPC, "No space left on device", str(what))


def _verify(path: Path, expected: np.ndarray) -> None:
    """Read a written file back: it must decode to exactly what was written."""
    from .io import read_image

    try:
        back = read_image(path)
    except Exception as exc:  # noqa: BLE001 - any failure to decode is a failed write
        raise OSError(errno.EIO, f"wrote an unreadable file ({exc})", str(path)) from None
    if back.shape != expected.shape or not np.array_equal(back, expected):
        raise OSError(errno.ENOSPC if _low_on_space(path.parent) else errno.EIO,
                      "the file read back differs from what was written", str(path))


def _low_on_space(folder: Path) -> bool:
    try:
        st = os.statvfs(folder)
        return st.f_bavail * st.f_frsize < 1 << 20
    except OSError:
        return False


def write_from_store(store: WorkStore, names: Sequence[str], out_dir: Path, rows_per_write: int = 64,
                     progress=None, transposed: bool = False) -> None:
    """Every output view from the store, scanlines in increasing order, under a temporary
    name renamed when complete and only after it was read back intact.  ``transposed``: the
    store holds the images transposed (a grid's vertical pass)."""
    import OpenImageIO as oiio

    types = {np.dtype(np.uint8): oiio.UINT8, np.dtype(np.uint16): oiio.UINT16,
             np.dtype(np.float16): oiio.HALF, np.dtype(np.float32): oiio.FLOAT}
    for k, name in enumerate(names):
        final = out_dir / name
        tmp = final.with_name(f".{final.stem}.partial{final.suffix}")
        data = store.view(k)
        if transposed:
            data = np.swapaxes(data, 0, 1)
        height, width = data.shape[:2]
        # the raw size plus a little: compressed formats are smaller, PNG adds a byte per row
        _ensure_space(out_dir, int(store.height * store.row_bytes * 1.01) + (64 << 10), final)
        out = oiio.ImageOutput.create(str(tmp))
        if out is None:
            raise OSError(f"{final}: no writer for this format ({oiio.geterror()})")
        try:
            spec = oiio.ImageSpec(width, height, store.channels, types[np.dtype(store.dtype)])
            if not out.open(str(tmp), spec):
                raise OSError(f"{final}: cannot open for writing ({out.geterror()})")
            for y0, y1 in bands(height, rows_per_write):
                if not out.write_scanlines(y0, y1, 0, np.ascontiguousarray(data[y0:y1])):
                    raise OSError(errno.ENOSPC if "space" in out.geterror().lower() else errno.EIO,
                                  f"{final}: write failed ({out.geterror()})")
            if not out.close():
                raise OSError(errno.EIO, f"{final}: write failed ({out.geterror()})")
            _verify(tmp, np.asarray(data))
            os.replace(tmp, final)
        finally:
            if tmp.exists():
                tmp.unlink()
        if progress is not None:
            progress.update(1)


class RollingReader:
    """Rows of a :class:`BandReader` on demand, for requests that only move forward (a band
    and the context rows around it): rows behind the request are dropped."""

    def __init__(self, reader: BandReader, chunk: int = 64):
        self.reader = reader
        self.chunk = chunk
        self.start = 0  # image row of buffer[:, 0]
        self.buffer = np.empty((len(reader.files), 0, reader.width, reader.channels), reader.dtype)

    def get(self, y0: int, y1: int) -> np.ndarray:
        y0, y1 = max(0, y0), min(self.reader.height, y1)
        if y0 < self.start:
            raise ValueError(f"rows {y0}..{y1} requested after row {self.start}: bands must move forward")
        end = self.start + self.buffer.shape[1]
        if y1 > end:
            read_from = max(end, y0)
            if read_from > end:  # skip ahead (a resumed run): drop the buffer
                self.buffer = self.buffer[:, :0]
                self.start = read_from
            fresh = self.reader.read(read_from, y1)
            self.buffer = np.concatenate([self.buffer, fresh], axis=1)
        drop = y0 - self.start
        if drop > 0:
            self.buffer = self.buffer[:, drop:]
            self.start = y0
        return self.buffer[:, y0 - self.start : y1 - self.start]


class StoreColumns:
    """Views kept in work stores, read as bands of image *columns* with each image transposed
    (y becomes x): the vertical pass of a grid reads the row pass's results this way."""

    def __init__(self, views: Sequence[tuple[WorkStore, int]]):
        self.views = list(views)
        store = self.views[0][0]
        self.height, self.width, self.channels, self.dtype = store.width, store.height, store.channels, store.dtype
        self.files = [s.path(k) for s, k in self.views]

    def read(self, y0: int, y1: int) -> np.ndarray:
        return np.stack([np.swapaxes(np.asarray(s.view(k)[:, y0:y1]), 0, 1) for s, k in self.views])

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def sample_rows(source, rows: int = 256) -> np.ndarray:
    """Every k-th image row of the views (at most ``rows`` of them), read in one forward pass:
    enough for the disparity-range estimate and the guide's photo-consistency scale.
    ``source``: a :class:`BandReader` or :class:`StoreColumns` (consumed: read from the top)."""
    with source as reader:
        step = max(1, reader.height // rows)
        keep = np.arange(0, reader.height, step)
        out = np.empty((len(reader.files), len(keep), reader.width, reader.channels), reader.dtype)
        i = 0
        for y0, y1 in bands(reader.height, 64):
            band = reader.read(y0, y1)
            sel = keep[(keep >= y0) & (keep < y1)]
            out[:, i : i + len(sel)] = band[:, sel - y0]
            i += len(sel)
    return out


def sample_columns(source, columns: int = 256) -> np.ndarray:
    """Every k-th image column of the views (at most ``columns``), each image transposed:
    (n, k, H, C), the sample :func:`sample_rows` takes of the same views read as
    :class:`StoreColumns`, here read from the images' rows in one forward pass (a grid's
    captured columns, before any pass has stored them)."""
    with source as reader:
        step = max(1, reader.width // columns)
        keep = np.arange(0, reader.width, step)
        out = np.empty((len(reader.files), len(keep), reader.height, reader.channels), reader.dtype)
        for y0, y1 in bands(reader.height, 64):
            out[:, :, y0:y1] = np.swapaxes(reader.read(y0, y1)[:, :, keep], 1, 2)
    return out
