"""Where compiled code lives: a private cache directory, numba caches keyed by the
generated source, and the import of the generated module.

The generated source is written to a cache directory (``FLUTTER_GYM_CACHE``, default
``~/.cache/flutter_gym``) and numba's compiled functions are cached next to it, keyed by a
digest of the generated source and of the kernel modules, so only the first use of an
``N`` on a machine pays the compile time. The package's other compiled functions
(:func:`cached_njit`) cache in the same directory, never beside the source. Code is
imported only from a directory owned by the current user and not writable by group or
others (the fallback when the home cache cannot be written is a per-user directory, mode
0700, under the temporary directory); a damaged numba cache entry is removed and recompiled
(``CacheWarning``); a cache that cannot be written (read-only, full disk) means compiling in
memory, with one ``CacheWarning``. numba's private caching API is used only through
:mod:`~flutter_gym.kernels.numba_internals`; when it moved (another numba), one
``CacheWarning`` and numba's own ``cache=True`` in the same directory.
"""

from __future__ import annotations

import contextlib
import getpass
import hashlib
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

from ..validation import InputError
from . import numba_internals

__all__ = ["CacheWarning", "cache_dir", "cached_njit", "disk_cache", "exec_module", "make_jit", "write_source"]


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
        raise PermissionError(
            f"flutter_gym kernel cache {path} {problem}: refusing to import code from it "
            "(it must be owned by you and not group/world-writable, e.g. mode 0700)"
        )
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
            raise InputError(f"FLUTTER_GYM_CACHE={root!r}: {exc}") from None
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


def _on_damaged(files: list[Path], exc: BaseException) -> None:
    warnings.warn(
        f"flutter_gym: damaged numba cache entry {', '.join(map(str, files)) or '?'} "
        f"({type(exc).__name__}: {exc}); removed it and recompiling",
        CacheWarning,
        stacklevel=4,
    )


def _on_unsaved(path: str, exc: OSError) -> None:
    _warn_once(
        f"flutter_gym: cannot save to the kernel cache {path} ({exc}); this run keeps the compiled kernels in memory"
    )


def _guard(inner: Any) -> numba_internals.GuardedCache:
    """``inner`` (a numba function cache) guarded: a damaged entry is removed and recompiled
    (``CacheWarning``), a failed save (full disk, read-only) warns once."""
    return numba_internals.GuardedCache(inner, _on_damaged, _on_unsaved)


def _internals_usable() -> bool:
    """Whether numba's caching internals are as :mod:`.numba_internals` expects; otherwise one
    ``CacheWarning`` naming what moved and the fallback."""
    if numba_internals.PROBLEM is None:
        return True
    _warn_once(
        f"flutter_gym: numba {numba.__version__}'s caching internals are not as expected "
        f"({numba_internals.PROBLEM}); plain functions use numba's cache=True in the kernel cache "
        "directory, the kernels built per number of modes compile in memory (not cached)"
    )
    return False


class _LazyCache:
    """The on-disk cache of an ordinary compiled function, made at its first compile (so
    importing a module neither reads ``FLUTTER_GYM_CACHE`` nor creates directories): in
    :func:`cache_dir` ``/__pycache__`` as ``<module>.<qualname>-<line>.pyXY``, stale when
    the function's source file changes (its sha256), guarded; nothing on disk when
    :func:`cache_dir` is None (``ValueError`` from it propagates, as from the kernels)."""

    def __init__(self, fn: Callable[..., Any]) -> None:
        self._fn = fn
        self._inner: numba_internals.GuardedCache | None = None
        self._resolved = False

    def resolve(self) -> numba_internals.GuardedCache | None:
        """The guarded cache (None: compiled in memory)."""
        if not self._resolved:
            folder = cache_dir()
            if folder is not None:
                fn = self._fn
                stamp = hashlib.sha256(Path(fn.__code__.co_filename).read_bytes()).hexdigest()
                base = (
                    (f"{fn.__module__}.{fn.__qualname__}-{fn.__code__.co_firstlineno}.{numba_internals.python_tag()}")
                    .replace("<", "")
                    .replace(">", "")
                )
                self._inner = _guard(numba_internals.folder_cache(fn, folder / "__pycache__", base, stamp))
            self._resolved = True
        return self._inner

    @property
    def cache_path(self) -> str:
        inner = self.resolve()
        return str(inner.cache_path) if inner is not None else "<in memory>"

    def load_overload(self, sig: Any, target_context: Any) -> Any:
        inner = self.resolve()
        return inner.load_overload(sig, target_context) if inner is not None else None

    def save_overload(self, sig: Any, data: Any) -> None:
        inner = self.resolve()
        if inner is not None:
            inner.save_overload(sig, data)

    def flush(self) -> None:
        inner = self.resolve()
        if inner is not None:
            inner.flush()


