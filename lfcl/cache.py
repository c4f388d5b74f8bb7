"""The one cache layer: per-context memoisation in memory, and a bounded disk cache.

* :func:`context_cached` memoises a function whose first argument is a ``cl.Context`` (the
  programs, kernels, FFT plans and device filter spectra are all built this way), in the
  spirit of pyopencl's ``context_dependent_memoize``: the entries of a context live as
  long as the context does (weak keys), each function keeps at most ``maxsize`` entries per
  context, least recently used evicted first (like pyvkfft's bounded plan cache).
* :func:`clear_caches` empties every such cache, the frame caches and lfcl's queues.
* :class:`DiskCache` stores arrays under ``LFCL_CACHE_DIR`` (default
  ``~/.cache/lfcl``), with a size cap (``LFCL_CACHE_MB``, default 1024 MB) and
  least-recently-used eviction; ``lfcl cache`` shows and clears it.
"""

from __future__ import annotations

import functools
import os
import weakref
from collections import OrderedDict
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

__all__ = ["context_cached", "clear_caches", "register_clear", "BoundedMemo", "DiskCache", "disk_cache", "cache_dir"]

F = TypeVar("F", bound=Callable[..., Any])

_CLEARERS: list[Callable[[], None]] = []


def register_clear(fn: Callable[[], None]) -> None:
    """Have :func:`clear_caches` call ``fn`` (used by caches that are not per context)."""
    _CLEARERS.append(fn)


def clear_caches() -> None:
    """Forget every compiled program, plan, uploaded filter, frame and lfcl-made queue.

    Device memory and contexts held only by these caches are released; the disk cache is
    kept (``DiskCache.clear`` or ``lfcl cache --clear`` empties it)."""
    for fn in list(_CLEARERS):
        fn()


def context_cached(maxsize: int | None = None, key: Callable[..., Any] | None = None) -> Callable[[F], F]:
    """Memoise ``fn(context, *args)`` per context (weakly) and per argument tuple (or per
    ``key(*args, **kwargs)`` where the arguments are not hashable)."""

    def decorate(fn: F) -> F:
        store: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

        @functools.wraps(fn)
        def wrapper(context, *args, **kwargs):
            per_context = store.get(context)
            if per_context is None:
                per_context = store[context] = OrderedDict()
            k = key(*args, **kwargs) if key is not None else (args, tuple(sorted(kwargs.items())))
            if k in per_context:
                per_context.move_to_end(k)
                return per_context[k]
            value = fn(context, *args, **kwargs)
            per_context[k] = value
            if maxsize is not None and len(per_context) > maxsize:
                per_context.popitem(last=False)
            return value

        def cache_info() -> dict:
            return {"contexts": len(store), "entries": sum(len(v) for v in store.values())}

        wrapper.cache_clear = store.clear  # type: ignore[attr-defined]
        wrapper.cache_info = cache_info  # type: ignore[attr-defined]
        register_clear(store.clear)
        return wrapper  # type: ignore[return-value]

    return decorate


class BoundedMemo:
    """A memo of dicts of arrays, least recently used evicted beyond ``max_bytes``."""

    def __init__(self, max_bytes: int):
        self.max_bytes = max_bytes
        self._items: OrderedDict = OrderedDict()

    @staticmethod
    def _nbytes(value: dict[str, np.ndarray]) -> int:
        return sum(a.nbytes for a in value.values())

    def get(self, key, build: Callable[[], dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
        if key in self._items:
            self._items.move_to_end(key)
            return self._items[key]
        value = build()
        self._items[key] = value
        total = sum(self._nbytes(v) for v in self._items.values())
        while total > self.max_bytes and len(self._items) > 1:
            _, old = self._items.popitem(last=False)
            total -= self._nbytes(old)
        return value

    def clear(self) -> None:
        self._items.clear()

    def __len__(self) -> int:
        return len(self._items)


def cache_dir() -> Path:
    """Where the disk cache lives: ``LFCL_CACHE_DIR``, else ``$XDG_CACHE_HOME/lfcl`` or ``~/.cache/lfcl``."""
    root = os.environ.get("LFCL_CACHE_DIR")
    if root:
        return Path(root)
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "lfcl"


def _cap_bytes() -> int:
    try:
        return int(float(os.environ.get("LFCL_CACHE_MB", "1024")) * 1e6)
    except ValueError:
        return int(1024e6)


class DiskCache:
    """``.npz`` files in a folder, at most ``cap`` bytes, least recently used evicted.

    Reading a file touches its modification time, which is what eviction orders by (access
    times are unreliable: many file systems mount with ``noatime``).  Writes are atomic
    (temporary name, then rename); a read-only or full disk is not an error: the caller
    just computes again.
    """

    def __init__(self, root: Path | None = None, cap: int | None = None):
        self._root = root
        self._cap = cap

    @property
    def root(self) -> Path:
        return self._root if self._root is not None else cache_dir()

    @property
    def cap(self) -> int:
        return self._cap if self._cap is not None else _cap_bytes()

    def files(self) -> list[Path]:
        try:
            return sorted((p for p in self.root.glob("*.npz") if p.is_file()), key=lambda p: p.stat().st_mtime)
        except OSError:
            return []

    def size(self) -> int:
        return sum(p.stat().st_size for p in self.files())

    def load(self, name: str) -> dict[str, np.ndarray] | None:
        path = self.root / name
        try:
            with np.load(path) as data:
                arrays = {k: data[k] for k in data.files}
            os.utime(path)  # most recently used
            return arrays
        except (OSError, ValueError, KeyError, EOFError):
            return None

    def store(self, name: str, arrays: dict[str, np.ndarray]) -> None:
        path = self.root / name
        tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.npz")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            np.savez(tmp, allow_pickle=False, **arrays)  # float64 kernels do not compress (556 -> 458 MB, 30 s)
            if tmp.stat().st_size > self.cap:
                tmp.unlink()
                return  # larger than the whole cache: not worth keeping
            os.replace(tmp, path)
        except OSError:
            try:
                tmp.unlink()
            except OSError:
                pass
            return
        self.evict()

    def evict(self) -> None:
        """Delete least recently used files until the folder is within the cap."""
        files = self.files()
        total = sum(p.stat().st_size for p in files)
        for p in files:
            if total <= self.cap:
                break
            try:
                size = p.stat().st_size
                p.unlink()
                total -= size
            except OSError:
                pass

    def clear(self) -> int:
        """Delete every cached file; returns the bytes freed."""
        freed = 0
        for p in self.files():
            try:
                freed += p.stat().st_size
                p.unlink()
            except OSError:
                pass
        return freed

    def load_or_build(self, name: str, builder: Callable[[], dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
        arrays = self.load(name)
        if arrays is None:
            arrays = builder()
            self.store(name, arrays)
        return arrays


disk_cache = DiskCache()
