"""Checks shared by the frozen parameter groups."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable

from glovebox_env.errors import ConfigurationError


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
        if not (math.isfinite(value) and (value >= 0.0 if allow_zero else value > 0.0)):
            requirement = ">= 0" if allow_zero else "positive"
            raise ConfigurationError(f"{type(owner).__name__}.{name} must be {requirement} and finite, got {value!r}")
