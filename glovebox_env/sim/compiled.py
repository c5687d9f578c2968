"""Plain-float functions that also run inside the compiled haptic loop.

The haptic loop runs thousands of ticks per simulated second; interpreted, its per-tick
arithmetic costs more than the physics it drives. Functions marked :func:`jitable` are written
once, in plain Python over floats and float tuples: called from Python they are the same
function, at no extra cost, and the compiled loop (:mod:`glovebox_env.haptics.haptic_kernel`) inlines a
nopython version of them, so the interpreted and the compiled paths cannot drift apart.
"""

from __future__ import annotations

import hashlib
import inspect
from collections.abc import Callable, Sequence
from pathlib import Path
from types import ModuleType
from typing import Any, TypeVar, cast

import numba
from numba.extending import register_jitable

F = TypeVar("F", bound=Callable[..., Any])


def jitable(function: F) -> F:
    """Mark ``function`` callable from compiled code as well; it is returned unchanged."""
    return cast(F, register_jitable(function))


def jitable_inline(function: F) -> F:
    """Like :func:`jitable`, but inlined into its compiled caller at numba IR level.

    For the parts of one compiled loop that take the loop's whole state, constants and MuJoCo
    views: called as a function, each call would pass every field and take a reference to every
    array in them, costing more per haptic tick than the arithmetic it does.
    """
    return cast(F, register_jitable(inline="always")(function))


def drop_stale_cache(dispatcher: Any, *, sources: Sequence[ModuleType]) -> None:
    """Drop a cached compiled function when any of the modules it inlines has changed.

    Numba checks only the file that defines the function before it loads a cached build; the
    :func:`jitable` functions it inlines from other modules would go stale unnoticed. This keeps
    a digest of all the ``sources`` beside the cache and empties the function's cache index
    when it differs, so the next call compiles afresh. Where there is no cache (or it cannot be
    written) this does nothing.
    """
    cache = getattr(dispatcher, "_cache", None)
    cache_path = getattr(cache, "cache_path", None)
    if cache is None or cache_path is None:
        return
    digest = hashlib.sha256()
    for module in sources:
        source_file = inspect.getsourcefile(module)
        if source_file is not None:
            digest.update(Path(source_file).read_bytes())
    stamp = Path(cache_path) / f"{dispatcher.__module__}.{dispatcher.__name__}.sources"
    try:
        if stamp.exists() and stamp.read_text() == digest.hexdigest():
            return
        cache.flush()
        stamp.write_text(digest.hexdigest())
    except OSError:
        return


def bind(function: Callable[..., Any], *args: Any) -> Callable[..., Any]:
    """``function`` (a ``numba.njit`` dispatcher) compiled (or loaded) for the types of ``args``, as a direct call.

    ``args`` are a full argument list; nothing runs here. The returned function skips the
    dispatcher's type resolution, which walks every tuple argument in Python and can cost more
    than the compiled work itself: the caller must keep passing arguments of the same types
    (floats as floats, tuples of the same lengths, arrays of the same dtype and layout).
    Under ``NUMBA_DISABLE_JIT`` it returns the plain Python function.
    """
    if not isinstance(function, numba.core.registry.CPUDispatcher):
        return function
    signature = tuple(numba.typeof(argument) for argument in args)
    if signature not in function.overloads:
        function.compile(signature)
    entry_point: Callable[..., Any] = function.overloads[signature].entry_point
    return entry_point
