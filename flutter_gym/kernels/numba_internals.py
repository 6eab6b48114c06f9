"""Every use of numba's private caching machinery, in one place.

flutter_gym gives a numba dispatcher its own on-disk cache (a folder, a file name, a
staleness stamp and an index key that :mod:`~flutter_gym.kernels.cache` chooses) and
guards it (a damaged entry is recompiled, a failed save keeps the compiled code in
memory). numba has no public API for either, so this module builds them from
``numba.core.caching`` and sets a dispatcher's ``_cache``.

What is used: ``_CacheLocator`` (subclassed), ``CompileResultCacheImpl`` (made without its
``__init__``, which would choose numba's own locator), ``FunctionCache`` (subclassed),
``IndexDataCacheFile`` and the attributes named in :data:`USED`; a dispatcher's ``_cache``
with ``load_overload(sig, target_context)`` / ``save_overload(sig, data)``. Their source is
identical in numba 0.59.1, 0.61.2, 0.64.0, 0.67.0 and 0.68.1 (``pyproject.toml`` pins that
range). :func:`problem` says what moved in another version; :mod:`~flutter_gym.kernels.cache`
then falls back to numba's public ``cache=True``.
"""

from __future__ import annotations

import inspect
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba

try:
    from numba.core import caching as _caching
except ImportError:  # pragma: no cover - numba moved the module
    _caching = None  # type: ignore[assignment]

__all__ = [
    "PROBLEM",
    "USED",
    "GuardedCache",
    "entry_files",
    "folder_cache",
    "cache_of",
    "guard_existing",
    "install",
    "problem",
    "python_tag",
]

#: What this module relies on: ``(object, attribute or parameters)``.
USED: tuple[tuple[str, tuple[str, ...]], ...] = (
    (
        "_CacheLocator",
        ("ensure_cache_path", "get_cache_path", "get_source_stamp", "get_disambiguator", "from_function"),
    ),
    ("CompileResultCacheImpl", ("reduce", "rebuild", "check_cachable", "locator", "filename_base")),
    (
        "FunctionCache",
        (
            "load_overload",
            "save_overload",
            "_load_overload",
            "_save_overload",
            "_index_key",
            "enable",
            "cache_path",
            "flush",
        ),
    ),
    ("IndexDataCacheFile.__init__", ("cache_path", "filename_base", "source_stamp")),
    ("IndexDataCacheFile()", ("_cache_path", "_index_name", "_data_name_pattern")),
    ("Dispatcher()", ("_cache",)),
)


def problem() -> str | None:
    """What of :data:`USED` is missing or different in the installed numba (None: all
    present, as in the versions checked)."""
    if _caching is None:
        return "numba.core.caching cannot be imported"
    missing = []
    for cls in ("_CacheLocator", "CompileResultCacheImpl", "FunctionCache", "IndexDataCacheFile"):
        if not isinstance(getattr(_caching, cls, None), type):
            missing.append(f"numba.core.caching.{cls}")
    if missing:
        return "missing " + ", ".join(missing)
    for owner, names in USED:
        if owner == "IndexDataCacheFile.__init__":
            params = list(inspect.signature(_caching.IndexDataCacheFile.__init__).parameters)[1:]
            if params != list(names):
                missing.append(f"IndexDataCacheFile({', '.join(params)}) instead of ({', '.join(names)})")
            continue
        try:
            if owner == "IndexDataCacheFile()":
                obj: Any = _caching.IndexDataCacheFile(cache_path="/", filename_base="probe", source_stamp=None)
            elif owner == "Dispatcher()":
                obj = numba.njit(_probe)
            else:
                obj = getattr(_caching, owner)
        except Exception as exc:  # a changed constructor
            missing.append(f"{owner} ({type(exc).__name__}: {exc})")
            continue
        missing += [f"{owner.rstrip('()')}.{n}" for n in names if not hasattr(obj, n)]
    if getattr(_caching.FunctionCache, "_impl_class", None) is not _caching.CompileResultCacheImpl:
        missing.append("FunctionCache._impl_class is not CompileResultCacheImpl")
    if not missing and not hasattr(getattr(numba.njit(_probe), "_cache", None), "load_overload"):
        missing.append("Dispatcher()._cache.load_overload")
    return ("missing or changed: " + ", ".join(missing)) if missing else None


def _probe() -> int:  # pragma: no cover - never compiled, only wrapped in a dispatcher
    return 0


#: :func:`problem` of the installed numba, at import.
PROBLEM = problem()

