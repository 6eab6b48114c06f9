"""Where compiled kernels live: a private cache directory, numba caches keyed by the
generated source, and the import of the generated module.

The generated source is written to a cache directory (``FLUTTER_GYM_CACHE``, default
``~/.cache/flutter_gym``) and numba's compiled functions are cached next to it, keyed by a
digest of the generated source and of the kernel modules, so only the first use of an
``N`` on a machine pays the compile time. Code is imported only from a directory owned by
the current user and not writable by group or others (the fallback when the home cache
cannot be written is a per-user directory, mode 0700, under the temporary directory); a
damaged numba cache entry is removed and recompiled (``CacheWarning``); a cache that cannot
be written (read-only, full disk) means compiling in memory, with one ``CacheWarning``.
"""

from __future__ import annotations

import contextlib
import getpass
import importlib.machinery
import importlib.util
import linecache
import os
import stat
import sys
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

import numba
from numba.core.caching import CompileResultCacheImpl, FunctionCache, IndexDataCacheFile, _CacheLocator
from numba.core.dispatcher import Dispatcher

__all__ = ["CacheWarning", "cache_dir", "exec_module", "guard_caches", "make_jit", "write_source"]


class CacheWarning(UserWarning):
    """The kernel cache could not be used as it is (damaged entry, unwritable directory)."""


class _Unwritable(Exception):
    """A cache directory that cannot be created or written (not a security problem)."""


_WARNED: set[str] = set()


def _warn_once(message: str) -> None:
    if message not in _WARNED:
        _WARNED.add(message)
        warnings.warn(message, CacheWarning, stacklevel=3)


def _private_dir_problem(path: Path, allow_symlink: bool) -> str | None:
    """What makes the existing ``path`` unsafe for code we import (None: a directory owned
    by the current user, not writable by group or others)."""
    st = os.stat(path) if allow_symlink else os.lstat(path)
    if stat.S_ISLNK(st.st_mode):
        return "is a symbolic link"
    if not stat.S_ISDIR(st.st_mode):
        return "is not a directory"
    if hasattr(os, "getuid") and st.st_uid != os.getuid():
        return f"is owned by uid {st.st_uid}, not by the current user (uid {os.getuid()})"
    if st.st_mode & 0o022:
        return f"is writable by group or others (mode {stat.S_IMODE(st.st_mode):04o})"
    return None


def _private_dir(path: Path, allow_symlink: bool = True) -> Path:
    """``path`` as a private cache directory: created with mode 0700 when missing, checked
    (owner, mode) and probed for writing. Raises ``PermissionError`` (unsafe: names the
    path and the problem) or ``_Unwritable``."""
    try:
        path.mkdir(mode=0o700, parents=True)
    except FileExistsError:
        pass
    except OSError as exc:
        raise _Unwritable(f"cannot create {path}: {exc}") from None
    problem = _private_dir_problem(path, allow_symlink)
    if problem is not None:
        raise PermissionError(f"flutter_gym kernel cache {path} {problem}: refusing to import code from it "
                              "(it must be owned by you and not group/world-writable, e.g. mode 0700)")
    try:
        fd, probe = tempfile.mkstemp(dir=path, prefix=".write_test")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise _Unwritable(f"cannot write to {path}: {exc}") from None
    return path


def _fallback_dir() -> Path:
    """The per-user fallback under the temporary directory."""
    user = str(os.getuid()) if hasattr(os, "getuid") else getpass.getuser()
    return Path(tempfile.gettempdir()) / f"flutter_gym_kernels-{user}"


def cache_dir() -> Path | None:
    """The kernel cache directory, or None: compile in memory (with one ``CacheWarning``).

    ``FLUTTER_GYM_CACHE`` when set (``ValueError`` when it is not a private directory), else
    ``~/.cache/flutter_gym``, else a per-user directory under the temporary directory (never
    a symbolic link). A directory is used only when it is owned by the current user and not
    writable by group or others; a new one is created with mode 0700."""
    root = os.environ.get("FLUTTER_GYM_CACHE")
    if root:
        try:
            return _private_dir(Path(root))
        except PermissionError as exc:
            raise ValueError(f"FLUTTER_GYM_CACHE={root!r}: {exc}") from None
        except _Unwritable as exc:
            _warn_once(f"flutter_gym: kernel cache unusable ({exc}); compiling in memory (not cached)")
            return None
    problems = []
    for path, allow_symlink in ((Path.home() / ".cache" / "flutter_gym", True), (_fallback_dir(), False)):
        try:
            return _private_dir(path, allow_symlink)
        except (PermissionError, _Unwritable) as exc:
            problems.append(str(exc))
    _warn_once(f"flutter_gym: no usable kernel cache ({'; '.join(problems)}); compiling in memory (not cached)")
    return None


