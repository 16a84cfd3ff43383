"""The one way the low layer compiles a formula: :func:`~.compiled` (``numba.njit``, cached per machine, loaded lazily).

Compiled functions are nopython code, cached on disk next to their module (``cache=True``: compiled
once per machine and source version, loaded in later processes), with numpy's floating-point error
model (``x / 0`` is ``inf``, as for arrays; the inputs are validated before they get here) and no
fast-math: IEEE-754 ``+ - * /`` and ``sqrt`` round as in Python, ``sin``, ``cos``, ``tanh`` come from
the C library as Python's :mod:`math` does, so a compiled formula gives Python's float results bit
for bit (``tests/low_layer/test_batch.py``). They stay callable from Python, with floats or arrays.

Nothing is imported or compiled when the low layer is imported: :func:`compiled` wraps the function
in a :class:`Compiled` handle, and numba (with llvmlite) is imported, and the function handed to
``numba.njit``, the first time the handle is called (or its :attr:`Compiled.dispatcher` asked for).
The disk cache is keyed on the whole low layer's source (:func:`package_digest`): a compiled
function inlines functions of other modules (the block loop holds every controller's formula), so
any edit to any module recompiles every function once, never leaving stale code in the cache.
A compiled function calling another one sees the other's handle as a global; numba is taught to
type a handle as its dispatcher, so the two compile together as with plain ``njit`` functions.

:func:`cache_ready` says, without compiling, whether a call would find compiled code in memory or
in numba's disk cache (:func:`low_layer.loop.compile_pending` asks it about the block loop).
"""

from __future__ import annotations

import functools
import hashlib
import threading
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Generic, ParamSpec, Protocol, TypeVar, cast

__all__ = ["Compiled", "cache_ready", "compiled", "inlined", "is_loaded", "package_digest"]

_P = ParamSpec("_P")
_R = TypeVar("_R")
_F = TypeVar("_F", bound=Callable[..., object])


class Dispatcher(Protocol):
    """What this module uses of a ``numba`` dispatcher (typed here so that numba need not be imported)."""

    py_func: Callable[..., object]
    overloads: Mapping[tuple[object, ...], object]

    def __call__(self, *args: object, **kwargs: object) -> object:  # noqa: D102
        ...


_lock = threading.Lock()
_state = {"registered": False}


def _register_typeof() -> None:
    """Teach numba to type a :class:`Compiled` handle as its dispatcher (once, under ``_lock``)."""
    if _state["registered"]:
        return
    # numba is a heavy third-party import (about a second, more under load): imported only when the
    # first compiled function is needed, never by ``import low_layer``
    from numba.extending import typeof_impl

    @typeof_impl.register(Compiled)
    def _typeof_compiled(val: Compiled[..., object], c: object) -> object:
        return typeof_impl(val.dispatcher, c)

    _state["registered"] = True


