"""The intent package's exceptions: one base class, each a ValueError (bad input)."""


class IntentError(ValueError):
    """Base of the errors ``intent`` raises for bad input."""
