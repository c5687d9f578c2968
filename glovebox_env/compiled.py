"""Plain-float functions that also run inside the compiled haptic loop.

The haptic loop runs thousands of ticks per simulated second; interpreted, its per-tick
arithmetic costs more than the physics it drives. Functions marked :func:`jitable` are written
once, in plain Python over floats and float tuples: called from Python they are the same
function, at no extra cost, and the compiled loop (:mod:`glovebox_env.haptic_kernel`) inlines a
nopython version of them, so the interpreted and the compiled paths cannot drift apart.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

from numba.extending import register_jitable

F = TypeVar("F", bound=Callable[..., Any])


def jitable(function: F) -> F:
    """Mark ``function`` callable from compiled code as well; it is returned unchanged."""
    return cast(F, register_jitable(function))
