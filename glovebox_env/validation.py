"""Checks shared by the frozen parameter groups."""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Iterable

import numpy as np

from glovebox_env.errors import ConfigurationError, InvalidActionError


def require_positive(owner: object, names: Iterable[str] | None = None, *, allow_zero: bool = False) -> None:
    """Raise :class:`ConfigurationError` unless each named float field is finite and > 0.

    Args:
        owner: the parameter object (a dataclass instance).
        names: the fields to check; None checks every dataclass field.
        allow_zero: accept 0 as well.
    """
    if names is None:
        names = [field.name for field in dataclasses.fields(owner)]  # type: ignore[arg-type]
    for name in names:
        value = getattr(owner, name)
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise ConfigurationError(f"{type(owner).__name__}.{name} must be a number, got {value!r}")
        number = float(value)
        if not (math.isfinite(number) and (number >= 0.0 if allow_zero else number > 0.0)):
            requirement = ">= 0" if allow_zero else "positive"
            raise ConfigurationError(f"{type(owner).__name__}.{name} must be {requirement} and finite, got {value!r}")


def action_array(action: object, *, shape: tuple[int, ...]) -> np.ndarray:
    """``action`` as a float64 array of ``shape``; :class:`InvalidActionError` for anything else.

    Finiteness is left to the caller, which checks it on the values it already has in hand.
    """
    try:
        array = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidActionError(f"action must be numbers of shape {shape}, got {action!r}") from None
    if array.shape != shape:
        raise InvalidActionError(f"action must have shape {shape}, got {array.shape}")
    return array