class _GuardedCache:
    """A numba function cache that never fails the run: an entry that cannot be loaded is
    removed (warning naming its files) and recompiled; a failed save (full disk, read-only)
    warns once and keeps the compiled code in memory."""

    def __init__(self, inner: Any) -> None:
        self._inner = inner

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)

    def _entry_files(self) -> list[Path]:
        cf = getattr(self._inner, "_cache_file", None)
        if cf is None:
            return []
        folder = Path(cf._cache_path)
        return [folder / cf._index_name] + sorted(folder.glob(cf._data_name_pattern.replace("{number:d}", "*")))

    def load_overload(self, sig: Any, target_context: Any) -> Any:
        try:
            return self._inner.load_overload(sig, target_context)
        except Exception as exc:  # damaged entry: EOFError, UnpicklingError, ...
            files = [f for f in self._entry_files() if f.exists()]
            for f in files:
                try:
                    f.unlink()
                except OSError:
                    pass
            warnings.warn(f"flutter_gym: damaged numba cache entry {', '.join(map(str, files)) or '?'} "
                          f"({type(exc).__name__}: {exc}); removed it and recompiling", CacheWarning, stacklevel=2)
            return None

    def save_overload(self, sig: Any, data: Any) -> None:
        try:
            self._inner.save_overload(sig, data)
        except OSError as exc:  # ENOSPC, EROFS, EACCES: the compiled code is used from memory
            _warn_once(f"flutter_gym: cannot save to the kernel cache {getattr(self._inner, 'cache_path', '?')} "
                       f"({exc}); this run keeps the compiled kernels in memory")
def guard_caches(module: ModuleType) -> None:
    """Give every cached numba function of ``module`` (ordinary ``@njit(cache=True)`` code)
    the same guard as the kernels: a damaged entry is recompiled, a failed save warns."""
    for obj in list(vars(module).values()):
        if isinstance(obj, Dispatcher) and hasattr(obj, "_cache") and hasattr(obj._cache, "_cache_file"):
            obj._cache = _GuardedCache(obj._cache)


class _FolderLocator(_CacheLocator):
    """numba cache locator: a fixed folder; the stamp is the tag of the generated code."""

    def __init__(self, folder: Path, stamp: str, py_file: str) -> None:
        self._folder = str(folder)
        self._stamp = stamp
        self._py_file = py_file

    def ensure_cache_path(self) -> None:
        os.makedirs(self._folder, mode=0o700, exist_ok=True)

    def get_cache_path(self) -> str:
        return self._folder

    def get_source_stamp(self) -> str:
        return self._stamp

    def get_disambiguator(self) -> str:
        return "0"

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> None:
        return None


class _TaggedCache(FunctionCache):
    """numba's function cache for a kernel built by a factory (a closure over N and the
    generated step): entries named ``<module>.<function>`` in ``folder/__pycache__`` and keyed
    by the module name, whose digest covers the generated source and the kernel modules
    (numba's own key would pickle the closure's dispatchers, different in every process)."""

    def __init__(self, py_func: Any, folder: Path, module: str, name: str) -> None:
        self._name = repr(py_func)
        self._py_func = py_func
        impl = CompileResultCacheImpl.__new__(CompileResultCacheImpl)
        impl._lineno = py_func.__code__.co_firstlineno
        impl._locator = _FolderLocator(folder / "__pycache__", module, py_func.__code__.co_filename)
        base = f"{module}.{name}-0.py{sys.version_info[0]}{sys.version_info[1]}"
        impl._filename_base = base
        self._impl = impl
        self._cache_path = impl._locator.get_cache_path()
        self._cache_file = IndexDataCacheFile(cache_path=self._cache_path, filename_base=base,
                                              source_stamp=module)
        self._tag = (module, name)
        self.enable()

    def _index_key(self, sig: Any, codegen: Any) -> tuple[Any, ...]:
        return (sig, codegen.magic_tuple(), self._tag)


def make_jit(folder: Path | None, module: str) -> Callable[..., Any]:
    """``jit(fn, parallel=False, name=None)``: ``fn`` compiled by numba, cached in ``folder``
    as ``<module>.<name>`` (default the function's name; not cached when ``folder`` is None)."""

    def jit(fn: Callable[..., Any], parallel: bool = False, name: str | None = None) -> Any:
        disp = numba.njit(parallel=parallel)(fn)
        if folder is not None and not numba.config.DISABLE_JIT:  # type: ignore[attr-defined]
            disp._cache = _GuardedCache(_TaggedCache(fn, folder, module, name or fn.__name__))  # type: ignore[attr-defined]
        return disp

    return jit


def exec_module(name: str, src: str, filename: str) -> ModuleType:
    """Import the source ``src`` as module ``name`` (tracebacks show ``filename``)."""
    spec = importlib.machinery.ModuleSpec(name, None, origin=filename)
    spec.has_location = True  # the module's file attribute names the source (or "<...>")
    module = importlib.util.module_from_spec(spec)
    linecache.cache[filename] = (len(src), None, src.splitlines(True), filename)
    sys.modules[name] = module
    try:
        exec(compile(src, filename, "exec"), module.__dict__)
    except BaseException:
        sys.modules.pop(name, None)
        raise
    return module


def write_source(folder: Path, name: str, src: str) -> Path:
    """The module's source file in ``folder`` (rewritten atomically when stale)."""
    path = folder / f"{name}.py"
    try:
        current = path.read_text()
    except (OSError, UnicodeDecodeError):
        current = None
    if current != src:
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
        try:
            with os.fdopen(fd, "w") as fh:
                fh.write(src)
            os.replace(tmp, path)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise
    return path