if PROBLEM is None:

    class _FolderLocator(_caching._CacheLocator):
        """A fixed folder; the staleness stamp is the one given."""

        def __init__(self, folder: str, stamp: Any, py_file: str) -> None:
            self._folder = folder
            self._stamp = stamp
            self._py_file = py_file  # read by numba's warning "Cannot cache compiled function"

        def ensure_cache_path(self) -> None:
            os.makedirs(self._folder, mode=0o700, exist_ok=True)

        def get_cache_path(self) -> str:
            return self._folder

        def get_source_stamp(self) -> Any:
            return self._stamp

        def get_disambiguator(self) -> str:
            return "0"

        @classmethod
        def from_function(cls, py_func: Any, py_file: str) -> None:
            return None

    class _FolderCache(_caching.FunctionCache):
        """numba's function cache in ``folder`` as ``<filename_base>.nbi`` / ``.nbc``, stale
        when the index's stamp differs from ``stamp``; index key numba's own (signature,
        target, hash of the bytecode and closure) or, given a ``tag``, ``(signature, target,
        tag)``."""

        def __init__(
            self, py_func: Any, folder: str, filename_base: str, stamp: Any, tag: tuple[Any, ...] | None
        ) -> None:
            self._name = repr(py_func)
            self._py_func = py_func
            impl = _caching.CompileResultCacheImpl.__new__(_caching.CompileResultCacheImpl)
            impl._lineno = py_func.__code__.co_firstlineno
            impl._locator = _FolderLocator(folder, stamp, py_func.__code__.co_filename)
            impl._filename_base = filename_base
            self._impl = impl
            self._cache_path = folder
            self._cache_file = _caching.IndexDataCacheFile(
                cache_path=folder, filename_base=filename_base, source_stamp=stamp
            )
            self._tag = tag
            self.enable()

        def _index_key(self, sig: Any, codegen: Any) -> tuple[Any, ...]:
            if self._tag is None:
                return super()._index_key(sig, codegen)
            return (sig, codegen.magic_tuple(), self._tag)


def folder_cache(
    py_func: Callable[..., Any], folder: Path, filename_base: str, stamp: Any, tag: tuple[Any, ...] | None = None
) -> Any:
    """A numba function cache for ``py_func`` in ``folder`` (see :class:`_FolderCache`);
    ``RuntimeError`` when :data:`PROBLEM` names one."""
    if PROBLEM is not None:
        raise RuntimeError(f"numba {numba.__version__}: caching internals {PROBLEM}")
    return _FolderCache(py_func, str(folder), filename_base, stamp, tag)


def entry_files(cache: Any) -> list[Path]:
    """The index and data files of a numba function cache (empty when unknown)."""
    cf = getattr(cache, "_cache_file", None)
    try:
        folder = Path(cf._cache_path)  # type: ignore[union-attr]
        pattern = cf._data_name_pattern.replace("{number:d}", "*")  # type: ignore[union-attr]
        return [folder / cf._index_name] + sorted(folder.glob(pattern))  # type: ignore[union-attr]
    except (AttributeError, TypeError):
        return []


class GuardedCache:
    """A dispatcher's cache that never fails the run: when loading an entry raises (a
    damaged file: ``EOFError``, ``UnpicklingError``, ...), ``on_damaged(files, exc)`` is
    told after its files are removed, and the function recompiles; when saving raises
    ``OSError`` (full disk, read-only), ``on_unsaved(cache_path, exc)`` is told and the
    compiled code stays in memory."""

    def __init__(
        self,
        inner: Any,
        on_damaged: Callable[[list[Path], BaseException], None],
        on_unsaved: Callable[[str, OSError], None],
    ) -> None:
        self._inner = inner
        self._on_damaged = on_damaged
        self._on_unsaved = on_unsaved

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)

    def load_overload(self, sig: Any, target_context: Any) -> Any:
        try:
            return self._inner.load_overload(sig, target_context)
        except Exception as exc:
            files = [f for f in entry_files(self._inner) if f.exists()]
            for f in files:
                try:
                    f.unlink()
                except OSError:
                    pass
            self._on_damaged(files, exc)
            return None

    def save_overload(self, sig: Any, data: Any) -> None:
        try:
            self._inner.save_overload(sig, data)
        except OSError as exc:
            self._on_unsaved(str(getattr(self._inner, "cache_path", "?")), exc)


def install(dispatcher: Any, cache: Any) -> None:
    """Make ``cache`` the on-disk cache of a numba dispatcher."""
    dispatcher._cache = cache


def cache_of(dispatcher: Any) -> Any:
    """A numba dispatcher's on-disk cache object (None when it has none)."""
    return getattr(dispatcher, "_cache", None)


def guard_existing(
    dispatcher: Any, on_damaged: Callable[[list[Path], BaseException], None], on_unsaved: Callable[[str, OSError], None]
) -> bool:
    """Guard the cache numba gave a ``cache=True`` dispatcher (the fallback); False when the
    dispatcher has no such cache."""
    cache = getattr(dispatcher, "_cache", None)
    if cache is None or not (hasattr(cache, "load_overload") and hasattr(cache, "save_overload")):
        return False
    if not isinstance(cache, GuardedCache) and hasattr(cache, "cache_path"):
        dispatcher._cache = GuardedCache(cache, on_damaged, on_unsaved)
        return True
    return False


def python_tag() -> str:
    """``pyXY``: numba's per-Python-version suffix of cache file names."""
    return f"py{sys.version_info[0]}{sys.version_info[1]}"