class Compiled(Generic[_P, _R]):
    """A function compiled by ``numba.njit`` on first use (see the module docstring).

    Parameters
    ----------
    fn : callable
        The formula, in numba's nopython subset.
    prepare : callable, optional
        Called once before ``fn`` is compiled, with no arguments; returns names to bind in ``fn``'s
        module globals (what the compiled code needs from numba itself, e.g. intrinsics).
    inline : bool
        Inline ``fn`` into the compiled functions that call it (numba's ``inline="always"``: for small
        functions of the block loop's hot path, whose array arguments would otherwise be passed
        field by field on every call).
    """

    def __init__(
        self, fn: Callable[_P, _R], prepare: Callable[[], Mapping[str, object]] | None = None, inline: bool = False
    ) -> None:
        self.py_func: Callable[_P, _R] = fn
        self._prepare = prepare
        self._inline = inline
        self._dispatcher: Dispatcher | None = None
        functools.update_wrapper(self, fn)

    @property
    def dispatcher(self) -> Dispatcher:
        """The ``numba`` dispatcher of the function (imports numba the first time; compiles nothing)."""
        if self._dispatcher is None:
            with _lock:
                if self._dispatcher is None:
                    _register_typeof()
                    if self._prepare is not None:
                        self.py_func.__globals__.update(self._prepare())
                    # see _register_typeof: lazy on purpose
                    from numba import njit

                    if self._inline:
                        jit = njit(cache=True, error_model="numpy", inline="always")
                    else:
                        jit = njit(cache=True, error_model="numpy", inline="never")
                    dispatcher = jit(self.py_func)
                    _stamp_with_package(dispatcher)
                    self._dispatcher = cast(Dispatcher, dispatcher)
        return self._dispatcher

    @property
    def targetoptions(self) -> Mapping[str, object]:
        """The dispatcher's options (numba reads ``inline`` here to inline a call from compiled code)."""
        return cast(Mapping[str, object], self.dispatcher.targetoptions)  # type: ignore[attr-defined]

    def __call__(self, *args: _P.args, **kwargs: _P.kwargs) -> _R:
        """Call the compiled function (compiled, or loaded from the cache, on the first call per signature)."""
        return cast(_R, self.dispatcher(*args, **kwargs))

    def __repr__(self) -> str:
        return f"<compiled {self.py_func.__module__}.{self.py_func.__qualname__}>"


@functools.cache
def package_digest() -> str:
    """SHA-256 of every ``.py`` file of the low layer (paths and contents): the version of its compiled code."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def _stamp_with_package(dispatcher: object) -> None:
    """Key a dispatcher's disk cache on the whole low layer's source, not only on its own file.

    numba's cache index is valid while the function's *own* file is unchanged (its modification time
    and size), but a compiled function inlines and calls functions of other modules: the block loop
    (:mod:`low_layer.loop`) holds every controller's and the patient's formulas. Editing a controller
    would then leave the loop's stale code in the cache, silently. Adding :func:`package_digest` to
    the index's stamp makes any change to any module of the low layer recompile every function once.
    (numba's ``IndexDataCacheFile._source_stamp`` is not public API: if it is missing, numba's own
    per-file stamp stays.)
    """
    cache_file = getattr(getattr(dispatcher, "_cache", None), "_cache_file", None)
    if cache_file is not None and hasattr(cache_file, "_source_stamp"):
        cache_file._source_stamp = (cache_file._source_stamp, package_digest())


def compiled(fn: _F, *, prepare: Callable[[], Mapping[str, object]] | None = None, inline: bool = False) -> _F:
    """``fn`` compiled by numba on first use (same signature for type checkers; options: :class:`Compiled`)."""
    return cast(_F, Compiled(fn, prepare, inline))


def inlined(fn: _F) -> _F:
    """:func:`compiled` with ``inline=True``."""
    return compiled(fn, inline=True)


def is_loaded() -> bool:
    """Whether any compiled function has been prepared (numba imported by this module)."""
    return bool(_state["registered"])


def cache_ready(handle: Callable[..., object], args: tuple[object, ...]) -> bool:
    """Whether calling ``handle(*args)`` would find compiled code in memory or in numba's disk cache.

    Reads numba's cache index for the argument types of ``args`` (no code is compiled or loaded).
    If numba's cache layout cannot be read, answers ``False`` (a compile may be pending).
    """
    if not isinstance(handle, Compiled):
        raise TypeError(f"handle: expected a compiled function, got {type(handle).__name__}")
    disp = handle.dispatcher
    typeof = getattr(disp, "typeof_pyval", None)
    if typeof is None:
        return False
    sig = tuple(typeof(a) for a in args)
    if sig in disp.overloads:
        return True
    try:
        cache = disp._cache  # type: ignore[attr-defined]  # numba's FunctionCache (no public query)
        key = cache._index_key(sig, disp.targetctx.codegen())  # type: ignore[attr-defined]
        return key in cache._cache_file._load_index()
    except (AttributeError, OSError, EOFError, ValueError, TypeError):
        return False
