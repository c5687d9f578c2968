"""Exceptions raised by ``glovebox_env``; every one derives from :class:`GloveboxError`."""

from __future__ import annotations


class GloveboxError(Exception):
    """Base class of every error this package raises on purpose."""


class InvalidActionError(GloveboxError, ValueError):
    """An action (or assist command) has the wrong shape, dtype or a non-finite value."""


class ConfigurationError(GloveboxError, ValueError):
    """A parameter group or constructor argument is inconsistent or out of range."""