def disk_cache(dispatcher: Any) -> numba_internals.GuardedCache | None:
    """The guarded on-disk cache of a compiled function (None: none, or compiled in memory)."""
    cache = numba_internals.cache_of(dispatcher)
    if isinstance(cache, _LazyCache):
        return cache.resolve()
    return cache if isinstance(cache, numba_internals.GuardedCache) else None


def _fallback_njit(fn: Callable[..., Any], options: dict[str, Any]) -> Any:
    """``numba.njit(cache=True)`` with numba's cache directory set to the kernel cache
    while numba picks the cache's place (at decoration), and the same guard; compiled in
    memory when the kernel cache is unusable."""
    try:
        folder = cache_dir()
    except ValueError as exc:
        _warn_once(f"flutter_gym: {exc}; compiling in memory (not cached)")
        folder = None
    if folder is None:
        return numba.njit(**options)(fn)
    config: Any = numba.config
    previous = config.CACHE_DIR
    config.CACHE_DIR = str(folder / "numba")
    try:
        disp = numba.njit(cache=True, **options)(fn)
    finally:
        config.CACHE_DIR = previous
    numba_internals.guard_existing(disp, _on_damaged, _on_unsaved)
    return disp


def cached_njit(fn: Callable[..., Any] | None = None, **options: Any) -> Any:
    """``numba.njit(**options)`` whose compiled code is cached in the kernel cache directory
    (:func:`cache_dir`, never beside the source), guarded as the kernels are: a damaged
    entry is recompiled, a failed save warns. ``@cached_njit`` or ``@cached_njit(parallel=True)``."""
    if "cache" in options:
        raise TypeError("cached_njit: the cache is the package's; do not pass cache=")

    def wrap(f: Callable[..., Any]) -> Any:
        if numba.config.DISABLE_JIT:  # type: ignore[attr-defined]
            return numba.njit(**options)(f)
        if not _internals_usable():
            return _fallback_njit(f, options)
        disp = numba.njit(**options)(f)
        numba_internals.install(disp, _LazyCache(f))
        return disp

    return wrap if fn is None else wrap(fn)


def make_jit(folder: Path | None, module: str) -> Callable[..., Any]:
    """``jit(fn, parallel=False, name=None)``: ``fn`` (a kernel built by a factory: a closure
    over N and the generated step) compiled by numba and cached in ``folder/__pycache__`` as
    ``<module>.<name>`` (default the function's name), keyed by the module name, whose
    digest covers the generated source and the kernel modules (numba's own key would pickle
    the closure's dispatchers, different in every process). Not cached when ``folder`` is
    None or numba's caching internals moved (:mod:`.numba_internals`)."""

    def jit(fn: Callable[..., Any], parallel: bool = False, name: str | None = None) -> Any:
        disp = numba.njit(parallel=parallel)(fn)
        if folder is not None and not numba.config.DISABLE_JIT and _internals_usable():  # type: ignore[attr-defined]
            label = name or fn.__name__
            base = f"{module}.{label}-0.{numba_internals.python_tag()}"
            inner = numba_internals.folder_cache(fn, folder / "__pycache__", base, module, tag=(module, label))
            numba_internals.install(disp, _guard(inner))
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
